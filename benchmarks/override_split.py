"""Which part of appendix B.3's override helps or hurts a player: matches on the same seeds played with
the override off, as the env has it (`rules.overrides`), and with the duel part limited to a ball the other
side has or touched last (a loose ball between our own touches or in our own pass stays with the player).

The last variant is a diagnostic, not the project's override: it asks whether handing our own loose ball
to the rule-based AI is where the override's cost lies. It prints one JSON line per variant: goal
difference per match with its 95% interval, goals for and against, wins, losses and the fraction of steps
the rule-based AI took, in all and by reason (set piece, their ball, a loose ball
we touched last, one they touched last or nobody has touched yet). Seeds: match g plays `first + g`; the README's split uses --first 91001, a range the
evaluation table (`football_eval.py --seed 7`: 70,049 on) never plays.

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

from uri_core.evaluate import Z95

VARIANTS = ("off", "b3", "theirs-only")
WHY = ("set_piece", "theirs", "loose_we_touched_last", "loose_they_touched_last")


def _why(state: dict[str, Any], last_team: int) -> str:
    if state["game_mode"] != "Normal":
        return "set_piece"
    if state["ball_ownership"] == 2:
        return "theirs"
    return "loose_we_touched_last" if last_team == 1 else "loose_they_touched_last"


def fires(variant: str, state: dict[str, Any], last_team: int) -> bool:
    """Whether the rule-based AI acts under `variant`; `last_team` is the side that touched the ball last
    (1 us, 2 them, 0 nobody yet). `theirs-only` is B.3's rule with a loose ball we touched last counted ours."""
    from envs.football.rules import overrides

    if variant == "off":
        return False
    if variant == "theirs-only" and state["ball_ownership"] == 0 and last_team == 1:
        state = {**state, "ball_ownership": 1}
    return overrides(state)


def match(args: tuple[str, str, int, str]) -> dict[str, Any]:
    import torch

    from envs.football import FootballDomain
    from envs.football.evaluate import load_football_player
    from envs.football.rules import RuleBasedAI

    spec, level, seed, variant = args
    torch.set_num_threads(1)
    player, rules = load_football_player(spec), RuleBasedAI()
    rng = np.random.default_rng(seed)
    env = FootballDomain().make_env(level, override=False)
    try:
        _, info = env.reset(seed=seed)
        done, last_team, steps, taken = False, 0, 0, 0
        why = dict.fromkeys(WHY, 0)
        while not done:
            state = info["state"]
            last_team = state["ball_ownership"] or last_team
            action = player.act(state, rng)
            if fires(variant, state, last_team):
                action, taken = rules.act_raw(info["raw"], rng), taken + 1
                why[_why(state, last_team)] += 1
            steps += 1
            _, _, term, trunc, info = env.step(action)
            done = term or trunc
    finally:
        env.close()
    left, right = info["state"]["score"]
    return {"left": left, "right": right, "taken": taken / max(steps, 1),
            **{k: v / max(steps, 1) for k, v in why.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", help="a trained policy's path or a baseline name (random, rule-based-zones)")
    parser.add_argument("--level", default="paper-easy")
    parser.add_argument("--games", type=int, default=10)
    parser.add_argument("--first", type=int, default=91001)
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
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
