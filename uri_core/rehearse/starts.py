"""The states rehearsal starts its trajectories from: the game's initial states, with the share
`rehearse.sampled_starts` of them (at random positions, a fixed count) drawn from its state space instead."""

from __future__ import annotations

from typing import Any

import numpy as np

from uri_core.domain import Domain


def start_states(domain: Domain, n: int, seed: int, sampled_share: float) -> list[dict[str, Any]]:
    """`n` start states; round(sampled_share * n) of them from `domain.sampled_states`, the rest from
    `domain.initial_states`, the same for the same arguments."""
    if not 0.0 <= sampled_share <= 1.0:
        raise ValueError(f"rehearse.sampled_starts must be in [0, 1], got {sampled_share}")
    n_sampled = round(sampled_share * n)
    if n_sampled == 0:
        return domain.initial_states(n, seed)
    sampled = iter(domain.sampled_states(n_sampled, seed))
    initial = iter(domain.initial_states(n - n_sampled, seed))
    where = set(np.random.default_rng([seed, n]).choice(n, size=n_sampled, replace=False).tolist())
    return [next(sampled) if i in where else next(initial) for i in range(n)]
