"""How the imagined football game compares with GRF's: over a workspace's imagined transitions, per 3,000
steps (one match), the goals each side scores, the balls we win and lose, and our shots; and what follows a
ball we lose within the rest of its trajectory (a goal against, the ball won back, or the horizon first).

GRF's side of the comparison is `benchmarks/override_split.py`'s output: spells of possession per match (one
per ball we win) and goals for and against. A step is 1.8 s in both (sim_info: 3,000 steps a match).

Usage: python benchmarks/imagined_game.py [WORKSPACE ...] (bare: the football demo's default workspace,
rehearsed first with `uri understand` and `uri rehearse football --preset demo` where it holds no imagined data)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from envs.football import primitives as P
from envs.football.state import MATCH_STEPS

OURS, THEIRS = 1, 2
AFTER_A_LOSS = ("goal against", "won back", "horizon")


def tallies(trajectories: Iterable[list[tuple[dict[str, Any], int, dict[str, Any]]]]) -> dict[str, Any]:
    """Counts over trajectories, each its (state, action, next state) in step order."""
    count: Counter[str] = Counter()
    after: Counter[str] = Counter()
    for steps in trajectories:
        for i, (s, action, n) in enumerate(steps):
            count["steps"] += 1
            count["goals for"] += n["score"][0] > s["score"][0]
            count["goals against"] += n["score"][1] > s["score"][1]
            count["balls won"] += s["ball_ownership"] != OURS and n["ball_ownership"] == OURS
            count["shots"] += s["ball_ownership"] == OURS and action == P.ACTIONS["action_shot"]
            if s["ball_ownership"] == OURS and n["ball_ownership"] == THEIRS:
                count["balls lost"] += 1
                after[_after_a_loss(steps[i + 1:])] += 1
    return {"counts": dict(count), "after_a_loss": {k: after[k] for k in AFTER_A_LOSS}}


def _after_a_loss(rest: list[tuple[dict[str, Any], int, dict[str, Any]]]) -> str:
    for s, _, n in rest:
        if n["score"][1] > s["score"][1]:
            return "goal against"
        if n["ball_ownership"] == OURS:
            return "won back"
    return "horizon"


def workspace_trajectories(workspace: Path) -> list[list[tuple[dict[str, Any], int, dict[str, Any]]]]:
    """The workspace's imagined trajectories (read_dataset orders them by trajectory and step)."""
    from flows.rehearse import dataset_dir
    from uri_core.rehearse.dataset import read_dataset
    from uri_core.settings import load_settings

    table = read_dataset(dataset_dir(load_settings(home=str(workspace))))
    out: dict[str, list[tuple[dict[str, Any], int, dict[str, Any]]]] = {}
    for tid, state, action, nxt in zip(*(table.column(c).to_pylist() for c in
                                         ("trajectory_id", "state_json", "action", "next_state_json")), strict=True):
        out.setdefault(tid, []).append((json.loads(state), int(action), json.loads(nxt)))
    return list(out.values())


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
    args = parser.parse_args()
    if not args.workspaces:
        args.workspaces = [demo_workspace()]
    per = ("goals for", "goals against", "balls won", "balls lost", "shots")
    print("| workspace | trajectories | steps | " + " | ".join(f"{k} per match" for k in per) + " | "
          + " | ".join(f"after a loss: {k}" for k in AFTER_A_LOSS) + " |")
    print("|---|---|---|" + "---|" * (len(per) + len(AFTER_A_LOSS)))
    for ws in args.workspaces:
        trajectories = workspace_trajectories(ws)
        t = tallies(trajectories)
        c, lost = t["counts"], max(t["counts"].get("balls lost", 0), 1)
        scale = MATCH_STEPS / max(c["steps"], 1)
        print(f"| {ws} | {len(trajectories)} | {c['steps']} | "
              + " | ".join(f"{c.get(k, 0) * scale:.1f}" for k in per) + " | "
              + " | ".join(f"{t['after_a_loss'][k]} ({t['after_a_loss'][k] / lost:.2f})" for k in AFTER_A_LOSS) + " |")


if __name__ == "__main__":
    main()
