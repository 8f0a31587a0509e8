"""The simulated LLM for football: every role answered from the prompt's tagged sections only.

Understanding detects what a paragraph teaches (envs.football.knowledge); the policy applies only the
rules named in the knowledge it is handed; dynamics play the match at zone level (players move a zone a
step in their direction, the owner carries the ball, passes go to the teammate nearest the passer's
direction, shots score with a probability falling with distance and angle, nearby opponents may intercept
or tackle); rewards follow the paper's -2..2 scale. Error and fault rates come from SimSettings.
"""

from __future__ import annotations

import copy
import math
import random
import re
from typing import Any

from envs.football import knowledge as K
from envs.football.rules import RULES, View
from envs.football.state import (
    ACTION_DIRECTION,
    ACTION_NAMES,
    DIRECTION_STEP,
    MATCH_STEPS,
    N_ACTIONS,
    N_ZONES_X,
    N_ZONES_Y,
    STICKY_OF_DIRECTION,
    canonical,
    game_time,
    in_penalty_area,
)
from uri_core.domain import InvalidState
from uri_core.llm.sim import SimRequest
from uri_core.settings import SimSettings

_CONTINUES = re.compile(r"(:|as follows\.?|the following\.?)\s*$", re.IGNORECASE)
_RULE_BY_NAME = {r.name: r for r in RULES}
_DIRECTION_STICKY = set(STICKY_OF_DIRECTION.values())


def _state(request: SimRequest, tag: str = "state_json") -> dict[str, Any]:
    raw = request.json(tag)
    if raw is None:
        raise ValueError(f"the {request.role} prompt has no <{tag}> section")
    return canonical(raw)


def _action(request: SimRequest) -> int:
    body = request.sections.get("action")
    if body is None:
        raise ValueError(f"the {request.role} prompt has no <action> section")
    found = re.search(r"-?\d+", body)
    if found is None or not 0 <= int(found.group()) < N_ACTIONS:
        raise ValueError(f"the <action> section must hold an action index 0..{N_ACTIONS - 1}, got {body!r}")
    return int(found.group())


def apply_rules(names: list[str], state: dict[str, Any]) -> tuple[int, str] | None:
    """The first of the named policy rules whose situation fits, in the order given."""
    view = View.from_state(state)
    for name in names:
        rule = _RULE_BY_NAME.get(name)
        if rule is not None and rule.when(view):
            return rule.then(view), name
    return None


# ---------------------------------------------------------------------------------- zone-level dynamics

def _clip(zone: list[int]) -> list[int]:
    return [min(max(zone[0], 1), N_ZONES_X), min(max(zone[1], 1), N_ZONES_Y)]


def _step_zone(zone: list[int], direction: str) -> list[int]:
    dx, dy = DIRECTION_STEP[direction]
    return _clip([zone[0] + dx, zone[1] + dy])


def _cheb(a: list[int], b: list[int]) -> int:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def goal_probability(zone: list[int], attacking_right: bool = True) -> float:
    """Falls with the distance (in metres: 6 m a zone in x, 7.5 m in y) and with the angle off the goal line."""
    gx = N_ZONES_X + 0.5 if attacking_right else 0.5
    dx, dy = abs(gx - zone[0]) * 6.0, abs(6.5 - zone[1]) * 7.5
    dist = math.hypot(dx, dy)
    angle = math.atan2(dy, max(dx, 1e-6))
    return 0.45 * math.exp(-dist / 14.0) * max(math.cos(angle), 0.0)


def _receiver(state: dict[str, Any], passer: int, direction: str) -> int:
    me = state[f"player_{passer}"]["zone"]
    dx, dy = DIRECTION_STEP[direction if direction != "none" else "east"]
    best, best_score = passer, math.inf
    for i in range(11):
        if i == passer:
            continue
        z = state[f"player_{i}"]["zone"]
        vx, vy = z[0] - me[0], z[1] - me[1]
        dist = math.hypot(vx, vy) or 1e-6
        cos = (vx * dx + vy * dy) / (dist * math.hypot(dx, dy))
        score = dist * (2.0 - cos) if cos > 0 else dist * 10
        if score < best_score:
            best, best_score = i, score
    return best


