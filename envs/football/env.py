"""`uri/GRF11v11-v0`: Google Research Football 11 vs 11 as a gymnasium env over GRF's core FootballEnv.

GRF's own gym wrappers break under gym 0.26, so this wraps `gfootball.env.football_env.FootballEnv(config)`
directly. The learner is the left team's active player; the right team is GRF's built-in AI at the
scenario's difficulty, or at `difficulty` when given. Observations are the imaginary state's vector;
`info` carries the state dict ("state"), GRF's raw observation ("raw"), at the end the "outcome" ("win",
"draw", "loss" by the score), the action GRF played ("action": the player's, or the rule-based AI's where
the override took over), and with `override=True` the number of steps the rule-based AI took over
("overridden"): appendix B.3's low-level control, see rules.overrides (the env tracks the side that owned
the ball last, so a loose ball between our own touches stays the player's). `override` may also be a
predicate over the state dict and that side, called once per step, for a diagnostic variant of that
control (benchmarks/override_split.py).
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from envs.football.rules import RuleBasedAI, overrides, touched_last
from envs.football.state import N_ACTIONS, STATE_DIM, from_raw, to_vector

SCENARIOS = ("11_vs_11_easy_stochastic", "11_vs_11_stochastic", "11_vs_11_hard_stochastic")
_CUSTOM_LEVEL = "uri_custom_difficulty"


def _install_custom_level() -> None:
    """A GRF scenario module that builds the config's `uri_base_level` and then sets the built-in AI's
    difficulty to the config's `uri_difficulty` (GRF reads scenarios only as modules of gfootball.scenarios)."""
    name = f"gfootball.scenarios.{_CUSTOM_LEVEL}"
    if name in sys.modules:
        return
    import importlib

    def build_scenario(builder: Any) -> None:
        config = builder._config
        base = importlib.import_module(f"gfootball.scenarios.{config['uri_base_level']}")
        base.build_scenario(builder)
        builder.config().right_team_difficulty = float(config["uri_difficulty"])

    module = types.ModuleType(name)
    module.build_scenario = build_scenario  # type: ignore[attr-defined]
    sys.modules[name] = module


class GRFEnv(gymnasium.Env):
    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "11_vs_11_stochastic", difficulty: float | None = None,
                 max_steps: int | None = None, override: bool | Callable[[dict[str, Any], int], bool] = False) -> None:
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; choose one of {list(SCENARIOS)}")
        if difficulty is not None and not 0.0 <= difficulty <= 1.0:
            raise ValueError(f"difficulty must lie in [0, 1], got {difficulty}")
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be positive, got {max_steps}")
        try:
            from gfootball.env import config as gf_config
            from gfootball.env import football_env
        except ImportError as exc:  # pragma: no cover - depends on the machine
            raise ImportError("gfootball is not installed; run `make setup-football`") from exc
        values: dict[str, Any] = {"players": ["agent:left_players=1"], "action_set": "default",
                                  "real_time": False, "render": False, "write_video": False,
                                  "dump_full_episodes": False, "dump_scores": False, "level": scenario}
        if difficulty is not None:
            _install_custom_level()
            values.update(level=_CUSTOM_LEVEL, uri_base_level=scenario, uri_difficulty=difficulty)
        self.scenario, self.difficulty, self.max_steps = scenario, difficulty, max_steps
        self.override = bool(override)
        self._overrides = override if callable(override) else overrides
        self._rules = RuleBasedAI()
        self._overridden = 0
        self._config = gf_config.Config(values)
        self._env = football_env.FootballEnv(self._config)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(STATE_DIM,), dtype=np.float32)
        self._steps = self._last_touch = 0
        self._raw: dict[str, Any] | None = None

    def _observe(self, raw: list[dict[str, Any]]) -> tuple[np.ndarray, dict[str, Any]]:
        self._raw = raw[0]
        self._state = from_raw(self._raw)
        self._last_touch = touched_last(self._last_touch, self._state)
        return to_vector(self._state), {"state": self._state, "raw": self._raw}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        engine_seed = _engine_seed(self.np_random)
        # the engine seed and the kick-off side (GRF alternates it by episode number) both follow the seed;
        # GRF adds one to the episode number before it builds the scenario
        self._config._values["game_engine_random_seed"] = engine_seed
        self._config._values["episode_number"] = engine_seed % 2 - 1
        self._steps = self._overridden = self._last_touch = 0
        return self._observe(self._env.reset())

    def step(self, action: Any):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0..{N_ACTIONS - 1}, got {action!r}")
        if self.override and self._overrides(self._state, self._last_touch):
            action = self._rules.act_raw(self._raw, self.np_random)
            self._overridden += 1
        raw, reward, done, gf_info = self._env.step(int(action))
        self._steps += 1
        obs, info = self._observe(raw)
        info["action"] = int(action)
        info["score_reward"] = float(gf_info.get("score_reward", reward))
        truncated = self.max_steps is not None and self._steps >= self.max_steps and not done
        if self.override:
            info["overridden"] = self._overridden
        if done or truncated:
            left, right = info["state"]["score"]
            info["outcome"] = "win" if left > right else "loss" if left < right else "draw"
        return obs, float(np.asarray(reward).reshape(-1)[0]), bool(done), bool(truncated), info

    def close(self) -> None:
        if getattr(self, "_env", None) is not None:
            self._env.close()
            self._env = None


def _engine_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def we_kick_off(seed: int) -> bool:
    """Whether the left team (ours) kicks off a match reset with `seed`: GRF's 11 vs 11 scenarios give the
    kick-off to the left team in even episodes, and reset numbers the episode by the engine seed's parity."""
    rng, _ = seeding.np_random(seed)
    return _engine_seed(rng) % 2 == 0


def register() -> None:
    if "uri/GRF11v11-v0" not in gymnasium.registry:
        gymnasium.register("uri/GRF11v11-v0", entry_point="envs.football.env:GRFEnv")
