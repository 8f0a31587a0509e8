"""The simulated LLM for Tic-Tac-Toe reads and interprets; it does not know the answers.

These are the probes of the honest-reader issue: the code of a piece decides, not its tag or name; order
and negation in the book change the play; the reward comes from the reward knowledge only; the opponent's
reply and the end of the game come from the dynamics knowledge only; the simulator imports nothing of the
game but its primitives."""

from __future__ import annotations

import ast
import json
import random
from collections import Counter
from pathlib import Path

import pytest

from envs.tictactoe import game
from envs.tictactoe.sim import GRAMMAR, TicTacToeResponder
from uri_core.domain import InvalidState, load_domain
from uri_core.llm.gateway import parse_answer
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
from uri_core.sim import reader
from uri_core.sim.request import parse_request

D = load_domain("tictactoe")
R = TicTacToeResponder()
EMPTY = {"board": [0] * 9, "player_turn": 1}
STRICT = SimSettings(policy_random_rate=0.0, illegal_action_rate=0.0, dynamics_error_rate=0.0, reward_error_rate=0.0)
ROOT = Path(__file__).resolve().parents[1]


def ask(role, model, kind=None, seed=0, sim=STRICT, feedback=None, **sections):
    messages = build(role, D.sim_info, kind, **{k: v if isinstance(v, str) else json.dumps(v)
                                                for k, v in sections.items()})
    if feedback:
        messages += [{"role": "assistant", "content": "{}"},
                     {"role": "user", "content": f"<feedback>\n{feedback}\n</feedback>"}]
    return parse_answer(json.dumps(R.respond(parse_request(messages), random.Random(seed), sim)), model)


def read(text: str, kind: str) -> list[dict[str, str]]:
    """The pieces the reader writes for `text`, as the prompts carry them."""
    return [{"title": t, "code": c} for t, c in reader.pieces(reader.read(text, GRAMMAR), kind)]


def codes(text: str, kind: str) -> list[str]:
    return [p["code"] for p in read(text, kind)]


def sections(state, knowledge):
    return {"knowledge": knowledge, "observation": D.state_text(state),
            "legal_actions": D.legal_actions(state)}


def move(state, knowledge, seed=0) -> int:
    return ask("policy", PolicyAnswer, "policy", seed=seed, **sections(state, knowledge)).action


def instantiated(kind, pieces, state=EMPTY) -> str:
    return ask("instantiate", InstantiateAnswer, kind, knowledge=pieces, observation=D.state_text(state)).code


WIN_AND_THREAT = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}   # X wins at 2, O threatens 5


# ---------------------------------------------------------------- the import rule

# the provider's frame (the request, the engine and its faults, the combined role, the HTTP server) may import
# the gateway's errors and the game contract; the modules that reason about a prompt may not
FRAME = {"request.py", "engine.py", "combined.py", "realistic.py", "server.py", "settings.py"}
SIM_MODULES = ["envs/tictactoe/sim.py", "envs/tictactoe/reading.py", "envs/tictactoe/primitives.py",
               *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "uri_core" / "sim").glob("*.py")
                       if p.name not in FRAME)]
# the observation module reads the prompt's state text back, no more
# besides, the errors (uri_core.errors) and the paragraph splitter (uri_core.paragraphs), which know no game
ALLOWED = {"envs.tictactoe.primitives", "envs.tictactoe.reading", "envs.tictactoe.observation", "uri_core.sim",
           "uri_core.settings", "uri_core.errors", "uri_core.paragraphs"}


@pytest.mark.parametrize("path", SIM_MODULES)
def test_the_simulator_imports_only_the_frame_and_the_primitives(path):
    tree = ast.parse((ROOT / path).read_text())
    imported = [f"{n.module}.{a.name}" if f"{n.module}.{a.name}" in ALLOWED else n.module
                for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module for a in n.names]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    project = [m for m in imported if m.split(".")[0] in ("envs", "uri_core", "flows")]
    assert all(m in ALLOWED or m.startswith("uri_core.sim.") for m in project), project
    assert not any(isinstance(n, ast.Name) and n.id in ("exec", "eval", "compile") for n in ast.walk(tree))


# ---------------------------------------------------------------- code decides, not tags

def test_a_piece_tagged_take_win_whose_code_plays_8_plays_8():
    code = "def take_win(board, player):\n    # rule: take_win\n    return 8"
    assert move(WIN_AND_THREAT, [{"title": "take the win", "code": code}]) == 8


