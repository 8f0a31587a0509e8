"""The offline simulated provider `sim/<game>`: an honest stand-in for every LLM role.

The game supplies the answers through its SimResponder (uri_core.sim.request), which the engine is given a
factory for (uri_core.sim.combined.game_responder for the registered games); the engine adds determinism (the
same request and seed give the same answer), the configured error rates, fault injection (latency, malformed
JSON, errors) and, in its realistic-answers mode, answers written the way real models write them
(uri_core.sim.realistic).
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import json
import random
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any

from uri_core.errors import FORMAT_ERROR, SimFault
from uri_core.sim.realistic import Written, deviation_rng, draw, write
from uri_core.sim.request import PING_ROLE, SECTION, SimRequest, SimResponder, parse_request
from uri_core.sim.settings import SimSettings

FAULTS = ("malformed", "error", "rate_limit", "stall", "drop")


def request_rng(base_seed: int, domain: str, request: SimRequest) -> random.Random:
    """The answer's random stream: a function of the original prompt, the call's seed and the attempt."""
    first = [m for m in request.messages if m.get("role") != "assistant"][:2]
    blob = json.dumps([base_seed, domain, first, request.seed, request.attempt], sort_keys=True,
                      ensure_ascii=False).encode()
    return random.Random(int.from_bytes(hashlib.sha256(blob).digest()[:8], "big"))


class SimEngine:
    """Turns a chat request into an answer string, with faults. Shared by the litellm provider and sim-server."""

    def __init__(self, sim: SimSettings, base_seed: int = 0, *,
                 responders: Callable[[str], SimResponder]) -> None:
        """`responders` gives the responder of a game by name (uri_core.sim.combined.game_responder for the
        registered games); the engine asks it once per game."""
        self.sim = sim
        self.base_seed = base_seed
        self._responder_of = responders
        self._responders: dict[str, SimResponder] = {}
        # Faults come from the engine's own stream, apart from the answers', so a retried call can succeed and the
        # answers themselves stay those of a run without faults.
        self._faults = random.Random(base_seed + 7919)
        self._faults_lock = threading.Lock()
        self.deviations: Counter[str] = Counter()  # the realistic deviations this engine sent, by name

    def responder(self, domain: str) -> SimResponder:
        if domain not in self._responders:
            self._responders[domain] = self._responder_of(domain)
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
            found = SECTION.search(str(messages[at].get("content", ""))) if messages[at].get("role") == "user" \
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
