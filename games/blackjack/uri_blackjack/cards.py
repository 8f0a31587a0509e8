"""The mechanics of Blackjack-v1's cards, as its sim_info states them: an infinite deck, ace to king equally
likely, jack, queen and king worth ten, an ace worth one or eleven.

A hand is (total, soft): its best total and whether an ace in it counts eleven (gymnasium's "usable ace").
That pair is all a hand's future depends on, so the exact evaluation, the environment's state and the
simulator's arithmetic all use it.
"""

from __future__ import annotations

from functools import cache

CARDS = tuple(range(1, 11))                                     # ace (1) .. ten
P_CARD = {c: (4 / 13 if c == 10 else 1 / 13) for c in CARDS}    # ten, jack, queen, king all count ten
DEALER_STANDS = 17                                              # Blackjack-v1's dealer draws below 17


def add_card(total: int, soft: bool, card: int) -> tuple[int, bool]:
    """The hand after one more card (its total may pass 21: a bust)."""
    if card not in CARDS:
        raise ValueError(f"a card is worth 1 (an ace) to 10, got {card!r}")
    total += card
    if card == 1 and not soft and total + 10 <= 21:
        return total + 10, True
    if soft and total > 21:
        return total - 10, False
    return total, soft


def hand_of(cards: list[int]) -> tuple[int, bool]:
    total, soft = 0, False
    for card in cards:
        total, soft = add_card(total, soft, card)
    return total, soft


@cache
def dealer_finals(up_card: int, stands: int = DEALER_STANDS) -> dict[int, float]:
    """The distribution of the dealer's final total (22 and more: a bust, kept as its total) from her up card,
    when she draws below `stands` (a soft total counts high, so she stands on soft 17)."""
    out: dict[int, float] = {}

    def walk(total: int, soft: bool, p: float) -> None:
        if total >= stands:
            out[total] = out.get(total, 0.0) + p
            return
        for card, pc in P_CARD.items():
            walk(*add_card(total, soft, card), p * pc)

    walk(*hand_of([up_card]), 1.0)
    return out
