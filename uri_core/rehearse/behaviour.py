"""The behaviour the imaginary data came from, as a player in the real game: retrieve the policy
knowledge for the state, instantiate it, and let the policy LLM choose (the paper's LLM-as-agent
with URI's knowledge). Its move distribution is unknown, so it is evaluated by matches."""

from __future__ import annotations

from typing import Any

import numpy as np

from uri_core import prompts
from uri_core.domain import Opponent
from uri_core.errors import InvalidAnswerError
from uri_core.rehearse.rollout import Rehearsal, instantiate, rejecting
from uri_core.schemas import PolicyAnswer


class BehaviourPlayer(Opponent):
    name = "llm-behaviour"

    def __init__(self, rehearsal: Rehearsal) -> None:
        self.r = rehearsal
        self.fallbacks = 0

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return self.r.gateway.run(self._act(state, int(rng.integers(2**31))))

    async def _act(self, state: dict[str, Any], seed: int) -> int:
        d = self.r.domain
        code, _, _ = await instantiate(self.r, state, "policy", seed)
        legal = d.legal_actions(state)
        try:
            answer = await self.r.gateway.acomplete(
                stage=self.r.stage, role="policy", response_model=PolicyAnswer, seed=seed,
                messages=prompts.build("policy", d.sim_info, "policy", knowledge=code,
                                       observation=d.state_text(state), legal_actions=legal),
                check=rejecting(lambda a: d.check_action(state, a.action)))
        except InvalidAnswerError:
            answer = None
        if answer is not None and answer.valid:
            return int(answer.value.action)
        self.fallbacks += 1
        return int(legal[seed % len(legal)])
