"""A rule-based AI for GRF, in the spirit of the Kaggle competition's rule agents: small named situation
rules (when it fits -> what it does), tried in order. It plays from GRF's raw observation where one is at
hand, else from the imaginary state (zone centres stand in for coordinates).

Its thresholds come from measured matches against the paper's levels (benchmarks/football_eval.py, which then
played seeds 0 on): passing under pressure only in our own half, and shooting only from inside x 0.8, each
raised the goals per match the most (from about 1 to about 3). They were not retuned since; the evaluation
table plays seeds those matches never used (`--seed 7`: 70,049 on). No simulated LLM role imports this module:
it is a baseline, and the low-level controller of the override (appendix B.3)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.football.state import ACTION_NAMES, DIRECTION_STEP, N_ACTIONS, zone_centre
from uri_core.domain import Opponent

A = {name: i for i, name in enumerate(ACTION_NAMES)}
# movement action for each 45-degree sector, counter-clockwise from east, GRF's y pointing down
_SECTOR_ACTION = (A["right"], A["top_right"], A["top"], A["top_left"], A["left"], A["bottom_left"],
                  A["bottom"], A["bottom_right"])
_MODE_NAMES = ("Normal", "KickOff", "GoalKick", "FreeKick", "Corner", "ThrowIn", "Penalty")


@dataclass
class View:
    """What the rules look at, in GRF coordinates (x towards the right goal, y downwards)."""

    me: tuple[float, float]
    role: str
    ball: tuple[float, float]
    ball_team: int                 # 0 nobody, 1 us (left), 2 them (right)
    i_own_ball: bool
    teammates: list[tuple[float, float]]
    opponents: list[tuple[float, float]]
    mode: str
    sprinting: bool
    dribbling: bool
    ball_dir: tuple[float, float] = (0.0, 0.0)   # the ball's motion per step

    @classmethod
    def from_raw(cls, obs: dict[str, Any]) -> View:
        active = int(obs["active"])
        me = (float(obs["left_team"][active][0]), float(obs["left_team"][active][1]))
        team = int(obs["ball_owned_team"])
        sticky = obs["sticky_actions"]
        return cls(me=me, role="Goalkeeper" if int(obs["left_team_roles"][active]) == 0 else "Outfield",
                   ball=(float(obs["ball"][0]), float(obs["ball"][1])), ball_team=0 if team < 0 else team + 1,
                   i_own_ball=team == 0 and int(obs["ball_owned_player"]) == active,
                   teammates=[(float(p[0]), float(p[1])) for i, p in enumerate(obs["left_team"]) if i != active],
                   opponents=[(float(p[0]), float(p[1])) for p in obs["right_team"]],
                   mode=_MODE_NAMES[int(obs["game_mode"])], sprinting=bool(sticky[8]), dribbling=bool(sticky[9]),
                   ball_dir=(float(obs["ball_direction"][0]), float(obs["ball_direction"][1])))

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> View:
        active = state["active_player"]
        pos = {i: zone_centre(state[f"player_{i}"]["zone"]) for i in range(22)}
        return cls(me=pos[active], role=state["active_player_role"], ball=zone_centre(state["ball_zone"]),
                   ball_team=state["ball_ownership"], i_own_ball=state["ball_ownership_player"] == active,
                   teammates=[pos[i] for i in range(11) if i != active], opponents=[pos[i] for i in range(11, 22)],
                   mode=state["game_mode"], sprinting="Sprint" in state["sticky_actions"],
                   dribbling="Dribble" in state["sticky_actions"],
                   ball_dir=_zone_motion(state["ball_direction"]))


_BALL_SPEED = 0.02  # a moving ball's typical distance per step, where only its direction is known


def _zone_motion(direction: str) -> tuple[float, float]:
    dx, dy = DIRECTION_STEP[direction]
    return dx * _BALL_SPEED, -dy * _BALL_SPEED


def move_towards(src: tuple[float, float], dst: tuple[float, float]) -> int:
    dx, dy = dst[0] - src[0], dst[1] - src[1]
    if math.hypot(dx, dy) < 1e-6:
        return A["idle"]
    angle = math.degrees(math.atan2(-dy, dx)) % 360.0
    return _SECTOR_ACTION[int(((angle + 22.5) % 360.0) // 45.0)]


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


_CLOSE = 0.04  # an opponent this near (less than a zone) is on the ball carrier


def _pressed(v: View, radius: float = 0.07) -> bool:
    """An opponent close by and goal-side of the player."""
    return any(_dist(v.me, o) < radius and o[0] > v.me[0] - 0.01 for o in v.opponents)


def _space_ahead(v: View) -> bool:
    return not any(0 < o[0] - v.me[0] < 0.2 and abs(o[1] - v.me[1]) < 0.1 for o in v.opponents)


def _ball_target(v: View) -> tuple[float, float]:
    """Where to meet the ball: ahead along its motion, by as many steps as it takes to get there, and
    goal-side of it when we are not."""
    steps = min(_dist(v.me, v.ball) / 0.015, 12.0)
    x, y = v.ball[0] + v.ball_dir[0] * steps, v.ball[1] + v.ball_dir[1] * steps
    if v.ball_team == 2 and v.me[0] > x:
        x -= 0.03
    return max(min(x, 1.0), -1.0), max(min(y, 0.42), -0.42)


def _carry_target(v: View) -> tuple[float, float]:
    """Towards goal, veering away from the nearest opponent in the way."""
    ahead = [o for o in v.opponents if 0 < o[0] - v.me[0] < 0.15 and abs(o[1] - v.me[1]) < 0.06]
    if not ahead:
        return (1.0, 0.0) if v.me[0] > 0.6 else (1.0, v.me[1] * 0.7)
    o = min(ahead, key=lambda p: _dist(v.me, p))
    side = -1.0 if o[1] > v.me[1] else 1.0
    if abs(v.me[1] + side * 0.1) > 0.38:
        side = -side
    return (v.me[0] + 0.1, v.me[1] + side * 0.1)


@dataclass(frozen=True)
class Rule:
    name: str
    when: Callable[[View], bool]
    then: Callable[[View], int]
    doc: str


_GOAL = (1.0, 0.0)


def _run(v: View, target: tuple[float, float], sprint: bool) -> int:
    if sprint and not v.sprinting:
        return A["sprint"]
    if not sprint and v.sprinting:
        return A["release_sprint"]
    return move_towards(v.me, target)


RULES: tuple[Rule, ...] = (
    # set pieces: only the taker's actions matter, the others keep their shape
    Rule("penalty_kick", lambda v: v.mode == "Penalty" and v.ball_team != 2, lambda v: A["shot"],
         "a penalty for us: shoot"),
    Rule("corner_cross", lambda v: v.mode == "Corner" and v.ball_team != 2, lambda v: A["high_pass"],
         "a corner for us: cross high into the box"),
    Rule("free_kick_shot", lambda v: v.mode == "FreeKick" and v.ball_team != 2 and v.me[0] > 0.6,
         lambda v: A["shot"], "a free kick within shooting range: shoot"),
    Rule("free_kick_pass", lambda v: v.mode == "FreeKick" and v.ball_team != 2, lambda v: A["long_pass"],
         "a free kick far from goal: play it long"),
    Rule("restart_short", lambda v: v.mode in ("KickOff", "GoalKick", "ThrowIn") and v.ball_team != 2,
         lambda v: A["short_pass"], "kick-off, goal kick or throw-in for us: keep it short and safe"),
    # goalkeeper
    Rule("keeper_clearance", lambda v: v.i_own_ball and v.role == "Goalkeeper", lambda v: A["long_pass"],
         "the goalkeeper has the ball: clear it long"),
    # attack
    # from the edge of the box (x 0.7-0.8) the keeper saved almost every shot in measured matches; from
    # inside x 0.8 about a third went in, so the carrier runs on to there first
    Rule("shoot_in_box", lambda v: v.i_own_ball and v.me[0] > 0.8 and abs(v.me[1]) < 0.2,
         lambda v: A["shot"], "inside the opponent's penalty area, ten metres out, with the ball: shoot"),
    Rule("clear_from_own_box", lambda v: v.i_own_ball and v.me[0] < -0.7 and _pressed(v),
         lambda v: A["long_pass"], "pressed in our own box: clear long"),
    Rule("pass_under_pressure", lambda v: v.i_own_ball and _pressed(v, _CLOSE) and v.me[0] < 0.0,
         lambda v: A["short_pass"],
         "in our own half an opponent closes in: pass to the nearest teammate in our direction"),
    Rule("cut_inside", lambda v: v.i_own_ball and v.me[0] > 0.55 and abs(v.me[1]) > 0.2,
         lambda v: _run(v, (0.9, 0.0), sprint=False), "wide near the box: cut inside towards goal"),
    Rule("dribble_forward", lambda v: v.i_own_ball,
         lambda v: _run(v, _carry_target(v), sprint=_space_ahead(v)),
         "the ball and nothing better: run at goal around the man in the way, sprinting when there is space"),
    # defence
    Rule("chase_ball", lambda v: v.ball_team != 1,
         lambda v: _run(v, _ball_target(v), sprint=_dist(v.me, v.ball) > 0.03),
         "they have the ball or it is loose: run to where it will be, goal-side of it"),
    Rule("support_run", lambda v: True, lambda v: _run(v, (min(v.ball[0] + 0.15, 0.85), v.me[1]), sprint=False),
         "a teammate has the ball: move up in support"),
)


def decide(v: View) -> tuple[int, str]:
    for rule in RULES:
        if rule.when(v):
            return rule.then(v), rule.name
    return A["idle"], "idle"  # pragma: no cover - the last rule always fits


class RuleBasedAI(Opponent):
    """The project's rule-based player: the first named rule whose situation fits decides the action."""

    name = "rule-based"

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return decide(View.from_state(state))[0]

    def act_raw(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        return decide(View.from_raw(obs))[0]


class ZoneRuleBasedAI(Opponent):
    """The same rules deciding from the imaginary state alone (zone centres stand in for coordinates), as a
    learned policy must: the reference for what a player that sees only the compact state can reach."""

    name = "rule-based-zones"

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return decide(View.from_state(state))[0]


class RandomPlayer(Opponent):
    name = "random"

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return int(rng.integers(N_ACTIONS))


def overrides(state: dict[str, Any], last_touch: int = 0) -> bool:
    """Appendix B.3's low-level control: the rule-based AI replaces the learned action exactly when the game
    is at a set piece (game mode not Normal), or when the ball is not in our possession and lies within one
    zone of the active player (the in-zone duel that zone-level decisions cannot resolve).

    The ball is in our possession while the left team owns it, and while it is loose after a left player
    had it last (`last_touch`: the side that owned it last, 1 us, 2 them, 0 nobody yet; see `touched_last`):
    GRF marks the ball owned by nobody between a carrier's touches and while a pass travels, and those
    steps are the player's own play, not a duel."""
    if state["game_mode"] != "Normal":
        return True
    me = state[f"player_{state['active_player']}"]["zone"]
    ball = state["ball_zone"]
    return not in_our_possession(state, last_touch) and max(abs(me[0] - ball[0]), abs(me[1] - ball[1])) <= 1


def in_our_possession(state: dict[str, Any], last_touch: int) -> bool:
    """A left player owns the ball, or it is loose and a left player had it last."""
    return state["ball_ownership"] == 1 or (state["ball_ownership"] == 0 and last_touch == 1)


def touched_last(last_touch: int, state: dict[str, Any]) -> int:
    """The side that owned the ball last once `state` is seen (1 us, 2 them, 0 nobody yet)."""
    return state["ball_ownership"] or last_touch
