"""How the simulator reads Blackjack English: a few seed words per concept, and clauses of them as pseudocode.

The concepts are the game's nouns and verbs (hit, stand, the dealer, her up card, a total, soft and hard, a
bust, winning, losing, a push), numbers and how English bounds them ("17 or more", "13 to 16", "a 4, 5 or
6", "below 17"), never a book's phrases. A clause is read as one of three things:

- policy: an order to hit or to stand (an imperative or "you should ..."), under a range of the player's
  total (hard, soft or either) and optionally a set of dealer up cards; a clause that names only up cards
  takes the total from the clause before it in its paragraph ("With a hard 12, hit against a 2. Stand
  against a 4."); "never" makes it a prohibition: `def rule(state)` returns HIT or STICK, or states
  `avoid(move)`;
- dynamics: the dealer drawing until a total ("the dealer draws until she has 17 or more", "she hits 16 or
  less") gives `dealer_stands_at(n)`; the hand ending when the player busts gives `hand_over()`:
  `def rule(state, action, after)`, `after` being the player's hand after the move's card;
- reward: an outcome (win, lose, push, "nothing is won or lost") with its value in units, under a condition on
  how the hand ended (the player or the dealer bust, one total higher than the other, equal totals, the hand
  not yet over): `def rule(state, action, next_state)` returns a number.

A total that is bust counts as nothing when totals are compared (`score`, `dealer_score`): that is what the
game's word "bust" means.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from uri_core.api import Clause, Statement, Token

_NUMBER_WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8,
                 "nine": 9, "ten": 10, "eleven": 11, "twelve": 12, "thirteen": 13, "fourteen": 14,
                 "fifteen": 15, "sixteen": 16, "seventeen": 17, "eighteen": 18, "nineteen": 19, "twenty": 20,
                 "twenty-one": 21, "zero": 0}


def _forms(*stems: str) -> str:
    """A verb's or noun's usual forms from its stem ("hit" -> hit, hits, hitting)."""
    out = []
    for stem in stems:
        out += [stem, f"{stem}s", f"{stem}es", f"{stem}ed", f"{stem}ing"]
        if stem.endswith("e"):
            out += [f"{stem[:-1]}ing", f"{stem}d"]
        if re.search(r"[^aeiou][aeiou][bdgkmnprt]$", stem):
            out += [f"{stem}{stem[-1]}ing", f"{stem}{stem[-1]}ed"]
    return "|".join(dict.fromkeys(out))


LEXICON: tuple[tuple[str, str], ...] = (
    # who
    (r"(?:the )?(?:dealer|house|croupier|bank)(?:'s)?", "DEALER"),
    (r"she|her|hers|he|him|his", "DEALER"),          # the only other party at the table
    (r"you|your|yours|yourself|player|player's|we|our|i|my", "SELF"),
    # what the dealer shows
    (r"up ?cards?|(?:face-up|exposed|visible|open) cards?|" + _forms("show"), "UPCARD"),
    (r"against|versus|vs", "AGAINST"),
    # the moves
    (_forms("hit", "draw", "twist") + r"|drew|drawn", "HIT"),
    (_forms("stand", "stick", "stay", "stop") + r"|stood|stuck", "STAND"),
    # hands and totals
    (r"hard", "HARD"), (r"soft", "SOFT"),
    (r"totals?|sums?|counts?|scores?|hands?|points?", "TOTAL"),
    (r"aces?", "ACE"),
    (r"(?:picture|face|court) cards?|kings?|queens?|jacks?|tens", "TEN"),
    (r"[+-]?\d+|" + "|".join(sorted(_NUMBER_WORDS, key=len, reverse=True)), "NUM"),
    # bounds on numbers
    (r"or (?:more|higher|better|above|over|greater|up)|and (?:up|above|higher|over|more)|at least", "GE"),
    (r"or (?:less|lower|fewer|under|below|smaller)|and (?:below|under|lower|less)|at most", "LE"),
    (r"below|under|less than|lower than|fewer than|smaller than", "LT"),
    (r"more than|higher than|greater than|bigger than|better than|above|beyond|past|over|" + _forms("exceed"), "GT"),
    (r"to|through|thru|until|till", "TO"),
    # how a hand ends
    (r"bust|busts|busted|busting|broke|breaks|breaking", "BUST"),
    (r"(?:is|are|was) (?:over|done|finished)|" + _forms("end", "finish"), "END"),
    (_forms("win") + r"|won|pays?|paid|collects?|gains?", "WIN"),
    (r"lose|loses|losing|lost|loss|losses|forfeits?|costs?", "LOSE"),
    (r"push|pushes|tie|ties|tied|standoff", "PUSH"),
    (r"higher|more|greater|bigger|beats?|better", "HIGHER"),
    (r"lower|less|smaller|worse", "LOWER"),
    (r"equal|same|level", "EQUAL"),
    (r"nothing|neither", "NOTHING"),
    (r"still|while|yet", "STILL"),
    (r"units?|chips?|dollars?|bets?|stakes?|wagers?", "UNIT"),
)

_LEAD = {"always", "also", "just", "simply", "only", "then", "now", "again", "instead", "and", "so", "but",
         "in", "short", "generally", "usually", "otherwise", "please", "keep", "on"}


@dataclass
class Bounds:
    """A set of numbers the text named: a range (low..high) or a list of values."""

    values: list[int]


def _number(tok: Token) -> int | None:
    if tok.concept == "ACE":
        return 1
    if tok.concept == "TEN":
        return 10
    if tok.concept != "NUM":
        return None
    return int(tok.text) if re.fullmatch(r"[+-]?\d+", tok.text) else _NUMBER_WORDS.get(tok.text)


def _groups(tokens: list[Token]) -> list[tuple[str, list[int], int]]:
    """(context, values, position) of every number expression: "hand" or "dealer" by the nearest word before
    it that says whose it is (a total, hard, soft, you: the hand; the dealer, an up card, against: the dealer);
    an expression is a number with its bound ("17 or more", "below 17"), a range ("13 to 16") or a list
    ("a 4, 5 or 6", "a 9, a 10 or an ace"). A number of units is no such expression."""
    out: list[tuple[str, list[int], int]] = []
    context = ""
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        c = tok.concept
        if c in ("HARD", "SOFT", "TOTAL", "SELF"):
            context = "hand" if c != "TOTAL" or context != "dealer" or _self_before(tokens, i) else context
        elif c in ("DEALER", "UPCARD", "AGAINST"):
            context = "dealer"
        value = _number(tok)
        if value is None or (i + 1 < len(tokens) and tokens[i + 1].concept == "UNIT"):
            i += 1
            continue
        bound = tokens[i - 1].concept if i > 0 else ""
        values: list[int]
        j = i + 1
        if bound in ("LT", "GT") and c == "NUM":
            values = list(range(2, value)) if bound == "LT" else list(range(value + 1, 32))
        elif j < len(tokens) and tokens[j].concept in ("GE", "LE"):
            values = list(range(value, 32)) if tokens[j].concept == "GE" else list(range(2, value + 1))
            j += 1
        elif j < len(tokens) and tokens[j].concept == "TO" and _next_number(tokens, j + 1) is not None:
            high, j = _next_number(tokens, j + 1)  # type: ignore[misc]
            values = list(range(value, high + 1))
        else:
            values = [value]
            while True:  # a list: "4, 5 or 6", "a 9, a 10 or an ace"
                found = _next_number(tokens, j, joined=True)
                if found is None:
                    break
                nxt, j = found
                values.append(nxt)
        out.append((context or "hand", values, i))
        i = j
    return out


def _self_before(tokens: list[Token], i: int) -> bool:
    return i > 0 and tokens[i - 1].concept == "SELF"


def _next_number(tokens: list[Token], j: int, joined: bool = False) -> tuple[int, int] | None:
    """The number at or just after j (past "a", "an", "the", and for a list "," and "or" / "and")."""
    k = j
    while k < len(tokens) and (tokens[k].text in ("a", "an", "the") or
                               joined and tokens[k].text in (",", "or", "and")):
        k += 1
    if k < len(tokens) and tokens[k].concept in ("ACE", "TEN", "NUM"):
        value = _number(tokens[k])
        if value is not None and not (k + 1 < len(tokens) and tokens[k + 1].concept == "UNIT"):
            return value, k + 1
    return None


def _hand_test(values: list[int], soft: str, var: str) -> str:
    low, high = min(values), max(values)
    if low == high:
        test = f"total({var}) == {low}"
    elif values == list(range(low, high + 1)):
        test = f"{low} <= total({var}) <= {high}" if high < 31 else f"total({var}) >= {low}"
        if low <= 2:
            test = f"total({var}) <= {high}"
    else:
        test = f"total({var}) in {sorted(values)}"
    flag = {"hard": f"not soft({var}) and ", "soft": f"soft({var}) and "}.get(soft, "")
    return flag + test


def _dealer_test(values: list[int], var: str) -> str:
    cards = sorted({v for v in values if 1 <= v <= 10})
    return f"dealer_card({var}) in {cards}"


def _softness(tokens: list[Token]) -> str:
    concepts = [t.concept for t in tokens]
    return "soft" if "SOFT" in concepts and "HARD" not in concepts else \
        "hard" if "HARD" in concepts and "SOFT" not in concepts else ""


def _order(tokens: list[Token]) -> bool:
    """Whether the clause is an order to the player: an imperative hit or stand ("hit", "always stand",
    "never stand"), or "you should / must / can ..." before the verb."""
    rest = [t for t in tokens if t.text not in _LEAD and t.concept not in ("SHOULD", "WHENEVER")]
    if rest and rest[0].concept == "NEG":
        rest = rest[1:]
    if rest and rest[0].concept in ("HIT", "STAND"):
        return not re.search(r"(?:ing|s|ed)$", rest[0].text)  # "hits", "standing": not an order
    for i, tok in enumerate(tokens):
        if tok.concept in ("HIT", "STAND"):
            before = [t.concept for t in tokens[:i]]
            return "SELF" in before and any(c in ("SHOULD", "WILL") for c in before) and "DEALER" not in before
    return False


class BlackjackGrammar:
    lexicon = LEXICON

    def read(self, clause: Clause) -> list[Statement]:
        tokens = [t for t in clause.words if not t.concept.startswith("ORDER:") and t.text != ","] \
            if clause.words else [*clause.condition, *clause.main]
        concepts = [t.concept for t in tokens]
        title = clause.text.strip()
        for reader in (self._dealer_rule, self._hand_ends, self._reward, self._policy):
            got = reader(clause, tokens, concepts, title)
            if got:
                return got
        return []

    # ------------------------------------------------------------------ the dealer and the end of the hand
    def _dealer_rule(self, clause: Clause, tokens: list[Token], concepts: list[str], title: str) -> list[Statement]:
        """"The dealer draws until her total is 17 or more", "she hits 16 or less", "she stands on 17"."""
        verb = next((i for i, c in enumerate(concepts) if c in ("HIT", "STAND")), None)
        if verb is None or "DEALER" not in concepts[:verb] or "SELF" in concepts[:verb]:
            return []
        numbers = [(ctx, vals) for ctx, vals, _ in _groups(tokens[verb:]) if vals]
        if not numbers:
            return []
        values = numbers[0][1]
        until = "TO" in concepts[verb:]
        if concepts[verb] == "HIT" and not until:
            stands = max(values) + 1      # "she hits 16 or less": she stands from 17
        else:
            stands = min(values)          # "she draws until 17 or more", "she stands on 17"
        if not 12 <= stands <= 26:
            return []
        return [Statement("dynamics", [f"return dealer_stands_at({stands})"], clause.rank, clause.sentence,
                          title, name="dealer_draws_to")]

    def _hand_ends(self, clause: Clause, tokens: list[Token], concepts: list[str], title: str) -> list[Statement]:
        """"If you bust, your hand is over", "your hand ends at once" after "if your total goes over 21"."""
        if "END" not in concepts or "DEALER" in concepts or any(c in concepts for c in ("WIN", "LOSE", "PUSH")):
            return []
        test = self._bust_test(tokens, "after")
        if test is None and clause.previous is not None:
            test = self._bust_test(clause.previous.words or [*clause.previous.condition, *clause.previous.main],
                                   "after")
        if test is None:
            return []
        return [Statement("dynamics", [f"if {test}:", "    return hand_over()"], clause.rank, clause.sentence,
                          title, name="bust_ends_hand")]

    @staticmethod
    def _bust_test(tokens: list[Token], var: str) -> str | None:
        concepts = [t.concept for t in tokens]
        if "DEALER" in concepts:
            return None
        if "BUST" in concepts:
            return f"total({var}) > 21"
        for i, tok in enumerate(tokens):
            if tok.concept == "GT" and i + 1 < len(tokens) and _number(tokens[i + 1]) == 21:
                return f"total({var}) > 21"
        return None

    # ------------------------------------------------------------------ rewards
    def _reward(self, clause: Clause, tokens: list[Token], concepts: list[str], title: str) -> list[Statement]:
        main = list(clause.main)
        cut = next((i for i, t in enumerate(main) if t.concept in ("COND", "UNLESS")), None)
        main = main[:cut]   # "... even if the dealer would have bust": a concession, not a condition
        value = self._value([t.concept for t in main], main)
        if value is None:
            return []
        condition = self._outcome_test([*clause.condition, *[t for t in main if t.concept == "STILL"]], main)
        if condition is None and clause.previous is not None and clause.joined in (",", ":", ";"):
            condition = self._outcome_test(clause.previous.condition, clause.previous.main)
        if condition is None:
            return []
        return [Statement("reward", [f"if {condition}:", f"    return {value}"], clause.rank, clause.sentence,
                          title, name="hand_value")]

    @staticmethod
    def _value(concepts: list[str], main: list[Token]) -> int | None:
        """The value of an outcome: "you win one unit" 1, "you lose one unit" -1, "a push ... worth 0" or
        "nothing is won or lost" 0."""
        if "NOTHING" in concepts and ("WIN" in concepts or "LOSE" in concepts):
            return 0
        if "PUSH" in concepts:
            return 0
        sign = 1 if "WIN" in concepts and "LOSE" not in concepts else -1 if "LOSE" in concepts and \
            "WIN" not in concepts else 0
        for i, tok in enumerate(main):
            n = _number(tok) if tok.concept == "NUM" else None
            if n is None:
                continue
            if i + 1 < len(main) and main[i + 1].concept == "UNIT" and sign:
                return sign * abs(n)
            if tok.text.startswith(("+", "-")):
                return n
        if "worth" in (t.text for t in main):
            found = [_number(t) for t in main if t.concept == "NUM"]
            if found and found[-1] is not None:
                return found[-1]
        return None

    def _outcome_test(self, cond: list[Token], main: list[Token]) -> str | None:
        """How the hand ended, as a test of next_state: busts, a comparison of the totals, or not over yet."""
        concepts = [t.concept for t in cond]
        ns = "next_state"
        if "STILL" in concepts or "STILL" in (t.concept for t in main):
            return f"not finished({ns})"
        if not concepts:
            return None
        tests = []
        parts: list[list[Token]] = [[]]
        for tok in cond:
            if tok.text in ("and", "but"):
                parts.append([])
            else:
                parts[-1].append(tok)
        last = ""
        for part in parts:
            pc = [t.concept for t in part]
            negated = "NEG" in pc or "CANNOT" in pc
            who = "dealer" if "DEALER" in pc and ("SELF" not in pc or pc.index("DEALER") < pc.index("SELF")) \
                else "self" if "SELF" in pc else ""
            over_21 = any(t.concept == "GT" and k + 1 < len(part) and _number(part[k + 1]) == 21
                          for k, t in enumerate(part))
            compares = [c for k, c in enumerate(pc) if c in ("HIGHER", "LOWER") or c in ("GT", "LT") and not (
                k + 1 < len(pc) and pc[k + 1] == "NUM")]
            if compares and not over_21:
                first = who or "self"
                higher = (compares[0] in ("HIGHER", "GT")) != (first == "dealer")
                op = ">" if higher else "<"
                tests.append(f"dealer_total({ns}) > 0 and score({ns}) {op} dealer_score({ns})")
                last = ""
                continue
            if "EQUAL" in pc or "PUSH" in pc:
                tests.append(f"dealer_total({ns}) > 0 and score({ns}) == dealer_score({ns})")
                last = ""
                continue
            if "BUST" in pc or over_21 or (negated and last):
                if "NOTHING" in pc or "neither" in (t.text for t in part):
                    tests.append(f"finished({ns}) and total({ns}) <= 21 and dealer_total({ns}) <= 21")
                    continue
                if who == "dealer":
                    tests.append(f"dealer_total({ns}) {'<=' if negated else '>'} 21")
                else:
                    tests.append(f"total({ns}) {'<=' if negated else '>'} 21")
                last = "bust"
                continue
            return None
        return " and ".join(tests) if tests else None

    # ------------------------------------------------------------------ policy
    def _policy(self, clause: Clause, tokens: list[Token], concepts: list[str], title: str) -> list[Statement]:
        if not any(c in ("HIT", "STAND") for c in concepts) or not _order(clause.main):
            return []
        verb = next(t.concept for t in clause.main if t.concept in ("HIT", "STAND")) \
            if any(t.concept in ("HIT", "STAND") for t in clause.main) else ""
        if not verb:
            return []
        hand, dealer, softness = self._ranges(tokens)
        if hand is None and dealer is not None:
            for earlier in reversed(clause.earlier):
                hand, _, softness = self._ranges(earlier.words or [*earlier.condition, *earlier.main])
                if hand is not None:
                    break
        if hand is None:
            return []
        tests = [_hand_test(hand, softness, "state")]
        if dealer is not None:
            tests.append(_dealer_test(dealer, "state"))
        move = "HIT" if verb == "HIT" else "STICK"
        avoided = clause.negated or any(t.concept == "NEG" for t in clause.main[:3])
        body = f"    avoid({move})" if avoided else f"    return {move}"
        name = f"{'never_' if avoided else ''}{move.lower()}"
        return [Statement("policy", [f"if {' and '.join(tests)}:", body], clause.rank, clause.sentence, title,
                          name=name)]

    @staticmethod
    def _ranges(tokens: list[Token]) -> tuple[list[int] | None, list[int] | None, str]:
        hand = dealer = None
        for context, values, _ in _groups(tokens):
            if context == "dealer":
                dealer = [*(dealer or []), *values]
            elif context == "hand" and hand is None and max(values) >= 4:
                hand = values
        return hand, dealer, _softness(tokens)
