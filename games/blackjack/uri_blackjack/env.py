"""gymnasium's Blackjack-v1 (toy_text), with the state the players read in `info["state"]` and the hand's
outcome in `info["outcome"]` at its end."""

from __future__ import annotations

from typing import Any

import gymnasium
from gymnasium.envs.toy_text.blackjack import sum_hand

from uri_blackjack.state import STICK, make_state

ENV_ID = "Blackjack-v1"


class BlackjackStateEnv(gymnasium.Wrapper):
    """Blackjack-v1 as gymnasium registers it (sab=True, natural=False: a win pays 1, a push 0, a loss -1, and a
    natural beats every dealer hand but a natural)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(gymnasium.make(ENV_ID, **kwargs))

    def _state(self, obs: tuple, done: bool, stuck: bool) -> dict[str, Any]:
        total, up, soft = obs
        dealer = sum_hand(self.env.unwrapped.dealer) if stuck else 0
        return make_state(int(total), bool(soft), int(up), dealer, done)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, "state": self._state(obs, False, False)}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(int(action))
        done = terminated or truncated
        info = {**info, "state": self._state(obs, done, done and int(action) == STICK)}
        if done:
            info["outcome"] = "win" if reward > 0 else "loss" if reward < 0 else "draw"
        return obs, float(reward), terminated, truncated, info
