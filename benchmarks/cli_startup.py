"""How fast the command line answers: wall and CPU time of quick `uri` commands, as a ratio to `python -c pass`.

Each command runs REPEATS times in a fresh process (medians printed), with no Prefect server around: the
quick commands (`--help`, an exact evaluation, `knowledge`, `estimate`) and the refusals of bad input, which
must come before any server starts. The machine's load average is printed with the figures, since a busy
machine stretches every row.

    python benchmarks/cli_startup.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flows.preflight import book_record
from uri_core.schemas import Knowledge, Segment
from uri_core.store import Store
from uri_core.workspace import claim


def knowledge_workspace(root: Path) -> Path:
    """A workspace holding one round of knowledge, written directly (no LLM, no flow)."""
    ws = root / "ws"
    claim(ws, book_record("tictactoe", None))
    store = Store(ws)
    store.start_understanding([Segment(id="s1", book="tictactoe.md", position=0, text="Take the centre.",
                                       source="tictactoe.md:1")])
    pieces = [Knowledge(id=f"k{i}", kind="policy", round=0, title=f"piece {i}", code="...", segment_ids=["s1"])
              for i in range(20)]
    store.put_round("policy", 0, pieces, np.random.default_rng(0).normal(size=(20, 384)).astype(np.float32))
    return ws


def commands(root: Path) -> dict[str, list[str]]:
    uri = [sys.executable, "-m", "flows.cli"]
    empty = root / "empty.md"
    empty.write_text("")
    ws = knowledge_workspace(root)
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "uri --help": [*uri, "--help"],
        "uri evaluate tictactoe --exact": [*uri, "evaluate", "tictactoe", "--policy", "minimax", "--opponent",
                                           "minimax-noise", "--exact", "--json"],
        "uri knowledge tictactoe": [*uri, "knowledge", "tictactoe", "--workspace", str(ws), "--json"],
        "uri estimate tictactoe": [*uri, "estimate", "tictactoe", "--preset", "demo", "--json"],
        "refused: empty book": [*uri, "run", "tictactoe", "--book", str(empty), "--workspace", str(root / "new")],
        "refused: unknown preset": [*uri, "run", "tictactoe", "--preset", "huge"],
        "refused: missing API key": [*uri, "run", "tictactoe", "--model", "openai/gpt-4o-mini", "--workspace",
                                     str(root / "new")],
    }


def measure(cmd: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds of the child, exit code) of one run."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)  # reaps the child, with its resource usage
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    repeats = parser.parse_args().repeats
    env = {k: v for k, v in os.environ.items() if not k.startswith(("URI_", "PREFECT_API_"))}
    env.pop("OPENAI_API_KEY", None)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        env["PREFECT_HOME"] = str(root / "prefect-home")
        load_before = os.getloadavg()[0]
        rows = []
        for name, cmd in commands(root).items():
            runs = [measure(cmd, env, root) for _ in range(repeats)]
            rows.append((name, statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs),
                         sorted({r[2] for r in runs})))
        load_after = os.getloadavg()[0]
    base = rows[0][1]
    print(f"{os.cpu_count()} cores, load average {load_before:.2f} before and {load_after:.2f} after; "
          f"median of {repeats} runs each")
    print(f"{'command':34} {'wall s':>7} {'x pass':>7} {'CPU s':>7}  exit")
    for name, wall, cpu, codes in rows:
        print(f"{name:34} {wall:7.2f} {wall / base:7.0f} {cpu:7.2f}  {','.join(map(str, codes))}")


if __name__ == "__main__":
    main()
