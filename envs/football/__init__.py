"""Google Research Football 11 vs 11 (paper section 6.1, appendices B, E, F.4) as a uri Domain."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from envs.football import state as S
from envs.football.rules import RandomPlayer, RuleBasedAI, ZoneRuleBasedAI
from uri_core.domain import Domain, IllegalAction, Opponent, SimInfo

_HERE = Path(__file__).parent
ENV_ID = "uri/GRF11v11-v0"
INITIAL_STATES = _HERE / "data" / "initial_states.parquet"
# The built-in AI's levels: the paper's public code's difficulties and GRF's stock scenarios.
LEVELS: dict[str, dict[str, Any]] = {
    "paper-easy": {"scenario": "11_vs_11_stochastic", "difficulty": 0.01},
    "paper-medium": {"scenario": "11_vs_11_stochastic", "difficulty": 0.05},
    "paper-hard": {"scenario": "11_vs_11_stochastic", "difficulty": 0.25},
    "stock-easy": {"scenario": "11_vs_11_easy_stochastic"},     # 0.05
    "stock-medium": {"scenario": "11_vs_11_stochastic"},        # 0.6
    "stock-hard": {"scenario": "11_vs_11_hard_stochastic"},     # 0.95
}

__all__ = ["ENV_ID", "LEVELS", "BuiltinAI", "FootballDomain", "RuleBasedAI", "RandomPlayer", "ZoneRuleBasedAI"]


class BuiltinAI(Opponent):
    """GRF's built-in AI at one of LEVELS. The engine plays it; as an Opponent it only names the level
    for `make_env`, so that the shared evaluation flow plays every level."""

    def __init__(self, level: str) -> None:
        if level not in LEVELS:
            raise ValueError(f"unknown level {level!r}; choose one of {list(LEVELS)}")
        self.name = level

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        raise RuntimeError(f"the built-in AI ({self.name}) is played by GRF's engine, not through act()")


def _register() -> None:
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(ENV_ID, entry_point="envs.football.env:GRFEnv")


_register()


class FootballDomain(Domain):
    name = "football"
    n_actions = S.N_ACTIONS
    state_dim = S.STATE_DIM

    @cached_property
    def sim_info(self) -> SimInfo:
        return SimInfo.load(_HERE / "sim_info.yaml")

    def estimate_assumptions(self, preset: str) -> dict[str, Any]:
        import yaml

        measured = yaml.safe_load((_HERE / "estimate.yaml").read_text(encoding="utf-8"))
        return measured.get(preset) or measured["default"]

    def book_path(self) -> Path:
        return _HERE / "book"

    def state_text(self, state: dict[str, Any]) -> str:
        return S.to_text(state)

    def action_text(self, action: int) -> str:
        return f"{action} (action_{S.ACTION_NAMES[action]})"

    def state_from_text(self, text: str) -> dict[str, Any]:
        return S.from_text(text)

    def complete_next_state(self, state: dict[str, Any], action: int, proposed: dict[str, Any]) -> dict[str, Any]:
        from envs.football.post_process import complete
        return complete(state, int(action), proposed)

    def next_state_answer(self, state: dict[str, Any], next_state: dict[str, Any]) -> dict[str, Any]:
        from envs.football.post_process import key_fields
        return key_fields(next_state, state["active_player"])

    def initial_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """`n` states drawn (with replacement beyond the stored count) from the rule-based AI's matches
        against the hard built-in AI, stored in data/initial_states.parquet."""
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        from envs.football.collect import collect_states, load_states, write_states

        if not INITIAL_STATES.exists():  # shipped; remade on demand from 2 matches (about 40 s)
            write_states(collect_states(matches=2, every=30), INITIAL_STATES)
        pool = load_states(INITIAL_STATES)
        rng = np.random.default_rng(seed)
        idx = rng.choice(len(pool), size=n, replace=n > len(pool))
        return [pool[int(i)] for i in idx]

    def reference_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """Real GRF states of the rule-based AI's matches against the hard built-in AI: the stored pool that
        initial_states draws from."""
        return self.initial_states(n, seed)

    def state_vector(self, state: dict[str, Any]) -> np.ndarray:
        return S.to_vector(state)

    def legal_actions(self, state: dict[str, Any]) -> list[int]:
        return list(range(S.N_ACTIONS))

    def is_terminal(self, state: dict[str, Any]) -> bool:
        return int(state["step"]) >= S.MATCH_STEPS

    def check_action(self, state: dict[str, Any], action: int) -> None:
        if not isinstance(action, int | np.integer) or isinstance(action, bool) or not 0 <= action < S.N_ACTIONS:
            raise IllegalAction(f"action must be an integer 0..{S.N_ACTIONS - 1} (the default 19 actions), "
                                f"got {action!r}")

    def check_next_state(self, state: dict[str, Any], action: int, next_state: dict[str, Any]) -> dict[str, Any]:
        return S.check_transition(S.canonical(state), int(action), next_state)

    def make_env(self, opponent: Any = "paper-medium", **kwargs: Any):
        """The GRF env against the built-in AI at `opponent`, a name of LEVELS or a BuiltinAI (or
        scenario=/difficulty=); other keywords (max_steps=, override=) go to GRFEnv."""
        from envs.football.env import GRFEnv

        if isinstance(opponent, BuiltinAI):
            opponent = opponent.name
        if isinstance(opponent, str) and opponent in LEVELS:
            kwargs = {**LEVELS[opponent], **kwargs}
        elif opponent not in (None, "builtin"):
            raise ValueError(f"football plays the built-in AI; opponent must be one of {list(LEVELS)}, got {opponent!r}")
        return GRFEnv(**kwargs)

    def presets(self) -> dict[str, dict[str, Any]]:
        from envs.football.presets import PRESETS
        return PRESETS

    def levels(self) -> list[str]:
        return list(LEVELS)

    def opponents(self) -> dict[str, Any]:
        """The built-in AI's levels, which the evaluation flow plays the learned policy against."""
        return {level: (lambda level=level, **_: BuiltinAI(level)) for level in LEVELS}

    def evaluate_level(self, policy: str, level: str, games: int, **kwargs: Any):
        """`games` matches of `policy` (a name of players() or a policy path) at `level`; see evaluate.py."""
        from envs.football.evaluate import evaluate_football
        return evaluate_football(policy, level, games, **kwargs)

    def players(self) -> dict[str, Any]:
        """The baselines that play against the built-in AI (factories, like opponents())."""
        def llm_agent(gateway: Any, **_: Any):
            from uri_core.players import LLMAgentPlayer
            return LLMAgentPlayer(gateway, self)

        def llm_rag(gateway: Any, passages: Any, embedder: Any, **_: Any):
            from uri_core.players import LLMAgentPlayer
            return LLMAgentPlayer(gateway, self, passages=list(passages), embedder=embedder)

        return {"random": lambda **_: RandomPlayer(), "rule-based": lambda **_: RuleBasedAI(),
                "rule-based-zones": lambda **_: ZoneRuleBasedAI(), "llm-agent": llm_agent, "llm-rag": llm_rag}

    def sim_responder(self):
        from envs.football.sim import FootballResponder
        return FootballResponder()
