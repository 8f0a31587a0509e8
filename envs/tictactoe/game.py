"""Tic-Tac-Toe rules on a board of 9 ints (0 empty, 1 X, 2 O), and the exact game values."""

from __future__ import annotations

import functools
from typing import Any

from envs.tictactoe.primitives import CENTRE, CORNERS, EDGES, EMPTY, LINES, O, X  # noqa: F401 (re-exported)

OPPOSITE = {0: 8, 2: 6, 6: 2, 8: 0}
Board = tuple[int, ...]


def other(player: int) -> int:
    return O if player == X else X


def winner(board: Board) -> int:
    """1 or 2 for the player with three in a line, else 0."""
    for a, b, c in LINES:
        if board[a] != EMPTY and board[a] == board[b] == board[c]:
            return board[a]
    return 0


def empty_cells(board: Board) -> list[int]:
    return [i for i, v in enumerate(board) if v == EMPTY]


def is_over(board: Board) -> bool:
    return winner(board) != 0 or EMPTY not in board


def to_move(board: Board) -> int:
    """Whose turn it is on a board reached by play from the empty board (X moves first)."""
    return X if board.count(X) == board.count(O) else O


def place(board: Board, cell: int, player: int) -> Board:
    return board[:cell] + (player,) + board[cell + 1:]


def winning_cells(board: Board, player: int) -> list[int]:
    """Empty cells that complete a line of `player`."""
    cells = set()
    for line in LINES:
        marks = [board[i] for i in line]
        if marks.count(player) == 2 and marks.count(EMPTY) == 1:
            cells.add(line[marks.index(EMPTY)])
    return sorted(cells)


def fork_cells(board: Board, player: int) -> list[int]:
    """Empty cells after which `player` threatens to win in two different cells."""
    return [c for c in empty_cells(board) if len(winning_cells(place(board, c, player), player)) >= 2]


@functools.cache
def value(board: Board, player: int) -> int:
    """The game value for `player` to move on `board` under perfect play: +1 win, 0 draw, -1 loss."""
    w = winner(board)
    if w:
        return 1 if w == player else -1
    cells = empty_cells(board)
    if not cells:
        return 0
    return max(-value(place(board, c, player), other(player)) for c in cells)


@functools.cache
def reachable_boards() -> tuple[Board, ...]:
    """Every board that legal play from the empty board reaches (X first, no move after the game is over):
    5,478, in the order a depth-first walk meets them."""
    seen: dict[Board, None] = {}
    stack: list[Board] = [(EMPTY,) * 9]
    while stack:
        board = stack.pop()
        if board in seen:
            continue
        seen[board] = None
        if not is_over(board):
            turn = to_move(board)
            stack.extend(place(board, c, turn) for c in reversed(empty_cells(board)))
    return tuple(seen)


@functools.cache
def positions_to_move(player: int) -> tuple[Board, ...]:
    """The reachable boards where the game is not over and `player` is to move (X: 2,423, the empty board
    first)."""
    return tuple(b for b in reachable_boards() if not is_over(b) and to_move(b) == player)


def move_values(board: Board, player: int) -> dict[int, int]:
    """Each legal move's game value for `player`."""
    return {c: -value(place(board, c, player), other(player)) for c in empty_cells(board)}


def optimal_moves(board: Board, player: int) -> list[int]:
    values = move_values(board, player)
    if not values:
        return []
    best = max(values.values())
    return [c for c, v in values.items() if v == best]


def _cell_map(transform) -> tuple[int, ...]:
    """Where each cell goes under a map of (row, column) on the 3x3 grid."""
    return tuple(3 * r + c for r, c in (transform(i // 3, i % 3) for i in range(9)))


# The board's 8 symmetries (the dihedral group of the square) as cell maps: a mark in cell i moves to cell m[i].
SYMMETRIES: dict[str, tuple[int, ...]] = {
    "identity": _cell_map(lambda r, c: (r, c)),
    "rotate 90": _cell_map(lambda r, c: (c, 2 - r)),
    "rotate 180": _cell_map(lambda r, c: (2 - r, 2 - c)),
    "rotate 270": _cell_map(lambda r, c: (2 - c, r)),
    "mirror left-right": _cell_map(lambda r, c: (r, 2 - c)),
    "mirror top-bottom": _cell_map(lambda r, c: (2 - r, c)),
    "mirror main diagonal": _cell_map(lambda r, c: (c, r)),
    "mirror anti-diagonal": _cell_map(lambda r, c: (2 - c, 2 - r)),
}


def transform(board: Board, cells: tuple[int, ...]) -> Board:
    """The board with the mark of each cell i moved to cell cells[i]."""
    out = [EMPTY] * 9
    for i, v in enumerate(board):
        out[cells[i]] = v
    return tuple(out)


def parse_state(state: dict[str, Any]) -> tuple[Board, int]:
    """The board and the player to move of a state dict; ValueError naming the bad field."""
    if not isinstance(state, dict):
        raise ValueError(f"a state must be an object with board and player_turn, got {type(state).__name__}")
    board = state.get("board")
    if not isinstance(board, list | tuple) or len(board) != 9:
        raise ValueError(f"board must be a list of 9 cells, got {board!r}")
    if any(isinstance(v, bool) or not isinstance(v, int) or v not in (0, 1, 2) for v in board):
        raise ValueError(f"board cells must be 0 (empty), 1 (X) or 2 (O), got {list(board)!r}")
    turn = state.get("player_turn")
    if isinstance(turn, bool) or turn not in (1, 2):
        raise ValueError(f"player_turn must be 1 (X) or 2 (O), got {turn!r}")
    return tuple(board), int(turn)


def make_state(board: Board, turn: int) -> dict[str, Any]:
    return {"board": list(board), "player_turn": int(turn)}


def grid_text(board: Board) -> str:
    sym = {0: " ", 1: "X", 2: "O"}
    rows = [" | ".join(sym[board[r * 3 + c]] for c in range(3)) for r in range(3)]
    return "\n---------\n".join(rows)
