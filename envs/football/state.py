"""The imaginary state of appendix B.1: GRF's raw observation -> a compact zone-level dict, its text and vector.

Zones follow appendix F.4: x 1..20 from the left goal to the right goal, y 1..12 from the bottom touchline
to the top one, so the centre spot is zone (10, 6). GRF's own y axis points down the screen (towards the
bottom touchline), hence the flip.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from uri_core.domain import InvalidState

N_ZONES_X, N_ZONES_Y = 20, 12
N_PLAYERS = 22                     # 0..10 the left team, 11..21 the right team
MATCH_STEPS = 3000                 # a full GRF match; 90 minutes, so one step is 1.8 s
N_ACTIONS = 19

ACTION_NAMES = (
    "idle", "left", "top_left", "top", "top_right", "right", "bottom_right", "bottom", "bottom_left",
    "long_pass", "high_pass", "short_pass", "shot", "sprint", "release_direction", "release_sprint",
    "sliding", "dribble", "release_dribble",
)
STICKY_NAMES = ("Left", "TopLeft", "Top", "TopRight", "Right", "BottomRight", "Bottom", "BottomLeft",
                "Sprint", "Dribble")
DIRECTIONS = ("east", "northeast", "north", "northwest", "west", "southwest", "south", "southeast")
DIRECTION_VALUES = (*DIRECTIONS, "none")
# zone step (dx, dy) of each direction, y growing towards the top touchline
DIRECTION_STEP = {"east": (1, 0), "northeast": (1, 1), "north": (0, 1), "northwest": (-1, 1),
                  "west": (-1, 0), "southwest": (-1, -1), "south": (0, -1), "southeast": (1, -1),
                  "none": (0, 0)}
# the movement actions 1..8 and the direction each sets
ACTION_DIRECTION = {1: "west", 2: "northwest", 3: "north", 4: "northeast", 5: "east", 6: "southeast",
                    7: "south", 8: "southwest"}
STICKY_OF_DIRECTION = {"west": "Left", "northwest": "TopLeft", "north": "Top", "northeast": "TopRight",
                       "east": "Right", "southeast": "BottomRight", "south": "Bottom", "southwest": "BottomLeft"}
GAME_MODES = ("Normal", "KickOff", "GoalKick", "FreeKick", "Corner", "ThrowIn", "Penalty")
ROLE_OF_GRF = {0: "Goalkeeper", 1: "Defender", 2: "Defender", 3: "Defender", 4: "Midfielder",
               5: "Midfielder", 6: "Midfielder", 7: "Midfielder", 8: "Forward", 9: "Forward"}
ROLES = ("Goalkeeper", "Defender", "Midfielder", "Forward")
OWNERSHIP = (0, 1, 2)              # 0 nobody (or a pass in flight), 1 the left team, 2 the right team
_MOVING = 1e-3                     # a direction vector shorter than this counts as standing still


def zone_of(x: float, y: float) -> tuple[int, int]:
    """GRF pitch coordinates (x in [-1, 1], y in [-0.42, 0.42], y downwards) -> zone (1..20, 1..12)."""
    zx = math.ceil((x + 1.0) * N_ZONES_X / 2.0)
    zy = math.ceil((0.42 - y) * N_ZONES_Y / 0.84)
    return min(max(zx, 1), N_ZONES_X), min(max(zy, 1), N_ZONES_Y)


def zone_centre(zone: tuple[int, int] | list[int]) -> tuple[float, float]:
    """The GRF coordinates of a zone's centre (the inverse of zone_of)."""
    return (zone[0] - 0.5) * 2.0 / N_ZONES_X - 1.0, 0.42 - (zone[1] - 0.5) * 0.84 / N_ZONES_Y


