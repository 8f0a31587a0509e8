"""Football's imaginary state, validation, book, rules and simulated answers (no GRF needed)."""

from __future__ import annotations

import copy
import json
import random
import re

import numpy as np
import pytest

from envs.football import FootballDomain
from envs.football import state as S
from envs.football.rules import RuleBasedAI, View, ZoneRuleBasedAI, decide, overrides, touched_last
from envs.football.sim import FootballResponder, imagine
from uri_core.domain import IllegalAction, InvalidState, SimInfo, load_domain
from uri_core.prompts import build
from uri_core.settings import SimSettings
from uri_core.sim.request import SimRequest, parse_request

DOMAIN = FootballDomain()
QUIET = SimSettings(policy_random_rate=0.0, dynamics_error_rate=0.0, reward_error_rate=0.0, illegal_action_rate=0.0)


def raw_obs(**over):
    left = [[-1.0, 0.0]] + [[-0.5 + 0.05 * i, -0.2 + 0.04 * i] for i in range(10)]
    right = [[1.0, 0.0]] + [[0.5 - 0.05 * i, 0.2 - 0.04 * i] for i in range(10)]
    obs = {"left_team": np.array(left), "right_team": np.array(right),
           "left_team_direction": np.zeros((11, 2)), "right_team_direction": np.zeros((11, 2)),
           "left_team_roles": np.array([0, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
           "right_team_roles": np.array([0, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
           "ball": np.array([0.0, 0.0, 0.1]), "ball_direction": np.array([0.01, 0.0, 0.0]),
           "ball_owned_team": -1, "ball_owned_player": -1, "active": 9, "steps_left": 2705,
           "score": [1, 0], "game_mode": 0, "sticky_actions": np.array([0] * 5 + [1, 0, 0, 1, 0])}
    obs.update(over)
    return obs


def test_zone_arithmetic_matches_appendix_f4():
    assert S.zone_of(0.0, 0.0) == (10, 6)                    # the centre circle
    assert S.zone_of(-1.0, 0.42) == (1, 1)                   # the left team's lower corner
    assert S.zone_of(1.0, -0.42) == (20, 12)                 # the right team's upper corner
    assert S.zone_of(0.05, 0.0) == (11, 6) and S.zone_of(0.0, -0.05) == (10, 7)  # east is +x, north is +y
    assert S.in_penalty_area((19, 6), "Right") and not S.in_penalty_area((17, 6), "Right")
    assert S.in_penalty_area((1, 4), "Left") and not S.in_penalty_area((1, 9), "Left")
    for z in [(1, 1), (10, 6), (20, 12), (7, 3)]:
        assert S.zone_of(*S.zone_centre(z)) == z
    assert S.direction_of(0.01, 0) == "east" and S.direction_of(0, -0.01) == "north"
    assert S.direction_of(-0.01, 0.01) == "southwest" and S.direction_of(0, 0) == "none"


def test_from_raw_builds_the_paper_state():
    st = S.from_raw(raw_obs())
    assert st["step"] == 295 and st["time"] == "8 minutes 51 seconds"     # the paper's example
    assert st["ball_zone"] == [10, 6] and st["ball_direction"] == "east" and st["ball_ownership"] == 0
    assert st["sticky_actions"] == ["BottomRight", "Sprint"] and st["game_mode"] == "Normal"
    assert st["player_0"]["role"] == "Goalkeeper" and st["player_11"]["team"] == "Right"
    assert st["active_player_role"] == "Forward" and st["score"] == [1, 0]
    owned = S.from_raw(raw_obs(ball_owned_team=1, ball_owned_player=3, ball=np.array(raw_obs()["right_team"][3])))
    assert owned["ball_ownership"] == 2 and owned["ball_ownership_player"] == 14
    assert S.canonical(st) == st
    v = DOMAIN.state_vector(st)
    assert v.dtype == np.float32 and v.shape == (DOMAIN.state_dim,) and np.abs(v).max() <= 1
    text = DOMAIN.state_text(st)
    assert "Forward Player 9 is at Zone(" in text and "8 minutes 51 seconds" in text


def test_check_action_and_next_state_name_what_is_wrong():
    st = S.from_raw(raw_obs())
    DOMAIN.check_action(st, 18)
    with pytest.raises(IllegalAction, match="0..18"):
        DOMAIN.check_action(st, 19)
    nxt, _ = imagine(st, 5, [], random.Random(0))
    assert DOMAIN.check_next_state(st, 5, nxt)["step"] == 296
    bad = copy.deepcopy(nxt)
    bad["player_3"]["zone"] = [bad["player_3"]["zone"][0] + 3, bad["player_3"]["zone"][1]]
    with pytest.raises(InvalidState, match="player_3 moved"):
        DOMAIN.check_next_state(st, 5, bad)
    bad = copy.deepcopy(nxt)
    bad["step"] = 300
    with pytest.raises(InvalidState, match="step must advance"):
        DOMAIN.check_next_state(st, 5, bad)
    bad = copy.deepcopy(nxt)
    bad["ball_ownership"], bad["ball_ownership_player"] = 1, 4
    with pytest.raises(InvalidState, match="ball_zone .* must equal his zone"):
        DOMAIN.check_next_state(st, 5, bad)
    bad = copy.deepcopy(nxt)
    bad["player_9"]["zone"] = [21, 6]
    with pytest.raises(InvalidState, match="off the pitch"):
        DOMAIN.check_next_state(st, 5, bad)
    bad = copy.deepcopy(nxt)
    bad["score"] = [3, 0]
    with pytest.raises(InvalidState, match="left score"):
        DOMAIN.check_next_state(st, 5, bad)
    bad = copy.deepcopy(nxt)
    del bad["player_20"]
    with pytest.raises(InvalidState, match="player_20"):
        DOMAIN.check_next_state(st, 5, bad)


def test_sim_info_and_book():
    info = DOMAIN.sim_info
    assert isinstance(info, SimInfo) and "(10, 6)" in info.observation_space_desc
    assert "action_shot" in info.action_space_desc and set(info.hints) >= {"policy", "dynamics", "reward"}
    book = (DOMAIN.book_path() / "football.md").read_text()
    paragraphs = [p for p in re.split(r"\n\s*\n", book) if p.strip() and not p.startswith("#")]
    assert len(paragraphs) >= 60
    assert load_domain("football").name == "football"


def _ask(role, kind=None, sim=QUIET, seed=0, **sections):
    messages = build(role, DOMAIN.sim_info, kind, **sections)
    req = parse_request(messages, seed)
    return FootballResponder().respond(req, random.Random(seed), sim)


def test_extract_reads_only_what_the_text_teaches():
    shoot = "Shoot when you are in the opponent's penalty area with the ball."
    got = _ask("extract", "policy", text=shoot)
    assert got["status"] == "knowledge" and len(got["snippets"]) == 1
    assert "in_opponent_box(my_zone(obs))" in got["snippets"][0]["code"] and "return action_shot" in \
        got["snippets"][0]["code"]
    assert _ask("extract", "dynamics", text=shoot)["status"] == "none"
    assert _ask("extract", "policy", text="The first clubs were founded in England.")["status"] == "none"
    assert _ask("extract", "policy", text="The corner routine goes as follows:")["status"] == "more"


def test_policy_applies_only_the_rules_it_is_given():
    obs = raw_obs(ball=np.array([0.85, 0.0, 0.1]), ball_owned_team=0, ball_owned_player=9,
                  left_team=np.array(raw_obs()["left_team"][:9].tolist() + [[0.85, 0.0], [0.3, 0.1]]))
    st = S.from_raw(obs)
    assert st["ball_ownership_player"] == 9 and S.in_penalty_area(st["player_9"]["zone"], "Right")
    snippets = _ask("extract", "policy", text="Shoot when you are in the opponent's penalty area with the ball.")
    code = _ask("instantiate", "policy", knowledge=json.dumps([{"id": "a", **snippets["snippets"][0]}]),
                observation=DOMAIN.state_text(st))["code"]
    shots = [_ask("policy", "policy", seed=s, knowledge=code, observation=DOMAIN.state_text(st),
                  legal_actions="[]")["action"] for s in range(10)]
    assert shots == [12] * 10
    empty = [_ask("policy", "policy", seed=s, knowledge="def policy(obs):\n    pass", observation=DOMAIN.state_text(st), legal_actions="[]")["action"] for s in range(200)]
    counts = np.bincount(empty, minlength=19)
    assert counts.min() > 0 and counts[12] < 30                  # uniform over the 19 actions
    slips = [_ask("policy", "policy", sim=SimSettings(illegal_action_rate=1.0), seed=s, knowledge=code,
                  observation=DOMAIN.state_text(st), legal_actions="[]")["action"] for s in range(5)]
    assert all(a not in range(19) for a in slips)


def test_dynamics_and_reward():
    st = S.from_raw(raw_obs(ball=np.array([-0.45, -0.2, 0.1]), ball_owned_team=0, ball_owned_player=1))
    st["active_player"], st["active_player_role"] = 1, st["player_1"]["role"]
    st = S.canonical(st)
    nexts = [DOMAIN.check_next_state(st, 5, DOMAIN.complete_next_state(st, 5, _ask(
        "dynamics", "dynamics", seed=s, knowledge="", observation=DOMAIN.state_text(st), action="5")["next_state"]))
        for s in range(60)]
    moved = [n for n in nexts if n["player_1"]["zone"] != st["player_1"]["zone"]]
    assert 0 < len(moved) < 20                                    # on the carrier's share of the steps (sim_info)
    assert all(n["player_1"]["zone"] == [st["player_1"]["zone"][0] + 1, st["player_1"]["zone"][1]] for n in moved)
    nxt = moved[0]
    assert nxt["ball_zone"] == nxt["player_1"]["zone"] and "Right" in nxt["sticky_actions"]
    gained = _ask("extract", "reward", text="Each zone gained towards the opponent's goal with the ball still in the "
                  "team's possession is encouraging behaviour.")["snippets"]
    reward = _ask("reward", "reward", knowledge=json.dumps(gained), observation=DOMAIN.state_text(st),
                  action="5", next_observation=DOMAIN.state_text(nxt))["reward"]
    assert reward == 1.0                                          # advanced with the ball, as the knowledge rewards
    assert _ask("reward", "reward", knowledge="", observation=DOMAIN.state_text(st), action="5",
                next_observation=DOMAIN.state_text(nxt))["reward"] == 0.0  # no reward knowledge: no reward
    noisy = SimSettings(dynamics_error_rate=1.0, covered_error_scale=1.0)
    errors = 0
    for s in range(20):
        a = _ask("dynamics", "dynamics", sim=noisy, seed=s, knowledge="", observation=DOMAIN.state_text(st), action="5")
        try:
            DOMAIN.check_next_state(st, 5, DOMAIN.complete_next_state(st, 5, a["next_state"]))
        except InvalidState:
            errors += 1
    assert errors >= 10
    # a next state that stayed wrong after its re-asks is still judged, not refused: refusing failed a
    # whole rehearsal batch of the football demo
    broken = copy.deepcopy(nxt)
    broken["ball_zone"] = [nxt["ball_zone"][0], nxt["ball_zone"][1] % 12 + 1]
    with pytest.raises(InvalidState, match="owns the ball"):
        DOMAIN.check_next_state(st, 5, broken)
    judged = _ask("reward", "reward", knowledge="", observation=DOMAIN.state_text(st), action="5",
                  next_observation=json.dumps(broken))
    assert judged["reward"] == 0.0 and "cannot happen" in judged["thought"]


def test_rule_based_ai_and_override():
    ai = RuleBasedAI()
    rng = np.random.default_rng(0)
    box = raw_obs(ball=np.array([0.85, 0.0, 0.1]), ball_owned_team=0, ball_owned_player=9,
                  left_team=np.array(raw_obs()["left_team"][:9].tolist() + [[0.85, 0.0], [0.3, 0.1]]))
    assert ai.act_raw(box, rng) == 12
    corner = raw_obs(game_mode=4, ball_owned_team=0, ball_owned_player=9)
    assert ai.act_raw(corner, rng) == 10
    loose = raw_obs(ball=np.array([-0.3, -0.2, 0.0]))
    me = raw_obs()["left_team"][9]
    action = ai.act_raw(loose, rng)
    assert action in (13, 15) or action in (1, 2, 3, 4, 5, 6, 7, 8)
    st = S.from_raw(raw_obs(game_mode=3))
    assert overrides(st)
    normal = S.from_raw(raw_obs(ball=np.array([me[0] + 0.05, me[1], 0.0])))
    assert overrides(normal)
    far = S.from_raw(raw_obs(ball=np.array([-0.9, 0.3, 0.0]), ball_owned_team=1, ball_owned_player=0))
    assert not overrides(far)


def _zone_state(active_zone, ball_zone, ownership, mode="Normal") -> dict:
    """A compact state with the active player 9 at `active_zone` and the ball at `ball_zone`, owned by nobody
    (0), us (1: player 4 holds it there) or them (2: player 15 holds it there)."""
    st = S.from_raw(raw_obs())
    st["player_9"]["zone"] = list(active_zone)
    owner = {0: -1, 1: 4, 2: 15}[ownership]
    if owner >= 0:
        st[f"player_{owner}"]["zone"] = list(ball_zone)
    st.update(active_player=9, ball_zone=list(ball_zone), ball_ownership=ownership, ball_ownership_player=owner,
              game_mode=mode)
    return S.canonical(st)


@pytest.mark.parametrize(("active", "ball", "ownership", "mode", "last", "fires"), [
    ((10, 6), (10, 6), 0, "Normal", 0, True),     # a loose ball in his zone nobody has had yet
    ((10, 6), (10, 6), 0, "Normal", 2, True),     # a loose ball they had last: their pass, their clearance
    ((10, 6), (10, 6), 0, "Normal", 1, False),    # a loose ball we had last: between our touches, our pass
    ((10, 6), (11, 7), 2, "Normal", 1, True),     # theirs, one zone away diagonally (Chebyshev 1)
    ((10, 6), (9, 6), 0, "Normal", 2, True),
    ((10, 6), (11, 6), 1, "Normal", 1, False),    # ours in an adjacent zone: no override
    ((10, 6), (10, 6), 1, "Normal", 1, False),    # ours in his own zone
    ((10, 6), (12, 6), 2, "Normal", 2, False),    # theirs at Chebyshev distance exactly 2: no override
    ((10, 6), (12, 8), 0, "Normal", 2, False),    # loose at distance exactly 2
    ((10, 6), (12, 7), 2, "Normal", 2, False),
    ((10, 6), (18, 2), 1, "Corner", 1, True),     # any set piece, wherever the ball is and whoever has it
    ((3, 3), (15, 9), 2, "FreeKick", 2, True),
    ((10, 6), (10, 6), 1, "KickOff", 1, True),
])
def test_override_fires_exactly_on_the_b3_conditions(active, ball, ownership, mode, last, fires):
    assert overrides(_zone_state(active, ball, ownership, mode), last) is fires


def test_the_side_that_had_the_ball_last_survives_a_loose_ball():
    states = [_zone_state((10, 6), (10, 6), own) for own in (0, 1, 0, 0, 2, 0, 1)]
    last, seen = 0, []
    for st in states:
        last = touched_last(last, st)
        seen.append(last)
    assert seen == [0, 1, 1, 1, 2, 2, 1]


def test_override_split_credits_each_spell_of_possession_to_who_won_the_ball():
    from benchmarks.override_split import Variant

    variant, last = Variant("b3"), 0
    # theirs in his zone (the rule-based AI duels), ours for three steps with a loose touch between, theirs
    # far away (the policy acts), ours again with a goal scored, theirs again
    for own, ball, goals in [(2, (10, 6), 0), (1, (10, 6), 0), (0, (11, 6), 0), (1, (12, 6), 0),
                             (2, (16, 6), 0), (1, (15, 6), 0), (1, (19, 6), 1), (2, (10, 6), 1)]:
        st = _zone_state((10, 6), ball, own)
        st["score"] = [goals, 0]
        last = touched_last(last, st)
        variant(st, last)
    assert [(s["won_by"], s["steps"], s["scored"]) for s in variant.spells] == [
        ("rule-based", 3, False), ("policy", 2, True)]
    assert variant.why["theirs"] == 2
    assert variant.policy_without_ball == 1  # their ball far away


def _carrier_at(x: float, y: float, opponent: tuple[float, float] | None = None) -> dict:
    """Player 9 of the left team owns the ball at (x, y); right player 5 stands at `opponent` if given."""
    left = raw_obs()["left_team"][:9].tolist() + [[x, y], [-0.6, 0.3]]
    right = raw_obs()["right_team"].tolist()
    right[5] = list(opponent) if opponent else [-0.9, 0.4]
    return raw_obs(ball=np.array([x, y, 0.1]), ball_owned_team=0, ball_owned_player=9,
                   left_team=np.array(left), right_team=np.array(right), sticky_actions=np.zeros(10))


def test_rule_based_ai_shoots_close_in_and_passes_only_in_its_own_half():
    def rule(obs: dict) -> str:
        return decide(View.from_raw(obs))[1]

    assert rule(_carrier_at(0.85, 0.05)) == "shoot_in_box"
    assert rule(_carrier_at(0.75, 0.05)) == "dribble_forward"      # the edge of the box: carry on first
    assert rule(_carrier_at(-0.3, 0.0, opponent=(-0.28, 0.0))) == "pass_under_pressure"
    assert rule(_carrier_at(0.3, 0.0, opponent=(0.32, 0.0))) == "dribble_forward"
    # in the opponent's half the carrier goes round the man in the way instead of into him
    action, _ = decide(View.from_raw(_carrier_at(0.3, 0.0, opponent=(0.38, 0.01))))
    assert action in (4, 6, 3, 7)                                   # top_right, bottom_right, top, bottom


def test_the_zone_player_decides_from_the_compact_state_alone():
    # 0.205 off the centre line is outside the shooting lane in GRF's coordinates, but its zone's centre
    # (row 9, y 0.175) is inside it: the rules shoot from the zone and cut inside from the exact spot
    obs = _carrier_at(0.85, 0.205)
    rng = np.random.default_rng(0)
    assert ZoneRuleBasedAI().act(S.from_raw(obs), rng) == S.ACTION_NAMES.index("shot")
    assert decide(View.from_raw(obs))[1] == "cut_inside"
    assert isinstance(DOMAIN.players()["rule-based-zones"](), ZoneRuleBasedAI)


def test_rule_based_ai_runs_to_where_the_ball_will_be():
    me = raw_obs()["left_team"][9]                                   # (-0.05, 0.16)
    # the ball is level with the player and rolls down the pitch towards him: meet it, do not chase its
    # present spot (straight right); a ball that stands still is run at directly
    rolling = raw_obs(ball=np.array([me[0] + 0.1, me[1] - 0.1, 0.0]), ball_direction=np.array([0.0, 0.01, 0.0]))
    still = raw_obs(ball=np.array([me[0] + 0.1, me[1] - 0.1, 0.0]), ball_direction=np.zeros(3),
                    sticky_actions=np.array([0] * 8 + [1, 0]))
    assert decide(View.from_raw(still)) == (4, "chase_ball")        # top_right, to the ball
    assert decide(View.from_raw(rolling))[0] == 5                    # right, to where it will be


def test_bad_prompts_are_rejected():
    with pytest.raises(ValueError, match="no answer for role"):
        FootballResponder().respond(SimRequest(role="nonsense", sections={}), random.Random(0), QUIET)
    with pytest.raises(InvalidState):
        _ask("dynamics", "dynamics", knowledge="", observation="step 1", action="5")


def test_initial_states_are_stored_and_valid():
    from envs.football import INITIAL_STATES

    assert INITIAL_STATES.exists()  # shipped: 8 rule-based matches against the hard built-in AI
    states = DOMAIN.initial_states(5, seed=1)
    assert len(states) == 5 and states == DOMAIN.initial_states(5, seed=1)
    assert all(S.canonical(s) == s for s in states)
    pool = DOMAIN.initial_states(200, seed=0)
    assert len({tuple(s["ball_zone"]) for s in pool}) > 20 and len({s["step"] for s in pool}) > 50


def test_opponents_are_the_builtin_levels_and_players_the_baselines():
    from envs.football import LEVELS, BuiltinAI
    from uri_core.evaluate import load_player

    assert list(DOMAIN.opponents()) == list(LEVELS) and len(LEVELS) == 6
    level = load_player(DOMAIN, "paper-hard", gateway=None, knowledge=[], embedder=None)
    assert isinstance(level, BuiltinAI) and level.name == "paper-hard"
    with pytest.raises(RuntimeError, match="engine"):
        level.act({}, np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown level"):
        BuiltinAI("paper-impossible")
    assert {"random", "rule-based", "llm-agent", "llm-rag"} <= set(DOMAIN.players())
    from envs.football.evaluate import load_football_player
    assert isinstance(load_football_player("rule-based"), RuleBasedAI)
    with pytest.raises(ValueError, match="level of the built-in AI"):
        load_football_player("stock-easy")
    with pytest.raises(ValueError, match="unknown player"):
        load_football_player("nobody")


def test_football_presets_apply_only_to_football():
    from uri_core.settings import Settings, preset_for

    assert preset_for("football", "tiny") == "football-tiny" and preset_for("tictactoe", "tiny") == "tiny"
    assert preset_for("football", "football-tiny") == "football-tiny"
    tiny = Settings(preset=preset_for("football", "tiny"))
    assert tiny.evaluate.env == {"override": True, "max_steps": 100} and tiny.rehearse.trajectories == 8
    paper = Settings(preset=preset_for("football", "paper"))
    assert paper.rehearse.trajectories * paper.rehearse.horizon == 75_000
    assert (paper.introspect.n_ens, paper.introspect.ens_epochs, paper.introspect.alpha) == (20, 50, 60.0)
    assert paper.evaluate.opponents == ["paper-easy", "paper-medium", "paper-hard"] and paper.evaluate.env["override"]
    assert Settings(preset="tiny").evaluate.env == {}


def test_off_ball_counts_only_their_ball_beyond_the_duel_and_names_each_movement_by_the_ball():
    from benchmarks import off_ball as ob
    far = _zone_state((10, 6), (13, 6), 2)       # their ball three zones east of the active player
    assert ob.off_ball(far)
    assert not ob.off_ball(_zone_state((10, 6), (11, 7), 2))          # within a zone: the override's duel
    assert not ob.off_ball(_zone_state((10, 6), (13, 6), 1))          # our ball
    assert not ob.off_ball(_zone_state((10, 6), (13, 6), 2, "ThrowIn"))
    a = {name: i for i, name in enumerate(S.ACTION_NAMES)}
    assert [ob.kind(far, a[n]) for n in ("right", "top_right", "bottom", "left", "bottom_left", "sprint",
                                         "idle", "short_pass")] == [
        "to ball", "near", "across", "away", "away", "sprint", "idle", "other"]
    assert ob.shares([far, far], [a["right"], a["left"]])["to ball"] == 0.5


def test_the_imagined_game_counts_goals_turnovers_and_what_follows_a_lost_ball():
    from benchmarks import imagined_game as ig

    def st(owner, score=(0, 0), ball=(10, 6), moved=False):
        players = {f"player_{p}": {"zone": [2 + moved, 6] if p == 3 else [5, 5]} for p in range(22)}
        return {"ball_ownership": owner, "score": list(score), "ball_zone": list(ball), **players}

    shot, idle = 12, 0
    lost_then_conceded = [(st(1), shot, st(2, ball=(11, 6))), (st(2), idle, st(2)), (st(2), idle, st(0, (0, 1)))]
    # the ball's first owner is no ball won; 2 -> 1 is; a pass in flight (owner 0) between our touches is no loss
    lost_then_won = [(st(0), idle, st(1, moved=True)), (st(1), idle, st(2)), (st(2), idle, st(1)),
                     (st(1), 11, st(0)), (st(0), idle, st(1)), (st(1), shot, st(1, (1, 0)))]
    lost_via_a_loose_ball = [(st(1), idle, st(0)), (st(0), idle, st(2))]
    # a goal's restart is no ball won: they kick off after ours, and our next touch wins the ball
    kick_off_after_a_goal = [(st(1), shot, st(2, (1, 0))), (st(2, (1, 0)), idle, st(2, (1, 0))),
                             (st(2, (1, 0)), idle, st(1, (1, 0)))]
    t = ig.tallies([lost_then_conceded, lost_then_won, lost_via_a_loose_ball, kick_off_after_a_goal])
    assert t["counts"] == {"steps": 14, "player moves": 1, "ball moves": 1, "goals for": 2, "goals against": 1,
                           "balls won": 2, "shots": 3, "balls lost": 3}
    assert t["after_a_loss"] == {"goal against": 1, "won back": 1, "end": 1}
