"""The simulated LLM for Tic-Tac-Toe: each role answered from its prompt, validated by its schema."""

from __future__ import annotations

import json
import random
from collections import Counter

import pytest

from envs.tictactoe import rules
from envs.tictactoe.sim import TicTacToeResponder, dense_reward
from uri_core.domain import InvalidState, load_domain
from uri_core.llm.sim import parse_request
from uri_core.prompts import build
from uri_core.schemas import (
    AgentAnswer,
    AggregateAnswer,
    BookAnswer,
    DynamicsAnswer,
    ExtractAnswer,
    InstantiateAnswer,
    PolicyAnswer,
    RewardAnswer,
    ScopeAnswer,
)
from uri_core.settings import SimSettings

D = load_domain("tictactoe")
R = TicTacToeResponder()
EMPTY = {"board": [0] * 9, "player_turn": 1}


def ask(role, model, kind=None, seed=0, sim=None, feedback=None, **sections):
    messages = build(role, D.sim_info, kind, **{k: v if isinstance(v, str) else json.dumps(v)
                                                for k, v in sections.items()})
    if feedback:
        messages += [{"role": "assistant", "content": "{}"},
                     {"role": "user", "content": f"<feedback>\n{feedback}\n</feedback>"}]
    request = parse_request(messages)
    return model.model_validate(R.respond(request, random.Random(seed), sim or SimSettings()))


def state_sections(state):
    return {"observation": D.state_text(state), "state_json": state, "legal_actions": D.legal_actions(state)}


# ---------------------------------------------------------------- understanding

def test_extract_knowledge_none_and_more():
    text = "On an empty board, take the centre. The centre lies on four lines."
    a = ask("extract", ExtractAnswer, "policy", text=text)
    assert a.status == "knowledge" and [rules.mentioned(s.code) for s in a.snippets] == [["take_centre"]]
    assert ask("extract", ExtractAnswer, "reward", text=text).status == "none"
    history = "In 1952 a program on the EDSAC computer in Cambridge played the game on a screen."
    assert ask("extract", ExtractAnswer, "policy", text=history).status == "none"
    assert ask("extract", ExtractAnswer, "reward", text="The scores are given as follows:").status == "more"
    joined = "The scores are given as follows:\n\nA winning move earns +2. Blocking earns +1."
    got = ask("extract", ExtractAnswer, "reward", text=joined)
    assert got.status == "knowledge" and {n for s in got.snippets for n in rules.mentioned(s.code)} == {
        "reward_win", "reward_block"}


def test_aggregate_merges_overlaps_and_keeps_every_rule():
    pieces = [{"title": "win", "code": rules.rule_function("take_win")},
              {"title": "win and block", "code": rules.compose("policy", ["take_win", "block_win"])},
              {"title": "centre", "code": rules.rule_function("take_centre")},
              {"title": "centre again", "code": rules.rule_function("take_centre")},
              {"title": "loose", "code": "def policy(board):\n    return 0"}]
    a = ask("aggregate", AggregateAnswer, "policy", pieces=pieces)
    assert [rules.mentioned(s.code) for s in a.snippets] == [["take_win", "block_win"], ["take_centre"], []]


def test_scope_describes_each_piece():
    pieces = [{"index": 0, "code": rules.rule_function("block_win"), "title": "block"},
              {"index": 1, "code": rules.rule_function("take_centre"), "title": "centre"}]
    a = ask("scope", ScopeAnswer, "policy", pieces=pieces)
    assert [s.index for s in a.scopes] == [0, 1]
    assert "opponent has two marks" in a.scopes[0].description and "cell 4" in a.scopes[1].fields[0]


def test_instantiate_composes_in_priority_order():
    knowledge = [{"id": "a", "title": "centre", "code": rules.rule_function("take_centre")},
                 {"id": "b", "title": "win", "code": rules.rule_function("take_win")}]
    a = ask("instantiate", InstantiateAnswer, "policy", knowledge=knowledge, **state_sections(EMPTY))
    assert rules.mentioned(a.code) == ["take_win", "take_centre"] and a.code.startswith("def policy")
    empty = ask("instantiate", InstantiateAnswer, "policy", knowledge=[], **state_sections(EMPTY))
    assert rules.mentioned(empty.code) == []


# ---------------------------------------------------------------- rehearsing

def test_policy_without_knowledge_plays_uniformly():
    counts = Counter(ask("policy", PolicyAnswer, "policy", seed=s, knowledge="", **state_sections(EMPTY)).action
                     for s in range(1800))
    assert set(counts) <= set(range(9)) | {9}
    legal = [counts[c] for c in range(9)]
    assert min(legal) > 150 and max(legal) < 250          # 200 expected each; no cell favoured


def test_policy_with_centre_piece_takes_the_centre():
    code = rules.compose("policy", ["take_centre"])
    strict = SimSettings(policy_random_rate=0.0, illegal_action_rate=0.0)
    assert all(ask("policy", PolicyAnswer, "policy", seed=s, sim=strict, knowledge=code,
                   **state_sections(EMPTY)).action == 4 for s in range(20))
    default = [ask("policy", PolicyAnswer, "policy", seed=s, knowledge=code, **state_sections(EMPTY)).action
               for s in range(400)]
    assert 0.7 < default.count(4) / 400 < 0.92             # 0.8 + 0.2/9 expected


