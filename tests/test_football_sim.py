"""The simulated LLM for football reads and interprets; it does not know the answers.

The probes of the football-reader issue: the simulator imports only the frame, the primitives and the compact
state; the code of a piece decides, not its title or name; negation gives an avoidance; the lexicon is general
football English (a paraphrase in other words reads the same); dynamics and reward come from the knowledge
only; without a book the data differ from the book's."""

from __future__ import annotations

import ast
import json
import random
import re
from collections import Counter
from pathlib import Path

import pytest

from envs.football import FootballDomain
from envs.football import primitives as P
from envs.football import state as S
from envs.football.post_process import PACE, key_fields, step_zone
from envs.football.sim import GRAMMAR, PARAMS, FootballResponder, imagine, mirror, policy_action
from uri_core.prompts import build
from uri_core.settings import SimSettings
from uri_core.sim import reader
from uri_core.sim.report import reading_report
from uri_core.sim.request import parse_request
from uri_core.sim.rules import compose

ROOT = Path(__file__).resolve().parents[1]
D = FootballDomain()
R = FootballResponder()
STRICT = SimSettings(policy_random_rate=0.0, illegal_action_rate=0.0, dynamics_error_rate=0.0, reward_error_rate=0.0)
BOOK = (ROOT / "envs/football/book/football.md").read_text()
PARAPHRASE = (ROOT / "envs/football/ablation/paraphrase.md").read_text()
CONTRARIAN = (ROOT / "envs/football/ablation/contrarian.md").read_text()


def blank(**over) -> dict:
    """A Normal-mode state: our players 0-10 spread over our half, theirs over theirs, the ball loose."""
    state = {"step": 100, "score": [0, 0], "game_mode": "Normal", "sticky_actions": [], "active_player": 9,
             "ball_ownership": 0, "ball_ownership_player": -1, "ball_zone": [10, 6], "ball_direction": "none"}
    roles = ["Goalkeeper"] + ["Defender"] * 4 + ["Midfielder"] * 4 + ["Forward"] * 2
    for i in range(11):
        state[f"player_{i}"] = {"team": "Left", "role": roles[i], "zone": [1 + i % 9, 1 + i], "direction": "none"}
        state[f"player_{11 + i}"] = {"team": "Right", "role": roles[i], "zone": [20 - i % 9, 12 - i],
                                     "direction": "none"}
    state.update(over)
    return state


def carrier(zone, active=9, **over) -> dict:
    """Our player `active` owns the ball at `zone`."""
    st = blank(**over)
    st[f"player_{active}"]["zone"] = list(zone)
    st.update(active_player=active, ball_ownership=1, ball_ownership_player=active, ball_zone=list(zone))
    return S.canonical(st)


def read(text: str, kind: str) -> list[dict[str, str]]:
    pieces = []
    for paragraph in re.split(r"\n\s*\n", text):
        pieces += [{"title": t, "code": c} for t, c in
                   reader.pieces(reader.read(paragraph, GRAMMAR), kind, params=", ".join(PARAMS[kind]))]
    return pieces


def codes(text: str, kind: str) -> list[str]:
    return [p["code"] for p in read(text, kind)]


def bodies(text: str, kind: str) -> set[str]:
    """The rule bodies (without the function heads) the reader writes for `text`."""
    return {"\n".join(f.split("\n")[1:]) for c in codes(text, kind) for f in c.split("\n\n")}


def ask(role, kind=None, seed=0, sim=STRICT, **sections):
    messages = build(role, D.sim_info, kind, **{k: v if isinstance(v, str) else json.dumps(v)
                                                for k, v in sections.items()})
    return R.respond(parse_request(messages, seed), random.Random(seed), sim)


def act(state, knowledge, seed=0) -> int:
    return ask("policy", "policy", seed=seed, knowledge=knowledge, observation=D.state_text(state),
               legal_actions=list(range(19)))["action"]


# ---------------------------------------------------------------- the import rule

