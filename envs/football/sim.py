"""The simulated LLM for football: a reader and an interpreter, and nothing more.

Every role answers from its prompt's sections only. Extraction reads the book text with the reader
(envs/football/reading.py); every other role runs the pseudocode it is handed over the perception
primitives (envs/football/primitives.py). Policy rules are `rule(obs)`, dynamics and reward rules
`rule(obs, action, nxt)`. Every random choice draws from the request's `rng`.

What the simulator knows of football is the primitives and the mechanics that sim_info states: a step is
1.8 s of the match clock; a player with a direction changes zone, one zone in it, on GRF's share of the steps
(sim_info's `pace`, measured by benchmarks/grf_pace.py) and a movement action sets the active player's; the
owner carries the ball, changing zone at the carrier's pace; a loose ball rolls one zone in its direction at
its own pace and a player in its zone takes it; a pass goes to a teammate in the passer's direction; a shot goes in or the defending goalkeeper has the
ball; after a goal play restarts at the centre spot with a kick-off; the match ends at step 3000. It knows
nothing of the rule-based AI or of GRF's opponents. The opponents play the objective sim_info gives any side
(its agent hint, seen from their end): the one nearest the ball goes to it, their ball carrier runs at our goal
and shoots from our penalty area, and the others keep running in their direction. The laws are the same for
both sides, so the knowledge about our shots is asked about theirs from their end (the state turned half a
circle, `mirror`). The dynamics knowledge decides, where it speaks:

| part of the step | the knowledge's answer | where the book is silent (uninformed default) |
|---|---|---|
| who receives a pass | `pass_to(player)` | any teammate within 90 degrees of the passer's direction, uniformly (any teammate if none) |
| whether a pass is cut out | `intercepted(chance)`, by the opponent nearest the receiver | never |
| whether a shot goes in (ours, or theirs from their end) | `goal_chance(chance)` | one time in ten, wherever it is taken |
| whether our carrier loses a contested ball | `loses_ball(chance)` | a coin flip each step an opponent shares his zone |
| whether a slide wins the ball | `wins_ball(chance)` | a coin flip when the slider is in the carrier's zone or on his path |
| the restart after a goal | `restart(mode)` and `kickoff_by('conceding')` | a kick-off at the centre spot (sim_info), the ball loose there |

Any other contest for the ball (our player entering an opposing carrier's zone) is the same coin flip. The
reward comes from the reward knowledge alone: no rule that applies, no reward (0).
"""

from __future__ import annotations

import ast
import copy
import math
import random
import re
from dataclasses import dataclass
from typing import Any

from envs.football import primitives as P
from envs.football.post_process import PACE, apply_sticky, key_fields, on_the_move, step_zone
from envs.football.reading import FootballGrammar
from envs.football.state import (
    ACTION_NAMES,
    DIRECTION_STEP,
    MATCH_STEPS,
    N_ACTIONS,
    N_ZONES_X,
    N_ZONES_Y,
    canonical,
    from_text,
    game_time,
)
from uri_core.domain import InvalidState
from uri_core.settings import SimSettings
from uri_core.sim.pseudocode import Interpreter, InterpretError, frozen, functions
from uri_core.sim.request import SimRequest
from uri_core.sim.responder import BaseResponder
from uri_core.sim.rules import (
    Effects,
    agreed,
    all_values,
    bind_composers,
    choose,
    expand,
    first_value,
    knowledge_codes,
    rng_choice,
    runnable,
)

GRAMMAR = FootballGrammar()
PARAMS = {"policy": ("obs",), "dynamics": ("obs", "action", "nxt"), "reward": ("obs", "action", "nxt")}
DEFAULT_SHOT = 0.1      # an uninformed guess at a shot's chance
DEFAULT_DUEL = 0.5      # a contested ball changes hands with a coin flip's chance


# ------------------------------------------------------------------ what dynamics rules answer

@dataclass(frozen=True)
class PassTo:
    player: int | None


@dataclass(frozen=True)
class Intercepted:
    chance: float


@dataclass(frozen=True)
class GoalChance:
    chance: float


