"""Algorithm 3: knowledge-based rollouts in the imagination of the policy, dynamics and reward LLMs.

Every step is seen from the learner: it is to move in `state`, picks `action` (policy LLM), the
dynamics LLM imagines the state where the learner moves again (its move and the opponent's reply)
or the end of the game (in the fields the game asks for, which it completes: Domain.complete_next_state),
and the reward LLM scores the move (with rehearse.dynamics_reward, the
dynamics answer gives the reward too). The game checks each proposal; a wrong one is re-asked within
a bound and, if still wrong, kept with its validity flag (introspection must see the model's errors),
and the trajectory ends there because nothing sound follows from it.

The knowledge is instantiated for the state a trajectory starts from and serves `instantiate_reuse`
steps (the whole horizon by default, as in the paper). An instantiation is a function of the state and
the knowledge, so trajectories that meet the same state share one (its call's seed is the state's). One
that never gives usable code leaves its steps without knowledge of that kind, and is counted
(Rehearsal.instantiate_failures) for the stage's report.

A reward outside the range the game states (SimInfo.reward_range) is re-asked like an illegal move and, if
still outside, kept and flagged reward_valid=False.
"""

from __future__ import annotations

import asyncio
import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uri_core import prompts
from uri_core.domain import Domain, DomainError
from uri_core.errors import InvalidAnswerError
from uri_core.llm.gateway import Answer, AnswerRejected, Gateway
from uri_core.rehearse.retrieve import Retriever
from uri_core.schemas import (
    KINDS,
    DynamicsAnswer,
    DynamicsRewardAnswer,
    InstantiateAnswer,
    PolicyAnswer,
    RewardAnswer,
    Transition,
    stable_id,
)
from uri_core.settings import SIM_PREFIX, Settings

STAGE = "rehearse"


def call_seed(*parts: object) -> int:
    return int(stable_id(*parts), 16) % (2**31)


@dataclass
class Rehearsal:
    """What a rollout needs; built once per batch."""

    domain: Domain
    gateway: Gateway
    retriever: Retriever
    settings: Settings
    stage: str = STAGE
    # kind -> instantiations whose answer never validated (the roles went on without that knowledge)
    instantiate_failures: Counter[str] = field(default_factory=Counter)

    def model(self, role: str) -> str:
        return self.gateway.role_model(role).model or ""


async def instantiate(r: Rehearsal, state: dict, kind: str, seed: int | None) -> tuple[str, list[str], str]:
    """(instantiated code, ids of the pieces it came from, thought) for one (state, kind)."""
    text = r.domain.state_text(state)
    if not r.settings.rehearse.use_knowledge:
        pieces = []
    else:
        pieces = await r.retriever.aretrieve(text, kind)
    messages = prompts.build("instantiate", r.domain.sim_info, kind,
                             knowledge=[{"id": p.id, "title": p.title, "code": p.code} for p in pieces],
                             observation=text)
    try:
        answer = (await r.gateway.acomplete(stage=r.stage, role="instantiate", messages=messages,
                                            response_model=InstantiateAnswer, seed=seed)).value
    except InvalidAnswerError:  # no usable code: the roles go on without knowledge of this kind
        r.instantiate_failures[kind] += 1
        return "", [], ""
    return answer.code, [p.id for p in pieces], answer.thought


def _dynamics_check(d: Domain, state: dict, action: int, canonical: dict):
    """A check of a dynamics answer that leaves the game's canonical next state in `canonical`."""
    def check(a: DynamicsAnswer) -> None:
        nxt = d.check_next_state(state, action, d.complete_next_state(state, action, a.next_state))
        if d.is_terminal(nxt) != a.terminal:
            raise DomainError(f"terminal is {a.terminal}, but in the state you gave the game is "
                              f"{'over' if d.is_terminal(nxt) else 'not over'}")
        canonical.clear()
        canonical.update(nxt)
    return check


def in_reward_range(d: Domain, reward: float) -> bool:
    """Whether `reward` lies in the range the game states (any reward where it states none)."""
    if d.sim_info.reward_range is None:
        return True
    low, high = d.sim_info.reward_range
    return low <= reward <= high


