"""What a football player does off the ball where appendix B.3's override leaves it in charge: play is on
(game mode Normal), the opponents have the ball, and it lies more than one zone from the active player
(a ball within one zone is the override's duel). Over the shipped initial states (positions from GRF
matches) and over a workspace's imagined states, the share of each player's actions that

- `to ball`: move in the direction of the ball's zone (`primitives.move_towards`, what the book's "go to the
  ball" rule returns), `near`: in one of the two directions beside it (45 degrees off), `across`: at right
  angles to it, `away`: in the opposite three,
- `sprint`, `idle` (idle or release direction), or are anything else (`other`: passes, shots, slides, the
  dribble and the releases of sprint and dribble).

Rows: each policy path given, and `rule-based-zones` (the project's rules on the compact state), on the
shipped states; with --workspace, on that workspace's imagined states the behaviour the data holds (the
policy LLM's actions) and the same players. The shipped states are the rule-based AI's own matches, so
they are states the rule-based AI reached, not states the learned policy would.

Usage: python benchmarks/off_ball.py POLICY ... [--workspace WS]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from envs.football import primitives as P
from envs.football.state import ACTION_DIRECTION, DIRECTIONS

KINDS = ("to ball", "near", "across", "away", "sprint", "idle", "other")


def off_ball(state: dict[str, Any]) -> bool:
    """Play on, the opponents on the ball, and the ball more than one zone from the active player."""
    me = state[f"player_{state['active_player']}"]["zone"]
    ball = state["ball_zone"]
    return (state["game_mode"] == "Normal" and state["ball_ownership"] == 2
            and max(abs(me[0] - ball[0]), abs(me[1] - ball[1])) > 1)


def kind(state: dict[str, Any], action: int) -> str:
    """Which of KINDS an action is in a state off the ball."""
    if action == P.ACTIONS["action_sprint"]:
        return "sprint"
    if action in (P.ACTIONS["action_idle"], P.ACTIONS["action_release_direction"]):
        return "idle"
    if action not in ACTION_DIRECTION:
        return "other"
    want = DIRECTIONS.index(P.direction_to(P.my_zone(state), state["ball_zone"]))
    off = abs(DIRECTIONS.index(ACTION_DIRECTION[action]) - want)
    return ("to ball", "near", "across", "away", "away")[min(off, 8 - off)]


def shares(states: list[dict[str, Any]], actions: list[int]) -> dict[str, float]:
    counts = Counter(kind(s, a) for s, a in zip(states, actions, strict=True))
    return {k: counts[k] / max(len(states), 1) for k in KINDS}


def imagined_states(workspace: Path) -> tuple[list[dict[str, Any]], list[int]]:
    """The valid imagined transitions' states and the behaviour's actions, off the ball."""
    from flows.rehearse import dataset_dir
    from uri_core.rehearse.dataset import read_dataset
    from uri_core.settings import load_settings

    table = read_dataset(dataset_dir(load_settings(home=str(workspace))))
    states, actions = [], []
    for text, action, valid in zip(table.column("state_json").to_pylist(), table.column("action").to_pylist(),
                                   table.column("action_valid").to_pylist(), strict=True):
        state = json.loads(text)
        if valid and off_ball(state):
            states.append(state)
            actions.append(int(action))
    return states, actions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policies", nargs="*", type=Path, help="trained policies' paths")
    parser.add_argument("--workspace", type=Path, default=None, help="also the imagined states of this workspace")
    args = parser.parse_args()
    from envs.football import INITIAL_STATES, FootballDomain
    from envs.football.collect import load_states
    from uri_core.evaluate import load_player

    domain = FootballDomain()
    players = {str(p): load_player(domain, str(p)) for p in args.policies}
    players["rule-based-zones"] = domain.players()["rule-based-zones"]()
    rng = np.random.default_rng(0)
    sets = {"shipped": [s for s in load_states(INITIAL_STATES) if off_ball(s)]}
    behaviour: list[int] = []
    if args.workspace:
        sets["imagined"], behaviour = imagined_states(args.workspace)
    print("| states | player | n | " + " | ".join(KINDS) + " |\n|---|---|---|" + "---|" * len(KINDS))
    for where, states in sets.items():
        rows = [("behaviour (the data)", behaviour)] if where == "imagined" else []
        rows += [(name, [int(p.act(s, rng)) for s in states]) for name, p in players.items()]
        for name, actions in rows:
            got = shares(states, actions)
            print(f"| {where} | {name} | {len(states)} | " + " | ".join(f"{got[k]:.2f}" for k in KINDS) + " |")


if __name__ == "__main__":
    main()
