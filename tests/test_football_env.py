"""The real GRF environment (needs gfootball, which `make setup-football` builds)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import require_installed

require_installed(("gfootball",), "gfootball", "setup-football")

import gymnasium  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from envs.football import ENV_ID, FootballDomain  # noqa: E402
from envs.football import state as S  # noqa: E402
from envs.football.rules import RuleBasedAI  # noqa: E402


@pytest.fixture(scope="module")
def env():
    e = gymnasium.make(ENV_ID, scenario="11_vs_11_stochastic", difficulty=0.05, max_steps=60).unwrapped
    yield e
    e.close()


def test_passes_the_gymnasium_checker(env):
    check_env(env, skip_render_check=True)


def test_observations_are_valid_imaginary_states(env):
    obs, info = env.reset(seed=3)
    assert obs.shape == (S.STATE_DIM,) and env.observation_space.contains(obs)
    assert S.canonical(info["state"]) == info["state"] and info["state"]["ball_zone"] == [10, 6]
    for _ in range(30):
        obs, reward, term, trunc, info = env.step(5)
        assert S.canonical(info["state"]) == info["state"]
    with pytest.raises(ValueError, match="0..18"):
        env.step(19)


def test_seeding_makes_a_match_reproducible(env):
    def run(seed):
        _, info = env.reset(seed=seed)
        ai, rng, trace = RuleBasedAI(), np.random.default_rng(0), []
        for _ in range(60):
            _, _, term, trunc, info = env.step(ai.act_raw(info["raw"], rng))
            trace.append((info["state"]["ball_zone"], info["raw"]["ball"].round(5).tolist()))
            if term or trunc:
                break
        return trace

    assert run(11) == run(11)


def test_the_match_seed_says_who_kicks_off(env):
    from envs.football.env import we_kick_off

    seeds = range(70049, 70069)
    assert 0 < sum(map(we_kick_off, seeds)) < len(seeds)  # both sides kick off some matches
    for seed in (next(s for s in seeds if we_kick_off(s)), next(s for s in seeds if not we_kick_off(s))):
        _, info = env.reset(seed=seed)
        ours, theirs = (min(abs(x) + abs(y) for x, y in info["raw"][team]) for team in ("left_team", "right_team"))
        assert (ours < theirs) == we_kick_off(seed), seed  # the kicking team stands at the centre spot


def test_custom_difficulty_reaches_the_engine():
    env = FootballDomain().make_env("paper-hard", max_steps=5)
    try:
        env.reset(seed=0)
        assert env._config.ScenarioConfig().right_team_difficulty == pytest.approx(0.25)
    finally:
        env.close()
    with pytest.raises(ValueError, match="built-in AI"):
        FootballDomain().make_env("minimax")


def test_override_hands_set_pieces_and_duels_to_the_rule_based_ai():
    from envs.football.rules import overrides, touched_last

    env = FootballDomain().make_env("paper-easy", max_steps=40, override=True)
    try:
        _, info = env.reset(seed=5)
        expected = last = 0
        for _ in range(40):
            last = touched_last(last, info["state"])
            expected += overrides(info["state"], last)
            _, _, term, trunc, info = env.step(0)  # idle, unless the rule-based AI takes over
            if term or trunc:
                break
        assert info["overridden"] == expected > 0     # the kick-off at least is a set piece
        assert info["outcome"] in ("win", "draw", "loss") and trunc
    finally:
        env.close()


def test_an_override_predicate_replaces_b3_and_sees_each_state_once():
    seen = []

    def every_other_step(state, last_touch):
        assert last_touch in (0, 1, 2)
        seen.append(state)
        return len(seen) % 2 == 0

    env = FootballDomain().make_env("paper-easy", max_steps=12, override=every_other_step)
    try:
        _, info = env.reset(seed=5)
        states, played = [], []
        for _ in range(12):
            states.append(info["state"])
            _, _, term, trunc, info = env.step(0)
            played.append(info["action"])
        assert seen == states                       # the state each step acted on, once, in order
        assert info["overridden"] == 6              # the kick-off's set piece alone does not count
        # what GRF played: the idle asked for, and the rule-based AI's own actions where it took over
        assert played[0::2] == [0] * 6 and any(played[1::2]) and all(0 <= a < S.N_ACTIONS for a in played)
    finally:
        env.close()


def test_evaluate_football_reports_goal_difference_with_intervals():
    from envs.football.evaluate import evaluate_football

    r = evaluate_football("random", "paper-easy", games=2, workers=1, max_steps=30)
    assert r.games == 2 and r.win + r.draw + r.loss == pytest.approx(1.0)
    assert r.extra["steps_per_match"] == 30 and r.win_ci[0] <= r.win <= r.win_ci[1]
    assert r.extra["goal_diff_ci_low"] <= r.extra["goal_diff"] <= r.extra["goal_diff_ci_high"]
    assert [seed for seed, _, _ in r.scores] == [0, 1]  # each match's own score, for pooling and re-analysis
    assert sum(ours - theirs for _, ours, theirs in r.scores) / 2 == pytest.approx(r.extra["goal_diff"])
    with pytest.raises(ValueError, match="unknown level"):
        evaluate_football("random", "paper-impossible", games=1)


def test_play_one_hands_every_step_to_on_step():
    from envs.football.evaluate import play_one

    steps = []
    r = play_one("random", "paper-easy", 4, max_steps=15, on_step=lambda s, a, n: steps.append((s, a, n)))
    assert len(steps) == r["steps"] == 15
    assert all(nxt is state for (_, _, nxt), (state, _, _) in zip(steps[:-1], steps[1:], strict=True))  # one chain
    assert all(0 <= a < S.N_ACTIONS for _, a, _ in steps) and steps[-1][2]["score"] == [r["left"], r["right"]]


def _alive(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads a process's children from Linux /proc")
@pytest.mark.parametrize("command", [
    [str(Path(__file__).parents[1] / "benchmarks" / "football_eval.py"), "--games", "4", "--levels", "paper-easy",
     "--players", "random"],
    ["-m", "flows.cli", "evaluate", "football", "--policy", "random", "--level", "paper-easy", "--games", "4"],
], ids=["football_eval", "uri-evaluate"])
def test_a_terminated_evaluation_ends_its_match_workers_too(command):
    proc = subprocess.Popen([sys.executable, *command], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    deadline, pids = time.monotonic() + 120, []
    while time.monotonic() < deadline and len(pids) < 2 and proc.poll() is None:
        pids = [int(p) for p in children.read_text().split()]
        time.sleep(0.2)
    time.sleep(3)  # the workers are into their first match
    assert len(pids) >= 2 and all(_alive(p) for p in pids)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.2)
    assert not [p for p in pids if _alive(p)]  # a full match lasts far longer than this wait
