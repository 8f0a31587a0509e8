"""Tic-Tac-Toe's coverage of the board: rehearsal's start states (the empty board, sampled positions or a mix)
and the tactics analysis of a player over every reachable position with X to move."""

from __future__ import annotations

import functools
from collections import Counter
from typing import Any

import numpy as np
import pytest

from envs.tictactoe import game
from envs.tictactoe.players import MinimaxPlayer
from envs.tictactoe.tactics import DataPlayer, good_moves, shares_row, tactic_shares
from flows.caching import StageKey
from flows.rehearse import ROLLOUT_USES, rollout_task
from uri_core.domain import Domain, Opponent, load_domain
from uri_core.rehearse.starts import start_states
from uri_core.settings import RehearseSettings, Settings

D = load_domain("tictactoe")
EMPTY = {"board": [0] * 9, "player_turn": 1}


@functools.cache
def reached_by_play(board: tuple[int, ...]) -> bool:
    """Whether legal play from the empty board reaches `board`, found backwards: take back the last mover's
    mark so that the board before it was not over (independent of game.reachable_boards)."""
    xs, os_ = board.count(game.X), board.count(game.O)
    if xs == os_ == 0:
        return True
    if xs not in (os_, os_ + 1):
        return False
    last = game.X if xs > os_ else game.O
    for cell in (i for i, v in enumerate(board) if v == last):
        before = game.place(board, cell, game.EMPTY)
        if not game.is_over(before) and reached_by_play(before):
            return True
    return False


# ---------------------------------------------------------------- start states

def test_sampled_states_are_reachable_unfinished_positions_with_x_to_move() -> None:
    states = D.sampled_states(3000, seed=5)
    assert len(states) == 3000
    for s in states:
        board, turn = game.parse_state(s)
        assert turn == game.X and board.count(game.X) == board.count(game.O)
        assert not D.is_terminal(s) and D.legal_actions(s) and reached_by_play(board), s
    distinct = {tuple(s["board"]) for s in states}
    assert len(distinct) > 1500  # uniform over 2,423 positions: most of them in 3,000 draws
    assert Counter(board.count(game.EMPTY) for board in distinct).keys() == {9, 7, 5, 3, 1}
    assert states == D.sampled_states(3000, seed=5) and states != D.sampled_states(3000, seed=6)


def test_the_pool_is_every_reachable_unfinished_position_with_x_to_move() -> None:
    pool = game.positions_to_move(game.X)
    assert len(pool) == len(set(pool)) == 2423 and pool[0] == (0,) * 9
    assert all(reached_by_play(b) and not game.is_over(b) and game.to_move(b) == game.X for b in pool)
    assert len(game.reachable_boards()) == 5478


@pytest.mark.parametrize("share", [0.0, 0.25, 0.5, 1.0])
def test_the_share_of_sampled_starts_is_exact_and_the_rest_start_from_the_empty_board(share: float) -> None:
    starts = start_states(D, 400, seed=3, sampled_share=share)
    assert len(starts) == 400 and starts == start_states(D, 400, seed=3, sampled_share=share)
    sampled = [s for s in starts if s != EMPTY]
    # the empty board is one of the 2,423 positions a draw may give
    assert round(share * 400) - 3 <= len(sampled) <= round(share * 400)
    if share == 0.0:
        assert starts == [EMPTY] * 400
    if 0 < share < 1:  # mixed through the batches, not the sampled ones first
        first_half = sum(s != EMPTY for s in starts[:200])
        assert 0.3 * len(sampled) < first_half < 0.7 * len(sampled)


