"""Prompts a capable model can answer from the prompt alone, and answers as such a model writes them (issue 30).

tests/data/answers/<game>/<role>.txt holds one answer per role and game, written from the prompts that
tests/capable.py renders, as gpt-4o would plausibly answer them (prose before the JSON, fences, its own
layout). Each must validate through the project's own parser and do what the pipeline needs of it: extracted
and aggregated pieces run in the simulator's pseudocode interpreter on real states, a dynamics answer's key
fields complete to a state the game accepts, a reward lies in the game's range.
"""

from __future__ import annotations

import json
import random
import re

import pytest
from capable import GAMES, MODELS, ROLES, answer, answer_text, inputs, next_state, rendered

from envs.football import INITIAL_STATES
from envs.football import sim as FS
from envs.football.collect import load_states
from envs.football.post_process import KEY_FIELDS, key_fields
from envs.tictactoe import sim as TS
from uri_core import prompts
from uri_core.domain import InvalidState, domain_names, load_domain
from uri_core.llm.gateway import parse_answer_extras
from uri_core.llm.pricing import count_text_tokens
from uri_core.llm.roles import ROLE_DEFAULTS
from uri_core.schemas import KINDS
from uri_core.settings import SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.sim.pseudocode import frozen
from uri_core.sim.rules import Effects, runnable

FOOTBALL = load_domain("football")
TICTACTOE = load_domain("tictactoe")
POOL = load_states(INITIAL_STATES)
STRICT = SimSettings()  # the simulator's answers without injected errors


def tictactoe_move(codes: list[str], state: dict, seed: int = 0) -> tuple[int, bool]:
    """The move the pieces give in `state`, and whether a rule of theirs gave it (not a free pick)."""
    board, turn = state["board"], state["player_turn"]
    move, why = TS.policy_move(codes, board, turn, TICTACTOE.legal_actions(state), random.Random(seed))
    return move, why.startswith("The knowledge plays")


def football_action(codes: list[str], state: dict, seed: int = 0) -> tuple[int, bool]:
    action, why = FS.policy_action(codes, state, random.Random(seed))
    return action, why.startswith("The knowledge plays")


def sim_answer(game: str, role: str) -> dict:
    """What the simulated provider answers to the same prompt."""
    return json.loads(SimEngine(STRICT, responders=game_responder).content(game, rendered(game, role), seed=0))


# ---------------------------------------------------------------- every answer validates

@pytest.mark.parametrize("role", ROLES)
@pytest.mark.parametrize("game", GAMES)
def test_each_answer_validates_through_the_projects_parser(game, role):
    _, extras = parse_answer_extras(answer_text(game, role), MODELS[role])
    assert extras == {}


@pytest.mark.parametrize("role", ROLES)
def test_each_roles_max_tokens_holds_its_answers_twice_over(role):
    """The per-role ceilings (uri_core.llm.roles) leave room: a capable answer uses at most half."""
    longest = max(count_text_tokens("openai/gpt-4o-mini", answer_text(game, role)) for game in GAMES)
    assert 2 * longest <= ROLE_DEFAULTS[role].max_tokens, (role, longest)


def test_low_temperature_for_the_roles_that_must_be_right():
    assert all(ROLE_DEFAULTS[r].temperature <= 0.2 for r in ("extract", "scope", "dynamics", "reward"))
    assert all(ROLE_DEFAULTS[r].temperature > 0.2 for r in ("aggregate", "instantiate", "policy", "agent"))


# ---------------------------------------------------------------- what each answer does

def test_extracted_pieces_hold_only_the_newest_paragraphs_knowledge_and_run_on_real_states():
    (corner,) = [s.code for s in answer("tictactoe", "extract").snippets]
    x = inputs("tictactoe")
    move, ruled = tictactoe_move([corner], x["state"])            # O holds the centre: a corner
    assert ruled and move in (2, 6, 8)
    assert not tictactoe_move([corner], {"board": [0] * 9, "player_turn": 1})[1]  # the context's centre rule is not in it
    (shoot,) = [s.code for s in answer("football", "extract").snippets]
    assert football_action([shoot], inputs("football")["state"]) == (12, True)  # in front of goal with the ball
    assert not football_action([shoot], POOL[27])[1]                           # in the box, not in front of goal