def test_policy_follows_only_the_rules_in_its_knowledge_in_their_order():
    s = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}   # X can win at 2, O threatens 5
    strict = SimSettings(policy_random_rate=0.0, illegal_action_rate=0.0)
    both = rules.compose("policy", ["take_win", "block_win"])
    block_only = rules.compose("policy", ["block_win"])
    assert ask("policy", PolicyAnswer, "policy", sim=strict, knowledge=both, **state_sections(s)).action == 2
    assert ask("policy", PolicyAnswer, "policy", sim=strict, knowledge=block_only, **state_sections(s)).action == 5


def test_policy_illegal_answers_and_their_correction():
    always = SimSettings(illegal_action_rate=1.0)
    s = {"board": [1, 2, 0, 0, 0, 0, 0, 0, 0], "player_turn": 1}
    first = ask("policy", PolicyAnswer, "policy", sim=always, knowledge="", **state_sections(s))
    assert first.action in (0, 1)
    again = ask("policy", PolicyAnswer, "policy", sim=always, knowledge="", feedback="action 0 is not legal",
                **state_sections(s))
    assert again.action in D.legal_actions(s)


def test_dynamics_follows_the_rules_and_the_opponent_knowledge():
    exact = SimSettings(dynamics_error_rate=0.0)
    s = {"board": [1, 0, 0, 0, 0, 0, 2, 2, 0], "player_turn": 1}   # O threatens 8
    knowledge = rules.compose("dynamics", ["opponent_takes_win"])
    for seed in range(10):
        a = ask("dynamics", DynamicsAnswer, "dynamics", seed=seed, sim=exact, knowledge=knowledge,
                action=4, observation=D.state_text(s), state_json=s)
        assert D.check_next_state(s, 4, a.next_state)["board"][8] == 2 and a.terminal
    replies = Counter()
    for seed in range(60):
        a = ask("dynamics", DynamicsAnswer, "dynamics", seed=seed, sim=exact, knowledge="", action=4,
                observation=D.state_text(s), state_json=s)
        nxt = D.check_next_state(s, 4, a.next_state)
        replies[next(i for i in range(9) if s["board"][i] == 0 and nxt["board"][i] == 2 and i != 4)] += 1
    assert len(replies) == 5                                        # uniform over the 5 cells left


def test_dynamics_errors_are_caught_by_the_domain():
    broken = SimSettings(dynamics_error_rate=1.0)
    bad = 0
    for seed in range(30):
        a = ask("dynamics", DynamicsAnswer, "dynamics", seed=seed, sim=broken, knowledge="", action=4,
                observation=D.state_text(EMPTY), state_json=EMPTY)
        with pytest.raises(InvalidState):
            D.check_next_state(EMPTY, 4, a.next_state)
        bad += 1
    assert bad == 30


def test_dense_reward_scheme():
    assert dense_reward((1, 1, 0, 2, 2, 0, 0, 0, 0), 1, 2)[0] == 2
    assert dense_reward((1, 0, 0, 2, 2, 0, 1, 0, 0), 1, 5)[0] == 1
    assert dense_reward((1, 0, 0, 2, 2, 0, 1, 0, 0), 1, 8)[0] == -1
    assert dense_reward((0,) * 9, 1, 4)[0] == 0
    assert dense_reward((1, 0, 0, 0, 0, 0, 0, 0, 0), 2, 1)[0] == -2    # O on an edge after a corner loses
    s = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}
    nxt = {"board": [1, 1, 1, 2, 2, 0, 0, 0, 0], "player_turn": 2}
    args = dict(knowledge="", observation=D.state_text(s), state_json=s, action=2, next_state_json=nxt)
    assert ask("reward", RewardAnswer, "reward", sim=SimSettings(reward_error_rate=0.0), **args).reward == 2
    assert ask("reward", RewardAnswer, "reward", sim=SimSettings(reward_error_rate=1.0), **args).reward != 2


def test_agent_and_book_roles():
    s = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}
    a = ask("agent", AgentAnswer, sim=SimSettings(illegal_action_rate=0.0), **state_sections(s))
    assert a.action in D.legal_actions(s)
    traj = [{"actions": [4, 0, 8, 2, 1, 7, 6, 3, 5], "outcome": "draw"}]
    b = ask("book", BookAnswer, trajectories=traj)
    assert len(b.paragraphs) == 1 and "the centre (cell 4)" in b.paragraphs[0] and "draw" in b.paragraphs[0]


def test_same_request_same_answer():
    one = ask("policy", PolicyAnswer, "policy", seed=7, knowledge="", **state_sections(EMPTY))
    two = ask("policy", PolicyAnswer, "policy", seed=7, knowledge="", **state_sections(EMPTY))
    assert one == two
