"""Tic-Tac-Toe: the environment, the domain's checks, the opponents' distributions and exact outcomes."""

from __future__ import annotations

import re
from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from envs.tictactoe import ENV_ID, MinimaxNoisePlayer, MinimaxPlayer, RandomPlayer, game
from envs.tictactoe.sim import GRAMMAR
from uri_core.domain import IllegalAction, InvalidState, load_domain
from uri_core.sim.report import reading_report


@pytest.fixture(scope="module")
def domain():
    return load_domain("tictactoe")


def st(board, turn=1):
    return {"board": list(board), "player_turn": turn}


# ---------------------------------------------------------------- environment

def test_env_passes_the_checker():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)


def test_env_plays_a_game_and_masks_moves():
    env = gym.make(ENV_ID, opponent="random")
    obs, info = env.reset(seed=3)
    assert obs.tolist() == [0] * 9 + [1] and info["action_mask"].tolist() == [1] * 9
    obs, reward, terminated, truncated, info = env.step(4)
    assert obs[4] == 1 and (obs[:9] == 2).sum() == 1 and obs[9] == 1 and not terminated
    assert info["action_mask"][4] == 0 and info["action_mask"].sum() == 7
    assert info["state"] == {"board": obs[:9].tolist(), "player_turn": 1}


def test_illegal_move_is_a_loss_and_never_corrupts_the_board():
    env = gym.make(ENV_ID, opponent="minimax")
    obs, _ = env.reset(seed=0)
    obs, _, _, _, _ = env.step(0)
    occupied = int(np.flatnonzero(obs[:9] == 2)[0])
    before = obs.copy()
    obs, reward, terminated, _, info = env.step(occupied)
    assert terminated and reward == -1.0 and info["outcome"] == "loss" and info["illegal"]
    assert obs.tolist() == before.tolist()
    with pytest.raises(RuntimeError):
        env.step(5)


def test_illegal_move_can_raise_instead():
    env = gym.make(ENV_ID, illegal="raise")
    env.reset(seed=0)
    env.step(0)
    with pytest.raises(ValueError, match="occupied"):
        env.step(0)
    with pytest.raises(ValueError, match="illegal must be"):
        gym.make(ENV_ID, illegal="ignore")


# ---------------------------------------------------------------- domain checks

def test_domain_basics(domain):
    assert domain.name == "tictactoe" and domain.n_actions == 9
    s = domain.initial_states(3, seed=1)
    assert s == [st([0] * 9)] * 3
    vec = domain.state_vector(st([1, 2, 0, 0, 0, 0, 0, 0, 0]))
    assert vec.shape == (domain.state_dim,) and vec.dtype == np.float32
    assert vec[1] == 1 and vec[5] == 1 and vec[6] == 1 and vec[27] == 1
    assert domain.legal_actions(st([1, 1, 1, 2, 2, 0, 0, 0, 0], 2)) == []
    assert "available positions: [2, 3" in domain.state_text(st([1, 2, 0, 0, 0, 0, 0, 0, 0]))
    info = domain.sim_info
    assert set(info.knowledge_type) == {"policy", "dynamics", "reward"} and "board" in info.scope_fields
    assert domain.book_path().exists()


def test_check_action(domain):
    s = st([1, 2, 0, 0, 0, 0, 0, 0, 0])
    domain.check_action(s, 4)
    for bad, why in [(1, "occupied by O"), (9, "outside"), (-1, "outside"), ("4", "integer")]:
        with pytest.raises(IllegalAction, match=why):
            domain.check_action(s, bad)
    with pytest.raises(IllegalAction, match="over"):
        domain.check_action(st([1, 1, 1, 2, 2, 0, 0, 0, 0], 2), 5)
    with pytest.raises(InvalidState, match="player_turn"):
        domain.check_action({"board": [0] * 9, "player_turn": 3}, 0)


def test_check_next_state(domain):
    s = st([1, 2, 0, 0, 0, 0, 0, 0, 0])
    ok = domain.check_next_state(s, 4, st([1, 2, 0, 0, 1, 0, 0, 0, 2]))
    assert ok == st([1, 2, 0, 0, 1, 0, 0, 0, 2])
    cases = [
        (st([1, 2, 0, 1, 0, 0, 0, 0, 2]), "cell 4"),                 # X mark not at the action's cell
        (st([1, 2, 0, 0, 1, 0, 0, 0, 0]), "reply is missing"),        # no O reply
        (st([2, 2, 0, 0, 1, 0, 0, 0, 2]), "earlier marks changed"),
        (st([1, 2, 0, 0, 1, 0, 0, 0, 2], 2), "player_turn must be 1"),
        (st([1, 2, 2, 0, 1, 0, 0, 0, 2]), "replies once"),
        (st([1, 2, 1, 0, 1, 0, 0, 0, 2]), "one mark per move"),
        ({"board": [1, 2, 0], "player_turn": 1}, "9 cells"),
    ]
    for nxt, why in cases:
        with pytest.raises(InvalidState, match=why):
            domain.check_next_state(s, 4, nxt)
    # X wins with its move: the final board, no reply
    win = st([1, 1, 0, 2, 2, 0, 0, 0, 0])
    assert domain.check_next_state(win, 2, st([1, 1, 1, 2, 2, 0, 0, 0, 0], 2))["board"][2] == 1
    with pytest.raises(InvalidState, match="game ends"):
        domain.check_next_state(win, 2, st([1, 1, 1, 2, 2, 2, 0, 0, 0]))


