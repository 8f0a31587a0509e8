"""The simulated provider's realistic-answers mode: its answer written the way real models write theirs.

Each deviation (settings.RealisticSettings) is drawn on its own per request, from a stream of the whole
conversation so far (a re-ask draws anew), apart from the answer's own stream, so the content of an answer is
the clean run's. Some deviations only change how the answer is written (a <think> block, prose around the
JSON, a code fence, an extra key, capitalised keys and values): the gateway's parser reads past them. Others
cannot be read past and are asked again: a refusal without JSON, an answer cut at max_tokens, a reward on
another scale (outside the game's range), a next state in the model's own format (the game's check refuses it).
"""

from __future__ import annotations

import hashlib
import json
import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from uri_core.llm.roles import ROLE_DEFAULTS
from uri_core.sim.settings import REALISTIC_DEVIATIONS, RealisticSettings

# Deviations that change what the answer says, not only how it is written: a re-ask they cause is a correction
# of the form, after which the model keeps its content (the simulator's attempt does not advance).
CONTENT_DEVIATIONS = ("reward_scale", "state_slip")
REFUSAL = "I'm sorry, but I can't help with that request. Let me know if there is anything else I can do."
_THINK = ("<think>\nThe knowledge above decides this. In code it reads:\n```python\nif rule_applies(state):\n"
          "    answer = {'decided': True}\n```\nSo I write the answer in the required JSON format.\n</think>\n")
_RAMBLE = "Let me weigh every piece of the knowledge once more against the state before I answer. "
CHARS_PER_TOKEN = 4  # the simulator's token count (uri_core.sim.request.count_tokens)
SIM_FAULT = "sim_fault"  # what the simulator injected (uri_core.rehearse.rollout.sim_fault)

Slip = Callable[[dict[str, Any], random.Random], dict[str, Any]]


@dataclass(frozen=True)
class Written:
    text: str
    finish_reason: str  # "stop", or "length" where the answer was cut at max_tokens
    deviations: tuple[str, ...]  # those that changed the answer (a cut: that cut it), in REALISTIC_DEVIATIONS order

    @property
    def content_deviated(self) -> bool:
        return any(d in CONTENT_DEVIATIONS for d in self.deviations)


def deviation_rng(base_seed: int, domain: str, messages: list[dict[str, Any]], seed: int | None) -> random.Random:
    blob = json.dumps(["realistic", base_seed, domain, messages, seed], sort_keys=True, ensure_ascii=False).encode()
    return random.Random(int.from_bytes(hashlib.sha256(blob).digest()[:8], "big"))


def draw(settings: RealisticSettings, rng: random.Random) -> set[str]:
    """The deviations of one answer: one uniform draw per deviation, each against its own rate."""
    rates = settings.rates()
    return {d for d in REALISTIC_DEVIATIONS if rng.random() < rates[d]}


def first_room(role: str) -> int:
    """The max_tokens the gateway sends a role's first ask with (its default ceiling)."""
    defaults = ROLE_DEFAULTS.get(role) or ROLE_DEFAULTS.get(role.split("_")[0]) or ROLE_DEFAULTS["policy"]
    return defaults.max_tokens


def _capitalised(answer: dict[str, Any]) -> dict[str, Any]:
    """Keys and one-word values capitalised; the simulator's own record `sim_fault` (no model writes it) kept."""
    def word(v: Any) -> Any:
        return v.capitalize() if isinstance(v, str) and v.isalpha() and v.islower() else v
    return {k if k == SIM_FAULT else k[:1].upper() + k[1:]: v if k == SIM_FAULT else word(v)
            for k, v in answer.items()}


def write(answer: dict[str, Any], role: str, drawn: set[str], rng: random.Random, settings: RealisticSettings,
          slip: Slip | None, max_tokens: int | None) -> Written:
    """`answer` written with the deviations `drawn`; those that cannot apply (no reward, no state) are left out."""
    if "refusal" in drawn:
        return Written(REFUSAL, "stop", ("refusal",))
    applied: list[str] = []
    answer = dict(answer)
    reward = answer.get("reward")
    if "reward_scale" in drawn and isinstance(reward, int | float) and not isinstance(reward, bool) \
            and reward * settings.reward_factor != reward:
        answer["reward"] = reward * settings.reward_factor
        applied.append("reward_scale")
    if "state_slip" in drawn and slip is not None and isinstance(answer.get("next_state"), dict):
        slipped = slip(answer["next_state"], rng)
        if slipped != answer["next_state"]:
            answer["next_state"] = slipped
            applied.append("state_slip")
    if "extra_key" in drawn:
        answer["confidence"] = round(rng.uniform(0.6, 0.99), 2)
        applied.append("extra_key")
    if "case" in drawn:
        answer = _capitalised(answer)
        applied.append("case")
    text = json.dumps(answer, ensure_ascii=False, indent=2 if applied else None)
    if "fence" in drawn:
        text = f"```json\n{text}\n```"
        applied.append("fence")
    if "prose" in drawn:
        text = f"Here is my answer.\n\n{text}\n\nI followed the knowledge given above; tell me if you need more."
        applied.append("prose")
    if "think" in drawn:
        text = _THINK + text
        applied.append("think")
    finish = "stop"
    if "cut" in drawn:
        # reasoning that runs on, reasoning and answer together past the first ask's ceiling: cut there, whole
        # with twice the room
        total = max(math.ceil(rng.uniform(1.05, 1.5) * first_room(role)) * CHARS_PER_TOKEN, len(text) + 100)
        ramble = max(0, total - len(text) - len("<think>\n\n</think>\n"))
        text = "<think>\n" + (_RAMBLE * (ramble // len(_RAMBLE) + 1))[:ramble] + "\n</think>\n" + text
        if max_tokens and len(text) > max_tokens * CHARS_PER_TOKEN:
            text, finish = text[: max_tokens * CHARS_PER_TOKEN], "length"
            applied.append("cut")
    order = {d: i for i, d in enumerate(REALISTIC_DEVIATIONS)}
    return Written(text, finish, tuple(sorted(applied, key=order.__getitem__)))
