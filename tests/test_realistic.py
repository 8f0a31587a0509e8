"""The simulated provider's realistic-answers mode: answers written as real models write them, read past where
the parser can, asked again (and counted) where it cannot, with the clean run's content in the end."""

from __future__ import annotations

import json
import random
from collections import Counter

import pytest
from conftest import prompt

from envs.football.sim import FootballResponder
from envs.tictactoe.sim import TicTacToeResponder
from uri_core.domain import InvalidState, load_domain
from uri_core.llm.gateway import parse_answer_extras
from uri_core.schemas import ExtractAnswer, RewardAnswer
from uri_core.settings import Settings, SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.sim.realistic import REFUSAL, draw, first_room, write
from uri_core.sim.settings import REALISTIC_DEVIATIONS, RealisticSettings

TOLERATED = ("think", "prose", "fence", "extra_key", "case")
EXTRACT = {"status": "knowledge", "thought": "a rule", "snippets": [{"title": "take the centre",
                                                                      "code": "if empty(4):\n    return 4"}]}


def only(deviation: str, **more: float) -> RealisticSettings:
    return RealisticSettings(**{deviation: 1.0, **more})


@pytest.mark.parametrize("deviation", TOLERATED)
def test_deviations_of_form_are_read_past(deviation: str) -> None:
    written = write(EXTRACT, "extract", {deviation}, random.Random(0), only(deviation), None, 4096)
    assert written.text != json.dumps(EXTRACT) and written.deviations == (deviation,)
    value, extras = parse_answer_extras(written.text, ExtractAnswer)
    assert value.model_dump() == ExtractAnswer.model_validate(EXTRACT).model_dump()
    assert set(extras) == ({"confidence"} if deviation == "extra_key" else set())


def test_case_leaves_the_simulators_own_record_alone() -> None:
    written = write({"thought": "t", "action": 4, "sim_fault": "action"}, "policy", {"case"}, random.Random(0),
                    only("case"), None, None)
    assert json.loads(written.text) == {"Thought": "T", "Action": 4, "sim_fault": "action"}


def test_all_deviations_of_form_at_once_are_read_past() -> None:
    drawn = set(TOLERATED)
    written = write(EXTRACT, "extract", drawn, random.Random(1), RealisticSettings(rate=1.0), None, 4096)
    assert "<think>" in written.text and "```json" in written.text and '"Status": "Knowledge"' in written.text
    assert parse_answer_extras(written.text, ExtractAnswer)[0].status == "knowledge"


def test_a_cut_answer_stops_at_the_first_ceiling_and_is_whole_with_twice_the_room() -> None:
    answer = {"thought": "x", "reward": 1.0}
    room = first_room("reward")
    cut = write(answer, "reward", {"cut"}, random.Random(2), only("cut"), None, room)
    assert cut.finish_reason == "length" and len(cut.text) == room * 4
    whole = write(answer, "reward", {"cut"}, random.Random(2), only("cut"), None, 2 * room)
    assert whole.finish_reason == "stop" and parse_answer_extras(whole.text, RewardAnswer)[0].reward == 1.0
    assert first_room("dynamics_reward") == first_room("dynamics")
    # a long answer (an instantiated code near the ceiling) is cut too, and whole with twice the room
    long = {"thought": "x", "code": "y" * (room * 4)}
    cut = write(long, "reward", {"cut"}, random.Random(3), only("cut"), None, room)
    whole = write(long, "reward", {"cut"}, random.Random(3), only("cut"), None, 2 * room)
    assert cut.finish_reason == "length" and whole.finish_reason == "stop"
    for seed in range(50):
        for size in (10, room, 3 * room):
            answer = {"thought": "x", "code": "y" * (size * 4)}
            assert write(answer, "reward", {"cut"}, random.Random(seed), only("cut"), None,
                         max(2 * room, 2 * size)).finish_reason == "stop"


def test_content_deviations_change_what_the_answer_says() -> None:
    refused = write(EXTRACT, "extract", {"refusal", "fence"}, random.Random(0), RealisticSettings(rate=1), None, None)
    assert refused.text == REFUSAL and refused.deviations == ("refusal",)
    with pytest.raises(ValueError):
        parse_answer_extras(refused.text, ExtractAnswer)
    scaled = write({"thought": "", "reward": 0.5}, "reward", {"reward_scale"}, random.Random(0),
                   only("reward_scale"), None, None)
    assert json.loads(scaled.text)["reward"] == 5.0 and scaled.content_deviated
    zero = write({"thought": "", "reward": 0}, "reward", {"reward_scale"}, random.Random(0), only("reward_scale"),
                 None, None)
    assert zero.deviations == () and not zero.content_deviated  # nothing to scale: no deviation


