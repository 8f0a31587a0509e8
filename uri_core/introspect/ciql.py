"""Conservative Imaginary Q-Learning (paper section 5.4): d3rlpy's DiscreteCQL on uncertainty-penalised rewards.

The CIQL backup is

    y(s, a) = r - eta_R R_R(s, a) - eta_T R_T(s, a) + gamma (1 - done) Q_target(s', argmax_a' Q(s', a')).

R_R and R_T are functions of the dataset's own row only (its (s, a); the residual variant also its stored r and
s'): not of a', the Q network or the training step.
So subtracting them from each stored reward once, before training, gives every sampled transition exactly
the target above: the same TD loss, the same gradients. The conservative term never sees rewards. Hence
CIQL here is plain d3rlpy DiscreteCQL (same config, same encoder factory, same update) on a dataset whose
rewards are `penalised_rewards(...)`, and plain CQL is the same call without the penalties.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from d3rlpy import seed as d3rlpy_seed
from d3rlpy.algos import DiscreteCQL, DiscreteCQLConfig
from d3rlpy.constants import ActionSpace
from d3rlpy.dataset import MDPDataset
from d3rlpy.models.encoders import VectorEncoderFactory

from uri_core.introspect.penalty import penalised_rewards, penalty_weights
from uri_core.introspect.policy import save_policy
from uri_core.settings import IntrospectSettings

Progress = Callable[[int, int], None]


def cql_config(cfg: IntrospectSettings) -> DiscreteCQLConfig:
    """The one DiscreteCQL configuration both CIQL and plain CQL use."""
    return DiscreteCQLConfig(
        learning_rate=cfg.lr,
        batch_size=cfg.batch_size,
        gamma=cfg.gamma,
        alpha=cfg.alpha,
        target_update_interval=cfg.target_update_interval,
        encoder_factory=VectorEncoderFactory(hidden_units=[cfg.hidden, cfg.hidden]),
    )


def build_dataset(obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, terminals: np.ndarray,
                  timeouts: np.ndarray, n_actions: int, next_obs: np.ndarray | None = None) -> MDPDataset:
    """An MDPDataset of rows in trajectory order; an episode ends at a row with terminal or timeout set.

    d3rlpy takes a transition's next state from the following row and drops the last row of an episode
    that ends by timeout (its next state is unknown). When `next_obs` is given, a successor row holding
    next_obs is inserted after every non-terminal row whose next state is not the next row's state (the
    horizon cut, or a break in the trajectory), so every given (s, a, r, s') is trained on as it is.
    """
    obs = np.asarray(obs, dtype=np.float32)
    n = obs.shape[0] if obs.ndim == 2 else 0
    if obs.ndim != 2 or n == 0 or not np.isfinite(obs).all():
        raise ValueError(f"obs must be a non-empty finite (N, state_dim) array, got shape {obs.shape}")
    acts = np.asarray(actions)
    if acts.shape != (n,) or not np.issubdtype(acts.dtype, np.integer):
        raise ValueError(f"actions must be an integer array of shape ({n},), got {acts.dtype} {acts.shape}")
    if acts.min() < 0 or acts.max() >= n_actions:
        raise ValueError(f"actions must lie in 0..{n_actions - 1}, got {acts.min()}..{acts.max()}")
    rew = np.asarray(rewards, dtype=np.float32)
    if rew.shape != (n,) or not np.isfinite(rew).all():
        raise ValueError(f"rewards must be {n} finite values, got shape {rew.shape}")
    term = np.asarray(terminals).astype(bool)
    tout = np.asarray(timeouts).astype(bool)
    if term.shape != (n,) or tout.shape != (n,):
        raise ValueError(f"terminals and timeouts must have shape ({n},), got {term.shape} and {tout.shape}")
    both = np.flatnonzero(term & tout)
    if both.size:
        raise ValueError(f"rows {both[:10].tolist()} are both terminal and timeout")
    if not (term[-1] or tout[-1]):
        raise ValueError("the last row ends no episode: set terminal or timeout on it")
    acts = acts.astype(np.int64)
    if next_obs is not None:
        nxt = np.asarray(next_obs, dtype=np.float32)
        if nxt.shape != obs.shape or not np.isfinite(nxt).all():
            raise ValueError(f"next_obs must be finite with shape {obs.shape}, got {nxt.shape}")
        follows = np.zeros(n, dtype=bool)
        follows[:-1] = ~(term[:-1] | tout[:-1]) & np.all(nxt[:-1] == obs[1:], axis=1)
        cut = np.flatnonzero(~term & ~follows)
        at = cut + 1
        obs = np.insert(obs, at, nxt[cut], axis=0)
        acts = np.insert(acts, at, 0)
        rew = np.insert(rew, at, 0.0)
        tout[cut] = False
        term = np.insert(term, at, False)
        tout = np.insert(tout, at, True)
    return MDPDataset(observations=obs, actions=acts, rewards=rew, terminals=term.astype(np.float32),
                      timeouts=tout.astype(np.float32), action_space=ActionSpace.DISCRETE, action_size=n_actions)


def train_ciql(obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, terminals: np.ndarray,
               timeouts: np.ndarray, n_actions: int, cfg: IntrospectSettings, out_dir: Path, seed: int,
               progress: Progress | None = None, *, r_t: np.ndarray | None = None, r_r: np.ndarray | None = None,
               next_obs: np.ndarray | None = None) -> list[Path]:
    """CIQL; returns the plain-torch policy checkpoints in step order.

    Pass the uncertainties as r_t and r_r (rewards are then penalised here with `penalty_weights`), or pass
    rewards that are already penalised and leave r_t and r_r out; never both.
    """
    if (r_t is None) != (r_r is None):
        raise ValueError("give both r_t and r_r, or neither")
    eta_t, eta_r = (cfg.eta_t, cfg.eta_r)
    if r_t is not None and r_r is not None:
        eta_t, eta_r = penalty_weights(rewards, r_t, r_r, cfg)
        rewards = penalised_rewards(rewards, r_t, r_r, eta_t, eta_r)
    dataset = build_dataset(obs, actions, rewards, terminals, timeouts, n_actions, next_obs)
    meta = {"algo": "ciql", "penalised": "here" if r_t is not None else "by the caller", "eta_t": eta_t,
            "eta_r": eta_r}
    return _train(dataset, cfg, Path(out_dir), seed, progress, meta)


def train_cql(obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, terminals: np.ndarray,
              timeouts: np.ndarray, n_actions: int, cfg: IntrospectSettings, out_dir: Path, seed: int,
              progress: Progress | None = None, *, next_obs: np.ndarray | None = None) -> list[Path]:
    """Plain discrete CQL on the same data, network and loop (the eta_R = eta_T = 0 ablation)."""
    dataset = build_dataset(obs, actions, rewards, terminals, timeouts, n_actions, next_obs)
    return _train(dataset, cfg, Path(out_dir), seed, progress, {"algo": "cql", "eta_t": 0.0, "eta_r": 0.0})


def _train(dataset: MDPDataset, cfg: IntrospectSettings, out_dir: Path, seed: int, progress: Progress | None,
           meta: dict) -> list[Path]:
    if cfg.steps < 1 or cfg.checkpoint_interval < 1:
        raise ValueError(f"steps and checkpoint_interval must be positive, got {cfg.steps} and "
                         f"{cfg.checkpoint_interval}")
    out_dir.mkdir(parents=True, exist_ok=True)
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        d3rlpy_seed(seed)  # d3rlpy samples mini-batches from numpy's global generator
        algo: DiscreteCQL = cql_config(cfg).create(device=False)
        algo.build_with_dataset(dataset)
        report_every = max(1, cfg.steps // 100)
        paths: list[Path] = []
        for step in range(1, cfg.steps + 1):
            algo.update(dataset.sample_transition_batch(cfg.batch_size))
            if step % cfg.checkpoint_interval == 0 or step == cfg.steps:
                algo.save(str(out_dir / f"model_{step:06d}.d3"))
                path = out_dir / f"policy_{step:06d}.pt"
                save_policy(algo, path, {**meta, "step": step, "seed": seed, "alpha": cfg.alpha, "lr": cfg.lr,
                                         "gamma": cfg.gamma})
                paths.append(path)
            if progress is not None and (step % report_every == 0 or step == cfg.steps):
                progress(step, cfg.steps)
        return paths
    finally:
        torch.set_num_threads(prev_threads)
