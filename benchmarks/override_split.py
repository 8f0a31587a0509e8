"""Which part of appendix B.3's override helps or hurts a player: matches on the same seeds played with
the override off, as the env has it (`rules.overrides`: a loose ball a left player had last stays ours), and
with every loose ball counted against us (`loose-theirs`, the project's earlier reading of B.3: the rule-based
AI also took our own loose balls, between a carrier's touches and while our pass travelled).

It prints one JSON line per variant: goal difference per match with its 95% interval, goals for and
against, wins, losses, the fraction of steps the rule-based AI took, in all and by reason (set piece,
their ball, a loose ball we touched last, one they touched last or nobody has touched yet), the share of
steps the ball was ours, the share the policy played without it (the ball not ours and the rule-based
AI not acting: where the policy's own defending counts), and our spells of possession by who won the
ball (the policy, or the rule-based AI acting for it): how many per match, how long, and what share ended
in a goal for us. Seeds: match g plays `first + g`; docs/football.md's split uses --first 91001, a range the
evaluation table (`football_eval.py --seed 7`: 70,049 on) never plays.

Usage: python benchmarks/override_split.py [POLICY] --level paper-easy --games 10 --first 91001 (`make bench`
runs it bare: random, 30 matches)
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from envs.football.evaluate import workers_end_with_sigterm
from uri_core.evaluate import mean_half_width

VARIANTS = ("off", "b3", "loose-theirs")
WHY = ("set_piece", "theirs", "loose_we_touched_last", "loose_they_touched_last")


class Variant:
    """The override predicate of one variant for one match (GRFEnv calls it once per step with the side
    that owned the ball last: 1 us, 2 them, 0 nobody yet). It counts the steps it hands over, by reason, and
    our spells of possession (a loose ball we had last stays ours), each by who won the ball: the rule-based
    AI if it acted on the step before the spell began, else the policy."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.why = dict.fromkeys(WHY, 0)
        self.policy_without_ball = 0
        self.spells: list[dict[str, Any]] = []
        self._fired = False

    def __call__(self, state: dict[str, Any], last_touch: int) -> bool:
        from envs.football.rules import overrides

        ours = self._follow_possession(state, last_touch)
        fired = self.name != "off" and overrides(state, last_touch if self.name == "b3" else 0)
        if fired:
            self.why[self.reason(state, last_touch)] += 1
        elif not ours:
            self.policy_without_ball += 1
        self._fired = fired
        return fired

    def _follow_possession(self, state: dict[str, Any], last_touch: int) -> bool:
        """Count this step in our spells of possession; whether the ball is ours."""
        from envs.football.rules import in_our_possession

        ours = in_our_possession(state, last_touch)
        spell = self.spells[-1] if self.spells and self.spells[-1]["open"] else None
        if ours and spell is None:
            self.spells.append({"open": True, "won_by": "rule-based" if self._fired else "policy", "steps": 0,
                                "goals_at_start": state["score"][0], "scored": False})
        elif not ours and spell is not None:
            spell["open"] = False
        if ours:
            spell = self.spells[-1]
            spell["steps"] += 1
            spell["scored"] = state["score"][0] > spell["goals_at_start"]
        return ours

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
    spells = {who: [s for s in variant.spells if s["won_by"] == who] for who in ("policy", "rule-based")}
    return {"left": score["left"], "right": score["right"], "taken": score["overridden"],
            **{k: v / steps for k, v in variant.why.items()},
            "possession": sum(s["steps"] for s in variant.spells) / steps,
            "policy_without_ball": variant.policy_without_ball / steps,
            **{f"spells_{who}": len(v) for who, v in spells.items()},
            **{f"spell_steps_{who}": sum(s["steps"] for s in v) for who, v in spells.items()},
            **{f"spells_scored_{who}": sum(s["scored"] for s in v) for who, v in spells.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", nargs="?", default="random",
                        help="a trained policy's path or a baseline name (random, rule-based-zones); default random")
    parser.add_argument("--level", default="paper-easy")
    parser.add_argument("--games", type=int, default=10)
    parser.add_argument("--first", type=int, default=91001)
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with workers_end_with_sigterm(), ProcessPoolExecutor(args.workers,
                                                         mp_context=multiprocessing.get_context("spawn")) as pool:
        for variant in args.variants:
            jobs = [(args.policy, args.level, args.first + g, variant) for g in range(args.games)]
            rows = list(pool.map(match, jobs))
            gd = np.array([r["left"] - r["right"] for r in rows], dtype=float)
            half = mean_half_width(gd)
            print(json.dumps({
                "policy": args.policy, "level": args.level, "variant": variant, "games": len(gd),
                "seeds": f"{args.first}-{args.first + args.games - 1}", "goal_diff": round(gd.mean(), 3),
                "ci": [round(gd.mean() - half, 3), round(gd.mean() + half, 3)],
                "goals_for": round(float(np.mean([r["left"] for r in rows])), 3),
                "goals_against": round(float(np.mean([r["right"] for r in rows])), 3),
                "wins": int((gd > 0).sum()), "losses": int((gd < 0).sum()),
                "rule_based_share": round(float(np.mean([r["taken"] for r in rows])), 3),
                "share_by_reason": {k: round(float(np.mean([r[k] for r in rows])), 3) for k in WHY},
                "possession_share": round(float(np.mean([r["possession"] for r in rows])), 3),
                "policy_without_ball_share": round(float(np.mean([r["policy_without_ball"] for r in rows])), 3),
                "spells": {who: _spells(rows, who) for who in ("policy", "rule-based")}}), flush=True)


def _spells(rows: list[dict[str, Any]], who: str) -> dict[str, float]:
    """Our spells of possession begun by `who` winning the ball: per match, mean length in steps, and the
    share that ended with a goal for us."""
    n = sum(r[f"spells_{who}"] for r in rows)
    return {"per_match": round(n / len(rows), 1),
            "mean_steps": round(sum(r[f"spell_steps_{who}"] for r in rows) / max(n, 1), 1),
            "scored": round(sum(r[f"spells_scored_{who}"] for r in rows) / max(n, 1), 4)}


if __name__ == "__main__":
    main()