def _kickoff(nxt: dict[str, Any], conceding_left: bool) -> None:
    nxt.update(game_mode="KickOff", ball_zone=[10, 6], ball_direction="none", ball_ownership=0,
               ball_ownership_player=-1)
    taker = 21 if not conceding_left else 10  # a forward of the team that conceded restarts
    nxt[f"player_{taker}"]["zone"] = [10, 6]


def simulate(state: dict[str, Any], action: int, rng: random.Random) -> tuple[dict[str, Any], str]:
    """The true zone-level step: the next state and a sentence saying what happened."""
    nxt = copy.deepcopy(state)
    nxt["step"] = state["step"] + 1
    nxt["time"] = game_time(nxt["step"])
    active = state["active_player"]
    me = nxt[f"player_{active}"]
    sticky = list(state["sticky_actions"])
    story = f"action {ACTION_NAMES[action]}"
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
    nxt["game_mode"] = "Normal"
    owner = state["ball_ownership_player"]

    if owner == active and action in (9, 10, 11):
        receiver = _receiver(state, active, me["direction"])
        rz = state[f"player_{receiver}"]["zone"]
        near = [i for i in range(11, 22) if _cheb(state[f"player_{i}"]["zone"], rz) <= 1]
        per = {9: 0.25, 10: 0.15, 11: 0.2}[action]
        if near and rng.random() < min(0.8, per * len(near)):
            thief = rng.choice(near)
            nxt.update(ball_ownership=2, ball_ownership_player=thief, ball_zone=list(state[f"player_{thief}"]["zone"]))
            story += f": the pass to player {receiver} is intercepted by player {thief}"
        else:
            nxt.update(ball_ownership=1, ball_ownership_player=receiver, ball_zone=list(rz), active_player=receiver)
            story += f": the pass reaches player {receiver}"
        return _finish(state, nxt), story
    if owner == active and action == 12:
        p = goal_probability(me["zone"])
        if rng.random() < p:
            nxt["score"] = [state["score"][0] + 1, state["score"][1]]
            _kickoff(nxt, conceding_left=False)
            return _finish(state, nxt), story + f": goal (chance {p:.2f})"
        keeper = 11
        nxt.update(ball_ownership=2, ball_ownership_player=keeper, ball_zone=list(nxt[f"player_{keeper}"]["zone"]),
                   game_mode="GoalKick" if rng.random() < 0.5 else "Normal")
        return _finish(state, nxt), story + f": no goal (chance {p:.2f}), the keeper has the ball"

    # everybody moves one zone in his direction; the right team's owner runs at the left goal
    for i in range(22):
        p = nxt[f"player_{i}"]
        if i == owner and i >= 11:
            p["direction"] = rng.choice(["west", "west", "northwest", "southwest"])
        p["zone"] = _step_zone(p["zone"], p["direction"])
    if owner >= 0:
        nxt["ball_zone"] = list(nxt[f"player_{owner}"]["zone"])
        nxt["ball_direction"] = nxt[f"player_{owner}"]["direction"]
    else:
        nxt["ball_zone"] = _step_zone(state["ball_zone"], state["ball_direction"])
        here = [i for i in range(22) if nxt[f"player_{i}"]["zone"] == nxt["ball_zone"]]
        if here:
            taker = active if active in here else rng.choice(here)
            team = 1 if taker < 11 else 2
            nxt.update(ball_ownership=team, ball_ownership_player=taker,
                       ball_zone=list(nxt[f"player_{taker}"]["zone"]))
            story += f"; player {taker} picks up the loose ball"
    owner = nxt["ball_ownership_player"]
    if owner == active:
        rivals = [i for i in range(11, 22) if nxt[f"player_{i}"]["zone"] == me["zone"]]
        chance = 0.15 if "Dribble" in sticky else 0.3
        if rivals and rng.random() < chance:
            thief = rng.choice(rivals)
            nxt.update(ball_ownership=2, ball_ownership_player=thief)
            story += f"; player {thief} tackles and wins the ball"
    elif owner >= 11:
        oz = nxt[f"player_{owner}"]["zone"]
        if _cheb(me["zone"], oz) <= (1 if action == 16 else 0) and rng.random() < (0.4 if action == 16 else 0.25):
            nxt.update(ball_ownership=1, ball_ownership_player=active, ball_zone=list(me["zone"]))
            story += f"; player {active} wins the ball from player {owner}"
        elif in_penalty_area(oz, "Left") and rng.random() < 0.3:
            if rng.random() < goal_probability(oz, attacking_right=False):
                nxt["score"] = [state["score"][0], state["score"][1] + 1]
                _kickoff(nxt, conceding_left=True)
                story += f"; player {owner} shoots and scores for the Right team"
            else:
                nxt.update(ball_ownership=1, ball_ownership_player=0, ball_zone=list(nxt["player_0"]["zone"]))
                story += f"; player {owner} shoots, the Left goalkeeper saves"
    return _finish(state, nxt), story


