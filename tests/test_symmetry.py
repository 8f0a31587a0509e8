"""The game's symmetries (Domain.symmetries) and the training on the imagined data's images
(introspect.augment_symmetries): every image is a legal transition of the game, the augmented dataset holds
each trajectory once per symmetry and the identity, and the setting is part of the training's key."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pyarrow as pa
import pytest

from envs.tictactoe import game
from flows.caching import StageKey
from flows.introspect import INTROSPECT_USES, ciql_task, models_dir
from uri_core.domain import load_domain
from uri_core.introspect.augment import augment_symmetries
from uri_core.introspect.ciql import build_dataset
from uri_core.rehearse.dataset import BASE_SCHEMA, arrays, timeouts, to_row
from uri_core.schemas import Transition
from uri_core.settings import Settings

D = load_domain("tictactoe")


def transitions_from(board: game.Board) -> list[tuple[dict[str, Any], int, dict[str, Any]]]:
    """Every legal (state, action, next state) of the imagined MDP from `board` (X to move): X's move, then each
    reply of O where the game goes on; the next state in the game's canonical form."""
    state = game.make_state(board, game.X)
    out = []
    for action in game.empty_cells(board):
        after = game.place(board, action, game.X)
        replies = [after] if game.is_over(after) else [game.place(after, c, game.O) for c in game.empty_cells(after)]
        out += [(state, action, D.check_next_state(state, action, game.make_state(nxt, game.X))) for nxt in replies]
    return out


def test_tictactoe_has_the_seven_rotations_and_reflections_of_the_board() -> None:
    symmetries = D.symmetries()
    maps = {tuple(s.action(c) for c in range(9)) for s in symmetries}
    assert len(symmetries) == len(maps) == 7 and tuple(range(9)) not in maps
    lines = {frozenset(line) for line in game.LINES}
    for cells in maps:
        assert sorted(cells) == list(range(9))
        assert {frozenset(cells[c] for c in line) for line in lines} == lines
    rotate = next(s for s in symmetries if s.name == "rotate 90")
    # X in the top-left corner, O beside it: a quarter turn clockwise puts X top-right and O below it
    assert rotate.state({"board": [1, 2, 0, 0, 0, 0, 0, 0, 0], "player_turn": 1})["board"] == [0, 0, 1, 0, 0, 2, 0, 0, 0]
    assert rotate.action(0) == 2 and rotate.action(4) == 4


def test_every_image_of_every_legal_transition_is_a_legal_transition_with_the_same_end() -> None:
    checked = 0
    for board in game.positions_to_move(game.X)[::23]:
        for state, action, nxt in transitions_from(board):
            for s in D.symmetries():
                image, image_action, image_next = s.state(state), s.action(action), s.state(nxt)
                D.check_action(image, image_action)
                assert D.check_next_state(image, image_action, image_next) == image_next
                assert D.is_terminal(image_next) == D.is_terminal(nxt)
                assert game.winner(tuple(image_next["board"])) == game.winner(tuple(nxt["board"]))
                checked += 1
    assert checked > 2_000


def test_games_without_symmetries_say_so() -> None:
    for name in ("football", "blackjack"):
        assert load_domain(name).symmetries() == ()
        with pytest.raises(ValueError, match="introspect.augment_symmetries"):
            augment_symmetries(dataset_of([]), load_domain(name))


def play(trajectory: str, moves: list[int], rng: np.random.Generator) -> list[Transition]:
    """One imagined trajectory: X plays `moves` (while legal), O a random reply; the reward is the end's."""
    board: game.Board = (0,) * 9
    out = []
    for step, action in enumerate(moves):
        if game.is_over(board) or board[action] != game.EMPTY:
            break
        after = game.place(board, action, game.X)
        if not game.is_over(after):
            after = game.place(after, int(rng.choice(game.empty_cells(after))), game.O)
        state, nxt = game.make_state(board, game.X), game.make_state(after, game.X)
        reward = {game.X: 1.0, game.O: -1.0}.get(game.winner(after), 0.0)
        out.append(Transition(trajectory_id=trajectory, step=step, state=state, state_vec=D.state_vector(state).tolist(),
                              action=action, reward=reward, next_state=nxt,
                              next_state_vec=D.state_vector(nxt).tolist(), terminal=game.is_over(after)))
        board = after
    return out


