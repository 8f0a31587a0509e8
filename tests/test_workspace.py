"""The workspace rule: one workspace, one book; the default workspace is named after the book's digest."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flows.preflight import book_record, settings_for
from uri_core.domain import load_domain
from uri_core.schemas import Segment
from uri_core.store import Store, WorkspaceError
from uri_core.workspace import MANIFEST, BookRecord, book_digest, check_book, check_usable, claim, start_fresh

BOOK = "# Opening\n\nTake the centre when it is free.\n\nBlock a line of two.\n"


def write(path: Path, text: str = BOOK) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_the_digest_follows_the_books_content_and_names_not_its_folder(tmp_path: Path) -> None:
    a = write(tmp_path / "one" / "mybook.md")
    same_elsewhere = write(tmp_path / "two" / "mybook.md")
    renamed = write(tmp_path / "three" / "other.md")
    assert book_digest(a) == book_digest(same_elsewhere)
    assert book_digest(a) != book_digest(renamed)  # a paragraph's id and source name its file
    before = book_digest(a)
    a.write_text(BOOK.replace("centre", "center"))
    assert book_digest(a) != before
    folder = tmp_path / "folder"
    write(folder / "1.md")
    digest = book_digest(folder)
    write(folder / "2.md", "More.\n")
    assert book_digest(folder) != digest


def test_each_book_has_its_own_default_workspace(clean_env: Path, tmp_path: Path) -> None:
    own = settings_for("tictactoe", "demo")
    digest = book_digest(load_domain("tictactoe").book_path())
    assert own.workspace == (clean_env / "runs" / f"tictactoe-demo-{digest[:8]}").resolve()
    mine = write(tmp_path / "mybook.md")
    theirs = settings_for("tictactoe", "demo", book=str(mine))
    assert theirs.workspace.name == f"tictactoe-demo-{book_digest(mine)[:8]}" != own.workspace.name
    assert settings_for("tictactoe", "tiny", book=str(mine)).workspace != theirs.workspace
    named = tmp_path / "named"
    assert settings_for("tictactoe", "demo", workspace=str(named), book=str(mine)).workspace == named.resolve()


def test_a_workspace_refuses_another_book_and_another_game(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    first = book_record("tictactoe", write(tmp_path / "a.md"))
    claim(ws, first)
    assert json.loads((ws / MANIFEST).read_text())["digest"] == first.digest
    claim(ws, first)  # the same book again is welcome
    second = book_record("tictactoe", write(tmp_path / "b.md", "Another book.\n"))
    with pytest.raises(WorkspaceError, match=r"holds the book .*a\.md .*not .*b\.md.*--fresh"):
        check_book(ws, second)
    with pytest.raises(WorkspaceError, match="belongs to tictactoe, not football"):
        check_book(ws, BookRecord(domain="football", book="f.md", digest=first.digest))


def test_results_without_a_record_are_refused(tmp_path: Path) -> None:
    ws = tmp_path / "old"
    Store(ws).put_segments([Segment(id="s", book="x.md", position=0, text="t", source="x.md:1")])
    with pytest.raises(WorkspaceError, match="no record of their book"):
        check_book(ws, book_record("tictactoe", write(tmp_path / "a.md")))
    check_book(tmp_path / "new", book_record("tictactoe", tmp_path / "a.md"))  # an empty workspace is anyone's


def test_starting_fresh_clears_what_came_from_the_book_and_keeps_the_caches(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    claim(ws, book_record("tictactoe", write(tmp_path / "a.md")))
    store = Store(ws)
    store.start_understanding([Segment(id="s", book="a.md", position=0, text="t", source="a.md:1")])
    store.put_round("policy", 0, [], np.zeros((0, 4), np.float32))
    for name in ("datasets/imaginary/batch-00000.parquet", "models/ciql/policy_000100.pt", "reports/summary.json",
                 "llm_cache.sqlite", "prefect/results/abc", "logs/run.log"):
        write(ws / name, "x")
    start_fresh(ws)
    assert sorted(p.name for p in ws.iterdir()) == ["lancedb", "llm_cache.sqlite", "logs", "prefect"]
    assert store.segments() == [] and store.rounds() == []  # an open store sees the cleared tables
    check_book(ws, book_record("tictactoe", write(tmp_path / "b.md", "Another book.\n")))


def test_an_unusable_workspace_is_named(tmp_path: Path) -> None:
    blocker = write(tmp_path / "file.txt", "a file")
    with pytest.raises(WorkspaceError, match="not writable"):
        check_usable(blocker / "ws")
    check_usable(tmp_path / "not" / "yet" / "made")
    assert not (tmp_path / "not").exists()
