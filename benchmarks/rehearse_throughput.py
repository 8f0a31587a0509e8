"""Rehearsal throughput on the simulated provider, and where each call's time goes.

A fixed rehearsal: the game's own book is understood (extract, aggregation rounds) and scoped once,
untimed; then `--trajectories` rollouts run as one batch with a fresh response cache, timed. It prints

- calls/s and transitions/s of the rollouts (wall and CPU), and calls per transition by role;
- the CPU time per call of each part: the simulator's answers, the response cache, cache keys, pydantic
  parsing, prompts, the game's checks, embeddings and retrieval (each timed with its thread's CPU clock
  around synchronous functions), and the rest (the provider's path: litellm where a model goes through it,
  the gateway's control flow, the rollout, asyncio);
- the simulator called directly on the very requests of the run, as calls/s, and the ratio of the rates.

torch runs one thread here, so that the embeddings' CPU is all on the thread that is timed (on two busy
cores one thread also embeds faster than two).

Run: python benchmarks/rehearse_throughput.py [--domain tictactoe] [--trajectories 100]
     [--set rehearse.dynamics_reward=true] (any rehearse or sim setting, for the measured run)
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from uri_core import prompts
from uri_core.domain import load_domain
from uri_core.embed import Embedder
from uri_core.llm import gateway as gateway_mod
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import Gateway
from uri_core.rehearse.retrieve import Retriever
from uri_core.rehearse.rollout import Rehearsal, rollout_batch, trajectory_ids
from uri_core.rehearse.scope import scope_kind, scope_text
from uri_core.schemas import KINDS
from uri_core.settings import Settings, preset_for
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.store import Store
from uri_core.understand.aggregate import aggregate_round, piece_text, should_stop
from uri_core.understand.extract import extract_batch
from uri_core.understand.ingest import ingest, spread

ROLES = ("instantiate", "policy", "dynamics", "reward")


def understand_and_scope(settings: Settings, domain_name: str) -> None:
    """The knowledge and scopes a rehearsal reads, built with the stages' own functions (no Prefect)."""
    domain = load_domain(domain_name)
    cache = ResponseCache(settings.llm_cache_location)
    gateway = Gateway(settings, domain_name, cache)
    embedder, store = Embedder(cache=cache), Store(settings.workspace)
    cfg = settings.understand
    segments = spread(ingest(domain.book_path(), cfg.max_segment_chars), cfg.max_segments)
    for kind in KINDS:
        batches = [segments[i:i + cfg.extract_batch] for i in range(0, len(segments), cfg.extract_batch)]
        found = gateway.gather(extract_batch(b, kind, gateway, domain, settings) for b in batches)
        pieces = sorted({p.id: p for ps in found for p in ps}.values(), key=lambda p: p.id)
        store.put_round(kind, 0, pieces, embedder.embed([piece_text(p) for p in pieces]))
        for round_ in range(1, cfg.max_rounds + 1):
            if len(pieces) <= 1:
                break
            vectors = embedder.embed([piece_text(p) for p in pieces])
            merged = gateway.run(aggregate_round(pieces, vectors, kind, round_, gateway, domain, settings))
            if should_stop(len(pieces), len(merged), cfg) and len(merged) >= len(pieces):
                break
            pieces = merged
            store.put_round(kind, round_, pieces, embedder.embed([piece_text(p) for p in pieces]))
        scopes = gateway.run(scope_kind(pieces, kind, gateway, domain, settings))
        store.put_scopes(scopes, embedder.embed([scope_text(s) for s in scopes]))
    cache.close()


# ---------------------------------------------------------------- timers around synchronous functions

