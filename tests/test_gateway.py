"""The LLM gateway on the in-process simulated provider: re-asks, retries, the cache, the bound, usage."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EchoAnswer, prompt

from uri_core.errors import InvalidAnswerError, MissingCredentialsError, ProviderError
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import AnswerRejected
from uri_core.sim.engine import SimEngine
from uri_core.sim.request import count_tokens

TESTS = Path(__file__).parent


def usage_of(gateway, stage: str) -> dict:
    rows = [r for r in gateway.usage() if r["stage"] == stage]
    assert len(rows) == 1, rows
    return rows[0]


# ---------------------------------------------------------------- re-asks

def test_reask_quotes_the_validation_error_and_recovers(make_gateway):
    gw = make_gateway()
    answer = gw.complete(stage="s", role="policy", messages=prompt(incomplete="yes"), response_model=EchoAnswer)
    assert answer.valid and answer.attempts == 2
    assert "value" in answer.value.feedback and "Field required" in answer.value.feedback
    u = usage_of(gw, "s")
    assert (u["calls"], u["reasks"], u["valid_after_reask"], u["valid_first"]) == (2, 1, 1, 0)


def test_malformed_json_every_time_raises_a_typed_error_naming_stage_and_request(make_gateway):
    gw = make_gateway(sim={"malformed_rate": 1.0}, max_reasks=2)
    with pytest.raises(InvalidAnswerError) as info:
        gw.complete(stage="extract-7", role="extract", messages=prompt("extract"), response_model=EchoAnswer)
    err = info.value
    assert err.stage == "extract-7" and len(err.request_key) == 64
    assert "[extract-7]" in str(err) and "not valid JSON" in str(err) and err.request_key[:12] in str(err)
    u = usage_of(gw, "extract-7")
    assert (u["calls"], u["reasks"], u["never_valid"]) == (3, 2, 1)


def test_truncated_answers_are_reasked_into_the_answers_of_a_clean_run(make_gateway):
    clean, faulty = make_gateway("clean"), make_gateway("faulty", sim={"malformed_rate": 0.5}, max_reasks=8)
    msgs = [prompt(echo=str(i)) for i in range(12)]
    want = [clean.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer).value for m in msgs]
    got = [faulty.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer).value for m in msgs]
    assert [(v.value, v.echo, v.attempt) for v in got] == [(v.value, v.echo, v.attempt) for v in want]
    assert usage_of(faulty, "s")["reasks"] > 0


def test_a_callers_rejection_forces_a_reask_that_quotes_it(make_gateway):
    gw = make_gateway()

    def check(value: EchoAnswer) -> None:
        if value.attempt == 0:
            raise AnswerRejected("illegal action 4: the cell is taken")

    answer = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, check=check)
    assert answer.valid and answer.attempts == 2 and answer.value.attempt == 1
    assert "the cell is taken" in answer.value.feedback


def test_an_answer_rejected_every_time_comes_back_marked_invalid(make_gateway):
    gw = make_gateway(max_reasks=1)

    def never(value: EchoAnswer) -> None:
        raise AnswerRejected("never right")

    answer = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, check=never)
    assert not answer.valid and answer.error == "never right" and answer.attempts == 2
    assert usage_of(gw, "s")["never_valid"] == 1


def test_format_errors_do_not_use_up_the_reasks_of_a_rejected_answer(make_gateway):
    """A cut answer is re-asked on its own budget: the game's rejections still get their max_reasks."""
    clean = make_gateway("clean", max_reasks=2)
    faulty = make_gateway("faulty", sim={"malformed_rate": 0.25}, max_reasks=2)

    def never(value: EchoAnswer) -> None:
        raise AnswerRejected("never right")

    msgs = [prompt(echo=str(i)) for i in range(12)]
    want = [clean.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer, check=never)
            for m in msgs]
    got = [faulty.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer, check=never)
           for m in msgs]
    assert {a.value.attempt for a in want} == {2}
    assert [a.value.attempt for a in got] == [a.value.attempt for a in want]
    assert sum(a.attempts for a in got) > sum(a.attempts for a in want)