def reward_check(d: Domain) -> Callable[[RewardAnswer], None] | None:
    """A check that rejects (AnswerRejected, so the gateway re-asks) a reward outside the game's range;
    None where the game states no range."""
    if d.sim_info.reward_range is None:
        return None
    low, high = d.sim_info.reward_range

    def check(a: RewardAnswer) -> None:
        if not low <= a.reward <= high:
            raise AnswerRejected(f"reward {a.reward:g} is outside the game's reward range [{low:g}, {high:g}]; "
                                 f"give a reward from {low:g} to {high:g}")
    return check


def all_checks(*checks: Callable[[Any], None] | None) -> Callable[[Any], None] | None:
    """One check that runs each given check in turn (None where none is given)."""
    given = [c for c in checks if c is not None]
    if not given:
        return None

    def check(answer: Any) -> None:
        for one in given:
            one(answer)
    return check


def rejecting(check):
    """Turn a game's DomainError into the gateway's re-ask signal."""
    def wrapped(answer):
        try:
            check(answer)
        except DomainError as err:
            raise AnswerRejected(str(err)) from err
    return wrapped


async def rollout(r: Rehearsal, trajectory_id: str, initial: dict) -> list[Transition]:
    """One imaginary trajectory. An answer that never parses, even after re-asks, ends it before that step:
    nothing was imagined there, and the ledger counts it as never valid."""
    out: list[Transition] = []
    try:
        await _rollout(r, trajectory_id, initial, out)
    except InvalidAnswerError:
        pass
    return out


async def _rollout(r: Rehearsal, trajectory_id: str, initial: dict, out: list[Transition]) -> None:
    d, s = r.domain, r.settings
    horizon, reuse = s.rehearse.horizon, s.rehearse.instantiate_reuse
    models = {role: r.model(role) for role in ("instantiate", "policy", "dynamics", "reward")}
    if s.rehearse.dynamics_reward:
        models["reward"] = models["dynamics"]  # the dynamics model gives the reward too
    state = initial
    code: dict[str, str] = {}
    used: dict[str, list[str]] = {}
    for step in range(horizon):
        if d.is_terminal(state):
            break
        if step % reuse == 0:
            results = await asyncio.gather(*[instantiate(r, state, kind, call_seed("instantiate", kind, state))
                                             for kind in KINDS])
            for kind, (kind_code, ids, _) in zip(KINDS, results, strict=True):
                code[kind], used[kind] = kind_code, ids
        text = d.state_text(state)
        legal = d.legal_actions(state)

        policy = await r.gateway.acomplete(
            stage=r.stage, role="policy", response_model=PolicyAnswer, seed=call_seed(trajectory_id, step, "policy"),
            messages=prompts.build("policy", d.sim_info, "policy", knowledge=code["policy"], observation=text,
                                   legal_actions=legal),
            check=rejecting(lambda a, state=state: d.check_action(state, a.action)))
        action = policy.value.action
        knowledge_ids = sorted({i for ids in used.values() for i in ids})
        if not policy.valid:
            # No next state or reward follows an illegal move (the simulator refuses to imagine one):
            # keep the move, flagged, and end the trajectory.
            out.append(Transition(
                trajectory_id=trajectory_id, step=step, state=state, state_vec=d.state_vector(state).tolist(),
                action=action, reward=0.0, next_state=state, next_state_vec=d.state_vector(state).tolist(),
                terminal=False, thoughts={"policy": policy.value.thought}, knowledge_ids=knowledge_ids,
                models=models, action_valid=False, state_valid=False, reward_valid=False,
                sim_fault=sim_fault(policy)))
            break

        canonical: dict = {}
        check_dynamics = _dynamics_check(d, state, action, canonical)
        validate = s.rehearse.check_dynamics
        combined = s.rehearse.dynamics_reward
        dynamics = await r.gateway.acomplete(
            stage=r.stage, role="dynamics", response_model=DynamicsRewardAnswer if combined else DynamicsAnswer,
            seed=call_seed(trajectory_id, step, "dynamics"),
            messages=prompts.build("dynamics_reward" if combined else "dynamics", d.sim_info, "dynamics",
                                   knowledge=code["dynamics"], reward_knowledge=code["reward"] if combined else None,
                                   observation=text, action=d.action_text(action)),
            check=all_checks(rejecting(check_dynamics) if validate else None,
                             reward_check(d) if combined else None))
        terminal = bool(dynamics.value.terminal)
        # the answer's own state decides (a combined answer may have been rejected for its reward alone)
        state_valid = _agrees(check_dynamics, dynamics.value)
        if validate:
            next_state = dict(canonical) if state_valid else dynamics.value.next_state
            usable = state_valid
        else:  # the model's next state is kept (completed where it can be); the flag only records whether the game agrees
            next_state = _completed(d, state, action, dynamics.value.next_state)
            usable = _usable(d, next_state)

        if combined:
            reward = dynamics
            reward_valid = in_reward_range(d, dynamics.value.reward)
        else:
            reward = await r.gateway.acomplete(
                stage=r.stage, role="reward", response_model=RewardAnswer,
                seed=call_seed(trajectory_id, step, "reward"),
                messages=prompts.build("reward", d.sim_info, "reward", knowledge=code["reward"], observation=text,
                                       action=d.action_text(action), next_observation=shown(d, next_state)),
                check=reward_check(d))
            reward_valid = reward.valid

        out.append(Transition(
            trajectory_id=trajectory_id, step=step, state=state, state_vec=d.state_vector(state).tolist(),
            action=action, reward=float(reward.value.reward), next_state=next_state,
            next_state_vec=_vector_or_zeros(d, next_state).tolist(), terminal=terminal,
            thoughts={"policy": policy.value.thought, "dynamics": dynamics.value.thought,
                      "reward": reward.value.thought},
            knowledge_ids=knowledge_ids, models=models,
            action_valid=policy.valid, state_valid=state_valid, reward_valid=reward_valid,
            sim_fault=sim_fault(policy, dynamics, *(() if combined else (reward,)))))
        if terminal or not usable:
            break
        state = next_state


