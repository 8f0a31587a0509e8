"""Rehearsing: retrieval by scope and by plain vectors, re-asks of invalid actions and of rewards outside the
game's range, instantiations that never validate, and imaginary rollouts checked against the real Tic-Tac-Toe
game."""

from __future__ import annotations

import asyncio
import logging
import random
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from envs.tictactoe import game
from envs.tictactoe.env import TicTacToeEnv
from envs.tictactoe.observation import state_from_text
from envs.tictactoe.sim import GRAMMAR, TicTacToeResponder
from flows.rehearse import instantiate_failures, rollout_task
from uri_core.domain import Opponent, load_domain
from uri_core.embed import Embedder
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import Gateway
from uri_core.rehearse.retrieve import Retriever
from uri_core.rehearse.rollout import Rehearsal, rollout, rollout_batch, trajectory_ids
from uri_core.rehearse.scope import scope_kind, scope_text
from uri_core.rehearse.starts import start_states
from uri_core.schemas import KINDS, Knowledge, Transition
from uri_core.settings import RehearseSettings, Settings, SimSettings
from uri_core.sim import reader
from uri_core.sim.combined import WithCombinedRole
from uri_core.sim.engine import SimEngine
from uri_core.sim.request import SimRequest
from uri_core.store import Store
from uri_core.understand.aggregate import piece_text

D = load_domain("tictactoe")
EXACT = SimSettings(policy_random_rate=0.0, dynamics_error_rate=0.0, reward_error_rate=0.0, illegal_action_rate=0.0)
# what the store holds: each sentence read by the simulated reader into one piece
TEACHING = {"policy": ["First, complete your own line to win.", "Second, block the opponent's two in a row.",
                       "Third, create a fork.", "Fourth, take the centre.", "Fifth, take a corner.",
                       "Last, play an edge."],
            "dynamics": ["On a turn the player places one mark in an empty cell.", "The players take turns.",
                         "Three in a row wins the game.",
                         "If all nine cells are filled and nobody has three in a row, the game is a draw."],
            "reward": ["A winning move earns +2.", "A move that blocks the opponent's two in a row earns +1."]}


def knowledge(kind: str) -> list[Knowledge]:
    out = []
    for i, sentence in enumerate(TEACHING[kind]):
        (title, code), = reader.pieces(reader.read(sentence, GRAMMAR), kind)
        out.append(Knowledge(id=f"{kind}-{i}", kind=kind, round=0, title=title, code=code, segment_ids=[f"s-{i}"]))
    return out


def book_reward(board: tuple[int, ...], action: int) -> int:
    """The reward the two reward sentences above give X's move."""
    if action in game.winning_cells(board, game.X):
        return 2
    return 1 if action in game.winning_cells(board, game.O) else 0


@pytest.fixture
def workspace(clean_env: Path, tmp_path: Path) -> Path:
    return tmp_path / "ws"


def make(workspace: Path, sim: SimSettings = EXACT, scoped: bool = True, **over: Any) -> Rehearsal:
    """A rehearsal on a store holding the rules above, their scopes (from the simulated scope LLM) and vectors."""
    settings = Settings(home=workspace, sim=sim, backoff_base_s=0.01, **over)
    cache = ResponseCache(settings.llm_cache_location)
    gateway, embedder, store = Gateway(settings, "tictactoe", cache), Embedder(cache=cache), Store(workspace)
    for kind in KINDS:
        pieces = knowledge(kind)
        if store.last_round(kind) is None:
            store.put_round(kind, 0, pieces, embedder.embed([piece_text(p) for p in pieces]))
            if scoped:
                scopes = gateway.run(scope_kind(pieces, kind, gateway, D, settings))
                store.put_scopes(scopes, embedder.embed([scope_text(s) for s in scopes]))
    retriever = Retriever(store, embedder, settings.rehearse.retrieval, settings.rehearse.n_ret)
    return Rehearsal(D, gateway, retriever, settings)


