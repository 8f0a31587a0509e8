"""Uncertainty of the imagined dynamics and rewards: an ensemble of Gaussian MLPs (paper section 5.4, F.5).

Each member maps (state vector, one-hot action) to a diagonal Gaussian over (next state - state, reward) and
is fitted by negative log-likelihood. Then, as in MOPO,

    R_T(s, a) = max_i || sigma_i^T(s, a) ||_2      (L2 norm of member i's next-state std vector)
    R_R(s, a) = max_i sigma_i^r(s, a)

both in the data's own units (predicted stds are mapped back through the target normalisation).
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from uri_core.settings import IntrospectSettings

LOGSTD_BOUND_WEIGHT = 0.01


class EnsembleLinear(nn.Module):
    """One linear layer per member, applied to (members, batch, features) in a single batched matmul."""

    def __init__(self, members: int, fin: int, fout: int, generator: torch.Generator):
        super().__init__()
        bound = 1.0 / math.sqrt(fin)
        self.weight = nn.Parameter((torch.rand(members, fin, fout, generator=generator) * 2 - 1) * bound)
        self.bias = nn.Parameter((torch.rand(members, 1, fout, generator=generator) * 2 - 1) * bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class GaussianEnsemble(nn.Module):
    """N_ens Gaussian MLPs of 4 layers (3 hidden SiLU layers + output), trained as one batched module.

    forward() works in normalised units and returns (mean, log_std) of shape (members, B, obs_dim + 1):
    the first obs_dim outputs are the next-state change, the last is the reward. predict() returns them in
    the data's units, with the next state as a state (not a change).
    """

    def __init__(self, obs_dim: int, n_actions: int, members: int, hidden: int, seed: int = 0):
        super().__init__()
        if min(obs_dim, n_actions, members, hidden) < 1:
            raise ValueError(f"bad ensemble sizes: obs_dim={obs_dim}, n_actions={n_actions}, members={members}, "
                             f"hidden={hidden}")
        self.obs_dim, self.n_actions, self.members = obs_dim, n_actions, members
        gen = torch.Generator().manual_seed(seed)
        fin, fout = obs_dim + n_actions, obs_dim + 1
        self.layers = nn.ModuleList([EnsembleLinear(members, fin, hidden, gen),
                                     EnsembleLinear(members, hidden, hidden, gen),
                                     EnsembleLinear(members, hidden, hidden, gen),
                                     EnsembleLinear(members, hidden, 2 * fout, gen)])
        # learned soft bounds on log std, starting at MBPO/MOPO's log-variance bounds (0.5, -10) halved: predicted
        # variance stays finite off the data, and the precision starts capped near e^10 instead of e^20
        self.max_logstd = nn.Parameter(torch.full((fout,), 0.25))
        self.min_logstd = nn.Parameter(torch.full((fout,), -5.0))
        self.register_buffer("in_mean", torch.zeros(fin))
        self.register_buffer("in_std", torch.ones(fin))
        self.register_buffer("out_mean", torch.zeros(fout))
        self.register_buffer("out_std", torch.ones(fout))

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        one_hot = F.one_hot(actions.long(), self.n_actions).to(obs.dtype)
        return (torch.cat([obs, one_hot], dim=-1) - self.in_mean) / self.in_std

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.members, -1, -1)
        for layer in self.layers[:-1]:
            x = F.silu(layer(x))
        mean, raw = self.layers[-1](x).chunk(2, dim=-1)
        logstd = self.max_logstd - F.softplus(self.max_logstd - raw)
        logstd = self.min_logstd + F.softplus(logstd - self.min_logstd)
        return mean, logstd

    @torch.no_grad()
    def predict(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-member mean and std of (next state, reward) in the data's units: two (members, N, obs_dim + 1)."""
        o = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        mean, logstd = self(self.inputs(o, torch.as_tensor(np.asarray(actions))))
        mean = mean * self.out_std + self.out_mean
        mean[..., : self.obs_dim] += o
        return mean.numpy(), (logstd.exp() * self.out_std).numpy()