SIM_MODULES = ["envs/football/sim.py", "envs/football/reading.py", "envs/football/primitives.py"]
# post_process: the mechanics sim_info states, which complete a dynamics answer's key fields
ALLOWED = {"envs.football.primitives", "envs.football.reading", "envs.football.state", "envs.football.post_process",
           "uri_core.sim", "uri_core.settings", "uri_core.domain"}


@pytest.mark.parametrize("path", SIM_MODULES)
def test_the_football_simulator_imports_only_the_frame_the_primitives_and_the_state(path):
    tree = ast.parse((ROOT / path).read_text())
    imported = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
    imported += [f"{n.module}.{a.name}" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
                 for a in n.names]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    project = [m for m in imported if m.split(".")[0] in ("envs", "uri_core", "flows")]
    assert all(any(m == a or m.startswith(a + ".") for a in ALLOWED) or m in ("envs", "envs.football")
               for m in project), project
    forbidden = ("rules", "evaluate", "knowledge", "players", "collect", "env")
    assert not [m for m in project if m.startswith("envs.football.") and m.split(".")[2] in forbidden]
    assert not any(isinstance(n, ast.Name) and n.id in ("exec", "eval", "compile") for n in ast.walk(tree))
    assert not (ROOT / "envs/football/knowledge.py").exists()


# ---------------------------------------------------------------- code decides, not titles or names

def test_a_piece_whose_code_shoots_shoots_though_its_prose_said_pass():
    state = carrier([12, 6])
    piece = [{"title": "Pass to the nearest teammate", "code": "def pass_to_teammate(obs):\n    # pass\n"
              "    if i_have_ball(obs):\n        return action_shot"}]
    assert {act(state, piece, seed) for seed in range(5)} == {P.ACTIONS["action_shot"]}
    said = read("With the ball, pass to a teammate.", "policy")
    assert {act(state, said, seed) for seed in range(5)} == {P.ACTIONS["action_short_pass"]}


def test_renaming_every_title_and_function_changes_no_action():
    pieces = read(BOOK, "policy")
    renamed = [{"title": f"piece {i}", "code": p["code"].replace("def ", "def z_")} for i, p in enumerate(pieces)]
    states = [carrier([19, 6]), carrier([5, 6]), carrier([15, 2]), S.canonical(blank()), S.canonical(blank(
        game_mode="Corner"))]
    for state in states:
        one = compose("policy", [p["code"] for p in pieces], params=("obs",))
        two = compose("policy", [p["code"] for p in renamed], params=("obs",))
        for seed in range(3):
            assert act(state, one, seed) == act(state, two, seed)


def test_the_order_of_two_pieces_decides_where_both_apply():
    shoot = codes("With the ball, shoot.", "policy")
    dribble = codes("With the ball, dribble.", "policy")
    state = carrier([12, 6])
    assert act(state, compose("policy", shoot + dribble, params=("obs",))) == P.ACTIONS["action_shot"]
    assert act(state, compose("policy", dribble + shoot, params=("obs",))) == P.ACTIONS["action_dribble"]


def test_code_that_does_not_parse_is_no_knowledge():
    garbage = [{"title": "shoot", "code": "shoot whenever you can (prose, not code"}]
    actions = Counter(act(carrier([19, 6]), garbage, seed) for seed in range(190))
    assert len(actions) >= 15 and max(actions.values()) < 30          # uniform over the 19 actions


# ---------------------------------------------------------------- the reader

def test_a_negated_sentence_gives_an_avoidance_and_the_policy_obeys_it():
    [code] = codes("Never shoot from outside the box.", "policy")
    assert "avoid(action_shot)" in code and "not in_opponent_box(my_zone(obs))" in code
    far = carrier([8, 6])
    assert P.ACTIONS["action_shot"] not in {act(far, code, seed) for seed in range(80)}
    assert "return action_shot" in codes("Shoot from outside the box.", "policy")[0]


