"""Cost before a run: per (stage, role), the expected LLM calls, tokens and price of the pipeline's settings.

The call structure is the pipeline's own (uri_core.understand, uri_core.rehearse, flows.evaluate):
- extract: one call per (segment, kind), its context growing by a paragraph until an answer "none" clears it;
- aggregate: one call per group of N_agg similar pieces per round, until a round no longer shrinks the set;
- scope: ceil(pieces / n_scope) per kind;
- rollout: per trajectory min(H, the game's episode length) steps of one policy, one dynamics and one reward
  call (no reward call with rehearse.dynamics_reward), and one instantiate call per kind every
  `instantiate_reuse` steps, the first one shared by the trajectories that start from the same state;
- evaluation: the LLM opponents (LLM-as-agent, LLM-RAG) make every one of their moves with an `agent` call,
  against each checkpoint and the behaviour policy; the behaviour policy makes each of its moves with an
  instantiate and a policy call, against every opponent.

Prompt tokens come from the real templates, rendered with the game's sim_info, its book's segments and states
of the game; completion tokens from the answer's JSON written with the game's own values (a next state, an
action, a reward) plus a thought, and from the knowledge's size for extraction, scopes and instantiated code.
What the model's answers decide (how many pieces a paragraph yields and how long they are, how long its
thoughts are, how often it is asked again, how often evaluation repeats a request already answered) is in
Assumptions: generic defaults, over which a game states its own per preset (Domain.estimate_assumptions,
measured on its simulated runs), under what the caller sets.
"""

from __future__ import annotations

import json
import math
import random
from typing import Any

import numpy as np
from pydantic import BaseModel, Field

from uri_core import prompts
from uri_core.domain import Domain, Opponent
from uri_core.llm.pricing import count_prompt_tokens, count_text_tokens, price
from uri_core.rehearse.starts import start_states
from uri_core.schemas import KINDS
from uri_core.settings import Settings
from uri_core.understand.ingest import ingest, spread

ESTIMATED = (("understand", "extract"), ("understand", "aggregate"), ("rehearse", "scope"),
             ("rehearse", "instantiate"), ("rehearse", "policy"), ("rehearse", "dynamics"), ("rehearse", "reward"),
             ("evaluate", "agent"), ("evaluate", "instantiate"), ("evaluate", "policy"))
ESTIMATED_ROLES = tuple(dict.fromkeys(role for _, role in ESTIMATED))
SAMPLE_STATES = 24  # states the per-call prompts are averaged over


def _per_kind(value: float) -> dict[str, float]:
    return {k: value for k in KINDS}


class Assumptions(BaseModel):
    """What the model's answers decide, as expected values."""

    none_rate: float = Field(0.5, ge=0, le=1, description="share of extract answers 'none' (context cleared)")
    pieces_per_segment: dict[str, float] = Field(default_factory=lambda: _per_kind(0.25),
                                                 description="distinct pieces per segment, per kind")
    grouped_share: float = Field(0.5, ge=0, le=1, description="share of pieces falling in a group of N_agg")
    merged_out: float = Field(1.0, ge=0, description="pieces an aggregate answer returns")
    piece_tokens: dict[str, float] = Field(default_factory=lambda: _per_kind(80.0),
                                           description="tokens of one piece as a prompt lists it (id, title, code)")
    code_share: float = Field(1.0, ge=0, description="tokens of an instantiated code per token of the pieces it "
                              "was composed from")
    extract_tokens: float = Field(120.0, ge=0, description="completion tokens of one extract answer")
    scope_tokens: float = Field(45.0, ge=0, description="completion tokens of one piece's scope")
    thought_tokens: dict[str, float] = Field(default_factory=lambda: {
        "aggregate": 40.0, "instantiate": 30.0, "policy": 20.0, "dynamics": 30.0, "reward": 20.0, "agent": 20.0},
        description="tokens of the thought an answer carries, per role")
    reask_rate: dict[str, float] = Field(default_factory=lambda: {r: 0.1 for r in ESTIMATED_ROLES},
                                         description="calls asked again per call, per role")
    agent_sent_share: float = Field(1.0, ge=0, le=1, description="share of the LLM opponents' requests sent: "
                                    "the checkpoints' matches play the same games where the checkpoints agree, "
                                    "and an answered request is answered from the cache")
    behaviour_sent_share: float = Field(1.0, ge=0, le=1, description="share of the behaviour policy's moves sent "
                                        "(the same state and seed in another match comes from the cache)")
    episode_steps: float | None = Field(None, ge=0, description="mean learner steps per game; None: measured")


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
    pieces_per_kind: dict[str, float]
    pieces_after_aggregation: dict[str, float]
    aggregation_rounds: int
    episode_steps: float
    checkpoints: int
    roles: list[RoleEstimate]
    total_calls: float
    total_tokens: float
    total_cost_usd: float | None
    assumptions: Assumptions


