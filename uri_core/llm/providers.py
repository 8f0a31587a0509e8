"""In-process providers registered with litellm: `sim/<domain>` (the offline simulator) and
`local/<model>` (llama.cpp, uri_core.llm.local).

A real provider needs nothing here: litellm reaches it by its model string alone.
"""

from __future__ import annotations

from typing import Any

import httpx
import litellm
from litellm.llms.custom_llm import CustomLLM, CustomLLMError

from uri_core.llm.sim import SimEngine, SimFault, count_tokens
from uri_core.settings import Settings


def _provider_error(fault: SimFault) -> Exception:
    if fault.status_code == 429:
        # Raised as litellm's own type so that the Retry-After header reaches the gateway.
        headers = {"retry-after": f"{fault.retry_after:g}"} if fault.retry_after is not None else {}
        response = httpx.Response(429, headers=headers, request=httpx.Request("POST", "http://sim.invalid"))
        return litellm.RateLimitError(str(fault), llm_provider="sim", model="sim", response=response)
    return CustomLLMError(fault.status_code, str(fault))


class SimProvider(CustomLLM):
    def __init__(self, engine: SimEngine) -> None:
        super().__init__()
        self.engine = engine

    def _response(self, model: str, messages: list[dict[str, Any]], content: str) -> litellm.ModelResponse:
        prompt = sum(count_tokens(str(m.get("content", ""))) for m in messages)
        completion = count_tokens(content)
        response = litellm.ModelResponse(
            model=f"sim/{model}",
            choices=[{"index": 0, "finish_reason": "stop", "message": {"role": "assistant", "content": content}}],
            usage={"prompt_tokens": prompt, "completion_tokens": completion, "total_tokens": prompt + completion})
        # A stamped cost spares litellm its model-price lookup (about half of its per-call overhead).
        response._hidden_params["response_cost"] = 0.0
        return response

    async def acompletion(self, model: str, messages: list, api_base: str, custom_prompt_dict: dict,
                          model_response: Any, print_verbose: Any, encoding: Any, api_key: Any, logging_obj: Any,
                          optional_params: dict, acompletion: Any = None, litellm_params: Any = None,
                          logger_fn: Any = None, headers: Any = None, timeout: Any = None,
                          client: Any = None) -> litellm.ModelResponse:
        try:
            content = await self.engine.answer(model, messages, optional_params.get("seed"))
        except SimFault as fault:
            raise _provider_error(fault) from fault
        except ValueError as err:
            raise CustomLLMError(400, str(err)) from err
        return self._response(model, messages, content)

    def completion(self, model: str, messages: list, api_base: str, custom_prompt_dict: dict, model_response: Any,
                   print_verbose: Any, encoding: Any, api_key: Any, logging_obj: Any, optional_params: dict,
                   acompletion: Any = None, litellm_params: Any = None, logger_fn: Any = None, headers: Any = None,
                   timeout: Any = None, client: Any = None) -> litellm.ModelResponse:
        try:
            content = self.engine.answer_sync(model, messages, optional_params.get("seed"))
        except SimFault as fault:
            raise _provider_error(fault) from fault
        except ValueError as err:
            raise CustomLLMError(400, str(err)) from err
        return self._response(model, messages, content)


def _set_provider(name: str, handler: CustomLLM) -> None:
    litellm.custom_provider_map = [p for p in litellm.custom_provider_map if p["provider"] != name]
    litellm.custom_provider_map.append({"provider": name, "custom_handler": handler})
    litellm._custom_providers = [p for p in getattr(litellm, "_custom_providers", []) if p != name]
    from litellm.utils import custom_llm_setup
    custom_llm_setup()


def register_providers(settings: Settings) -> SimEngine:
    """(Re)register the simulated provider with these settings' error rates, faults and seed."""
    engine = SimEngine(settings.sim, settings.seed)
    _set_provider("sim", SimProvider(engine))
    if not any(p["provider"] == "local" for p in litellm.custom_provider_map):
        from uri_core.llm.local import LocalProvider
        _set_provider("local", LocalProvider())
    return engine