@dataclass(frozen=True)
class LosesBall:
    chance: float


@dataclass(frozen=True)
class WinsBall:
    chance: float


@dataclass(frozen=True)
class Restart:
    mode: str


@dataclass(frozen=True)
class KickoffBy:
    team: str


def interpreter(rng: random.Random, effects: Effects) -> Interpreter:
    table = bind_composers(P.table())
    table.update(choice=rng_choice(rng), avoid=effects.avoid, pass_to=PassTo, intercepted=Intercepted,
                 goal_chance=GoalChance, loses_ball=LosesBall, wins_ball=WinsBall, restart=Restart,
                 kickoff_by=KickoffBy)
    return Interpreter(table)


def _is_action(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < N_ACTIONS


def policy_action(codes: list[str], state: dict[str, Any], rng: random.Random, main: str = "policy") -> tuple[int, str]:
    """The action the knowledge gives (the first proposal no rule avoids), else a uniform action among those
    it does not avoid; and a sentence saying which."""
    effects = Effects()
    interp = interpreter(rng, effects)
    obs = frozen(state)
    rules = expand(runnable(codes, interp, main), (obs,), main)
    action = choose(rules, (obs,), effects, allowed=_is_action)
    if action is not None:
        return action, f"The knowledge plays action_{ACTION_NAMES[action]}."
    free = [a for a in range(N_ACTIONS) if a not in effects.avoided] or list(range(N_ACTIONS))
    said = f", avoiding {sorted(set(effects.avoided))}" if effects.avoided else ""
    return rng.choice(free), f"No rule of the knowledge proposes an action here; any action{said}."


class Imagination:
    """The dynamics rules of one request, asked about one part of the step at a time."""

    def __init__(self, codes: list[str], state: dict[str, Any], action: int, rng: random.Random) -> None:
        self.codes, self.obs, self.action, self.rng = codes, frozen(state), action, rng
        self.effects = Effects()
        interp = interpreter(rng, self.effects)
        self.rules = expand(runnable(codes, interp, "dynamics"), (self.obs, action, self.obs), "dynamics")
        self.guessed = False  # some part of the step needed a judgement that no rule gave

    def ask(self, kind: type, nxt: dict[str, Any]) -> Any:
        said = first_value(self.rules, (self.obs, self.action, frozen(nxt)), accept=lambda v: isinstance(v, kind))
        self.guessed |= said is None
        return said

    def chance(self, kind: type, nxt: dict[str, Any], default: float) -> tuple[float, bool]:
        said = self.ask(kind, nxt)
        if said is None or not isinstance(said.chance, int | float):
            return default, False
        return min(max(float(said.chance), 0.0), 1.0), True


# ------------------------------------------------------------------ the mechanics sim_info states

def _in_direction(state: dict[str, Any], passer: int) -> list[int]:
    """The passer's teammates within 90 degrees of his direction (all of them if he faces none)."""
    mates = [i for i in range(11) if i != passer]
    dx, dy = DIRECTION_STEP[state[f"player_{passer}"]["direction"]]
    if dx == dy == 0:
        return mates
    here = state[f"player_{passer}"]["zone"]
    ahead = [i for i in mates if (state[f"player_{i}"]["zone"][0] - here[0]) * dx * P.ZONE_X_M
             + (state[f"player_{i}"]["zone"][1] - here[1]) * dy * P.ZONE_Y_M > 0]
    return ahead or mates


_OPPOSITE = {"east": "west", "northeast": "southwest", "north": "south", "northwest": "southeast", "west": "east",
             "southwest": "northeast", "south": "north", "southeast": "northwest", "none": "none"}


def mirror(state: dict[str, Any], active: int) -> dict[str, Any]:
    """The state seen from the other end, with player `active` (a Right player) as the one in control: the teams
    swap (player i is player i - 11 and back), zone (x, y) is (21 - x, 13 - y) and every direction turns round."""
    def turn(z: list[int]) -> list[int]:
        return [N_ZONES_X + 1 - z[0], N_ZONES_Y + 1 - z[1]]

    seen = copy.deepcopy(state)
    for i in range(22):
        p = state[f"player_{i}"]
        seen[f"player_{(i + 11) % 22}"] = {**p, "team": "Left" if i >= 11 else "Right", "zone": turn(p["zone"]),
                                          "direction": _OPPOSITE[p["direction"]]}
    owner = state["ball_ownership_player"]
    seen.update(score=list(reversed(state["score"])), ball_zone=turn(state["ball_zone"]),
                ball_direction=_OPPOSITE[state["ball_direction"]], ball_ownership=(0, 2, 1)[state["ball_ownership"]],
                ball_ownership_player=-1 if owner < 0 else (owner + 11) % 22, active_player=(active + 11) % 22,
                active_player_role=state[f"player_{active}"]["role"], sticky_actions=[])
    return seen


def _opponents_play(state: dict[str, Any], obs: Any, nxt: dict[str, Any]) -> int | None:
    """The opponents' part of the step where the book is silent: the one nearest the ball turns to it, their
    carrier turns to our goal; the carrier who stands in our penalty area shoots (returned)."""
    owner = state["ball_ownership_player"]
    if owner >= 11:
        here = state[f"player_{owner}"]["zone"]
        if P.in_own_box(here):
            return owner
        nxt[f"player_{owner}"]["direction"] = P.direction_to(here, P.OWN_GOAL)
        return None
    chaser = P.nearest_opponent(obs, state["ball_zone"])
    nxt[f"player_{chaser}"]["direction"] = P.direction_to(state[f"player_{chaser}"]["zone"], state["ball_zone"])
    return None


def _keeper(state: dict[str, Any], team: str) -> int:
    players = range(11, 22) if team == "Right" else range(11)
    return next((i for i in players if state[f"player_{i}"]["role"] == "Goalkeeper"), players[0])


def _give(nxt: dict[str, Any], player: int) -> None:
    nxt.update(ball_ownership=1 if player < 11 else 2, ball_ownership_player=player,
               ball_zone=list(nxt[f"player_{player}"]["zone"]))


def imagine(state: dict[str, Any], action: int, codes: list[str], rng: random.Random) -> tuple[dict[str, Any], str]:
    """The imagined zone-level step: the next state and a sentence saying what happened and who decided it."""
    return imagine_with(Imagination(codes, state, action, rng), state, action)


def imagine_with(know: Imagination, state: dict[str, Any], action: int) -> tuple[dict[str, Any], str]:
    """imagine() with the caller's Imagination, which afterwards says whether any part of the step was guessed."""
    rng = know.rng
    nxt = copy.deepcopy(state)
    nxt["step"] = state["step"] + 1
    nxt["time"] = game_time(nxt["step"])
    nxt["game_mode"] = "Normal"
    apply_sticky(state, nxt, action)
    active, owner = state["active_player"], state["ball_ownership_player"]
    story = f"action_{ACTION_NAMES[action]}"
    if owner == active and P.is_pass(action):
        return _pass(state, nxt, know, story)
    if owner == active and P.is_shot(action):
        return _shot(state, nxt, know, story)

    shooter = _opponents_play(state, know.obs, nxt)
    if shooter is not None:
        return _their_shot(state, nxt, know, shooter, story)
    for i in range(22):
        # the carrier and the player we control change zone on GRF's share of the steps, the others on the
        # game's schedule at the same pace (post_process completes them so)
        moves = rng.random() < PACE["carrier"] if i == owner else rng.random() < PACE["player"] if i == active \
            else on_the_move(state["step"], i)
        if moves:
            p = nxt[f"player_{i}"]
            p["zone"] = step_zone(p["zone"], p["direction"])
    if owner >= 0:
        nxt["ball_zone"] = list(nxt[f"player_{owner}"]["zone"])
        nxt["ball_direction"] = nxt[f"player_{owner}"]["direction"]
    else:
        if rng.random() < PACE["loose_ball"]:
            nxt["ball_zone"] = step_zone(state["ball_zone"], state["ball_direction"])
        here = [i for i in range(22) if nxt[f"player_{i}"]["zone"] == nxt["ball_zone"]]
        if here:
            taker = rng.choice(here)
            _give(nxt, taker)
            if taker < 11:
                nxt["active_player"] = taker
            story += f"; player {taker} takes the loose ball"
    story += _contest(state, nxt, know)
    return _finish(nxt), story


def _pass(state: dict[str, Any], nxt: dict[str, Any], know: Imagination, story: str) -> tuple[dict[str, Any], str]:
    active = state["active_player"]
    said = know.ask(PassTo, nxt)
    if said is not None and isinstance(said.player, int) and 0 <= said.player < 11 and said.player != active:
        receiver, how = said.player, "as the knowledge says"
    else:
        receiver, how = know.rng.choice(_in_direction(state, active)), "a teammate in his direction (uninformed)"
    _give(nxt, receiver)
    nxt["active_player"] = receiver
    chance, stated = know.chance(Intercepted, nxt, 0.0)
    if know.rng.random() < chance:
        thief = P.nearest_opponent(frozen(nxt), nxt[f"player_{receiver}"]["zone"])
        _give(nxt, thief)
        nxt["ball_zone"] = list(nxt[f"player_{thief}"]["zone"])
        nxt["active_player"] = active
        return _finish(nxt), story + f": the pass to player {receiver} ({how}) is cut out by player {thief} " \
                                     f"(chance {chance:.2f} from the knowledge)"
    said_cut = f", not cut out (chance {chance:.2f})" if stated else ""
    return _finish(nxt), story + f": the pass reaches player {receiver} ({how}){said_cut}"


def _shot(state: dict[str, Any], nxt: dict[str, Any], know: Imagination, story: str) -> tuple[dict[str, Any], str]:
    chance, stated = know.chance(GoalChance, nxt, DEFAULT_SHOT)
    source = "the knowledge" if stated else "an uninformed guess"
    if know.rng.random() < chance:
        nxt["score"] = [state["score"][0] + 1, state["score"][1]]
        return _finish(_restart(nxt, know, conceding="Right")), story + \
            f": goal (chance {chance:.2f} from {source})"
    _give(nxt, _keeper(nxt, "Right"))
    return _finish(nxt), story + f": no goal (chance {chance:.2f} from {source}); the goalkeeper has the ball"


def _their_shot(state: dict[str, Any], nxt: dict[str, Any], know: Imagination, shooter: int,
                story: str) -> tuple[dict[str, Any], str]:
    seen = Imagination(know.codes, mirror(state, shooter), P.SHOT, know.rng)
    chance, stated = seen.chance(GoalChance, mirror(nxt, shooter), DEFAULT_SHOT)
    source = "the knowledge, from their end" if stated else "an uninformed guess"
    if know.rng.random() < chance:
        nxt["score"] = [state["score"][0], state["score"][1] + 1]
        return _finish(_restart(nxt, know, conceding="Left")), story + \
            f"; player {shooter} shoots: goal for the Right team (chance {chance:.2f} from {source})"
    keeper = _keeper(nxt, "Left")
    _give(nxt, keeper)
    nxt["active_player"] = keeper
    return _finish(nxt), story + f"; player {shooter} shoots: no goal (chance {chance:.2f} from {source}); " \
                                 f"our goalkeeper has the ball"


def _restart(nxt: dict[str, Any], know: Imagination, conceding: str) -> dict[str, Any]:
    said = know.ask(Restart, nxt)
    mode = said.mode if said is not None and said.mode in ("KickOff", "Normal") else "KickOff"
    nxt.update(game_mode=mode, ball_zone=list(P.CENTRE_SPOT), ball_direction="none", ball_ownership=0,
               ball_ownership_player=-1)
    by = know.ask(KickoffBy, nxt)
    if by is not None and by.team in ("conceding", "scoring"):
        team = conceding if by.team == "conceding" else ("Left" if conceding == "Right" else "Right")
        players = range(11) if team == "Left" else range(11, 22)
        taker = min(players, key=lambda i: (P.distance(nxt[f"player_{i}"]["zone"], P.CENTRE_SPOT), i))
        nxt[f"player_{taker}"]["zone"] = list(P.CENTRE_SPOT)
        _give(nxt, taker)
        if taker < 11:
            nxt["active_player"] = taker
    return nxt


def _contest(state: dict[str, Any], nxt: dict[str, Any], know: Imagination) -> str:
    """A ball whose owner shares his zone with players of the other team may change hands."""
    owner = nxt["ball_ownership_player"]
    if owner < 0:
        return ""
    zone = nxt[f"player_{owner}"]["zone"]
    ours = owner < 11
    rivals = [i for i in (range(11, 22) if ours else range(11)) if nxt[f"player_{i}"]["zone"] == zone]
    active = state["active_player"]
    sliding = not ours and know.action == 16 and P.on_ball_path(know.obs)
    if sliding and active not in rivals:
        rivals.append(active)
    if not rivals:
        return ""
    if ours and owner == nxt["active_player"]:
        chance, stated = know.chance(LosesBall, nxt, DEFAULT_DUEL)
    elif sliding:
        chance, stated = know.chance(WinsBall, nxt, DEFAULT_DUEL)
    else:
        chance, stated = DEFAULT_DUEL, False
        know.guessed = True
    if know.rng.random() >= chance:
        return ""
    winner = active if sliding else know.rng.choice(rivals)
    _give(nxt, winner)
    if winner < 11:
        nxt["active_player"] = winner
    source = "the knowledge" if stated else "a coin flip"
    return f"; player {winner} wins the ball from player {owner} (chance {chance:.2f} from {source})"


def _finish(nxt: dict[str, Any]) -> dict[str, Any]:
    nxt["active_player_role"] = nxt[f"player_{nxt['active_player']}"]["role"]
    return canonical(nxt)


def _corrupt(nxt: dict[str, Any], rng: random.Random) -> tuple[dict[str, Any], str]:
    """A slip in the key fields of a next state."""
    bad = copy.deepcopy(nxt)
    kind = rng.choice(["teleport", "ball_off_owner", "wrong_step"])
    if kind == "teleport":
        z = bad["active_player_zone"]
        bad["active_player_zone"] = [z[0] + 3 if z[0] <= 17 else z[0] - 3, z[1]]
    elif kind == "ball_off_owner" and bad["ball_ownership_player"] >= 0:
        z = bad["ball_zone"]
        bad["ball_zone"] = [z[0], z[1] + 2 if z[1] <= 10 else z[1] - 2]
    else:
        bad["step"] = bad["step"] + rng.choice([0, 2])
    return bad, kind


# ------------------------------------------------------------------ code in words, for the scope role
GLOSSARY: tuple[tuple[str, str], ...] = (
    (r"\bnot i_have_ball\(obs\)", "the active player does not have the ball"),
    (r"\bi_have_ball\(obs\)", "the active player has the ball"),
    (r"\bnot we_have_ball\(obs\)", "the Left team does not have the ball"),
    (r"\bteammate_has_ball\(obs\)", "a Left teammate has the ball"),
    (r"\bwe_have_ball\(obs\)", "the Left team has the ball"),
    (r"\bnot they_have_ball\(obs\)", "the Right team does not have the ball"),
    (r"\bthey_have_ball\(obs\)", "the Right team has the ball"),
    (r"\bball_is_loose\(obs\)", "the ball is loose"),
    (r"game_mode\(obs\) == '(\w+)'", r"game mode \1"), (r"game_mode\(obs\) in \(([^)]*)\)", r"game mode one of \1"),
    (r"game_mode\(obs\) != 'Normal'", "a set piece"),
    (r"my_role\(obs\) == '(\w+)'", r"the active player is a \1"),
    (r"my_role\(obs\) in \(([^)]*)\)", r"the active player's role is one of \1"),
    (r"in_own_half\(my_zone\(obs\)\)", "in his own half (x 1-10)"),
    (r"in_opponent_half\(my_zone\(obs\)\)", "in the opponent's half (x 11-20)"),
    (r"not in_opponent_box\(my_zone\(obs\)\)", "outside the opponent's penalty area"),
    (r"in_opponent_box\(my_zone\(obs\)\)", "in the opponent's penalty area (x 18-20, y 4-8)"),
    (r"in_own_box\(my_zone\(obs\)\)", "in his own penalty area (x 1-2, y 4-8)"),
    (r"near_opponent_box\(my_zone\(obs\)\)", "near the opponent's box (x 17-20, y 3-9)"),
    (r"near_own_box\((?:my_zone\(obs\)|ball_zone\(nxt\))\)", "near his own box"),
    (r"in_front_of_goal\(my_zone\(obs\)\)", "in front of the opponent's goal"),
    (r"on_wing\(my_zone\(obs\)\)", "on a wing (y 1-3 or 10-12)"),
    (r"distance_to_goal\(my_zone\(obs\)\) <= (\d+)", r"within \1 m of the opponent's goal"),
    (r"distance_to_goal\(my_zone\(obs\)\) > (\d+)", r"more than \1 m from the opponent's goal"),
    (r"opponents_near\(obs\) >= 2", "two opponents within a zone"),
    (r"opponents_near\(obs\) >= 1", "an opponent within a zone"), (r"opponents_near\(obs\) == 0", "no opponent near"),
    (r"not space_ahead\(obs\)", "no space ahead"), (r"space_ahead\(obs\)", "space ahead"),
    (r"on_ball_path\(obs\)", "on the ball carrier's path"),
    (r"score_difference\(obs\) > 0", "the Left team leads"), (r"score_difference\(obs\) < 0", "the Left team trails"),
    (r"minute\(obs\) >= 75", "late in the match"), (r"not sprinting\(obs\)", "not sprinting"),
    (r"sprinting\(obs\)", "sprinting"), (r"dribbling\(obs\)", "dribbling"),
    (r"move_towards\(obs, OPPONENT_GOAL\)", "run towards the opponent's goal"),
    (r"move_towards\(obs, OWN_GOAL\)", "run back towards his own goal"),
    (r"move_towards\(obs, ball_zone\(obs\)\)", "run to the ball"),
    (r"move_towards\(obs, \[ball_zone\(obs\)\[0\] \+ 2, my_zone\(obs\)\[1\]\]\)", "run ahead of the ball in support"),
    (r"move_towards\(obs, \[ball_zone\(obs\)\[0\] - 1, ball_zone\(obs\)\[1\]\]\)", "get goal-side of the ball"),
    (r"move_towards\(obs, \[my_zone\(obs\)\[0\] \+ 1, 6\]\)", "cut inside towards the centre"),
    (r"move_towards\(obs, \[my_zone\(obs\)\[0\] \+ 1, my_zone\(obs\)\[1\]\]\)", "move up one zone"),
    (r"move_towards\(obs, zone_of\(obs, nearest_opponent\(obs\)\)\)", "mark the nearest opponent"),
    (r"dribble_towards\(obs, OPPONENT_GOAL\)", "dribble towards the opponent's goal"),
    (r"\bavoid\(action_(\w+)\)", r"never \1"), (r"\baction_(\w+)", r"\1"),
    (r"is_shot\(action\)", "a shot"), (r"is_pass\(action\)", "a pass"), (r"action == (\w+)", r"the action \1"),
    (r"scored\(obs, nxt\)", "the Left team scores"), (r"conceded\(obs, nxt\)", "the Right team scores"),
    (r"lost_ball\(obs, nxt\)", "the Left team loses the ball"), (r"won_ball\(obs, nxt\)", "the Left team wins the ball"),
    (r"gained_ground\(obs, nxt\)", "the Left team advances with the ball"),
    (r"pass_to\(teammate_in_direction\([^)]*\)\)", "the pass goes to the teammate nearest the passer's direction"),
    (r"intercepted\(([\d.]+)\)", r"the pass is cut out with chance \1"),
    (r"goal_chance\(([^()]*(?:\([^()]*\([^()]*\)[^()]*\)[^()]*)*)\)", r"the shot scores with chance \1"),
    (r"loses_ball\(([\d.]+)\)", r"the carrier loses the ball with chance \1"),
    (r"wins_ball\(([\d.]+)\)", r"the slide wins the ball with chance \1"),
    (r"restart\('(\w+)'\)", r"play restarts with a \1"), (r"kickoff_by\('(\w+)'\)", r"the \1 team kicks off"),
    (r"opponents_near\(nxt, ball_zone\(nxt\)\) >= (\d)", r"\1 or more opponents within a zone of the receiver"),
    (r"in_opponent_half\(ball_zone\(nxt\)\)", "the ball ends in the opponent's half"),
)
# the situation a rule's conditions test, in the words of the observation text (state.to_text), for retrieval
SITUATION: tuple[tuple[str, str], ...] = (
    (r"\bnot i_have_ball\(obs\)", "the ball is not owned by the player you control"),
    (r"\bi_have_ball\(obs\)", "the ball is owned by the Left team, by the player you control"),
    (r"\bteammate_has_ball\(obs\)", "the ball is owned by the Left team, by another Left player"),
    (r"\bnot we_have_ball\(obs\)", "the ball is not owned by the Left team"),
    (r"\bwe_have_ball\(obs\)", "the ball is owned by the Left team"),
    (r"\bnot they_have_ball\(obs\)", "the ball is not owned by the Right team"),
    (r"\bthey_have_ball\(obs\)", "the ball is owned by the Right team"),
    (r"\bball_is_loose\(obs\)", "the ball is owned by no team (the ball is loose)"),
    (r"game_mode\(obs\) == '(\w+)'", r"game mode: \1"), (r"game_mode\(obs\) in \(([^)]*)\)", r"game mode: one of \1"),
    (r"game_mode\(obs\) != 'Normal'", "game mode: a set piece, not Normal"),
    (r"my_role\(obs\) == '(\w+)'", r"you control a Left \1"),
    (r"my_role\(obs\) in \(([^)]*)\)", r"you control a Left player who is one of \1"),
    *[(pattern, words.replace("in his", "you are in your").replace("near his", "you are near your"))
      for pattern, words in GLOSSARY if "my_zone" in pattern or "opponents_near" in pattern or "space_ahead" in pattern],
    (r"score_difference\(obs\) > 0", "the Left team leads on the score"),
    (r"score_difference\(obs\) < 0", "the Left team trails on the score"),
    (r"minute\(obs\) >= 75", "late in the match (time after 75 minutes)"), (r"not sprinting\(obs\)", "not sprinting"),
    (r"sprinting\(obs\)", "sticky actions: Sprint"), (r"dribbling\(obs\)", "sticky actions: Dribble"),
    (r"on_ball_path\(obs\)", "you are on the path of the Right player who owns the ball"),
)


def situation(code: str) -> str:
    """Where a piece applies, from the conditions of its rules only, in the observation's words: what the
    simulated scope role says (the action a rule takes is not part of the situation it applies in)."""
    try:
        rules = functions(code)
    except InterpretError:
        return ""
    said: list[str] = []
    for fn in rules:
        tests = [stmt.test for stmt in fn.body if isinstance(stmt, ast.If)]
        parts = []
        for test in tests:
            text = ast.unparse(test)
            for pattern, words in SITUATION:
                text = re.sub(pattern, words, text)
            parts.append(re.sub(r"\s+", " ", text).strip())
        said.append(" and ".join(parts) if parts else "any situation")
    return "; ".join(dict.fromkeys(said))


_FIELDS = (("game_mode", "game_mode"), ("have_ball", "ball_ownership"), ("ball_is_loose", "ball_ownership"),
           ("my_zone", "active_player_zone"), ("my_role", "active_player_role"), ("ball_zone", "ball_zone"),
           ("opponents_near", "nearest opponents"), ("space_ahead", "nearest opponents"), ("score", "score"),
           ("minute", "time"), ("sprinting", "sticky_actions"), ("dribbling", "sticky_actions"))


def _state(request: SimRequest, tag: str = "observation") -> dict[str, Any]:
    """The state of the observation text in section <tag> (state.from_text); InvalidState where it does not read."""
    body = request.sections.get(tag)
    if body is None:
        raise ValueError(f"the {request.role} prompt has no <{tag}> section")
    return from_text(body)


def _action(request: SimRequest) -> int:
    body = request.sections.get("action")
    if body is None:
        raise ValueError(f"the {request.role} prompt has no <action> section")
    found = re.search(r"-?\d+", body)
    if found is None or not 0 <= int(found.group()) < N_ACTIONS:
        raise ValueError(f"the <action> section must hold an action index 0..{N_ACTIONS - 1}, got {body!r}")
    return int(found.group())


class FootballResponder(BaseResponder):
    game = "football"
    grammar = GRAMMAR
    params = PARAMS
    random_thought = "Trying an action of my own."

    def read_state(self, request: SimRequest) -> dict[str, Any]:
        return _state(request)

    def legal(self, request: SimRequest, state: dict[str, Any]) -> list[int]:
        return list(range(N_ACTIONS))  # every action is legal in football

    def illegal_action(self, state: dict[str, Any], rng: random.Random) -> int:
        return rng.choice([N_ACTIONS, -1])

    def knowledge_move(self, codes: list[str], state: dict[str, Any], legal: list[int],
                       rng: random.Random) -> tuple[int, str]:
        return policy_action(codes, state, rng)

    def situation(self, code: str) -> str:
        return situation(code)

    def scope_fields(self, code: str, situation: str) -> list[str]:
        return list(dict.fromkeys(name for key, name in _FIELDS if key in code)) or ["game_mode", "ball_zone"]

    @staticmethod
    def slip_state(state: dict[str, Any], rng: random.Random) -> dict[str, Any]:
        """A next state as a model writes it in its own terms (the realistic mode): a zone as the text "(12,5)",
        the ball's or the active player's, in place of the list [12, 5]."""
        active = f"player_{state.get('active_player')}"
        where = "ball_zone" if rng.random() < 0.5 or not isinstance(state.get(active), dict) else active
        zone = state.get(where) if where == "ball_zone" else state[where].get("zone")
        if not isinstance(zone, list) or len(zone) != 2:
            return state
        text = f"({zone[0]},{zone[1]})"
        if where == "ball_zone":
            return {**state, "ball_zone": text}
        return {**state, where: {**state[where], "zone": text}}

    # ------------------------------------------------------------------ rehearsing
    def _dynamics(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state, action = _state(request), _action(request)
        know = Imagination(knowledge_codes(request.sections.get("knowledge", "")), state, action, rng)
        full, story = imagine_with(know, state, action)
        nxt = key_fields(full, state["active_player"])  # the game completes the rest (post_process)
        fault = ""
        if self.state_error(sim, not know.guessed, rng):
            bad, kind = _corrupt(nxt, rng)
            if bad != nxt:
                nxt, fault = bad, "state"
                story += f" (imagined wrongly: {kind})"
        answer = {"thought": story, "next_state": nxt, "terminal": nxt["step"] >= MATCH_STEPS}
        return {**answer, "sim_fault": fault} if fault else answer

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state, action = _state(request), _action(request)
        try:
            nxt = _state(request, "next_observation")
        except InvalidState as exc:
            # a dynamics answer that stayed wrong after its re-asks: the rollout flags the step and ends the
            # trajectory there, and a reward model still answers about it rather than refusing the request
            return {"thought": f"The next state cannot happen ({exc}), so nothing is gained or lost.",
                    "reward": 0.0}
        effects = Effects()
        interp = interpreter(rng, effects)
        args = (frozen(state), action, frozen(nxt))
        rules = expand(runnable(knowledge_codes(request.sections.get("knowledge", "")), interp, "reward"), args,
                       "reward")
        given = all_values(rules, args, accept=lambda v: isinstance(v, int | float) and not isinstance(v, bool)
                           and math.isfinite(v))
        value = given[0][1] if given else None
        covered = agreed(given)
        why = "the reward knowledge gives" if covered else "no reward rule applies, so"
        value = 0.0 if value is None else float(min(max(value, -2), 2))
        if self.reward_error(sim, covered, rng):
            value = float(rng.choice([v for v in (-2, -1, 0, 1, 2) if v != value]))
            return {"thought": f"I misjudge the step: {value:g}.", "reward": value, "sim_fault": "reward"}
        return {"thought": f"{why} {value:g}.", "reward": value}
