"""The base of a game's simulated responder: what every game's simulated LLM does the same way.

A game's responder (Domain.sim_responder) subclasses BaseResponder and gives what differs: how it reads a state
from the prompt, its moves (the knowledge's, a random one, an illegal one), the words its scopes use, and its own
dynamics and reward answers (`_dynamics`, `_reward`). The base answers each request with the method named after
its role (`_extract`, `_policy` ...), reads the book for extraction and for the LLM-RAG player, merges and
instantiates the pieces of knowledge, and injects the configured errors of the policy and the agent. The slips
of a state or a reward are the game's own (`state_error`, `reward_error` decide when one is made).
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence
from typing import Any

from uri_core.sim import reader
from uri_core.sim.describe import describe
from uri_core.sim.request import SimRequest
from uri_core.sim.roles import aggregate, extract
from uri_core.sim.rules import compose, error_chance, knowledge_codes
from uri_core.sim.settings import SimSettings


class BaseResponder:
    """Subclasses set `game` and `grammar`, and implement read_state, default_legal, illegal_action and
    knowledge_move; the rest has a default."""

    game: str                                       # the game's name, for the errors
    grammar: reader.Grammar                         # how the reader reads the game's book
    glossary: tuple[tuple[str, str], ...] = ()      # code -> words, for the scopes (uri_core.sim.describe)
    # each kind's rule parameters; None: the core's (uri_core.sim.rules.MAIN)
    params: Mapping[str, Sequence[str]] | None = None
    illegal_thought = "A slip."                     # the policy's thought with an injected illegal move
    random_thought = "Trying a move of my own."     # the policy's thought with an injected random move
    correction = ""                                 # added to the policy's thought after a rejected move
    # the LLM player's thought with an injected illegal move; None: the player makes none
    agent_illegal_thought: str | None = "This looks right."

    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        handler = getattr(self, f"_{request.role}", None)
        if handler is None:
            raise ValueError(f"the {self.game} simulator has no answer for role {request.role!r}")
        return handler(request, rng, sim)

    # ------------------------------------------------------------------ what each game says
    def read_state(self, request: SimRequest) -> Any:
        """The state of the request's <observation>, in the form knowledge_move and illegal_action take."""
        raise NotImplementedError

    def default_legal(self, state: Any) -> list[int]:
        """The legal moves where the prompt lists none."""
        raise NotImplementedError

    def legal(self, request: SimRequest, state: Any) -> list[int]:
        return request.json("legal_actions") or self.default_legal(state)

    def illegal_action(self, state: Any, rng: random.Random) -> int:
        """A move the game refuses in `state` (the injected illegal move)."""
        raise NotImplementedError

    def knowledge_move(self, codes: list[str], state: Any, legal: list[int], rng: random.Random) -> tuple[int, str]:
        """The move the pseudocode `codes` gives in `state`, and a sentence saying why."""
        raise NotImplementedError

    def situation(self, code: str) -> str:
        """Where a piece of code applies, in words (the scope's description); "" where it cannot say."""
        return describe(code, self.glossary)

    def scope_fields(self, code: str, situation: str) -> list[str]:
        """The state fields a scope lists for a piece."""
        raise NotImplementedError

    def kind_params(self, kind: str) -> Sequence[str] | None:
        return self.params.get(kind) if self.params else None

    # ------------------------------------------------------------------ the errors a model makes
    @staticmethod
    def state_error(sim: SimSettings, covered: bool, rng: random.Random) -> bool:
        """Whether this dynamics answer slips (less often where the knowledge decided it: `covered`)."""
        return rng.random() < error_chance(sim.dynamics_error_rate, covered, sim)

    @staticmethod
    def reward_error(sim: SimSettings, covered: bool, rng: random.Random) -> bool:
        """Whether this reward answer is misjudged (less often where the knowledge decided it: `covered`)."""
        return rng.random() < error_chance(sim.reward_error_rate, covered, sim)

    # ------------------------------------------------------------------ understanding
    def _extract(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        return extract(request.sections, self.grammar, self.params)

    def _aggregate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        return aggregate(request.sections.get("knowledge_type", "").strip() or "policy", request.json("pieces", []))

    def _scope(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        scopes = []
        for pos, piece in enumerate(request.json("pieces", [])):
            code = str(piece.get("code", ""))
            said = self.situation(code) or f"where '{piece.get('title', 'this piece')}' applies"
            scopes.append({"index": int(piece.get("index", pos)), "description": said,
                           "fields": self.scope_fields(code, said)})
        return {"scopes": scopes}

    # ------------------------------------------------------------------ rehearsing
    def _instantiate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "policy").strip() or "policy"
        codes = knowledge_codes(request.sections.get("knowledge", "[]"))
        code = compose(kind, codes, "" if codes else "no tutorial knowledge was retrieved",
                       params=self.kind_params(kind))
        return {"thought": f"The {len(codes)} retrieved piece(s) in their order, ranked where they say so.",
                "code": code}

    def _policy(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state = self.read_state(request)
        legal = self.legal(request, state)
        if request.attempt == 0 and rng.random() < sim.illegal_action_rate:
            return {"thought": self.illegal_thought, "action": self.illegal_action(state, rng), "sim_fault": "action"}
        if rng.random() < sim.policy_random_rate:
            return {"thought": self.random_thought, "action": rng.choice(legal), "sim_fault": "action"}
        move, why = self.knowledge_move(knowledge_codes(request.sections.get("knowledge", "")), state, legal, rng)
        return {"thought": why + (self.correction if request.attempt else ""), "action": move}

    # ------------------------------------------------------------------ the LLM players (appendix D)
    def _agent(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        """LLM-as-agent: what its prompt holds, and no book; LLM-RAG: the passages retrieved for the state,
        read at decision time."""
        state = self.read_state(request)
        legal = self.legal(request, state)
        if self.agent_illegal_thought is not None and request.attempt == 0 \
                and rng.random() < sim.illegal_action_rate:
            return {"thought": self.agent_illegal_thought, "action": self.illegal_action(state, rng)}
        move, why = self.knowledge_move(self.passage_codes(request), state, legal, rng)
        return {"thought": why, "action": move}

    def passage_codes(self, request: SimRequest) -> list[str]:
        """The policy pseudocode of the agent's <knowledge>: each passage read, each piece's code as it is."""
        params = self.kind_params("policy")
        codes: list[str] = []
        for item in request.json("knowledge", None) or []:
            if isinstance(item, dict) and "text" in item:
                reading = reader.read(str(item["text"]), self.grammar)
                codes += [code for _, code in reader.pieces(reading, "policy",
                                                            params=", ".join(params) if params else None)]
            elif isinstance(item, dict):
                codes.append(str(item.get("code", "")))
        return codes