# ---------------------------------------------------------------- opponents

def test_random_is_uniform():
    dist = RandomPlayer().distribution(st([1, 2, 0, 0, 0, 0, 0, 0, 0]))
    assert dist == {c: pytest.approx(1 / 7) for c in range(2, 9)}


def test_minimax_takes_wins_blocks_and_is_uniform_among_optimal():
    m = MinimaxPlayer()
    assert set(m.distribution(st([1, 1, 0, 2, 2, 0, 0, 0, 0]))) == {2}          # X wins at 2
    assert set(m.distribution(st([2, 1, 0, 0, 1, 0, 0, 0, 0], 2))) == {7}       # O must block at 7
    # a lost position: every move has the same value, so all are played (no depth preference)
    assert len(m.distribution(st([1, 1, 0, 2, 0, 0, 0, 0, 0], 2))) == 6
    empty = m.distribution(st([0] * 9))
    assert empty == {c: pytest.approx(1 / 9) for c in range(9)}                # every opening draws
    # after an X corner, O's only drawing reply is the centre
    assert set(m.distribution(st([1, 0, 0, 0, 0, 0, 0, 0, 0], 2))) == {4}


def test_minimax_noise_distribution_and_sampling():
    noisy = MinimaxNoisePlayer(0.3)
    s = st([1, 0, 0, 0, 0, 0, 0, 0, 0], 2)
    dist = noisy.distribution(s)
    assert dist[4] == pytest.approx(0.7 + 0.3 / 8) and dist[1] == pytest.approx(0.3 / 8)
    assert sum(dist.values()) == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    counts = Counter(noisy.act(s, rng) for _ in range(4000))
    assert abs(counts[4] / 4000 - dist[4]) < 0.03
    with pytest.raises(ValueError, match="eps"):
        MinimaxNoisePlayer(1.5)


def test_players_play_either_mark():
    rng = np.random.default_rng(1)
    # O to move with a win at 5: minimax as O takes it
    assert MinimaxPlayer().act(st([1, 1, 0, 2, 2, 0, 1, 0, 0], 2), rng) == 5


# ---------------------------------------------------------------- exact outcomes

def test_exact_random_against_random_known_values(domain):
    win, draw, loss = domain.exact_outcome(RandomPlayer(), RandomPlayer())
    assert (round(win, 3), round(draw, 3), round(loss, 3)) == (0.585, 0.127, 0.288)


def test_exact_minimax_values(domain):
    assert domain.exact_outcome(MinimaxPlayer(), MinimaxPlayer()) == pytest.approx((0.0, 1.0, 0.0))
    win, draw, loss = domain.exact_outcome(MinimaxPlayer(), RandomPlayer())
    assert loss == 0.0 and win > 0.9
    win, draw, loss = domain.exact_outcome(RandomPlayer(), MinimaxNoisePlayer(0.0))
    assert win == 0.0 and loss > 0.7


# ---------------------------------------------------------------- the book

def _paragraphs(domain):
    text = domain.book_path().read_text(encoding="utf-8")
    return [p.strip() for p in re.split(r"\n\s*\n", text) if p.strip() and not p.startswith("#")]


def test_the_book_teaches_every_kind_and_has_paragraphs_that_teach_nothing(domain):
    paras = _paragraphs(domain)
    assert len(paras) >= 40
    report = reading_report(GRAMMAR, paras)
    assert all(report["statements"][k] >= 3 for k in ("policy", "dynamics", "reward")), report
    assert report["read"] >= 30 and report["not_read"] >= 20
    assert any("EDSAC" in s for s in reading_report(GRAMMAR, paras, examples=100)["unread_examples"])


def test_game_helpers():
    assert game.winner((1, 1, 1, 2, 2, 0, 0, 0, 0)) == 1
    assert game.fork_cells((1, 0, 0, 0, 2, 0, 0, 0, 1), 1) == [2, 6]
    with pytest.raises(ValueError, match="board cells"):
        game.parse_state({"board": [3] * 9, "player_turn": 1})
