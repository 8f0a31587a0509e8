"""The built-in players of Blackjack: the optimal policy, a dealer-mimic, and random. Each knows its move
distribution, so the exact evaluation can value it."""

from __future__ import annotations

from typing import Any

import numpy as np

from uri_blackjack.cards import DEALER_STANDS
from uri_blackjack.exact import optimal_action
from uri_blackjack.state import HIT, STICK, parse_state
from uri_core.api import Opponent


class _Known(Opponent):
    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        dist = self.distribution(state)
        moves = sorted(dist)
        return int(moves[int(rng.choice(len(moves), p=[dist[m] for m in moves]))])

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        raise NotImplementedError


class OptimalPlayer(_Known):
    """The best hit/stick move of every state, from the dynamic programme over the infinite deck."""

    name = "optimal"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        s = parse_state(state)
        return {optimal_action(s["player_sum"], s["usable_ace"], s["dealer_card"]): 1.0}


class DealerMimic(_Known):
    """Plays the dealer's rule: hits below 17, whatever the dealer shows."""

    name = "dealer-mimic"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        return {HIT if parse_state(state)["player_sum"] < DEALER_STANDS else STICK: 1.0}


class RandomPlayer(_Known):
    name = "random"

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        return {STICK: 0.5, HIT: 0.5}


class Dealer(Opponent):
    """The other side of every hand: Blackjack-v1's dealer, who draws below 17. The environment plays her, so
    she is never asked for a move."""

    name = "dealer"

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        raise RuntimeError("the dealer's moves are the environment's own; she is never asked to act")
