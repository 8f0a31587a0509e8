"""Cost before a run: per role, the expected LLM calls, tokens and price of the pipeline's settings.

The call structure is the pipeline's own (uri_core.understand, uri_core.rehearse): extract = one call
per (segment, kind), its context growing by a paragraph until an answer "none" clears it; aggregate
= one call per group of N_agg similar pieces per round, until a round no longer shrinks the set;
scope = ceil(pieces / n_scope) per kind; rollout = per trajectory min(H, the game's episode length)
steps of one policy, one dynamics and one reward call (no reward call with rehearse.dynamics_reward),
and one instantiate call per kind every `instantiate_reuse` steps, the first one shared by the
trajectories that start from the same state. Prompt tokens come from the real templates filled with the game's
sim_info, its book's segments and an initial state. What the answers themselves decide (how often
a paragraph holds knowledge, how many pieces merge) is in Assumptions, stated and overridable.
"""

from __future__ import annotations

import json
import math
import random
from typing import Any

from pydantic import BaseModel, Field

from uri_core import prompts
from uri_core.domain import Domain
from uri_core.llm.pricing import count_prompt_tokens, price
from uri_core.rehearse.starts import start_states
from uri_core.schemas import KINDS
from uri_core.settings import Settings
from uri_core.understand.ingest import ingest

ESTIMATED_ROLES = ("extract", "aggregate", "scope", "instantiate", "policy", "dynamics", "reward")
STAGE_OF = {"extract": "understand", "aggregate": "understand", "scope": "rehearse", "instantiate": "rehearse",
            "policy": "rehearse", "dynamics": "rehearse", "reward": "rehearse"}


class Assumptions(BaseModel):
    """What the model's answers decide, as expected values (defaults from simulated Tic-Tac-Toe runs)."""

    none_rate: float = Field(0.5, ge=0, le=1, description="share of extract answers 'none' (context cleared)")
    pieces_per_segment: float = Field(0.25, ge=0, description="new distinct pieces per (segment, kind)")
    grouped_share: float = Field(0.5, ge=0, le=1, description="share of pieces falling in a group of N_agg")
    merged_out: float = Field(1.0, ge=0, description="pieces an aggregate answer returns")
    piece_chars: int = Field(300, ge=1, description="characters of one piece (title + code)")
    code_chars: int = Field(700, ge=1, description="characters of one instantiated code")
    reask_rate: float = Field(0.1, ge=0, description="re-asks per call")
    episode_steps: float | None = Field(None, ge=0, description="mean learner steps per game; None: measured")
    completion_tokens: dict[str, int] = Field(default_factory=lambda: {
        "extract": 120, "aggregate": 220, "scope": 40, "instantiate": 260, "policy": 50, "dynamics": 110,
        "reward": 40})


class RoleEstimate(BaseModel):
    role: str
    stage: str
    model: str
    calls: float
    prompt_tokens: float
    completion_tokens: float
    cost_usd: float | None = Field(description="None where litellm does not know the model's price")


class Estimate(BaseModel):
    domain: str
    preset: str
    segments: int
    pieces_per_kind: float
    pieces_after_aggregation: float
    aggregation_rounds: int
    episode_steps: float
    roles: list[RoleEstimate]
    total_calls: float
    total_tokens: float
    total_cost_usd: float | None
    assumptions: Assumptions


def context_lengths(bound: int, none_rate: float) -> list[float]:
    """P(context holds l paragraphs), l = 1..bound: an answer 'none' clears it, the oldest drops at bound."""
    probs, keep = [], 1.0
    for _ in range(1, bound):
        probs.append(keep * none_rate)
        keep *= 1 - none_rate
    probs.append(keep)
    return probs


def episode_lengths(domain: Domain, horizon: int, seed: int, episodes: int = 200) -> list[int]:
    """The learner's steps per game against the random opponent, playing uniformly, cut at horizon."""
    try:
        env = domain.make_env("random")
    except Exception:  # a game whose environment is not installed here: assume full-length trajectories
        return [horizon]
    rng = random.Random(seed)
    lengths = []
    for episode in range(episodes):
        _, info = env.reset(seed=seed + episode)
        steps = 0
        for _ in range(horizon):
            steps += 1
            legal = domain.legal_actions(info["state"]) if "state" in info else list(range(domain.n_actions))
            _, _, terminated, truncated, info = env.step(rng.choice(legal))
            if terminated or truncated:
                break
        lengths.append(steps)
    env.close()
    return lengths


def mean_episode_steps(domain: Domain, horizon: int, seed: int, episodes: int = 200) -> float:
    lengths = episode_lengths(domain, horizon, seed, episodes)
    return sum(lengths) / len(lengths)


def _pieces(n: int, chars: int) -> list[dict[str, Any]]:
    code = "x" * max(1, chars - 20)
    return [{"index": i, "title": f"piece {i}", "code": code} for i in range(n)]


