"""The workspace rule: one workspace holds the outputs of one game's one book.

`workspace.json` records the book's digest (its files' names and bytes) the first time a book is
understood there. Understanding another book in the same workspace is refused unless the caller
starts fresh (`start_fresh`), which removes everything that came from the old book. The default
workspace name carries the first 8 hex digits of the digest (`runs/<domain>-<preset>-<digest8>`),
so two books never meet in a default workspace and an edited book gets a new one.

Everything here reads files only (no LanceDB, no Prefect, no LLM client), so the command line can
refuse a bad book or workspace before it starts any of them.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

from pydantic import BaseModel

from uri_core.store import WorkspaceError, check_schema_version
from uri_core.understand.ingest import book_files

MANIFEST = "workspace.json"
# what a book's understanding leads to; the LLM cache, Prefect's results and the logs stay
BOOK_OUTPUTS = ("datasets", "models", "reports", "ablations")


class BookRecord(BaseModel):
    domain: str
    book: str  # where it was read from, for the reader; the digest is its identity
    digest: str


def book_digest(path: Path) -> str:
    """sha256 over the book's files in reading order: each name (relative to a folder) and its bytes.
    The names count because a paragraph's id and source name its file."""
    root = Path(path)
    digest = hashlib.sha256()
    for file in book_files(root):
        name = file.name if root.is_file() else str(file.relative_to(root))
        data = file.read_bytes()
        digest.update(f"{name}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def default_name(domain: str, preset: str, digest: str) -> str:
    return f"{domain}-{preset}-{digest[:8]}"


def recorded_book(workspace: Path) -> BookRecord | None:
    path = Path(workspace) / MANIFEST
    if not path.is_file():
        return None
    try:
        return BookRecord.model_validate_json(path.read_text())
    except ValueError as err:
        raise WorkspaceError(f"{path} is not a workspace record ({err.__class__.__name__}); "
                             "start fresh (--fresh) or use another workspace") from err


def _holds_results(workspace: Path) -> bool:
    lancedb = workspace / "lancedb"
    return (lancedb.is_dir() and any(lancedb.glob("*.lance"))) or (workspace / "datasets").is_dir()


def check_usable(workspace: Path) -> None:
    """Raise WorkspaceError when the workspace cannot be written or was made by another store version;
    writes nothing."""
    ws = Path(workspace)
    existing = ws
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise WorkspaceError(f"workspace {ws} is not writable: {existing} is not a writable folder")
    if ws.is_dir():
        check_schema_version(ws)


def check_book(workspace: Path, record: BookRecord) -> None:
    """Raise WorkspaceError when the workspace holds another game's or another book's outputs."""
    ws = Path(workspace)
    found = recorded_book(ws)
    if found is None:
        if _holds_results(ws):
            raise WorkspaceError(f"workspace {ws} holds results but no record of their book (made by an older "
                                 "uri); start fresh (--fresh) or use another workspace")
        return
    if found.domain != record.domain:
        raise WorkspaceError(f"workspace {ws} belongs to {found.domain}, not {record.domain}; "
                             "start fresh (--fresh) or use another workspace")
    if found.digest != record.digest:
        raise WorkspaceError(f"workspace {ws} holds the book {found.book} ({found.digest[:8]}), not {record.book} "
                             f"({record.digest[:8]}); start fresh (--fresh) to replace it, or use another workspace")


def claim(workspace: Path, record: BookRecord) -> None:
    """Check the book against the workspace's record, and record it where there is none yet."""
    check_book(workspace, record)
    path = Path(workspace) / MANIFEST
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(record.model_dump(), indent=2))
        os.replace(tmp, path)


def start_fresh(workspace: Path) -> None:
    """Remove the book record and everything a book leads to: the LanceDB tables, the imaginary datasets,
    the checkpoints, the reports. The LLM cache and Prefect's results stay: both are keyed on content,
    so what the next book asks the same way is not paid twice."""
    ws = Path(workspace)
    if (ws / "lancedb").is_dir():
        from uri_core.store import Store

        Store(ws).clear_all()
    for name in BOOK_OUTPUTS:
        shutil.rmtree(ws / name, ignore_errors=True)
    (ws / MANIFEST).unlink(missing_ok=True)
