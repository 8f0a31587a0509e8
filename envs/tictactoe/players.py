"""The built-in players. Each plays whichever mark `player_turn` names, so any player can meet any other."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from envs.tictactoe import game
from uri_core.domain import Opponent

if TYPE_CHECKING:
    from uri_core.domain import Domain
    from uri_core.embed import Embedder
    from uri_core.llm.gateway import Gateway
    from uri_core.schemas import Knowledge


def _uniform(cells: list[int]) -> dict[int, float]:
    return {c: 1.0 / len(cells) for c in cells}


def _sample(dist: dict[int, float], rng: np.random.Generator) -> int:
    cells = sorted(dist)
    probs = np.array([dist[c] for c in cells], dtype=float)
    return int(cells[int(rng.choice(len(cells), p=probs / probs.sum()))])


class RandomPlayer(Opponent):
    """Uniform over the legal moves."""

    name = "random"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        board, _ = game.parse_state(state)
        return _uniform(game.empty_cells(board))

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return _sample(self.distribution(state), rng)


class MinimaxPlayer(Opponent):
    """Uniform over all moves of optimal game value (+1 win, 0 draw, -1 loss, no depth preference)."""

    name = "minimax"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        board, turn = game.parse_state(state)
        return _uniform(game.optimal_moves(board, turn))

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return _sample(self.distribution(state), rng)


class MinimaxNoisePlayer(Opponent):
    """With probability eps a uniform legal move, otherwise `minimax`."""

    def __init__(self, eps: float = 0.3) -> None:
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"minimax-noise eps must be in [0, 1], got {eps}")
        self.eps = eps
        self.name = "minimax-noise" if eps == 0.3 else f"minimax-noise({eps:g})"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        board, turn = game.parse_state(state)
        legal = game.empty_cells(board)
        best = set(game.optimal_moves(board, turn))
        return {c: self.eps / len(legal) + ((1 - self.eps) / len(best) if c in best else 0.0) for c in legal}

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return _sample(self.distribution(state), rng)


class LLMAgentPlayer(Opponent):
    """Appendix D.1: the LLM chooses the move itself (role `agent`). With `knowledge` and `embedder` it is
    D.2's LLM-RAG: the `top_k` pieces most similar (cosine) to the state text go into the prompt."""

    def __init__(self, gateway: Gateway, domain: Domain, knowledge: list[Knowledge] | None = None,
                 embedder: Embedder | None = None, top_k: int = 3, stage: str = "evaluate") -> None:
        if knowledge is not None and embedder is None:
            raise ValueError("llm-rag needs an embedder to rank the knowledge")
        self.gateway, self.domain, self.stage, self.top_k = gateway, domain, stage, top_k
        self.knowledge = list(knowledge) if knowledge is not None else None
        self.embedder = embedder
        self.name = "llm-rag" if knowledge is not None else "llm-agent"
        self.fallbacks = 0
        self._vectors: np.ndarray | None = None

    def retrieve(self, state_text: str) -> list[dict[str, str]]:
        if not self.knowledge:
            return []
        assert self.embedder is not None
        if self._vectors is None:
            self._vectors = self.embedder.embed([f"{k.title}\n{k.code}" for k in self.knowledge])
        query = self.embedder.embed([state_text])[0]
        order = np.argsort(-(self._vectors @ query), kind="stable")[: self.top_k]
        return [{"title": self.knowledge[i].title, "code": self.knowledge[i].code} for i in order]

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        from uri_core.llm.gateway import AnswerRejected
        from uri_core.prompts import build
        from uri_core.schemas import AgentAnswer

        board, _ = game.parse_state(state)
        legal = game.empty_cells(board)
        text = self.domain.state_text(state)
        knowledge = self.retrieve(text) if self.knowledge is not None else None
        messages = build("agent", self.domain.sim_info, observation=text, state_json=json.dumps(state),
                         legal_actions=json.dumps(legal),
                         knowledge=json.dumps(knowledge) if knowledge is not None else None)

        def check(answer: AgentAnswer) -> None:
            if answer.action not in legal:
                raise AnswerRejected(f"action {answer.action} is not legal; legal actions are {legal}")

        answer = self.gateway.complete(stage=self.stage, role="agent", messages=messages, response_model=AgentAnswer,
                                       seed=int(rng.integers(2**31)), check=check)
        if answer.valid:
            return int(answer.value.action)
        self.fallbacks += 1
        return int(rng.choice(legal))
