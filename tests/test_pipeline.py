"""The whole job on the tiny preset: understand, rehearse, introspect, evaluate (one shared run)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from uri_core.domain import load_domain
from uri_core.llm.cache import ResponseCache
from uri_core.rehearse.dataset import read_dataset, to_mdp_dataset
from uri_core.schemas import KINDS
from uri_core.store import Store

pytestmark = pytest.mark.slow

ROW_KEYS = {"policy", "opponent", "win", "draw", "loss", "net", "games", "exact"}
STAGE_KEYS = {"calls", "cache_hits", "tokens", "seconds"}


@pytest.fixture(scope="module")
def summary(tiny_run: dict[str, Any]) -> dict[str, Any]:
    assert tiny_run["returncode"] == 0, tiny_run["stderr"][-4000:]
    return json.loads((tiny_run["workspace"] / "reports" / "summary.json").read_text())


def test_summary_has_the_evaluation_table(summary: dict[str, Any]) -> None:
    rows = summary["evaluation"]
    assert rows and all(set(r) >= ROW_KEYS for r in rows)
    for r in rows:
        assert r["win"] + r["draw"] + r["loss"] == pytest.approx(1.0, abs=1e-3)
        assert r["net"] == pytest.approx(r["win"] - r["loss"], abs=1e-3)
        assert isinstance(r["exact"], bool) and (r["exact"] or r["games"] > 0)
    assert {r["opponent"] for r in rows} == set(load_domain("tictactoe").opponents())
    assert any(r["policy"].startswith("uri") for r in rows) and any("behaviour" in r["policy"] for r in rows)


def test_the_estimate_is_within_twenty_percent_of_the_run(summary: dict[str, Any]) -> None:
    """Calls, prompt and completion tokens per (stage, role) of the tiny run against uri estimate's, for every
    role the run called at least 30 times (a handful of calls, scope's 4, is no measure of a ratio)."""
    rows = summary["estimate_vs_actual"]
    assert {(r["stage"], r["role"]) for r in rows} >= {("rehearse", "policy"), ("evaluate", "agent"),
                                                      ("evaluate", "policy")}
    checked = [r for r in rows if r["calls"] >= 30]
    assert len(checked) >= 5
    for r in checked:
        for field in ("calls", "prompt_tokens", "completion_tokens"):
            assert 0.8 <= r[f"{field}_ratio"] <= 1.2, (r["stage"], r["role"], field, r)


def test_summary_has_every_stages_figures(summary: dict[str, Any], tiny_run: dict[str, Any]) -> None:
    stages = summary["stages"]
    assert set(stages) == {"understand", "rehearse", "introspect", "evaluate"}
    for name, figures in stages.items():
        assert set(figures) >= STAGE_KEYS, name
        assert figures["seconds"] > 0
    for name in ("understand", "rehearse"):
        assert stages[name]["calls"] > 0 and stages[name]["tokens"] > 0
    assert stages["understand"]["segments"] == 18
    assert stages["rehearse"]["trajectories"] == 8 and 0 < stages["rehearse"]["valid_fraction"] <= 1
    usage = ResponseCache(tiny_run["workspace"] / "llm_cache.sqlite").usage_rows()
    assert sum(u["calls"] for u in usage if u["stage"] == "understand") == stages["understand"]["calls"]


def test_workspace_holds_traced_knowledge_data_and_reports(summary: dict[str, Any], tiny_run: dict[str, Any]) -> None:
    ws: Path = tiny_run["workspace"]
    store = Store(ws)
    pieces = store.knowledge()
    assert {p.kind for p in pieces} == set(KINDS)
    for p in pieces:
        assert store.trace(p.id)[1], f"piece {p.id} has no book paragraph"
    table = read_dataset(ws / "datasets" / "imaginary")
    assert table.num_rows == summary["stages"]["rehearse"]["transitions"]
    ds = to_mdp_dataset(table)
    assert len(ds.episodes) == summary["stages"]["rehearse"]["trajectories_with_transitions"]
    for name in ("aggregation.png", "evaluation.png", "summary.md"):
        assert (ws / "reports" / name).stat().st_size > 0


def test_rehearse_run_again_reuses_its_batches(summary: dict[str, Any], tiny_run: dict[str, Any],
                                               prefect_harness: None) -> None:
    from flows.rehearse import rehearse_flow

    ws: Path = tiny_run["workspace"]
    cache = ResponseCache(ws / "llm_cache.sqlite")
    calls = sum(u["calls"] for u in cache.usage_rows() if u["stage"] == "rehearse")
    before = read_dataset(ws / "datasets" / "imaginary")
    again = rehearse_flow("tictactoe", preset="tiny", workspace=str(ws))
    after = read_dataset(ws / "datasets" / "imaginary")  # raises on a duplicate key
    assert after.equals(before) and again["transitions"] == before.num_rows
    assert sum(u["calls"] for u in cache.usage_rows() if u["stage"] == "rehearse") == calls