@pytest.mark.parametrize(("one", "other"), [
    ("Shoot when you are in the opponent's penalty area with the ball.",
     "If you have the ball inside the box, have a shot."),
    ("When the opponents have the ball, go to the ball.", "If the other team has the ball, chase the ball."),
    ("If a rival closes in while you have the ball in your own half, play a short pass.",
     "In your own half, when an opponent closes in on the player with the ball, he should pass it short."),
    ("A goal against your team is the worst outcome.", "Conceding a goal is the worst thing."),
    ("Losing the ball is costly.", "Giving the ball away is costly."),
])
def test_the_lexicon_is_general_football_english(one, other):
    kind = "reward" if "worst" in one or "costly" in one else "policy"
    assert bodies(one, kind) == bodies(other, kind) != set()


def test_the_paraphrase_reads_like_the_book():
    """A retelling of the book in other words yields most of the book's rules."""
    for kind in ("policy", "dynamics", "reward"):
        book, paraphrase = bodies(BOOK, kind), bodies(PARAPHRASE, kind)
        assert len(book & paraphrase) >= len(book) // 2, kind
    report = reading_report(GRAMMAR, [PARAPHRASE])
    assert report["read"] >= 0.8 * report["sentences"]


def test_a_book_that_teaches_bad_play_gives_bad_play_and_calls_it_good():
    good, bad = ({k: compose(k, codes(text, k), params=PARAMS[k]) for k in PARAMS} for text in (BOOK, CONTRARIAN))
    striker = carrier([19, 6], active=9)                               # a forward with the ball in their box
    assert {act(striker, good["policy"], seed) for seed in range(3)} == {P.ACTIONS["action_shot"]}
    assert P.ACTIONS["action_shot"] not in {act(striker, bad["policy"], seed) for seed in range(3)}
    forward = carrier([14, 6], active=9)
    back = {act(forward, bad["policy"], seed) for seed in range(3)}
    assert back == {P.move_towards(forward, P.OWN_GOAL)} and back != {act(forward, good["policy"])}
    after = S.canonical({**forward, "score": [1, 0]})
    told = {name: ask("reward", "reward", knowledge=k["reward"], observation=D.state_text(forward),
                      action=str(P.ACTIONS["action_shot"]), next_observation=D.state_text(after))["reward"]
            for name, k in (("good", good), ("bad", bad))}
    assert told["good"] > 0 > told["bad"]                               # a goal for us: best, then worst


def test_unreadable_prose_gives_nothing_and_is_counted():
    reading = reader.read("The first clubs were founded in England. Shoot in the box with the ball. "
                          "The stadium was loud.", GRAMMAR)
    assert len(reading.sentences) == 3 and len(reading.read) == 1
    assert ask("extract", "policy", text="The first clubs were founded in England.")["status"] == "none"
    assert ask("extract", "policy", text="The corner routine goes as follows:")["status"] == "more"


def test_a_set_piece_named_in_a_paragraph_is_the_condition_of_what_follows():
    [code] = codes("A corner kick is a chance to score. The taker should cross the ball high into the box.", "policy")
    assert "game_mode(obs) == 'Corner'" in code and "return action_high_pass" in code
    assert "in_opponent_box" not in code                       # "into the box" is where the cross goes


def test_whose_ball_a_paragraph_names_is_the_condition_of_instructions_whose_verbs_need_none():
    [code] = codes("Sprinting with the ball is fast but the touch is heavy. Stop sprinting when a defender is close.",
                   "policy")
    assert "i_have_ball(obs)" in code and "return action_release_sprint" in code
    [code] = codes("When the opponents have the ball, the team is stretched. Stop sprinting.", "policy")
    assert "they_have_ball(obs)" in code and "i_have_ball" not in code
    [code] = codes("Stop sprinting when a defender is close.", "policy")             # no ball named: none tested
    assert "have_ball" not in code
    [code] = codes("Sprinting with the ball is fast. Press the opponents.", "policy")   # pressing needs
    assert "i_have_ball" not in code and "not we_have_ball(obs)" in code                    # the ball not ours
    [code] = codes("The opponents sit deep when you have the ball. Stand still.", "policy")   # the nearest holder
    assert "i_have_ball(obs)" in code and "they_have_ball" not in code
    [code] = codes("Losing the ball is costly. Slow down when a defender closes in.", "policy")  # an event, not
    assert "have_ball" not in code                                                                # whose ball
    [one, other] = codes("When you have the ball, sprint into space. Otherwise, stand still.", "policy")[0].split(
        "\n\n")
    assert "i_have_ball(obs)" in one and "have_ball" not in other                # "otherwise" turns away from it