class Timers:
    """CPU seconds spent inside chosen functions, each on its own thread's clock (so time other threads
    spend meanwhile is not counted); a function called inside another timed one counts for the inner only."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)
        self._local = threading.local()
        self._lock = threading.Lock()

    def wrap(self, label: str, func: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(func)
        def timed(*args: Any, **kwargs: Any) -> Any:
            stack = getattr(self._local, "stack", None)
            if stack is None:
                stack = self._local.stack = []
            start = time.thread_time()
            stack.append(0.0)  # time of inner timed calls, subtracted from this one
            try:
                return func(*args, **kwargs)
            finally:
                inner = stack.pop()
                spent = time.thread_time() - start
                if stack:
                    stack[-1] += spent
                with self._lock:
                    self.seconds[label] += spent - inner
                    self.counts[label] += 1
        return timed


# (label, object, attribute): the synchronous functions whose time is reported apart
PARTS: list[tuple[str, Any, str]] = [
    ("simulator (SimEngine.content)", SimEngine, "content"),
    ("response cache (sqlite get/put)", ResponseCache, "get"),
    ("response cache (sqlite get/put)", ResponseCache, "put"),
    ("usage ledger (add_usage, flush)", ResponseCache, "add_usage"),
    ("usage ledger (add_usage, flush)", ResponseCache, "flush"),
    ("cache key (request_key)", gateway_mod, "request_key"),
    ("pydantic parse (parse_answer)", gateway_mod, "parse_answer"),
    ("prompt fit (context.fit)", gateway_mod, "fit"),
    ("prompts (prompts.build)", prompts, "build"),
    ("embeddings (Embedder.embed)", Embedder, "embed"),
    ("retrieval (Retriever.retrieve, minus embeddings)", Retriever, "retrieve"),
]


@contextmanager
def timed_parts(timers: Timers, domain_name: str) -> Iterator[None]:
    game = type(load_domain(domain_name))
    parts = [*PARTS, *(("game checks (check_action, check_next_state)", game, attr)
                       for attr in ("check_action", "check_next_state"))]
    saved = [(obj, attr, getattr(obj, attr)) for _, obj, attr in parts]
    for label, obj, attr in parts:
        setattr(obj, attr, timers.wrap(label, getattr(obj, attr)))
    try:
        yield
    finally:
        for obj, attr, original in reversed(saved):
            setattr(obj, attr, original)


class Recorder:
    """Keeps every request the simulator answered, to replay them against the engine alone."""

    def __init__(self) -> None:
        self.requests: list[tuple[str, list[dict[str, Any]], int | None]] = []

    @contextmanager
    def recording(self) -> Iterator[None]:
        original = SimEngine.content

        def content(engine: SimEngine, domain: str, messages: list[dict[str, Any]], seed: int | None) -> str:
            self.requests.append((domain, messages, seed))
            return original(engine, domain, messages, seed)

        SimEngine.content = content  # type: ignore[method-assign]
        try:
            yield
        finally:
            SimEngine.content = original  # type: ignore[method-assign]


# ---------------------------------------------------------------- the measured run

def rehearsal(settings: Settings, domain_name: str, cache_path: Path) -> Rehearsal:
    cache = ResponseCache(cache_path)
    gateway = Gateway(settings, domain_name, cache)
    embedder = Embedder(cache=cache)  # a fresh cache: the states' embeddings are computed in the timed part
    retriever = Retriever(Store(settings.workspace), embedder, settings.rehearse.retrieval, settings.rehearse.n_ret)
    return Rehearsal(load_domain(domain_name), gateway, retriever, settings)


def run_once(settings: Settings, domain_name: str, cache_path: Path, n: int) -> dict[str, Any]:
    r = rehearsal(settings, domain_name, cache_path)
    ids = trajectory_ids(domain_name, settings.seed, n)
    initial = r.domain.initial_states(n, settings.seed)
    wall, cpu = time.perf_counter(), time.process_time()
    out = r.gateway.run(rollout_batch(r, ids, initial))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    usage = {u["role"]: u for u in r.gateway.usage() if u["stage"] == "rehearse"}
    return {"wall": wall, "cpu": cpu, "calls": sum(u["calls"] for u in usage.values()), "transitions": len(out),
            "usage": usage, "engine": r.gateway}


def direct_simulator(settings: Settings, requests: list[tuple[str, list[dict[str, Any]], int | None]]) -> float:
    """CPU seconds for a fresh SimEngine to answer the run's requests, one after another."""
    engine = SimEngine(settings.sim, settings.seed, responders=game_responder)
    for domain, messages, seed in requests[:5]:
        engine.content(domain, messages, seed)  # loads the game's responder
    start = time.process_time()
    for domain, messages, seed in requests:
        engine.content(domain, messages, seed)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="tictactoe")
    parser.add_argument("--trajectories", type=int, default=100)
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="a rehearse/sim setting for the measured run, e.g. rehearse.instantiate_reuse=10")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    overrides: dict[str, dict[str, Any]] = defaultdict(dict)
    for item in args.set:
        key, value = item.split("=", 1)
        section, field = key.split(".", 1)
        overrides[section][field] = value
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        settings = Settings(home=root / "ws", preset=preset_for(args.domain, "demo"), **overrides)
        started = time.perf_counter()
        understand_and_scope(settings, args.domain)
        print(f"setup (understand + scope, not timed): {time.perf_counter() - started:.1f} s")
        run_once(settings, args.domain, root / "warm.sqlite", min(4, args.trajectories))  # imports, model loads

        timers, recorder = Timers(), Recorder()
        with recorder.recording(), timed_parts(timers, args.domain):
            run = run_once(settings, args.domain, root / "run.sqlite", args.trajectories)
        load = os.getloadavg()
        calls, n, cpu = run["calls"], run["transitions"], run["cpu"]
        print(f"{args.domain}: {args.trajectories} trajectories, {n} transitions, {calls:.0f} calls; "
              f"{run['wall']:.2f} s wall, {cpu:.2f} s CPU; load average {load[0]:.2f} {load[1]:.2f}")
        print(f"  rehearsal: {calls / run['wall']:.1f} calls/s wall ({calls / cpu:.1f} per CPU second), "
              f"{n / run['wall']:.1f} transitions/s wall")
        per_role = {role: run["usage"].get(role, {}).get("calls", 0) / max(1, n) for role in ROLES}
        print(f"  calls per transition {sum(per_role.values()):.2f}: "
              + ", ".join(f"{role} {v:.2f}" for role, v in per_role.items()))
        print(f"  CPU per call {cpu / calls * 1000:.3f} ms:")
        for label, seconds in sorted(timers.seconds.items(), key=lambda kv: -kv[1]):
            print(f"    {label:50s} {seconds / calls * 1000:7.3f} ms  {seconds / cpu:6.1%}")
        rest = cpu - sum(timers.seconds.values())
        print(f"    {'rest (provider path, gateway flow, rollout, asyncio)':50s} {rest / calls * 1000:7.3f} ms  "
              f"{rest / cpu:6.1%}")
        sim_cpu = direct_simulator(settings, recorder.requests)
        sim_rate = len(recorder.requests) / sim_cpu
        print(f"  simulator called directly on the run's {len(recorder.requests)} requests: {sim_rate:.1f} calls/s "
              f"(CPU); rehearsal / simulator = {calls / cpu / sim_rate:.3f} (CPU), "
              f"{calls / run['wall'] / sim_rate:.3f} (wall)")


if __name__ == "__main__":
    main()
