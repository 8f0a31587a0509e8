"""The rules a football book can teach, as the simulated extractor recognises them: for each kind, a rule
name, the phrases that teach it (every word of one phrase group must occur in the paragraph), its pseudocode
and where it applies. Policy rule names are those of envs.football.rules, so knowledge flows
book -> pseudocode -> the simulated policy's play."""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Teaching:
    name: str
    phrases: tuple[tuple[str, ...], ...]
    code: str
    scope: str
    fields: tuple[str, ...]


def _t(name: str, phrases: list[tuple[str, ...]], code: str, scope: str, fields: tuple[str, ...]) -> Teaching:
    return Teaching(name, tuple(phrases), code, scope, fields)


CATALOG: dict[str, tuple[Teaching, ...]] = {
    "policy": (
        _t("penalty_kick", [("penalty kick",), ("penalty spot",)],
           "if obs.game_mode == 'Penalty' and obs.ball_ownership != 2:\n    return action_shot",
           "a penalty kick for the Left team", ("game_mode", "ball_ownership")),
        _t("corner_cross", [("corner", "cross")],
           "if obs.game_mode == 'Corner' and obs.ball_ownership != 2:\n    return action_high_pass",
           "a corner kick for the Left team", ("game_mode", "ball_ownership")),
        _t("free_kick_shot", [("free kick", "shooting range"), ("free kick", "shot directly")],
           "if obs.game_mode == 'FreeKick' and obs.active_zone.x >= 17:\n    return action_shot",
           "a free kick for the Left team near the opponent's box", ("game_mode", "active_player_zone")),
        _t("free_kick_pass", [("free kick", "far from goal")],
           "if obs.game_mode == 'FreeKick':\n    return action_long_pass",
           "a free kick for the Left team far from goal", ("game_mode", "active_player_zone")),
        _t("restart_short", [("throw-in", "short"), ("goal kick", "short"), ("kick-off", "short")],
           "if obs.game_mode in ('KickOff', 'GoalKick', 'ThrowIn') and obs.ball_ownership != 2:\n"
           "    return action_short_pass",
           "a kick-off, goal kick or throw-in for the Left team", ("game_mode",)),
        _t("keeper_clearance", [("goalkeeper", "clear", "long"), ("goalkeeper", "distribute")],
           "if obs.active_player_role == 'Goalkeeper' and obs.active_owns_ball:\n    return action_long_pass",
           "the Left goalkeeper has the ball", ("active_player_role", "ball_ownership_player")),
        _t("shoot_in_box", [("shoot", "penalty area"), ("shoot", "box", "between the posts"),
                            ("in front of the goal", "shoot")],
           "if obs.active_owns_ball and obs.active_zone.x >= 19 and 4 <= obs.active_zone.y <= 9:\n"
           "    return action_shot",
           "the active Left player has the ball in the opponent's penalty area", ("ball_zone", "active_player_zone")),
        _t("clear_from_own_box", [("clear", "own box"), ("lost ball", "own box")],
           "if obs.active_owns_ball and obs.active_zone.x <= 3 and opponent_within_one_zone(obs):\n"
           "    return action_long_pass",
           "the active Left player has the ball under pressure near his own goal", ("active_player_zone",)),
        _t("pass_under_pressure", [("opponent closes in", "pass"), ("pressure", "short pass")],
           "if obs.active_owns_ball and obs.active_zone.x <= 10 and opponent_in_zone(obs, obs.active_zone):\n"
           "    return action_short_pass",
           "the active Left player has the ball in his own half and an opponent is on him",
           ("active_player_zone", "nearest_opponent_zone")),
        _t("cut_inside", [("cut inside",)],
           "if obs.active_owns_ball and obs.active_zone.x >= 17 and not 4 <= obs.active_zone.y <= 9:\n"
           "    return move_towards(obs.active_zone, (19, 6))",
           "the active Left player has the ball on a wing near the opponent's box", ("active_player_zone",)),
        _t("dribble_forward", [("run at goal",), ("carry the ball forward",), ("dribble", "space")],
           "if obs.active_owns_ball:\n    return action_sprint if space_ahead(obs) else action_right",
           "the active Left player has the ball with space ahead", ("active_player_zone", "ball_zone")),
        _t("chase_ball", [("go to the ball",), ("press", "win the ball back"), ("closing down",)],
           "if obs.ball_ownership != 1:\n    return move_towards(obs.active_zone, obs.ball_zone)",
           "the Right team has the ball or it is loose", ("ball_ownership", "ball_zone", "active_player_zone")),
        _t("support_run", [("support", "run into space"), ("move up in support",)],
           "if obs.ball_ownership == 1:\n    return move_towards(obs.active_zone, (obs.ball_zone.x + 2, obs.active_zone.y))",
           "a Left teammate has the ball", ("ball_ownership", "ball_zone")),
    ),
    "dynamics": (
        _t("move_one_zone", [("one zone at a time",), ("moves", "zone", "direction")],
           "next.player.zone = step(player.zone, player.direction)  # one zone a step",
           "any player moving in a direction", ("player zones", "directions")),
        _t("owner_carries_ball", [("owns the ball", "carries"), ("where he moves, the ball moves",)],
           "if obs.ball_ownership_player >= 0:\n    next.ball_zone = next.players[obs.ball_ownership_player].zone",
           "a player owns the ball", ("ball_ownership_player", "ball_zone")),
        _t("pass_to_nearest_teammate", [("pass travels", "nearest"), ("goes to the teammate nearest",)],
           "if action in (long_pass, high_pass, short_pass):\n    receiver = teammate_nearest_direction(obs)\n"
           "    next.ball_zone = receiver.zone",
           "the active Left player passes", ("active_player_zone", "direction", "teammate zones")),
        _t("interception", [("intercept",)],
           "if opponents_near(receiver) and random() < 0.2 * len(opponents_near(receiver)):\n"
           "    next.ball_ownership = 2",
           "a pass goes towards opponents", ("receiver zone", "opponent zones")),
        _t("shot_probability", [("chance of scoring", "distance"), ("shot", "angle")],
           "if action == shot:\n    p_goal = falls_with(distance_to_goal, angle)\n    next.score[0] += random() < p_goal",
           "the active Left player shoots", ("active_player_zone",)),
        _t("kickoff_after_goal", [("goal is scored", "kick-off")],
           "if goal:\n    next.game_mode = 'KickOff'; next.ball_zone = (10, 6)",
           "a goal was just scored", ("score", "game_mode")),
    ),
    "reward": (
        _t("reward_goal", [("scoring a goal", "best"), ("goal", "whole game rewards")],
           "if next.score[0] > obs.score[0]:\n    return 2", "the Left team scores", ("score",)),
        _t("punish_concede", [("conceding a goal", "worst"), ("worst behaviour", "goal against")],
           "if next.score[1] > obs.score[1]:\n    return -2", "the Right team scores", ("score",)),
        _t("punish_lost_ball", [("losing the ball", "costly"), ("gives the ball away",)],
           "if obs.ball_ownership == 1 and next.ball_ownership == 2:\n    return -1",
           "the Left team loses the ball", ("ball_ownership",)),
        _t("reward_shot_in_box", [("shot on target", "encouraging")],
           "if action == shot and in_penalty_area(obs.active_zone, 'Right'):\n    return 1",
           "the active Left player shoots from the box", ("active_player_zone",)),
        _t("reward_progress", [("zone gained", "encouraging"), ("advancing the ball", "progress")],
           "if obs.ball_ownership == 1 == next.ball_ownership and next.ball_zone.x > obs.ball_zone.x:\n    return 1",
           "the Left team advances with the ball", ("ball_zone", "ball_ownership")),
        _t("reward_win_ball", [("win the ball back",), ("intercepting a pass", "win the ball")],
           "if obs.ball_ownership != 1 and next.ball_ownership == 1:\n    return 1",
           "the Left team wins the ball", ("ball_ownership",)),
    ),
}
BY_NAME: dict[str, Teaching] = {t.name: t for kind in CATALOG.values() for t in kind}
_RULE_LINE = re.compile(r"#\s*rule:\s*([a-z_]+)")


def taught(kind: str, text: str) -> list[Teaching]:
    low = " ".join(text.lower().split())
    return [t for t in CATALOG[kind] if any(all(w in low for w in group) for group in t.phrases)]


def rule_names(code: str) -> list[str]:
    """The known rule names a piece of pseudocode names (`# rule: name` lines), first mention first."""
    seen: list[str] = []
    for name in _RULE_LINE.findall(code):
        if name in BY_NAME and name not in seen:
            seen.append(name)
    return seen


def snippet_code(t: Teaching) -> str:
    return f"# rule: {t.name}\n{t.code}"