# ---------------------------------------------------------------- retries

def test_transient_500s_are_retried_until_the_answer_comes(make_gateway):
    clean, faulty = make_gateway("clean"), make_gateway("faulty", sim={"exception_rate": 0.4}, max_retries=10)
    msgs = [prompt(echo=str(i)) for i in range(10)]
    want = [clean.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer).value for m in msgs]
    got = [faulty.complete(stage="s", role="policy", messages=m, response_model=EchoAnswer).value for m in msgs]
    assert got == want
    u = usage_of(faulty, "s")
    assert u["failures"] > 0 and u["calls"] == 10 + u["failures"]


def test_retries_are_bounded(make_gateway):
    gw = make_gateway(sim={"exception_rate": 1.0}, max_retries=3)
    with pytest.raises(ProviderError, match="after 4 tries"):
        gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer)
    assert usage_of(gw, "s")["calls"] == 4


def test_a_429_waits_at_least_its_retry_after(make_gateway):
    gw = make_gateway(sim={"rate_limit_rate": 1.0, "retry_after_s": 0.4}, max_retries=2, backoff_base_s=0.001)
    start = time.monotonic()
    with pytest.raises(ProviderError, match="RateLimitError"):
        gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer)
    assert time.monotonic() - start >= 0.8  # two waits of Retry-After, not the 1 ms backoff
    assert usage_of(gw, "s")["calls"] == 3


def test_missing_api_key_is_named_before_any_call(make_gateway, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    gw = make_gateway(models={"policy": {"model": "openai/gpt-4o-mini"}})
    gw.check_credentials(["extract"])  # sim needs none
    with pytest.raises(MissingCredentialsError, match="OPENAI_API_KEY") as info:
        gw.check_credentials(["extract", "policy"])
    assert info.value.stage == "policy"
    assert gw.usage() == []


def test_a_missing_key_of_a_common_provider_is_refused_without_importing_litellm():
    code = ("import os, sys\nos.environ.pop('ANTHROPIC_API_KEY', None); os.environ.pop('ANTHROPIC_AUTH_TOKEN', None)\n"
            "from uri_core.llm.credentials import check_credentials\nfrom uri_core.settings import Settings\n"
            "s = Settings(model='anthropic/claude-3-5-haiku-latest')\n"
            "try:\n    check_credentials(s, 'tictactoe', ['policy'])\nexcept Exception as e:\n    print(e)\n"
            "print('litellm' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout.split("\n")
    assert "needs ANTHROPIC_API_KEY or ANTHROPIC_AUTH_TOKEN" in out[0] and out[1] == "False"


# ---------------------------------------------------------------- cache

_CHILD = """
import json, sys
sys.path.insert(0, {tests!r})
from conftest import EchoAnswer, EchoResponder, prompt
from uri_core.llm.gateway import Gateway
from uri_core.sim.engine import SimEngine
from uri_core.settings import Settings
SimEngine.responder = lambda self, domain: EchoResponder()
gw = Gateway(Settings(), "toy")
a = gw.complete(stage=sys.argv[1], role="policy", messages=prompt(echo="shared"), response_model=EchoAnswer, seed=3)
print(json.dumps({{"value": a.value.model_dump(), "usage": gw.usage()}}))
"""


def _child(stage: str, env: dict[str, str], cwd: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD.format(tests=str(TESTS)), stage], env=env, cwd=cwd,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_repeated_request_hits_the_cache_across_processes(clean_env, tmp_path):
    env = {**os.environ, "URI_HOME": str(tmp_path / "ws")}
    first = _child("one", env, clean_env)
    # The second process's provider fails every call: it can only answer from the first one's cache.
    second = _child("two", {**env, "URI_SIM__EXCEPTION_RATE": "1.0", "URI_MAX_RETRIES": "0"}, clean_env)
    assert second["value"] == first["value"]
    row = {r["stage"]: r for r in second["usage"]}
    assert row["one"]["calls"] == 1 and row["one"]["cache_hits"] == 0
    assert row["two"]["calls"] == 0 and row["two"]["cache_hits"] == 1


def test_cache_keys_on_the_call_seed_and_use_cache_false_bypasses_it(make_gateway):
    gw = make_gateway()
    a = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, seed=1)
    b = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, seed=2)
    c = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, seed=1)
    d = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer, seed=1, use_cache=False)
    assert a.value != b.value and a.value == c.value == d.value
    u = usage_of(gw, "s")
    assert (u["calls"], u["cache_hits"]) == (3, 1)
    assert gw.cache.count() == 2