def _check(obs: np.ndarray, actions: np.ndarray, n_actions: int, **same_rows: np.ndarray) -> tuple[np.ndarray, ...]:
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim != 2 or obs.shape[0] == 0:
        raise ValueError(f"obs must be a non-empty (N, state_dim) array, got shape {obs.shape}")
    if not np.isfinite(obs).all():
        raise ValueError("obs holds NaN or infinite values")
    acts = np.asarray(actions)
    if acts.shape != (obs.shape[0],) or not np.issubdtype(acts.dtype, np.integer):
        raise ValueError(f"actions must be an integer array of shape ({obs.shape[0]},), got {acts.dtype} {acts.shape}")
    if acts.size and (acts.min() < 0 or acts.max() >= n_actions):
        raise ValueError(f"actions must lie in 0..{n_actions - 1}, got {acts.min()}..{acts.max()}")
    out = [obs, acts.astype(np.int64)]
    for name, arr in same_rows.items():
        arr = np.asarray(arr, dtype=np.float32)
        if arr.shape[0] != obs.shape[0] or not np.isfinite(arr).all():
            raise ValueError(f"{name} must have {obs.shape[0]} finite rows, got shape {arr.shape}")
        out.append(arr)
    return tuple(out)


def fit_ensemble(obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray, n_actions: int,
                 cfg: IntrospectSettings, seed: int) -> GaussianEnsemble:
    """Fit cfg.n_ens members by Gaussian NLL, cfg.ens_epochs passes, each member on its own shuffle."""
    obs, acts, next_obs, rewards = _check(obs, actions, n_actions, next_obs=next_obs, rewards=rewards)
    if next_obs.shape != obs.shape:
        raise ValueError(f"next_obs has shape {next_obs.shape}, expected {obs.shape}")
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be 1-d, got shape {rewards.shape}")
    n, obs_dim = obs.shape
    ens = GaussianEnsemble(obs_dim, n_actions, cfg.n_ens, cfg.ens_hidden, seed)
    o, a = torch.from_numpy(obs), torch.from_numpy(acts)
    target = torch.from_numpy(np.concatenate([next_obs - obs, rewards[:, None]], axis=1))
    x_raw = torch.cat([o, F.one_hot(a, n_actions).float()], dim=1)
    ens.in_mean.copy_(x_raw.mean(0))
    ens.in_std.copy_(_safe_std(x_raw))
    ens.out_mean.copy_(target.mean(0))
    ens.out_std.copy_(_safe_std(target))
    x = ens.inputs(o, a)
    y = (target - ens.out_mean) / ens.out_std

    rng = np.random.default_rng(seed)
    batch = min(cfg.batch_size, n)
    optim = torch.optim.Adam(ens.parameters(), lr=cfg.ens_lr)
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        ens.train()
        for _ in range(cfg.ens_epochs):
            order = torch.from_numpy(np.stack([rng.permutation(n) for _ in range(cfg.n_ens)]))
            for start in range(0, n, batch):
                idx = order[:, start:start + batch]
                loss = gaussian_nll(ens, x[idx], y[idx])
                optim.zero_grad()
                loss.backward()
                optim.step()
    finally:
        torch.set_num_threads(prev_threads)
    ens.eval()
    return ens


def _safe_std(t: torch.Tensor) -> torch.Tensor:
    std = t.std(0, unbiased=False)
    return torch.where(std < 1e-6, torch.ones_like(std), std)


def gaussian_nll(ens: GaussianEnsemble, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Each row's NLL under its member's diagonal Gaussian (summed over outputs, constant dropped), averaged over
    members and rows, plus the log-std bound penalty.

    The sum over outputs matters: with a per-output mean the likelihood's pull on one output's bound is 1/outputs,
    which for football's 312 outputs is weaker than the penalty's 0.01, so the penalty raised the lower bound
    past the data's noise and every predicted std grew each epoch (R_T 129 at the paper's scale)."""
    mean, logstd = ens(x)
    nll = (0.5 * ((mean - y) ** 2 * torch.exp(-2 * logstd)) + logstd).sum(-1)
    bounds = LOGSTD_BOUND_WEIGHT * (ens.max_logstd.sum() - ens.min_logstd.sum())
    return nll.mean() + bounds


def uncertainties(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray,
                  chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(R_T, R_R), float32 (N,): max over members of the L2 norm of the next-state std, and of the reward std."""
    obs, acts = _check(obs, actions, ens.n_actions)
    if obs.shape[1] != ens.obs_dim:
        raise ValueError(f"obs has {obs.shape[1]} columns, the ensemble was fitted on {ens.obs_dim}")
    r_t, r_r = [], []
    for start in range(0, obs.shape[0], chunk):
        _, std = ens.predict(obs[start:start + chunk], acts[start:start + chunk])
        r_t.append(np.linalg.norm(std[..., : ens.obs_dim], axis=-1).max(axis=0))
        r_r.append(std[..., ens.obs_dim].max(axis=0))
    return np.concatenate(r_t).astype(np.float32), np.concatenate(r_r).astype(np.float32)
