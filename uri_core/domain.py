"""The game contract: the Domain every game implements, and finding games by name.

Games are found through the entry-point group `uri.domains`, so a user's own game plugs in as its
own package (`[project.entry-points."uri.domains"] mygame = "mypkg:MyDomain"`) without a change here;
docs/adding-a-game.md walks through one. What a game must provide is abstract below; what it may provide
has a default that says "this game has none":

| capability | default | what the core does with it |
|---|---|---|
| `presets()` | none | `<preset>` for this game is the game's own preset of that name, in place of the core's |
| `opponents()` | (required) | the other side of the real environment; the evaluation plays the learner against each |
| `players()` | `opponents()` | built-in players of the learner's side (`uri evaluate --policy NAME`) |
| `baselines` | none | players the evaluation scores beside the learned policy against every opponent |
| `exact_outcome()` | None | exact (win, draw, loss) where both move distributions are known |
| `exact_opponents()` | none | the opponents `exact_outcome` covers (the book ablation evaluates against these only) |
| `levels()`, `evaluate_level()` | none | the game's built-in AI at named levels (`uri evaluate --level`) |
| `terminal_side` | None | `uri play`: "opponent" (a person plays the environment's other side against the policy) or "player" (a person plays the learner's side, the policy's move shown) |
| `sim_responder()` | None | the offline simulated provider `sim/<game>`; without it the game runs with real models only |
| `generate_tutorial()` | none | `uri book`: a tutorial written from expert trajectories |
| `symmetries()` | none | `introspect.augment_symmetries`: the training also learns from every imagined trajectory's images |

**How the environment reports the state**: `make_env()` returns a gymnasium env whose `reset()` and every
`step()` put the state dict (the one `state_text`, `state_vector`, `legal_actions` and the players read) in
`info["state"]`, and, when a game ends, may put `"win"`, `"draw"` or `"loss"` (the learner's) in
`info["outcome"]`; without it the sign of the return decides. tests/test_game_contract.py checks every
registered game against this contract.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

# the game's errors, defined in uri_core.errors and imported from here by the games
from uri_core.errors import DomainError, IllegalAction, InvalidState  # noqa: F401

if TYPE_CHECKING:
    import gymnasium

    from uri_core.sim.request import SimResponder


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
    # the names pseudocode may use besides the observation's own fields, and one snippet per kind written with
    # them (the paper's element_type_code_example_dict): extract, aggregate and instantiate show both
    code_vocabulary: str = ""
    code_example: dict[str, str] = Field(default_factory=dict)
    # what a dynamics answer's next_state holds; a game that asks for some fields only completes the rest
    # (Domain.complete_next_state)
    next_state_keys: str = "every field of the observation, updated"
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


@dataclass(frozen=True)
class Symmetry:
    """A transformation of the game under which it stays the same game: applied to a legal transition's state,
    action and next state together, it gives a legal transition with the same reward and the same end (Tic-Tac-Toe:
    a rotation or reflection of the board, its action the cell the move's cell lands on)."""

    name: str
    state: Callable[[dict[str, Any]], dict[str, Any]]
    action: Callable[[int], int]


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
    # players of players() the evaluation scores beside the learned policy, against every opponent
    baselines: tuple[str, ...] = ()
    # uri play: which side a person plays in the terminal, or None where the game cannot be played there
    terminal_side: Literal["opponent", "player"] | None = None

    def presets(self) -> dict[str, dict[str, Any]]:
        """The game's own presets (name -> settings), each used in place of the core's preset of that name."""
        return {}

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
        """The action as the prompts show it: its index first, then what it means."""
        return str(action)

    def state_from_text(self, text: str) -> dict[str, Any]:
        """The state that state_text wrote (its inverse); raises InvalidState saying what is wrong. The
        simulated provider reads the prompts' states through it, so a game with a sim_responder has one."""
        raise NotImplementedError(f"the game {self.name!r} cannot read its state back from text")

    def complete_next_state(self, state: dict[str, Any], action: int, proposed: dict[str, Any]) -> dict[str, Any]:
        """The whole next state from a dynamics answer's next_state (sim_info.next_state_keys), before the
        game checks it (check_next_state); raises InvalidState naming what the answer lacks. By default the
        answer is the whole state; a game that asks for a few key fields fills in the rest (the paper's
        PostProcessObs)."""
        return proposed

    def next_state_answer(self, state: dict[str, Any], next_state: dict[str, Any]) -> dict[str, Any]:
        """What a dynamics answer writes of `next_state` (reached from `state`): the inverse of
        complete_next_state, by default the whole state."""
        return next_state

    # ------------------------------------------------ the imaginary MDP
    @abstractmethod
    def initial_states(self, n: int, seed: int) -> list[dict[str, Any]]: ...

    def sampled_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` states drawn from the game's state space where the learner is to move (the paper's section 5.3:
        initial states "sampled from S"), the starts of the share `rehearse.sampled_starts` of trajectories."""
        raise ValueError(f"{self.name} samples no states from its state space: set rehearse.sampled_starts to 0")

    def symmetries(self) -> tuple[Symmetry, ...]:
        """The game's symmetries other than the identity (introspect.augment_symmetries trains on every imagined
        trajectory and its image under each); none by default."""
        return ()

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
    def make_env(self, opponent: str | Opponent = "random", **kwargs: Any) -> gymnasium.Env:
        """The real game against `opponent`; `reset()` and `step()` put the state dict in `info["state"]`
        and, at the end, may put the learner's "win", "draw" or "loss" in `info["outcome"]`."""

    @abstractmethod
    def opponents(self) -> dict[str, Any]:
        """Built-in opponent names -> factories taking keyword arguments (gateway=..., store=... for LLM ones)."""

    def players(self) -> dict[str, Any]:
        """Built-in players of the learner's side (name -> factory, as opponents()); by default the opponents,
        where both sides play the same game (Tic-Tac-Toe)."""
        return self.opponents()

    def exact_opponents(self) -> list[str]:
        """The opponents against which exact_outcome() gives an exact result for a player whose move
        distribution is known."""
        return []

    def levels(self) -> list[str]:
        """The built-in AI's named levels, played by evaluate_level()."""
        return []

    def evaluate_level(self, policy: str, level: str, games: int, **kwargs: Any) -> Any:
        """`games` matches of `policy` (a name of players() or a policy path) against the built-in AI at `level`."""
        raise NotImplementedError(f"{self.name} has no built-in AI levels")

    def generate_tutorial(self, gateway: Any, out: Path, **kwargs: Any) -> dict[str, Any]:
        """A tutorial written from expert trajectories through the gateway (appendix A.2)."""
        raise NotImplementedError(f"{self.name} cannot write a tutorial from trajectories")

    def exact_outcome(self, player: Opponent, opponent: Opponent) -> tuple[float, float, float] | None:
        """Exact (win, draw, loss) of `player` (moving first) against `opponent`, where the game tree is small
        enough and both move distributions are known; None where it cannot be computed."""
        return None

    def reference_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` real states where the learner is to move, shown beside the imaginary ones (paper figure 6): by
        default from `reference_player` playing itself in the real environment; [] where the game has none."""
        if self.reference_player is None:
            return []
        factories = {**self.opponents(), **self.players()}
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

    def estimate_assumptions(self, preset: str) -> dict[str, Any]:
        """The game's own values of uri_core.estimate.Assumptions for a preset (what a model's answers decide:
        pieces per paragraph, their size, thoughts, re-asks), measured on its runs; {} keeps the generic ones."""
        return {}

    def ablation_books(self) -> dict[str, Path]:
        """Other books the book ablation learns from (name -> file), beside the game's book and no book."""
        return {}

    # ------------------------------------------------ the offline simulator
    def sim_responder(self) -> SimResponder | None:
        """The offline simulated provider's answers for this game, or None: then only real models play it."""
        return None


def require_symmetries(domain: Domain) -> tuple[Symmetry, ...]:
    """The game's symmetries; a ValueError naming the setting where it has none."""
    symmetries = domain.symmetries()
    if not symmetries:
        raise ValueError(f"{domain.name} has no symmetries (Domain.symmetries): set introspect.augment_symmetries "
                         "to false")
    return symmetries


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
