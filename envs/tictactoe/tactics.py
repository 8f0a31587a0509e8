"""What a player does in every reachable position where X is to move: does it take an available win, block
a must-block and play a game-theoretically optimal move? Independent of how the games from the empty board
go, so a position that play rarely reaches counts as much as the opening.

- a win position: X has an empty cell that completes its line; the move takes a win if it is such a cell;
- a must-block position: O has such a cell and X has none; the move blocks if it is one of O's cells (with
  two threats no move saves the game, and blocking either counts);
- optimal: the move's exact minimax value (game.move_values) is the position's best.

A player's share in a class is the mean, over the class's positions, of the probability its move
distribution gives the good moves (for a greedy policy: the share of positions where its move is good).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from envs.tictactoe import game
from uri_core.domain import Opponent

TACTICS = ("win", "block", "optimal")


@dataclass(frozen=True)
class TacticShare:
    """One tactic: the positions where it applies and the (probability-weighted) number where it was played."""

    tactic: str
    positions: int
    played: float

    @property
    def share(self) -> float:
        return self.played / self.positions if self.positions else float("nan")


def good_moves(board: game.Board) -> dict[str, set[int]]:
    """Per tactic that applies on `board` (X to move), the moves that play it."""
    wins = set(game.winning_cells(board, game.X))
    out = {"optimal": set(game.optimal_moves(board, game.X))}
    if wins:
        out["win"] = wins
    else:
        blocks = set(game.winning_cells(board, game.O))
        if blocks:
            out["block"] = blocks
    return out


def tactic_shares(player: Opponent, boards: Iterable[game.Board] | None = None) -> dict[str, TacticShare]:
    """The player's shares over `boards` (default: every reachable position with X to move, the game not
    over); the player must give its move distribution (Opponent.distribution)."""
    positions = {t: 0 for t in TACTICS}
    played = {t: 0.0 for t in TACTICS}
    for board in game.positions_to_move(game.X) if boards is None else boards:
        if game.is_over(board) or game.to_move(board) != game.X:
            raise ValueError(f"board {list(board)} is not a position with X to move and the game on")
        dist = player.distribution(game.make_state(board, game.X))
        if dist is None:
            raise ValueError(f"{player.name} gives no move distribution: its tactics cannot be read exactly")
        total = sum(p for p in dist.values() if p > 0)
        illegal = [a for a, p in dist.items() if p > 0 and board[a] != game.EMPTY]
        if total <= 0 or illegal:
            raise ValueError(f"{player.name} gives no legal move on board {list(board)} (illegal: {illegal})")
        for tactic, moves in good_moves(board).items():
            positions[tactic] += 1
            played[tactic] += sum(dist.get(a, 0.0) for a in moves) / total
    return {t: TacticShare(t, positions[t], played[t]) for t in TACTICS}


def shares_row(name: str, shares: dict[str, TacticShare]) -> dict[str, Any]:
    """One JSON-ready row: the player's name, then per tactic its positions, played count and share."""
    row: dict[str, Any] = {"policy": name}
    for t, s in shares.items():
        row |= {f"{t}_{k}": v for k, v in asdict(s).items() if k != "tactic"} | {f"{t}_share": round(s.share, 4)}
    return row


class DataPlayer(Opponent):
    """The moves a dataset made, as a player: in each board it holds, the share of its rows per move (the
    behaviour policy as the data shows it); `boards` are the positions with X to move that it covers."""

    name = "data"

    def __init__(self, rows: Iterable[tuple[dict[str, Any], int]]) -> None:
        self.counts: dict[game.Board, dict[int, int]] = {}
        for state, action in rows:
            board, turn = game.parse_state(state)
            if turn != game.X or game.is_over(board) or board[action] != game.EMPTY:
                continue
            by_move = self.counts.setdefault(board, {})
            by_move[action] = by_move.get(action, 0) + 1

    @property
    def boards(self) -> list[game.Board]:
        reachable = set(game.positions_to_move(game.X))
        return [b for b in self.counts if b in reachable]

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        board, _ = game.parse_state(state)
        by_move = self.counts[board]
        n = sum(by_move.values())
        return {a: c / n for a, c in by_move.items()}

    def act(self, state: dict[str, Any], rng: Any) -> int:
        dist = self.distribution(state)
        moves = sorted(dist)
        return int(moves[int(rng.choice(len(moves), p=[dist[a] for a in moves]))])
