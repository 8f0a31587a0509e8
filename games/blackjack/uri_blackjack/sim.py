"""The simulated LLM for Blackjack: a reader and an interpreter, and nothing more.

Extraction reads the book with the reader (reading.py); every other role runs the pseudocode it is handed over
the perception primitives (primitives.py). Of the game it knows only those primitives and the card mechanics
its sim_info states: a hit adds one card drawn from an infinite deck (ace to king equally likely, a picture
card worth ten, an ace worth one or eleven), a stick ends the player's drawing. When the hand ends, what the
dealer does and what a hand is worth come from the knowledge alone:

- a hit's card is drawn at random (the game's chance, which the mechanics fix); the hand ends on that card only
  where a dynamics rule says so (`hand_over()`), else the player acts again, even over 21;
- after a stick the dealer draws by the knowledge's `dealer_stands_at(n)`; with no such rule the model must
  guess where she stops, anywhere from 12 to 26, and the guess is open (the full dynamics error rate);
- the reward is the first rule's number, 0 where none applies (open: the full reward error rate).

Every random choice draws from the request's `rng`.
"""

from __future__ import annotations

import random
import re
from typing import Any

from uri_blackjack import primitives as P
from uri_blackjack.cards import CARDS, add_card
from uri_blackjack.reading import BlackjackGrammar
from uri_blackjack.state import HIT, STICK, make_state, state_from_text
from uri_core.api import (
    BaseResponder,
    Effects,
    Interpreter,
    SimRequest,
    SimSettings,
    agreed,
    all_values,
    bind_composers,
    choose,
    expand,
    first_value,
    knowledge_codes,
    runnable,
)

GRAMMAR = BlackjackGrammar()
PARAMS = {"policy": ("state",), "dynamics": ("state", "action", "after"),
          "reward": ("state", "action", "next_state")}
RANKS = (*CARDS, 10, 10, 10)       # ace .. ten, jack, queen, king

GLOSSARY: tuple[tuple[str, str], ...] = (
    (r"not soft\((\w+)\)", "a hard hand"), (r"soft\((\w+)\)", "a soft hand"),
    (r"dealer_card\((\w+)\) in \[([^\]]*)\]", r"the dealer shows one of \2 (1 is an ace)"),
    (r"dealer_total\((\w+)\) > 21", "the dealer is bust"), (r"dealer_total\((\w+)\) <= 21", "the dealer is not bust"),
    (r"dealer_total\((\w+)\) > 0", "the dealer has played"),
    (r"score\((\w+)\) > dealer_score\((\w+)\)", "the player's total beats the dealer's"),
    (r"score\((\w+)\) < dealer_score\((\w+)\)", "the dealer's total beats the player's"),
    (r"score\((\w+)\) == dealer_score\((\w+)\)", "the totals are equal"),
    (r"total\((\w+)\) > 21", "the player is bust"), (r"total\((\w+)\) <= 21", "the player is not bust"),
    (r"total\((\w+)\)", "the player's total"), (r"not finished\((\w+)\)", "the hand goes on"),
    (r"dealer_stands_at\((\d+)\)", r"the dealer draws until she has \1 or more"),
    (r"hand_over\(\)", "the hand ends"), (r"avoid\((\w+)\)", r"never \1"), (r"\bHIT\b", "hit"),
    (r"\bSTICK\b", "stand"),
)


def _state(request: SimRequest, tag: str = "observation") -> dict[str, Any]:
    """The state of the observation text in section <tag> (state.state_from_text)."""
    try:
        return state_from_text(request.sections.get(tag, ""))
    except ValueError as err:
        raise ValueError(f"the {request.role} prompt has no valid <{tag}> section: {err}") from err


def _action(request: SimRequest) -> int:
    found = re.search(r"-?\d+", request.sections.get("action", ""))
    if found is None:
        raise ValueError(f"the {request.role} prompt has no <action> section")
    return int(found.group())


def interpreter(effects: Effects) -> Interpreter:
    table = bind_composers(P.table())
    table.update(avoid=effects.avoid)
    return Interpreter(table)


def policy_move(codes: list[str], state: dict[str, Any], legal: list[int], rng: random.Random) -> tuple[int, str]:
    """The move the knowledge gives (the first allowed proposal no rule avoids), else a uniform move among the
    legal ones it does not avoid; and a sentence saying which."""
    effects = Effects()
    rules = expand(runnable(codes, interpreter(effects), "policy"), (state,), "policy")
    move = choose(rules, (state,), effects, allowed=lambda v: v in legal and not isinstance(v, bool))
    if move is not None:
        return move, f"The knowledge says {'hit' if move == HIT else 'stand'}."
    free = [m for m in legal if m not in effects.avoided] or list(legal)
    return rng.choice(free), "No rule of the knowledge covers this hand; either move."


