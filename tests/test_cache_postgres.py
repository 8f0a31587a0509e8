"""The LLM cache on a PostgreSQL server (URI_LLM_CACHE=postgresql://...) beside the SQLite file: the same
answers, ledger and embeddings; one send per prompt across processes; nothing received lost to a kill."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import EchoAnswer, prompt
from helpers import BIN, ROOT, child_env, dataset_rows, start, stop

from uri_core.llm.cache import USAGE_FIELDS, ResponseCache
from uri_core.settings import Settings

KEY_A, KEY_B = "a" * 64, "b" * 64


@pytest.fixture(params=["sqlite", "postgres"])
def location(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return str(tmp_path / "cache.sqlite")
    return request.getfixturevalue("pg_database")


def test_both_backends_keep_answers_usage_and_embeddings_alike(location: str) -> None:
    writer, reader = ResponseCache(location), ResponseCache(location)
    assert reader.get(KEY_A) is None
    writer.put(KEY_A, model="m", stage="s", answer='{"x": 1}')
    writer.put(KEY_A, model="m", stage="s", answer='{"x": 2}')  # the first answer stays
    writer.add_usage("s", "policy", "m", calls=2, cost=0.1234567891)
    writer.flush()
    writer.add_usage("s", "policy", "m", calls=1, cache_hits=3)
    writer.put_embeddings({"e1": b"\x00\x01\xff"})
    assert reader.get(KEY_A) == '{"x": 1}' and reader.count() == 1
    assert writer.usage_rows() == reader.usage_rows()
    [row] = reader.usage_rows()
    assert (row["calls"], row["cache_hits"], row["cost"]) == (3, 3, pytest.approx(0.1234567891, abs=1e-12))
    assert set(row) == {"stage", "role", "model", *USAGE_FIELDS}
    assert reader.get_embeddings(["e1", "missing"]) == {"e1": b"\x00\x01\xff"}
    with pytest.raises(ValueError, match="unknown usage fields"):
        writer.add_usage("s", "policy", "m", bogus=1)
    writer.close()
    reader.close()


def test_a_postgres_claim_is_held_until_its_answer_is_committed_or_released(pg_database: str) -> None:
    one, two = ResponseCache(pg_database), ResponseCache(pg_database)
    assert one.claim(KEY_A) == one.claim(KEY_A) == (True, None)  # held by one's connection, however often asked
    assert two.claim(KEY_A) == (False, None)
    one.put(KEY_A, model="m", stage="s", answer="A")
    assert two.claim(KEY_A) == (False, None)  # the answer is not committed yet
    one.flush()
    assert two.claim(KEY_A) == (False, "A")  # committed: nothing left to send, nothing held
    assert one.claim(KEY_B) == (True, None) and two.claim(KEY_B) == (False, None)
    one.release(KEY_B)  # a failed send gives the key up without an answer
    assert two.claim(KEY_B) == (True, None) and one.claim(KEY_B) == (False, None)
    one.close()
    two.close()


def test_a_killed_holders_claims_go_with_its_connection(pg_database: str) -> None:
    code = ("import os, sys; from uri_core.llm.cache import ResponseCache\n"
            f"c = ResponseCache({pg_database!r}); assert c.claim({KEY_A!r})[0]; print('held', flush=True)\n"
            "sys.stdin.read()")
    holder = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "held"
        waiter = ResponseCache(pg_database)
        assert waiter.claim(KEY_A) == (False, None)
        holder.kill()
        holder.wait(timeout=30)
        deadline = time.monotonic() + 10
        while not waiter.claim(KEY_A)[0]:
            assert time.monotonic() < deadline, "the killed process's claim outlived it"
            time.sleep(0.05)
    finally:
        holder.kill()


def test_the_cache_setting_takes_a_path_or_a_postgres_url(tmp_path: Path) -> None:
    assert Settings(home=tmp_path).llm_cache_location == str(tmp_path.resolve() / "llm_cache.sqlite")
    url = "postgresql://uri@db.example:5432/uri"
    assert Settings(llm_cache=url).llm_cache_location == url
    with pytest.raises(ValueError, match="s3:// is not supported"):
        Settings(llm_cache="s3://bucket/cache")


def test_two_gateways_on_one_postgres_cache_send_each_prompt_once(make_gateway: Any, pg_database: str) -> None:
    """Two gateways, each with its own connection as two processes would have, ask the same 24 prompts at
    once: one of them sends each, the other waits for its answer."""
    settings = dict(llm_cache=pg_database, concurrency=6, sim={"latency_s": 0.05})
    one, two = make_gateway("one", **settings), make_gateway("two", **settings)
    assert one.cache is not two.cache

    def ask(gw: Any, i: int) -> Any:
        return gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=EchoAnswer)

    async def both() -> list[Any]:
        return await asyncio.gather(*(ask(gw, i) for i in range(24) for gw in (one, two)))

    answers = one.run(both())
    assert [a.value for a in answers[0::2]] == [a.value for a in answers[1::2]]
    for gw in (one, two):
        gw.cache.close()
    reader = ResponseCache(pg_database)
    rows = reader.usage_rows()
    assert sum(r["calls"] for r in rows) == 24 and sum(r["cache_hits"] for r in rows) == 24
    assert reader.count() == 24
    reader.close()


CHILD = """
import sys
sys.path.insert(0, {tests!r})
from conftest import EchoAnswer, EchoResponder, prompt
from uri_core.llm.gateway import Gateway
from uri_core.sim.engine import SimEngine
from uri_core.settings import Settings

