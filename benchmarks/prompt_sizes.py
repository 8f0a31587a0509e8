"""The rendered prompts' sizes per role and game, in tokens as the project counts them.

Every prompt is rendered as the pipeline renders it, from the game's own book and an initial state, with the
offline simulated provider answering the calls that feed later prompts (extraction gives the pieces, the
instantiation the code, the policy the action, the dynamics the next state). Extraction is measured over the
whole book, its context growing as extract_batch grows it; every other role is one prompt.

Tokens: gpt-4o-mini's tokenizer through litellm (what a real run is billed), and the simulator's 4 characters
a token (what a simulated run reports).

Run: python benchmarks/prompt_sizes.py [--domains tictactoe football]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
from typing import Any

from uri_core.domain import Domain, load_domain
from uri_core.llm.gateway import Answer, parse_answer
from uri_core.llm.pricing import count_prompt_tokens
from uri_core.schemas import KINDS, InstantiateAnswer, PolicyAnswer
from uri_core.settings import SIM_PREFIX, Settings, SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.understand.extract import extract_batch
from uri_core.understand.ingest import ingest

REAL_MODEL = "openai/gpt-4o-mini"


class RecordingGateway:
    """Answers every call with the simulated provider and keeps each prompt it was sent, by role."""

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self.engine = SimEngine(SimSettings(), base_seed=0, responders=game_responder)
        self.sent: dict[str, list[list[dict[str, str]]]] = {}

    def ask(self, role: str, messages: list[dict[str, str]], response_model: Any, seed: int | None = 0) -> Any:
        self.sent.setdefault(role, []).append(messages)
        return parse_answer(self.engine.content(self.domain.name, messages, seed), response_model)

    async def acomplete(self, *, stage: str, role: str, messages: list[dict[str, str]], response_model: Any,
                        seed: int | None = 0, **_: Any) -> Answer:
        value = self.ask(role, messages, response_model, seed)
        return Answer(value=value, valid=True, error=None, attempts=1, model=f"{SIM_PREFIX}{self.domain.name}")


def rendered(domain: Domain, settings: Settings) -> dict[str, list[list[dict[str, str]]]]:
    """Every role's prompts for one game: extraction over the book, then one prompt of each other role."""
    from uri_core import prompts

    gw = RecordingGateway(domain)
    info = domain.sim_info
    segments = ingest(domain.book_path(), max_chars=settings.understand.max_segment_chars)
    pieces = {kind: asyncio.run(extract_batch(segments, kind, gw, domain, settings)) for kind in KINDS}
    for kind in KINDS:
        group = pieces[kind][:settings.understand.n_agg]
        gw.sent.setdefault("aggregate", []).append(
            prompts.build("aggregate", info, kind, pieces=[{"title": p.title, "code": p.code} for p in group]))
        chunk = pieces[kind][:settings.rehearse.n_scope]
        gw.sent.setdefault("scope", []).append(
            prompts.build("scope", info, kind,
                          pieces=[{"index": i, "title": p.title, "code": p.code} for i, p in enumerate(chunk)]))
    state = domain.initial_states(1, settings.seed)[0]
    text = domain.state_text(state)
    code = {}
    for kind in KINDS:
        retrieved = pieces[kind][:settings.rehearse.n_ret]
        code[kind] = gw.ask("instantiate", prompts.build(
            "instantiate", info, kind, knowledge=[{"id": p.id, "title": p.title, "code": p.code} for p in retrieved],
            observation=text), InstantiateAnswer).code
    legal = domain.legal_actions(state)
    action = gw.ask("policy", prompts.build("policy", info, "policy", knowledge=code["policy"], observation=text,
                                            legal_actions=legal), PolicyAnswer).action
    dynamics = prompts.build("dynamics", info, "dynamics", knowledge=code["dynamics"], observation=text,
                             action=domain.action_text(action))
    gw.sent.setdefault("dynamics", []).append(dynamics)
    answer = json.loads(gw.engine.content(domain.name, dynamics, 0))["next_state"]
    nxt = domain.complete_next_state(state, action, answer)
    gw.sent.setdefault("reward", []).append(prompts.build(
        "reward", info, "reward", knowledge=code["reward"], observation=text, action=domain.action_text(action),
        next_observation=domain.state_text(nxt)))
    gw.sent.setdefault("dynamics_reward", []).append(prompts.build(
        "dynamics_reward", info, "dynamics", knowledge=code["dynamics"], reward_knowledge=code["reward"],
        observation=text, action=domain.action_text(action)))
    gw.sent.setdefault("agent", []).append(prompts.build("agent", info, observation=text, legal_actions=legal))
    return gw.sent


def sizes(domain: Domain, settings: Settings) -> list[dict[str, Any]]:
    rows = []
    for role, sent in rendered(domain, settings).items():
        real = [count_prompt_tokens(REAL_MODEL, m) for m in sent]
        sim = [count_prompt_tokens(f"{SIM_PREFIX}{domain.name}", m) for m in sent]
        rows.append({"game": domain.name, "role": role, "prompts": len(sent),
                     "tokens_mean": round(statistics.mean(real)), "tokens_max": max(real),
                     "sim_tokens_mean": round(statistics.mean(sim))})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", nargs="+", default=["tictactoe", "football"])
    args = parser.parse_args()
    print(f"{'game':<10} {'role':<16} {'prompts':>7} {'tokens mean':>11} {'max':>6} {'sim tokens':>10}")
    for name in args.domains:
        for row in sizes(load_domain(name), Settings()):
            print(f"{row['game']:<10} {row['role']:<16} {row['prompts']:>7} {row['tokens_mean']:>11} "
                  f"{row['tokens_max']:>6} {row['sim_tokens_mean']:>10}")


if __name__ == "__main__":
    main()