def test_renaming_every_tag_and_function_changes_no_move():
    pieces = read(D.book_path().read_text(), "policy")
    renamed = [{"title": f"piece {i}", "code": p["code"].replace("def ", "def z_").replace("# rule:", "# tag:")}
               for i, p in enumerate(pieces)]
    boards = [EMPTY, WIN_AND_THREAT, {"board": [2, 0, 0, 0, 1, 0, 0, 0, 0], "player_turn": 1},
              {"board": [1, 0, 0, 0, 2, 0, 0, 0, 0], "player_turn": 1}]
    for state in boards:
        for seed in range(5):
            assert move(state, instantiated("policy", pieces, state), seed) == \
                move(state, instantiated("policy", renamed, state), seed)


def test_reversing_two_pieces_changes_the_move_where_both_apply():
    win, block = codes("Complete your own line.", "policy"), codes("Block the opponent's two in a row.", "policy")
    assert len(win) == len(block) == 1
    forward = instantiated("policy", [{"title": "a", "code": win[0]}, {"title": "b", "code": block[0]}])
    backward = instantiated("policy", [{"title": "b", "code": block[0]}, {"title": "a", "code": win[0]}])
    assert move(WIN_AND_THREAT, forward) == 2 and move(WIN_AND_THREAT, backward) == 5
    only_one = {"board": [1, 1, 0, 0, 2, 0, 0, 0, 0], "player_turn": 1}   # only X's win applies
    assert move(only_one, forward) == move(only_one, backward) == 2


def test_code_that_does_not_parse_is_no_knowledge():
    garbage = [{"title": "win", "code": "take the win whenever you can (this is prose, not code"}]
    moves = Counter(move(WIN_AND_THREAT, garbage, seed) for seed in range(200))
    assert set(moves) == set(D.legal_actions(WIN_AND_THREAT)) and max(moves.values()) < 70


def test_the_interpreter_reaches_nothing_but_the_primitives():
    for code in ["def f(board, player):\n    return __import__('os').getpid()",
                 "def f(board, player):\n    return board.__class__",
                 "def f(board, player):\n    import os\n    return 1",
                 "def f(board, player):\n    return open('/etc/passwd')",
                 "def f(board, player):\n    while True:\n        pass"]:
        moves = {move(EMPTY, [{"title": "x", "code": code}], seed) for seed in range(30)}
        assert len(moves) > 3, code                           # no rule took effect: uniform play


# ---------------------------------------------------------------- the reader

def test_a_negated_sentence_gives_an_avoidance():
    assert codes("Never take the centre.", "policy") == [
        "def never_take_centre(board, player):\n    avoid([c for c in [CENTRE] if board[c] == EMPTY])"]
    assert "avoid(winning_cells(board, opponent(player)))" in codes("Do not block your rival's two in a row.",
                                                                   "policy")[0]
    strict = [move(EMPTY, read("Never take the centre.", "policy"), seed) for seed in range(60)]
    assert 4 not in strict and len(set(strict)) == 8
    positive = {move(EMPTY, read("Always take the centre.", "policy"), seed) for seed in range(10)}
    assert positive == {4}


@pytest.mark.parametrize("sentence", [
    "Take the centre.", "Take the center.", "Put your mark in the middle square.", "Occupy the central cell.",
    "You should always play in the middle."])
def test_synonyms_read_the_same(sentence):
    assert [c.split("\n", 1)[1] for c in codes(sentence, "policy")] == [
        "    cells = [c for c in [CENTRE] if board[c] == EMPTY]\n    if cells:\n        return choice(cells)"]


@pytest.mark.parametrize(("one", "other"), [
    ("Block your opponent's two in a row.", "Stop your rival's threat."),
    ("Create a fork.", "Set up a double threat."),
    ("Play an edge.", "Take a side square."),
    ("Complete your line.", "Finish your own row."),
    ("A winning move earns +2.", "A victory earns plus two."),
])
def test_the_lexicon_is_general_english_for_the_game(one, other):
    kind = "reward" if "earns" in one else "policy"
    assert [c.split("\n", 1)[1] for c in codes(one, kind)] == [c.split("\n", 1)[1] for c in codes(other, kind)] != []


