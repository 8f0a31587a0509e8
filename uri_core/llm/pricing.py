"""What a model's tokens cost, where litellm's price map knows it (offline copy, LITELLM_LOCAL_MODEL_COST_MAP).

litellm is imported only for a model outside the process: `uri estimate` of a simulated run needs none.
"""

from __future__ import annotations

from pydantic import BaseModel

from uri_core.settings import LOCAL_PREFIX, SIM_PREFIX


class Price(BaseModel):
    input_per_token: float
    output_per_token: float


FREE_PREFIXES = (SIM_PREFIX, LOCAL_PREFIX)


def price(model: str) -> Price | None:
    """USD per prompt and per completion token; zero for the in-process models; None where unknown."""
    if model.startswith(FREE_PREFIXES):
        return Price(input_per_token=0.0, output_per_token=0.0)
    import litellm

    try:
        info = litellm.get_model_info(model)
    except Exception:  # litellm raises for models it has not mapped
        return None
    cost_in, cost_out = info.get("input_cost_per_token"), info.get("output_cost_per_token")
    if cost_in is None or cost_out is None:
        return None
    return Price(input_per_token=float(cost_in), output_per_token=float(cost_out))


def count_prompt_tokens(model: str, messages: list[dict[str, str]]) -> int:
    """Prompt tokens as the run will count them: the simulator's 4 characters a token, litellm's tokenizer
    for the rest (the model's own where litellm has it, cl100k otherwise)."""
    if model.startswith(SIM_PREFIX):
        from uri_core.sim.request import count_tokens
        return sum(count_tokens(str(m.get("content", ""))) for m in messages)
    import litellm

    return int(litellm.token_counter(model=model, messages=messages))


def count_text_tokens(model: str, text: str) -> int:
    return count_prompt_tokens(model, [{"role": "user", "content": text}])