def test_tictactoe_slips_are_refused_by_the_game() -> None:
    domain = load_domain("tictactoe")
    state = {"board": [0] * 9, "player_turn": 1}
    nxt = {"board": [0, 0, 0, 0, 1, 0, 0, 0, 2], "player_turn": 1}
    domain.check_next_state(state, 4, nxt)
    shapes = set()
    for seed in range(20):
        slipped = TicTacToeResponder.slip_state(nxt, random.Random(seed))
        if isinstance(slipped["board"][0], list):
            shapes.add("rows")
            assert slipped["board"] == [[0, 0, 0], [0, 1, 0], [0, 0, 2]]
        else:
            shapes.add("marks")
            assert slipped["board"][4] == "X" and slipped["board"][8] == "O" and slipped["player_turn"] == "X"
        with pytest.raises(InvalidState):
            domain.check_next_state(state, 4, slipped)
    assert shapes == {"rows", "marks"}


def test_football_slips_write_a_zone_as_text_and_are_refused() -> None:
    from envs.football import state as S
    domain = load_domain("football")
    start = domain.initial_states(1, 0)[0]
    canon = S.canonical(start)
    places = set()
    for seed in range(12):
        slipped = FootballResponder.slip_state(canon, random.Random(seed))
        changed = [k for k in canon if slipped[k] != canon[k]]
        assert len(changed) == 1
        places.add(changed[0] == "ball_zone")
        text = slipped["ball_zone"] if changed[0] == "ball_zone" else slipped[changed[0]]["zone"]
        assert isinstance(text, str) and text.startswith("(") and "," in text
        with pytest.raises(InvalidState):
            S.canonical(slipped)
    assert places == {True, False}


def test_each_deviation_comes_at_its_rate() -> None:
    settings = RealisticSettings(rate=0.1, refusal=0.3)
    rng = random.Random(5)
    counts = Counter(d for _ in range(20000) for d in draw(settings, rng))
    assert set(counts) == set(REALISTIC_DEVIATIONS)
    for d in REALISTIC_DEVIATIONS:
        assert counts[d] / 20000 == pytest.approx(0.3 if d == "refusal" else 0.1, abs=0.012), d
    assert not RealisticSettings().on and draw(RealisticSettings(), rng) == set()


def test_the_mode_is_in_the_cache_key_only_when_on() -> None:
    off = SimSettings().answer_rates()
    assert not any(k.startswith("realistic") for k in off)
    on = SimSettings(realistic={"rate": 0.1}).answer_rates()
    assert on["realistic_cut"] == 0.1 and on["realistic_reward_factor"] == 10.0
    assert SimSettings(realistic={"rate": 0.1, "cut": 0.2}).answer_rates() != on
    assert Settings(sim={"realistic": {"think": 0.5}}).sim.realistic.rates()["think"] == 0.5


def test_a_rejected_content_deviation_keeps_the_clean_content(make_gateway, monkeypatch) -> None:
    """A reward on another scale is refused by the caller's range check; the answer asked again is the clean
    run's, not a new draw (the model corrects its form, not its mind)."""
    from uri_core.llm.gateway import AnswerRejected

    clean = make_gateway("clean")
    scaled = make_gateway("scaled", max_reasks=6,
                          sim={"realistic": {"reward_scale": 0.5, "reward_factor": 1000.0}})

    class Value(RewardAnswer):
        reward: float = 0.0

    def answer(gw, i):
        def check(a):
            if abs(a.reward) > 10**9:
                raise AnswerRejected(f"reward {a.reward} is outside the range [-1e9, 1e9]")
        return gw.complete(stage="s", role="reward", messages=prompt("reward", echo=str(i)), response_model=Value,
                           seed=3, check=check)

    # EchoResponder's answers hold no reward: give them one (the value drawn anew at each attempt)
    from conftest import EchoResponder
    original = EchoResponder.respond

    def with_reward(self, request, rng, sim):
        out = original(self, request, rng, sim)
        return {**out, "reward": float(out["value"])}

    monkeypatch.setattr(EchoResponder, "respond", with_reward)
    pairs = [(answer(clean, i), answer(scaled, i)) for i in range(20)]
    assert all(a.valid and b.valid for a, b in pairs)
    assert [a.value.reward for a, _ in pairs] == [b.value.reward for _, b in pairs]
    assert sum(b.attempts > 1 for _, b in pairs) >= 5 and scaled.usage()[0]["reasks"] >= 5