def test_order_words_rank_and_before_orders():
    ranked = codes("Here is the order. First, block the opponent's two in a row. Second, complete your line. "
                   "Last, play an edge.", "policy")[0]
    assert ranked.index("PRIORITY = 1") < ranked.index("opponent(player)") < ranked.index("PRIORITY = 2")
    assert "PRIORITY = 100" in ranked.split("def ")[-1] and "EDGES" in ranked.split("def ")[-1]
    before = codes("Blocking comes before winning.", "policy")[0]
    assert before.index("opponent(player)") < before.index("winning_cells(board, player)")
    # the book's order becomes the play: blocking first blocks where both apply
    assert move(WIN_AND_THREAT, instantiated("policy", read("Blocking comes before winning.", "policy"))) == 5
    assert move(WIN_AND_THREAT, instantiated("policy", read("Winning comes before blocking.", "policy"))) == 2


def test_a_sentence_it_cannot_read_gives_nothing_and_is_counted():
    text = ("In 1952 a program on the EDSAC computer played the game. Take the centre. "
            "The club meets on Thursdays.")
    reading = reader.read(text, GRAMMAR)
    assert len(reading.sentences) == 3 and len(reading.read) == 1
    assert reading.unread == ["In 1952 a program on the EDSAC computer played the game.",
                              "The club meets on Thursdays."]


def test_the_contrarian_book_teaches_other_knowledge():
    shipped = D.book_path().read_text()
    contrarian = (ROOT / "envs/tictactoe/ablation/contrarian.md").read_text()
    for kind in ("policy", "reward"):
        assert set(codes(shipped, kind)) != set(codes(contrarian, kind))
    centre = {move(EMPTY, instantiated("policy", read(contrarian, "policy")), seed) for seed in range(20)}
    assert 4 not in centre and centre <= {1, 3, 5, 7}          # "Never take the centre. Always play an edge first."


# ---------------------------------------------------------------- understanding roles

def test_extract_knowledge_none_and_more():
    text = "On an empty board, take the centre. The centre lies on four lines."
    a = ask("extract", ExtractAnswer, "policy", text=text)
    assert a.status == "knowledge" and len(a.snippets) == 1 and "len(empty_cells(board)) == 9" in a.snippets[0].code
    assert ask("extract", ExtractAnswer, "reward", text=text).status == "none"
    history = "In 1952 a program on the EDSAC computer in Cambridge played the game on a screen."
    assert ask("extract", ExtractAnswer, "policy", text=history).status == "none"
    assert ask("extract", ExtractAnswer, "reward", text="The scores are given as follows:").status == "more"
    joined = "The scores are given as follows:\n\nA winning move earns +2. Blocking earns +1."
    got = ask("extract", ExtractAnswer, "reward", text=joined)
    assert got.status == "knowledge" and "return 2" in got.snippets[0].code and "return 1" in got.snippets[0].code


def test_aggregate_merges_bodies_once_each_and_keeps_ranks():
    pieces = read("Take the centre.", "policy") * 2 + read("First, complete your line.", "policy") + \
        read("Block the opponent's two in a row.", "policy")
    a = ask("aggregate", AggregateAnswer, "policy", pieces=pieces)
    assert len(a.snippets) == 1
    code = a.snippets[0].code
    assert code.count("[CENTRE]") == 1 and code.index("PRIORITY = 1") < code.index("winning_cells(board, player)")
    assert code.index("winning_cells(board, player)") < code.index("[CENTRE]")   # the ranked rule first
    assert move(WIN_AND_THREAT, [{"title": "m", "code": code}]) == 2


def test_scope_describes_each_piece_from_its_code():
    pieces = [dict(p, index=i) for i, p in enumerate(read("Block the opponent's two in a row. Take a corner.",
                                                          "policy"))]
    a = ask("scope", ScopeAnswer, "policy", pieces=pieces)
    assert [s.index for s in a.scopes] == [0]
    assert "opponent's two in a line" in a.scopes[0].description and "corners" in a.scopes[0].description


def test_instantiate_keeps_the_retrieved_order_within_a_rank():
    pieces = read("Take a corner.", "policy") + read("Take the centre.", "policy")
    code = instantiated("policy", pieces)
    assert code.index("CORNERS") < code.index("[CENTRE]") and "def policy(board, player)" in code
    assert move(EMPTY, code) in game.CORNERS
    assert move(EMPTY, instantiated("policy", pieces[::-1])) == 4


# ---------------------------------------------------------------- rehearsing roles

def test_policy_without_knowledge_plays_uniformly():
    counts = Counter(ask("policy", PolicyAnswer, "policy", seed=s, sim=SimSettings(), knowledge="",
                         **{k: v for k, v in sections(EMPTY, "").items() if k != "knowledge"}).action
                     for s in range(1800))
    assert set(counts) <= set(range(9)) | {9}
    legal = [counts[c] for c in range(9)]
    assert min(legal) > 150 and max(legal) < 250          # 200 expected each; no cell favoured