def direction_of(dx: float, dy: float) -> str:
    """A GRF movement vector (y downwards) -> one of eight compass directions, or 'none' when still."""
    if math.hypot(dx, dy) < _MOVING:
        return "none"
    angle = math.degrees(math.atan2(-dy, dx)) % 360.0
    return DIRECTIONS[int(((angle + 22.5) % 360.0) // 45.0)]


def game_time(step: int) -> str:
    seconds = round(step * 90 * 60 / MATCH_STEPS)
    return f"{seconds // 60} minutes {seconds % 60} seconds"


def in_penalty_area(zone: tuple[int, int] | list[int], team: str) -> bool:
    """Appendix F.4: the left team's area is zones (1..2, 4..8), the right team's (18..20, 4..8)."""
    x, y = zone
    xs = (1, 2) if team == "Left" else (18, 20)
    return xs[0] <= x <= xs[1] and 4 <= y <= 8


def from_raw(obs: dict[str, Any]) -> dict[str, Any]:
    """One GRF raw observation (the left team's view) -> the imaginary state."""
    players: dict[str, dict[str, Any]] = {}
    for side, offset in (("left", 0), ("right", 11)):
        pos, dirs, roles = obs[f"{side}_team"], obs[f"{side}_team_direction"], obs[f"{side}_team_roles"]
        if len(pos) != 11:
            raise ValueError(f"expected 11 players in {side}_team, got {len(pos)}")
        for i in range(11):
            players[f"player_{offset + i}"] = {
                "team": side.capitalize(),
                "role": ROLE_OF_GRF[int(roles[i])],
                "zone": list(zone_of(float(pos[i][0]), float(pos[i][1]))),
                "direction": direction_of(float(dirs[i][0]), float(dirs[i][1])),
            }
    owned_team = int(obs["ball_owned_team"])
    ownership = 0 if owned_team < 0 else owned_team + 1
    owner = -1 if ownership == 0 else int(obs["ball_owned_player"]) + (11 if ownership == 2 else 0)
    active = int(obs["active"])
    # GRF reports steps_left = 3001 right after a reset (its engine step is -1 until the first action)
    step = max(0, MATCH_STEPS - int(obs["steps_left"]))
    sticky = [name for name, on in zip(STICKY_NAMES, obs["sticky_actions"], strict=True) if on]
    ball = obs["ball"]
    ball_dir = obs["ball_direction"]
    return {
        "step": step,
        "time": game_time(step),
        "score": [int(obs["score"][0]), int(obs["score"][1])],
        "game_mode": GAME_MODES[int(obs["game_mode"])],
        "sticky_actions": sticky,
        "active_player": active,
        "active_player_role": players[f"player_{active}"]["role"],
        "ball_ownership": ownership,
        "ball_ownership_player": owner,
        # the owner's zone: at a zone border GRF's ball can sit a few centimetres ahead of its owner
        "ball_zone": (list(players[f"player_{owner}"]["zone"]) if owner >= 0
                      else list(zone_of(float(ball[0]), float(ball[1])))),
        "ball_direction": direction_of(float(ball_dir[0]), float(ball_dir[1])),
        **players,
    }


def to_text(state: dict[str, Any]) -> str:
    """The state as the prompts show it (appendix F.4's observation description)."""
    owner = {0: "no team (the ball is loose or a pass is in flight)", 1: "the Left team", 2: "the Right team"}
    active = state["active_player"]
    lines = [
        f"Time: {state['time']} (step {state['step']} of {MATCH_STEPS}); score Left {state['score'][0]} - "
        f"{state['score'][1]} Right; game mode: {state['game_mode']}.",
        f"Ball: zone ({state['ball_zone'][0]}, {state['ball_zone'][1]}), moving {state['ball_direction']}, "
        f"owned by {owner[state['ball_ownership']]}"
        + (f", player {state['ball_ownership_player']}." if state["ball_ownership_player"] >= 0 else "."),
        f"You control Left player {active} ({state['active_player_role']}) at zone "
        f"({state[f'player_{active}']['zone'][0]}, {state[f'player_{active}']['zone'][1]}); sticky actions: "
        f"{', '.join(state['sticky_actions']) or 'none'}.",
    ]
    for team in ("Left", "Right"):
        lines.append(f"{team} team:")
        for i in range(N_PLAYERS):
            p = state[f"player_{i}"]
            if p["team"] == team:
                lines.append(f"- {p['role']} Player {i} is at Zone({p['zone'][0]},{p['zone'][1]}), "
                             f"facing {p['direction']}")
    return "\n".join(lines)


def _one_hot(index: int, size: int) -> list[float]:
    out = [0.0] * size
    if 0 <= index < size:
        out[index] = 1.0
    return out


STATE_DIM = N_PLAYERS * (2 + len(DIRECTION_VALUES)) + 2 + len(DIRECTION_VALUES) + 3 + (N_PLAYERS + 1) \
    + 11 + len(GAME_MODES) + 3 + 1 + len(STICKY_NAMES)


def to_vector(state: dict[str, Any]) -> np.ndarray:
    """The float32 policy-network input; length STATE_DIM."""
    v: list[float] = []
    for i in range(N_PLAYERS):
        p = state[f"player_{i}"]
        v += [p["zone"][0] / N_ZONES_X, p["zone"][1] / N_ZONES_Y]
        v += _one_hot(DIRECTION_VALUES.index(p["direction"]), len(DIRECTION_VALUES))
    v += [state["ball_zone"][0] / N_ZONES_X, state["ball_zone"][1] / N_ZONES_Y]
    v += _one_hot(DIRECTION_VALUES.index(state["ball_direction"]), len(DIRECTION_VALUES))
    v += _one_hot(state["ball_ownership"], 3)
    v += _one_hot(state["ball_ownership_player"] + 1, N_PLAYERS + 1)
    v += _one_hot(state["active_player"], 11)
    v += _one_hot(GAME_MODES.index(state["game_mode"]), len(GAME_MODES))
    left, right = state["score"]
    v += [min(left, 5) / 5, min(right, 5) / 5, float(np.clip((left - right) / 3, -1, 1))]
    v += [state["step"] / MATCH_STEPS]
    v += [1.0 if name in state["sticky_actions"] else 0.0 for name in STICKY_NAMES]
    return np.asarray(v, dtype=np.float32)


# ------------------------------------------------------------------ validation of a proposed state

def _zone(value: Any, where: str) -> list[int]:
    if (not isinstance(value, list | tuple) or len(value) != 2
            or not all(isinstance(c, int) and not isinstance(c, bool) for c in value)):
        raise InvalidState(f"{where} must be a list of two integers [x, y], got {value!r}")
    x, y = value
    if not (1 <= x <= N_ZONES_X and 1 <= y <= N_ZONES_Y):
        raise InvalidState(f"{where} {list(value)} is off the pitch (x must be 1..20, y 1..12)")
    return [x, y]


def _choice(value: Any, allowed: tuple, where: str) -> Any:
    if value not in allowed:
        raise InvalidState(f"{where} must be one of {list(allowed)}, got {value!r}")
    return value


def _int(value: Any, where: str, lo: int, hi: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise InvalidState(f"{where} must be an integer in {lo}..{hi}, got {value!r}")
    return value


def canonical(state: Any) -> dict[str, Any]:
    """The state with every field checked and normalised; InvalidState names the first wrong field."""
    if not isinstance(state, dict):
        raise InvalidState(f"a state must be a JSON object, got {type(state).__name__}")
    required = ["step", "score", "game_mode", "sticky_actions", "active_player", "ball_ownership",
                "ball_ownership_player", "ball_zone", "ball_direction"] + [f"player_{i}" for i in range(N_PLAYERS)]
    missing = [k for k in required if k not in state]
    if missing:
        raise InvalidState(f"the state lacks the keys {missing}")
    step = _int(state["step"], "step", 0, MATCH_STEPS)
    score = state["score"]
    if (not isinstance(score, list | tuple) or len(score) != 2
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in score)):
        raise InvalidState(f"score must be two non-negative integers [left, right], got {score!r}")
    sticky = state["sticky_actions"]
    if not isinstance(sticky, list) or any(s not in STICKY_NAMES for s in sticky):
        raise InvalidState(f"sticky_actions must be a list drawn from {list(STICKY_NAMES)}, got {sticky!r}")
    players = {}
    for i in range(N_PLAYERS):
        key = f"player_{i}"
        p = state[key]
        if not isinstance(p, dict):
            raise InvalidState(f"{key} must be an object with team, role, zone and direction")
        team = "Left" if i < 11 else "Right"
        if p.get("team") != team:
            raise InvalidState(f"{key}.team must be {team!r} (players 0-10 are Left, 11-21 Right), got {p.get('team')!r}")
        players[key] = {"team": team, "role": _choice(p.get("role"), ROLES, f"{key}.role"),
                        "zone": _zone(p.get("zone"), f"{key}.zone"),
                        "direction": _choice(p.get("direction"), DIRECTION_VALUES, f"{key}.direction")}
    active = _int(state["active_player"], "active_player", 0, 10)
    ownership = _choice(state["ball_ownership"], OWNERSHIP, "ball_ownership")
    owner = _int(state["ball_ownership_player"], "ball_ownership_player", -1, N_PLAYERS - 1)
    ball_zone = _zone(state["ball_zone"], "ball_zone")
    if ownership == 0 and owner != -1:
        raise InvalidState(f"ball_ownership is 0 (nobody) but ball_ownership_player is {owner}; it must be -1")
    if ownership == 1 and not 0 <= owner <= 10:
        raise InvalidState(f"ball_ownership is 1 (Left) but ball_ownership_player {owner} is not a Left player (0-10)")
    if ownership == 2 and not 11 <= owner <= 21:
        raise InvalidState(f"ball_ownership is 2 (Right) but ball_ownership_player {owner} is not a Right player (11-21)")
    if owner >= 0 and players[f"player_{owner}"]["zone"] != ball_zone:
        raise InvalidState(f"player {owner} owns the ball, so ball_zone {ball_zone} must equal his zone "
                           f"{players[f'player_{owner}']['zone']}")
    return {
        "step": step, "time": game_time(step), "score": [int(score[0]), int(score[1])],
        "game_mode": _choice(state["game_mode"], GAME_MODES, "game_mode"),
        "sticky_actions": [s for s in STICKY_NAMES if s in sticky],
        "active_player": active, "active_player_role": players[f"player_{active}"]["role"],
        "ball_ownership": ownership, "ball_ownership_player": owner, "ball_zone": ball_zone,
        "ball_direction": _choice(state["ball_direction"], DIRECTION_VALUES, "ball_direction"),
        **players,
    }


def check_transition(state: dict[str, Any], action: int, proposed: Any) -> dict[str, Any]:
    """Validate an LLM's next state against `state` and `action`; return it canonical or raise InvalidState."""
    nxt = canonical(proposed)
    if nxt["step"] != state["step"] + 1:
        raise InvalidState(f"step must advance by one, from {state['step']} to {state['step'] + 1}, got {nxt['step']}")
    for side, (before, after) in zip(("left", "right"), zip(state["score"], nxt["score"], strict=True), strict=True):
        if not before <= after <= before + 1:
            raise InvalidState(f"the {side} score can only stay at {before} or rise to {before + 1} in one step, "
                               f"got {after}")
    if sum(nxt["score"]) > sum(state["score"]) + 1:
        raise InvalidState("only one goal can be scored in one step")
    for i in range(N_PLAYERS):
        a, b = state[f"player_{i}"], nxt[f"player_{i}"]
        if a["role"] != b["role"]:
            raise InvalidState(f"player_{i}.role is fixed at {a['role']!r}, got {b['role']!r}")
        if nxt["score"] == state["score"] and max(abs(a["zone"][0] - b["zone"][0]),
                                                   abs(a["zone"][1] - b["zone"][1])) > 1:
            raise InvalidState(f"player_{i} moved from zone {a['zone']} to {b['zone']}: a player moves at most "
                               f"one zone a step")
    active = state[f"player_{state['active_player']}"]
    if action in ACTION_DIRECTION and nxt["score"] == state["score"]:
        dx, dy = DIRECTION_STEP[ACTION_DIRECTION[action]]
        want = [min(max(active["zone"][0] + dx, 1), N_ZONES_X), min(max(active["zone"][1] + dy, 1), N_ZONES_Y)]
        got = nxt[f"player_{state['active_player']}"]["zone"]
        if nxt["active_player"] == state["active_player"] and got not in (want, active["zone"]):
            raise InvalidState(f"action {ACTION_NAMES[action]} moves the active player {state['active_player']} "
                               f"from {active['zone']} towards {want}, but the next state has him at {got}")
    return nxt


_TEXT_HEAD = re.compile(
    r"^Time: .*? \(step (?P<step>\d+) of \d+\); score Left (?P<left>\d+) - (?P<right>\d+) Right; "
    r"game mode: (?P<mode>\w+)\.\n"
    r"Ball: zone \((?P<bx>\d+), (?P<by>\d+)\), moving (?P<bdir>\w+), owned by (?P<owned>no team|the Left team|"
    r"the Right team)[^\n]*?(?:, player (?P<owner>\d+))?\.\n"
    r"You control Left player (?P<active>\d+) \(\w+\) at zone \(\d+, \d+\); sticky actions: (?P<sticky>[^\n]*)\.$",
    re.MULTILINE)
_TEXT_PLAYER = re.compile(r"^- (?P<role>\w+) Player (?P<i>\d+) is at Zone\((?P<x>\d+),(?P<y>\d+)\), "
                          r"facing (?P<dir>\w+)$", re.MULTILINE)


def from_text(text: str) -> dict[str, Any]:
    """The state that to_text wrote, checked (canonical); InvalidState says which line does not read."""
    head = _TEXT_HEAD.search(text)
    if head is None:
        raise InvalidState("the observation text lacks its three opening lines (time and score, ball, the player "
                           "you control) in the form the game writes them")
    players = {f"player_{int(m['i'])}": {"team": "Left" if int(m["i"]) < 11 else "Right", "role": m["role"],
                                         "zone": [int(m["x"]), int(m["y"])], "direction": m["dir"]}
               for m in _TEXT_PLAYER.finditer(text)}
    sticky = [] if head["sticky"] == "none" else [s.strip() for s in head["sticky"].split(",")]
    ownership = {"no team": 0, "the Left team": 1, "the Right team": 2}[head["owned"]]
    return canonical({
        "step": int(head["step"]), "score": [int(head["left"]), int(head["right"])], "game_mode": head["mode"],
        "sticky_actions": sticky, "active_player": int(head["active"]), "ball_ownership": ownership,
        "ball_ownership_player": int(head["owner"]) if head["owner"] is not None else -1,
        "ball_zone": [int(head["bx"]), int(head["by"])], "ball_direction": head["bdir"], **players})