# ---------------------------------------------------------------- retrieval

def test_scope_retrieval_returns_the_kind_asked_ranked_by_similarity(workspace: Path) -> None:
    r = make(workspace, rehearse=RehearseSettings(n_ret=4))
    store, embedder = r.retriever.store, r.retriever.embedder
    assert {s.knowledge_id for s in store.scopes("policy")} == {p.id for p in knowledge("policy")}
    block = next(s for s in store.scopes("policy") if s.knowledge_id == "policy-1")
    hits = store.scope_search(embedder.embed([scope_text(block)])[0], "policy", 4)
    assert len(hits) == 4 and all(s.kind == "policy" for s, _ in hits)
    sims = [sim for _, sim in hits]
    assert sims == sorted(sims, reverse=True)
    assert hits[0][0].id == block.id and sims[0] == pytest.approx(1.0, abs=1e-4)
    state = {"board": [2, 2, 0, 1, 0, 0, 1, 0, 0], "player_turn": 1}
    text = D.state_text(state)
    for kind in KINDS:
        pieces = r.retriever.retrieve(text, kind)
        expected = [s.knowledge_id for s, _ in store.scope_search(embedder.embed([text])[0], kind, 4)]
        assert [p.id for p in pieces] == list(dict.fromkeys(expected))
        assert pieces and all(p.kind == kind for p in pieces) and len(pieces) <= 4


def test_plain_vector_retrieval_ranks_pieces_by_their_own_text(workspace: Path) -> None:
    r = make(workspace, scoped=False, rehearse=RehearseSettings(retrieval="vector", n_ret=3))
    target = knowledge("dynamics")[2]
    pieces = r.retriever.retrieve(piece_text(target), "dynamics")
    assert [p.id for p in pieces][0] == target.id and len(pieces) == 3
    assert all(p.kind == "dynamics" for p in pieces)
    assert r.retriever.store.scopes() == []  # no scope was needed
    with pytest.raises(ValueError, match="unknown retrieval mode"):
        Retriever(r.retriever.store, r.retriever.embedder, mode="bm25")


def test_states_retrieved_together_share_one_embedding_call_and_one_vector_query(workspace: Path) -> None:
    r = make(workspace, rehearse=RehearseSettings(n_ret=4))
    store, embedder = r.retriever.store, r.retriever.embedder
    states = [{"board": [1 if i == c else 0 for i in range(9)], "player_turn": 2} for c in range(5)]
    texts = [D.state_text(s) for s in states]
    seen: dict[str, list[int]] = {"embed": [], "search": []}
    real_embed, real_search = embedder.embed, store.scope_search_many

    def embed(batch):
        seen["embed"].append(len(batch))
        return real_embed(batch)

    def search(vectors, kind, limit):
        seen["search"].append(len(vectors))
        return real_search(vectors, kind, limit)

    embedder.embed, store.scope_search_many = embed, search

    async def together():
        return await asyncio.gather(*(r.retriever.aretrieve(t, "policy") for t in [*texts, texts[0]]))

    got = r.gateway.run(together())
    assert seen == {"embed": [5], "search": [5]}
    for text, pieces in zip([*texts, texts[0]], got, strict=True):  # each as a query of its own gives
        expected = [s.knowledge_id for s, _ in store.scope_search(real_embed([text])[0], "policy", 4)]
        assert [p.id for p in pieces] == list(dict.fromkeys(expected))


# ---------------------------------------------------------------- invalid actions