def test_policy_random_rate_and_illegal_answers():
    centre = read("Take the centre.", "policy")
    default = [ask("policy", PolicyAnswer, "policy", seed=s, sim=SimSettings(illegal_action_rate=0.0),
                   **sections(EMPTY, centre)).action for s in range(400)]
    assert 0.7 < default.count(4) / 400 < 0.92             # 0.8 + 0.2/9 expected
    always = SimSettings(illegal_action_rate=1.0)
    s = {"board": [1, 2, 0, 0, 0, 0, 0, 0, 0], "player_turn": 1}
    assert ask("policy", PolicyAnswer, "policy", sim=always, **sections(s, "")).action in (0, 1)
    again = ask("policy", PolicyAnswer, "policy", sim=always, feedback="action 0 is not legal", **sections(s, ""))
    assert again.action in D.legal_actions(s)


def dynamics(state, action, knowledge, seed=0, sim=STRICT):
    return ask("dynamics", DynamicsAnswer, "dynamics", seed=seed, sim=sim, knowledge=knowledge, action=action,
               observation=D.state_text(state))


def test_the_opponent_replies_only_as_the_dynamics_knowledge_says():
    s = {"board": [1, 0, 0, 0, 0, 0, 2, 2, 0], "player_turn": 1}   # O threatens 8; X plays 4
    careful = read("A careful opponent will always complete their own line.", "dynamics")
    for seed in range(10):
        assert dynamics(s, 4, careful, seed).next_state["board"][8] == 2
    replies = Counter()
    for seed in range(80):
        nxt = dynamics(s, 4, "", seed).next_state["board"]
        replies[next(i for i in range(9) if s["board"][i] == 0 and nxt[i] == 2)] += 1
    assert len(replies) == 5 and max(replies.values()) < 30     # no knowledge: any empty cell
    never = read("Opponents never block your lines.", "dynamics")
    threat = {"board": [1, 0, 0, 2, 0, 0, 0, 0, 0], "player_turn": 1}   # X plays 1: X threatens 2
    assert all(dynamics(threat, 1, never, seed).next_state["board"][2] == 0 for seed in range(30))


def test_the_end_of_the_game_comes_from_the_book():
    s = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}
    rules = read("Three in a row wins the game.", "dynamics")
    won = dynamics(s, 2, rules)
    assert won.terminal and won.next_state["board"] == [1, 1, 1, 2, 2, 0, 0, 0, 0]
    unaware = dynamics(s, 2, "")
    assert not unaware.terminal and unaware.next_state["board"].count(2) == 3   # the reply comes anyway
    full = {"board": [1, 2, 1, 1, 2, 2, 2, 1, 0], "player_turn": 1}
    assert dynamics(full, 8, "").terminal                                      # nobody can move on a full board


def reward(state, action, knowledge, next_board=None, sim=STRICT) -> float:
    nxt = {"board": next_board or game.place(tuple(state["board"]), action, state["player_turn"]),
           "player_turn": state["player_turn"]}
    return ask("reward", RewardAnswer, "reward", sim=sim, knowledge=knowledge, observation=D.state_text(state), action=action, next_observation=D.state_text({"board": list(nxt["board"]), "player_turn": 1})).reward


def test_the_reward_comes_from_the_reward_knowledge_not_from_a_solver():
    blunder = {"board": [1, 0, 0, 0, 0, 0, 0, 0, 0], "player_turn": 2}    # O on an edge loses by force
    assert game.move_values(tuple(blunder["board"]), 2)[1] == -1 and game.move_values(tuple(blunder["board"]), 2)[4] == 0
    assert reward(blunder, 1, "") == reward(blunder, 4, "") == 0            # no reward knowledge: no reward
    scores = read("A winning move earns +2. A move that blocks the opponent's two in a row earns +1. "
                  "A move that fails to block scores -1.", "reward")
    assert reward(blunder, 1, scores) == reward(blunder, 4, scores) == 0    # nothing the knowledge scores
    assert reward(WIN_AND_THREAT, 2, scores) == 2 and reward(WIN_AND_THREAT, 5, scores) == 1
    assert reward(WIN_AND_THREAT, 8, scores) == -1
    forks = read("A move that leaves the opponent a fork scores -2.", "reward")
    assert reward(blunder, 1, forks) == reward(blunder, 4, forks) == 0    # no fork one move ahead
    trap = {"board": [1, 0, 0, 0, 2, 0, 0, 0, 1], "player_turn": 2}       # O in a corner lets X fork at 6
    assert reward(trap, 2, forks) == -2 and reward(trap, 2, scores) == 0
    assert reward(WIN_AND_THREAT, 2, scores, sim=SimSettings(reward_error_rate=1.0, covered_error_scale=1.0)) != 2


