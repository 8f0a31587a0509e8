"""The providers that answer in this process: `sim/<domain>` (the offline simulator) and `local/<model>`
(llama.cpp, uri_core.llm.local, registered with litellm).

The simulator is called without litellm: litellm's bookkeeping around one in-process answer (logging
objects, model-info lookups, a hop to a worker thread) costs about 3 ms of CPU, a hundred times the
answer itself. Each gateway holds its own SimClient, so gateways with different simulator settings in
one process answer each with its own. litellm still carries the simulator over a real wire: `uri
sim-server` reached as openai/<name> (tests/test_sim_server.py).

A real provider needs nothing here: litellm reaches it by its model string alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import httpx
import litellm
from litellm.llms.custom_llm import CustomLLM

from uri_core.settings import SIM_PREFIX, Settings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine, SimFault
from uri_core.sim.request import count_tokens


@dataclass
class Reply:
    """What the gateway reads of a provider's answer."""

    content: str
    finish_reason: str | None
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost: float = 0.0


def litellm_reply(response: Any) -> Reply:
    choice = response.choices[0]
    usage = getattr(response, "usage", None)
    try:
        cost = float(response._hidden_params.get("response_cost") or 0.0)
    except (AttributeError, TypeError, ValueError):
        cost = 0.0
    return Reply(content=choice.message.content, finish_reason=choice.finish_reason,
                 prompt_tokens=getattr(usage, "prompt_tokens", 0) or 0,
                 completion_tokens=getattr(usage, "completion_tokens", 0) or 0, cost=cost)


def provider_error(fault: SimFault, model: str) -> Exception:
    """A simulated fault as the litellm error a real provider's fault of that status becomes."""
    if fault.status_code == 429:
        headers = {"retry-after": f"{fault.retry_after:g}"} if fault.retry_after is not None else {}
        response = httpx.Response(429, headers=headers, request=httpx.Request("POST", "http://sim.invalid"))
        return litellm.RateLimitError(str(fault), llm_provider="sim", model=model, response=response)
    if fault.status_code == 408:
        return litellm.Timeout(str(fault), model=model, llm_provider="sim")
    if fault.status_code == 503:
        return litellm.ServiceUnavailableError(str(fault), llm_provider="sim", model=model)
    return litellm.InternalServerError(str(fault), llm_provider="sim", model=model)


class SimClient:
    """The simulated provider `sim/<domain>`, answered by this client's own engine."""

    def __init__(self, engine: SimEngine) -> None:
        self.engine = engine

    async def acompletion(self, model: str, messages: list[dict[str, Any]], seed: int | None,
                          max_tokens: int | None = None) -> Reply:
        domain = model.removeprefix(SIM_PREFIX)
        try:
            written = await self.engine.answer(domain, messages, seed, max_tokens)
        except SimFault as fault:
            raise provider_error(fault, model) from fault
        except ValueError as err:  # a request the simulator cannot read: what a provider answers with a 400
            raise litellm.BadRequestError(str(err), model=model, llm_provider="sim") from err
        prompt = sum(count_tokens(str(m.get("content", ""))) for m in messages)
        completion = max_tokens if written.finish_reason == "length" and max_tokens else count_tokens(written.text)
        return Reply(content=written.text, finish_reason=written.finish_reason, prompt_tokens=prompt,
                     completion_tokens=completion)


def sim_client(settings: Settings) -> SimClient:
    return SimClient(SimEngine(settings.sim, settings.seed, responders=game_responder))


def _set_provider(name: str, handler: CustomLLM) -> None:
    """(Re)register an in-process litellm provider `name/...`."""
    litellm.custom_provider_map = [p for p in litellm.custom_provider_map if p["provider"] != name]
    litellm.custom_provider_map.append({"provider": name, "custom_handler": handler})
    litellm._custom_providers = [p for p in getattr(litellm, "_custom_providers", []) if p != name]
    from litellm.utils import custom_llm_setup
    custom_llm_setup()


def register_local_provider() -> None:
    """Register `local/` with litellm once per process (the llama.cpp model has no per-gateway state)."""
    if not any(p["provider"] == "local" for p in litellm.custom_provider_map):
        from uri_core.llm.local import LocalProvider
        _set_provider("local", LocalProvider())
