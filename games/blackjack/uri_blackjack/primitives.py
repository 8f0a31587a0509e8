"""The perception primitives of Blackjack: everything the simulator's pseudocode can see of a hand.

A state is the dict of state.py. These are the names the pseudocode may use, and all the simulator knows of
the game besides the card mechanics its sim_info states (an infinite deck, ace to king equally likely, a
picture card worth ten, an ace worth one or eleven, a hit adds one card, a stick ends the player's turn):

| name | what it is |
|---|---|
| `HIT`, `STICK` | the moves 1 and 0 |
| `total(state)` | the player's best total (over 21: bust) |
| `soft(state)` | whether an ace in the player's hand counts eleven |
| `dealer_card(state)` | the dealer's up card, 1 (an ace) to 10 |
| `dealer_total(state)` | the dealer's final total, 0 while she has not played |
| `score(state)`, `dealer_score(state)` | the player's and the dealer's total where it counts: 0 when bust (over 21) or not played |
| `finished(state)` | whether the hand is over |
| `hand_over()` | a dynamics rule's answer: the hand ends here |
| `dealer_stands_at(n)` | a dynamics rule's answer: the dealer draws until her total is n or more |
| `avoid(move)` | states that the move is not to be played (a prohibition) |

Nothing here knows which move is good, what the dealer does, or what a hand is worth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uri_blackjack.state import HIT, STICK


@dataclass(frozen=True)
class HandOver:
    """A dynamics rule's answer: the player's hand ends with this draw."""


@dataclass(frozen=True)
class DealerRule:
    """A dynamics rule's answer: the dealer draws until her total reaches `stands`."""

    stands: int


def total(state: Any) -> int:
    return int(state["player_sum"])


def soft(state: Any) -> bool:
    return bool(state["usable_ace"])


def dealer_card(state: Any) -> int:
    return int(state["dealer_card"])


def dealer_total(state: Any) -> int:
    return int(state.get("dealer_total", 0) or 0)


def score(state: Any) -> int:
    return total(state) if total(state) <= 21 else 0


def dealer_score(state: Any) -> int:
    return dealer_total(state) if dealer_total(state) <= 21 else 0


def finished(state: Any) -> bool:
    return bool(state.get("done", False))


def hand_over() -> HandOver:
    return HandOver()


def dealer_stands_at(n: int) -> DealerRule:
    return DealerRule(int(n))


def table() -> dict[str, Any]:
    """The names the pseudocode sees (without `avoid`, which a role binds)."""
    return {"HIT": HIT, "STICK": STICK, "total": total, "soft": soft, "dealer_card": dealer_card,
            "dealer_total": dealer_total, "score": score, "dealer_score": dealer_score, "finished": finished, "hand_over": hand_over,
            "dealer_stands_at": dealer_stands_at}