def test_a_game_that_samples_no_states_is_refused_by_name() -> None:
    class NoSampling(type(D)):  # the base Domain's sampled_states
        sampled_states = Domain.sampled_states

    assert start_states(NoSampling(), 5, 0, 0.0) == [EMPTY] * 5
    with pytest.raises(ValueError, match="rehearse.sampled_starts"):
        start_states(NoSampling(), 5, 0, 0.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        start_states(D, 5, 0, 1.5)
    with pytest.raises(ValueError):
        RehearseSettings(sampled_starts=-0.1)


def test_the_rollout_key_changes_with_the_share(clean_env) -> None:
    def key(settings: Settings, initial: list[dict[str, Any]]) -> str:
        inputs = dict(domain="tictactoe", settings=settings, batch=0, first=0, last=3, ids=["t0", "t1"],
                      initial_states=initial, knowledge_ids=["k1"])
        return StageKey(stage="rehearse", uses=ROLLOUT_USES).compute_key(SimpleTask, inputs, {})

    paper = Settings(preset="demo", rehearse={"sampled_starts": 0.0})
    mixed = Settings(preset="demo", rehearse={"sampled_starts": 0.5})
    assert key(paper, [EMPTY, EMPTY]) != key(mixed, [EMPTY, EMPTY])  # the setting itself
    assert key(paper, [EMPTY, EMPTY]) != key(paper, start_states(D, 2, 1, 1.0))  # and the states it draws
    assert key(paper, [EMPTY, EMPTY]) == key(Settings(preset="demo"), [EMPTY, EMPTY])  # 0 is the default


class SimpleTask:
    task = rollout_task


def test_the_demo_preset_of_tictactoe_sets_the_share_and_other_games_keep_the_paper(clean_env) -> None:
    from flows.preflight import settings_for
    from uri_core.settings import preset_for

    assert settings_for("tictactoe", "demo").rehearse.sampled_starts > 0
    assert Settings(preset=preset_for("football", "demo")).rehearse.sampled_starts == 0
    assert Settings(preset="demo").rehearse.sampled_starts == 0 and Settings().rehearse.sampled_starts == 0


# ---------------------------------------------------------------- tactics

class TablePlayer(Opponent):
    """A move distribution per board, as given."""

    name = "table"

    def __init__(self, table: dict[tuple[int, ...], dict[int, float]]) -> None:
        self.table = table

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        return self.table[tuple(state["board"])]

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        return max(self.distribution(state).items(), key=lambda kv: kv[1])[0]


WIN = (1, 1, 0, 2, 2, 0, 0, 0, 0)     # X wins at 2 (O threatens 5): a win position, not a must-block
BLOCK = (1, 0, 0, 2, 2, 0, 1, 0, 0)   # X has no win, O threatens 5: blocking there is the only optimal move
OPEN = (0,) * 9                        # neither; every first move draws under perfect play


def test_good_moves_of_known_positions() -> None:
    assert good_moves(WIN) == {"win": {2}, "optimal": {2}}
    assert good_moves(BLOCK) == {"block": {5}, "optimal": {5}}
    assert good_moves(OPEN) == {"optimal": set(range(9))}


def test_shares_of_a_hand_made_policy() -> None:
    player = TablePlayer({WIN: {2: 1.0}, BLOCK: {5: 0.25, 7: 0.75}, OPEN: {4: 1.0}})
    shares = tactic_shares(player, [WIN, BLOCK, OPEN])
    assert (shares["win"].positions, shares["win"].share) == (1, 1.0)
    assert (shares["block"].positions, shares["block"].share) == (1, 0.25)
    assert (shares["optimal"].positions, shares["optimal"].share) == (3, pytest.approx(0.75))
    missing = tactic_shares(TablePlayer({WIN: {5: 1.0}, BLOCK: {7: 1.0}}), [WIN, BLOCK])
    assert missing["win"].share == missing["block"].share == missing["optimal"].share == 0.0
    row = shares_row("table", shares)
    assert row["policy"] == "table" and row["block_share"] == 0.25 and row["optimal_positions"] == 3


def test_shares_over_every_reachable_position() -> None:
    class Tactician(Opponent):
        """Takes a win, else blocks, else the lowest empty cell."""

        name = "tactician"

        def distribution(self, state: dict[str, Any]) -> dict[int, float]:
            board = tuple(state["board"])
            cells = game.winning_cells(board, game.X) or game.winning_cells(board, game.O) or game.empty_cells(board)
            return {cells[0]: 1.0}

        def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
            return next(iter(self.distribution(state)))

    shares = tactic_shares(Tactician())
    assert (shares["win"].positions, shares["block"].positions, shares["optimal"].positions) == (1498, 512, 2423)
    assert shares["win"].share == shares["block"].share == 1.0 and 0.5 < shares["optimal"].share < 1.0
    exact = tactic_shares(MinimaxPlayer())
    assert exact["optimal"].share == 1.0 and exact["win"].share < 1.0  # a slower win is optimal too


def test_bad_positions_and_players_are_refused() -> None:
    with pytest.raises(ValueError, match="X to move"):
        tactic_shares(TablePlayer({}), [(1, 0, 0, 0, 0, 0, 0, 0, 0)])
    with pytest.raises(ValueError, match="no legal move"):
        tactic_shares(TablePlayer({WIN: {0: 1.0}}), [WIN])

    class Unknown(Opponent):
        name = "unknown"

        def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
            return 0

    with pytest.raises(ValueError, match="no move distribution"):
        tactic_shares(Unknown(), [OPEN])


def test_the_data_player_is_what_the_rows_did() -> None:
    rows = [({"board": list(WIN), "player_turn": 1}, 2), ({"board": list(WIN), "player_turn": 1}, 5),
            ({"board": list(BLOCK), "player_turn": 1}, 5),
            ({"board": list(BLOCK), "player_turn": 2}, 5),  # O to move: not a position of the analysis
            ({"board": [1, 1, 1, 2, 2, 0, 0, 0, 0], "player_turn": 1}, 5)]  # over
    data = DataPlayer(rows)
    assert sorted(data.boards) == sorted([WIN, BLOCK])
    shares = tactic_shares(data, data.boards)
    assert shares["win"].share == 0.5 and shares["block"].share == 1.0


def test_the_book_ablation_runs_only_the_books_named(clean_env, monkeypatch: pytest.MonkeyPatch) -> None:
    from pathlib import Path

    from flows import ablate

    ran: dict[str, Any] = {}
    monkeypatch.setattr(ablate, "_run_variants", lambda domain, preset, model, workspace, variants, report, book:
                        ran.update(variants=variants, report=report) or [])
    ablate.run_book_ablations("tictactoe", only=("shipped book", "no book", "contrarian"), report="tactics.json")
    assert list(ran["variants"]) == ["shipped book", "no book", "contrarian"] and ran["report"] == "tactics.json"
    assert ran["variants"]["contrarian"][0].endswith("contrarian.md")
    with pytest.raises(ValueError, match="unknown book variant"):
        ablate.run_book_ablations("tictactoe", only=("shipped book", "a cookbook"))
    assert ablate.variant_workspace(Path("/w"), "no book") == Path("/w/ablations/no-book")
