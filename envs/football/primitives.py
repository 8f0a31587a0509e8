"""The perception primitives of football: everything the simulator's pseudocode can see of a state.

A state is appendix B.1's compact state (envs/football/state.py), seen by the pseudocode as a record
(`obs.ball_zone`, `obs.player_3.zone`). Zones run x 1..20 from the Left (our) goal to the Right goal and
y 1..12 from the bottom touchline to the top one; a zone is 6 m long (x) and 7.5 m wide (y). We are the
Left team, players 0-10; the opponents are 11-21. These are the names the pseudocode may use, and all the
simulator knows of the game besides the mechanics its sim_info states:

| name | what it is |
|---|---|
| `action_idle` ... `action_release_dribble` | the 19 actions, 0..18 (names of state.ACTION_NAMES) |
| `MOVES`, `PASSES` | the eight movement actions 1..8; the three passes 9, 10, 11 |
| `is_move(a)`, `is_pass(a)`, `is_shot(a)` | what kind of action `a` is |
| `OPPONENT_GOAL`, `OWN_GOAL`, `CENTRE_SPOT` | the zones (20, 6), (1, 6) and (10, 6) |
| `US`, `THEM`, `NOBODY` | the values 1, 2, 0 of `obs.ball_ownership` |
| `zone_of(obs, i)`, `role_of(obs, i)` | player i's zone and role |
| `my_zone(obs)`, `my_role(obs)`, `facing(obs)` | the active player's zone, role and direction |
| `ball_zone(obs)`, `ball_owner(obs)` | the ball's zone; its owner's index (-1: nobody) |
| `i_have_ball(obs)` | the active player owns the ball |
| `we_have_ball(obs)`, `teammate_has_ball(obs)` | our team owns it; a teammate other than the active player does |
| `they_have_ball(obs)`, `ball_is_loose(obs)` | the opponents own it; nobody does |
| `sprinting(obs)`, `dribbling(obs)` | the active player's sticky sprint / dribble |
| `in_own_half(z)`, `in_opponent_half(z)` | x <= 10; x >= 11 |
| `in_own_box(z)`, `in_opponent_box(z)` | the penalty areas of appendix F.4: x 1..2 or 18..20, y 4..8 |
| `near_own_box(z)`, `near_opponent_box(z)` | within one zone of that penalty area |
| `on_wing(z)`, `in_front_of_goal(z)` | y <= 3 or y >= 10; in the opponent's box with y 5..8 |
| `distance(a, b)` | metres between two zones' centres |
| `distance_to_goal(z)`, `distance_to_own_goal(z)` | metres from a zone's centre to the middle of that goal line |
| `angle_to_goal(z)` | degrees between straight at the opponent's goal (0) and the line from z to it |
| `direction_to(a, b)` | the compass direction from zone a to zone b ("east" ... or "none") |
| `move_towards(obs, z)` | the movement action taking the active player one zone towards z (idle if there) |
| `dribble_towards(obs, z)` | a dribble towards z: the dribble switched on (`action_dribble`) while it is off, then the movement towards z |
| `teammates(obs)`, `opponents(obs)` | our players other than the active one; the opponents |
| `nearest_opponent(obs, z=None)`, `nearest_teammate(obs, z=None)` | the index nearest zone z (default: the active player's) |
| `distance_to_nearest_opponent(obs)`, `distance_to_nearest_teammate(obs)` | metres, from the active player |
| `opponents_near(obs, z=None, zones=1)`, `teammates_near(...)` | how many are within `zones` zones (Chebyshev) of z |
| `space_ahead(obs)` | no opponent in the three zones ahead of the active player, one row either side |
| `teammate_in_direction(obs, i, direction)` | player i's teammate nearest the line in that direction (None if nobody is within 90 degrees of it) |
| `on_ball_path(obs)` | the active player stands in the ball carrier's zone or the next zone along his direction |
| `game_mode(obs)`, `minute(obs)`, `score_difference(obs)` | the mode; the match minute (0-90); our goals minus theirs |
| `scored(obs, nxt)`, `conceded(obs, nxt)`, `lost_ball(obs, nxt)`, `won_ball(obs, nxt)` | what changed between two states |
| `gained_ground(obs, nxt)` | we owned the ball in both and it moved towards the opponent's goal |
| `falls_with(value, scale)` | scale / (scale + value): 1 at 0, one half at `scale` |
| `choice(items)`, `avoid(actions)` | bound by the role: a random pick; a prohibition |

No rule of play is here: the primitives perceive, they do not decide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from envs.football.state import (
    ACTION_NAMES,
    DIRECTION_STEP,
    DIRECTIONS,
    N_ZONES_X,
    N_ZONES_Y,
    in_penalty_area,
)

ZONE_X_M, ZONE_Y_M = 6.0, 7.5           # metres a zone spans in x and in y (120 m x 90 m)
ACTIONS = {f"action_{name}": i for i, name in enumerate(ACTION_NAMES)}
MOVES = list(range(1, 9))
PASSES = [9, 10, 11]
SHOT = 12
OPPONENT_GOAL, OWN_GOAL, CENTRE_SPOT = [20, 6], [1, 6], [10, 6]
US, THEM, NOBODY = 1, 2, 0
# the movement action of each compass direction (state.ACTION_DIRECTION inverted)
_MOVE_OF = {"west": 1, "northwest": 2, "north": 3, "northeast": 4, "east": 5, "southeast": 6, "south": 7,
            "southwest": 8}
Zone = Sequence[int]


def _player(obs: Any, i: int) -> Any:
    return obs[f"player_{i}"]


def zone_of(obs: Any, i: int) -> list[int]:
    return list(_player(obs, i)["zone"])


def role_of(obs: Any, i: int) -> str:
    return _player(obs, i)["role"]


def my_zone(obs: Any) -> list[int]:
    return zone_of(obs, obs["active_player"])


def my_role(obs: Any) -> str:
    return role_of(obs, obs["active_player"])


def facing(obs: Any) -> str:
    return _player(obs, obs["active_player"])["direction"]


def ball_zone(obs: Any) -> list[int]:
    return list(obs["ball_zone"])


def ball_owner(obs: Any) -> int:
    return int(obs["ball_ownership_player"])


def i_have_ball(obs: Any) -> bool:
    return obs["ball_ownership_player"] == obs["active_player"]


def we_have_ball(obs: Any) -> bool:
    return obs["ball_ownership"] == US


def teammate_has_ball(obs: Any) -> bool:
    return we_have_ball(obs) and not i_have_ball(obs)


def they_have_ball(obs: Any) -> bool:
    return obs["ball_ownership"] == THEM


def ball_is_loose(obs: Any) -> bool:
    return obs["ball_ownership"] == NOBODY


def sprinting(obs: Any) -> bool:
    return "Sprint" in obs["sticky_actions"]


def dribbling(obs: Any) -> bool:
    return "Dribble" in obs["sticky_actions"]


def is_move(action: int) -> bool:
    return action in MOVES


def is_pass(action: int) -> bool:
    return action in PASSES


def is_shot(action: int) -> bool:
    return action == SHOT


# ------------------------------------------------------------------------------------------ places

def in_own_half(z: Zone) -> bool:
    return z[0] <= N_ZONES_X // 2


def in_opponent_half(z: Zone) -> bool:
    return z[0] > N_ZONES_X // 2


def in_own_box(z: Zone) -> bool:
    return in_penalty_area(z, "Left")


def in_opponent_box(z: Zone) -> bool:
    return in_penalty_area(z, "Right")


def near_own_box(z: Zone) -> bool:
    return z[0] <= 3 and 3 <= z[1] <= 9


def near_opponent_box(z: Zone) -> bool:
    return z[0] >= 17 and 3 <= z[1] <= 9


def on_wing(z: Zone) -> bool:
    return z[1] <= 3 or z[1] >= N_ZONES_Y - 2


def in_front_of_goal(z: Zone) -> bool:
    return in_opponent_box(z) and 5 <= z[1] <= 8


def _metres(z: Zone) -> tuple[float, float]:
    return (z[0] - 0.5) * ZONE_X_M, (z[1] - 0.5) * ZONE_Y_M


def distance(a: Zone, b: Zone) -> float:
    (ax, ay), (bx, by) = _metres(a), _metres(b)
    return math.hypot(ax - bx, ay - by)


_GOAL_Y_M = N_ZONES_Y * ZONE_Y_M / 2     # the middle of a goal line, 45 m up the touchline


def distance_to_goal(z: Zone) -> float:
    x, y = _metres(z)
    return math.hypot(N_ZONES_X * ZONE_X_M - x, _GOAL_Y_M - y)


def distance_to_own_goal(z: Zone) -> float:
    x, y = _metres(z)
    return math.hypot(x, _GOAL_Y_M - y)


def angle_to_goal(z: Zone) -> float:
    x, y = _metres(z)
    return math.degrees(math.atan2(abs(_GOAL_Y_M - y), N_ZONES_X * ZONE_X_M - x))


def direction_to(a: Zone, b: Zone) -> str:
    dx, dy = b[0] - a[0], b[1] - a[1]
    if dx == 0 and dy == 0:
        return "none"
    angle = math.degrees(math.atan2(dy * ZONE_Y_M, dx * ZONE_X_M)) % 360.0
    return DIRECTIONS[int(((angle + 22.5) % 360.0) // 45.0)]


def _clip(z: Zone) -> list[int]:
    return [min(max(int(z[0]), 1), N_ZONES_X), min(max(int(z[1]), 1), N_ZONES_Y)]


def move_towards(obs: Any, z: Zone) -> int:
    direction = direction_to(my_zone(obs), _clip(z))
    return ACTIONS["action_idle"] if direction == "none" else _MOVE_OF[direction]


def dribble_towards(obs: Any, z: Zone) -> int:
    # in the action set a dribble is a sticky modifier: it chooses no direction, the movement carries the ball
    return move_towards(obs, z) if dribbling(obs) else ACTIONS["action_dribble"]


# ------------------------------------------------------------------------------------------ players

def teammates(obs: Any) -> list[int]:
    return [i for i in range(11) if i != obs["active_player"]]


def opponents(obs: Any) -> list[int]:
    return list(range(11, 22))


def _cheb(a: Zone, b: Zone) -> int:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def _nearest(obs: Any, players: list[int], z: Zone | None) -> int:
    z = my_zone(obs) if z is None else z
    return min(players, key=lambda i: (distance(zone_of(obs, i), z), i))


def nearest_opponent(obs: Any, z: Zone | None = None) -> int:
    return _nearest(obs, opponents(obs), z)


def nearest_teammate(obs: Any, z: Zone | None = None) -> int:
    return _nearest(obs, teammates(obs), z)


def distance_to_nearest_opponent(obs: Any) -> float:
    return distance(zone_of(obs, nearest_opponent(obs)), my_zone(obs))


def distance_to_nearest_teammate(obs: Any) -> float:
    return distance(zone_of(obs, nearest_teammate(obs)), my_zone(obs))


def opponents_near(obs: Any, z: Zone | None = None, zones: int = 1) -> int:
    z = my_zone(obs) if z is None else z
    return sum(1 for i in opponents(obs) if _cheb(zone_of(obs, i), z) <= zones)


def teammates_near(obs: Any, z: Zone | None = None, zones: int = 1) -> int:
    z = my_zone(obs) if z is None else z
    return sum(1 for i in teammates(obs) if _cheb(zone_of(obs, i), z) <= zones)


def space_ahead(obs: Any) -> bool:
    x, y = my_zone(obs)
    return not any(1 <= zone_of(obs, i)[0] - x <= 3 and abs(zone_of(obs, i)[1] - y) <= 1 for i in opponents(obs))


def teammate_in_direction(obs: Any, i: int, direction: str) -> int | None:
    """Player i's teammate nearest the line from him in `direction`: within 90 degrees of it, the one whose
    distance, stretched by the angle off the line, is smallest."""
    dx, dy = DIRECTION_STEP.get(direction, (0, 0))
    if dx == dy == 0:
        return None
    team = range(11) if i < 11 else range(11, 22)
    here = _metres(zone_of(obs, i))
    best, best_score = None, math.inf
    for j in team:
        if j == i:
            continue
        there = _metres(zone_of(obs, j))
        vx, vy = there[0] - here[0], there[1] - here[1]
        length = math.hypot(vx, vy) or 1e-6
        cos = (vx * dx + vy * dy) / (length * math.hypot(dx, dy))
        if cos <= 0:
            continue
        score = length * (2.0 - cos)
        if score < best_score:
            best, best_score = j, score
    return best


def on_ball_path(obs: Any) -> bool:
    owner = ball_owner(obs)
    if owner < 0:
        return False
    zone = zone_of(obs, owner)
    dx, dy = DIRECTION_STEP[_player(obs, owner)["direction"]]
    return my_zone(obs) in (zone, _clip([zone[0] + dx, zone[1] + dy]))


# ------------------------------------------------------------------------------------------ the match

def game_mode(obs: Any) -> str:
    return obs["game_mode"]


def minute(obs: Any) -> float:
    return obs["step"] * 90 / 3000


def score_difference(obs: Any) -> int:
    return obs["score"][0] - obs["score"][1]


def scored(obs: Any, nxt: Any) -> bool:
    return nxt["score"][0] > obs["score"][0]


def conceded(obs: Any, nxt: Any) -> bool:
    return nxt["score"][1] > obs["score"][1]


def lost_ball(obs: Any, nxt: Any) -> bool:
    return we_have_ball(obs) and they_have_ball(nxt)


def won_ball(obs: Any, nxt: Any) -> bool:
    return not we_have_ball(obs) and we_have_ball(nxt)


def gained_ground(obs: Any, nxt: Any) -> bool:
    return we_have_ball(obs) and we_have_ball(nxt) and nxt["ball_zone"][0] > obs["ball_zone"][0]


def falls_with(value: float, scale: float) -> float:
    return scale / (scale + max(float(value), 0.0))


_FUNCTIONS = (zone_of, role_of, my_zone, my_role, facing, ball_zone, ball_owner, i_have_ball, we_have_ball,
              teammate_has_ball, they_have_ball, ball_is_loose, sprinting, dribbling, is_move, is_pass, is_shot,
              in_own_half, in_opponent_half, in_own_box, in_opponent_box, near_own_box, near_opponent_box, on_wing,
              in_front_of_goal, distance, distance_to_goal, distance_to_own_goal, angle_to_goal, direction_to,
              move_towards, dribble_towards, teammates, opponents, nearest_opponent, nearest_teammate, distance_to_nearest_opponent,
              distance_to_nearest_teammate, opponents_near, teammates_near, space_ahead, teammate_in_direction,
              on_ball_path, game_mode, minute, score_difference, scored, conceded, lost_ball, won_ball,
              gained_ground, falls_with)


def table() -> dict[str, Any]:
    """The names the pseudocode sees (without `choice` and `avoid`, and the dynamics answers, which a role
    binds)."""
    return {**ACTIONS, "MOVES": list(MOVES), "PASSES": list(PASSES), "OPPONENT_GOAL": list(OPPONENT_GOAL),
            "OWN_GOAL": list(OWN_GOAL), "CENTRE_SPOT": list(CENTRE_SPOT), "US": US, "THEM": THEM, "NOBODY": NOBODY,
            **{f.__name__: f for f in _FUNCTIONS}}
