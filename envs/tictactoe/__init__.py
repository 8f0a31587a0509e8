"""Tic-Tac-Toe (paper section 6.1, appendices A, D, F.3) as a uri Domain."""

from __future__ import annotations

import functools
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from envs.tictactoe import game
from envs.tictactoe.env import ENV_ID, TicTacToeEnv, register
from envs.tictactoe.observation import state_from_text
from envs.tictactoe.players import MinimaxNoisePlayer, MinimaxPlayer, RandomPlayer
from uri_core.domain import Domain, IllegalAction, InvalidState, Opponent, SimInfo, Symmetry
from uri_core.players import llm_players

register()

_HERE = Path(__file__).parent
_ENV_KWARGS = ("illegal", "illegal_reward", "render_mode")

__all__ = ["ENV_ID", "TicTacToeDomain", "TicTacToeEnv", "RandomPlayer", "MinimaxPlayer", "MinimaxNoisePlayer"]


class TicTacToeDomain(Domain):
    name = "tictactoe"
    n_actions = 9
    state_dim = 28  # one-hot of each cell (empty, X, O) and 1.0 when X is to move
    reference_player = "minimax-noise"
    terminal_side = "opponent"   # you play O against the trained policy

    @cached_property
    def sim_info(self) -> SimInfo:
        return SimInfo.load(_HERE / "sim_info.yaml")

    def book_path(self) -> Path:
        return _HERE / "book" / "tictactoe.md"

    def estimate_assumptions(self, preset: str) -> dict[str, Any]:
        import yaml

        measured = yaml.safe_load((_HERE / "estimate.yaml").read_text(encoding="utf-8"))
        return measured.get(preset) or measured["default"]

    def presets(self) -> dict[str, dict[str, Any]]:
        """The demo starts half its trajectories from positions sampled from the reachable ones with X to move, and
        CQL also trains on every trajectory's images under the board's symmetries: from the empty board alone its
        data covers little of the board, and a block learned in one position carries to its 7 images only when
        they are in the data (docs/tictactoe-coverage.md)."""
        from uri_core.settings import PRESETS
        demo = PRESETS["demo"]
        return {"demo": {**demo, "rehearse": {**demo.get("rehearse", {}), "sampled_starts": 0.5},
                         "introspect": {**demo["introspect"], "augment_symmetries": True}}}

    def ablation_books(self) -> dict[str, Path]:
        folder = _HERE / "ablation"
        return {"without strategy": folder / "no_strategy.md", "contrarian": folder / "contrarian.md",
                "priorities reversed": folder / "reversed.md"}

    def state_text(self, state: dict[str, Any]) -> str:
        board, turn = self._parse(state)
        mark = "X" if turn == game.X else "O"
        return (f"Board (cells 0-8, row by row):\n{game.grid_text(board)}\n"
                f"board: {list(board)}\nplayer_turn: {turn} ({mark} to move)\n"
                f"available positions: {game.empty_cells(board)}")

    def action_text(self, action: int) -> str:
        return f"{action} (place the mark in cell {action})"

    def state_from_text(self, text: str) -> dict[str, Any]:
        try:
            return state_from_text(text)
        except ValueError as err:
            raise InvalidState(f"observation: {err}") from err

    # ------------------------------------------------------------------ imaginary MDP
    def initial_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        return [game.make_state((0,) * 9, game.X) for _ in range(n)]

    def sampled_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` positions drawn uniformly, with replacement, from the 2,423 reachable ones where the game is not
        over and X is to move (the empty board among them)."""
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        pool = game.positions_to_move(game.X)
        picks = np.random.default_rng(seed).integers(len(pool), size=n)
        return [game.make_state(pool[int(i)], game.X) for i in picks]

    def symmetries(self) -> tuple[Symmetry, ...]:
        """The board's 7 rotations and reflections other than the identity: each maps lines to lines, so a move,
        its reply, the reward and the game's end all carry over to the image."""
        return tuple(Symmetry(name, functools.partial(_transform_state, cells), cells.__getitem__)
                     for name, cells in game.SYMMETRIES.items() if name != "identity")

    def state_vector(self, state: dict[str, Any]) -> np.ndarray:
        board, turn = self._parse(state)
        vec = np.zeros(self.state_dim, dtype=np.float32)
        for i, v in enumerate(board):
            vec[i * 3 + v] = 1.0
        vec[27] = 1.0 if turn == game.X else 0.0
        return vec

    def legal_actions(self, state: dict[str, Any]) -> list[int]:
        board, _ = self._parse(state)
        return [] if game.is_over(board) else game.empty_cells(board)

    def is_terminal(self, state: dict[str, Any]) -> bool:
        return game.is_over(self._parse(state)[0])

    def check_action(self, state: dict[str, Any], action: int) -> None:
        board, _ = self._parse(state)
        if isinstance(action, bool) or not isinstance(action, int | np.integer):
            raise IllegalAction(f"action must be an integer cell 0-8, got {action!r}")
        if not 0 <= action <= 8:
            raise IllegalAction(f"action {action} is outside the board (cells 0-8)")
        if game.is_over(board):
            raise IllegalAction("the game is already over; no move is legal")
        if board[action] != game.EMPTY:
            raise IllegalAction(f"cell {action} is occupied by {'X' if board[action] == 1 else 'O'}; "
                                f"empty cells are {game.empty_cells(board)}")

    def check_next_state(self, state: dict[str, Any], action: int, next_state: dict[str, Any]) -> dict[str, Any]:
        board, turn = self._parse(state)
        try:
            self.check_action(state, action)
        except IllegalAction as err:
            raise InvalidState(f"no next state for an illegal action: {err}") from err
        try:
            nxt, nturn = game.parse_state(next_state)
        except ValueError as err:
            raise InvalidState(f"next_state: {err}") from err
        opp = game.other(turn)
        mover, other = ("X", "O") if turn == game.X else ("O", "X")
        if nxt[action] != turn:
            raise InvalidState(f"cell {action} (the action) must hold {mover}'s mark, it holds {nxt[action]}")
        changed = [i for i in range(9) if board[i] != game.EMPTY and nxt[i] != board[i]]
        if changed:
            raise InvalidState(f"earlier marks changed at cells {changed}")
        extra_own = [i for i in range(9) if i != action and board[i] == game.EMPTY and nxt[i] == turn]
        if extra_own:
            raise InvalidState(f"{mover} gets one mark per move, but the next state adds {mover} marks at {extra_own}")
        replies = [i for i in range(9) if board[i] == game.EMPTY and nxt[i] == opp]
        after = game.place(board, action, turn)
        if game.is_over(after):
            if replies:
                raise InvalidState(f"the game ends with {mover}'s move at {action}, but {other} replies at {replies}")
            return game.make_state(after, opp)
        if not replies:
            raise InvalidState(f"the game is not over after {mover}'s move at {action}: {other}'s reply is missing")
        if len(replies) > 1:
            raise InvalidState(f"{other} replies once, but the next state adds {other} marks at {replies}")
        if game.is_over(nxt):
            return game.make_state(nxt, turn)
        if nturn != turn:
            raise InvalidState(f"player_turn must be {turn} ({mover} to move again), got {nturn}")
        return game.make_state(nxt, turn)

    def _parse(self, state: dict[str, Any]) -> tuple[game.Board, int]:
        try:
            return game.parse_state(state)
        except ValueError as err:
            raise InvalidState(f"state: {err}") from err

    # ------------------------------------------------------------------ the real game
    def opponents(self) -> dict[str, Any]:
        return {"random": lambda **_: RandomPlayer(), "minimax": lambda **_: MinimaxPlayer(),
                "minimax-noise": lambda eps=0.3, **_: MinimaxNoisePlayer(eps),
                **llm_players(self)}

    def make_env(self, opponent: str | Opponent = "random", **kwargs: Any) -> TicTacToeEnv:
        env_kwargs = {k: kwargs.pop(k) for k in _ENV_KWARGS if k in kwargs}
        if isinstance(opponent, str):
            factories = self.opponents()
            if opponent not in factories:
                raise ValueError(f"unknown opponent {opponent!r}; known: {', '.join(factories)}")
            opponent = factories[opponent](**kwargs)
        return TicTacToeEnv(opponent=opponent, **env_kwargs)

    def exact_opponents(self) -> list[str]:
        return ["random", "minimax", "minimax-noise"]

    def exact_outcome(self, player: Opponent, opponent: Opponent) -> tuple[float, float, float] | None:
        from envs.tictactoe.exact import exact_outcome
        return exact_outcome(player, opponent)

    def generate_tutorial(self, gateway: Any, out: Path, **kwargs: Any) -> dict[str, Any]:
        """Appendix A.2's tutorial from minimax games, written through the gateway (see tutorial.py)."""
        from envs.tictactoe.tutorial import generate
        return generate(gateway, self, out, **kwargs)

    def sim_responder(self):
        from envs.tictactoe.sim import TicTacToeResponder
        return TicTacToeResponder()


def _transform_state(cells: tuple[int, ...], state: dict[str, Any]) -> dict[str, Any]:
    board, turn = game.parse_state(state)
    return game.make_state(game.transform(board, cells), turn)