class AlwaysIllegal(TicTacToeResponder):
    def _policy(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, _ = game.parse_state(state_from_text(request.sections["observation"]))
        taken = [i for i, v in enumerate(board) if v] or [9]
        return {"thought": "I insist.", "action": taken[0]}


def rehearse_usage(r: Rehearsal, role: str) -> dict[str, int]:
    return next(u for u in r.gateway.usage() if u["stage"] == "rehearse" and u["role"] == role)


def test_illegal_action_is_reasked_and_then_flagged(workspace: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: AlwaysIllegal())
    r = make(workspace, max_reasks=2)
    out = r.gateway.run(rollout(r, "t-illegal", D.initial_states(1, 0)[0]))
    assert len(out) == 1  # nothing sound follows an illegal move: the trajectory ends there
    t = out[0]
    assert t.action == 9 and not t.action_valid and not t.state_valid
    policy = rehearse_usage(r, "policy")
    assert policy["reasks"] == 2 and policy["never_valid"] == 1 and policy["calls"] == 3


def test_sim_illegal_moves_are_corrected_by_a_reask(workspace: Path) -> None:
    sim = EXACT.model_copy(update={"illegal_action_rate": 1.0})
    r = make(workspace, sim=sim, max_reasks=1)
    out = r.gateway.run(rollout(r, "t-fixed", D.initial_states(1, 0)[0]))
    assert out and all(t.action_valid and t.state_valid for t in out)
    policy = rehearse_usage(r, "policy")
    assert policy["reasks"] == len(out) and policy["valid_after_reask"] == len(out)
    flagged = make(workspace.parent / "ws0", sim=sim, max_reasks=0)
    t = flagged.gateway.run(rollout(flagged, "t-flagged", D.initial_states(1, 0)[0]))
    assert len(t) == 1 and not t[0].action_valid


# ---------------------------------------------------------------- rollouts against the true game

class Replay(Opponent):
    """Plays, in the real environment, the reply the dynamics LLM imagined."""

    name = "replay"

    def __init__(self) -> None:
        self.cell: int | None = None

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        assert self.cell is not None, "the environment asked for a reply the imagination did not have"
        return self.cell


def check_against_game(trajectory: list[Transition]) -> None:
    """Each imagined step is exactly what the gymnasium env does with the same move and the same reply."""
    replay = Replay()
    env = TicTacToeEnv(opponent=replay, illegal="raise")
    env.reset(seed=0)
    board, turn = game.parse_state(trajectory[0].state)
    env.board = board
    for i, t in enumerate(trajectory):
        assert t.action_valid and t.state_valid and t.reward_valid
        board, turn = game.parse_state(t.state)
        assert turn == game.X and tuple(env.board) == board and t.action in game.empty_cells(board)
        nxt, _ = game.parse_state(t.next_state)
        replies = [c for c in range(9) if board[c] == game.EMPTY and nxt[c] == game.O]
        replay.cell = replies[0] if replies else None
        obs, env_reward, done, _, info = env.step(t.action)
        assert tuple(int(v) for v in obs[:9]) == nxt and done == t.terminal
        assert t.reward == book_reward(board, t.action)
        assert np.array_equal(t.state_vec, D.state_vector(t.state))
        assert np.array_equal(t.next_state_vec, D.state_vector(t.next_state))
        if t.reward == 2:
            assert done and env_reward == 1.0 and info["outcome"] == "win"
        if done:
            assert i == len(trajectory) - 1
        else:
            assert trajectory[i + 1].state == t.next_state and t.next_state["player_turn"] == game.X


def test_exact_rollouts_reproduce_the_games_transitions_and_rewards(workspace: Path) -> None:
    r = make(workspace)
    ids = trajectory_ids("tictactoe", 0, 6)
    out = r.gateway.run(rollout_batch(r, ids, D.initial_states(6, 0)))
    by_traj: dict[str, list[Transition]] = {}
    for t in out:
        by_traj.setdefault(t.trajectory_id, []).append(t)
    assert sorted(by_traj) == sorted(ids)
    for traj in by_traj.values():
        assert [t.step for t in traj] == list(range(len(traj)))
        assert traj[-1].terminal  # a game of 9 cells ends within the horizon of 10
        check_against_game(traj)
    assert sum(u["reasks"] for u in r.gateway.usage() if u["stage"] == "rehearse") == 0
    # the policy follows the retrieved rules: the opening move is the centre
    assert {traj[0].action for traj in by_traj.values()} == {4}


def test_rollouts_from_sampled_starts_begin_where_they_were_told(workspace: Path) -> None:
    r = make(workspace)
    starts = start_states(D, 8, 2, sampled_share=1.0)
    ids = trajectory_ids("tictactoe", 2, 8)
    out = r.gateway.run(rollout_batch(r, ids, starts))
    by_traj: dict[str, list[Transition]] = {}
    for t in out:
        by_traj.setdefault(t.trajectory_id, []).append(t)
    assert [by_traj[i][0].state for i in ids] == starts  # each from its own start
    for traj in by_traj.values():
        check_against_game(traj)
    for start, i in zip(starts, ids, strict=True):  # the book's first rule: a win on the board is taken
        wins = game.winning_cells(tuple(start["board"]), game.X)
        assert not wins or by_traj[i][0].action in wins


@pytest.mark.parametrize(("board", "best", "reward"), [
    ([1, 1, 0, 2, 2, 0, 0, 0, 0], 2, 2),   # X completes the top row
    ([1, 0, 0, 2, 2, 0, 1, 0, 0], 5, 1),   # X blocks O's middle row
])
def test_rollout_of_a_known_state(workspace: Path, board: list[int], best: int, reward: int) -> None:
    r = make(workspace)
    out = r.gateway.run(rollout(r, "t-known", {"board": board, "player_turn": 1}))
    assert out[0].action == best and out[0].reward == reward
    assert out[0].knowledge_ids and set(out[0].knowledge_ids) <= {p.id for k in KINDS for p in knowledge(k)}
    check_against_game(out)
    again = r.gateway.run(rollout(r, "t-known", {"board": board, "player_turn": 1}))
    assert again == out  # same request, same answer (from the cache)


def test_trajectories_from_one_state_share_its_instantiation_over_the_horizon(workspace: Path) -> None:
    r = make(workspace)
    out = r.gateway.run(rollout_batch(r, trajectory_ids("tictactoe", 0, 3), D.initial_states(3, 0)))
    assert len({t.trajectory_id for t in out}) == 3 and max(t.step for t in out) >= 2
    instantiate = rehearse_usage(r, "instantiate")
    assert (instantiate["calls"], instantiate["cache_hits"]) == (len(KINDS), 2 * len(KINDS))


def test_instantiation_is_reused_for_the_configured_number_of_steps(workspace: Path) -> None:
    r = make(workspace, rehearse=RehearseSettings(instantiate_reuse=2))
    out = r.gateway.run(rollout(r, "t-reuse", D.initial_states(1, 0)[0]))
    calls = rehearse_usage(r, "instantiate")["calls"]
    assert calls == len(KINDS) * ((len(out) + 1) // 2)
    assert rehearse_usage(r, "policy")["calls"] == len(out)


def test_no_book_rollouts_use_no_knowledge(workspace: Path) -> None:
    r = make(workspace, rehearse=RehearseSettings(use_knowledge=False))
    out = r.gateway.run(rollout_batch(r, trajectory_ids("tictactoe", 0, 12), D.initial_states(12, 0)))
    assert out and all(t.knowledge_ids == [] for t in out)
    assert len({t.action for t in out if t.step == 0}) > 3     # no book: no opening preference
    assert {t.reward for t in out} == {0.0}                    # and no reward knowledge


def test_unchecked_dynamics_keep_the_models_state_and_go_on(workspace: Path) -> None:
    wrong = EXACT.model_copy(update={"dynamics_error_rate": 1.0, "covered_error_scale": 1.0})
    checked = make(workspace, sim=wrong)
    first = checked.gateway.run(rollout(checked, "t-checked", D.initial_states(1, 0)[0]))
    assert len(first) == 1 and not first[0].state_valid       # re-asked, still wrong: the trajectory ends
    assert rehearse_usage(checked, "dynamics")["reasks"] == 2
    unchecked = make(workspace.parent / "ws-unchecked", sim=wrong,
                     rehearse=RehearseSettings(check_dynamics=False))
    out = unchecked.gateway.run(rollout(unchecked, "t-unchecked", D.initial_states(1, 0)[0]))
    assert len(out) > 1 and not out[0].state_valid              # kept as imagined, flagged, and used
    assert all(out[i + 1].state == out[i].next_state for i in range(len(out) - 1))
    assert rehearse_usage(unchecked, "dynamics")["reasks"] == 0


def test_the_dynamics_answer_carries_the_reward_where_the_setting_says_so(workspace: Path) -> None:
    r = make(workspace, rehearse=RehearseSettings(dynamics_reward=True))
    ids = trajectory_ids("tictactoe", 0, 4)
    out = r.gateway.run(rollout_batch(r, ids, D.initial_states(4, 0)))
    for tid in ids:
        check_against_game([t for t in out if t.trajectory_id == tid])  # the same transitions and rewards
    roles = {u["role"]: u["calls"] for u in r.gateway.usage() if u["stage"] == "rehearse"}
    assert "reward" not in roles and roles["dynamics"] == roles["policy"] == len(out)
    assert all(t.models["reward"] == t.models["dynamics"] for t in out)


def test_sim_fault_names_exactly_what_the_simulated_provider_injected(workspace: Path) -> None:
    """The same trajectories with and without injected errors (the policy's and dynamics' requests are the same,
    so the rollouts are too): a reward differs where, and only where, sim_fault says 'reward'; a next state the
    game rejects is one sim_fault calls 'state'."""
    clean = make(workspace, sim=EXACT, rehearse=RehearseSettings(check_dynamics=False))
    ids = trajectory_ids("tictactoe", 0, 12)
    base = clean.gateway.run(rollout_batch(clean, ids, D.initial_states(12, 0)))
    assert base and all(t.sim_fault == "" for t in base)
    noisy_sim = EXACT.model_copy(update={"reward_error_rate": 0.5, "covered_error_scale": 1.0})
    noisy = make(workspace.parent / "ws-noisy", sim=noisy_sim, rehearse=RehearseSettings(check_dynamics=False))
    out = noisy.gateway.run(rollout_batch(noisy, ids, D.initial_states(12, 0)))
    assert [(t.trajectory_id, t.step, t.action) for t in out] == [(t.trajectory_id, t.step, t.action) for t in base]
    faulty = [t.sim_fault == "reward" for t in out]
    assert 0 < sum(faulty) < len(out)
    assert faulty == [a.reward != b.reward for a, b in zip(out, base, strict=True)]
    slips = EXACT.model_copy(update={"dynamics_error_rate": 0.5, "covered_error_scale": 1.0})
    wrong = make(workspace.parent / "ws-slips", sim=slips, rehearse=RehearseSettings(check_dynamics=False))
    rows = wrong.gateway.run(rollout_batch(wrong, ids, D.initial_states(12, 0)))
    assert any(t.sim_fault == "state" for t in rows)
    assert all(not t.state_valid for t in rows if "state" in t.sim_fault)
    # up to a trajectory's first slip its states are sound, so the game rejects a next state only where one was
    # injected (after it, a kept wrong state can make the game reject what follows)
    sound = [t for t in rows if not any("state" in u.sim_fault for u in rows
                                        if u.trajectory_id == t.trajectory_id and u.step < t.step)]
    assert all(("state" in t.sim_fault) == (not t.state_valid) for t in sound)


# ---------------------------------------------------------------- rewards outside the game's range

class RewardOf(TicTacToeResponder):
    """Scores every move `value` until it has been re-asked `honest_after` times (never where None), and keeps
    the feedback of each re-ask."""

    def __init__(self, value: float, honest_after: int | None = None) -> None:
        self.value, self.honest_after = value, honest_after
        self.feedback: list[str] = []

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        if request.feedback:
            self.feedback.append(request.feedback)
        if self.honest_after is not None and request.attempt >= self.honest_after:
            return super()._reward(request, rng, sim)
        return {"thought": "A great move.", "reward": self.value}


def test_a_reward_outside_the_games_range_is_reasked_and_then_flagged(workspace: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    assert D.sim_info.reward_range == (-2, 2)
    seven = RewardOf(7)
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: seven)
    r = make(workspace, max_reasks=2)
    out = r.gateway.run(rollout(r, "t-seven", D.initial_states(1, 0)[0]))
    assert len(out) > 1  # a wrong reward flags its step; the trajectory goes on from the sound next state
    assert all(t.reward == 7 and not t.reward_valid and t.action_valid and t.state_valid for t in out)
    reward = rehearse_usage(r, "reward")
    assert (reward["calls"], reward["reasks"], reward["never_valid"]) == (3 * len(out), 2 * len(out), len(out))
    assert len(seven.feedback) == 2 * len(out)
    assert all("reward 7 is outside the game's reward range [-2, 2]" in f for f in seven.feedback)


def test_a_reward_back_in_range_after_a_reask_is_valid(workspace: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: RewardOf(7, honest_after=1))
    r = make(workspace)
    ids = trajectory_ids("tictactoe", 0, 3)
    out = r.gateway.run(rollout_batch(r, ids, D.initial_states(3, 0)))
    for tid in ids:
        check_against_game([t for t in out if t.trajectory_id == tid])  # the book's rewards, each valid
    reward = rehearse_usage(r, "reward")
    assert reward["reasks"] == reward["valid_after_reask"] == len(out)


def test_the_combined_answers_reward_is_checked_too(workspace: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seven = RewardOf(7)
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: WithCombinedRole(seven, D))
    r = make(workspace, max_reasks=1, rehearse=RehearseSettings(dynamics_reward=True))
    out = r.gateway.run(rollout(r, "t-combined", D.initial_states(1, 0)[0]))
    assert len(out) > 1 and all(t.state_valid and not t.reward_valid and t.reward == 7 for t in out)
    assert all(out[i + 1].state == out[i].next_state for i in range(len(out) - 1))  # its sound state is used
    assert rehearse_usage(r, "dynamics")["reasks"] == len(out) and seven.feedback


# ---------------------------------------------------------------- instantiations that never validate

class NoRewardCode(TicTacToeResponder):
    """Instantiates the reward knowledge without its code: that answer never validates."""

    def _instantiate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        answer = super()._instantiate(request, rng, sim)
        return {"thought": answer["thought"]} if request.sections.get("knowledge_type", "").strip() == "reward" \
            else answer


def test_an_instantiation_that_never_validates_is_counted_per_kind(workspace: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: NoRewardCode())
    r = make(workspace)
    out = r.gateway.run(rollout_batch(r, trajectory_ids("tictactoe", 0, 3), D.initial_states(3, 0)))
    assert r.instantiate_failures == Counter({"reward": 3})  # one instantiation per trajectory over the horizon
    assert out and {t.reward for t in out} == {0.0}  # the reward model went on without reward knowledge
    assert rehearse_usage(r, "instantiate")["never_valid"] == 3


def test_the_stage_reports_and_warns_of_instantiations_that_never_validate(
        workspace: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: NoRewardCode())
    r = make(workspace)
    batch = rollout_task.fn("tictactoe", r.settings, 0, 0, 1, trajectory_ids("tictactoe", 0, 2),
                            D.initial_states(2, 0), [])
    assert batch.transitions and batch.instantiate_failures == {"reward": 2}
    log = logging.getLogger("test.rehearse")
    with caplog.at_level(logging.WARNING, logger="test.rehearse"):
        total = instantiate_failures([batch.instantiate_failures, {"policy": 1, "reward": 1}], log)
    assert total == {"policy": 1, "dynamics": 0, "reward": 3}
    assert "never gave valid code" in caplog.text and "'reward': 3" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="test.rehearse"):
        assert instantiate_failures([{}, {}], log) == dict.fromkeys(KINDS, 0)
    assert not caplog.text