def test_llm_agent_has_no_book_and_llm_rag_reads_the_passages_it_is_given():
    agent = Counter(ask("agent", AgentAnswer, seed=s, observation=D.state_text(WIN_AND_THREAT), legal_actions=D.legal_actions(WIN_AND_THREAT)).action
                    for s in range(100))
    assert len(agent) == 5                                         # no knowledge: any legal cell
    passages = [{"text": "If you have two in a row, complete the line and win."}]
    rag = {ask("agent", AgentAnswer, seed=s, knowledge=passages, observation=D.state_text(WIN_AND_THREAT), legal_actions=D.legal_actions(WIN_AND_THREAT)).action for s in range(20)}
    assert rag == {2}


def test_book_role_and_same_request_same_answer():
    traj = [{"actions": [4, 0, 8, 2, 1, 7, 6, 3, 5], "outcome": "draw"}]
    b = ask("book", BookAnswer, trajectories=traj)
    assert len(b.paragraphs) == 1 and "the centre (cell 4)" in b.paragraphs[0] and "draw" in b.paragraphs[0]
    one = ask("policy", PolicyAnswer, "policy", seed=7, sim=SimSettings(), **sections(EMPTY, ""))
    two = ask("policy", PolicyAnswer, "policy", seed=7, sim=SimSettings(), **sections(EMPTY, ""))
    assert one == two


def _raw(role, kind, seed, sim, **sections):
    messages = build(role, D.sim_info, kind, **{k: v if isinstance(v, str) else json.dumps(v)
                                                for k, v in sections.items()})
    return R.respond(parse_request(messages), random.Random(seed), sim)


def test_errors_fall_where_the_knowledge_leaves_the_answer_open_and_are_named():
    """At covered_error_scale 0 a model never errs where its knowledge decides the answer, and errs at the full
    rate where the knowledge leaves it open; every injected error is named in sim_fault."""
    sim = SimSettings(policy_random_rate=0.0, illegal_action_rate=0.0, dynamics_error_rate=1.0,
                      reward_error_rate=1.0, covered_error_scale=0.0)
    threat = {"board": [1, 0, 0, 2, 2, 0, 1, 0, 0], "player_turn": 1}     # X must block at 5; O then ...
    blocks = json.dumps(read("The opponent always completes their own line when they can, otherwise "
                             "blocks yours.", "dynamics"))
    anywhere = json.dumps(read("A beginner answers anywhere.", "dynamics"))
    quiet = {"board": [1, 0, 0, 0, 2, 0, 0, 0, 0], "player_turn": 1}
    decided = [_raw("dynamics", "dynamics", s, sim, knowledge=blocks, observation=D.state_text(threat),
                    action=8) for s in range(20)]
    assert all("sim_fault" not in a for a in decided)              # the reply is the knowledge's: no slip
    for knowledge in (anywhere, ""):                                # a free pick, or nothing said: the model invents
        open_ = [_raw("dynamics", "dynamics", s, sim, knowledge=knowledge, observation=D.state_text(quiet),
                      action=2) for s in range(20)]
        wrong = [a for a in open_ if a.get("sim_fault") == "state"]
        assert len(wrong) >= 12
        for a in wrong:
            with pytest.raises(InvalidState):
                D.check_next_state(quiet, 2, a["next_state"])
    scores = json.dumps(read("A winning move earns +2.", "reward"))
    win = {"board": [1, 1, 0, 2, 2, 0, 0, 0, 0], "player_turn": 1}
    told = _raw("reward", "reward", 0, sim, knowledge=scores, observation=D.state_text(win), action=2,
                next_observation=D.state_text({"board": [1, 1, 1, 2, 2, 0, 0, 0, 0], "player_turn": 1}))
    assert told["reward"] == 2 and "sim_fault" not in told
    untold = _raw("reward", "reward", 0, sim, knowledge="", observation=D.state_text(win), action=2,
                  next_observation=D.state_text({"board": [1, 1, 1, 2, 2, 0, 0, 0, 0], "player_turn": 1}))
    assert untold["reward"] != 0 and untold["sim_fault"] == "reward"