def test_aggregated_code_plays_as_the_pieces_it_merges():
    x = inputs("tictactoe")
    pieces = [p["code"] for p in x["aggregate"]["pieces"]]
    (merged,) = [s.code for s in answer("tictactoe", "aggregate").snippets]
    states = TICTACTOE.reference_states(60, seed=1)
    for state in states:
        given = {tictactoe_move(pieces, state, s) for s in range(6)}
        merged_moves = {tictactoe_move([merged], state, s) for s in range(6)}
        assert {m for m, ruled in merged_moves if ruled} == {m for m, ruled in given if ruled}, state
    football = [p["code"] for p in inputs("football")["aggregate"]["pieces"]]
    (defend,) = [s.code for s in answer("football", "aggregate").snippets]
    proposed = 0
    for state in POOL[:300]:
        given, merged_action = football_action(football, state), football_action([defend], state)
        assert merged_action[1] == given[1] and (not given[1] or merged_action[0] == given[0]), state["step"]
        proposed += given[1]
    assert proposed >= 20  # the states hold defenders without the ball


@pytest.mark.parametrize("game", GAMES)
def test_scopes_answer_every_piece(game):
    scopes = answer(game, "scope").scopes
    assert [s.index for s in scopes] == list(range(len(inputs(game)["scope"]["pieces"])))
    assert all(s.description and s.fields for s in scopes)


@pytest.mark.parametrize("game", GAMES)
def test_instantiated_code_decides_the_prompts_state_and_the_states_that_follow(game):
    d, x = load_domain(game), inputs(game)
    code = answer(game, "instantiate").code
    act = tictactoe_move if game == "tictactoe" else football_action
    assert act([code], x["state"]) == (x["action"], True)
    later = d.reference_states(40, seed=2)
    assert all(act([code], s)[1] and act([code], s)[0] in d.legal_actions(s) for s in later)


@pytest.mark.parametrize("game", GAMES)
def test_policy_and_agent_answers_play_legal_actions_and_agree_with_the_interpreter(game):
    d, x = load_domain(game), inputs(game)
    assert answer(game, "policy").action == x["action"] == sim_answer(game, "policy")["action"]
    assert answer(game, "agent").action in d.legal_actions(x["state"])


@pytest.mark.parametrize("game", GAMES)
def test_dynamics_answers_complete_to_a_next_state_the_game_accepts(game):
    d, x = load_domain(game), inputs(game)
    a = answer(game, "dynamics")
    nxt = d.check_next_state(x["state"], x["action"], next_state(game))
    assert d.is_terminal(nxt) == a.terminal
    if game == "football":
        assert set(a.next_state) == set(KEY_FIELDS)  # the key fields only
        assert nxt["ball_ownership_player"] == 11 and nxt["player_11"]["zone"] == nxt["ball_zone"] == [20, 7]


@pytest.mark.parametrize("game", GAMES)
def test_rewards_lie_in_the_games_range_and_agree_with_the_interpreter(game):
    low, high = load_domain(game).sim_info.reward_range
    reward = answer(game, "reward").reward
    assert low <= reward <= high and reward == sim_answer(game, "reward")["reward"]


# ---------------------------------------------------------------- the prompts

ROLLOUT_ROLES = ("instantiate", "policy", "dynamics", "reward", "agent")


@pytest.mark.parametrize("role", ROLLOUT_ROLES)
@pytest.mark.parametrize("game", GAMES)
def test_the_state_appears_once_in_each_prompt(game, role):
    d, x = load_domain(game), inputs(game)
    user = rendered(game, role)[1]["content"]
    assert user.count(d.state_text(x["state"])) == 1
    assert "<state_json>" not in user and json.dumps(x["state"]) not in user
    if game == "football":
        assert user.count("Goalkeeper Player 11 is at") == (2 if role == "reward" else 1)  # the next state once too


