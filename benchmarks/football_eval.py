"""The football evaluation table: each player against GRF's built-in AI at the paper's levels (difficulty
0.01, 0.05, 0.25) and the stock scenarios (0.05, 0.6, 0.95); win/draw/loss, goal difference per match with
95% intervals, and the wall time.

Players: random, rule-based, rule-based-zones (the same rules seeing only the compact state, as a learned
policy does), llm-agent, llm-rag (through the settings' model; sim/football offline) or a trained policy's
path; `+override` after a name turns on appendix B.3's low-level control (the rule-based AI acts at set
pieces and in duels for a ball not ours within one zone).
Usage: python benchmarks/football_eval.py [--games N] [--max-steps S] [--players random rule-based ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from typing import Any

from envs.football import LEVELS
from envs.football.evaluate import evaluate_football


def _deps(spec: str, workspace: str) -> dict[str, Any]:
    if not spec.startswith("llm-"):
        return {}
    from uri_core.llm.gateway import open_gateway
    from uri_core.settings import load_settings

    if spec == "llm-rag":
        raise SystemExit("llm-rag needs a workspace's knowledge; evaluate it with the pipeline's evaluate flow")
    return {"gateway": open_gateway(load_settings(home=workspace), "football")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--games", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--players", nargs="+", default=["rule-based", "random", "random+override"])
    parser.add_argument("--levels", nargs="+", default=list(LEVELS))
    parser.add_argument("--max-steps", type=int, default=None, help="shorter matches (default: the full 3000)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"{args.games} matches per row, {args.max_steps or 3000} steps per match, {args.workers} workers")
    print(f"{'player':<34}{'level':<14}{'games':>6}{'win':>6}{'win 95% CI':>15}{'draw':>6}{'loss':>6}"
          f"{'GD/match':>9}{'GD 95% CI':>17}{'overr.':>7}{'wall s':>7}")
    rows: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as workspace:
        for spec in args.players:
            name, _, flag = spec.partition("+")
            if flag not in ("", "override"):
                raise SystemExit(f"unknown player suffix {flag!r} in {spec!r}; only +override exists")
            deps = _deps(name, workspace)
            for level in args.levels:
                r = evaluate_football(name, level, args.games, seed=args.seed, workers=args.workers,
                                      override=bool(flag), max_steps=args.max_steps, **deps)
                e = r.extra
                label = r.policy if len(r.policy) <= 33 else "..." + r.policy[-30:]
                print(f"{label:<34}{level:<14}{r.games:>6}{r.win:>6.2f}  [{r.win_ci[0]:.2f}, {r.win_ci[1]:.2f}]"
                      f"{r.draw:>6.2f}{r.loss:>6.2f}{e['goal_diff']:>9.2f}  [{e['goal_diff_ci_low']:5.2f}, "
                      f"{e['goal_diff_ci_high']:5.2f}]{e['overridden_fraction']:>7.2f}{e['wall_s']:>7.0f}", flush=True)
                rows.setdefault(f"{label} {level.split('-')[0]}", []).append(r.win)
    print("mean win rate over the three levels of each set:")
    for key, wins in rows.items():
        print(f"  {key:<40}{sum(wins) / len(wins):.3f}")
    print(f"total wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
