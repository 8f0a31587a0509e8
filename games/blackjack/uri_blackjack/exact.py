"""Exact evaluation: a player's expected return against Blackjack-v1's dealer, by dynamic programming over
the infinite deck, and the optimal hit/stick policy.

A hand's future depends only on (total, soft, dealer's up card), so the value of a player whose move
distribution is known is a recursion over those states: sticking compares the total with the dealer's final
total (cards.dealer_finals), hitting averages over the next card. Totals only grow (a soft hand turning
hard loses ten but has drawn more), so the recursion ends. Blackjack-v1 is registered with sab=True (Sutton
and Barto's rule): a natural (an ace and a ten-card dealt) that sticks wins unless the dealer's two cards are
a natural too; a first deal of soft 21 is always a natural, and no later soft 21 is.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from uri_blackjack.cards import CARDS, DEALER_STANDS, P_CARD, add_card, dealer_finals, hand_of
from uri_blackjack.state import HIT, STICK, make_state

Outcome = tuple[float, float, float]          # (win, push, loss) probabilities
Policy = Callable[[dict], dict[int, float] | None]


def stick_outcome(total: int, up_card: int, stands: int = DEALER_STANDS) -> Outcome:
    win = push = loss = 0.0
    for final, p in dealer_finals(up_card, stands).items():
        if final > 21 or final < total:
            win += p
        elif final == total:
            push += p
        else:
            loss += p
    return win, push, loss


def natural_outcome(up_card: int) -> Outcome:
    """A natural that sticks: a push against a dealer's natural (her hole card completes one), else a win."""
    push = P_CARD[10] if up_card == 1 else P_CARD[1] if up_card == 10 else 0.0
    return 1.0 - push, push, 0.0


def deals() -> list[tuple[float, int, bool, int]]:
    """(probability, total, soft, up card) of every first deal: two cards to the player, one up to the dealer."""
    out: dict[tuple[int, bool, int], float] = {}
    for a in CARDS:
        for b in CARDS:
            total, soft = hand_of([a, b])
            for up in CARDS:
                key = (total, soft, up)
                out[key] = out.get(key, 0.0) + P_CARD[a] * P_CARD[b] * P_CARD[up]
    return [(p, t, s, u) for (t, s, u), p in out.items()]


def _mix(parts: list[tuple[float, Outcome]]) -> Outcome:
    return tuple(sum(w * o[i] for w, o in parts) for i in range(3))  # type: ignore[return-value]


def outcome(policy: Policy) -> Outcome | None:
    """(win, push, loss) of `policy` (state -> move distribution, or None where it is not known) over the
    first deal; None where the policy's distribution is unknown at some reachable state."""

    class Unknown(Exception):
        pass

    @cache
    def value(total: int, soft: bool, up: int) -> Outcome:
        dist = policy(make_state(total, soft, up))
        if dist is None:
            raise Unknown
        parts: list[tuple[float, Outcome]] = []
        if dist.get(STICK, 0.0) > 0:
            parts.append((dist[STICK], stick_outcome(total, up)))
        if dist.get(HIT, 0.0) > 0:
            parts.append((dist[HIT], hit_outcome(total, soft, up)))
        return _mix(parts)

    def hit_outcome(total: int, soft: bool, up: int) -> Outcome:
        parts = []
        for card, p in P_CARD.items():
            t, s = add_card(total, soft, card)
            parts.append((p, (0.0, 0.0, 1.0) if t > 21 else value(t, s, up)))
        return _mix(parts)

    def first(total: int, soft: bool, up: int) -> Outcome:
        if (total, soft) != (21, True):
            return value(total, soft, up)
        dist = policy(make_state(total, soft, up))
        if dist is None:
            raise Unknown
        return _mix([(dist.get(STICK, 0.0), natural_outcome(up)), (dist.get(HIT, 0.0), hit_outcome(total, soft, up))])

    try:
        return _mix([(p, first(t, s, u)) for p, t, s, u in deals()])
    except Unknown:
        return None


@cache
def best(total: int, soft: bool, up: int) -> tuple[float, int]:
    """(expected return, best move) of a state where the player acts, sticking where the two tie."""
    win, _, loss = stick_outcome(total, up)
    hit = 0.0
    for card, p in P_CARD.items():
        t, s = add_card(total, soft, card)
        hit += p * (-1.0 if t > 21 else best(t, s, up)[0])
    return (win - loss, STICK) if win - loss >= hit else (hit, HIT)


def optimal_action(total: int, soft: bool, up: int) -> int:
    """The best move of a state; sticking on soft 21, the best move of any soft 21, is also a natural's."""
    return best(total, soft, up)[1]
