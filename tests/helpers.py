"""Helpers of the tests that run uri as processes: a real Prefect server, uri commands and sim-server as children in
their own process groups, and readers of what a run left in its workspace (the ledger, the dataset, LanceDB)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from uri_core.sim.server import free_port

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a child: no URI_* or Prefect API variable leaks in from the caller."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("URI_", "PREFECT_API_"))}
    env.update(DO_NOT_TRACK="1", PREFECT_SERVER_ANALYTICS_ENABLED="false", LITELLM_LOCAL_MODEL_COST_MAP="True",
               HF_HUB_OFFLINE="1", PYTHONUNBUFFERED="1")
    env.update(extra)
    return env


def start(cmd: list[str], env: dict[str, str], log: Path, cwd: Path = ROOT) -> subprocess.Popen:
    """A child in its own session, so that stop() ends it with everything it started."""
    return subprocess.Popen(cmd, env=env, cwd=cwd, stdout=log.open("ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(proc: subprocess.Popen, grace_s: float = 15.0) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=grace_s)
        except ProcessLookupError:
            pass
    try:  # grandchildren that outlived the leader
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def wait_http(url: str, timeout_s: float, proc: subprocess.Popen | None = None, log: Path | None = None) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"{proc.args} exited with {proc.returncode}:\n{log.read_text()[-3000:] if log else ''}")
        try:
            with urllib.request.urlopen(url, timeout=2) as resp:
                if resp.status == 200:
                    return
        except urllib.error.HTTPError as err:
            if err.code == 401:  # up, and asking for a key
                return
        except OSError:
            pass
        time.sleep(0.5)
    raise TimeoutError(f"{url} did not answer in {timeout_s:.0f}s")


@contextmanager
def prefect_server(home: Path, **server_env: str) -> Iterator[tuple[str, dict[str, str]]]:
    """`prefect server start` on a free loopback port with its own PREFECT_HOME (and `server_env`, such as
    PREFECT_API_DATABASE_CONNECTION_URL, for the server alone); yields (api url, child env)."""
    home.mkdir(parents=True, exist_ok=True)
    port = free_port()
    env = child_env(PREFECT_HOME=str(home))
    log = home / "server.log"
    proc = start([str(BIN / "prefect"), "server", "start", "--host", "127.0.0.1", "--port", str(port)],
                 {**env, **server_env}, log)
    url = f"http://127.0.0.1:{port}/api"
    try:
        wait_http(f"{url}/health", 120, proc, log)
        yield url, {**env, "PREFECT_API_URL": url}
    finally:
        stop(proc)


# ---------------------------------------------------------------- runs of the CLI, workspaces compared

def uri(args: list[str], env: dict[str, str], log: Path, timeout_s: float = 600) -> subprocess.CompletedProcess:
    with log.open("ab") as out:
        done = subprocess.run([str(BIN / "uri"), *args], env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                              timeout=timeout_s, start_new_session=True)
    if done.returncode != 0:
        raise AssertionError(f"uri {' '.join(args)} exited {done.returncode}:\n{log.read_text()[-4000:]}")
    return done


def cached_responses(workspace: Path, stage: str) -> int:
    """Validated answers the workspace's LLM cache holds for a stage (read-only, safe beside a writer)."""
    import sqlite3

    conn = sqlite3.connect(f"file:{workspace / 'llm_cache.sqlite'}?mode=ro", uri=True, timeout=30)
    try:
        return conn.execute("SELECT COUNT(*) FROM responses WHERE stage = ?", (stage,)).fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0
    finally:
        conn.close()


def ledger(workspace: Path, stage: str) -> dict[str, float]:
    """The usage ledger's totals for a stage: `calls` counts sends, `cache_hits` cache hits."""
    from uri_core.llm.cache import USAGE_FIELDS, ResponseCache

    rows = [r for r in ResponseCache(workspace / "llm_cache.sqlite").usage_rows() if r["stage"] == stage]
    return {f: sum(r[f] for r in rows) for f in USAGE_FIELDS}


def dataset_rows(workspace: Path) -> list[dict]:
    from uri_core.rehearse.dataset import read_dataset

    return read_dataset(workspace / "datasets" / "imaginary").to_pylist()


def lance_tables(workspace: Path) -> dict[str, list[dict]]:
    """Every LanceDB table, rows in a canonical order (vectors included)."""
    import json

    import lancedb

    db = lancedb.connect(str(workspace / "lancedb"))
    names = db.table_names() if hasattr(db, "table_names") else list(db.list_tables())
    out = {}
    for name in names:
        rows = db.open_table(name).to_arrow().to_pylist()
        out[name] = sorted(rows, key=lambda r: json.dumps({k: v for k, v in r.items() if k != "vector"},
                                                          sort_keys=True, default=str))
    return out


