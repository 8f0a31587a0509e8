"""Bad input and misuse of the CLI: each a one-line error, a non-zero exit, and nothing half-written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from flows.cli import app


@pytest.fixture
def uri(clean_env: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """`uri ARGS` in-process: (exit code, stderr lines). No API key and no Prefect server leak in."""
    for key in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "PREFECT_API_URL"):
        monkeypatch.delenv(key, raising=False)

    def run(args: list[str]) -> tuple[int, list[str]]:
        result = CliRunner().invoke(app, args)
        assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), \
            result.exception
        return result.exit_code, [line for line in result.stderr.splitlines() if line.strip()]

    return run


def _one_line_error(done: tuple[int, list[str]]) -> str:
    code, lines = done
    assert code == 2, lines  # refused as bad input
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: "), lines[0]
    return lines[0]


def _tree(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*")) if path.exists() else []


def test_real_model_without_its_key_names_the_variable_before_any_work(uri, tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    done = uri(["run", "tictactoe", "--preset", "tiny", "--model", "openai/gpt-4o-mini", "--workspace", str(ws)])
    line = _one_line_error(done)
    assert "OPENAI_API_KEY" in line and "gpt-4o-mini" in line
    assert not ws.exists()


def test_unknown_model_and_unknown_domain(uri, tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    line = _one_line_error(uri(["rehearse", "tictactoe", "--preset", "tiny", "--model", "nosuchprovider/nomodel",
                                 "--workspace", str(ws)]))
    assert "unknown model 'nosuchprovider/nomodel'" in line
    line = _one_line_error(uri(["run", "chess", "--preset", "tiny", "--workspace", str(ws)]))
    assert "unknown domain 'chess'" in line and "tictactoe" in line
    assert not ws.exists()


def test_workspace_that_is_not_writable(uri, tmp_path: Path) -> None:
    blocker = tmp_path / "file.txt"
    blocker.write_text("a file, not a folder\n")
    line = _one_line_error(uri(["understand", "tictactoe", "--preset", "tiny", "--workspace",
                                 str(blocker / "ws")]))
    assert "not writable" in line and str(blocker / "ws") in line
    assert blocker.read_text() == "a file, not a folder\n"


def test_workspace_of_another_schema_version(uri, tmp_path: Path) -> None:
    from uri_core.store import SCHEMA_VERSION, Store

    ws = tmp_path / "old"
    Store(ws)
    meta = ws / "lancedb" / "meta.json"
    meta.write_text(json.dumps({"schema_version": SCHEMA_VERSION + 1}))
    before = _tree(ws)
    line = _one_line_error(uri(["run", "tictactoe", "--preset", "tiny", "--workspace", str(ws)]))
    assert f"schema version {SCHEMA_VERSION + 1}" in line and "new workspace" in line
    assert _tree(ws) == before


def test_book_path_that_does_not_exist(uri, tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    missing = tmp_path / "no-such-book.md"
    line = _one_line_error(uri(["understand", "tictactoe", "--preset", "tiny", "--book", str(missing),
                                 "--workspace", str(ws)]))
    assert str(missing) in line
    assert not ws.exists()