def test_gateways_with_different_sim_settings_answer_each_with_its_own(make_gateway):
    """Each gateway has its own simulator: a later one in the process changes neither the answers nor the
    cache keys of an earlier one, even on one shared cache."""
    def ask(gw, use_cache=True):
        return gw.complete(stage="s", role="policy", messages=prompt(echo="x"), response_model=EchoAnswer,
                           use_cache=use_cache)

    a = make_gateway("a", sim={"dynamics_error_rate": 0.1})
    first = ask(a).value
    b = make_gateway("b", sim={"dynamics_error_rate": 0.3}, seed=1)
    c = make_gateway("c", sim={"exception_rate": 1.0}, max_retries=0)
    assert ask(b).value.dynamics_error_rate == 0.3 and ask(b).value.value != first.value
    assert ask(a, use_cache=False).value == first  # a's own rates and seed, after b and c were made
    with pytest.raises(ProviderError, match="InternalServerError"):
        ask(c)  # c's faults are c's alone
    assert ask(a, use_cache=False).value == first
    shared = make_gateway("a", sim={"dynamics_error_rate": 0.3})  # a's cache, b's rates
    assert ask(shared).value.dynamics_error_rate == 0.3
    assert (usage_of(shared, "s")["cache_hits"], usage_of(shared, "s")["calls"]) == (0, 4)


def test_identical_requests_in_flight_together_are_sent_once(make_gateway):
    gw = make_gateway(sim={"latency_s": 0.02})
    answers = gw.gather(gw.acomplete(stage="s", role="policy", messages=prompt(echo="same"), response_model=EchoAnswer,
                                     seed=3) for _ in range(20))
    assert all(a.value == answers[0].value and a.valid for a in answers)
    u = usage_of(gw, "s")
    assert (u["calls"], u["cache_hits"], u["valid_first"]) == (1, 19, 20)
    failing = make_gateway("failing", sim={"latency_s": 0.02, "exception_rate": 1.0}, max_retries=1)
    errors = failing.gather((failing.acomplete(stage="s", role="policy", messages=prompt(echo="same"),
                                               response_model=EchoAnswer) for _ in range(5)), return_exceptions=True)
    assert all(isinstance(e, ProviderError) for e in errors)  # each caller hears of the one send's failure
    assert usage_of(failing, "s")["calls"] == 2  # one request, tried twice


# ---------------------------------------------------------------- the concurrency bound

def test_the_bound_holds_under_100_concurrent_calls(make_gateway, monkeypatch):
    live = {"now": 0, "peak": 0}
    original = SimEngine.answer

    async def counted(self, domain, messages, seed, max_tokens=None):
        live["now"] += 1
        live["peak"] = max(live["peak"], live["now"])
        try:
            return await original(self, domain, messages, seed, max_tokens)
        finally:
            live["now"] -= 1

    monkeypatch.setattr(SimEngine, "answer", counted)
    gw = make_gateway(concurrency=7, sim={"latency_s": 0.02})
    answers = gw.gather(gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)),
                                     response_model=EchoAnswer) for i in range(100))
    assert [a.value.echo for a in answers] == [str(i) for i in range(100)]
    assert live["peak"] == 7  # reached, never passed
    assert usage_of(gw, "s")["calls"] == 100


def test_requests_per_second_limit_spaces_the_starts(make_gateway):
    gw = make_gateway(requests_per_second=50.0)
    start = time.monotonic()
    gw.gather(gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=EchoAnswer)
              for i in range(11))
    assert time.monotonic() - start >= 0.19  # 10 gaps of 20 ms


# ---------------------------------------------------------------- usage

