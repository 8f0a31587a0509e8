"""The pipeline against `uri sim-server` on loopback: 20% faults give the dataset of 0%; a 401 fails fast."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from helpers import client_env, dataset_rows, fault_env, lance_tables, ledger, sim_server, uri

pytestmark = pytest.mark.slow


def test_twenty_percent_faults_give_the_dataset_of_none(tmp_path: Path) -> None:
    tiny = ["tictactoe", "--preset", "tiny"]
    clean, faulty = tmp_path / "clean", tmp_path / "faulty"
    with sim_server(tmp_path, "server-0") as api_base:
        env = client_env(api_base, PREFECT_HOME=str(tmp_path / "ph"))
        uri(["understand", *tiny, "--workspace", str(clean)], env, tmp_path / "clean.log")
        uri(["rehearse", *tiny, "--workspace", str(clean)], env, tmp_path / "clean.log")
    with sim_server(tmp_path, "server-20", **fault_env(0.20)) as api_base:
        # the whole run under faults, its evaluation cut to two games a match (each LLM move a call, a stall
        # four seconds): what is compared is the data of understanding and rehearsal
        env = client_env(api_base, PREFECT_HOME=str(tmp_path / "ph"), URI_EVALUATE__GAMES="2",
                         URI_EVALUATE__BEHAVIOUR_GAMES="2")
        uri(["run", *tiny, "--workspace", str(faulty)], env, tmp_path / "faulty.log")
    assert (faulty / "reports" / "summary.json").is_file()
    assert ledger(faulty, "evaluate")["failures"] > 0  # the evaluation's LLM players met faults too

    assert dataset_rows(faulty) == dataset_rows(clean)
    assert lance_tables(faulty) == lance_tables(clean)
    hit = {stage: ledger(faulty, stage) for stage in ("understand", "rehearse")}
    assert all(u["failures"] > 0 for u in hit.values()), hit  # the faults happened and were retried
    assert ledger(clean, "rehearse")["failures"] == 0


def test_bad_credentials_fail_fast_without_retries(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    log = tmp_path / "client.log"
    with sim_server(tmp_path, "server-key", URI_SIM_SERVER_API_KEY="the-right-key") as api_base:
        env = client_env(api_base, api_key="a-wrong-key", PREFECT_HOME=str(tmp_path / "ph"))
        with pytest.raises(AssertionError, match="exited 1"):
            uri(["understand", "tictactoe", "--preset", "tiny", "--workspace", str(ws)], env, log)
    text = log.read_text()
    errors = [line for line in text.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "authentication failed" in errors[0], text[-3000:]
    assert not re.search(r"retry \d+ in|Retrying|AwaitingRetry", text), text[-3000:]
    usage = ledger(ws, "understand")
    assert usage["calls"] == usage["failures"] > 0  # each call sent once and refused
    assert not (ws / "knowledge").exists() and not list((ws / "lancedb").glob("knowledge*"))
