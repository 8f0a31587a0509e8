"""Beyond one machine: what the shared parts cost. Part `cache`: the LLM cache on a PostgreSQL server against
the embedded SQLite file, as gateway calls per second at concurrency 16 (issue 34's done-when: PostgreSQL
keeps at least half of SQLite's rate).

Protocol (fixed before the figures were taken):
- One gateway process on the simulated provider (benchmarks/gateway_concurrency.py's responder), at
  concurrency 16, 2000 distinct prompts per pass; every answer is a miss that is sent, validated and
  committed to the cache before the gateway returns it (Gateway._committed), then the same 2000 prompts
  again as cache hits.
- Two provider latencies: 0 s (the cache's own cost at its most visible) and 0.05 s (a fast model).
- Backends: SQLite (WAL, a file on local disk) and PostgreSQL 15 (Debian's), started by this script on
  loopback in a temporary data directory with fsync on; the cache's session sets synchronous_commit off.
- 3 repetitions per (backend, latency), alternating backends, each on a fresh cache; the prompts of
  repetition r are tagged `measure-r` (development runs use `--tag dev`). Reported: every repetition's
  rates and the median per configuration, and PostgreSQL's median over SQLite's.

Run: python benchmarks/scale_out.py [--part cache] [--calls 2000] [--repeats 3] [--tag measure]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gateway_concurrency import BenchResponder, Move, messages  # noqa: E402

from uri_core import postgres_server  # noqa: E402
from uri_core.llm.cache import ResponseCache  # noqa: E402
from uri_core.llm.gateway import Gateway  # noqa: E402
from uri_core.settings import Settings  # noqa: E402
from uri_core.sim.engine import SimEngine  # noqa: E402
from uri_core.sim.server import free_port  # noqa: E402

CONCURRENCY = 16
LATENCIES = (0.0, 0.05)


def one_pass(location: str, home: Path, calls: int, latency: float, tag: str) -> dict[str, float]:
    cache = ResponseCache(location)
    gw = Gateway(Settings(home=home, llm_cache=location, concurrency=CONCURRENCY, sim={"latency_s": latency}),
                 "bench", cache)
    gw.complete(stage="warm", role="policy", messages=messages(-1, f"{tag}-warm"), response_model=Move)
    rates = {}
    for kind in ("miss", "hit"):
        start = time.perf_counter()
        answers = gw.gather(gw.acomplete(stage=kind, role="policy", messages=messages(i, tag), response_model=Move)
                            for i in range(calls))
        rates[kind] = calls / (time.perf_counter() - start)
        assert len(answers) == calls and all(a.valid for a in answers)
    rows = {r["stage"]: r for r in gw.usage()}
    assert rows["miss"]["calls"] == calls and rows["hit"]["cache_hits"] == calls, rows
    cache.close()
    return rates


def cache_rates(calls: int, repeats: int, tag: str) -> dict[str, Any]:
    SimEngine.responder = lambda self, domain: BenchResponder()
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="uri-scale-") as tmp:
        root = Path(tmp)
        root.chmod(0o755)  # the server's own user reads its data directory below
        with postgres_server.running(root / "pg", free_port(), fsync=True) as server:
            for latency in LATENCIES:
                for r in range(repeats):
                    for backend in ("sqlite", "postgres"):
                        name = f"{backend}-{latency}-{r}"
                        location = (str(root / f"{name}.sqlite") if backend == "sqlite"
                                    else postgres_server.create_database(server, name.replace(".", "_").replace("-", "_")))
                        rates = one_pass(location, root / name, calls, latency, f"{tag}-{r}")
                        runs.append({"backend": backend, "latency_s": latency, "repeat": r, **rates})
                        print(json.dumps(runs[-1]), flush=True)
    summary = []
    for latency in LATENCIES:
        med = {(b, k): statistics.median(x[k] for x in runs if x["backend"] == b and x["latency_s"] == latency)
               for b in ("sqlite", "postgres") for k in ("miss", "hit")}
        summary.append({"latency_s": latency, "concurrency": CONCURRENCY, "calls": calls,
                        **{f"{b}_{k}_per_s": round(v, 1) for (b, k), v in med.items()},
                        "postgres_over_sqlite_miss": round(med["postgres", "miss"] / med["sqlite", "miss"], 3),
                        "postgres_over_sqlite_hit": round(med["postgres", "hit"] / med["sqlite", "hit"], 3)})
    return {"runs": runs, "summary": summary}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("cache",), default="cache")
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tag", default="measure")
    args = parser.parse_args()
    out = cache_rates(args.calls, args.repeats, args.tag)
    print("\n| latency s | SQLite miss/s | PostgreSQL miss/s | ratio | SQLite hit/s | PostgreSQL hit/s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for s in out["summary"]:
        print(f"| {s['latency_s']} | {s['sqlite_miss_per_s']} | {s['postgres_miss_per_s']} | "
              f"{s['postgres_over_sqlite_miss']} | {s['sqlite_hit_per_s']} | {s['postgres_hit_per_s']} | "
              f"{s['postgres_over_sqlite_hit']} |")
    print(json.dumps(out["summary"]))


if __name__ == "__main__":
    main()