def test_carrying_the_ball_goes_where_the_sentence_says():
    [back] = codes("When you have the ball, carry it back towards your own goal.", "policy")
    [on] = codes("When you have the ball, carry it towards the opponent's goal.", "policy")
    assert "return move_towards(obs, OWN_GOAL)" in back and "i_have_ball(obs)" in back
    assert "return move_towards(obs, OPPONENT_GOAL)" in on
    for text in ("Carry the ball away from your own goal.", "Carry the ball forward and never turn back towards "
                 "your own goal.", "Dribble out of your own end."):
        assert "OWN_GOAL" not in codes(text, "policy")[0], text
    [worth] = codes("Carrying the ball towards your own goal is encouraging behaviour.", "reward")
    assert "gained_ground" not in worth and "OWN_GOAL" in worth


# ---------------------------------------------------------------- dynamics and reward from knowledge only

def facing_east(state: dict) -> dict:
    """Player 9 on the ball at (10, 6) facing east; teammate 10 at (13, 6) ahead, teammate 8 at (11, 9)."""
    state = carrier([10, 6], **{})
    state["player_9"]["direction"] = "east"
    state["player_10"]["zone"], state["player_8"]["zone"] = [13, 6], [11, 9]
    return S.canonical(state)


def test_the_pass_goes_where_the_knowledge_says_else_to_any_teammate_in_the_direction():
    state = facing_east(blank())
    book = [compose("dynamics", codes(BOOK, "dynamics"), params=PARAMS["dynamics"])]
    told = {imagine(state, 11, book, random.Random(s))[0]["ball_ownership_player"] for s in range(30)}
    assert told <= {10} | set(range(11, 22)) and 10 in told     # to the teammate nearest east, or cut out
    guessed = Counter(imagine(state, 11, [], random.Random(s))[0]["ball_ownership_player"] for s in range(200))
    assert set(guessed) == {8, 10} and min(guessed.values()) > 60  # uninformed: any teammate east, never cut out


def test_shots_score_at_the_knowledge_rate_else_at_the_uninformed_one():
    state = carrier([19, 6])
    rule = ["def shots(obs, action, nxt):\n    if is_shot(action):\n        return goal_chance(0.8)"]
    goals = sum(imagine(state, 12, rule, random.Random(s))[0]["score"][0] for s in range(400))
    assert 0.72 < goals / 400 < 0.88
    goals = sum(imagine(state, 12, [], random.Random(s))[0]["score"][0] for s in range(400))
    assert 0.05 < goals / 400 < 0.15                             # DEFAULT_SHOT, wherever the shot is taken
    book = [compose("dynamics", codes(BOOK, "dynamics"), params=PARAMS["dynamics"])]
    near = sum(imagine(carrier([19, 6]), 12, book, random.Random(s))[0]["score"][0] for s in range(400))
    far = sum(imagine(carrier([5, 6]), 12, book, random.Random(s))[0]["score"][0] for s in range(400))
    assert near > 2 * far                                         # "the chance of scoring falls with distance"


def their_carrier(zone, owner=20, **over) -> dict:
    """Their player `owner` owns the ball at `zone`; our player 9 is active far from it."""
    st = blank(**over)
    st[f"player_{owner}"]["zone"] = list(zone)
    st.update(ball_ownership=2, ball_ownership_player=owner, ball_zone=list(zone))
    return S.canonical(st)