def resolve(domain: Domain, given: Assumptions | None, preset: str = "paper") -> Assumptions:
    """The defaults, under the game's own assumptions for the preset, under the fields the caller set."""
    base = Assumptions().model_dump()
    for key, value in domain.estimate_assumptions(preset).items():
        base[key] = {**base[key], **value} if isinstance(base.get(key), dict) else value
    if given is not None:
        for key in given.model_fields_set:
            value = getattr(given, key)
            base[key] = {**base[key], **value} if isinstance(base.get(key), dict) else value
    return Assumptions.model_validate(base)


def context_lengths(bound: int, none_rate: float) -> list[float]:
    """P(context holds l paragraphs), l = 1..bound: an answer 'none' clears it, the oldest drops at bound."""
    probs, keep = [], 1.0
    for _ in range(1, bound):
        probs.append(keep * none_rate)
        keep *= 1 - none_rate
    probs.append(keep)
    return probs


class _Counting(Opponent):
    """A uniform opponent that counts its moves."""

    name = "counting"

    def __init__(self, domain: Domain, seed: int) -> None:
        self.domain, self.moves, self.rng = domain, 0, random.Random(seed)

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        self.moves += 1
        return self.rng.choice(self.domain.legal_actions(state))


def _per_trajectory(lengths: list[int], reuse: int) -> tuple[float, float]:
    """(steps, instantiations) per trajectory, for trajectories of these lengths."""
    return sum(lengths) / len(lengths), sum(math.ceil(n / reuse) for n in lengths) / len(lengths)


def play_random(domain: Domain, horizon: int, seed: int, episodes: int = 200,
                starts: list[dict[str, Any]] | None = None) -> tuple[list[int], float, list[dict[str, Any]]]:
    """(learner steps per game, opponent moves per game, states the learner met) of uniform play against a
    uniform opponent, cut at horizon, from the game's start or, given `starts`, from those states in turn (an
    env that starts where `reset(options={"state": ...})` says); ([horizon], 0, []) for a game whose environment
    is not installed here, and ([], 0, []) where it cannot start from a given state."""
    opponent = _Counting(domain, seed)
    try:
        env = domain.make_env(opponent=opponent)
    except Exception:
        try:
            env = domain.make_env("random")
        except Exception:  # assume full-length trajectories
            return [horizon], 0.0, []
    rng = random.Random(seed)
    lengths, states = [], []
    for episode in range(episodes):
        start = starts[episode % len(starts)] if starts else None
        try:
            _, info = env.reset(seed=seed + episode, options=None if start is None else {"state": start})
        except (TypeError, ValueError):
            info = {}
        if start is not None and (info.get("state") is None or not np.array_equal(
                domain.state_vector(info["state"]), domain.state_vector(start))):
            env.close()
            return [], 0.0, []
        steps = 0
        for _ in range(horizon):
            steps += 1
            state = info.get("state")
            if state is not None and len(states) < 10 * SAMPLE_STATES:
                states.append(state)
            legal = domain.legal_actions(state) if state is not None else list(range(domain.n_actions))
            _, _, terminated, truncated, info = env.step(rng.choice(legal))
            if terminated or truncated:
                break
        lengths.append(steps)
    env.close()
    return lengths, opponent.moves / episodes, states


def episode_lengths(domain: Domain, horizon: int, seed: int, episodes: int = 200) -> list[int]:
    return play_random(domain, horizon, seed, episodes)[0]


def mean_episode_steps(domain: Domain, horizon: int, seed: int, episodes: int = 200) -> float:
    lengths = episode_lengths(domain, horizon, seed, episodes)
    return sum(lengths) / len(lengths)


def _pieces(n: int, tokens: float) -> list[dict[str, Any]]:
    """n pieces of about `tokens` tokens each as a prompt lists them."""
    skeleton = len(json.dumps({"id": "k0000000000", "title": "piece 0", "code": ""}))
    code = "x" * max(1, round(tokens * 4) - skeleton)
    return [{"id": f"k{i:010d}", "title": f"piece {i}", "code": code} for i in range(n)]


