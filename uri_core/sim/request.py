"""A request to the offline simulated provider `sim/<game>`, read from the prompt, and what answers it.

The simulator answers only from what the prompt holds: the role from the prompt's `# Task:` heading, the
inputs from its tagged sections (<text>, <knowledge>, <observation> ...). A game supplies the answers through
its SimResponder (Domain.sim_responder); uri_core.sim.engine adds determinism, error rates and faults.
"""

from __future__ import annotations

import json
import random
import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from pydantic import BaseModel

from uri_core.errors import FORMAT_ERROR

if TYPE_CHECKING:
    from uri_core.sim.settings import SimSettings

HEADING = re.compile(r"^# Task: (?P<role>[a-z_]+)\b", re.MULTILINE)
# A section is a tag alone on its line, the body, and the closing tag alone on its line.
SECTION = re.compile(r"^<(?P<tag>[a-z_]+)>\n(?P<body>.*?)\n</(?P=tag)>$", re.DOTALL | re.MULTILINE)


@dataclass
class SimRequest:
    role: str
    sections: dict[str, str]
    feedback: str | None = None
    attempt: int = 0
    seed: int | None = None
    messages: list[dict[str, Any]] = field(default_factory=list)

    def json(self, tag: str, default: Any = None) -> Any:
        """A section parsed as JSON, or `default` when absent."""
        body = self.sections.get(tag)
        return default if body is None else json.loads(body)


class SimResponder(Protocol):
    """Implemented by each game: the answer (a JSON-able dict) for one request. It may also have
    `slip_state(state, rng) -> state`: a next state written in a model's own format rather than the game's, for
    the realistic mode's state-format slips (a game without it gets none)."""

    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]: ...


def parse_request(messages: list[dict[str, Any]], seed: int | None = None) -> SimRequest:
    user = [m for m in messages if m.get("role") == "user"]
    if not user:
        raise ValueError("the simulated provider needs a user message")
    first = str(user[0].get("content", ""))
    heading = HEADING.search(first)
    if heading is None:
        raise ValueError("the simulated provider needs a '# Task: <role>' heading in the first user message")
    sections = {m["tag"]: m["body"] for m in SECTION.finditer(first)}
    feedbacks = []
    for message in user[1:]:
        found = SECTION.search(str(message.get("content", "")))
        if found and found["tag"] == "feedback":
            feedbacks.append(found["body"])
    # Only rejections of the content count as a new attempt: after a format error (a truncated
    # answer, say) the simulator gives the same answer it would have given the first time.
    attempt = sum(1 for f in feedbacks if FORMAT_ERROR not in f)
    return SimRequest(role=heading["role"], sections=sections, feedback=feedbacks[-1] if feedbacks else None,
                      attempt=attempt, seed=seed, messages=messages)


def count_tokens(text: str) -> int:
    """A rough count (4 characters a token), enough for the simulator's usage figures."""
    return max(1, len(text) // 4)


PING_ROLE = "ping"


class PingAnswer(BaseModel):
    ok: bool


def ping_messages() -> list[dict[str, str]]:
    """A tiny request every model can answer and the simulator answers itself (uri doctor)."""
    return [{"role": "system", "content": "You answer in pure JSON only."},
            {"role": "user", "content": f"# Task: {PING_ROLE}\n\nReply with exactly this JSON object: "
                                        '{"ok": true}'}]