def test_the_usage_table_counts_right(make_gateway):
    gw = make_gateway()
    msgs = [prompt(echo=str(i)) for i in range(3)]
    for m in msgs:
        gw.complete(stage="a", role="policy", messages=m, response_model=EchoAnswer)
    again = gw.complete(stage="b", role="policy", messages=msgs[0], response_model=EchoAnswer)
    gw.complete(stage="b", role="reward", messages=prompt("reward", incomplete="1"), response_model=EchoAnswer)
    a, b_policy = usage_of(gw, "a"), [r for r in gw.usage() if (r["stage"], r["role"]) == ("b", "policy")][0]
    b_reward = [r for r in gw.usage() if (r["stage"], r["role"]) == ("b", "reward")][0]
    assert (a["calls"], a["cache_hits"], a["valid_first"], a["reasks"], a["failures"]) == (3, 0, 3, 0, 0)
    assert a["prompt_tokens"] == sum(count_tokens(m["content"]) for p in msgs for m in p)
    assert (b_policy["calls"], b_policy["cache_hits"], b_policy["valid_first"]) == (0, 1, 1)
    assert (b_reward["calls"], b_reward["reasks"], b_reward["valid_after_reask"]) == (2, 1, 1)
    assert again.value.echo == "0" and a["model"] == "sim/toy"
    # the ledger lives in the workspace: a new gateway on it reads the same table
    assert make_gateway().usage() == gw.usage()


def test_a_failed_batch_has_its_usage_on_disk_when_it_ends(make_gateway):
    gw = make_gateway()

    async def two_calls_then_crash() -> None:
        await asyncio.gather(*(gw.acomplete(stage="batch", role="policy", messages=prompt(echo=str(i)),
                                            response_model=EchoAnswer) for i in range(2)))
        raise RuntimeError("the task died after its calls")

    with pytest.raises(RuntimeError, match="died after its calls"):
        gw.run(two_calls_then_crash())
    # a fresh reader (another process, or the rerun) sees what the crashed batch spent
    reader = ResponseCache(gw.cache.location)
    rows = [r for r in reader.usage_rows() if r["stage"] == "batch"]
    assert [(r["calls"], r["valid_first"]) for r in rows] == [(2, 2)]
    assert reader.count() == 2  # and its answers (written in one transaction with the counts)


# ---------------------------------------------------------------- secrets

def test_a_fake_api_key_appears_in_no_workspace_file(make_gateway, monkeypatch, tmp_path):
    secret = "sk-test-3f9c2e7a1b5d4c8e9f0a"
    monkeypatch.setenv("OPENAI_API_KEY", secret)
    gw = make_gateway("ws", sim={"malformed_rate": 0.3, "exception_rate": 0.2}, max_reasks=5, max_retries=8)
    gw.gather(gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=EchoAnswer)
              for i in range(20))
    gw.cache.close()
    files = [p for p in (tmp_path / "ws").rglob("*") if p.is_file()]
    assert files
    for path in files:
        assert secret.encode() not in path.read_bytes(), path


# ---------------------------------------------------------------- uri doctor

def test_doctor_reports_versions_and_which_roles_answer(clean_env, echo_sim, tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from flows.cli import app

    monkeypatch.setenv("URI_HOME", str(tmp_path / "ws"))
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("URI_MODELS__REWARD__MODEL", "openai/gpt-4o-mini")
    result = CliRunner().invoke(app, ["doctor", "--json", "--domain", "toy", "--no-embedding"])
    report = json.loads(result.stdout)
    assert result.exit_code == 1  # one role cannot answer
    assert {"python", "torch", "prefect", "d3rlpy", "litellm", "lancedb", "pyarrow", "gymnasium"} <= set(
        report["versions"])
    assert report["workspace"] == str(tmp_path / "ws")
    roles = {r["role"]: r for r in report["roles"]}
    assert roles["policy"]["model"] == "sim/toy" and roles["policy"]["answers"] is True
    assert roles["reward"]["answers"] is False and "OPENAI_API_KEY" in roles["reward"]["error"]