SimEngine.responder = lambda self, domain: EchoResponder()
gw = Gateway(Settings(home={home!r}, llm_cache={url!r}, concurrency=4, sim={{"latency_s": 0.3}}), "toy")
received = open({out!r}, "a", buffering=1)

async def one(i):
    a = await gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=EchoAnswer)
    received.write(f"{{i}} {{a.value.value}}\\n")

async def every():
    import asyncio
    await asyncio.gather(*(one(i) for i in range({n})))

gw.run(every())
"""


@pytest.mark.slow
def test_a_process_killed_mid_batch_loses_no_answer_it_had_received(make_gateway: Any, pg_database: str,
                                                                   tmp_path: Path) -> None:
    n = 48
    log, out = tmp_path / "child.log", tmp_path / "received.txt"
    out.touch()
    code = CHILD.format(tests=str(ROOT / "tests"), home=str(tmp_path / "child"), url=pg_database, n=n, out=str(out))
    proc = start([sys.executable, "-c", code], child_env(PYTHONPATH=str(ROOT)), log, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while len(out.read_text().splitlines()) < 12:
            assert proc.poll() is None, log.read_text()[-3000:]
            assert time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        stop(proc)
    received = dict(line.split() for line in out.read_text().splitlines() if line.strip())
    stored = ResponseCache(pg_database).count()
    assert len(received) <= stored < n  # killed in the middle, every answer it had received kept

    rerun = make_gateway("rerun", llm_cache=pg_database, concurrency=4, sim={"latency_s": 0.0})
    answers = rerun.gather(rerun.acomplete(stage="resume", role="policy", messages=prompt(echo=str(i)),
                                           response_model=EchoAnswer) for i in range(n))
    assert all(str(answers[int(i)].value.value) == value for i, value in received.items())
    [row] = [r for r in rerun.usage() if r["stage"] == "resume"]
    assert (row["calls"], row["cache_hits"]) == (n - stored, stored)  # resume pays nothing twice


# ---------------------------------------------------------------- two pipelines on one cache

@pytest.mark.slow
def test_two_concurrent_pipelines_on_one_postgres_cache_pay_each_prompt_once(tiny_run: dict[str, Any],
                                                                            pg_database: str,
                                                                            tmp_path: Path) -> None:
    """Two `uri run` of the tiny preset, each in its own working directory and workspace, at once on one
    PostgreSQL cache: each gives the dataset of the single run on its own SQLite cache, and between them
    they send what that run sent."""
    assert tiny_run["returncode"] == 0, tiny_run["stderr"][-4000:]
    procs = []
    for name in ("a", "b"):
        cwd = tmp_path / name
        cwd.mkdir()
        env = child_env(PREFECT_HOME=str(cwd / "prefect-home"), PREFECT_LOCAL_STORAGE_PATH=str(cwd / "results"),
                        URI_LLM_CACHE=pg_database)
        log = cwd / "run.log"
        procs.append((start([str(BIN / "uri"), "run", "tictactoe", "--preset", "tiny", "--workspace",
                             str(cwd / "ws"), "--json"], env, log, cwd=cwd), log))
    try:
        for proc, log in procs:
            assert proc.wait(timeout=900) == 0, log.read_text()[-4000:]
    finally:
        for proc, _ in procs:
            stop(proc)

    reference = dataset_rows(tiny_run["workspace"])
    for name in ("a", "b"):
        assert dataset_rows(tmp_path / name / "ws") == reference, name
    single = ResponseCache(tiny_run["workspace"] / "llm_cache.sqlite")
    shared = ResponseCache(pg_database)
    assert shared.count() == single.count()
    for stage in ("understand", "rehearse"):
        alone, together = (sum(r["calls"] for r in c.usage_rows() if r["stage"] == stage) for c in (single, shared))
        assert together == alone > 0, stage
    summary = json.loads((tmp_path / "a" / "ws" / "reports" / "summary.json").read_text())
    assert summary["evaluation"] == json.loads((tiny_run["workspace"] / "reports" / "summary.json").read_text())["evaluation"]
