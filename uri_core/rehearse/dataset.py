"""The imaginary dataset: Parquet files in the workspace, one per rollout batch.

A batch file is written whole and renamed into place, so a re-run of a batch replaces it and the key
(trajectory_id, step) is never duplicated. `sim_fault` records what the simulated provider made wrong on purpose
("", or "state", "reward", "action" joined by commas; always "" for a real model), so that anyone can measure
whether introspection finds it. Introspection adds the uncertainty columns r_t and r_r.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from uri_core.errors import DatasetError
from uri_core.schemas import Transition

BASE_SCHEMA = pa.schema([
    ("trajectory_id", pa.string()), ("step", pa.int32()),
    ("state_json", pa.string()), ("state_vec", pa.list_(pa.float32())),
    ("action", pa.int32()), ("reward", pa.float32()),
    ("next_state_json", pa.string()), ("next_state_vec", pa.list_(pa.float32())),
    ("terminal", pa.bool_()),
    ("thoughts_json", pa.string()), ("knowledge_ids", pa.list_(pa.string())), ("models_json", pa.string()),
    ("action_valid", pa.bool_()), ("state_valid", pa.bool_()), ("reward_valid", pa.bool_()),
    ("sim_fault", pa.string()),
])


def to_row(t: Transition) -> dict[str, Any]:
    return {
        "trajectory_id": t.trajectory_id, "step": t.step,
        "state_json": json.dumps(t.state, sort_keys=True), "state_vec": t.state_vec,
        "action": t.action, "reward": t.reward,
        "next_state_json": json.dumps(t.next_state, sort_keys=True), "next_state_vec": t.next_state_vec,
        "terminal": t.terminal, "thoughts_json": json.dumps(t.thoughts), "knowledge_ids": t.knowledge_ids,
        "models_json": json.dumps(t.models, sort_keys=True),
        "action_valid": t.action_valid, "state_valid": t.state_valid, "reward_valid": t.reward_valid,
        "sim_fault": t.sim_fault,
    }


def batch_path(folder: Path, batch: int) -> Path:
    return Path(folder) / f"batch-{batch:05d}.parquet"


def write_batch(folder: Path, batch: int, transitions: list[Transition]) -> Path:
    path = batch_path(folder, batch)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist([to_row(t) for t in transitions], schema=BASE_SCHEMA)
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_dataset(folder_or_file: Path, batches: list[int] | None = None) -> pa.Table:
    """All transitions, ordered by (trajectory_id, step); raises if a key occurs twice."""
    path = Path(folder_or_file)
    if path.is_file():
        table = pq.read_table(path)
    else:
        files = sorted(path.glob("batch-*.parquet")) if batches is None else [batch_path(path, b) for b in batches]
        if not files:
            raise DatasetError(f"no imaginary data in {path}: run the rehearse stage first")
        table = pa.concat_tables([_read_batch(f) for f in files])
    table = table.sort_by([("trajectory_id", "ascending"), ("step", "ascending")])
    keys = list(zip(table.column("trajectory_id").to_pylist(), table.column("step").to_pylist(), strict=True))
    if len(set(keys)) != len(keys):
        raise DatasetError(f"duplicate (trajectory_id, step) keys in {path}")
    return table


def _read_batch(path: Path) -> pa.Table:
    """One batch file in BASE_SCHEMA; a file written before the sim_fault column gets it empty."""
    table = pq.read_table(path)
    if "sim_fault" not in table.column_names:
        table = table.append_column("sim_fault", pa.array([""] * table.num_rows, pa.string()))
    return table.select(BASE_SCHEMA.names).cast(BASE_SCHEMA)


def timeouts(table: pa.Table) -> np.ndarray:
    """True on the last step of a trajectory that did not end the game (cut by the horizon or an error)."""
    ids = table.column("trajectory_id").to_pylist()
    terminal = table.column("terminal").to_numpy(zero_copy_only=False)
    last = np.array([i + 1 == len(ids) or ids[i + 1] != ids[i] for i in range(len(ids))])
    return last & ~terminal


def arrays(table: pa.Table) -> dict[str, np.ndarray]:
    def vecs(name: str) -> np.ndarray:
        return np.asarray(table.column(name).to_pylist(), dtype=np.float32)

    return {
        "obs": vecs("state_vec"), "next_obs": vecs("next_state_vec"),
        "actions": table.column("action").to_numpy().astype(np.int64),
        "rewards": table.column("reward").to_numpy().astype(np.float32),
        "terminals": table.column("terminal").to_numpy(zero_copy_only=False).astype(np.float32),
        "timeouts": timeouts(table).astype(np.float32),
        "valid": (table.column("action_valid").to_numpy(zero_copy_only=False)
                  & table.column("state_valid").to_numpy(zero_copy_only=False)),
    }


def to_mdp_dataset(table: pa.Table, rewards: np.ndarray | None = None):
    """The transitions as a d3rlpy MDPDataset (episodes end at terminal or timeout)."""
    from d3rlpy.dataset import MDPDataset

    a = arrays(table)
    return MDPDataset(observations=a["obs"], actions=a["actions"],
                      rewards=(a["rewards"] if rewards is None else rewards).reshape(-1, 1),
                      terminals=a["terminals"], timeouts=a["timeouts"])


def write_table(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