def test_the_football_dynamics_prompt_names_the_action_and_asks_only_for_the_key_fields():
    state = inputs("football")["state"]
    user = prompts.build("dynamics", FOOTBALL.sim_info, "dynamics", knowledge="", observation=FOOTBALL.state_text(state),
                         action=FOOTBALL.action_text(12))[1]["content"]
    assert "<action>\n12 (action_shot)\n</action>" in user
    assert "12. action_shot: Players will try to shoot" in user  # the action space
    asked = re.search(r'holds (.*?); "terminal"', user)[1]
    assert asked.startswith("only the key fields") and all(k in asked for k in KEY_FIELDS)
    example = json.loads(FOOTBALL.sim_info.inference_format_example["dynamics"])
    assert set(example["next_state"]) == set(KEY_FIELDS)
    reward = prompts.build("reward", FOOTBALL.sim_info, "reward", knowledge="", observation="", action=FOOTBALL.action_text(12),
                           next_observation="")[1]["content"]
    assert "12 (action_shot)" in reward and "12. action_shot" in reward


@pytest.mark.parametrize("game", GAMES)
def test_the_agent_prompt_carries_the_games_hint(game):
    hint = load_domain(game).sim_info.hints["agent"]
    assert f"Hints: {hint}" in rendered(game, "agent")[1]["content"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("game", GAMES)
def test_extract_and_aggregate_show_the_observation_space_and_a_code_example_that_runs(game, kind):
    d = load_domain(game)
    info = d.sim_info
    for role, sections in (("extract", {"text": "A paragraph."}), ("aggregate", {"pieces": []})):
        user = prompts.build(role, info, kind, **sections)[1]["content"]
        assert info.observation_space_desc in user and info.code_example[kind] in user and info.code_vocabulary in user
    # the example is written in the state's own terms: the interpreter loads it and runs it on a real state
    (example,) = runnable([info.code_example[kind]], (TS if game == "tictactoe" else FS).interpreter(
        random.Random(0), Effects()), kind)
    assert example(*EXAMPLE_ARGS[game][kind]()) is not None


def _tictactoe_args(kind: str) -> tuple:
    board = [1, 1, 0, 2, 2, 0, 0, 0, 0]  # X completes the top row at cell 2
    return {"policy": ([0] * 9, 1), "dynamics": (board, 1, 2), "reward": (board, 1, 2, [1, 1, 1, 2, 2, 0, 0, 0, 0])}[kind]


def _football_args(kind: str) -> tuple:
    state = inputs("football")["state"]  # our forward has the ball in front of goal
    scored = {**state, "score": [state["score"][0] + 1, state["score"][1]]}
    return {"policy": (frozen(state),), "dynamics": (frozen(state), 12, frozen(state)),
            "reward": (frozen(state), 12, frozen(scored))}[kind]


EXAMPLE_ARGS = {"tictactoe": {k: (lambda k=k: _tictactoe_args(k)) for k in KINDS},
                "football": {k: (lambda k=k: _football_args(k)) for k in KINDS}}


# ---------------------------------------------------------------- the game completes the key fields

def test_key_fields_complete_to_a_whole_valid_next_state():
    rng = random.Random(0)
    for i, state in enumerate(POOL[::16]):
        action = i % 19
        full, _ = FS.imagine(state, action, [], rng)
        proposed = key_fields(full, state["active_player"])
        nxt = FOOTBALL.complete_next_state(state, action, proposed)
        assert FOOTBALL.check_next_state(state, action, nxt) == nxt       # whole, canonical and valid
        assert key_fields(nxt, state["active_player"]) == proposed        # the answer's fields kept as given
    whole = FOOTBALL.check_next_state(POOL[0], 0, FS.imagine(POOL[0], 0, [], rng)[0])
    assert FOOTBALL.complete_next_state(POOL[0], 0, whole) == whole       # a whole state is taken as it is


def test_an_answer_without_its_key_fields_or_with_an_unreachable_owner_is_refused():
    state = inputs("football")["state"]
    given = answer("football", "dynamics").next_state
    with pytest.raises(InvalidState, match=r"lacks the key fields \['ball_zone'\]"):
        FOOTBALL.complete_next_state(state, 12, {k: v for k, v in given.items() if k != "ball_zone"})
    with pytest.raises(InvalidState, match="cannot reach ball_zone"):
        FOOTBALL.complete_next_state(state, 12, {**given, "ball_ownership_player": 21, "ball_zone": [20, 7]})


@pytest.mark.parametrize("game", domain_names())
def test_every_game_reads_its_state_text_back(game):
    d = load_domain(game)
    for state in d.initial_states(20, seed=4) + d.reference_states(20, seed=4):
        assert d.state_from_text(d.state_text(state)) == state
    with pytest.raises(InvalidState):
        d.state_from_text("no state here")
