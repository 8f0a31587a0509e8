"""The Domain protocol every game implements, and finding games by name.

Games are found through the entry-point group `uri.domains`, so a user's own game plugs in as its
own package (`[project.entry-points."uri.domains"] mygame = "mypkg:MyDomain"`) without a change here.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, model_validator

if TYPE_CHECKING:
    import gymnasium

    from uri_core.llm.sim import SimResponder


class DomainError(ValueError):
    """An LLM's proposal is wrong for the game; the message says what is wrong."""


class IllegalAction(DomainError):
    pass


class InvalidState(DomainError):
    pass


class SimInfo(BaseModel):
    """The simulator information |M| of appendix F.3/F.4, loaded from a game's sim_info.yaml."""

    model_config = ConfigDict(extra="allow")

    task_info: str
    knowledge_type: dict[str, str]          # kind -> what that knowledge describes
    knowledge_function_example: dict[str, str]
    knowledge_format: dict[str, str]        # kind -> the function's signature
    observation_space_desc: str
    action_space_desc: str
    hints: dict[str, str]                   # role (policy|dynamics|reward) -> hints for inference
    inference_format_example: dict[str, str]
    scope_fields: str                       # what a scope lists for this game (prompts 13/14)
    reward_range: tuple[float, float] | None = None  # (lowest, highest) reward a move can get; None: unbounded

    @model_validator(mode="after")
    def _check_reward_range(self) -> SimInfo:
        if self.reward_range is not None and self.reward_range[0] > self.reward_range[1]:
            raise ValueError(f"reward_range {list(self.reward_range)} has its lowest reward above its highest")
        return self

    @classmethod
    def load(cls, path: Path) -> SimInfo:
        with open(path, encoding="utf-8") as fh:
            return cls.model_validate(yaml.safe_load(fh))


class Opponent(ABC):
    """A player that picks a move; `distribution` is set where the move distribution is known exactly."""

    name: str

    @abstractmethod
    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int: ...

    def distribution(self, state: dict[str, Any]) -> dict[int, float] | None:
        return None


class Domain(ABC):
    """A game: what the LLM prompts are filled with, how states are checked, and the real environment."""

    name: str
    n_actions: int
    state_dim: int
    # a built-in player whose self-play gives the real states shown beside the imaginary ones (figure 6)
    reference_player: str | None = None

    # ------------------------------------------------ what the prompts need
    @property
    @abstractmethod
    def sim_info(self) -> SimInfo: ...

    @abstractmethod
    def book_path(self) -> Path:
        """The game's own tutorial book (a file or a folder)."""

    @abstractmethod
    def state_text(self, state: dict[str, Any]) -> str:
        """The state as the prompts show it."""

    def action_text(self, action: int) -> str:
        return str(action)

    # ------------------------------------------------ the imaginary MDP
    @abstractmethod
    def initial_states(self, n: int, seed: int) -> list[dict[str, Any]]: ...

    def sampled_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` states drawn from the game's state space where the learner is to move (the paper's section 5.3:
        initial states "sampled from S"), the starts of the share `rehearse.sampled_starts` of trajectories."""
        raise ValueError(f"{self.name} samples no states from its state space: set rehearse.sampled_starts to 0")

    @abstractmethod
    def state_vector(self, state: dict[str, Any]) -> np.ndarray:
        """A float32 vector of length state_dim, the policy network's input."""

    @abstractmethod
    def legal_actions(self, state: dict[str, Any]) -> list[int]: ...

    @abstractmethod
    def is_terminal(self, state: dict[str, Any]) -> bool: ...

    @abstractmethod
    def check_action(self, state: dict[str, Any], action: int) -> None:
        """Raise IllegalAction saying why `action` cannot be played in `state`."""

    @abstractmethod
    def check_next_state(self, state: dict[str, Any], action: int, next_state: dict[str, Any]) -> dict[str, Any]:
        """Return the proposed next state in canonical form, or raise InvalidState saying what is wrong."""

    # ------------------------------------------------ the real game
    @abstractmethod
    def make_env(self, opponent: str | Opponent = "random", **kwargs: Any) -> gymnasium.Env: ...

    @abstractmethod
    def opponents(self) -> dict[str, Any]:
        """Built-in opponent names -> factories taking keyword arguments (gateway=..., store=... for LLM ones)."""

    def exact_outcome(self, player: Opponent, opponent: Opponent) -> tuple[float, float, float] | None:
        """Exact (win, draw, loss) of `player` (moving first) against `opponent`, where the game tree is small
        enough and both move distributions are known; None where it cannot be computed."""
        return None

    def reference_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` real states where the learner is to move, shown beside the imaginary ones (paper figure 6): by
        default from `reference_player` playing itself in the real environment; [] where the game has none."""
        if self.reference_player is None:
            return []
        factories = self.opponents()
        player, opponent = factories[self.reference_player](), factories[self.reference_player]()
        env = self.make_env(opponent=opponent)
        rng = np.random.default_rng(seed)
        states: list[dict[str, Any]] = []
        game = 0
        while len(states) < n:
            _, info = env.reset(seed=seed + game)
            game += 1
            done = False
            while not done and len(states) < n:
                states.append(info["state"])
                _, _, terminated, truncated, info = env.step(player.act(info["state"], rng))
                done = terminated or truncated
        env.close()
        return states

    def ablation_books(self) -> dict[str, Path]:
        """Other books the book ablation learns from (name -> file), beside the game's book and no book."""
        return {}

    # ------------------------------------------------ the offline simulator
    @abstractmethod
    def sim_responder(self) -> SimResponder: ...


@functools.cache
def _domain_entry_points() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group="uri.domains")}


def domain_names() -> list[str]:
    return sorted(_domain_entry_points())


@functools.cache
def load_domain(name: str) -> Domain:
    eps = _domain_entry_points()
    if name not in eps:
        known = ", ".join(sorted(eps)) or "none installed"
        raise KeyError(f"unknown domain {name!r}; known domains: {known}")
    return eps[name].load()()
