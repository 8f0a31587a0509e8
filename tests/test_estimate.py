"""`uri estimate`: calls and tokens follow the preset, the book and the prompts; prices come from litellm."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uri_core.domain import load_domain
from uri_core.estimate import (
    ESTIMATED_ROLES,
    Assumptions,
    context_lengths,
    estimate,
    mean_episode_steps,
    play_random,
    resolve,
    side_by_side,
)
from uri_core.llm.pricing import price
from uri_core.rehearse.starts import start_states
from uri_core.settings import RoleModel, Settings

FIXED = Assumptions(episode_steps=3.5, grouped_share=0.5, reask_rate={r: 0.1 for r in ESTIMATED_ROLES})


def _by_role(est) -> dict:
    """The understanding's and the rehearsal's rows by role (evaluation's are _evaluation's)."""
    return {r.role: r for r in est.roles if r.stage != "evaluate"}


def _evaluation(est) -> dict:
    return {r.role: r for r in est.roles if r.stage == "evaluate"}


@pytest.fixture
def ttt():
    return load_domain("tictactoe")


class _OtherBook:
    """The Tic-Tac-Toe domain reading another book."""

    def __init__(self, domain, book: Path) -> None:
        self._domain, self._book = domain, book

    def book_path(self) -> Path:
        return self._book

    def __getattr__(self, name: str):
        return getattr(self._domain, name)


def test_context_lengths_are_a_distribution() -> None:
    for bound in (1, 2, 4):
        for q in (0.0, 0.3, 1.0):
            probs = context_lengths(bound, q)
            assert len(probs) == bound and math.isclose(sum(probs), 1.0)
    assert context_lengths(4, 1.0) == [1.0, 0.0, 0.0, 0.0]  # 'none' every time: one paragraph
    assert context_lengths(4, 0.0) == [0.0, 0.0, 0.0, 1.0]


def test_counts_follow_the_preset(clean_env: Path, ttt) -> None:
    tiny = estimate(Settings(preset="tiny"), ttt, FIXED)
    paper = estimate(Settings(preset="paper"), ttt, FIXED)
    t, p = _by_role(tiny), _by_role(paper)
    assert tiny.segments == 18 < paper.segments
    assert math.isclose(t["extract"].calls, 18 * 3 * 1.1, rel_tol=1e-6)  # one call per (segment, kind)
    assert math.isclose(p["extract"].calls, paper.segments * 3 * 1.1, rel_tol=1e-6)
    # tiny: 8 trajectories of min(H, 3.5) steps; paper: 1500
    assert math.isclose(t["policy"].calls, 8 * 3.5 * 1.1, rel_tol=1e-6)
    assert math.isclose(p["policy"].calls, 1500 * 3.5 * 1.1, rel_tol=1e-6)
    # reused over the horizon: every trajectory starts from the empty board and shares its instantiation
    assert math.isclose(p["instantiate"].calls, 1 * 3 * 1.1, rel_tol=1e-6)
    assert paper.aggregation_rounds > tiny.aggregation_rounds
    assert p["aggregate"].calls > 0
    # the tiny preset retrieves fewer pieces, so its instantiate prompt is shorter
    assert t["instantiate"].prompt_tokens / t["instantiate"].calls < p["instantiate"].prompt_tokens / p["instantiate"].calls


def test_sampled_starts_each_pay_their_own_instantiation(clean_env: Path, ttt) -> None:
    sampled = _by_role(estimate(Settings(preset="paper", rehearse={"sampled_starts": 1.0}), ttt, FIXED))
    starts = {tuple(s["board"]) for s in start_states(ttt, 1500, 0, 1.0)}
    assert 1000 < len(starts) < 1500  # 1,500 draws from 2,423 positions repeat some
    assert math.isclose(sampled["instantiate"].calls, len(starts) * 3 * 1.1, rel_tol=1e-6)


def test_horizon_and_reuse_cut_the_rollout(clean_env: Path, ttt) -> None:
    long = Assumptions(episode_steps=9.0, reask_rate={r: 0.1 for r in ESTIMATED_ROLES})
    base = _by_role(estimate(Settings(preset="tiny"), ttt, long))
    cut = _by_role(estimate(Settings(preset="tiny", rehearse={"horizon": 2, "instantiate_reuse": 1}), ttt, long))
    assert math.isclose(base["policy"].calls, 8 * 9 * 1.1, rel_tol=1e-6)
    assert math.isclose(cut["policy"].calls, 8 * 2 * 1.1, rel_tol=1e-6)
    assert math.isclose(cut["instantiate"].calls, (1 + 8 * 1) * 3 * 1.1, rel_tol=1e-6)  # the first one shared
    combined = _by_role(estimate(Settings(preset="tiny", rehearse={"dynamics_reward": True}), ttt, long))
    assert combined["reward"].calls == 0 and math.isclose(combined["dynamics"].calls, base["dynamics"].calls)
    assert combined["dynamics"].prompt_tokens > base["dynamics"].prompt_tokens  # it holds the reward's part too


def test_counts_follow_the_book(clean_env: Path, ttt, tmp_path: Path) -> None:
    book = tmp_path / "book.md"
    paragraph = "Take the centre first; it lies on four lines, more than any other cell. " * 4
    book.write_text("\n\n".join([paragraph] * 30), encoding="utf-8")
    settings = Settings(preset="paper")
    own = estimate(settings, ttt, FIXED)
    other = estimate(settings, _OtherBook(ttt, book), FIXED)
    assert other.segments == 30 != own.segments
    assert math.isclose(_by_role(other)["extract"].calls, 30 * 3 * 1.1, rel_tol=1e-6)
    per_call = _by_role(other)["extract"].prompt_tokens / _by_role(other)["extract"].calls
    assert per_call != pytest.approx(_by_role(own)["extract"].prompt_tokens / _by_role(own)["extract"].calls)


def test_tokens_come_from_the_filled_templates(clean_env: Path, ttt) -> None:
    one = Assumptions(episode_steps=3.5, none_rate=1.0, reask_rate={"extract": 0.0})
    four = Assumptions(episode_steps=3.5, none_rate=0.0, reask_rate={"extract": 0.0})
    short = _by_role(estimate(Settings(preset="tiny"), ttt, one))["extract"]
    long = _by_role(estimate(Settings(preset="tiny"), ttt, four))["extract"]
    assert short.calls == long.calls == 18 * 3
    assert long.prompt_tokens > short.prompt_tokens  # contexts of up to 4 paragraphs instead of 1
    assert short.prompt_tokens / short.calls > 200  # the template alone is hundreds of tokens


def test_cost_where_litellm_knows_the_price(clean_env: Path, ttt) -> None:
    mini = estimate(Settings(preset="tiny", model="openai/gpt-4o-mini"), ttt, FIXED)
    gpt4 = estimate(Settings(preset="tiny", model="openai/gpt-4o-mini",
                             models={"instantiate": RoleModel(model="openai/gpt-4o")}), ttt, FIXED)
    assert mini.total_cost_usd and mini.total_cost_usd > 0
    assert _by_role(gpt4)["instantiate"].cost_usd > _by_role(mini)["instantiate"].cost_usd
    assert _by_role(gpt4)["policy"].cost_usd == _by_role(mini)["policy"].cost_usd
    unknown = estimate(Settings(preset="tiny", model="hosted_vllm/my-model"), ttt, FIXED)
    assert unknown.total_cost_usd is None and all(r.cost_usd is None for r in unknown.roles)
    assert estimate(Settings(preset="tiny"), ttt, FIXED).total_cost_usd == 0.0  # sim/
    assert price("openai/gpt-4o-mini").input_per_token > 0
    assert price("local/smollm2").output_per_token == 0.0


def test_episode_length_is_measured_from_the_game(ttt) -> None:
    steps = mean_episode_steps(ttt, horizon=10, seed=0, episodes=100)
    assert 3.0 <= steps <= 5.0  # the learner moves first: 3 to 5 moves a game
    assert mean_episode_steps(ttt, horizon=2, seed=0, episodes=20) == 2.0


def test_side_by_side_sums_usage_per_role(clean_env: Path, ttt) -> None:
    est = estimate(Settings(preset="tiny"), ttt, FIXED)
    usage = [{"stage": "understand", "role": "extract", "model": "sim/tictactoe", "calls": 30, "prompt_tokens": 900,
              "completion_tokens": 100, "cost": 0.0},
             {"stage": "understand", "role": "extract", "model": "other", "calls": 6, "prompt_tokens": 100,
              "completion_tokens": 10, "cost": 0.0},
             {"stage": "evaluate", "role": "policy", "model": "sim/tictactoe", "calls": 99, "prompt_tokens": 9,
              "completion_tokens": 9, "cost": 0.0}]
    rows = {(r["stage"], r["role"]): r for r in side_by_side(est, usage)}
    extract = rows[("understand", "extract")]
    assert extract["calls"] == 36 and extract["prompt_tokens"] == 1000
    assert extract["calls_ratio"] == pytest.approx(extract["calls_est"] / 36, abs=1e-3)
    assert rows[("rehearse", "policy")]["calls"] == 0 and rows[("rehearse", "policy")]["calls_ratio"] is None
    assert rows[("evaluate", "policy")]["calls"] == 99  # the behaviour policy's moves, its own row
    assert rows[("understand", "aggregate")]["calls_ratio"] == (1.0 if rows[("understand", "aggregate")][
        "calls_est"] == 0 else None)


def test_cli_estimate_json(clean_env: Path) -> None:
    from flows.cli import app

    result = CliRunner().invoke(app, ["estimate", "tictactoe", "--preset", "tiny", "--model", "openai/gpt-4o-mini",
                                      "--episode-steps", "3.5", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["preset"] == "tiny" and out["total_cost_usd"] > 0
    assert {r["role"] for r in out["roles"]} >= {"extract", "instantiate", "policy", "dynamics", "reward"}


def test_cli_estimate_bad_preset(clean_env: Path) -> None:
    from flows.cli import app

    result = CliRunner().invoke(app, ["estimate", "tictactoe", "--preset", "huge"])
    assert result.exit_code != 0 and "unknown preset 'huge'" in result.output


def test_cli_estimate_uses_the_games_own_preset(clean_env: Path) -> None:
    """football's paper preset rehearses 2,500 trajectories of 30 steps (75,000 transitions), not the generic
    1,500 of 10."""
    from flows.cli import app

    result = CliRunner().invoke(app, ["estimate", "football", "--preset", "paper", "--episode-steps", "30", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    policy = next(r for r in out["roles"] if r["role"] == "policy")
    assert out["preset"] == "football-paper" and policy["calls"] >= 75_000


def test_the_games_own_assumptions_under_the_callers(ttt) -> None:
    own = ttt.estimate_assumptions("demo")
    a = resolve(ttt, None, "demo")
    assert a.piece_tokens == own["piece_tokens"] and a.none_rate == own["none_rate"]
    mine = resolve(ttt, Assumptions(none_rate=0.9, reask_rate={"policy": 0.5}), "demo")
    assert mine.none_rate == 0.9 and mine.reask_rate["policy"] == 0.5
    assert mine.reask_rate["dynamics"] == own["reask_rate"]["dynamics"]  # the rest of the dict stays the game's
    assert mine.piece_tokens == own["piece_tokens"]


def test_evaluation_counts_the_llm_opponents_and_the_behaviour_policy(clean_env: Path, ttt) -> None:
    base = Assumptions(episode_steps=3.5, agent_sent_share=1.0, behaviour_sent_share=1.0,
                       reask_rate={r: 0.0 for r in ESTIMATED_ROLES})
    demo = _evaluation(estimate(Settings(preset="demo"), ttt, base))
    # two LLM opponents (llm-agent, llm-rag), each against 8 checkpoints and the behaviour policy, 100 games each
    per_game = demo["agent"].calls / (2 * 100 * (8 + 1))
    assert 2.5 < per_game < 4.5  # the opponent's moves in a game the learner opens
    only_random = _evaluation(estimate(Settings(preset="demo", evaluate={"opponents": ["random"]}), ttt, base))
    assert only_random["agent"].calls == 0
    assert demo["policy"].calls == pytest.approx(5 * only_random["policy"].calls)  # behaviour vs each opponent
    assert demo["instantiate"].calls == demo["policy"].calls > 0
    quiet = _evaluation(estimate(Settings(preset="demo", evaluate={"behaviour_games": 0}), ttt, base))
    assert quiet["policy"].calls == 0 and quiet["agent"].calls == pytest.approx(demo["agent"].calls * 8 / 9)
    rag_prompt = demo["agent"].prompt_tokens / demo["agent"].calls
    agent_only = _evaluation(estimate(Settings(preset="demo", evaluate={"opponents": ["llm-agent"]}), ttt, base))
    assert rag_prompt > agent_only["agent"].prompt_tokens / agent_only["agent"].calls  # RAG's passages


def test_answer_sizes_are_the_games_own(clean_env: Path, ttt) -> None:
    """A football dynamics answer writes its six key fields (the game completes the rest: a whole state would be
    hundreds of tokens); a Tic-Tac-Toe one its board."""
    football = load_domain("football")
    zero = Assumptions(episode_steps=5, thought_tokens={r: 0.0 for r in ("policy", "dynamics", "reward")})
    f = _by_role(estimate(Settings(preset="tiny"), football, zero))
    t = _by_role(estimate(Settings(preset="tiny"), ttt, zero))
    per_call = {name: est["dynamics"].completion_tokens / est["dynamics"].calls for name, est in (("f", f), ("t", t))}
    assert 30 < per_call["f"] < 150 and per_call["t"] < 40
    assert f["reward"].completion_tokens / f["reward"].calls < 20


def test_trajectories_from_sampled_starts_are_played_from_where_they_start(clean_env: Path, ttt) -> None:
    """A start drawn from the state space is played from there (the env starts where reset's options say), so
    its trajectory is what is left of the game, shorter than one from the empty board."""
    starts = ttt.sampled_states(50, 0)
    from_starts = play_random(ttt, 10, 0, episodes=50, starts=starts)[0]
    from_empty = play_random(ttt, 10, 0, episodes=50)[0]
    assert len(from_starts) == 50
    for start, n in zip(starts, from_starts, strict=True):
        assert n <= (sum(1 for v in start["board"] if v == 0) + 1) // 2  # X moves at most every other empty cell
    assert sum(from_starts) / 50 < sum(from_empty) / 50
    sampled = _by_role(estimate(Settings(preset="paper", rehearse={"sampled_starts": 1.0}), ttt))
    empty = _by_role(estimate(Settings(preset="paper"), ttt))
    assert sampled["policy"].calls < 0.8 * empty["policy"].calls