FAULT_ORDER = ("action", "state", "reward")


def sim_fault(*answers: Answer) -> str:
    """What the simulated provider says it injected into these answers (a real model's answers say nothing)."""
    named = {name for a in answers if a.model.startswith(SIM_PREFIX)
             for name in str(a.extras.get("sim_fault", "")).split(",")}
    return ",".join(n for n in FAULT_ORDER if n in named)


def _completed(d: Domain, state: dict, action: int, proposed: dict) -> dict:
    """The whole next state the game makes of a dynamics answer, or the answer as it is where it cannot."""
    try:
        return d.complete_next_state(state, action, proposed)
    except DomainError:
        return proposed


def shown(d: Domain, state: dict) -> str:
    """A state as the prompts show it; one the game cannot write (a wrong answer, kept) as its JSON."""
    try:
        return d.state_text(state)
    except (DomainError, KeyError, TypeError, ValueError, IndexError):
        return json.dumps(state, ensure_ascii=False)


def _agrees(check, answer: DynamicsAnswer) -> bool:
    try:
        check(answer)
    except DomainError:
        return False
    return True


def _usable(d: Domain, state: dict) -> bool:
    """Whether a rollout can go on from a state nobody checked: the game can read it and has moves in it."""
    try:
        d.state_vector(state)
        return bool(d.legal_actions(state))
    except (DomainError, KeyError, TypeError, ValueError, IndexError):
        return False


def _vector_or_zeros(d: Domain, state: dict) -> np.ndarray:
    try:
        return d.state_vector(state)
    except (DomainError, KeyError, TypeError, ValueError, IndexError):
        return np.zeros(d.state_dim, dtype=np.float32)


def trajectory_ids(domain: str, seed: int, n: int) -> list[str]:
    return [f"t{i:06d}-{stable_id(domain, seed, i, length=8)}" for i in range(n)]


async def rollout_batch(r: Rehearsal, ids: list[str], initial_states: list[dict]) -> list[Transition]:
    results = await asyncio.gather(*[rollout(r, t, s) for t, s in zip(ids, initial_states, strict=True)])
    return [tr for traj in results for tr in traj]
