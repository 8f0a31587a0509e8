"""The gymnasium environment `uri/TicTacToe-v0`: the learner plays X and moves first, the opponent moves
inside the environment. Observation: the 9 cells (0 empty, 1 X, 2 O) then whose turn (1 X, 2 O)."""

from __future__ import annotations

from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.tictactoe import game
from uri_core.domain import Opponent

ENV_ID = "uri/TicTacToe-v0"


def _resolve(opponent: str | Opponent, **kwargs: Any) -> Opponent:
    if isinstance(opponent, Opponent):
        return opponent
    from envs.tictactoe.players import MinimaxNoisePlayer, MinimaxPlayer, RandomPlayer

    simple = {"random": RandomPlayer, "minimax": MinimaxPlayer, "minimax-noise": MinimaxNoisePlayer}
    if opponent not in simple:
        raise ValueError(f"unknown opponent {opponent!r} for the environment; give one of {', '.join(simple)} "
                         "or an Opponent instance")
    return simple[opponent](**kwargs)


class TicTacToeEnv(gym.Env):
    metadata = {"render_modes": ["ansi"]}

    def __init__(self, opponent: str | Opponent = "random", illegal: Literal["loss", "raise"] = "loss",
                 illegal_reward: float = -1.0, render_mode: str | None = None,
                 opponent_kwargs: dict[str, Any] | None = None) -> None:
        if illegal not in ("loss", "raise"):
            raise ValueError(f"illegal must be 'loss' or 'raise', got {illegal!r}")
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.opponent = _resolve(opponent, **(opponent_kwargs or {}))
        self.illegal = illegal
        self.illegal_reward = float(illegal_reward)
        self.render_mode = render_mode
        self.observation_space = spaces.Box(low=0, high=2, shape=(10,), dtype=np.int64)
        self.action_space = spaces.Discrete(9)
        self.board: game.Board = (0,) * 9
        self.done = False

    # ------------------------------------------------------------------ helpers
    def _obs(self) -> np.ndarray:
        return np.array([*self.board, game.to_move(self.board)], dtype=np.int64)

    def state(self) -> dict[str, Any]:
        return game.make_state(self.board, game.to_move(self.board))

    def _info(self, **extra: Any) -> dict[str, Any]:
        mask = np.array([1 if v == 0 and not self.done else 0 for v in self.board], dtype=np.int8)
        return {"action_mask": mask, "state": self.state(), **extra}

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new game from the empty board, or from the position `options["state"]` (a state of the game, the
        learner to move)."""
        super().reset(seed=seed)
        self.board, self.done = (0,) * 9, False
        if options and options.get("state") is not None:
            board, turn = game.parse_state(options["state"])
            if game.is_over(board) or turn != game.to_move(board):
                raise ValueError(f"cannot start from {options['state']}: the game is over or it is not that "
                                 "mark's turn")
            self.board = tuple(board)
        return self._obs(), self._info()

    def step(self, action: Any):
        if self.done:
            raise RuntimeError("step() called on a finished game; call reset()")
        try:
            cell = int(action)
        except (TypeError, ValueError) as err:
            raise ValueError(f"action must be a cell index 0-8, got {action!r}") from err
        if not 0 <= cell <= 8 or self.board[cell] != game.EMPTY:
            why = "outside the board" if not 0 <= cell <= 8 else f"cell {cell} is occupied"
            if self.illegal == "raise":
                raise ValueError(f"illegal move {cell}: {why}")
            self.done = True
            return self._obs(), self.illegal_reward, True, False, self._info(outcome="loss", illegal=True,
                                                                             reason=why)
        self.board = game.place(self.board, cell, game.X)
        outcome = self._outcome()
        if outcome is None:
            reply = self.opponent.act(self.state(), self.np_random)
            if reply not in game.empty_cells(self.board):
                raise RuntimeError(f"opponent {self.opponent.name} played illegal move {reply}")
            self.board = game.place(self.board, int(reply), game.O)
            outcome = self._outcome()
        self.done = outcome is not None
        reward = {"win": 1.0, "loss": -1.0}.get(outcome or "", 0.0)
        extra = {"outcome": outcome} if outcome else {}
        return self._obs(), reward, self.done, False, self._info(**extra)

    def _outcome(self) -> str | None:
        w = game.winner(self.board)
        if w:
            return "win" if w == game.X else "loss"
        return "draw" if game.EMPTY not in self.board else None

    def render(self) -> str | None:
        if self.render_mode == "ansi":
            return game.grid_text(self.board) + "\n"
        return None


def register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="envs.tictactoe.env:TicTacToeEnv")