def _code(tokens: float) -> str:
    return "x" * max(1, round(tokens * 4))


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else 0.0


class _Sizes:
    """Tokens of the rendered prompts and of answers, averaged over the sample of states."""

    def __init__(self, settings: Settings, domain: Domain, states: list[dict[str, Any]]) -> None:
        self.settings, self.domain, self.states = settings, domain, states

    def model(self, role: str) -> str:
        return self.settings.role(role, self.domain.name).model or ""

    def prompt(self, role: str, build) -> float:
        return _mean([count_prompt_tokens(self.model(role), build(s)) for s in self.states])

    def text(self, role: str, text: str) -> float:
        return count_text_tokens(self.model(role), text)

    def answer(self, role: str, answer: dict[str, Any], thought_tokens: float) -> float:
        return self.text(role, json.dumps(answer, ensure_ascii=False)) + thought_tokens


def _opponent_kinds(domain: Domain, names: list[str], passages: list[str]) -> dict[str, int | None]:
    """The opponents that are LLM players: name -> passages they read per move (None: the LLM as agent)."""
    from uri_core.players import LLMAgentPlayer

    factories = domain.opponents()
    found: dict[str, int | None] = {}
    for name in names:
        try:
            factories[name]()
            continue  # it plays without a gateway: no LLM
        except (ValueError, TypeError):
            pass
        try:
            player = factories[name](gateway=object(), passages=passages, embedder=object())
        except Exception:
            continue
        if isinstance(player, LLMAgentPlayer):
            found[name] = player.top_k if player.passages is not None else None
    return found