def dataset_of(transitions: list[Transition]) -> pa.Table:
    table = pa.Table.from_pylist([to_row(t) for t in transitions], schema=BASE_SCHEMA)
    return table.append_column("r_t", pa.array(np.arange(table.num_rows, dtype=np.float32)))


def test_the_augmented_dataset_holds_each_trajectory_and_its_seven_images() -> None:
    rng = np.random.default_rng(0)
    rows = [t for i in range(12) for t in play(f"t{i:02d}", list(rng.permutation(9)), rng)]
    # a trajectory cut by the horizon before the game ends
    rows += play("t99", [4, 0], rng)[:1]
    table = dataset_of(rows)
    out = augment_symmetries(table, D)
    assert out.num_rows == 8 * table.num_rows and out.column_names == table.column_names
    a, images = arrays(table), arrays(out)
    n = table.num_rows
    for k, s in enumerate(D.symmetries(), start=1):
        part = out.slice(k * n, n)
        assert part.column("trajectory_id").to_pylist() == [f"{t}@{s.name}" for t in table.column("trajectory_id").to_pylist()]
        for key in ("rewards", "terminals", "timeouts"):   # the reward and the end stay
            np.testing.assert_array_equal(images[key][k * n:(k + 1) * n], a[key])
        np.testing.assert_array_equal(part.column("r_t").to_numpy(), table.column("r_t").to_numpy())
        for i in range(n):
            state, nxt = json.loads(part.column("state_json")[i].as_py()), json.loads(part.column("next_state_json")[i].as_py())
            original = json.loads(table.column("state_json")[i].as_py())
            assert state == s.state(original) and part.column("action")[i].as_py() == s.action(int(a["actions"][i]))
            np.testing.assert_array_equal(images["obs"][k * n + i], D.state_vector(state))
            np.testing.assert_array_equal(images["next_obs"][k * n + i], D.state_vector(nxt))
            assert D.check_next_state(state, part.column("action")[i].as_py(), nxt) == nxt
    # each image is a trajectory of its own: the next row's state is this row's next state within it
    assert timeouts(out).sum() == 8 * timeouts(table).sum()
    dataset = build_dataset(images["obs"], images["actions"], images["rewards"], images["terminals"],
                            images["timeouts"], 9, images["next_obs"])
    assert dataset.transition_count == 8 * build_dataset(a["obs"], a["actions"], a["rewards"], a["terminals"],
                                                         a["timeouts"], 9, a["next_obs"]).transition_count


class KeyTask:
    task = ciql_task


def test_the_setting_retrains_in_its_own_folder_and_is_off_in_the_paper_preset(clean_env) -> None:
    def key(settings: Settings) -> str:
        inputs = dict(domain="tictactoe", settings=settings, fingerprint="f", steps=10, eta_t=0.1, eta_r=0.1)
        return StageKey(stage="introspect", uses=INTROSPECT_USES).compute_key(KeyTask, inputs, {})

    off, on = Settings(preset="demo"), Settings(preset="demo", introspect={"augment_symmetries": True})
    assert key(off) != key(on) and models_dir(off) != models_dir(on)
    assert not Settings().introspect.augment_symmetries and not Settings(preset="paper").introspect.augment_symmetries
    with pytest.raises(ValueError, match="augment_symmetries"):
        Settings(introspect={"augment_symmetries": "sometimes"})


def test_a_game_without_symmetries_is_refused_before_any_work(clean_env) -> None:
    from flows.preflight import preflight

    with pytest.raises(ValueError, match="blackjack has no symmetries"):
        preflight("blackjack", Settings(introspect={"augment_symmetries": True}))
    preflight("tictactoe", Settings(introspect={"augment_symmetries": True}))