def same_tables(a: dict[str, list[dict]], b: dict[str, list[dict]], atol: float = 1e-5) -> bool:
    """Equal rows; vectors equal to `atol` (one embedding batch and another may round differently)."""
    import numpy as np

    if a.keys() != b.keys():
        return False
    for name in a:
        if len(a[name]) != len(b[name]):
            return False
        for x, y in zip(a[name], b[name], strict=True):
            if {k: v for k, v in x.items() if k != "vector"} != {k: v for k, v in y.items() if k != "vector"}:
                return False
            if ("vector" in x) and not np.allclose(np.asarray(x["vector"]), np.asarray(y["vector"]), atol=atol):
                return False
    return True


def duplicates(rows: list[dict], key: tuple[str, ...]) -> int:
    keys = [tuple(r[k] for k in key) for r in rows]
    return len(keys) - len(set(keys))


def resume_scenario(tmp: Path, latency_s: float = 0.25, kill_at: float = 0.5) -> dict:
    """Rehearse tictactoe (tiny, one batch of 8 trajectories) uninterrupted, and again SIGKILLed when the LLM
    cache holds `kill_at` of the batch's calls, then re-run: what the re-run sent, hit, and wrote."""
    import shutil

    env = child_env(PREFECT_HOME=str(tmp / "prefect-home"), URI_SIM__LATENCY_S=str(latency_s),
                    URI_REHEARSE__BATCH_SIZE="8")
    prep, ref, killed = tmp / "prep", tmp / "ref", tmp / "killed"
    common = ["tictactoe", "--preset", "tiny"]
    uri(["understand", *common, "--workspace", str(prep)], env, tmp / "prep.log")
    shutil.copytree(prep, ref)
    shutil.copytree(prep, killed)

    uri(["rehearse", *common, "--workspace", str(ref)], env, tmp / "ref.log")
    ref_calls = ledger(ref, "rehearse")["calls"]
    total = cached_responses(ref, "rehearse")

    log = tmp / "killed.log"
    proc = start([str(BIN / "uri"), "rehearse", *common, "--workspace", str(killed)], env, log)
    try:
        deadline = time.monotonic() + 300
        while cached_responses(killed, "rehearse") < kill_at * total:
            if proc.poll() is not None:
                raise AssertionError(f"the run ended before the kill point:\n{log.read_text()[-3000:]}")
            if time.monotonic() > deadline:
                raise TimeoutError(log.read_text()[-3000:])
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        stop(proc)
    done_at_kill = cached_responses(killed, "rehearse")
    before = ledger(killed, "rehearse")
    rerun_log = tmp / "rerun.log"
    uri(["rehearse", *common, "--workspace", str(killed)], env, rerun_log)
    after = ledger(killed, "rehearse")
    text = rerun_log.read_text()
    return {
        "ref_calls": ref_calls, "ref_responses": total, "done_at_kill": done_at_kill,
        "not_completed": total - done_at_kill, "rerun_calls": after["calls"] - before["calls"],
        "rerun_cache_hits": after["cache_hits"] - before["cache_hits"],
        "cached_tasks": re.findall(r"Task run '([^']+)' - Finished in state Cached", text),
        "completed_tasks": re.findall(r"Task run '([^']+)' - Finished in state Completed", text),
        "killed_log": log.read_text(), "rerun_log": text,
        "same_dataset": dataset_rows(ref) == dataset_rows(killed),
        "duplicated_records": duplicates(dataset_rows(killed), ("trajectory_id", "step")),
        "same_lancedb": lance_tables(ref) == lance_tables(killed),
        "lancedb_duplicates": {name: duplicates(rows, ("id",)) for name, rows in lance_tables(killed).items()
                               if rows and "id" in rows[0]},
    }


# ---------------------------------------------------------------- the simulated provider on a real wire

FAULTS = ("malformed", "exception", "rate_limit", "stall", "drop")


def fault_env(total: float) -> dict[str, str]:
    """`total` fault rate, split evenly over the five faults; stalls outlast the client's timeout."""
    env = {f"URI_SIM__{f.upper()}_RATE": f"{total / len(FAULTS):.4f}" for f in FAULTS}
    env.update(URI_SIM__STALL_S="8", URI_SIM__RETRY_AFTER_S="0.2")
    return env


def client_env(api_base: str, api_key: str = "sk-sim", **extra: str) -> dict[str, str]:
    """A uri process pointed at sim-server: model openai/sim-tictactoe, short timeouts and backoff."""
    return child_env(URI_MODEL="openai/sim-tictactoe", URI_API_BASE=api_base, OPENAI_API_KEY=api_key,
                     URI_TIMEOUT_S="4", URI_BACKOFF_BASE_S="0.1", URI_BACKOFF_MAX_S="1", URI_MAX_RETRIES="8",
                     **extra)


@contextmanager
def sim_server(tmp: Path, name: str, **env: str) -> Iterator[str]:
    """`uri sim-server` on a free loopback port; yields its api_base."""
    port = free_port()
    log = tmp / f"{name}.log"
    proc = start([str(BIN / "uri"), "sim-server", "--port", str(port), "--domain", "tictactoe"],
                 child_env(**env), log)
    try:
        wait_http(f"http://127.0.0.1:{port}/v1/models", 120, proc, log)
        yield f"http://127.0.0.1:{port}/v1"
    finally:
        stop(proc)