def estimate(settings: Settings, domain: Domain, assumptions: Assumptions | None = None) -> Estimate:
    a = resolve(domain, assumptions, settings.preset)
    u, rh, ev = settings.understand, settings.rehearse, settings.evaluate
    info = domain.sim_info
    rows: dict[tuple[str, str], dict[str, float]] = {key: {"calls": 0.0, "prompt": 0.0, "completion": 0.0}
                                                     for key in ESTIMATED}

    def add(stage: str, role: str, calls: float, prompt_tokens: float, completion_tokens: float) -> None:
        row = rows[(stage, role)]
        row["calls"] += calls
        row["prompt"] += calls * prompt_tokens
        row["completion"] += calls * completion_tokens

    def model(role: str) -> str:
        return settings.role(role, domain.name).model or ""

    # ---------------------------------------------------------------- understand: extract
    segments = spread(ingest(domain.book_path(), max_chars=u.max_segment_chars), u.max_segments)
    bound = u.max_more_text + 1
    for kind in KINDS:
        for i in range(len(segments)):
            for length, p in enumerate(context_lengths(min(bound, i + 1), a.none_rate), start=1):
                context = segments[i + 1 - length:i + 1]
                messages = prompts.extract_messages(domain, kind, context)
                add("understand", "extract", p, count_prompt_tokens(model("extract"), messages), a.extract_tokens)

    # ---------------------------------------------------------------- understand: aggregate rounds, per kind
    extracted = {k: a.pieces_per_segment.get(k, 0.0) * len(segments) for k in KINDS}
    pieces = dict(extracted)
    rounds = 0
    for kind in KINDS:
        agg = prompts.build("aggregate", info, kind, pieces=_pieces(u.n_agg, a.piece_tokens[kind]))
        answer = a.merged_out * a.piece_tokens[kind] + a.thought_tokens.get("aggregate", 0)
        kind_rounds = 0
        for _ in range(u.max_rounds):
            groups = math.floor(pieces[kind] * a.grouped_share / u.n_agg)
            if groups < 1:
                break
            after = pieces[kind] - groups * u.n_agg + groups * a.merged_out
            add("understand", "aggregate", groups, count_prompt_tokens(model("aggregate"), agg), answer)
            kind_rounds += 1
            if after >= pieces[kind]:
                break
            pieces[kind] = after
        rounds = max(rounds, kind_rounds)

    # ---------------------------------------------------------------- rehearse: scope
    for kind in KINDS:
        left = round(pieces[kind])
        while left > 0:
            n = min(rh.n_scope, left)
            messages = prompts.build("scope", info, kind, pieces=_pieces(n, a.piece_tokens[kind]))
            add("rehearse", "scope", 1, count_prompt_tokens(model("scope"), messages), n * a.scope_tokens)
            left -= n

    # ---------------------------------------------------------------- rehearse: rollouts
    lengths, _, played = play_random(domain, rh.horizon, settings.seed)
    if a.episode_steps is not None:
        lengths = [round(min(float(rh.horizon), a.episode_steps))]
    reuse = max(1, rh.instantiate_reuse)
    steps, instantiations = _per_trajectory(lengths, reuse)
    if a.episode_steps is not None:
        steps = min(float(rh.horizon), a.episode_steps)
    if rh.sampled_starts and a.episode_steps is None:
        # a start drawn from the state space: random play from such states where the env starts there, else
        # taken as a position of a random game, whose trajectory is what is left of that game
        tails = play_random(domain, rh.horizon, settings.seed,
                            starts=domain.sampled_states(SAMPLE_STATES * 10, settings.seed))[0]
        tail_steps, tail_inst = _per_trajectory(tails or [n - k for n in lengths for k in range(n)], reuse)
        share = rh.sampled_starts
        steps = (1 - share) * steps + share * tail_steps
        instantiations = (1 - share) * instantiations + share * tail_inst
    n_traj = rh.trajectories
    starts_list = start_states(domain, n_traj, settings.seed, rh.sampled_starts)
    starts = len({json.dumps(s, sort_keys=True) for s in starts_list})
    pool = played or starts_list
    states = [pool[i * len(pool) // SAMPLE_STATES] for i in range(min(SAMPLE_STATES, len(pool)))]
    z = _Sizes(settings, domain, states)
    retrieved = {k: min(rh.n_ret, max(1, round(pieces[k]))) if rh.use_knowledge else 0 for k in KINDS}
    code = {k: a.code_share * retrieved[k] * a.piece_tokens[k] for k in KINDS}
    thought = a.thought_tokens

    def instantiate_prompt(kind: str):
        return lambda s: prompts.build("instantiate", info, kind,
                                       knowledge=_pieces(retrieved[kind], a.piece_tokens[kind]),
                                       observation=domain.state_text(s))

    def policy_prompt(s):
        return prompts.build("policy", info, "policy", knowledge=_code(code["policy"]),
                             observation=domain.state_text(s), legal_actions=domain.legal_actions(s))

    def instantiate_answer(kind: str) -> float:
        return z.answer("instantiate", {"thought": "", "code": ""}, thought.get("instantiate", 0)) + code[kind]

    policy_answer = z.answer("policy", {"thought": "", "action": domain.n_actions - 1}, thought.get("policy", 0))
    for kind in KINDS:
        add("rehearse", "instantiate", starts + n_traj * (instantiations - 1),
            z.prompt("instantiate", instantiate_prompt(kind)), instantiate_answer(kind))
    moves = n_traj * steps
    add("rehearse", "policy", moves, z.prompt("policy", policy_prompt), policy_answer)

    def action(s: dict[str, Any]) -> int:
        return (domain.legal_actions(s) or [0])[0]

    dynamics_answer = _mean([z.answer("dynamics", {"thought": "", "next_state": domain.next_state_answer(s, s), "terminal": False},
                                      thought.get("dynamics", 0)) for s in states])
    reward_answer = z.answer("reward", {"thought": "", "reward": 0.0}, thought.get("reward", 0))
    if rh.dynamics_reward:
        add("rehearse", "dynamics", moves, z.prompt("dynamics", lambda s: prompts.build(
            "dynamics_reward", info, "dynamics", knowledge=_code(code["dynamics"]),
            reward_knowledge=_code(code["reward"]), observation=domain.state_text(s),
            action=domain.action_text(action(s)))), dynamics_answer + reward_answer - thought.get("reward", 0))
    else:
        add("rehearse", "dynamics", moves, z.prompt("dynamics", lambda s: prompts.build(
            "dynamics", info, "dynamics", knowledge=_code(code["dynamics"]), observation=domain.state_text(s),
            action=domain.action_text(action(s)))), dynamics_answer)
        add("rehearse", "reward", moves, z.prompt("reward", lambda s: prompts.build(
            "reward", info, "reward", knowledge=_code(code["reward"]), observation=domain.state_text(s),
            action=domain.action_text(action(s)), next_observation=domain.state_text(s))), reward_answer)

    # ---------------------------------------------------------------- evaluate: LLM opponents and behaviour
    checkpoints = math.ceil(settings.introspect.steps / settings.introspect.checkpoint_interval)
    opponents = ev.opponents or list(domain.opponents())
    behaviour_games = ev.games if ev.behaviour_games is None else ev.behaviour_games
    full, opp_moves, _ = play_random(domain, 10**6, settings.seed, episodes=100)
    game_steps = sum(full) / len(full)
    passages = [s.text for s in segments]
    llm = _opponent_kinds(domain, opponents, passages)
    mean_passage = max(passages, key=len)[: round(_mean([len(p) for p in passages]))] if passages else ""
    for top_k in llm.values():
        requests = opp_moves * (ev.games * checkpoints + behaviour_games)
        add("evaluate", "agent", requests * a.agent_sent_share, z.prompt("agent", lambda s, k=top_k: prompts.build(
            "agent", info, observation=domain.state_text(s), legal_actions=domain.legal_actions(s),
            knowledge=None if k is None else [{"text": mean_passage}] * k)), z.answer(
            "agent", {"thought": "", "action": domain.n_actions - 1}, thought.get("agent", 0)))
    behaviour_moves = behaviour_games * game_steps * len(opponents) * a.behaviour_sent_share
    add("evaluate", "instantiate", behaviour_moves, z.prompt("instantiate", instantiate_prompt("policy")),
        instantiate_answer("policy"))
    add("evaluate", "policy", behaviour_moves, z.prompt("policy", policy_prompt), policy_answer)

    out: list[RoleEstimate] = []
    for (stage, role), row in rows.items():
        m = model(role)
        more = 1 + a.reask_rate.get(role, 0.0)
        calls, prompt_tokens, completion = row["calls"] * more, row["prompt"] * more, row["completion"] * more
        p = price(m)
        cost = None if p is None else prompt_tokens * p.input_per_token + completion * p.output_per_token
        out.append(RoleEstimate(role=role, stage=stage, model=m, calls=round(calls, 1),
                                prompt_tokens=round(prompt_tokens), completion_tokens=round(completion),
                                cost_usd=None if cost is None else round(cost, 4)))
    costs = [r.cost_usd for r in out]
    return Estimate(
        domain=domain.name, preset=settings.preset, segments=len(segments),
        pieces_per_kind={k: round(v, 1) for k, v in extracted.items()},
        pieces_after_aggregation={k: round(v, 1) for k, v in pieces.items()}, aggregation_rounds=rounds,
        episode_steps=round(steps, 2), checkpoints=checkpoints, roles=out,
        total_calls=round(sum(r.calls for r in out), 1),
        total_tokens=round(sum(r.prompt_tokens + r.completion_tokens for r in out)),
        total_cost_usd=None if any(c is None for c in costs) else round(sum(costs), 4),
        assumptions=a)


def _ratio(est: float, actual: float) -> float | None:
    """est / actual; 1.0 where both are 0, None where only the actual is."""
    if actual == 0:
        return 1.0 if est == 0 else None
    return round(est / actual, 3)


def side_by_side(est: Estimate, usage: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Estimate and actual per (stage, role), from a run's gateway usage rows (stage, role, model, calls,
    tokens...), with the ratio estimate / actual of calls, prompt tokens and completion tokens."""
    actual: dict[tuple[str, str], dict[str, float]] = {}
    for row in usage:
        acc = actual.setdefault((row.get("stage", ""), row["role"]),
                                {"calls": 0, "prompt_tokens": 0, "completion_tokens": 0, "cost": 0.0})
        for key in acc:
            acc[key] += row.get(key) or 0
    out = []
    for r in est.roles:
        got = actual.get((r.stage, r.role), {"calls": 0, "prompt_tokens": 0, "completion_tokens": 0, "cost": 0.0})
        out.append({"stage": r.stage, "role": r.role,
                    "calls_est": r.calls, "calls": got["calls"], "calls_ratio": _ratio(r.calls, got["calls"]),
                    "prompt_tokens_est": r.prompt_tokens, "prompt_tokens": got["prompt_tokens"],
                    "prompt_tokens_ratio": _ratio(r.prompt_tokens, got["prompt_tokens"]),
                    "completion_tokens_est": r.completion_tokens, "completion_tokens": got["completion_tokens"],
                    "completion_tokens_ratio": _ratio(r.completion_tokens, got["completion_tokens"]),
                    "cost_est": r.cost_usd, "cost": got["cost"]})
    return out
