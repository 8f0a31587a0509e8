"""GRF's pace in zones, measured in matches: per step, how often a player's zone changes (every player; those
off the ball who have a direction, which is whom the simulator moves), how often the ball's zone changes while a player owns it and while it is loose, how far a
loose ball travels (Chebyshev zones a step), and a pass's flight: the steps from the pass until a player owns
the ball again and the zones it covered. These are the figures envs/football/sim_info.yaml states as the
game's pace and the zone simulator moves at.

The matches play development seeds (--first on, 93,001 by default), which no evaluation uses.

Usage: python benchmarks/grf_pace.py [--policy rule-based] [--levels paper-easy paper-medium paper-hard]
       [--games 1] [--first 93001] [--max-steps S]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from typing import Any

from envs.football import primitives as P

Transition = tuple[dict[str, Any], int, dict[str, Any]]


def _cheb(a: list[int], b: list[int]) -> int:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def pace(steps: list[Transition]) -> Counter[str]:
    """Counts over one match's (state, action played, next state), in step order; steps across a goal or a
    set piece's restart (a game mode other than Normal on either side) are left out, as the ball is placed
    there, not played."""
    c: Counter[str] = Counter()
    flight: tuple[list[int], int] | None = None     # a pass in flight: the passer's zone and its steps so far
    for s, action, n in steps:
        if s["game_mode"] != "Normal" or n["game_mode"] != "Normal" or s["score"] != n["score"]:
            flight = None
            continue
        c["steps"] += 1
        moved = [_cheb(s[f"player_{i}"]["zone"], n[f"player_{i}"]["zone"]) for i in range(22)]
        c["player steps"] += 22
        owner = s["ball_ownership_player"]
        c["player changes"] += sum(m > 0 for m in moved)
        c["player zones"] += sum(moved)
        facing = [i for i in range(22) if s[f"player_{i}"]["direction"] != "none" and i != owner]
        c["moving steps"] += len(facing)
        c["moving changes"] += sum(moved[i] > 0 for i in facing)
        ball = _cheb(s["ball_zone"], n["ball_zone"])
        if owner >= 0 and n["ball_ownership_player"] == owner:
            c["carried steps"] += 1
            c["carried changes"] += ball > 0
        elif owner < 0 and n["ball_ownership_player"] < 0:
            c["loose steps"] += 1
            c["loose changes"] += ball > 0
            c["loose zones"] += ball
        if flight is not None:
            flight = (flight[0], flight[1] + 1)
            if n["ball_ownership_player"] >= 0:
                c["passes"] += 1
                c["pass steps"] += flight[1]
                c["pass zones"] += _cheb(flight[0], n["ball_zone"])
                flight = None
        elif owner == s["active_player"] and P.is_pass(action) and n["ball_ownership_player"] < 0:
            flight = (list(s["ball_zone"]), 1)
    return c


def rates(c: Counter[str]) -> dict[str, float]:
    def per(a: str, b: str) -> float:
        return c[a] / c[b] if c[b] else float("nan")

    return {"a player's zone changes per step": per("player changes", "player steps"),
            "zones a player covers per step": per("player zones", "player steps"),
            "share of players off the ball with a direction": per("moving steps", "player steps"),
            "their zone changes per step": per("moving changes", "moving steps"),
            "the carried ball's zone changes per step": per("carried changes", "carried steps"),
            "share of steps the ball is loose": per("loose steps", "steps"),
            "the loose ball's zone changes per step": per("loose changes", "loose steps"),
            "zones a loose ball covers per step": per("loose zones", "loose steps"),
            "steps a pass is in flight": per("pass steps", "passes"),
            "zones a pass covers": per("pass zones", "passes"),
            "zones a pass covers per step in flight": per("pass zones", "pass steps")}


def main() -> None:
    from envs.football.evaluate import play_one, player_spec

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="rule-based", help="a baseline's name or a policy's path, +override")
    parser.add_argument("--levels", nargs="+", default=["paper-easy", "paper-medium", "paper-hard"])
    parser.add_argument("--games", type=int, default=1, help="matches per level")
    parser.add_argument("--first", type=int, default=93001, help="the first match's seed (development seeds)")
    parser.add_argument("--max-steps", type=int, default=None)
    args = parser.parse_args()
    if args.games < 1:
        parser.error(f"--games must be at least 1, got {args.games}")
    name, override = player_spec(args.policy)
    total: Counter[str] = Counter()
    seed = args.first
    print("| level | seed | steps | " + " | ".join(rates(Counter())) + " |")
    print("|---|---|---|" + "---|" * len(rates(Counter())))
    start = time.perf_counter()
    for level in args.levels:
        for _ in range(args.games):
            steps: list[Transition] = []
            play_one(name, level, seed, override=override, max_steps=args.max_steps,
                     on_step=lambda s, a, n, kept=steps: kept.append((s, a, n)))
            c = pace(steps)
            total += c
            print(f"| {level} | {seed} | {c['steps']} | " + " | ".join(f"{v:.3f}" for v in rates(c).values()) + " |",
                  flush=True)
            seed += 1
    print(f"| all | {args.first}-{seed - 1} | {total['steps']} | "
          + " | ".join(f"{v:.3f}" for v in rates(total).values()) + " |")
    print(f"\n{total['passes']} passes; wall {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
