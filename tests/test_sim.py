"""The simulated provider frame: deterministic for a seed, faults at their rates, the ping role."""

from __future__ import annotations

import json
from collections import Counter

import pytest
from conftest import EchoResponder, prompt

from uri_core.settings import SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import FAULTS, SimEngine, SimFault
from uri_core.sim.request import parse_request, ping_messages


def engine(base_seed: int = 0, **sim) -> SimEngine:
    e = SimEngine(SimSettings(**sim), base_seed, responders=game_responder)
    e._responders["toy"] = EchoResponder()
    return e


def test_same_request_and_seed_give_the_same_answer_across_engines():
    msgs = prompt(echo="x")
    a, b = engine(), engine()
    assert a.answer_sync("toy", msgs, 4) == b.answer_sync("toy", msgs, 4) == a.answer_sync("toy", msgs, 4)
    values = {json.loads(engine().answer_sync("toy", msgs, s).text)["value"] for s in range(20)}
    assert len(values) == 20  # the call's seed matters
    assert engine(1).answer_sync("toy", msgs, 4) != a.answer_sync("toy", msgs, 4)  # so does the base seed
    assert engine().answer_sync("toy", prompt(echo="y"), 4) != a.answer_sync("toy", msgs, 4)


def test_answers_do_not_depend_on_faults_drawn_before():
    msgs = prompt(echo="z")
    clean = engine().content("toy", msgs, 1)
    faulty = engine(exception_rate=0.5)
    got = []
    for _ in range(20):
        try:
            got.append(faulty.answer_sync("toy", msgs, 1).text)
        except SimFault:
            pass
    assert got and set(got) == {clean}


def test_faults_come_at_their_rates_and_are_exclusive():
    rates = {"malformed_rate": 0.05, "exception_rate": 0.1, "rate_limit_rate": 0.05, "stall_rate": 0.05,
             "drop_rate": 0.05}
    e = engine(**rates)
    counts = Counter(e.draw_fault() for _ in range(20000))
    assert set(counts) == {None, *FAULTS}
    assert counts[None] / 20000 == pytest.approx(0.7, abs=0.02)
    assert counts["error"] / 20000 == pytest.approx(0.1, abs=0.01)
    assert counts["drop"] / 20000 == pytest.approx(0.05, abs=0.01)
    assert engine().draw_fault() is None


def test_malformed_answers_are_truncated_json_and_429s_carry_retry_after():
    bad = engine(malformed_rate=1.0).answer_sync("toy", prompt(), 0).text
    with pytest.raises(json.JSONDecodeError):
        json.loads(bad)
    with pytest.raises(SimFault) as info:
        engine(rate_limit_rate=1.0, retry_after_s=2.5).answer_sync("toy", prompt(), 0)
    assert info.value.status_code == 429 and info.value.retry_after == 2.5


def test_requests_are_read_from_heading_sections_and_feedback():
    msgs = prompt("dynamics", state_json='{"a": 1}', action="4")
    msgs += [{"role": "assistant", "content": "{}"},
             {"role": "user", "content": "<feedback>\nillegal action\n</feedback>\nAnswer again."}]
    req = parse_request(msgs, seed=3)
    assert req.role == "dynamics" and req.json("state_json") == {"a": 1} and req.sections["action"] == "4"
    assert req.feedback == "illegal action" and req.attempt == 1
    with pytest.raises(ValueError, match="# Task:"):
        parse_request([{"role": "user", "content": "hello"}])


def test_ping_is_answered_without_a_responder():
    assert json.loads(SimEngine(SimSettings(), responders=game_responder).answer_sync("no-such-game", ping_messages(), None).text) == {"ok": True}
