"""CIQL training speed against plain d3rlpy DiscreteCQL: same data, same network, measured in one run.

Baseline: d3rlpy's own `DiscreteCQL.fit` (no logging, no progress bar) on the raw rewards. CIQL:
`train_ciql` on the same arrays with uncertainties given (penalty applied, dataset built, checkpoints saved
as .d3 and plain torch at the configured rate), so its figure includes all the work it adds.
Rounds alternate baseline and CIQL so a change in machine load hits both. Prints figures, asserts nothing.

    python benchmarks/ciql_speed.py [--steps 1000] [--rows 6000] [--rounds 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from d3rlpy import seed as d3rlpy_seed
from d3rlpy.logging import NoopAdapterFactory

from uri_core.introspect.ciql import build_dataset, cql_config, train_ciql
from uri_core.settings import IntrospectSettings

OBS_DIM, N_ACTIONS = 27, 9  # Tic-Tac-Toe sized: one-hot (empty, X, O) per cell, one action per cell


def random_games(rows: int, seed: int) -> dict[str, np.ndarray]:
    """Transitions of random play (X, then a random O reply), episodes ending terminal or cut after 5 moves."""
    rng = np.random.default_rng(seed)
    cols: dict[str, list] = {k: [] for k in ("obs", "actions", "rewards", "terminals", "timeouts", "next_obs")}
    while len(cols["obs"]) < rows:
        board = np.zeros(9, dtype=np.int64)
        for move in range(5):
            a = int(rng.choice(np.flatnonzero(board == 0)))
            nxt = board.copy()
            nxt[a] = 1
            if (nxt == 0).any():
                nxt[int(rng.choice(np.flatnonzero(nxt == 0)))] = 2
            done = not (nxt == 0).any() or rng.random() < 0.15
            for key, value in (("obs", board), ("next_obs", nxt)):
                cols[key].append(np.eye(3, dtype=np.float32)[value].reshape(-1))
            cols["actions"].append(a)
            cols["rewards"].append(float(rng.choice([-1.0, 0.0, 1.0])) if done else 0.0)
            cols["terminals"].append(done)
            cols["timeouts"].append(move == 4 and not done)
            board = nxt
            if done:
                break
    return {k: np.asarray(v) for k, v in cols.items()}


def time_plain_cql(data: dict[str, np.ndarray], cfg: IntrospectSettings, seed: int) -> float:
    dataset = build_dataset(data["obs"], data["actions"], data["rewards"], data["terminals"], data["timeouts"],
                            N_ACTIONS)
    d3rlpy_seed(seed)
    algo = cql_config(cfg).create(device=False)
    start = time.perf_counter()
    algo.fit(dataset, n_steps=cfg.steps, n_steps_per_epoch=cfg.checkpoint_interval,
             logger_adapter=NoopAdapterFactory(), show_progress=False)
    return cfg.steps / (time.perf_counter() - start)


def time_ciql(data: dict[str, np.ndarray], cfg: IntrospectSettings, seed: int, out: Path) -> float:
    rng = np.random.default_rng(seed)
    r_t = rng.random(len(data["rewards"])).astype(np.float32)
    r_r = rng.random(len(data["rewards"])).astype(np.float32)
    start = time.perf_counter()
    train_ciql(data["obs"], data["actions"], data["rewards"], data["terminals"], data["timeouts"], N_ACTIONS, cfg,
               out, seed, r_t=r_t, r_r=r_r, next_obs=data["next_obs"])
    return cfg.steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--rows", type=int, default=6000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    cfg = IntrospectSettings(steps=args.steps, checkpoint_interval=max(1, args.steps // 10))
    torch.set_num_threads(cfg.torch_threads)
    data = random_games(args.rows, seed=0)
    print(f"data: {len(data['obs'])} transitions, obs_dim {OBS_DIM}, {N_ACTIONS} actions; network "
          f"[{cfg.hidden}, {cfg.hidden}], batch {cfg.batch_size}, {cfg.steps} steps, checkpoint every "
          f"{cfg.checkpoint_interval}, torch threads {cfg.torch_threads}, load average {os.getloadavg()[0]:.1f}")
    plain, ciql = [], []
    with tempfile.TemporaryDirectory() as tmp:
        warm = cfg.model_copy(update={"steps": 20, "checkpoint_interval": 20})
        time_plain_cql(data, warm, seed=0)  # first-call costs (lazy imports, allocator) out of the figures
        time_ciql(data, warm, seed=0, out=Path(tmp) / "warm")
        for r in range(args.rounds):
            plain.append(time_plain_cql(data, cfg, seed=r))
            ciql.append(time_ciql(data, cfg, seed=r, out=Path(tmp) / f"round{r}"))
            print(f"round {r + 1}: DiscreteCQL.fit {plain[-1]:7.1f} steps/s   train_ciql {ciql[-1]:7.1f} steps/s   "
                  f"ratio {ciql[-1] / plain[-1]:.3f}")
    print(f"median: DiscreteCQL.fit {statistics.median(plain):.1f} steps/s, train_ciql "
          f"{statistics.median(ciql):.1f} steps/s, ratio {statistics.median(ciql) / statistics.median(plain):.3f} "
          "(target >= 0.9)")


if __name__ == "__main__":
    main()
