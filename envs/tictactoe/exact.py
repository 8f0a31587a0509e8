"""Exact expected outcomes by enumerating the game tree (at most 5478 reachable boards), memoised."""

from __future__ import annotations

from envs.tictactoe import game
from uri_core.domain import Opponent


def exact_outcome(x_player: Opponent, o_player: Opponent) -> tuple[float, float, float] | None:
    """(win, draw, loss) for X from the empty board; None when a player's distribution is unknown."""
    memo: dict[game.Board, tuple[float, float, float]] = {}

    class _Unknown(Exception):
        pass

    def visit(board: game.Board) -> tuple[float, float, float]:
        if board in memo:
            return memo[board]
        w = game.winner(board)
        if w:
            result = (1.0, 0.0, 0.0) if w == game.X else (0.0, 0.0, 1.0)
        elif game.EMPTY not in board:
            result = (0.0, 1.0, 0.0)
        else:
            turn = game.to_move(board)
            mover = x_player if turn == game.X else o_player
            dist = mover.distribution(game.make_state(board, turn))
            if dist is None:
                raise _Unknown
            legal = set(game.empty_cells(board))
            bad = [a for a, p in dist.items() if p > 0 and a not in legal]
            if bad:
                raise ValueError(f"{mover.name} gives probability to illegal moves {bad} on board {list(board)}")
            total = sum(dist.values())
            if total <= 0:
                raise ValueError(f"{mover.name} gives no probability to any move on board {list(board)}")
            acc = [0.0, 0.0, 0.0]
            for a, p in dist.items():
                if p > 0:
                    sub = visit(game.place(board, a, turn))
                    for i in range(3):
                        acc[i] += p / total * sub[i]
            result = (acc[0], acc[1], acc[2])
        memo[board] = result
        return result

    try:
        return visit((0,) * 9)
    except _Unknown:
        return None
