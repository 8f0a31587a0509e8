"""Gateway throughput and overhead on the simulated provider.

1. 400 calls with 200 ms added latency at concurrency 16: achieved calls/s and its ratio to the ideal 80.
2. Per-call CPU at zero latency: the gateway's own part (cache lookup and write, key, parsing, usage
   ledger) around the simulated provider it answers in process, and, for comparison, what litellm adds
   around the same engine (litellm.acompletion on a custom provider): the cost a real provider's call pays.

Run: python benchmarks/gateway_concurrency.py [--calls 400] [--latency 0.2] [--concurrency 16] [--overhead-calls 300]
"""

from __future__ import annotations

import argparse
import os
import random
import tempfile
import time
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from uri_core.llm.gateway import Gateway
from uri_core.settings import Settings, SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.sim.request import SimRequest


class Move(BaseModel):
    action: int
    thought: str


class BenchResponder:
    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        return {"action": rng.randrange(9), "thought": f"state {request.sections.get('state_json', '')[:40]}"}


def messages(i: int, tag: str) -> list[dict[str, str]]:
    return [{"role": "system", "content": "You answer in pure JSON only."},
            {"role": "user", "content": f"# Task: policy\n\n<state_json>\n{{\"run\": \"{tag}\", \"i\": {i}}}\n"
                                        "</state_json>"}]


def throughput(home: Path, calls: int, latency: float, concurrency: int) -> float:
    gw = Gateway(Settings(home=home / "throughput", concurrency=concurrency, sim={"latency_s": latency}), "bench")
    gw.complete(stage="warm", role="policy", messages=messages(-1, "warm"), response_model=Move)
    start = time.perf_counter()
    answers = gw.gather(gw.acomplete(stage="bench", role="policy", messages=messages(i, "tp"), response_model=Move)
                        for i in range(calls))
    elapsed = time.perf_counter() - start
    assert len(answers) == calls and all(a.valid for a in answers)
    assert gw.limiter.peak <= concurrency
    return calls / elapsed


def litellm_provider(engine: SimEngine) -> str:
    """The engine as a litellm custom provider `bench-litellm/<domain>`; returns the model string."""
    import litellm

    from uri_core.llm.providers import _set_provider

    class EngineProvider(litellm.CustomLLM):
        async def acompletion(self, model: str, messages: list, *args: Any, **kwargs: Any) -> litellm.ModelResponse:
            content = await engine.answer(model, messages, kwargs.get("optional_params", {}).get("seed"))
            response = litellm.ModelResponse(model=model, choices=[{"index": 0, "finish_reason": "stop", "message": {
                "role": "assistant", "content": content}}])
            response._hidden_params["response_cost"] = 0.0  # spares litellm its price lookup
            return response

    _set_provider("bench-litellm", EngineProvider())
    return "bench-litellm/bench"


def overhead(home: Path, n: int) -> dict[str, float]:
    import litellm

    gw = Gateway(Settings(home=home / "overhead"), "bench")
    rm = gw.role_model("policy")
    engine = SimEngine(SimSettings(), 0, responders=game_responder)
    kwargs = dict(model=litellm_provider(engine), temperature=rm.temperature, timeout=rm.timeout_s, num_retries=0,
                  response_format={"type": "json_schema", "json_schema": {
                      "name": "Move", "schema": Move.model_json_schema(), "strict": False}})

    async def via_gateway(tag: str) -> float:
        start = time.process_time()
        for i in range(n):
            await gw.acomplete(stage="overhead", role="policy", messages=messages(i, tag), response_model=Move)
        return (time.process_time() - start) / n

    async def via_litellm(tag: str) -> float:
        start = time.process_time()
        for i in range(n):
            await litellm.acompletion(messages=messages(i, tag), **kwargs)
        return (time.process_time() - start) / n

    async def via_engine(tag: str) -> float:
        start = time.process_time()
        for i in range(n):
            await engine.answer("bench", messages(i, tag), None)
        return (time.process_time() - start) / n

    gw.run(via_gateway("warm"))
    gw.run(via_litellm("warm"))
    # interleave the three measurements twice and keep the best of each, to damp a busy machine's noise
    best = {"gateway": float("inf"), "litellm": float("inf"), "engine": float("inf")}
    for r in range(2):
        best["gateway"] = min(best["gateway"], gw.run(via_gateway(f"g{r}")))
        best["litellm"] = min(best["litellm"], gw.run(via_litellm(f"l{r}")))
        best["engine"] = min(best["engine"], gw.run(via_engine(f"e{r}")))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=400)
    parser.add_argument("--latency", type=float, default=0.2)
    parser.add_argument("--concurrency", type=int, default=16)
    parser.add_argument("--overhead-calls", type=int, default=300)
    args = parser.parse_args()
    SimEngine.responder = lambda self, domain: BenchResponder()  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as tmp:
        home = Path(tmp)
        rate = throughput(home, args.calls, args.latency, args.concurrency)
        ideal = args.concurrency / args.latency
        print(f"throughput: {args.calls} calls, {args.latency * 1000:.0f} ms latency, concurrency {args.concurrency}: "
              f"{rate:.1f} calls/s, ratio to ideal {ideal:.0f} calls/s = {rate / ideal:.3f} (target >= 0.9)")
        t = overhead(home, args.overhead_calls)
        gateway_ms = (t["gateway"] - t["engine"]) * 1000
        litellm_ms = (t["litellm"] - t["engine"]) * 1000
        load = os.getloadavg()
        print(f"CPU per call at zero latency ({args.overhead_calls} sequential calls, best of 2; load average "
              f"{load[0]:.2f}): gateway {t['gateway'] * 1000:.3f} ms = its own {gateway_ms:.3f} ms (cache lookup+write, "
              f"key, parse, usage; target < 1 ms) + simulator {t['engine'] * 1000:.3f} ms; litellm around the same "
              f"simulator adds {litellm_ms:.3f} ms (what a real provider's call pays)")


if __name__ == "__main__":
    main()
