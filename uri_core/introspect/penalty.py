"""The uncertainty penalty, in one place: how much of each reward a doubt takes away (paper section 5.4)."""

from __future__ import annotations

import numpy as np

from uri_core.settings import IntrospectSettings


def penalised_rewards(rewards: np.ndarray, r_t: np.ndarray, r_r: np.ndarray, eta_t: float,
                      eta_r: float) -> np.ndarray:
    """r - eta_R R_R - eta_T R_T, float32 (N,)."""
    r = np.asarray(rewards, dtype=np.float32)
    t = np.asarray(r_t, dtype=np.float32)
    u = np.asarray(r_r, dtype=np.float32)
    if r.ndim != 1 or t.shape != r.shape or u.shape != r.shape:
        raise ValueError(f"rewards, r_t and r_r must be 1-d of one length; got {r.shape}, {t.shape}, {u.shape}")
    for name, arr in (("rewards", r), ("r_t", t), ("r_r", u)):
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} holds NaN or infinite values")
    if (t < 0).any() or (u < 0).any():
        raise ValueError("uncertainties r_t and r_r must be non-negative (they are standard deviations)")
    if eta_t < 0 or eta_r < 0:
        raise ValueError(f"eta_t and eta_r must be non-negative, got {eta_t} and {eta_r}")
    return (r - np.float32(eta_r) * u - np.float32(eta_t) * t).astype(np.float32)


def penalty_weights(rewards: np.ndarray, r_t: np.ndarray, r_r: np.ndarray, cfg: IntrospectSettings) -> tuple[float, float]:
    """(eta_T, eta_R): the numbers the settings give, or for "auto" the rule

        eta_X = (penalty_share / 2) * std(r) / mean(R_X)

    so that each term's mean penalty is penalty_share / 2 (1/8 by default) of the rewards' std, and both together
    a quarter of it. A doubt then shifts a value by a fraction of what the rewards tell apart, instead of acting
    as a cost per move whatever the data's scale (R_T is in state units, R_R in reward units). Where the rewards
    or the uncertainty do not vary (std or mean 0) the weight is 0."""
    spread = float(np.std(np.asarray(rewards, dtype=np.float64)))

    def weight(given: float | str, values: np.ndarray) -> float:
        if given != "auto":
            return float(given)
        mean = float(np.mean(values))
        return cfg.penalty_share / 2 * spread / mean if mean > 0 and spread > 0 else 0.0

    return weight(cfg.eta_t, r_t), weight(cfg.eta_r, r_r)
