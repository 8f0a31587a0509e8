"""The state read back from the observation text the prompts show (TicTacToeDomain.state_text writes it)."""

from __future__ import annotations

import json
import re
from typing import Any

_BOARD = re.compile(r"^board: (\[[^\]\n]*\])$", re.MULTILINE)
_TURN = re.compile(r"^player_turn: (\d+)", re.MULTILINE)


def state_from_text(text: str) -> dict[str, Any]:
    """{board, player_turn} from the text's 'board: [...]' and 'player_turn: N' lines; ValueError where they are
    missing or hold something else than nine cells of 0, 1 or 2 and a turn of 1 or 2."""
    board, turn = _BOARD.search(text), _TURN.search(text)
    if board is None or turn is None:
        raise ValueError("the observation text lacks its 'board: [...]' or 'player_turn: N' line")
    cells = json.loads(board[1])
    if len(cells) != 9 or any(isinstance(v, bool) or v not in (0, 1, 2) for v in cells):
        raise ValueError(f"board must be nine cells of 0 (empty), 1 (X) or 2 (O), got {cells!r}")
    if int(turn[1]) not in (1, 2):
        raise ValueError(f"player_turn must be 1 (X) or 2 (O), got {turn[1]}")
    return {"board": cells, "player_turn": int(turn[1])}