def test_refusals_and_cut_answers_are_asked_again_and_counted(make_gateway) -> None:
    from pydantic import BaseModel

    class Echo(BaseModel):
        value: int

    clean = make_gateway("clean").complete(stage="s", role="policy", messages=prompt(echo="c"), response_model=Echo,
                                           seed=1)
    cut = make_gateway("cut", sim={"realistic": {"cut": 1.0}})
    got = cut.complete(stage="s", role="policy", messages=prompt(echo="c"), response_model=Echo, seed=1)
    row = cut.usage()[0]
    assert got.valid and got.value.value == clean.value.value
    assert row["calls"] == 2 and row["failures"] == 1  # the cut reply, then the whole one with twice the room
    refusing = make_gateway("refusal", max_reasks=8, sim={"realistic": {"refusal": 0.5}})
    answers = [refusing.complete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=Echo,
                                 seed=1) for i in range(30)]
    row = refusing.usage()[0]
    assert all(a.valid for a in answers) and row["reasks"] > 5
    assert row["calls"] == 30 + row["reasks"]
    assert refusing.sim.engine.deviations["refusal"] == row["reasks"]


def test_the_engine_keeps_the_clean_answer_under_every_deviation_of_form() -> None:
    from conftest import EchoResponder

    realistic_settings = SimSettings(realistic={"rate": 1.0, "refusal": 0.0, "cut": 0.0})
    clean = SimEngine(SimSettings(), responders=game_responder)
    realistic = SimEngine(realistic_settings, responders=game_responder)
    for e in (clean, realistic):
        e._responders["toy"] = EchoResponder()
    msgs = prompt(echo="e")
    written = realistic.written("toy", msgs, 2, 1024)
    assert set(written.deviations) == set(TOLERATED)
    assert json.loads(clean.content("toy", msgs, 2))["value"] == json.loads(
        written.text.split("```json\n")[1].split("\n```")[0])["Value"]


@pytest.mark.slow
def test_tiny_run_with_every_deviation_at_ten_percent(tmp_path) -> None:
    """The whole tiny pipeline with every realistic deviation at 10%: it completes, and what was sent and what
    it cost is counted. Its evaluation plays four games a match, not ten: the LLM players' calls there are still
    asked again and cut."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {k: v for k, v in os.environ.items() if not k.startswith(("URI_", "PREFECT_"))}
    env |= {"PREFECT_HOME": str(tmp_path / "prefect-home"), "PREFECT_LOCAL_STORAGE_PATH": str(tmp_path / "storage"),
            "URI_SIM__REALISTIC__RATE": "0.1", "URI_EVALUATE__GAMES": "4", "URI_EVALUATE__BEHAVIOUR_GAMES": "4"}
    ws = tmp_path / "ws"
    uri = Path(sys.executable).with_name("uri")
    done = subprocess.run([str(uri), "run", "tictactoe", "--preset", "tiny", "--workspace", str(ws), "--json"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-4000:]
    summary = json.loads((ws / "reports" / "summary.json").read_text())
    sent = summary["sim_deviations"]
    assert all(sent.get(d, 0) > 0 for d in ("think", "prose", "fence", "extra_key", "case", "cut", "refusal")), sent
    calls = sum(s["calls"] for s in summary["stages"].values())
    assert 0.05 < sent["refusal"] / calls < 0.15 and 0.05 < sent["cut"] / calls < 0.15
    stages = summary["stages"]
    for name in ("understand", "rehearse", "evaluate"):
        assert stages[name]["reasks"] > 0 and stages[name]["failures"] > 0, name  # refusals asked again, cuts
    failures = sum(s["failures"] for s in stages.values())
    assert failures == sent["cut"]  # each cut answer is one failed call, asked again with more room
    assert stages["rehearse"]["transitions"] > 0 and stages["rehearse"]["valid_fraction"] > 0.5
    assert summary["evaluation"] and all(r["win"] + r["draw"] + r["loss"] == pytest.approx(1, abs=1e-3)
                                         for r in summary["evaluation"])
