"""Which part of appendix B.3's override helps or hurts a player: matches on the same seeds played with
the override off, as the env has it (`rules.overrides`: a loose ball a left player had last stays ours), and
with every loose ball counted against us (the override of the project before stop 23: the rule-based AI also
took our own loose balls, between a carrier's touches and while our pass travelled).

It prints one JSON line per variant: goal difference per match with its 95% interval, goals for and
against, wins, losses and the fraction of steps the rule-based AI took, in all and by reason (set piece,
their ball, a loose ball we touched last, one they touched last or nobody has touched yet). Seeds: match g
plays `first + g`; the README's split uses --first 91001, a range the evaluation table
(`football_eval.py --seed 7`: 70,049 on) never plays.

Usage: python benchmarks/override_split.py POLICY --level paper-easy --games 10 --first 91001
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from envs.football.evaluate import stop_workers_on_sigterm
from uri_core.evaluate import Z95

VARIANTS = ("off", "b3", "loose-theirs")
WHY = ("set_piece", "theirs", "loose_we_touched_last", "loose_they_touched_last")


class Variant:
    """The override predicate of one variant for one match (GRFEnv calls it once per step with the side
    that owned the ball last: 1 us, 2 them, 0 nobody yet); it counts the steps it hands over, by reason."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.why = dict.fromkeys(WHY, 0)

    def __call__(self, state: dict[str, Any], last_touch: int) -> bool:
        from envs.football.rules import overrides

        if self.name == "off":
            return False
        fired = overrides(state, last_touch if self.name == "b3" else 0)
        if fired:
            self.why[self.reason(state, last_touch)] += 1
        return fired

    @staticmethod
    def reason(state: dict[str, Any], last_touch: int) -> str:
        if state["game_mode"] != "Normal":
            return "set_piece"
        if state["ball_ownership"] == 2:
            return "theirs"
        return "loose_we_touched_last" if last_touch == 1 else "loose_they_touched_last"


def match(args: tuple[str, str, int, str]) -> dict[str, Any]:
    from envs.football.evaluate import play_one

    spec, level, seed, name = args
    variant = Variant(name)
    score = play_one(spec, level, seed, override=variant)
    steps = max(score["steps"], 1)
    return {"left": score["left"], "right": score["right"], "taken": score["overridden"],
            **{k: v / steps for k, v in variant.why.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", help="a trained policy's path or a baseline name (random, rule-based-zones)")
    parser.add_argument("--level", default="paper-easy")
    parser.add_argument("--games", type=int, default=10)
    parser.add_argument("--first", type=int, default=91001)
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    stop_workers_on_sigterm()
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for variant in args.variants:
            jobs = [(args.policy, args.level, args.first + g, variant) for g in range(args.games)]
            rows = list(pool.map(match, jobs))
            gd = np.array([r["left"] - r["right"] for r in rows], dtype=float)
            half = Z95 * gd.std(ddof=1) / math.sqrt(len(gd)) if len(gd) > 1 else 0.0
            print(json.dumps({
                "policy": args.policy, "level": args.level, "variant": variant, "games": len(gd),
                "seeds": f"{args.first}-{args.first + args.games - 1}", "goal_diff": round(gd.mean(), 3),
                "ci": [round(gd.mean() - half, 3), round(gd.mean() + half, 3)],
                "goals_for": round(float(np.mean([r["left"] for r in rows])), 3),
                "goals_against": round(float(np.mean([r["right"] for r in rows])), 3),
                "wins": int((gd > 0).sum()), "losses": int((gd < 0).sum()),
                "rule_based_share": round(float(np.mean([r["taken"] for r in rows])), 3),
                "share_by_reason": {k: round(float(np.mean([r[k] for r in rows])), 3) for k in WHY}}), flush=True)


if __name__ == "__main__":
    main()
