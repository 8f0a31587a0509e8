"""The tables `uri` prints at the end of a run read whole in a log: off a terminal nothing is cut."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from flows.cli_output import emit, stdout_console, table

# Wider than rich's 80 columns off a terminal: the last column and the right border used to be cut.
ROWS = [{"opponent": name, "policy": "runs/tictactoe-demo-1a2b3c4d/models/ciql-0/policy_004000.pt",
         "net_win_rate": 0.932, "win": 0.95, "draw": 0.032, "loss": 0.018, "games": 500,
         "interval_95": "[+0.921, +0.943]", "method": "exact game-tree enumeration"}
        for name in ("random", "minimax", "minimax-noise")]


def _printed(capsys: pytest.CaptureFixture[str], obj: object) -> list[str]:
    emit(obj, as_json=False, title="evaluation")
    return capsys.readouterr().out.splitlines()


def test_a_wide_table_is_printed_whole_when_stdout_is_a_log(capsys: pytest.CaptureFixture[str]) -> None:
    lines = _printed(capsys, ROWS)
    body = [line for line in lines if line.startswith("│")]
    assert len(body) == len(ROWS)
    for line, row in zip(body, ROWS, strict=True):
        assert line.rstrip().endswith("│")
        for value in ("runs/tictactoe-demo-1a2b3c4d/models/ciql-0/policy_004000.pt", row["opponent"],
                      "exact game-tree enumeration", "[+0.921, +0.943]", "0.932"):
            assert value in line
    assert "…" not in "\n".join(lines)
    header = next(line for line in lines if line.startswith("┃"))
    for column in ROWS[0]:
        assert column in header
    assert max(map(len, lines)) > 80


def test_tables_inside_a_summary_are_whole_and_its_other_lines_kept(capsys: pytest.CaptureFixture[str]) -> None:
    lines = _printed(capsys, {"workspace": "runs/x", "evaluation": ROWS})
    assert lines[0] == "workspace: runs/x"
    assert sum("exact game-tree enumeration" in line for line in lines) == len(ROWS)
    assert all(line.rstrip().endswith(("│", "┃", "┓", "┩", "┘")) for line in lines[2:] if line.strip())


def test_a_narrow_table_keeps_the_default_width_off_a_terminal(capsys: pytest.CaptureFixture[str]) -> None:
    assert stdout_console([table([{"a": 1}])]).width == Console(file=io.StringIO()).width


def test_a_terminal_keeps_its_own_width_and_wraps(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "60")
    monkeypatch.setattr(Console, "is_terminal", property(lambda self: True))
    assert stdout_console([table(ROWS)]).width == 60
