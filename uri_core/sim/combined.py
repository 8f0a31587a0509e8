"""The simulator's answer to the combined role `dynamics_reward` (settings.rehearse.dynamics_reward): one
request that asks for the next state and the reward at once.

A model answering both parts reads each part's knowledge for that part: here the game's own dynamics
answer to the request, then its own reward answer about the next state that answer gave (as the game
completes and writes it, as the rollout shows a reward model the next observation). Every other role goes
to the game's responder unchanged.

`game_responder` is the simulated provider's responder of a registered game, the combined role included: the
factory uri_core.sim.engine.SimEngine is given.
"""

from __future__ import annotations

import dataclasses
import json
import random
import re
from typing import TYPE_CHECKING, Any

from uri_core.domain import Domain, load_domain
from uri_core.errors import DomainError

if TYPE_CHECKING:
    from uri_core.sim.request import SimRequest, SimResponder
    from uri_core.sim.settings import SimSettings

COMBINED_ROLE = "dynamics_reward"


class WithCombinedRole:
    def __init__(self, responder: SimResponder, domain: Domain) -> None:
        self.responder, self.domain = responder, domain
        # the realistic mode's state-format slips are the game's (uri_core.sim.realistic)
        self.slip_state = getattr(responder, "slip_state", None)

    def next_observation(self, sections: dict[str, str], proposed: Any) -> str:
        """The next state of the dynamics part as the game writes it; its JSON where the game cannot make one."""
        try:
            state = self.domain.state_from_text(sections.get("observation", ""))
            action = int(re.search(r"-?\d+", sections.get("action", ""))[0])  # type: ignore[index]
            return self.domain.state_text(self.domain.complete_next_state(state, action, proposed))
        except (DomainError, KeyError, TypeError, ValueError, IndexError):
            return json.dumps(proposed, ensure_ascii=False)

    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        if request.role != COMBINED_ROLE:
            return self.responder.respond(request, rng, sim)
        sections = {k: v for k, v in request.sections.items() if k != "reward_knowledge"}
        dynamics = self.responder.respond(dataclasses.replace(request, role="dynamics", sections=sections), rng, sim)
        reward_sections = {**sections, "knowledge_type": "reward",
                           "knowledge": request.sections.get("reward_knowledge", ""),
                           "next_observation": self.next_observation(sections, dynamics.get("next_state"))}
        reward = self.responder.respond(dataclasses.replace(request, role="reward", sections=reward_sections),
                                        rng, sim)
        thought = " ".join(t for t in (dynamics.get("thought"), reward.get("thought")) if t)
        answer = {**dynamics, "thought": thought, "reward": reward.get("reward")}
        fault = ",".join(f for f in (dynamics.get("sim_fault"), reward.get("sim_fault")) if f)
        return {**answer, "sim_fault": fault} if fault else answer


def game_responder(name: str) -> WithCombinedRole:
    """The simulated responder of the registered game `name`, answering the combined role too."""
    game = load_domain(name)
    responder = game.sim_responder()
    if responder is None:
        raise ValueError(f"{name} has no simulated responder: run it with a real model (--model)")
    return WithCombinedRole(responder, game)