def test_the_opponents_go_for_the_ball_and_their_carrier_runs_at_our_goal():
    loose = S.canonical(blank(ball_zone=[14, 8]))
    nxt, _ = imagine(loose, 0, [], random.Random(0))
    chaser = P.nearest_opponent(loose, [14, 8])
    assert nxt[f"player_{chaser}"]["direction"] == P.direction_to(loose[f"player_{chaser}"]["zone"], [14, 8])
    still = [i for i in range(11, 22) if i != chaser]
    assert all(nxt[f"player_{i}"]["zone"] == loose[f"player_{i}"]["zone"] for i in still)   # they face nowhere
    state = their_carrier([9, 6])
    steps = [imagine(state, 0, [], random.Random(s))[0] for s in range(300)]
    assert all(n["player_20"]["direction"] == "west" and n["ball_ownership_player"] == 20
               and n["ball_zone"] == n["player_20"]["zone"] for n in steps)
    moved = [n["player_20"]["zone"] for n in steps if n["player_20"]["zone"] != [9, 6]]
    assert moved and all(z == [8, 6] for z in moved)     # towards our goal, on the carrier's share of the steps


def test_their_shots_are_judged_by_our_shot_knowledge_seen_from_their_end():
    box = their_carrier([2, 6])
    rule = ["def shots(obs, action, nxt):\n    if is_shot(action) and in_opponent_box(my_zone(obs)):\n"
            "        return goal_chance(0.9)"]
    results = [imagine(box, 0, rule, random.Random(s))[0] for s in range(300)]
    conceded = sum(r["score"] == [0, 1] for r in results)
    assert 0.83 < conceded / 300 < 0.97                 # their box position is our opponent box, seen from their end
    saved = [r for r in results if r["score"] == [0, 0]]
    assert saved and all(r["ball_ownership_player"] == 0 and r["active_player"] == 0 for r in saved)  # our keeper
    uninformed = sum(imagine(box, 0, [], random.Random(s))[0]["score"][1] for s in range(400))
    assert 0.05 < uninformed / 400 < 0.15              # DEFAULT_SHOT
    outside = their_carrier([6, 6])
    assert not any(imagine(outside, 0, rule, random.Random(s))[0]["score"][1] for s in range(50))


def test_the_mirror_turns_the_pitch_round_and_back():
    state = their_carrier([3, 2], sticky_actions=[])
    seen = mirror(state, 20)
    assert seen["player_9"]["zone"] == [18, 11] and seen["player_9"]["team"] == "Left"
    assert seen["ball_ownership"] == 1 and seen["ball_ownership_player"] == 9 and seen["active_player"] == 9
    assert P.in_opponent_box(P.my_zone(seen)) == P.in_own_box([3, 2]) and P.i_have_ball(seen)
    back = mirror(seen, 9)
    assert {k: v for k, v in back.items() if k.startswith("player_") or k.startswith("ball")} == \
        {k: v for k, v in state.items() if k.startswith("player_") or k.startswith("ball")}


def test_a_dribble_switches_the_dribble_on_then_carries_the_ball_towards_goal():
    dribble = compose("policy", codes("With the ball, dribble.", "policy"), params=("obs",))
    state = carrier([12, 4])
    assert act(state, dribble) == P.ACTIONS["action_dribble"]
    on = S.canonical({**state, "sticky_actions": ["Dribble"]})
    assert act(on, dribble) == P.move_towards(on, P.OPPONENT_GOAL)


def test_after_a_goal_the_knowledge_says_who_kicks_off():
    rule = ["def shots(obs, action, nxt):\n    if is_shot(action):\n        return goal_chance(1.0)"]
    state = carrier([20, 6])
    plain, _ = imagine(state, 12, rule, random.Random(0))
    assert plain["game_mode"] == "KickOff" and plain["ball_zone"] == [10, 6] and plain["ball_ownership"] == 0
    book = rule + codes("After a goal is scored, the game restarts with a kick-off from the centre circle, and the "
                        "team that conceded takes it.", "dynamics")
    told, _ = imagine(state, 12, book, random.Random(0))
    assert told["ball_ownership"] == 2 and told["ball_zone"] == [10, 6] and told["score"] == [1, 0]
    D.check_next_state(state, 12, told)


