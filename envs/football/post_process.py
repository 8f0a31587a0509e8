"""The next state from a dynamics answer's key fields (the paper's PostProcessObs, appendix F.2.2).

The dynamics model is asked for the fields that decide a step (KEY_FIELDS: the step, the score, who owns the
ball, where the ball is, and where the player we control ends up); the rest follows from the game's mechanics
as sim_info states them: every other player with a direction changes zone at GRF's pace (sim_info's `pace`: on
that share of the steps, one zone in his direction; nobody moves in the step of a goal, after which play
restarts), the ball's owner stands in the ball's zone, a movement action turns the
active player and sets the sticky direction, and a Left player who owns the ball becomes the one we control.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

from envs.football.state import (
    ACTION_DIRECTION,
    DIRECTION_STEP,
    N_ZONES_X,
    N_ZONES_Y,
    STICKY_OF_DIRECTION,
    _int,
    _zone,
    canonical,
    game_time,
)
from uri_core.domain import InvalidState, SimInfo

KEY_FIELDS = ("step", "score", "ball_ownership", "ball_ownership_player", "ball_zone", "active_player_zone")
# fields an answer may give as well, where the mechanics alone would decide otherwise
OPTIONAL_FIELDS = ("active_player", "game_mode", "ball_direction")
_FULL = ("sticky_actions", "ball_direction", "player_0", "player_21")
_DIRECTION_STICKY = set(STICKY_OF_DIRECTION.values())
_PACE_KEYS = ("player", "carrier", "loose_ball")


def _pace() -> dict[str, float]:
    """sim_info's `pace`: the share of steps on which a player off the ball who has a direction, the ball's
    carrier and a loose ball change zone (GRF's, measured by benchmarks/grf_pace.py)."""
    path = Path(__file__).with_name("sim_info.yaml")
    pace = getattr(SimInfo.load(path), "pace", None)
    if not isinstance(pace, dict) or set(pace) != set(_PACE_KEYS) \
            or not all(isinstance(pace[k], float) and 0 < pace[k] <= 1 for k in _PACE_KEYS):
        raise ValueError(f"{path}: pace must map {list(_PACE_KEYS)} each to a share of steps in (0, 1], got {pace!r}")
    return pace


PACE = _pace()
_SPREAD = (math.sqrt(5) - 1) / 2    # golden-ratio offsets spread the players' turns over the steps


def on_the_move(step: int, player: int) -> bool:
    """Whether player `player`, off the ball and with a direction, changes zone in the step from `step`: on a
    share PACE["player"] of the steps, evenly spaced, each player on steps of his own (the compact state keeps
    no position within a zone, so the game moves him on a schedule)."""
    phase = (player * _SPREAD) % 1.0
    return math.floor((step + 1) * PACE["player"] + phase) > math.floor(step * PACE["player"] + phase)


def key_fields(nxt: dict[str, Any], actor: int) -> dict[str, Any]:
    """What a dynamics answer gives of the next state `nxt`, where player `actor` was the one we controlled."""
    return {"step": nxt["step"], "score": list(nxt["score"]), "ball_ownership": nxt["ball_ownership"],
            "ball_ownership_player": nxt["ball_ownership_player"], "ball_zone": list(nxt["ball_zone"]),
            "active_player_zone": list(nxt[f"player_{actor}"]["zone"])}


def step_zone(zone: list[int], direction: str) -> list[int]:
    dx, dy = DIRECTION_STEP[direction]
    return [min(max(zone[0] + dx, 1), N_ZONES_X), min(max(zone[1] + dy, 1), N_ZONES_Y)]


def apply_sticky(state: dict[str, Any], nxt: dict[str, Any], action: int) -> None:
    """The active player's direction and the sticky actions after `action` (GRF's sticky actions)."""
    me = nxt[f"player_{state['active_player']}"]
    sticky = list(state["sticky_actions"])
    if action in ACTION_DIRECTION:
        me["direction"] = ACTION_DIRECTION[action]
        sticky = [s for s in sticky if s not in _DIRECTION_STICKY] + [STICKY_OF_DIRECTION[me["direction"]]]
    elif action == 14:
        me["direction"] = "none"
        sticky = [s for s in sticky if s not in _DIRECTION_STICKY]
    elif action in (13, 15, 17, 18):
        name = "Sprint" if action in (13, 15) else "Dribble"
        sticky = [s for s in sticky if s != name] + ([name] if action in (13, 17) else [])
    nxt["sticky_actions"] = sticky


def complete(state: dict[str, Any], action: int, proposed: Any) -> dict[str, Any]:
    """The whole next state from the key fields of `proposed` (a whole state is taken as it is); InvalidState
    names a missing or malformed field, or an owner who cannot reach the ball in one step."""
    if not isinstance(proposed, dict):
        raise InvalidState(f"next_state must be a JSON object with the keys {list(KEY_FIELDS)}")
    if all(k in proposed for k in _FULL):
        return proposed
    missing = [k for k in KEY_FIELDS if k not in proposed]
    if missing:
        raise InvalidState(f"next_state lacks the key fields {missing}; give {list(KEY_FIELDS)}")
    before = canonical(state)
    actor = before["active_player"]
    step = _int(proposed["step"], "step", 0, 10**6)
    owner = _int(proposed["ball_ownership_player"], "ball_ownership_player", -1, 21)
    ball_zone = _zone(proposed["ball_zone"], "ball_zone")
    actor_zone = _zone(proposed["active_player_zone"], "active_player_zone")
    score = proposed["score"]
    goal = score != before["score"]

    nxt = copy.deepcopy(before)
    nxt.update(step=step, time=game_time(min(step, 3000)), score=score, ball_ownership=proposed["ball_ownership"],
               ball_ownership_player=owner, ball_zone=ball_zone)
    apply_sticky(before, nxt, action)
    if not goal:
        for i in range(22):
            if on_the_move(before["step"], i):
                p = nxt[f"player_{i}"]
                p["zone"] = step_zone(p["zone"], p["direction"])
    nxt[f"player_{actor}"]["zone"] = actor_zone
    if owner >= 0 and owner != actor:
        was = before[f"player_{owner}"]["zone"]
        if not goal and max(abs(was[0] - ball_zone[0]), abs(was[1] - ball_zone[1])) > 1:
            raise InvalidState(f"ball_ownership_player {owner} is at zone {was} and cannot reach ball_zone "
                               f"{ball_zone} in one step (a player moves at most one zone a step)")
        nxt[f"player_{owner}"]["zone"] = list(ball_zone)
    nxt["ball_direction"] = proposed.get("ball_direction") or (
        nxt[f"player_{owner}"]["direction"] if owner >= 0 else "none" if goal else before["ball_direction"])
    nxt["active_player"] = proposed.get("active_player", owner if 0 <= owner <= 10 else actor)
    nxt["game_mode"] = proposed.get("game_mode") or ("KickOff" if goal else "Normal")
    return canonical(nxt)
