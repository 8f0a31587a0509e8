"""A Blackjack state as the prompts, the checks and the policy network see it.

{"player_sum": 4..31, "usable_ace": bool, "dealer_card": 1..10 (1 is an ace), "dealer_total": 0 while the
dealer has not played, else her final total (22 and more: she bust), "done": whether the hand is over}.
The first three are gymnasium's observation; the last two say how the hand ended.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

STICK, HIT = 0, 1
ACTIONS = {STICK: "stick (stand: take no more cards)", HIT: "hit (take one more card)"}
_SUMS = range(2, 32)          # 2..31: a hit on a hard 21 can reach 31
_DEALER_FINALS = (0, 17, 18, 19, 20, 21)   # 0: not played; then 17..21, and one slot for a dealer bust
DIM = len(_SUMS) + 1 + 10 + len(_DEALER_FINALS) + 1 + 1


def make_state(player_sum: int, usable_ace: bool, dealer_card: int, dealer_total: int = 0,
               done: bool = False) -> dict[str, Any]:
    return {"player_sum": int(player_sum), "usable_ace": bool(usable_ace), "dealer_card": int(dealer_card),
            "dealer_total": int(dealer_total), "done": bool(done)}


def _int(raw: dict[str, Any], key: str, low: int, high: int) -> int:
    value = raw.get(key)
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"{key} must be an integer from {low} to {high}, got {value!r}")
    return int(value)


def parse_state(raw: Any) -> dict[str, Any]:
    """The state in canonical form, or ValueError naming the field that is wrong."""
    if not isinstance(raw, dict):
        raise ValueError(f"a state is an object with player_sum, usable_ace, dealer_card, dealer_total, done; "
                         f"got {type(raw).__name__}")
    missing = [k for k in ("player_sum", "usable_ace", "dealer_card") if k not in raw]
    if missing:
        raise ValueError(f"the state has no {', '.join(missing)}")
    for key in ("usable_ace", "done"):
        if key in raw and not isinstance(raw[key], bool | int):
            raise ValueError(f"{key} must be true or false, got {raw[key]!r}")
    total = _int(raw, "player_sum", 2, 31)
    soft = bool(raw["usable_ace"])
    if soft and not 12 <= total <= 21:
        raise ValueError(f"a soft hand (usable_ace true) totals 12 to 21, got {total}")
    dealer_total = _int({"dealer_total": raw.get("dealer_total", 0)}, "dealer_total", 0, 26)
    if 0 < dealer_total < 17:
        raise ValueError(f"the dealer draws until 17 or more, so her final total cannot be {dealer_total}")
    return make_state(total, soft, _int(raw, "dealer_card", 1, 10), dealer_total, bool(raw.get("done", False)))


def state_vector(state: dict[str, Any]) -> np.ndarray:
    s = parse_state(state)
    vec = np.zeros(DIM, dtype=np.float32)
    vec[s["player_sum"] - 2] = 1.0
    at = len(_SUMS)
    vec[at] = float(s["usable_ace"])
    vec[at + s["dealer_card"]] = 1.0
    at += 11
    final = s["dealer_total"]
    vec[at + (_DEALER_FINALS.index(final) if final <= 21 else len(_DEALER_FINALS))] = 1.0
    vec[-1] = float(s["done"])
    return vec


def card_name(card: int) -> str:
    return "an ace" if card == 1 else f"a {card}" if card != 8 else "an 8"


def state_text(state: dict[str, Any]) -> str:
    s = parse_state(state)
    hand = f"{'soft' if s['usable_ace'] else 'hard'} {s['player_sum']}"
    lines = [f"Your hand: {hand} (player_sum {s['player_sum']}, usable_ace {str(s['usable_ace']).lower()})",
             f"Dealer's up card: {card_name(s['dealer_card'])} (dealer_card {s['dealer_card']}; 1 is an ace)"]
    if s["dealer_total"]:
        lines.append(f"Dealer's final total: {s['dealer_total']}" + (" (bust)" if s["dealer_total"] > 21 else ""))
    if s["player_sum"] > 21:
        lines.append("You are bust.")
    lines.append("The hand is over." if s["done"] else "You are to act: 0 stick, 1 hit.")
    return "\n".join(lines)


_HAND = re.compile(r"^Your hand: (?:soft|hard) \d+ \(player_sum (\d+), usable_ace (true|false)\)$", re.MULTILINE)
_DEALER = re.compile(r"^Dealer's up card: .*\(dealer_card (\d+);", re.MULTILINE)
_FINAL = re.compile(r"^Dealer's final total: (\d+)", re.MULTILINE)


def state_from_text(text: str) -> dict[str, Any]:
    """The state state_text wrote, read back from its lines; ValueError naming the line that is missing or wrong."""
    hand, dealer = _HAND.search(text), _DEALER.search(text)
    if hand is None:
        raise ValueError("the observation text lacks its 'Your hand: ... (player_sum N, usable_ace true|false)' line")
    if dealer is None:
        raise ValueError("the observation text lacks its \"Dealer's up card: ... (dealer_card N; ...)\" line")
    final = _FINAL.search(text)
    return parse_state({"player_sum": int(hand[1]), "usable_ace": hand[2] == "true", "dealer_card": int(dealer[1]),
                        "dealer_total": int(final[1]) if final else 0, "done": "The hand is over." in text})
