"""Resume: SIGKILL the rehearsal half way through its rollout batch, re-run the same command."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import resume_scenario

pytestmark = pytest.mark.slow


def test_a_killed_rehearsal_resumes_with_only_the_missing_calls(tmp_path: Path) -> None:
    r = resume_scenario(tmp_path)
    assert r["ref_calls"] == r["ref_responses"]  # each send of a clean run leaves one cached answer
    assert 0 < r["done_at_kill"] < r["ref_responses"], r  # killed inside the batch
    assert "Finished in state Completed()" in r["killed_log"]
    assert "rollout batch 0 (0-7)' - Finished" not in r["killed_log"]

    assert r["rerun_calls"] == r["not_completed"], r  # only the calls that had not succeeded, none twice
    assert r["rerun_cache_hits"] > 0
    assert sorted(n.split(" (")[0] for n in r["cached_tasks"]) == ["scope dynamics", "scope policy", "scope reward"]
    assert "rollout batch 0 (0-7)" in r["completed_tasks"]

    assert r["same_dataset"] and r["duplicated_records"] == 0
    assert r["same_lancedb"] and not any(r["lancedb_duplicates"].values()), r["lancedb_duplicates"]
