"""Appendix A.2: a tutorial generated from expert trajectories (minimax X against every O reply, Prompt 1)."""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import TYPE_CHECKING, Any

from envs.tictactoe import game

if TYPE_CHECKING:
    from uri_core.domain import Domain
    from uri_core.llm.gateway import Gateway


def expert_trajectories(seed: int = 0, all_openings: bool = False) -> list[dict[str, Any]]:
    """Every game in which X plays minimax (uniform among optimal moves, first move random) and O plays every
    legal reply in turn."""
    rng = random.Random(seed)
    out: list[dict[str, Any]] = []

    def walk(board: game.Board, actions: list[int]) -> None:
        if game.is_over(board):
            w = game.winner(board)
            out.append({"actions": list(actions), "turns": [1 if i % 2 == 0 else 2 for i in range(len(actions))],
                        "states": _states(actions),
                        "outcome": "win" if w == game.X else "loss" if w == game.O else "draw"})
            return
        turn = game.to_move(board)
        if turn == game.X:
            move = rng.choice(game.optimal_moves(board, turn))
            walk(game.place(board, move, turn), [*actions, move])
        else:
            for move in game.empty_cells(board):
                walk(game.place(board, move, turn), [*actions, move])

    openings = list(range(9)) if all_openings else [rng.randrange(9)]
    for first in openings:
        walk(game.place((0,) * 9, first, game.X), [first])
    return out


def _states(actions: list[int]) -> list[list[int]]:
    board: game.Board = (0,) * 9
    states = [list(board)]
    for i, a in enumerate(actions):
        board = game.place(board, a, game.X if i % 2 == 0 else game.O)
        states.append(list(board))
    return states


def generate(gateway: Gateway, domain: Domain, out: Path, *, seed: int = 0, batch: int = 8,
             all_openings: bool = False) -> dict[str, Any]:
    """Write the tutorial to `out` (markdown, one paragraph per idea) and say what was written."""
    from uri_core.prompts import build
    from uri_core.schemas import BookAnswer

    if batch <= 0:
        raise ValueError(f"batch must be > 0, got {batch}")
    trajectories = expert_trajectories(seed, all_openings)
    chunks = [trajectories[i:i + batch] for i in range(0, len(trajectories), batch)]
    calls = [gateway.acomplete(stage="book", role="extract", response_model=BookAnswer, seed=seed + i,
                               messages=build("book", domain.sim_info, trajectories=json.dumps(chunk)))
             for i, chunk in enumerate(chunks)]
    answers = gateway.gather(calls)
    paragraphs = [p.strip() for a in answers for p in a.value.paragraphs if p.strip()]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text("# Tic-Tac-Toe: a tutorial written from expert games\n\n" + "\n\n".join(paragraphs) + "\n",
                   encoding="utf-8")
    tmp.replace(out)
    return {"out": str(out), "trajectories": len(trajectories), "calls": len(chunks), "paragraphs": len(paragraphs),
            "model": gateway.role_model("extract").model}