def estimate(settings: Settings, domain: Domain, assumptions: Assumptions | None = None) -> Estimate:
    a = assumptions or Assumptions()
    u, rh = settings.understand, settings.rehearse
    info = domain.sim_info

    def model(role: str) -> str:
        return settings.role(role, domain.name).model or ""

    rows: dict[str, dict[str, float]] = {r: {"calls": 0.0, "prompt": 0.0} for r in ESTIMATED_ROLES}

    def add(role: str, calls: float, messages: list[dict[str, str]]) -> None:
        rows[role]["calls"] += calls
        rows[role]["prompt"] += calls * count_prompt_tokens(model(role), messages)

    # ---------------------------------------------------------------- understand: extract
    segments = ingest(domain.book_path(), max_chars=u.max_segment_chars)
    if u.max_segments is not None:
        segments = segments[:u.max_segments]
    bound = u.max_more_text + 1
    for kind in KINDS:
        for i in range(len(segments)):
            for length, p in enumerate(context_lengths(min(bound, i + 1), a.none_rate), start=1):
                context = segments[i + 1 - length:i + 1]
                add("extract", p, prompts.build("extract", info, kind, text="\n\n".join(s.text for s in context)))

    # ---------------------------------------------------------------- understand: aggregate rounds
    pieces = a.pieces_per_segment * len(segments)
    agg_msgs = {k: prompts.build("aggregate", info, k, pieces=_pieces(u.n_agg, a.piece_chars)) for k in KINDS}
    rounds = 0
    for _ in range(u.max_rounds):
        groups = math.floor(pieces * a.grouped_share / u.n_agg)
        if groups < 1:
            break
        after = pieces - groups * u.n_agg + groups * a.merged_out
        for kind in KINDS:
            add("aggregate", groups, agg_msgs[kind])
        rounds += 1
        if after >= pieces:
            break
        pieces = after

    # ---------------------------------------------------------------- rehearse: scope and rollouts
    chunks = math.ceil(pieces / rh.n_scope) if pieces else 0
    for kind in KINDS:
        add("scope", chunks, prompts.build("scope", info, kind, pieces=_pieces(rh.n_scope, a.piece_chars)))
    reuse = max(1, rh.instantiate_reuse)
    if a.episode_steps is not None:
        steps = min(float(rh.horizon), a.episode_steps)
        instantiations = math.ceil(steps / reuse)
    else:
        lengths = episode_lengths(domain, rh.horizon, settings.seed)
        steps = sum(lengths) / len(lengths)
        instantiations = sum(math.ceil(n / reuse) for n in lengths) / len(lengths)
    n_traj = rh.trajectories
    starts = len({json.dumps(s, sort_keys=True)
                  for s in start_states(domain, n_traj, settings.seed, rh.sampled_starts)})
    state = domain.initial_states(1, settings.seed)[0]
    text = domain.state_text(state)
    code = "x" * a.code_chars
    for kind in KINDS:
        ret = _pieces(min(rh.n_ret, max(1, math.ceil(pieces))), a.piece_chars)
        add("instantiate", starts + n_traj * (instantiations - 1),
            prompts.build("instantiate", info, kind, knowledge=[{k: p[k] for k in ("title", "code")} for p in ret],
                          observation=text, state_json=state))
    legal = domain.legal_actions(state)
    action = legal[0] if legal else 0
    add("policy", n_traj * steps, prompts.build("policy", info, "policy", knowledge=code, observation=text,
                                                state_json=state, legal_actions=legal))
    if rh.dynamics_reward:
        add("dynamics", n_traj * steps, prompts.build("dynamics_reward", info, "dynamics", knowledge=code,
                                                      reward_knowledge=code, observation=text, state_json=state,
                                                      action=action))
    else:
        add("dynamics", n_traj * steps, prompts.build("dynamics", info, "dynamics", knowledge=code,
                                                      observation=text, state_json=state, action=action))
        add("reward", n_traj * steps, prompts.build("reward", info, "reward", knowledge=code, observation=text,
                                                    state_json=state, action=action,
                                                    next_state_json=json.loads(json.dumps(state))))

    out: list[RoleEstimate] = []
    for role, row in rows.items():
        m = model(role)
        calls = row["calls"] * (1 + a.reask_rate)
        prompt_tokens = row["prompt"] * (1 + a.reask_rate)
        completion = calls * a.completion_tokens.get(role, 100)
        p = price(m)
        cost = None if p is None else prompt_tokens * p.input_per_token + completion * p.output_per_token
        out.append(RoleEstimate(role=role, stage=STAGE_OF[role], model=m, calls=round(calls, 1),
                                prompt_tokens=round(prompt_tokens), completion_tokens=round(completion),
                                cost_usd=None if cost is None else round(cost, 4)))
    costs = [r.cost_usd for r in out]
    return Estimate(
        domain=domain.name, preset=settings.preset, segments=len(segments),
        pieces_per_kind=round(a.pieces_per_segment * len(segments), 1), pieces_after_aggregation=round(pieces, 1),
        aggregation_rounds=rounds, episode_steps=round(steps, 2), roles=out,
        total_calls=round(sum(r.calls for r in out), 1),
        total_tokens=round(sum(r.prompt_tokens + r.completion_tokens for r in out)),
        total_cost_usd=None if any(c is None for c in costs) else round(sum(costs), 4),
        assumptions=a)


def side_by_side(est: Estimate, usage: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Estimate and actual per role, from a run's gateway usage rows (stage, role, model, calls, tokens...);
    only the rows of the stage the role is estimated for (evaluation's own calls are not in the estimate)."""
    actual: dict[str, dict[str, float]] = {}
    for row in usage:
        if row.get("stage") != STAGE_OF.get(row["role"]):
            continue
        acc = actual.setdefault(row["role"], {"calls": 0, "prompt_tokens": 0, "completion_tokens": 0, "cost": 0.0})
        for key in acc:
            acc[key] += row.get(key) or 0
    return [{"role": r.role, "calls_est": r.calls, "calls": actual.get(r.role, {}).get("calls", 0),
             "prompt_tokens_est": r.prompt_tokens, "prompt_tokens": actual.get(r.role, {}).get("prompt_tokens", 0),
             "completion_tokens_est": r.completion_tokens,
             "completion_tokens": actual.get(r.role, {}).get("completion_tokens", 0),
             "cost_est": r.cost_usd, "cost": actual.get(r.role, {}).get("cost", 0.0)} for r in est.roles]