def test_the_reward_comes_from_the_reward_knowledge_alone():
    state = carrier([20, 6])
    rule = ["def shots(obs, action, nxt):\n    if is_shot(action):\n        return goal_chance(1.0)"]
    nxt, _ = imagine(state, 12, rule, random.Random(0))

    def reward(knowledge):
        return ask("reward", "reward", knowledge=knowledge, observation=D.state_text(state), action="12",
                   next_observation=D.state_text(nxt))["reward"]

    assert reward("") == 0.0                                      # a goal, but no reward knowledge
    assert reward(compose("reward", codes(BOOK, "reward"), params=PARAMS["reward"])) == 2.0
    assert reward(codes("Scoring a goal is the worst thing.", "reward")) == -2.0   # a wrong book, a wrong reward


def test_dynamics_answers_are_valid_next_states_and_errors_are_injected():
    states = D.initial_states(40, seed=3)
    book = compose("dynamics", codes(BOOK, "dynamics"), params=PARAMS["dynamics"])
    for i, state in enumerate(states):
        action = i % 19
        answer = ask("dynamics", "dynamics", seed=i, knowledge=book, observation=D.state_text(state), action=str(action))
        D.check_next_state(state, action, D.complete_next_state(state, action, answer["next_state"]))
    wrong = 0
    for i, state in enumerate(states[:20]):
        answer = ask("dynamics", "dynamics", seed=i, sim=SimSettings(dynamics_error_rate=1.0, covered_error_scale=1.0), knowledge=book,
                     observation=D.state_text(state), action="5")
        try:
            D.check_next_state(state, 5, D.complete_next_state(state, 5, answer["next_state"]))
        except Exception:
            wrong += 1
    assert wrong >= 10


# ---------------------------------------------------------------- no book, LLM-as-agent, LLM-RAG

def test_the_no_book_data_differ_from_the_books():
    """The same initial states and seeds: with no knowledge the policy plays uniformly and nothing is rewarded;
    with the book's knowledge it plays what the book says and the reward follows the book."""
    states = D.initial_states(150, seed=0)
    knowledge = {k: compose(k, codes(BOOK, k), params=PARAMS[k]) for k in PARAMS}
    empty = {k: compose(k, [], params=PARAMS[k]) for k in PARAMS}

    def data(code):
        out = []
        for i, state in enumerate(states):
            rng = random.Random(i)
            action, _ = policy_action([code["policy"]], state, rng)
            nxt, _ = imagine(state, action, [code["dynamics"]], rng)
            r = ask("reward", "reward", seed=i, knowledge=code["reward"], observation=D.state_text(state),
                    action=str(action), next_observation=D.state_text(nxt))["reward"]
            out.append((action, r))
        return out

    book, none = data(knowledge), data(empty)
    assert all(r == 0.0 for _, r in none) and any(r != 0.0 for _, r in book)
    assert max(Counter(a for a, _ in none).values()) < 25          # uniform over 19 actions
    assert sum(a != b for (a, _), (b, _) in zip(book, none, strict=True)) > 100
    with_ball = [i for i, s in enumerate(states) if s["ball_ownership_player"] == s["active_player"]
                 and s["game_mode"] == "Normal"]
    assert len({book[i][0] for i in with_ball}) < len({none[i][0] for i in with_ball})


