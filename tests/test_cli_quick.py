"""The command line answers at once: bad input is refused before Prefect is even imported (so before any
server starts) with exit code 2 and one line, and the quick commands import only what they use."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import child_env

from flows.preflight import book_record
from uri_core.schemas import Knowledge, Segment
from uri_core.store import SCHEMA_VERSION, Store
from uri_core.workspace import claim

HEAVY = ("prefect", "litellm", "lancedb", "torch")
# runs the command line, then reports on stderr which heavy libraries the command imported
PROBE = f"""
import sys
from flows.cli import app
try:
    app(sys.argv[1:])
finally:
    print("imported:" + ",".join(m for m in {HEAVY!r} if m in sys.modules), file=sys.stderr)
"""
# a Prefect API on a port nothing listens on: a command that reached for one would fail otherwise
NO_PREFECT = {"PREFECT_API_URL": "http://127.0.0.1:9/api"}


def uri(args: list[str], cwd: Path, **env: str) -> tuple[int, str, list[str], set[str]]:
    """(exit code, stdout, stderr lines, heavy libraries imported) of `uri ARGS` in a fresh process."""
    environment = child_env(**NO_PREFECT, **env)
    environment.pop("OPENAI_API_KEY", None)
    done = subprocess.run([sys.executable, "-c", PROBE, *args], cwd=cwd, env=environment, capture_output=True,
                          text=True, timeout=120)
    *lines, imported = done.stderr.splitlines()
    return done.returncode, done.stdout, [line for line in lines if line.strip()], \
        set(filter(None, imported.removeprefix("imported:").split(",")))


def tree(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*")) if path.exists() else []


@pytest.fixture
def books(tmp_path: Path) -> dict[str, Path]:
    folder = tmp_path / "books"
    folder.mkdir()
    (folder / "empty.md").write_text("")
    (folder / "binary.md").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    (folder / "latin1.txt").write_bytes("Le centre, c'est \xe9vident.\n".encode("latin-1"))
    (folder / "bad.jsonl").write_text('{"text": "Take the centre."}\n{"txt": "no text field"}\n')
    (folder / "mine.md").write_text("Take the centre when it is free.\n\nBlock a line of two.\n")
    return {p.stem: p for p in folder.iterdir()}


def refusals(tmp_path: Path, books: dict[str, Path]) -> dict[str, tuple[list[str], str]]:
    """name -> (arguments, what the one line must say); each workspace named is set up as the case needs."""
    ws = str(tmp_path / "ws")
    blocker = tmp_path / "file.txt"
    blocker.write_text("a file, not a folder\n")
    old = tmp_path / "old"
    Store(old)
    (old / "lancedb" / "meta.json").write_text(json.dumps({"schema_version": SCHEMA_VERSION + 1}))
    other = tmp_path / "other"
    claim(other, book_record("tictactoe", None))
    legacy = tmp_path / "legacy"
    Store(legacy).put_segments([Segment(id="s", book="x.md", position=0, text="t", source="x.md:1")])
    run = ["run", "tictactoe", "--preset", "tiny"]
    return {
        "empty book": ([*run, "--book", str(books["empty"]), "--workspace", ws], "the file is empty"),
        "binary book": ([*run, "--book", str(books["binary"]), "--workspace", ws], "binary file"),
        "not UTF-8": (["understand", "tictactoe", "--book", str(books["latin1"]), "--workspace", ws], "not UTF-8"),
        "bad JSONL line": ([*run, "--book", str(books["bad"]), "--workspace", ws], "bad.jsonl:2: no field 'text'"),
        "missing book": ([*run, "--book", str(tmp_path / "nowhere.md"), "--workspace", ws], "no such file"),
        "unknown domain": (["run", "chess", "--workspace", ws], "unknown domain 'chess'"),
        "unknown preset": (["run", "tictactoe", "--preset", "huge", "--workspace", ws], "unknown preset 'huge'"),
        "missing API key": ([*run, "--model", "openai/gpt-4o-mini", "--workspace", ws], "needs OPENAI_API_KEY"),
        "unwritable workspace": ([*run, "--workspace", str(blocker / "ws")], "is not writable"),
        "another store version": ([*run, "--workspace", str(old)], f"schema version {SCHEMA_VERSION + 1}"),
        "another book": ([*run, "--book", str(books["mine"]), "--workspace", str(other)], "holds the book"),
        "results of an unknown book": ([*run, "--workspace", str(legacy)], "no record of their book"),
        "rehearse with another book": (["rehearse", "tictactoe", "--book", str(books["mine"]), "--workspace",
                                        str(other)], "holds the book"),
    }


def test_each_bad_input_is_refused_with_one_line_before_prefect(tmp_path: Path, books: dict[str, Path]) -> None:
    cases = refusals(tmp_path, books)
    before = {p: tree(p) for p in tmp_path.iterdir() if p.is_dir()}
    for name, (args, says) in cases.items():
        code, _, lines, imported = uri(args, tmp_path)
        assert code == 2, (name, lines)
        assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], (name, lines)
        assert "prefect" not in imported and "lancedb" not in imported, (name, imported)
    assert not (tmp_path / "ws").exists()
    assert {p: tree(p) for p in before} == before  # nothing written anywhere
    assert not (tmp_path / "runs").exists()


def test_debug_shows_the_traceback(tmp_path: Path, books: dict[str, Path]) -> None:
    args = ["run", "tictactoe", "--book", str(books["empty"]), "--workspace", str(tmp_path / "ws")]
    for how, env in ((["--debug"], {}), ([], {"URI_DEBUG": "1"})):
        code, _, lines, _ = uri([*how, *args], tmp_path, **env)
        assert code == 2 and lines[0] == "Traceback (most recent call last):" and "BookError" in "\n".join(lines)
        assert lines[-1].startswith("error: ") and "the file is empty" in lines[-1]


def test_help_imports_no_heavy_library(tmp_path: Path) -> None:
    code, out, _, imported = uri(["--help"], tmp_path)
    assert code == 0 and "understand" in out and "evaluate" in out
    assert imported == set()


def test_an_exact_evaluation_needs_no_llm_client_server_or_torch(tmp_path: Path) -> None:
    code, out, lines, imported = uri(["evaluate", "tictactoe", "--policy", "minimax", "--opponent", "random",
                                      "--exact", "--json"], tmp_path)
    assert code == 0, lines
    result = json.loads(out)
    assert result["exact"] and result["loss"] == 0.0 and result["win"] > 0.9
    assert imported == set()


def test_estimate_of_a_simulated_run_needs_no_llm_client(tmp_path: Path) -> None:
    code, out, lines, imported = uri(["estimate", "tictactoe", "--preset", "tiny", "--json"], tmp_path)
    assert code == 0, lines
    assert {r["role"] for r in json.loads(out)["roles"]} >= {"extract", "policy"}
    assert imported == set()


def test_knowledge_reads_the_store_only(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    claim(ws, book_record("tictactoe", None))
    store = Store(ws)
    store.start_understanding([Segment(id="s1", book="tictactoe.md", position=0, text="t", source="tictactoe.md:1")])
    piece = Knowledge(id="k1", kind="policy", round=0, title="take the centre", code="...", segment_ids=["s1"])
    store.put_round("policy", 0, [piece], np.ones((1, 4), np.float32))
    code, out, lines, imported = uri(["knowledge", "tictactoe", "--workspace", str(ws), "--json"], tmp_path)
    assert code == 0, lines
    assert [p["id"] for p in json.loads(out)] == ["k1"]
    assert imported == {"lancedb"}
