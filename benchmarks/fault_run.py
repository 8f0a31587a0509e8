"""The tictactoe pipeline (tiny preset) against `uri sim-server` at 0% and at 20% total faults
(500s, 429s with Retry-After, stalls past the client timeout, truncated JSON, dropped connections).

Prints the wall time of each run, the faults the client met, and whether their datasets are equal.
Run: python benchmarks/fault_run.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from helpers import client_env, dataset_rows, fault_env, ledger, sim_server, uri  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="uri-faults-") as name:
        tmp = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(name)
        rows = {}
        for rate in (0.0, 0.20):
            ws = tmp / f"ws-{rate:.2f}"
            with sim_server(tmp, f"server-{rate:.2f}", **(fault_env(rate) if rate else {})) as api_base:
                env = client_env(api_base, PREFECT_HOME=str(tmp / "prefect-home"))
                started = time.perf_counter()
                uri(["run", "tictactoe", "--preset", "tiny", "--workspace", str(ws)], env, tmp / "run.log")
                wall = time.perf_counter() - started
            usage = [ledger(ws, s) for s in ("understand", "rehearse", "evaluate")]
            rows[rate] = (wall, sum(u["calls"] for u in usage), sum(u["failures"] for u in usage),
                          sum(u["reasks"] for u in usage), dataset_rows(ws))
        for rate, (wall, calls, failures, reasks, _) in rows.items():
            print(f"faults {rate:4.0%}: wall {wall:6.1f} s, {calls:.0f} sends, {failures:.0f} failed sends, "
                  f"{reasks:.0f} re-asks")
        clean, faulty = rows[0.0][4], rows[0.20][4]
        print(f"datasets equal: {clean == faulty} ({len(clean)} and {len(faulty)} transitions)")
        differing = sorted({k for a, b in zip(clean, faulty, strict=False) for k in a if a[k] != b.get(k)})
        if differing:
            print(f"differing columns: {', '.join(differing)}")


if __name__ == "__main__":
    main()
