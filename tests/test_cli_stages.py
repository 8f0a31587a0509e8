"""The stage commands: `uri run --json` prints the summary; bad input fails with one clear line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from flows.cli import app

runner = CliRunner()


def invoke(*args: str) -> Any:
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_understand_with_a_missing_book_fails_before_any_work(clean_env: Path, tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    result = invoke("understand", "tictactoe", "--book", str(tmp_path / "nowhere.md"), "--workspace", str(ws))
    assert result.exit_code == 2
    assert "nowhere.md: no such file or folder" in result.output
    assert not ws.exists()


def test_knowledge_of_an_empty_workspace_says_what_to_run(clean_env: Path, tmp_path: Path) -> None:
    result = invoke("knowledge", "tictactoe", "--workspace", str(tmp_path / "ws"))
    assert result.exit_code == 1 and "uri understand tictactoe" in result.output


def test_unknown_domain_is_refused(clean_env: Path, tmp_path: Path) -> None:
    result = invoke("rehearse", "chess", "--workspace", str(tmp_path / "ws"))
    assert result.exit_code != 0 and "chess" in result.output


@pytest.mark.slow
def test_run_json_prints_the_summary_file(tiny_run: dict[str, Any]) -> None:
    assert tiny_run["returncode"] == 0, tiny_run["stderr"][-4000:]
    printed = json.loads(tiny_run["stdout"])
    assert printed == json.loads((tiny_run["workspace"] / "reports" / "summary.json").read_text())
    assert set(printed) >= {"evaluation", "stages", "workspace", "reports"}


@pytest.mark.slow
def test_knowledge_lists_and_traces_pieces(tiny_run: dict[str, Any], clean_env: Path) -> None:
    ws = str(tiny_run["workspace"])
    listed = invoke("knowledge", "tictactoe", "--preset", "tiny", "--workspace", ws, "--json")
    assert listed.exit_code == 0, listed.output
    pieces = json.loads(listed.stdout)
    assert {p["kind"] for p in pieces} == {"policy", "dynamics", "reward"}
    policy = invoke("knowledge", "tictactoe", "--preset", "tiny", "--workspace", ws, "--kind", "policy", "--json")
    assert {p["kind"] for p in json.loads(policy.stdout)} == {"policy"}
    traced = invoke("knowledge", "tictactoe", "--preset", "tiny", "--workspace", ws, "--trace", pieces[0]["id"],
                    "--json")
    found = json.loads(traced.stdout)
    assert found["pieces"][0]["id"] == pieces[0]["id"]
    assert {s["id"] for s in found["segments"]} == {i for p in found["pieces"] for i in p["segment_ids"]}
    assert all(s["source"].startswith("tictactoe.md:") for s in found["segments"])
    missing = invoke("knowledge", "tictactoe", "--preset", "tiny", "--workspace", ws, "--trace", "nope")
    assert missing.exit_code == 1 and "no knowledge piece with id 'nope'\n" in missing.output
