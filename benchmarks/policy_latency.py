"""Per-action inference time of a saved policy (plain torch, loaded without d3rlpy): one state, and batches.

A policy of the default network is trained briefly by `train_cql` on random Tic-Tac-Toe-sized transitions
(the weights do not change the cost), saved, loaded with `load_policy`, and timed through `action_probs`
(one state, legal list) and `act_batch` (B states, legal masks). Prints figures, asserts nothing.

    python benchmarks/policy_latency.py [--calls 3000] [--batch 1024] [--batches 200]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from uri_core.introspect import load_policy, train_cql
from uri_core.settings import IntrospectSettings

OBS_DIM, N_ACTIONS = 27, 9


def trained_policy_path(tmp: Path, cfg: IntrospectSettings) -> Path:
    rng = np.random.default_rng(0)
    n = 2000
    obs = rng.integers(0, 2, size=(n, OBS_DIM)).astype(np.float32)
    terminals = rng.random(n) < 0.2
    terminals[-1] = True
    return train_cql(obs, rng.integers(0, N_ACTIONS, size=n), rng.normal(size=n).astype(np.float32), terminals,
                     np.zeros(n, bool), N_ACTIONS, cfg, tmp, seed=0)[-1]


def percentiles(samples: list[float]) -> str:
    us = np.asarray(samples) * 1e6
    return f"median {np.median(us):8.1f} us   p90 {np.percentile(us, 90):8.1f} us   p99 {np.percentile(us, 99):8.1f} us"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--batches", type=int, default=200)
    args = parser.parse_args()
    cfg = IntrospectSettings(steps=50, checkpoint_interval=50)
    torch.set_num_threads(cfg.torch_threads)
    rng = np.random.default_rng(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = trained_policy_path(Path(tmp), cfg)
        start = time.perf_counter()
        policy = load_policy(path)
        load_s = time.perf_counter() - start

    states = rng.integers(0, 2, size=(args.calls, OBS_DIM)).astype(np.float32)
    masks = rng.random((max(args.calls, args.batch), N_ACTIONS)) < 0.6
    masks[np.arange(len(masks)), rng.integers(0, N_ACTIONS, size=len(masks))] = True
    legal = [np.flatnonzero(m).tolist() for m in masks[: args.calls]]
    for i in range(50):  # warm-up
        policy.action_probs(states[i], legal[i])
    single = []
    for i in range(args.calls):
        start = time.perf_counter()
        policy.action_probs(states[i], legal[i])
        single.append(time.perf_counter() - start)

    batch_states = rng.integers(0, 2, size=(args.batch, OBS_DIM)).astype(np.float32)
    batch_masks = masks[: args.batch]
    policy.act_batch(batch_states, batch_masks)
    batched = []
    for _ in range(args.batches):
        start = time.perf_counter()
        policy.act_batch(batch_states, batch_masks)
        batched.append(time.perf_counter() - start)

    print(f"policy: obs_dim {policy.obs_dim}, {policy.n_actions} actions, hidden {policy.hidden}, torch threads "
          f"{torch.get_num_threads()}, load average {os.getloadavg()[0]:.1f}; load_policy {load_s * 1e3:.1f} ms")
    print(f"single state, action_probs ({args.calls} calls):      {percentiles(single)}")
    print(f"batch of {args.batch}, act_batch ({args.batches} calls): {percentiles(batched)}")
    print(f"batch of {args.batch}, per action:                  "
          f"median {np.median(batched) / args.batch * 1e6:8.2f} us")
    print("target: well under 1 ms per action (the paper's policy took 9 ms)")


if __name__ == "__main__":
    main()
