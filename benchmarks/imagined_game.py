"""How the imagined football game compares with GRF's, step for step (3,000 steps a match in both): over a
workspace's imagined transitions, and over matches played in GRF, per 3,000 steps the goals each side scores,
the balls we win and lose, our shots, how often a player's zone changes (per player and step: the
simulator moves a player with a direction at GRF's pace, sim_info's `pace`) and how often the ball's does; and what
follows a ball we lose within the rest of its trajectory (a goal against, the ball won back, or the end
first: an imagined trajectory's horizon, a GRF match's last step).

`--grf LEVEL --policy SPEC --games N` adds the matches (the development seeds from --first, which the
evaluation table never plays; SPEC a baseline's name or a policy's path, `+override` for B.3's control), the
actions counted being those GRF played (the rule-based AI's where the override took over).

Usage: python benchmarks/imagined_game.py [WORKSPACE ...] [--grf paper-hard --policy random+override --games 2]
(bare: the football demo's default workspace, rehearsed first with `uri understand` and `uri rehearse football
--preset demo` where it holds no imagined data)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from collections.abc import Iterable
from functools import partial
from pathlib import Path
from typing import Any

from envs.football import primitives as P
from envs.football.rules import touched_last
from envs.football.state import MATCH_STEPS

OURS, THEIRS = 1, 2
Transition = tuple[dict[str, Any], int, dict[str, Any]]
AFTER_A_LOSS = ("goal against", "won back", "end")


def tallies(trajectories: Iterable[list[Transition]]) -> dict[str, Any]:
    """Counts over trajectories, each its (state, action, next state) in step order. A ball changes hands
    when the team that owns it is not the one that owned it last: a pass in flight or a loose ball (owner 0)
    between two of our touches is no loss, as GRF's ownership goes to 0 while a pass travels; the restart
    after a goal is no ball won or lost."""
    count: Counter[str] = Counter()
    after: Counter[str] = Counter()
    for steps in trajectories:
        last = steps[0][0]["ball_ownership"] if steps else 0
        for i, (s, action, n) in enumerate(steps):
            count["steps"] += 1
            count["player moves"] += sum(s[f"player_{p}"]["zone"] != n[f"player_{p}"]["zone"] for p in range(22))
            count["ball moves"] += s["ball_zone"] != n["ball_zone"]
            count["goals for"] += n["score"][0] > s["score"][0]
            count["goals against"] += n["score"][1] > s["score"][1]
            count["shots"] += s["ball_ownership"] == OURS and action == P.ACTIONS["action_shot"]
            owner = n["ball_ownership"]
            if n["score"] != s["score"]:
                last = owner                    # the restart's owner, if any, owned it first
                continue
            if owner and last and owner != last:
                count["balls won" if owner == OURS else "balls lost"] += 1
                if owner == THEIRS:
                    after[_after_a_loss(steps[i + 1:])] += 1
            last = touched_last(last, n)
    return {"counts": dict(count), "after_a_loss": {k: after[k] for k in AFTER_A_LOSS}}


def _after_a_loss(rest: list[Transition]) -> str:
    for s, _, n in rest:
        if n["score"][1] > s["score"][1]:
            return "goal against"
        if n["ball_ownership"] == OURS:
            return "won back"
    return "end"


def workspace_trajectories(workspace: Path) -> list[list[Transition]]:
    """The workspace's imagined trajectories (read_dataset orders them by trajectory and step), less the steps
    whose next state stayed invalid (kept as the model gave it, flagged state_valid; its trajectory ends there)."""
    from flows.rehearse import dataset_dir
    from uri_core.rehearse.dataset import read_dataset
    from uri_core.settings import load_settings

    table = read_dataset(dataset_dir(load_settings(home=str(workspace))))
    out: dict[str, list[Transition]] = {}
    for tid, state, action, nxt, valid in zip(*(table.column(c).to_pylist() for c in (
            "trajectory_id", "state_json", "action", "next_state_json", "state_valid")), strict=True):
        if valid:
            out.setdefault(tid, []).append((json.loads(state), int(action), json.loads(nxt)))
    return list(out.values())


def grf_trajectories(spec: str, level: str, games: int, first: int) -> list[list[Transition]]:
    """Matches of player SPEC (`+override` for B.3's control) at `level`, seeds first, first + 1, ..."""
    from envs.football.evaluate import play_one, player_spec

    name, override = player_spec(spec)
    out: list[list[Transition]] = []
    for seed in range(first, first + games):
        out.append([])
        play_one(name, level, seed, override=override, on_step=lambda s, a, n: out[-1].append((s, a, n)))
    return out


def demo_workspace() -> Path:
    """The football demo's default workspace, understood and rehearsed here if it holds no imagined data."""
    from flows.preflight import settings_for
    from flows.rehearse import dataset_dir

    settings = settings_for("football", "demo")
    if not any(dataset_dir(settings).glob("batch-*.parquet")):
        uri = Path(sys.executable).parent / "uri"
        for stage in ("understand", "rehearse"):
            subprocess.run([str(uri), stage, "football", "--preset", "demo"], check=True)
    return settings.workspace


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("workspaces", nargs="*", type=Path)
    parser.add_argument("--grf", metavar="LEVEL", default=None, help="also matches in GRF at this level")
    parser.add_argument("--policy", default="random+override", help="the player of those matches")
    parser.add_argument("--games", type=int, default=2)
    parser.add_argument("--first", type=int, default=91001, help="the first match's seed")
    args = parser.parse_args()
    if args.games < 1:
        parser.error(f"--games must be at least 1, got {args.games}")
    workspaces = args.workspaces or ([] if args.grf else [demo_workspace()])
    sources = {f"imagined, {ws}": partial(workspace_trajectories, ws) for ws in workspaces}
    if args.grf:
        sources[f"GRF {args.grf}, {args.policy}"] = partial(grf_trajectories, args.policy, args.grf, args.games,
                                                            args.first)
    per = ("goals for", "goals against", "balls won", "balls lost", "shots")
    print("| trajectories of | n | steps | " + " | ".join(f"{k} per match" for k in per)
          + " | a player's zone changes per step | the ball's zone changes per step | "
          + " | ".join(f"after a loss: {k}" for k in AFTER_A_LOSS) + " |")
    print("|---|---|---|" + "---|" * (len(per) + 2 + len(AFTER_A_LOSS)))
    for name, load in sources.items():
        trajectories = load()
        t = tallies(trajectories)
        c, lost, steps = t["counts"], max(t["counts"].get("balls lost", 0), 1), max(t["counts"]["steps"], 1)
        print(f"| {name} | {len(trajectories)} | {c['steps']} | "
              + " | ".join(f"{c.get(k, 0) * MATCH_STEPS / steps:.1f}" for k in per)
              + f" | {c['player moves'] / 22 / steps:.3f} | {c['ball moves'] / steps:.3f} | "
              + " | ".join(f"{t['after_a_loss'][k]} ({t['after_a_loss'][k] / lost:.2f})" for k in AFTER_A_LOSS) + " |",
              flush=True)


if __name__ == "__main__":
    main()
