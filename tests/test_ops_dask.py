"""The task runner is a setting: the understanding stage on a local Dask cluster gives the threads' result."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import child_env, lance_tables, same_tables, uri

pytestmark = pytest.mark.slow


def test_understand_on_a_local_dask_cluster(tmp_path: Path) -> None:
    args = ["understand", "tictactoe", "--preset", "tiny", "--json"]
    env = child_env(PREFECT_HOME=str(tmp_path / "ph"))
    uri([*args, "--workspace", str(tmp_path / "threads")], env, tmp_path / "threads.log")
    log = tmp_path / "dask.log"
    uri([*args, "--workspace", str(tmp_path / "dask")], {**env, "URI_TASK_RUNNER": "dask"}, log)
    text = log.read_text()
    assert "LocalCluster" in text, text[-3000:]
    threads = json.loads((tmp_path / "threads" / "reports" / "understand.json").read_text())
    dask = json.loads((tmp_path / "dask" / "reports" / "understand.json").read_text())
    assert dask["counts"] == threads["counts"] and dask["segments"] == threads["segments"]
    assert same_tables(lance_tables(tmp_path / "dask"), lance_tables(tmp_path / "threads"))
