"""What a user reads to judge the uncertainty: is it spread over the data, is any bound or member in charge,
is the penalty a doubt or a cost per move, and (with the simulated provider) does it find the injected faults."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from uri_core.introspect.ensemble import GaussianEnsemble, state_std_norm

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
AT_BOUND = 0.01       # a log std this close to a bound counts as at it
FLAT_CV = 0.05        # below this coefficient of variation the penalty is nearly one constant
COST_SHARE = 0.25     # above this share of the rewards' std the mean penalty acts as a cost per move


def auc(scores: np.ndarray, positive: np.ndarray) -> float | None:
    """The probability that a random positive row scores above a random negative one (ties count half);
    None when either class is empty."""
    from scipy.stats import rankdata

    scores, positive = np.asarray(scores, dtype=np.float64), np.asarray(positive, dtype=bool)
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return None
    ranks = rankdata(scores)
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def summary(values: np.ndarray) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    mean = float(v.mean())
    out = {"mean": mean, "std": float(v.std()), "cv": float(v.std() / mean) if mean > 0 else 0.0,
           "max": float(v.max())}
    out |= {f"q{round(q * 100):02d}": float(np.quantile(v, q)) for q in QUANTILES}
    return {k: round(x, 5) for k, x in out.items()}


def ensemble_report(ens: GaussianEnsemble, obs: np.ndarray, actions: np.ndarray, chunk: int = 4096) -> dict[str, Any]:
    """Per-member medians of ||sigma^T|| and sigma^r, the share of predictions at a log-std bound, each output's
    bound gap, and the fit's log."""
    obs = np.asarray(obs, dtype=np.float32)
    acts = np.asarray(actions)
    state_norm, reward_std, at_state, at_reward = [], [], [], []
    low, high = ens.min_logstd.detach(), ens.max_logstd.detach()
    active = ens.mask > 0
    with torch.no_grad():
        for start in range(0, len(obs), chunk):
            o, a = obs[start:start + chunk], acts[start:start + chunk]
            _, std = ens.predict(o, a)
            state_norm.append(state_std_norm(std, ens.obs_dim))
            reward_std.append(std[..., ens.obs_dim])
            _, logstd = ens(ens.inputs(torch.as_tensor(o), torch.as_tensor(a)))
            bound = ((logstd - low).abs() < AT_BOUND) | ((high - logstd).abs() < AT_BOUND)
            at_state.append(bound[..., : ens.obs_dim][..., active[: ens.obs_dim]].float().mean(-1).numpy())
            at_reward.append(bound[..., ens.obs_dim].float().numpy())
    state_norm, reward_std = np.concatenate(state_norm, axis=1), np.concatenate(reward_std, axis=1)
    at_state, at_reward = np.concatenate(at_state, axis=1), np.concatenate(at_reward, axis=1)
    gaps = ens.bound_gaps()
    elites = set(ens.elites.tolist())
    state_gaps = gaps[:, : ens.obs_dim][:, active[: ens.obs_dim].numpy()]
    members = [{"member": i, "elite": i in elites,
                "median_state_std_norm": round(float(np.median(state_norm[i])), 5),
                "median_reward_std": round(float(np.median(reward_std[i])), 5),
                "share_at_bound_state": round(float(at_state[i].mean()), 4),
                "share_at_bound_reward": round(float(at_reward[i].mean()), 4),
                "bound_gap_reward": round(float(gaps[i, ens.obs_dim]), 4),
                "bound_gap_state_min": round(float(state_gaps[i].min()), 4) if state_gaps.size else None,
                "bound_gap_state_median": round(float(np.median(state_gaps[i])), 4) if state_gaps.size else None}
               for i in range(ens.members)]
    log = getattr(ens, "fit_log", None)
    return {"members": members, "fit": vars(log) if log is not None else None,
            "bounds_ordered": bool((gaps > 0).all()),
            "share_at_bound_reward": round(float(at_reward[sorted(elites)].mean()), 4),
            "share_at_bound_state": round(float(at_state[sorted(elites)].mean()), 4)}


def penalty_report(rewards: np.ndarray, r_t: np.ndarray, r_r: np.ndarray, eta_t: float, eta_r: float) -> dict:
    penalty = eta_t * np.asarray(r_t, np.float64) + eta_r * np.asarray(r_r, np.float64)
    reward_std = float(np.std(rewards))
    return {"eta_t": round(eta_t, 6), "eta_r": round(eta_r, 6), "penalty": summary(penalty),
            "reward_std": round(reward_std, 5), "reward_mean_abs": round(float(np.abs(rewards).mean()), 5),
            "penalty_mean_over_reward_std": round(float(penalty.mean()) / reward_std, 4) if reward_std > 0 else None}


def ceiling(keys: list[Any], positive: np.ndarray) -> float | None:
    """The AUC of each row's leave-one-out fault rate among the rows of its (s, a): about the best any function
    of (s, a) alone, such as R_T and R_R, can do (a row whose (s, a) occurs once scores the overall rate)."""
    positive = np.asarray(positive, dtype=float)
    groups: dict[Any, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    score = np.full(len(positive), positive.mean())
    for rows in groups.values():
        if len(rows) > 1:
            total = positive[rows].sum()
            score[rows] = (total - positive[rows]) / (len(rows) - 1)
    return auc(score, positive.astype(bool))


def fault_report(sim_fault: list[str], r_t: np.ndarray, r_r: np.ndarray,
                 residual: tuple[np.ndarray, np.ndarray] | None = None,
                 keys: list[Any] | None = None) -> dict[str, Any] | None:
    """How well the uncertainties rank the rows the simulated provider made wrong (AUC; 0.5 is chance), and
    with `keys` (one hashable (s, a) per row) the ceiling of any score that sees (s, a) alone."""
    faults = [set(f.split(",")) if f else set() for f in sim_fault]
    if not any(faults):
        return None
    state = np.array(["state" in f for f in faults])
    reward = np.array(["reward" in f for f in faults])
    out: dict[str, Any] = {"rows": len(faults), "state_faults": int(state.sum()), "reward_faults": int(reward.sum()),
                           "action_faults": int(sum("action" in f for f in faults)),
                           "auc_r_t_state": auc(r_t, state), "auc_r_r_reward": auc(r_r, reward)}
    if residual is not None:
        out |= {"auc_residual_state": auc(residual[0], state), "auc_residual_reward": auc(residual[1], reward)}
    if keys is not None:
        out |= {"ceiling_state": ceiling(keys, state), "ceiling_reward": ceiling(keys, reward)}
    return {k: round(v, 4) if isinstance(v, float) else v for k, v in out.items()}


def warnings(r_t: np.ndarray, r_r: np.ndarray, penalty: dict[str, Any]) -> list[str]:
    """One line per problem a user should know of before trusting the penalty."""
    out = []
    for name, values in (("R_T", r_t), ("R_R", r_r)):
        cv = summary(values)["cv"]
        if cv < FLAT_CV:
            out.append(f"{name} is nearly constant (coefficient of variation {cv:.3f} < {FLAT_CV}): its penalty "
                       "lowers every reward alike and points at no transition")
    share = penalty["penalty_mean_over_reward_std"]
    if share is not None and share > COST_SHARE:
        out.append(f"the mean penalty is {share:.2f} of the rewards' std (above {COST_SHARE}): it acts as a cost "
                   "per move; lower introspect.eta_t / eta_r or leave them on auto")
    return out