def _finish(state: dict[str, Any], nxt: dict[str, Any]) -> dict[str, Any]:
    nxt["active_player_role"] = nxt[f"player_{nxt['active_player']}"]["role"]
    return canonical(nxt)


def dense_reward(state: dict[str, Any], action: int, nxt: dict[str, Any]) -> tuple[int, str]:
    """The paper's scale: 2 optimal, 1 encouraging, 0 borderline, -1 punishing, -2 worst."""
    if nxt["score"][0] > state["score"][0]:
        return 2, "the Left team scored"
    if nxt["score"][1] > state["score"][1]:
        return -2, "the Right team scored"
    if state["ball_ownership"] == 1 and nxt["ball_ownership"] == 2:
        return -1, "the Left team lost the ball"
    if action == 12 and state["ball_ownership_player"] == state["active_player"] and in_penalty_area(
            state[f"player_{state['active_player']}"]["zone"], "Right"):
        return 1, "a shot from the opponent's penalty area"
    if state["ball_ownership"] != 1 and nxt["ball_ownership"] == 1:
        return 1, "the Left team won the ball"
    if state["ball_ownership"] == 1 == nxt["ball_ownership"] and nxt["ball_zone"][0] > state["ball_zone"][0]:
        return 1, "the Left team advanced with the ball"
    return 0, "nothing decisive happened"


def _corrupt(nxt: dict[str, Any], rng: random.Random) -> tuple[dict[str, Any], str]:
    bad = copy.deepcopy(nxt)
    kind = rng.choice(["teleport", "ball_off_owner", "wrong_step"])
    if kind == "teleport":
        i = rng.randrange(22)
        z = bad[f"player_{i}"]["zone"]
        bad[f"player_{i}"]["zone"] = [z[0] + 3 if z[0] <= 17 else z[0] - 3, z[1]]
    elif kind == "ball_off_owner" and bad["ball_ownership_player"] >= 0:
        z = bad["ball_zone"]
        bad["ball_zone"] = [z[0], z[1] + 2 if z[1] <= 10 else z[1] - 2]
    else:
        bad["step"] = bad["step"] + rng.choice([0, 2])
    return bad, kind


