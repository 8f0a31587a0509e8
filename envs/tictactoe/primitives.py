"""The perception primitives of Tic-Tac-Toe: everything the simulator's pseudocode can see of a board.

A board is a list of 9 cells numbered 0 1 2 / 3 4 5 / 6 7 8 from the top-left, each EMPTY (0), X (1) or
O (2). These are the names the pseudocode may use, and all the simulator knows of the game besides the
mechanics of a move (a mark goes into an empty cell, the other player replies, X moves first):

| name | what it is |
|---|---|
| `EMPTY`, `X`, `O` | the cell values 0, 1, 2 |
| `CELLS` | the nine cells 0..8 |
| `CENTRE` (`CENTER`) | cell 4 |
| `CORNERS` | cells 0, 2, 6, 8 |
| `EDGES` (`SIDES`) | cells 1, 3, 5, 7 |
| `LINES` | the eight lines: three rows, three columns, two diagonals (triples of cells) |
| `opponent(mark)` | the other mark |
| `empty_cells(board)` | the empty cells, in order |
| `count(board, line, mark)` | how many cells of `line` hold `mark` |
| `place(board, cell, mark)` | a copy of the board with `mark` in `cell` |
| `has_line(board, mark)` | whether `mark` fills a whole line |
| `winning_cells(board, mark)` | the empty cells that would complete a line of `mark` (a line with two of `mark` and one empty cell) |
| `opposite(cell)` | the cell mirrored through the centre (0 <-> 8, 2 <-> 6, 1 <-> 7, 3 <-> 5) |
| `choice(cells)` | any one of the cells (None if there are none) |
| `avoid(cells)` | states that the cells are not to be played (a prohibition) |

Nothing here looks further ahead than placing one mark on a copy of the board.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

EMPTY, X, O = 0, 1, 2  # noqa: E741 (the game names its marks X and O)
CELLS = tuple(range(9))
CENTRE = 4
CORNERS = (0, 2, 6, 8)
EDGES = (1, 3, 5, 7)
LINES: tuple[tuple[int, int, int], ...] = (
    (0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))


def opponent(mark: int) -> int:
    return O if mark == X else X


def empty_cells(board: Sequence[int]) -> list[int]:
    return [i for i, v in enumerate(board) if v == EMPTY]


def count(board: Sequence[int], line: Sequence[int], mark: int) -> int:
    return sum(1 for i in line if board[i] == mark)


def place(board: Sequence[int], cell: int, mark: int) -> list[int]:
    out = list(board)
    out[cell] = mark
    return out


def has_line(board: Sequence[int], mark: int) -> bool:
    return any(all(board[i] == mark for i in line) for line in LINES)


def winning_cells(board: Sequence[int], mark: int) -> list[int]:
    cells = set()
    for line in LINES:
        if count(board, line, mark) == 2 and count(board, line, EMPTY) == 1:
            cells.update(i for i in line if board[i] == EMPTY)
    return sorted(cells)


def opposite(cell: int) -> int:
    return 8 - cell


def table() -> dict[str, Any]:
    """The names the pseudocode sees (without the effect primitives `choice` and `avoid`, which a role binds)."""
    return {"EMPTY": EMPTY, "X": X, "O": O, "CELLS": list(CELLS), "CENTRE": CENTRE, "CENTER": CENTRE,
            "CORNERS": list(CORNERS), "EDGES": list(EDGES), "SIDES": list(EDGES),
            "LINES": [list(line) for line in LINES], "opponent": opponent, "empty_cells": empty_cells,
            "count": count, "place": place, "has_line": has_line, "winning_cells": winning_cells,
            "opposite": opposite}
