"""What a run is given, settled before anything starts: its settings and workspace, and the checks that
refuse bad input (an unknown game or preset, a missing API key, a bad book, an unusable workspace).

Nothing here imports Prefect, LanceDB or litellm (litellm only to check a remote model's key), so the
command line answers a mistake in well under a second, before any server starts.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from uri_core.domain import load_domain, require_symmetries
from uri_core.llm.credentials import check_credentials
from uri_core.settings import Settings, load_settings, preset_for
from uri_core.understand.ingest import ingest
from uri_core.workspace import BookRecord, book_digest, check_book, check_usable, default_name


def book_path(domain: str, book: str | Path | None) -> Path:
    """The book to read: the one given, or the game's own."""
    return Path(book) if book else load_domain(domain).book_path()


def book_record(domain: str, book: str | Path | None) -> BookRecord:
    path = book_path(domain, book)
    return BookRecord(domain=domain, book=str(path.resolve()), digest=book_digest(path))


def settings_for(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                 overrides: dict[str, Any] | None = None, book: str | Path | None = None) -> Settings:
    """The settings of one run: the domain's own variant of the preset where there is one (football-demo for
    football's demo). Unless a workspace is named (here, in the overrides, or by URI_HOME or URI_NAME) it is
    runs/<domain>-<preset>-<the first 8 hex digits of the book's digest>, the book being the game's own
    unless `book` is given."""
    overrides = dict(overrides or {})
    if workspace is None and "home" not in overrides and "name" not in overrides \
            and not os.environ.get("URI_HOME") and not os.environ.get("URI_NAME"):
        overrides["name"] = default_name(domain, preset, book_record(domain, book).digest)
    return load_settings(preset=preset_for(domain, preset), model=model, home=workspace, **overrides)


def preflight(domain: str, settings: Settings, book: Path | None = None, roles: Iterable[str] = (),
              fresh: bool = False) -> None:
    """Refuse bad input before any work: an unknown domain, a role's model that cannot be reached, a
    workspace that cannot be written, and, where `book` is given, a book that does not read as paragraphs
    or (unless `fresh`) is not the one the workspace holds, and a setting the game cannot honour. Writes nothing."""
    game = load_domain(domain)
    if settings.introspect.augment_symmetries:
        require_symmetries(game)
    check_credentials(settings, domain, roles)
    check_usable(settings.workspace)
    if book is not None:
        ingest(book, max_chars=settings.understand.max_segment_chars)
        if not fresh:
            check_book(settings.workspace, book_record(domain, book))