class FootballResponder:
    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        handler = getattr(self, f"_{request.role}", None)
        if handler is None:
            raise ValueError(f"the football simulator has no answer for role {request.role!r}")
        return handler(request, rng, sim)

    # ------------------------------------------------------------------ understanding
    def _extract(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "").strip()
        if kind not in K.CATALOG:
            raise ValueError(f"extract needs <knowledge_type> policy, dynamics or reward, got {kind!r}")
        text = request.sections.get("text", "")
        found = K.taught(kind, text)
        if found:
            return {"status": "knowledge", "thought": f"the text teaches {', '.join(t.name for t in found)}",
                    "snippets": [{"title": t.name.replace("_", " "), "code": K.snippet_code(t)} for t in found]}
        paragraphs = [p for p in re.split(r"\n\s*\n", text.strip()) if p.strip()]
        if paragraphs and _CONTINUES.search(paragraphs[-1].strip()):
            return {"status": "more", "thought": "the paragraph continues", "snippets": []}
        return {"status": "none", "thought": f"the text teaches no {kind} knowledge", "snippets": []}

    def _aggregate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        pieces = request.json("pieces", [])
        names: list[str] = []
        others: list[dict[str, str]] = []
        for piece in pieces:
            found = K.rule_names(piece.get("code", ""))
            names += [n for n in found if n not in names]
            if not found and piece not in others:
                others.append({"title": piece.get("title", ""), "code": piece.get("code", "")})
        snippets = [{"title": n.replace("_", " "), "code": K.snippet_code(K.BY_NAME[n])} for n in names] + others
        return {"thought": f"merged {len(pieces)} pieces into {len(snippets)}", "snippets": snippets}

    def _scope(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        scopes = []
        for piece in request.json("pieces", []):
            names = K.rule_names(piece.get("code", ""))
            if names:
                t = K.BY_NAME[names[0]]
                scopes.append({"index": piece["index"], "description": t.scope, "fields": list(t.fields)})
            else:
                scopes.append({"index": piece["index"], "description": "any football situation",
                               "fields": ["game_mode", "ball_zone"]})
        return {"scopes": scopes}

    def _instantiate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "policy").strip()
        names = K.rule_names(request.knowledge_text())
        if not names:
            return {"thought": "no knowledge was retrieved", "code": f"def {kind}(obs):\n    pass  # no rules"}
        body = "\n".join(f"    # rule: {n}\n" + "\n".join("    " + line for line in K.BY_NAME[n].code.splitlines())
                         for n in names)
        return {"thought": f"composed {', '.join(names)} in priority order", "code": f"def {kind}(obs):\n{body}"}

    # ------------------------------------------------------------------ rehearsing
    def _policy(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state = _state(request)
        if request.attempt == 0 and rng.random() < sim.illegal_action_rate:
            return {"thought": "a slip", "action": rng.choice([N_ACTIONS, -1])}
        if rng.random() < sim.policy_random_rate:
            return {"thought": "exploring", "action": rng.randrange(N_ACTIONS)}
        chosen = apply_rules(K.rule_names(request.knowledge_text()), state)
        if chosen is None:
            return {"thought": "no rule of the knowledge fits; any action", "action": rng.randrange(N_ACTIONS)}
        return {"thought": f"rule {chosen[1]} fits: {ACTION_NAMES[chosen[0]]}", "action": chosen[0]}

    def _agent(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state = _state(request)
        names = K.rule_names(request.knowledge_text())
        if names and rng.random() < 0.5:
            chosen = apply_rules(names, state)
            if chosen is not None:
                return {"thought": f"the knowledge says {chosen[1]}", "action": chosen[0]}
        return {"thought": "a guess", "action": rng.randrange(N_ACTIONS)}

    def _dynamics(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state, action = _state(request), _action(request)
        nxt, story = simulate(state, action, rng)
        if rng.random() < sim.dynamics_error_rate:
            nxt, kind = _corrupt(nxt, rng)
            story += f" (imagined wrongly: {kind})"
        return {"thought": story, "next_state": nxt, "terminal": nxt["step"] >= MATCH_STEPS}

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state, action = _state(request), _action(request)
        try:
            nxt = _state(request, "next_state_json")
        except InvalidState as exc:
            # a dynamics answer that stayed wrong after its re-asks: the rollout flags the step and ends the
            # trajectory there, and a reward model still answers about it rather than refusing the request
            return {"thought": f"The next state cannot happen ({exc}), so nothing is gained or lost.",
                    "reward": 0.0}
        reward, why = dense_reward(state, action, nxt)
        if rng.random() < sim.reward_error_rate:
            reward = rng.choice([r for r in (-2, -1, 0, 1, 2) if r != reward])
            why += " (misjudged)"
        return {"thought": why, "reward": float(reward)}

    def _book(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        body = request.sections.get("trajectories", "")
        chunks = [c.strip() for c in re.split(r"\n\s*\n", body) if c.strip()]
        return {"paragraphs": [f"In this passage of play: {c[:400]}" for c in chunks] or
                ["No trajectory was given."]}
