"""Uncertainty of the imagined dynamics and rewards: an ensemble of Gaussian MLPs (paper section 5.4, F.5).

Each member maps (state vector, one-hot action) to a diagonal Gaussian over (next state - state, reward). The
ensemble is fitted the way MBPO and MOPO fit theirs:

- each member trains on its own bootstrap of the training rows, by Gaussian negative log-likelihood, with
  weight decay per layer and learned soft bounds on the log std;
- a holdout (20% of the rows, at most 1,000) is set aside; after every epoch each member's holdout NLL is
  measured, a member's weights are kept from its best epoch, and training stops when no member has improved by
  1% for `ens_patience` epochs (or after `ens_epochs`);
- the elites are the `n_elites` members with the lowest holdout NLL; only they give the uncertainty, so a
  member that diverged for a while sets nothing.

Target dimensions that never change in the data (a state feature that is constant, or a change that is always
zero) are masked out of the likelihood and predicted with std 0: they carry no doubt.

The uncertainties, as in MOPO and the paper, are maxima over members of each member's predicted std:

    R_T(s, a) = max_e || sigma_e^T(s, a) ||_2      over the state dims that vary, in the data's units
    R_R(s, a) = max_e sigma_e^r(s, a)

`residual_scores` gives a row-level alternative that looks at the stored target too (`introspect.uncertainty
= "residual"`, off by default).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from uri_core.settings import IntrospectSettings

LOGSTD_BOUND_WEIGHT = 0.01
# MBPO's weight decay of its hidden and output layers (2.5e-5, 5e-5, 7.5e-5, ..., 1e-4), for our four layers
WEIGHT_DECAY = (2.5e-5, 5e-5, 7.5e-5, 1e-4)
HOLDOUT_MAX = 1000
MIN_IMPROVEMENT = 0.01
CONSTANT_STD = 1e-6
# MBPO's log-variance bounds (0.5, -10), halved for log std
MAX_LOGSTD_INIT, MIN_LOGSTD_INIT = 0.25, -5.0


class EnsembleLinear(nn.Module):
    """One linear layer per member, applied to (members, batch, features) in a single batched matmul."""

    def __init__(self, members: int, fin: int, fout: int, generator: torch.Generator):
        super().__init__()
        bound = 1.0 / math.sqrt(fin)
        self.weight = nn.Parameter((torch.rand(members, fin, fout, generator=generator) * 2 - 1) * bound)
        self.bias = nn.Parameter((torch.rand(members, 1, fout, generator=generator) * 2 - 1) * bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


def _softplus_inverse(y: float) -> float:
    return y + math.log(-math.expm1(-y))


class GaussianEnsemble(nn.Module):
    """N_ens Gaussian MLPs of 4 layers (3 hidden SiLU layers + output), trained as one batched module.

    forward() works in normalised units and returns (mean, log_std) of shape (members, B, obs_dim + 1):
    the first obs_dim outputs are the next-state change, the last is the reward. predict() returns them in
    the data's units, with the next state as a state (not a change), and std 0 on masked outputs.

    Each member has its own log-std bounds per output. The lower bound is the upper bound less a positive gap
    (min = max - softplus(gap)), so the two can never cross; the bounds' penalty 0.01 (sum max - sum min) is
    MOPO's.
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
        self.max_logstd = nn.Parameter(torch.full((members, 1, fout), MAX_LOGSTD_INIT))
        gap = _softplus_inverse(MAX_LOGSTD_INIT - MIN_LOGSTD_INIT)
        self.logstd_gap = nn.Parameter(torch.full((members, 1, fout), gap))
        self.register_buffer("in_mean", torch.zeros(fin))
        self.register_buffer("in_std", torch.ones(fin))
        self.register_buffer("out_mean", torch.zeros(fout))
        self.register_buffer("out_std", torch.ones(fout))
        self.register_buffer("mask", torch.ones(fout))       # 0 on outputs that never vary in the data
        self.register_buffer("elites", torch.arange(members))

    @property
    def min_logstd(self) -> torch.Tensor:
        return self.max_logstd - F.softplus(self.logstd_gap)

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        one_hot = F.one_hot(actions.long(), self.n_actions).to(obs.dtype)
        return (torch.cat([obs, one_hot], dim=-1) - self.in_mean) / self.in_std

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.members, -1, -1)
        for layer in self.layers[:-1]:
            x = F.silu(layer(x))
        mean, raw = self.layers[-1](x).chunk(2, dim=-1)
        high, low = self.max_logstd, self.min_logstd
        logstd = high - F.softplus(high - raw)
        logstd = low + F.softplus(logstd - low)
        return mean, logstd

    @torch.no_grad()
    def predict(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-member mean and std of (next state, reward) in the data's units: two (members, N, obs_dim + 1)."""
        o = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        mean, logstd = self(self.inputs(o, torch.as_tensor(np.asarray(actions))))
        mean = mean * self.out_std * self.mask + self.out_mean
        mean[..., : self.obs_dim] += o
        return mean.numpy(), (logstd.exp() * self.out_std * self.mask).numpy()

    @torch.no_grad()
    def bound_gaps(self) -> np.ndarray:
        """(members, obs_dim + 1): each member's max - min log std per output (always positive)."""
        return F.softplus(self.logstd_gap).squeeze(1).numpy()


@dataclass
class FitLog:
    """What fitting did: epochs run, each member's best holdout NLL and its epoch, the elites, masked outputs."""

    epochs: int
    holdout_rows: int
    holdout_nll: list[float]
    best_epoch: list[int]
    elites: list[int]
    masked_outputs: int
    stopped_early: bool
    train_nll: list[float] = field(default_factory=list)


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


def _targets(obs: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray) -> np.ndarray:
    if next_obs.shape != obs.shape:
        raise ValueError(f"next_obs has shape {next_obs.shape}, expected {obs.shape}")
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be 1-d, got shape {rewards.shape}")
    return np.concatenate([next_obs - obs, rewards[:, None]], axis=1)


def n_elites(cfg: IntrospectSettings) -> int:
    """cfg.n_elites, or MBPO's share (5 of 7) of the members."""
    if cfg.n_elites is not None:
        return min(cfg.n_elites, cfg.n_ens)
    return max(1, round(cfg.n_ens * 5 / 7))


def fit_ensemble(obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray, n_actions: int,
                 cfg: IntrospectSettings, seed: int,
                 progress: Callable[[int, float, int], None] | None = None) -> GaussianEnsemble:
    """Fit cfg.n_ens members (module docstring); `ens.fit_log` says what happened. `progress(epoch, train NLL,
    members improved on the holdout)` is called after every epoch."""
    obs, acts, next_obs, rewards = _check(obs, actions, n_actions, next_obs=next_obs, rewards=rewards)
    target = _targets(obs, next_obs, rewards)
    n, obs_dim = obs.shape
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    n_hold = min(int(n * cfg.ens_holdout), HOLDOUT_MAX) if n >= 10 else 0
    hold, train = order[:n_hold], order[n_hold:]

    ens = GaussianEnsemble(obs_dim, n_actions, cfg.n_ens, cfg.ens_hidden, seed)
    o, a = torch.from_numpy(obs), torch.from_numpy(acts)
    y_raw = torch.from_numpy(target)
    x_raw = torch.cat([o, F.one_hot(a, n_actions).float()], dim=1)
    tr = torch.from_numpy(train)
    ens.in_mean.copy_(x_raw[tr].mean(0))
    ens.in_std.copy_(_safe_std(x_raw[tr]))
    spread = y_raw.std(0, unbiased=False)
    ens.mask.copy_((spread > CONSTANT_STD).float())
    ens.out_mean.copy_(y_raw[tr].mean(0))
    ens.out_std.copy_(_safe_std(y_raw[tr]))
    x = ens.inputs(o, a)
    y = (y_raw - ens.out_mean) / ens.out_std

    batch = min(cfg.batch_size, len(train))
    optim = torch.optim.Adam(ens.parameters(), lr=cfg.ens_lr)
    boot = torch.from_numpy(train[rng.integers(0, len(train), size=(cfg.n_ens, len(train)))])
    best = [math.inf] * cfg.n_ens
    best_epoch = [0] * cfg.n_ens
    snapshot = copy.deepcopy(ens.state_dict())
    since, epoch, train_nll = 0, 0, []
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        while epoch < cfg.ens_epochs and (n_hold == 0 or since < cfg.ens_patience):
            epoch += 1
            ens.train()
            boot = boot[:, torch.from_numpy(rng.permutation(len(train)))]
            losses = []
            for start in range(0, len(train), batch):
                idx = boot[:, start:start + batch]
                nll = gaussian_nll(ens, x[idx], y[idx]).mean()
                loss = nll + _decay_loss(ens) + _bounds_loss(ens)
                optim.zero_grad()
                loss.backward()
                optim.step()
                losses.append(float(nll.detach()))
            train_nll.append(float(np.mean(losses)))
            if n_hold == 0:
                continue
            ens.eval()
            with torch.no_grad():
                holdout = gaussian_nll(ens, x[hold], y[hold]).mean(1).numpy()
            improved = [i for i in range(cfg.n_ens) if best[i] - holdout[i] > MIN_IMPROVEMENT * abs(best[i])
                        or math.isinf(best[i])]
            if progress is not None:
                progress(epoch, train_nll[-1], len(improved))
            state = ens.state_dict()
            for i in improved:
                best[i], best_epoch[i] = float(holdout[i]), epoch
                for name, value in state.items():
                    if _per_member(name):
                        snapshot[name][i] = value[i]
            since = 0 if improved else since + 1
    finally:
        torch.set_num_threads(prev_threads)
    ens.eval()
    if n_hold:
        current = ens.state_dict()
        ens.load_state_dict({k: (snapshot[k] if _per_member(k) else current[k]) for k in current})
        elites = _elites(ens, x[hold], y[hold], n_elites(cfg))
    else:
        elites = list(range(n_elites(cfg)))
    ens.elites = torch.tensor(elites)
    ens.fit_log = FitLog(epochs=epoch, holdout_rows=n_hold, holdout_nll=[round(b, 4) for b in best],
                         best_epoch=best_epoch, elites=elites, masked_outputs=int((ens.mask == 0).sum()),
                         stopped_early=epoch < cfg.ens_epochs, train_nll=[round(v, 4) for v in train_nll])
    return ens


def _elites(ens: GaussianEnsemble, x: torch.Tensor, y: torch.Tensor, k: int) -> list[int]:
    with torch.no_grad():
        nll = gaussian_nll(ens, x, y).mean(1).numpy()
    return sorted(np.argsort(nll, kind="stable")[:k].tolist())


def select_elites(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
                  rewards: np.ndarray, k: int) -> list[int]:
    """Make the `k` members with the lowest NLL on these (held-out) rows the elites; returns them."""
    obs, acts, next_obs, rewards = _check(obs, actions, ens.n_actions, next_obs=next_obs, rewards=rewards)
    o = torch.from_numpy(obs)
    y = (torch.from_numpy(_targets(obs, next_obs, rewards)) - ens.out_mean) / ens.out_std
    ens.elites = torch.tensor(_elites(ens, ens.inputs(o, torch.from_numpy(acts)), y, k))
    return ens.elites.tolist()


def _per_member(name: str) -> bool:
    return name.startswith("layers.") or name in ("max_logstd", "logstd_gap")


def _safe_std(t: torch.Tensor) -> torch.Tensor:
    std = t.std(0, unbiased=False)
    return torch.where(std < CONSTANT_STD, torch.ones_like(std), std)


def gaussian_nll(ens: GaussianEnsemble, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(members, rows): each row's NLL under its member's diagonal Gaussian, summed over the unmasked outputs
    (constant dropped).

    The sum over outputs matters: with a per-output mean the likelihood's pull on one output's bound is 1/outputs,
    which for football's 312 outputs is weaker than the bounds' penalty of 0.01, so the penalty raised the lower
    bound past the data's noise and every predicted std grew each epoch."""
    mean, logstd = ens(x)
    per_output = 0.5 * (mean - y) ** 2 * torch.exp(-2 * logstd) + logstd
    return (per_output * ens.mask).sum(-1)


def _bounds_loss(ens: GaussianEnsemble) -> torch.Tensor:
    gap = (ens.max_logstd - ens.min_logstd) * ens.mask
    return LOGSTD_BOUND_WEIGHT * gap.sum() / ens.members


def _decay_loss(ens: GaussianEnsemble) -> torch.Tensor:
    """MBPO's L2 decay of each layer's weights, per member (the NLL is a mean over members, so is this)."""
    total = sum(wd * 0.5 * (layer.weight ** 2).sum() for wd, layer in zip(WEIGHT_DECAY, ens.layers, strict=True))
    return total / ens.members


def state_std_norm(std: np.ndarray, obs_dim: int) -> np.ndarray:
    """|| sigma^T ||_2 per member and row: the L2 norm of the next-state std (masked dims are 0)."""
    return np.linalg.norm(std[..., :obs_dim], axis=-1)


def uncertainties(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray,
                  chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(R_T, R_R), float32 (N,): the max over elites of the next-state std's L2 norm, and of the reward std."""
    r_t, r_r = [], []
    for std in _chunks(ens, obs, actions, chunk, lambda mean, std, rows: std):
        r_t.append(state_std_norm(std, ens.obs_dim).max(axis=0))
        r_r.append(std[..., ens.obs_dim].max(axis=0))
    return np.concatenate(r_t).astype(np.float32), np.concatenate(r_r).astype(np.float32)


def residual_scores(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
                    rewards: np.ndarray, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Row-level doubt (beyond the paper), float32 (N,) each: how far the stored target lies from what the
    elites predict, in their predicted stds, averaged over elites.

    State: the largest, over the varying dims, of |next_state - mean_e| / sigma_e (a wrong next state is
    usually wrong in a few dims, which a mean over all of them would dilute); reward: |r - mean_e| / sigma_e.
    Unlike R_T and R_R, which are functions of (s, a) alone, this looks at the row itself, so it can tell a
    wrong row from a right one at the same (s, a)."""
    obs, acts, next_obs, rewards = _check(obs, actions, ens.n_actions, next_obs=next_obs, rewards=rewards)
    target = np.concatenate([next_obs, rewards[:, None]], axis=1)
    active = ens.mask.numpy()[: ens.obs_dim] > 0

    def score(mean: np.ndarray, std: np.ndarray, rows: slice) -> tuple[np.ndarray, np.ndarray]:
        z = np.abs(target[rows] - mean) / np.maximum(std, 1e-6)
        state = z[..., : ens.obs_dim][..., active]
        z_t = state.max(-1) if state.shape[-1] else np.zeros(z.shape[:-1], np.float32)
        return z_t.mean(axis=0), z[..., ens.obs_dim].mean(axis=0)

    parts = list(_chunks(ens, obs, acts, chunk, score))
    return (np.concatenate([p[0] for p in parts]).astype(np.float32),
            np.concatenate([p[1] for p in parts]).astype(np.float32))


def _chunks(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray, chunk: int, fn):
    obs, acts = _check(obs, actions, ens.n_actions)
    if obs.shape[1] != ens.obs_dim:
        raise ValueError(f"obs has {obs.shape[1]} columns, the ensemble was fitted on {ens.obs_dim}")
    elites = ens.elites.numpy()
    for start in range(0, obs.shape[0], chunk):
        rows = slice(start, start + chunk)
        mean, std = ens.predict(obs[rows], acts[rows])
        yield fn(mean[elites], std[elites], rows)