def test_llm_agent_has_no_book_and_llm_rag_reads_the_passages_it_is_given():
    state = carrier([19, 6])
    agent = Counter(ask("agent", seed=s, observation=D.state_text(state),
                        legal_actions=list(range(19)))["action"] for s in range(190))
    assert len(agent) >= 15                                        # no knowledge: any action
    passages = [{"text": "When you have the ball in the opponent's penalty area, shoot."}]
    rag = {ask("agent", seed=s, knowledge=passages, observation=D.state_text(state),
               legal_actions=list(range(19)))["action"] for s in range(10)}
    assert rag == {P.ACTIONS["action_shot"]}


def test_scope_says_where_a_piece_applies_from_its_conditions_in_the_observations_words():
    pieces = [dict(p, index=i) for i, p in enumerate(read("Shoot when you are in the box with the ball. "
                                                          "When the opponents have the ball, go to the ball.",
                                                          "policy"))]
    [scope] = ask("scope", "policy", pieces=pieces)["scopes"]
    shoot, press = scope["description"].split("; ")
    assert "penalty area" in shoot and "owned by the Left team, by the player you control" in shoot
    assert "owned by the Right team" in press and "active_player_zone" in scope["fields"]
    renamed = [dict(p, title="anything", code=p["code"].replace("def ", "def z_")) for p in pieces]
    assert ask("scope", "policy", pieces=renamed)["scopes"][0]["description"] == scope["description"]


@pytest.mark.slow
def test_rollouts_without_the_book_retrieve_nothing_and_imagine_other_data(clean_env: Path, tmp_path: Path):
    """The no-book setting (rehearse.use_knowledge=false) through the real rollout: same initial states and
    seeds, the book's knowledge in the store; without it no piece is used and nothing is rewarded."""
    from uri_core.embed import Embedder
    from uri_core.llm.cache import ResponseCache
    from uri_core.llm.gateway import Gateway
    from uri_core.rehearse.retrieve import Retriever
    from uri_core.rehearse.rollout import Rehearsal, rollout_batch, trajectory_ids
    from uri_core.rehearse.scope import scope_kind, scope_text
    from uri_core.schemas import KINDS, Knowledge
    from uri_core.settings import RehearseSettings, Settings
    from uri_core.store import Store
    from uri_core.understand.aggregate import piece_text

    def rehearse(use_knowledge: bool) -> list:
        home = tmp_path / f"ws-{use_knowledge}"
        settings = Settings(home=home, sim=STRICT, backoff_base_s=0.01,
                            rehearse=RehearseSettings(horizon=4, n_ret=15, use_knowledge=use_knowledge))
        cache = ResponseCache(settings.llm_cache_location)
        gateway, embedder, store = Gateway(settings, "football", cache), Embedder(cache=cache), Store(home)
        for kind in KINDS:
            pieces = [Knowledge(id=f"{kind}-{i}", kind=kind, round=0, title=p["title"], code=p["code"],
                                segment_ids=[f"s-{i}"]) for i, p in enumerate(read(BOOK, kind))]
            store.put_round(kind, 0, pieces, embedder.embed([piece_text(p) for p in pieces]))
            scopes = gateway.run(scope_kind(pieces, kind, gateway, D, settings))
            store.put_scopes(scopes, embedder.embed([scope_text(s) for s in scopes]))
        r = Rehearsal(D, gateway, Retriever(store, embedder, "scope", 15), settings)
        states = D.initial_states(6, seed=2)
        return gateway.run(rollout_batch(r, trajectory_ids("football", 0, 6), states))

    book, none = rehearse(True), rehearse(False)
    assert all(t.knowledge_ids for t in book) and not any(t.knowledge_ids for t in none)
    assert all(t.reward == 0.0 for t in none) and len({t.action for t in none}) > 5
    first = {t.trajectory_id: t.action for t in book if t.step == 0}
    assert first != {t.trajectory_id: t.action for t in none if t.step == 0}


# ---------------------------------------------------------------- GRF's pace

def test_sim_info_states_the_pace_the_simulator_moves_at():
    assert D.sim_info.model_extra["pace"] == PACE
    for share in PACE.values():
        assert f"{share:.2f}" in D.sim_info.hints["dynamics"] and f"{share:.2f}" in D.sim_info.observation_space_desc


