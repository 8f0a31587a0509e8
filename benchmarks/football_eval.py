"""The football evaluation table: each player against GRF's built-in AI at the paper's levels (difficulty
0.01, 0.05, 0.25) and the stock scenarios (0.05, 0.6, 0.95); win/draw/loss, goal difference per match with
95% intervals, and the wall time. Usage: python benchmarks/football_eval.py [--games N] [--players ...]."""

from __future__ import annotations

import argparse
import time

from envs.football import LEVELS
from envs.football.evaluate import evaluate_football


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--games", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--players", nargs="+", default=["rule-based", "random"])
    parser.add_argument("--levels", nargs="+", default=list(LEVELS))
    parser.add_argument("--max-steps", type=int, default=None, help="shorter matches (default: the full 3000)")
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"{'player':<24}{'level':<14}{'games':>6}{'win':>7}{'win 95% CI':>16}{'draw':>7}{'loss':>7}"
          f"{'GD/match':>10}{'GD 95% CI':>18}{'wall s':>8}")
    for player in args.players:
        for level in args.levels:
            r = evaluate_football(player, level, args.games, workers=args.workers, max_steps=args.max_steps)
            e = r.extra
            print(f"{r.policy:<24}{level:<14}{r.games:>6}{r.win:>7.2f}   [{r.win_ci[0]:.2f}, {r.win_ci[1]:.2f}]"
                  f"{r.draw:>7.2f}{r.loss:>7.2f}{e['goal_diff']:>10.2f}   [{e['goal_diff_ci_low']:.2f}, "
                  f"{e['goal_diff_ci_high']:.2f}]{e['wall_s']:>8.0f}", flush=True)
    print(f"total wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
