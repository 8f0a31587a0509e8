"""The built-in players. Each plays whichever mark `player_turn` names, so any player can meet any other.
The LLM players (llm-agent, llm-rag) are uri_core.players.LLMAgentPlayer, shared by every game."""

from __future__ import annotations

from typing import Any

import numpy as np

from envs.tictactoe import game
from uri_core.domain import Opponent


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