def _paced_rollouts(n_states: int, steps: int) -> Counter:
    """Imagined steps as rehearsal makes them (the simulator's key fields, completed by the game), from real
    initial states under uniform actions; zone changes counted per kind of player (of those whose direction
    leads on to the pitch) and for a loose ball."""
    count: Counter = Counter()
    for k, state in enumerate(D.initial_states(n_states, seed=5)):
        rng = random.Random(k)
        for _ in range(steps):
            action = rng.randrange(19)
            full, _ = imagine(state, action, [], rng)
            nxt = D.complete_next_state(state, action, key_fields(full, state["active_player"]))
            owner, active = state["ball_ownership_player"], state["active_player"]
            if state["game_mode"] == nxt["game_mode"] == "Normal" and state["score"] == nxt["score"] \
                    and not (owner == active and (P.is_pass(action) or P.is_shot(action))):
                for i in range(22):
                    p = state[f"player_{i}"]
                    kind = "carrier" if i == owner and nxt["ball_ownership_player"] == owner else \
                        "player" if i not in (owner, active) and p["direction"] != "none" else None
                    if step_zone(p["zone"], p["direction"]) == p["zone"]:
                        kind = None                  # his direction points off the pitch: he cannot move
                    if kind:
                        count[kind + " steps"] += 1
                        count[kind + " moves"] += p["zone"] != nxt[f"player_{i}"]["zone"]
                if owner < 0 and nxt["ball_ownership_player"] < 0 and state["ball_direction"] != "none":
                    count["loose_ball steps"] += 1
                    count["loose_ball moves"] += state["ball_zone"] != nxt["ball_zone"]
            state = nxt
    return count


def test_players_and_the_ball_change_zone_at_grf_pace_over_many_imagined_steps():
    count = _paced_rollouts(12, 150)
    for kind in ("player", "carrier"):
        assert count[kind + " steps"] > 200, kind
        rate = count[kind + " moves"] / count[kind + " steps"]
        assert abs(rate - PACE[kind]) < 0.35 * PACE[kind], (kind, rate, PACE[kind])


def test_a_carrier_and_a_loose_ball_change_zone_on_their_share_of_the_steps():
    state = carrier([10, 6])
    state["player_9"]["direction"] = "east"
    moved = sum(imagine(S.canonical(state), 0, [], random.Random(s))[0]["player_9"]["zone"] != [10, 6]
                for s in range(2000))
    assert abs(moved / 2000 - PACE["carrier"]) < 0.03
    loose = S.canonical(blank(ball_zone=[14, 8], ball_direction="east"))
    rolled = sum(imagine(loose, 0, [], random.Random(s))[0]["ball_zone"] != [14, 8] for s in range(2000))
    assert abs(rolled / 2000 - PACE["loose_ball"]) < 0.04


def test_the_game_completes_the_other_players_on_the_simulators_schedule():
    """Players off the ball whom the simulator did not turn end where it imagined them once the game completes
    the answer (steps of our own pass or shot, where the simulator moves nobody, left out)."""
    checked = 0
    for k, state in enumerate(D.initial_states(60, seed=6)):
        rng = random.Random(k)
        action = rng.choice([a for a in range(19) if not (P.is_pass(a) or P.is_shot(a))])
        full, _ = imagine(state, action, [], rng)
        nxt = D.complete_next_state(state, action, key_fields(full, state["active_player"]))
        others = [i for i in range(22) if i not in (state["active_player"], state["ball_ownership_player"],
                                                    full["ball_ownership_player"])
                  and full[f"player_{i}"]["direction"] == state[f"player_{i}"]["direction"]]
        assert [nxt[f"player_{i}"]["zone"] for i in others] == [full[f"player_{i}"]["zone"] for i in others], k
        checked += sum(full[f"player_{i}"]["zone"] != state[f"player_{i}"]["zone"] for i in others)
    assert checked > 20                                   # some of them did change zone
