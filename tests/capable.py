"""The prompts behind tests/data/answers: one per role and game, rendered as the pipeline renders them from
the inputs in tests/data/answers/<game>/inputs.json (book paragraphs, pieces the simulated reader took from
the shipped book, a real state and an action). The answers there were written from these prompts, as a
capable model (gpt-4o) would write them; the rollout roles chain: the policy prompt holds the instantiate
answer's code, the reward prompt the next state the game completes from the dynamics answer."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from uri_core import prompts
from uri_core.domain import load_domain
from uri_core.llm.gateway import parse_answer
from uri_core.prompts import extract_messages
from uri_core.schemas import (
    AgentAnswer,
    AggregateAnswer,
    DynamicsAnswer,
    ExtractAnswer,
    InstantiateAnswer,
    PolicyAnswer,
    RewardAnswer,
    ScopeAnswer,
    Segment,
    stable_id,
)

DATA = Path(__file__).parent / "data" / "answers"
GAMES = ("tictactoe", "football")
MODELS = {"extract": ExtractAnswer, "aggregate": AggregateAnswer, "scope": ScopeAnswer,
          "instantiate": InstantiateAnswer, "policy": PolicyAnswer, "dynamics": DynamicsAnswer,
          "reward": RewardAnswer, "agent": AgentAnswer}
ROLES = tuple(MODELS)


def inputs(game: str) -> dict[str, Any]:
    return json.loads((DATA / game / "inputs.json").read_text(encoding="utf-8"))


def answer_text(game: str, role: str) -> str:
    return (DATA / game / f"{role}.txt").read_text(encoding="utf-8")


def answer(game: str, role: str) -> Any:
    return parse_answer(answer_text(game, role), MODELS[role])


def next_state(game: str) -> dict[str, Any]:
    """The next state the game makes of the dynamics answer."""
    d, x = load_domain(game), inputs(game)
    return d.complete_next_state(x["state"], x["action"], answer(game, "dynamics").next_state)


def rendered(game: str, role: str) -> list[dict[str, str]]:
    d, x = load_domain(game), inputs(game)
    info, state, action = d.sim_info, x["state"], x["action"]
    text = d.state_text(state)
    if role == "extract":
        paragraphs = [*x["extract"]["context"], x["extract"]["text"]]
        segments = [Segment(id=stable_id(game, i), book="book.md", position=i, text=p, source=f"book.md:{i + 1}")
                    for i, p in enumerate(paragraphs)]
        return extract_messages(d, x["extract"]["kind"], segments)
    if role == "aggregate":
        return prompts.build("aggregate", info, x["aggregate"]["kind"], pieces=x["aggregate"]["pieces"])
    if role == "scope":
        pieces = [{"index": i, **p} for i, p in enumerate(x["scope"]["pieces"])]
        return prompts.build("scope", info, x["scope"]["kind"], pieces=pieces)
    if role == "instantiate":
        pieces = [{"id": stable_id(game, p["title"]), **p} for p in x["instantiate"]["pieces"]]
        return prompts.build("instantiate", info, x["instantiate"]["kind"], knowledge=pieces, observation=text)
    if role == "policy":
        return prompts.build("policy", info, "policy", knowledge=answer(game, "instantiate").code, observation=text,
                             legal_actions=d.legal_actions(state))
    if role == "dynamics":
        return prompts.build("dynamics", info, "dynamics", knowledge=x["knowledge"]["dynamics"], observation=text,
                             action=d.action_text(action))
    if role == "reward":
        return prompts.build("reward", info, "reward", knowledge=x["knowledge"]["reward"], observation=text,
                             action=d.action_text(action), next_observation=d.state_text(next_state(game)))
    if role == "agent":
        return prompts.build("agent", info, observation=text, legal_actions=d.legal_actions(state))
    raise KeyError(role)
