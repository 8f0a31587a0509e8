"""The offline simulated provider `sim/<domain>`: an honest stand-in for every LLM role.

It answers only from what the prompt holds: the role from the prompt's `# Task:` heading, the
inputs from its tagged sections (<text>, <knowledge>, <observation> ...). The game supplies the
answers through its SimResponder; this frame adds determinism (the same request and seed give the
same answer), the configured error rates, fault injection (latency, malformed JSON, errors) and, in its
realistic-answers mode, answers written the way real models write them (uri_core.llm.sim_realistic).
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import json
import random
import re
import threading
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Protocol

from pydantic import BaseModel

from uri_core.llm.errors import FORMAT_ERROR
from uri_core.llm.sim_realistic import Written, deviation_rng, draw, write
from uri_core.settings import SimSettings

_HEADING = re.compile(r"^# Task: (?P<role>[a-z_]+)\b", re.MULTILINE)
# A section is a tag alone on its line, the body, and the closing tag alone on its line.
_SECTION = re.compile(r"^<(?P<tag>[a-z_]+)>\n(?P<body>.*?)\n</(?P=tag)>$", re.DOTALL | re.MULTILINE)


class SimFault(Exception):
    """A fault the simulator was asked to inject; carries an HTTP-like status code."""

    def __init__(self, status_code: int, message: str, retry_after: float | None = None) -> None:
        super().__init__(message)
        self.status_code = status_code
        self.retry_after = retry_after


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

    def knowledge_text(self) -> str:
        """The <knowledge> section as plain text: a JSON list of pieces becomes their titles and code."""
        body = self.sections.get("knowledge", "")
        try:
            items = json.loads(body)
        except (json.JSONDecodeError, TypeError):
            return body
        if isinstance(items, list):
            return "\n".join(f"{i.get('title', '')}\n{i.get('code', '')}" if isinstance(i, dict) else str(i)
                             for i in items)
        return items if isinstance(items, str) else json.dumps(items)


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
    heading = _HEADING.search(first)
    if heading is None:
        raise ValueError("the simulated provider needs a '# Task: <role>' heading in the first user message")
    sections = {m["tag"]: m["body"] for m in _SECTION.finditer(first)}
    feedbacks = []
    for message in user[1:]:
        found = _SECTION.search(str(message.get("content", "")))
        if found and found["tag"] == "feedback":
            feedbacks.append(found["body"])
    # Only rejections of the content count as a new attempt: after a format error (a truncated
    # answer, say) the simulator gives the same answer it would have given the first time.
    attempt = sum(1 for f in feedbacks if FORMAT_ERROR not in f)
    return SimRequest(role=heading["role"], sections=sections, feedback=feedbacks[-1] if feedbacks else None,
                      attempt=attempt, seed=seed, messages=messages)


def request_rng(base_seed: int, domain: str, request: SimRequest) -> random.Random:
    """The answer's random stream: a function of the original prompt, the call's seed and the attempt."""
    first = [m for m in request.messages if m.get("role") != "assistant"][:2]
    blob = json.dumps([base_seed, domain, first, request.seed, request.attempt], sort_keys=True,
                      ensure_ascii=False).encode()
    return random.Random(int.from_bytes(hashlib.sha256(blob).digest()[:8], "big"))


def count_tokens(text: str) -> int:
    """A rough count (4 characters a token), enough for the simulator's usage figures."""
    return max(1, len(text) // 4)


PING_ROLE = "ping"
FAULTS = ("malformed", "error", "rate_limit", "stall", "drop")


class PingAnswer(BaseModel):
    ok: bool


def ping_messages() -> list[dict[str, str]]:
    """A tiny request every model can answer and the simulator answers itself (uri doctor)."""
    return [{"role": "system", "content": "You answer in pure JSON only."},
            {"role": "user", "content": f"# Task: {PING_ROLE}\n\nReply with exactly this JSON object: "
                                        '{"ok": true}'}]


class SimEngine:
    """Turns a chat request into an answer string, with faults. Shared by the litellm provider and sim-server."""

    def __init__(self, sim: SimSettings, base_seed: int = 0) -> None:
        self.sim = sim
        self.base_seed = base_seed
        self._responders: dict[str, SimResponder] = {}
        # Faults come from the engine's own stream, apart from the answers', so a retried call can succeed and the
        # answers themselves stay those of a run without faults.
        self._faults = random.Random(base_seed + 7919)
        self._faults_lock = threading.Lock()
        self.deviations: Counter[str] = Counter()  # the realistic deviations this engine sent, by name

    def responder(self, domain: str) -> SimResponder:
        if domain not in self._responders:
            from uri_core.domain import load_domain
            from uri_core.llm.sim_combined import WithCombinedRole
            game = load_domain(domain)
            responder = game.sim_responder()
            if responder is None:
                raise ValueError(f"{domain} has no simulated responder: run it with a real model (--model)")
            self._responders[domain] = WithCombinedRole(responder, game)
        return self._responders[domain]

    def draw_fault(self) -> str | None:
        """One draw per call: which fault (one of FAULTS) to inject, or None."""
        rates = [getattr(self.sim, f"{'exception' if f == 'error' else f}_rate") for f in FAULTS]
        if not any(rates):
            return None
        with self._faults_lock:
            u = self._faults.random()
        for fault, rate in zip(FAULTS, rates, strict=True):
            if u < rate:
                return fault
            u -= rate
        return None

    def content(self, domain: str, messages: list[dict[str, Any]], seed: int | None) -> str:
        """The clean answer: a function of the request, the seed and the engine's base seed only."""
        answer = self._answer(domain, messages, seed)
        return json.dumps(answer if answer is not None else {"ok": True}, ensure_ascii=False)

    def _answer(self, domain: str, messages: list[dict[str, Any]], seed: int | None) -> dict[str, Any] | None:
        """The clean answer as a dict (None for a ping)."""
        request = parse_request(messages, seed)
        if request.role == PING_ROLE:
            return None
        if self.sim.realistic.on:
            request.attempt -= self._form_corrections(domain, messages, seed)
        rng = request_rng(self.base_seed, domain, request)
        return self.responder(domain).respond(request, rng, self.sim)

    def written(self, domain: str, messages: list[dict[str, Any]], seed: int | None,
                max_tokens: int | None = None) -> Written:
        """The answer as the provider sends it: clean, or with the realistic deviations drawn for this request."""
        answer = self._answer(domain, messages, seed)
        if answer is None:
            return Written(json.dumps({"ok": True}), "stop", ())
        if not self.sim.realistic.on:
            return Written(json.dumps(answer, ensure_ascii=False), "stop", ())
        rng = deviation_rng(self.base_seed, domain, messages, seed)
        drawn = draw(self.sim.realistic, rng)
        role = parse_request(messages, seed).role
        slip = getattr(self.responder(domain), "slip_state", None)
        return write(answer, role, drawn, rng, self.sim.realistic, slip, max_tokens)

    def _form_corrections(self, domain: str, messages: list[dict[str, Any]], seed: int | None) -> int:
        """Re-asks that rejected an answer of this engine whose content deviated (a reward on another scale, a
        next state in another format): a model told so corrects the form and keeps what it meant."""
        count = 0
        for at in range(2, len(messages)):
            found = _SECTION.search(str(messages[at].get("content", ""))) if messages[at].get("role") == "user" \
                else None
            if found is None or found["tag"] != "feedback" or FORMAT_ERROR in found["body"] \
                    or messages[at - 1].get("role") != "assistant":
                continue
            if self.written(domain, messages[:at - 1], seed).content_deviated:
                count += 1
        return count

    def fault_error(self, fault: str | None) -> SimFault | None:
        """The error an in-process call reports for a fault (stalls and drops surface as the client sees them)."""
        if fault == "error":
            return SimFault(500, "simulated provider fault")
        if fault == "rate_limit":
            return SimFault(429, "simulated rate limit", retry_after=self.sim.retry_after_s)
        if fault == "stall":
            return SimFault(408, "simulated stall: no answer before the timeout")
        if fault == "drop":
            return SimFault(503, "simulated dropped connection")
        return None

    @staticmethod
    def truncate(answer: str) -> str:
        return answer[: max(1, len(answer) // 2)]

    def answer_sync(self, domain: str, messages: list[dict[str, Any]], seed: int | None,
                    max_tokens: int | None = None) -> Written:
        fault = self.draw_fault()
        error = self.fault_error(fault)
        if error is not None:
            raise error
        answer = self.written(domain, messages, seed, max_tokens)
        if answer.deviations:
            with self._faults_lock:
                self.deviations.update(answer.deviations)
        return dataclasses.replace(answer, text=self.truncate(answer.text)) if fault == "malformed" else answer

    async def answer(self, domain: str, messages: list[dict[str, Any]], seed: int | None,
                     max_tokens: int | None = None) -> Written:
        if self.sim.latency_s:
            await asyncio.sleep(self.sim.latency_s)
        return self.answer_sync(domain, messages, seed, max_tokens)
