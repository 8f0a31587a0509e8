"""The imaginary dataset: Parquet batches keyed by (trajectory, step), and its d3rlpy MDPDataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from envs.tictactoe import game
from uri_core.domain import load_domain
from uri_core.rehearse.dataset import (
    BASE_SCHEMA,
    DatasetError,
    arrays,
    batch_path,
    read_dataset,
    to_mdp_dataset,
    write_batch,
)
from uri_core.schemas import Transition

D = load_domain("tictactoe")


def play(tid: str, moves: list[tuple[int, int | None]], reward: float = 0.0) -> list[Transition]:
    """Transitions of X's moves with O's replies (None: the game ended on X's move)."""
    board, out = (0,) * 9, []
    for step, (x, o) in enumerate(moves):
        state = game.make_state(board, game.X)
        board = game.place(board, x, game.X)
        if o is not None:
            board = game.place(board, o, game.O)
        nxt = game.make_state(board, game.X)
        out.append(Transition(trajectory_id=tid, step=step, state=state, state_vec=D.state_vector(state).tolist(),
                              action=x, reward=reward, next_state=nxt, next_state_vec=D.state_vector(nxt).tolist(),
                              terminal=game.is_over(board), thoughts={"policy": f"move {x}"},
                              knowledge_ids=["k1"], models={"policy": "sim/tictactoe"}))
    return out


WIN = play("t0", [(4, 0), (2, 6), (3, 5), (1, 7), (8, None)], reward=1.0)  # X fills the board: a draw
CUT = play("t1", [(0, 4), (8, 2)])  # stopped by the horizon: not terminal


def test_game_fixtures_are_what_the_test_thinks() -> None:
    assert WIN[-1].terminal and not any(t.terminal for t in WIN[:-1]) and not CUT[-1].terminal


def test_rerunning_a_batch_never_duplicates_keys(tmp_path: Path) -> None:
    write_batch(tmp_path, 0, WIN)
    write_batch(tmp_path, 1, CUT)
    write_batch(tmp_path, 0, WIN)  # the batch run again replaces its file
    table = read_dataset(tmp_path)
    keys = list(zip(table.column("trajectory_id").to_pylist(), table.column("step").to_pylist(), strict=True))
    assert len(keys) == len(set(keys)) == len(WIN) + len(CUT)
    assert keys == sorted(keys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["batch-00000.parquet", "batch-00001.parquet"]
    assert table.schema.equals(BASE_SCHEMA)


def test_a_key_in_two_batches_is_refused(tmp_path: Path) -> None:
    write_batch(tmp_path, 0, WIN)
    write_batch(tmp_path, 1, [*CUT, WIN[2]])
    with pytest.raises(DatasetError, match="duplicate"):
        read_dataset(tmp_path)
    with pytest.raises(DatasetError, match="rehearse"):
        read_dataset(tmp_path / "empty")


def test_rows_round_trip(tmp_path: Path) -> None:
    write_batch(tmp_path, 0, WIN)
    row = pq.read_table(batch_path(tmp_path, 0)).to_pylist()[1]
    assert row["trajectory_id"] == "t0" and row["step"] == 1 and row["action"] == 2
    assert row["knowledge_ids"] == ["k1"] and '"policy": "sim/tictactoe"' in row["models_json"]
    assert np.allclose(row["state_vec"], WIN[1].state_vec) and row["action_valid"]


def test_mdp_dataset_shapes_and_terminal_flags(tmp_path: Path) -> None:
    write_batch(tmp_path, 0, [*WIN, *CUT])
    table = read_dataset(tmp_path)
    a = arrays(table)
    n = len(WIN) + len(CUT)
    assert a["obs"].shape == a["next_obs"].shape == (n, D.state_dim)
    assert a["terminals"].tolist() == [0, 0, 0, 0, 1, 0, 0]
    assert a["timeouts"].tolist() == [0, 0, 0, 0, 0, 0, 1]
    ds = to_mdp_dataset(table)
    assert len(ds.episodes) == 2
    won, cut = ds.episodes
    assert won.observations.shape == (len(WIN), D.state_dim) and won.actions.shape == (len(WIN), 1)
    assert won.rewards.shape == (len(WIN), 1) and won.terminated and not cut.terminated
    assert won.actions[:, 0].tolist() == [t.action for t in WIN]
    assert np.array_equal(won.observations, np.asarray([t.state_vec for t in WIN], dtype=np.float32))
    assert ds.dataset_info.action_size == 9
    penalised = to_mdp_dataset(table, rewards=a["rewards"] - 0.5)
    assert np.allclose(penalised.episodes[0].rewards[:, 0], [t.reward - 0.5 for t in WIN])