def _dealer_plays(up: int, stands: int, rng: random.Random) -> int:
    total, soft = add_card(0, False, up)
    while total < stands:
        total, soft = add_card(total, soft, rng.choice(RANKS))
    return total


def _slip(state: dict[str, Any], answer: dict[str, Any], rng: random.Random) -> dict[str, Any]:
    """A model's slip in imagining the next state: the card or the dealer's total miscounted by one, or the ace
    counted the wrong way."""
    nxt = dict(answer["next_state"])
    if nxt["dealer_total"]:
        nxt["dealer_total"] = max(17, min(26, nxt["dealer_total"] + rng.choice((-1, 1))))
    elif nxt["usable_ace"] or state["usable_ace"]:
        nxt["player_sum"] += -10 if nxt["usable_ace"] else 10
        nxt["usable_ace"] = not nxt["usable_ace"]
    else:
        nxt["player_sum"] = max(2, min(31, nxt["player_sum"] + rng.choice((-1, 1))))
    return {**answer, "next_state": nxt, "thought": answer["thought"] + " (as I count it)"}


class BlackjackResponder(BaseResponder):
    game = "blackjack"
    grammar = GRAMMAR
    glossary = GLOSSARY
    params = PARAMS
    illegal_thought = "Doubling down."
    random_thought = "Following a hunch."
    agent_illegal_thought = None

    def read_state(self, request: SimRequest) -> dict[str, Any]:
        return _state(request)

    def default_legal(self, state: dict[str, Any]) -> list[int]:
        return [STICK, HIT]

    def illegal_action(self, state: dict[str, Any], rng: random.Random) -> int:
        return 2

    def knowledge_move(self, codes: list[str], state: dict[str, Any], legal: list[int],
                       rng: random.Random) -> tuple[int, str]:
        return policy_move(codes, state, legal, rng)

    def scope_fields(self, code: str, situation: str) -> list[str]:
        return ["player_sum: any", "usable_ace: any", "dealer_card: any"]

    # ------------------------------------------------------------------ rehearsing
    def _dynamics(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state = _state(request)
        action = _action(request)
        if action not in (STICK, HIT):
            raise ValueError(f"dynamics was asked about an illegal action {action}")
        effects = Effects()
        rules = expand(runnable(knowledge_codes(request.sections.get("knowledge", "")), interpreter(effects),
                                "dynamics"), (state, action, state), "dynamics")
        if action == HIT:
            card = rng.choice(RANKS)
            total, soft = add_card(state["player_sum"], state["usable_ace"], card)
            after = make_state(total, soft, state["dealer_card"])
            ends = first_value(rules, (state, action, after), accept=lambda v: isinstance(v, P.HandOver))
            answer = {"thought": f"I draw a card worth {card}: {'soft' if soft else 'hard'} {total}"
                                 + ("; the hand is over." if ends else "."),
                      "next_state": {**after, "done": ends is not None}, "terminal": ends is not None}
            covered = True   # the card is the game's chance; the mechanics say how it counts
        else:
            rule = first_value(rules, (state, action, state), accept=lambda v: isinstance(v, P.DealerRule))
            if rule is not None:
                final = _dealer_plays(state["dealer_card"], rule.stands, rng)
                how = f"she draws until she has {rule.stands} or more"
            else:
                final = rng.randint(12, 26)
                how = "the knowledge does not say how she plays, so I guess where she stops"
            answer = {"thought": f"You stand; the dealer plays: {how}, ending on {final}.",
                      "next_state": {**state, "dealer_total": final, "done": True}, "terminal": True}
            covered = rule is not None
        if self.state_error(sim, covered, rng):
            return {**_slip(state, answer, rng), "sim_fault": "state"}
        return answer

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        state = _state(request)
        action = _action(request)
        try:
            nxt = _state(request, "next_observation")
        except ValueError:
            nxt = state
        effects = Effects()
        rules = expand(runnable(knowledge_codes(request.sections.get("knowledge", "")), interpreter(effects),
                                "reward"), (state, action, nxt), "reward")
        given = all_values(rules, (state, action, nxt),
                           accept=lambda v: isinstance(v, int | float) and not isinstance(v, bool))
        covered = agreed(given)
        value = given[0][1] if given else 0
        if self.reward_error(sim, covered, rng):
            wrong = rng.choice([v for v in (-1, 0, 1) if v != value])
            return {"thought": f"I misjudge the hand: {wrong}.", "reward": wrong, "sim_fault": "reward"}
        why = "the reward knowledge gives" if covered else "no reward rule applies, so"
        return {"thought": f"{why} {value}.", "reward": value}
