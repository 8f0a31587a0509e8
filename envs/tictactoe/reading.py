"""How the simulator reads Tic-Tac-Toe English: the game's words, and clauses of them as pseudocode.

The lexicon is general English for the game (synonyms, plurals, spellings), never a book's phrases. The
grammar is compositional: a verb (take, block, create, complete, leave) acts on a target (a cell group, a
line or threat, a fork) that belongs to someone (you or the opponent), under a condition, possibly negated
and ranked. Its output is pseudocode over the primitives of envs/tictactoe/primitives.py:

- policy:   `def rule(board, player)` returns a cell to play (`return choice(cells)`) or states `avoid(cells)`;
- dynamics: `def rule(board, player, action)` places the mover's mark (`after = place(board, action,
  player)`) and returns `game_over(winner)` or the opponent's `reply(cell)`, or `avoid(cells)` for replies;
- reward:   `def rule(board, player, action, next_board)` returns a number where its condition holds.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from uri_core.sim.reader import Clause, Statement, Token
from uri_core.sim.rules import LAST

_CELL = r"(?:box(?:es)?|(?:cell|square|space|spot|box|field|position|point)s?)"
_NUM = {0: "zero|nothing|no points?", 1: "one|a point|a single point", 2: "two", 3: "three", 4: "four",
        5: "five", 10: "ten"}


def _values() -> list[tuple[str, str]]:
    """Reward values: signed numbers, number words, points, penalties ("-2", "plus two", "a penalty of 1")."""
    verbs = (r"(?:scores?|earns?|gets?|gains?|receives?|is worth|are worth|worth|yields?|gives?|is given|counts? as"
             r"|(?:is |are )?(?:valued|rated|scored|marked|assessed) (?:at|as)|incurs?|carr(?:y|ies)|attracts?"
             r"|(?:is |are )?(?:assigned|awarded|given))")
    out = [(rf"{verbs} (?:0|zero|nothing|no points?)|0 points|no points|no reward|(?:a )?(?:reward|score|value) of 0",
            "VALUE:0")]
    for n, word in _NUM.items():
        if n == 0:
            continue
        neg = [rf"- ?{n}", rf"minus (?:{word})", rf"negative (?:{word})", rf"a (?:penalty|cost|loss) of -?(?:{n}|{word})",
               rf"(?:lose|loses|losing|costs?|deduct(?:s|ed)?) (?:{word}|{n}) points?"]
        pos = [rf"\+ ?{n}", rf"plus (?:{word})", rf"(?:{word}|{n}) (?:points?|reward)",
               rf"a (?:reward|bonus|score|value) of \+?(?:{n}|{word})",
               rf"{verbs} (?:{n}|{word})(?! in (?:a|one)\b| of (?:your|their|his|her|the|a)\b| marks?\b)"
               if n != 1 else rf"{verbs} (?:1|a point|one point|a single point)\b"]   # "get one" is a pronoun
        out.append(("|".join(neg), f"VALUE:-{n}"))
        out.append(("|".join(pos), f"VALUE:{n}"))
    return out


LEXICON: tuple[tuple[str, str], ...] = (
    # who
    (r"(?:the |your |an |a |our )?(?:opponent|rival|adversary|enemy|foe|other player|other side|other team)(?:'s|s'|s)?"
     r"|the person you are playing", "OPP"),
    (r"beginners?|novices?|newcomers?|weaker players?|a child|children", "NOVICE"),
    (r"yourself|themselves|himself|herself|ourselves", "REFLEXIVE"),
    # "the player ... his or her own line": the pronoun pair stands for the clause's subject
    (r"(?:his or her|her or his)(?: own)?|he or she|she or he|him or her|himself or herself", "OWN"),
    (r"they|them|their|theirs|themselves|he|him|his|she|her|hers", "THEY"),
    (r"you|your|yours|your own|we|our|ours|us|i|me|my|mine|the mover|the player to move"
     r"|the side to move|the player whose turn it is", "SELF"),
    (r"x|x's|xs|crosses|cross|the crosses player", "MARK_X"),
    (r"o|o's|os|noughts|nought|the noughts player", "MARK_O"),
    (r"(?:a|the|each|every|either|any|neither|no)(?: good| strong| wise| careful| smart| sensible| skilled| expert)?"
     r" player|players|both players|whoever|anyone|anybody|someone|somebody|nobody|no one|the winner"
     r"|the loser|(?:both|either|each|which|neither) sides?", "PLAYER"),
    (r"own", "OWN"),
    # what kind of opponent
    (r"careful|good|strong|competent|sound|sensible|alert|skilled|skilful|skillful|expert|perfect|experienced"
     r"|decent|smart|clever|attentive|serious|capable", "CAREFUL"),
    (r"weak|careless|random|inexperienced|casual|sloppy", "WEAK"),
    # cells
    (r"(?:the )?(?:diagonally )?opposite corner|(?:the )?corner (?:that is )?(?:diagonally )?(?:opposite|facing)(?! side)|the corner opposite|the far corner|the facing corner"
     r"|the other end of the diagonal|(?:the )?corner facing (?:it|that one|theirs|them)|(?:the )?(?:corner|one|square|cell|box|spot) (?:diagonally )?(?:straight )?across"
     r" from (?:it|that|that one|theirs|them|their corner|the other)", "OPPOSITE_CORNER"),
    (r"(?:the )?middle (?:row|column)|(?:the )?(?:top|bottom|first|last|third) (?:row|column)"
     r"|(?:the )?(?:left|right) column", "LINE"),
    (rf"(?:the )?middle of (?:a|an|the) (?:side|edge)|(?:the )?(?:edge|side|non-corner|middle-edge) {_CELL}"
     rf"|(?:the )?(?:edges?|sides?)(?! of)|side middles?", "EDGE"),
    (rf"(?:the )?(?:cent(?:re|er)|middle)(?: {_CELL})?|(?:the )?central {_CELL}|(?:cell|square|position) (?:4|four)"
     rf"|the heart of the board", "CENTRE"),
    (rf"(?:the )?corners?(?: {_CELL})?", "CORNER"),
    (r"(?:cell|square|position) [0-35-8]", "CELL_NUMBER"),
    (rf"(?:an? |the |any )?(?:occupied|taken|filled|used|marked|full) {_CELL}|(?:an? |the )?{_CELL} (?:that|which) (?:is|are|has been)"
     rf" (?:already )?(?:taken|occupied|filled|used|marked)|(?:an? |the )?{_CELL} (?:that|which) (?:already )?(?:has|have|holds?)"
     rf" (?:a|an|any) (?:mark|symbol|piece)(?: in it)?", "TAKEN_CELL"),
    (rf"any (?:empty |free |open |other |remaining )?{_CELL}|anywhere(?: else)?|somewhere(?: else)?|elsewhere"
     rf"|any move|wherever (?:they|he|she|you) (?:like|likes|please|pleases)", "ANY_CELL"),
    (rf"(?:the )?(?:crossing|intersecting|intersection) {_CELL}|{_CELL} (?:at|in) which two (?:of (?:your|their|his|her|the"
     rf"|the opponent's|the player's) )?(?:own )?lines (?:cross|meet|intersect)|(?:a|the) {_CELL} where two (?:of (?:your|their|his|her|the) )?lines (?:cross|meet)"
     rf"|where (?:two (?:of )?)?(?:your |their |his |her |the )?(?:own |opponent's )?lines (?:cross|meet|intersect)"
     rf"|(?:the )?intersection", "CROSSING"),
    (rf"(?:that|this|the)(?: empty| open| free)? (?:third|remaining|missing|last|open|free|vacant|only|empty) {_CELL}"
     rf"|an?(?: empty| open| free)? third {_CELL}"
     rf"|(?:that|this) {_CELL}|the gap|the hole|it|there", "THAT_CELL"),
    # lines, threats, forks, wins
    (r"forks?|forking|double threats?|double attacks?|two threats(?: at once)?|two (?:winning )?(?:threats|lines) at once"
     r"|two ways to win|two winning (?:lines|threats|cells|moves)|two open lines", "FORK"),
    (rf"two[ -]in[ -]a[ -](?:row|line|column|diagonal)|two (?:of (?:the )?)?(?:{_CELL}|marks) (?:of|in|on|along) (?:a|an|one|the same"
     rf"|any) (?:line|row|column|diagonal)|two (?:marks )?lined up|two (?:marks |symbols |pieces )?in (?:a|one) (?:row|line|column|diagonal)"
     r"|open (?:two|line|row)|threats?|winning threat|two of (?:your|their|his|her|the same) (?:marks|symbols)"
     r"|about to win|one (?:move|step|mark) (?:away )?from (?:winning|a win|victory)|set to win|poised to win"
     r"|(?:can|could) win (?:on|with|in) (?:the|their|his|her|your) next move", "THREAT"),
    (r"three in a (?:row|line|column|diagonal)|three of (?:your|their|his|her|the same|a kind)(?: own)?"
     r"(?: marks| symbols)?(?: in a (?:row|line|column|diagonal|row, a column or a diagonal))?"
     r"|(?:a )?row, (?:a )?column or (?:a )?diagonal|complete line|full line|whole line|straight line", "LINE3"),
    (r"(?:the )?(?:lines?|rows?|columns?|diagonals?)", "LINE"),
    (r"win(?:s|ning)?(?: (?:move|cell|square|line|spot|chance|opportunity))?|won|victory|victories|the game is yours",
     "WIN"),
    (r"(?:leads?|leading|led) (?:directly )?to (?:a )?(?:loss|defeat|losing)|(?:a )?losing move|loses?(?: the game)?"
     r"|losing(?: the game)?|defeat|throws? (?:away )?the game|hands? the game|force a win|forces? a win", "LOSS"),
    (r"draws?|drawn|a tie|tied|stalemate|cat's game|no winner|nobody wins|neither player wins|nobody has won", "DRAW"),
    (rf"(?:the )?(?:board|grid) is full|(?:a )?full (?:board|grid)|(?:all|every one of the|all of the) (?:nine |9 )?"
     rf"{_CELL} (?:are |is |get |gets |become |have been )?(?:filled|taken|occupied|full|used)|no empty {_CELL}(?: (?:left|remain|remaining))?"
     rf"|(?:the )?(?:board|grid) (?:fills up|is filled)|fills the board|no (?:more )?{_CELL} (?:are )?left", "FULL"),
    (r"(?:an |the |a )?(?:empty|blank|fresh|clear) (?:board|grid)|(?:the |your |a |an )?(?:first|opening) (?:move|turn)"
     r"|(?:the )?(?:board|grid) is (?:still )?(?:empty|blank|clear)|no marks? (?:are |is )?on the (?:board|grid)"
     r"|nobody has (?:moved|played)(?: yet)?|(?:before|when) anyone has (?:moved|played)"
     r"|(?:the )?(?:start|beginning|outset) of (?:the |a )?game|at the start|the opening", "EMPTY_BOARD"),
    # verbs: the single words are CONCEPTS' seeds; these are the phrases
    (r"close(?:s|d)? out|line up|get three|make three", "COMPLETE"),
    (r"cut(?:s|ting)? off|defend(?:s|ed|ing)? against|break(?:s|ing)? up|shut(?:s|ting)? down|head(?:s|ed|ing)? off",
     "BLOCK"),
    (r"start(?:s|ed|ing)? (?:in|at|with|on|by taking)|open(?:s|ed|ing)? (?:in|at|with|on)"
     r"|answer(?:s|ed|ing)? (?:in|at|on)|respond(?:s|ed|ing)? (?:in|at|on)|repl(?:y|ies|ied|ying) (?:in|at|on)"
     r"|mark(?:s|ed|ing)? (?:the|a|an)"
     r"|us(?:e|es|ed|ing) (?:the|a|an)", "TAKE"),
    (r"set(?:s|ting)? up|threaten(?:s|ed|ing)? to", "CREATE"),
    (r"open(?:s|ed|ing)? up", "LEAVE"),
    (r"is in|are in|sits? in|already (?:has|holds|took)", "HOLD"),
    (r"(?:that |which )?(?:nobody|no one|no player) has (?:yet )?(?:used|taken|marked|played in|claimed|filled)(?: yet)?"
     r"|(?:is|are|remains?|stays?|still) (?:empty|free|open|available|vacant|unoccupied|untaken|unclaimed)"
     r"|empty|free|vacant|unoccupied|untaken|available", "IS_EMPTY"),
    (r"(?:is|are|has been|have been) (?:already )?(?:taken|occupied|filled|gone|used|blocked)|already (?:taken|occupied)"
     r"|no longer (?:free|empty|available)", "IS_TAKEN"),
    (r"is over|game over|finish(?:es|ed)? the game|stops? the game|(?:ends?|concludes?|terminates?) the game"
     r"|(?:the )?game (?:stops|ends|finishes|concludes|terminates|is finished|is done)", "END"),
    (r"take turns|taking turns|in turn|turn passes|moves? first|goes? first|plays? first|starts?"
     r"|(?:the )?turn (?:then )?(?:passes|transfers|goes|moves|switches|changes) (?:over )?to|(?:has|have|gets?|takes?)"
     r" (?:a|their|his|her|your|the next) (?:go|turn)|it(?: is|'s) (?:[\w']+ ){0,3}(?:go|turn)(?! to)"
     r"|swap(?:s|ping)? (?:turns|over)|keep swapping", "TURNS"),
    (r"forfeits?|forfeited|by forfeit|(?:is|are) not (?:a |an )?(?:legal|valid|allowed)(?: move)?|illegal(?: move)?"
     r"|(?:does|do) not (?:count as|constitute|make) (?:a |an )?(?:legal |valid )?move|not (?:a )?(?:legal |valid )?move at all",
     "FORFEIT"),
    (r"count on|reckon with", "REPLY"),
    (r"respond(?:s|ed|ing)? to", "ANSWER"),
    (r"neutral|quiet|ordinary|normal|plain|any other|every other|all other|other moves?|everything else|anything else",
     "NEUTRAL"),
    (r"(?:(?:first|second|third|fourth|fifth|next|last|own|one) )?(?:mark|marks|symbol|symbols|piece|pieces)", "MARK"),
    *_values(),
)

# Concepts by their seeds (uri_core/sim/wordnet.py): words in any inflection, and WordNet senses for their
# synonyms; a phrase of LEXICON that matches comes first.
CONCEPTS: dict[str, tuple[str, ...]] = {
    "OPP": ("adversary.n.01", "rival", "enemy", "foe"),
    "CENTRE": ("center.n.04",),
    "DRAW": ("draw.n.03", "stalemate"),
    "THREAT": ("menace.n.01",),
    "COMPLETE": ("complete.v.01", "fill", "fill in", "fill up"),
    "BLOCK": ("block", "stop.v.03", "deny", "prevent", "thwart", "foil", "parry", "neutralise", "neutralize", "spoil",
              "refute", "plug"),
    "TAKE": ("take", "choose.v.01", "play", "place", "placement", "put", "write", "put down", "occupy", "claim", "grab", "seize", "pick", "secure",
             "prefer", "favour", "favor", "capture", "go for", "go in", "go into", "go to", "go after", "move in",
             "move into", "move to", "look for", "check for", "aim for", "hunt for", "search for"),
    "CREATE": ("make.v.03", "build", "form", "engineer", "arrange", "prepare", "generate", "produce", "threaten", "get",
               "construct", "establish", "set up"),
    "LEAVE": ("leave", "let.v.01", "give", "hand", "offer", "present"),
    "HOLD": ("hold", "have", "own", "control"),
    "END": ("end", "conclude", "terminate"),
    "TURNS": ("alternate",),
    "REPLY": ("reply", "response", "expect", "picture"),
    "ANSWER": ("answer", "respond", "counter", "meet"),
    "REWARD": ("reward", "score", "point", "earn", "worth", "penalty", "penalise", "penalize", "punish", "cost", "value"),
}

_TARGETS = ("CENTRE", "CORNER", "EDGE", "OPPOSITE_CORNER", "CELL_NUMBER", "TAKEN_CELL", "ANY_CELL", "CROSSING", "THAT_CELL",
            "FORK", "THREAT", "LINE3", "LINE", "WIN", "LOSS")
_VERBS = ("TAKE", "BLOCK", "CREATE", "COMPLETE", "LEAVE", "ANSWER")
_ACTORS = ("OPP", "NOVICE", "THEY", "SELF", "MARK_X", "MARK_O", "PLAYER")
# words that may stand between a verb's targets in a list ("the centre or a corner")
_LIST_WORDS = {"or", "and", "a", "an", "the", "any", "empty", "free", "open", "else", "another", "one"}
# words an instruction may start with before its verb ("always take", "then simply block")
_LEAD_WORDS = {"always", "also", "just", "simply", "only", "please", "then", "now", "again", "still", "instead",
               "immediately", "first", "quickly", "rather", "ever", "and", "keep", "continue", "carry", "on", "go",
               "by", "all", "means", "either"}
_PRONOUNS = {"it", "that", "this", "which", "such"}
_CELL_GROUPS = {"CENTRE": "[CENTRE]", "CORNER": "CORNERS", "EDGE": "EDGES"}


def _fork_cells(board: str, who: str) -> str:
    return f"[c for c in empty_cells({board}) if len(winning_cells(place({board}, c, {who}), {who})) >= 2]"


def _leaves(board: str, mover: str, other: str, what: str) -> str:
    """Moves of `mover` that do not end the game and after which `other` has `what` (a threat, a fork, or
    either): what a move leaves the opponent only counts if the opponent moves again."""
    after = f"place({board}, c, {mover})"
    threat = f"winning_cells({after}, {other})"
    fork = f"any(len(winning_cells(place({after}, d, {other}), {other})) >= 2 for d in empty_cells({after}))"
    test = {"threat": threat, "fork": fork, "loss": f"{threat} or {fork}"}[what]
    return f"[c for c in empty_cells({board}) if not has_line({after}, {mover}) and ({test})]"


@dataclass
class Phrase:
    """One verb and its target, with whose target it is; `trigger` is what ANSWER answers ("a corner")."""

    verb: str
    target: str
    owner: str            # "me", "other", "subject" (the clause's own actor), or "" when the text does not say
    number: int | None = None
    negated: bool = False
    trigger: str = ""


def _owner(tokens: list[Token], i: int) -> str:
    """Whose target token i is: an actor just before it ("the opponent's line", "your own"), or just after it
    ("two in a row of your own", "a line of theirs"), or inside it ("where their lines meet")."""
    inside = tokens[i].text.split()[1:]
    if any(w in ("their", "his", "her", "opponent's") for w in inside):
        return "they"
    if any(w in ("your", "my", "our") for w in inside):
        return "me"
    for tok in reversed(tokens[max(0, i - 3):i]):
        if tok.concept in ("OPP", "NOVICE", "MARK_O"):
            return "other"
        if tok.concept == "THEY":
            return "they"
        if tok.concept in ("SELF", "MARK_X"):
            return "me"
        if tok.concept == "OWN":
            return "subject"
        if tok.concept in _VERBS or tok.concept in _TARGETS:
            break
    after = tokens[i + 1:i + 4]
    if after and after[0].text in ("of", "for"):
        for tok in after[1:]:
            if tok.concept == "OWN":
                return "subject"
            if tok.concept in ("OPP", "NOVICE"):
                return "other"
            if tok.concept == "THEY":
                return "they"
            if tok.concept == "SELF":
                return "me"
    return ""


def _subject(tokens: list[Token]) -> str:
    """Who acts: the first actor before the verb or modal ("other", "they", "player", a mark, or "me")."""
    for tok in tokens:
        if tok.concept in _VERBS or tok.concept in ("REPLY", "END", "SHOULD", "WILL", "HOLD"):
            break
        if tok.concept in ("OPP", "NOVICE"):
            return "other"
        if tok.concept == "THEY":
            return "they"
        if tok.concept in ("MARK_X", "MARK_O"):
            return tok.concept
        if tok.concept == "PLAYER":
            return "player"
        if tok.concept == "SELF":
            return "me"
    return "me"


def _number(tok: Token) -> int | None:
    digits = [int(ch) for ch in tok.text if ch.isdigit()]
    return digits[-1] if digits else ({"four": 4}.get(tok.text.split()[-1]))


def phrases(tokens: list[Token]) -> list[Phrase]:
    """The verb-target pairs of a clause in order. A verb takes the target after it, and more targets only as a
    list ("the centre or a corner"); a target before any verb goes with an implied take; a negation ("never",
    "fail to") applies to the verb after it. A verb with no target keeps its default (blocking blocks a threat).
    ANSWER takes what it answers, then "with" what it plays."""
    out: list[Phrase] = []
    verb, verb_negated, pending = "", False, False
    taken = 0            # targets the current verb has
    last_target = -1
    trigger = ""
    answers_with = any(t.text == "with" for t in tokens)
    leave_to = ""        # "let your rival set up a fork": the rival gets what the next verb makes
    for i, tok in enumerate(tokens):
        c = tok.concept
        if c in ("NEG", "CANNOT", "BEFORE", "AFTER"):
            if verb and not taken:  # "blocking never loses", "blocking before winning": a new predicate
                out.append(Phrase(verb, "", "", negated=verb_negated))
            if verb:
                verb, taken = "", 0
            if c in ("NEG", "CANNOT"):
                pending = not pending  # "do not forget to block": the two negations cancel
        elif c in _ACTORS and verb == "LEAVE" and not taken:
            leave_to = {"OPP": "other", "NOVICE": "other", "MARK_O": "other", "THEY": "they", "SELF": "me",
                        "MARK_X": "me"}.get(c, "")
        elif c in _VERBS:
            if verb == "LEAVE" and leave_to and not taken:
                continue  # the verb of what is left to someone: the target still belongs to LEAVE
            if verb and not taken:
                out.append(Phrase(verb, "", "", negated=verb_negated))
            verb, verb_negated, pending, taken, trigger, leave_to = c, pending, False, 0, "", ""
        elif c in _TARGETS:
            if c == "WIN" and i + 1 < len(tokens) and tokens[i + 1].concept in _TARGETS:
                continue  # "winning" qualifies what follows ("a winning line")
            if verb == "ANSWER" and answers_with and not trigger and not (i > 0 and tokens[i - 1].text == "with"):
                trigger = c  # "answer a corner with the opposite corner"
                continue
            if taken and not all(t.text in _LIST_WORDS for t in tokens[last_target + 1:i]):
                continue  # a later noun of the clause, not another target of the verb
            number = _number(tok) if c == "CELL_NUMBER" else None
            owner = leave_to if verb == "LEAVE" and leave_to else _owner(tokens, i)
            out.append(Phrase(verb or "TAKE", c, owner, number, verb_negated if verb else pending, trigger))
            taken, last_target = taken + 1, i
    if verb and not taken:
        out.append(Phrase(verb, "", "", negated=verb_negated))
    return [p for p in out if p.target or p.verb in ("BLOCK", "COMPLETE")]


def _name(p: Phrase, avoid: bool) -> str:
    """A rule's function name from what it does ("block_threat", "avoid_centre"); names decide nothing."""
    verb = {"TAKE": "take", "BLOCK": "block", "CREATE": "create", "COMPLETE": "complete", "LEAVE": "leave",
            "ANSWER": "answer"}.get(p.verb, "play")
    target = (p.target or "threat").lower()
    owner = {"other": "opponent_", "they": "opponent_"}.get(p.owner, "")
    return f"{'never_' if avoid else ''}{verb}_{owner}{target}"


def _does_what_it_says(clause: Clause) -> bool:
    """"Whenever you can complete a line, do it": a main part that only refers back to its condition."""
    main = [t for t in clause.main if t.concept not in ("SHOULD", "WHENEVER") and t.text not in _LEAD_WORDS]
    return bool(clause.condition) and bool(main) and all(t.text in ("do", "so") or t.concept == "THAT_CELL"
                                                         for t in main) and bool(phrases(clause.condition))


_FORBIDS = ("may not", "must not", "shall not", "should not")


def _prohibition(main: list[Token]) -> bool:
    """"You may not pick ...", "you cannot play in a box that is taken", "an occupied cell may not be selected":
    a modal that forbids, with the player or (passive) the target as its subject."""
    words = [t for t in main if t.text not in ("a", "an", "the", "any", "be", "ever", "simply", "also")]
    if len(words) < 3 or words[2].concept not in _VERBS:
        return False
    forbids = words[1].concept == "NEG" and words[1].text in _FORBIDS or \
        words[1].concept == "CANNOT" and any(t.concept == "TAKEN_CELL" for t in words)
    return forbids and (words[0].concept in ("SELF", "PLAYER") or words[0].concept in _TARGETS)


def _passive_prohibition(main: list[Token]) -> bool:
    words = [t for t in main if t.text not in ("a", "an", "the", "any", "be", "ever", "simply", "also")]
    return _prohibition(main) and words[0].concept in _TARGETS


def _instruction(main: list[Token]) -> bool:
    """Whether a clause tells the player what to do: an imperative ("take", "never block", "avoid the corners"),
    a modal with the player as subject ("you should take", "X can take"), a passive one ("an edge should be
    played"), or a judgement ("... is best"). A relative clause ("lines that you can complete") is none."""
    duty = next((i for i, t in enumerate(main) if t.concept == "DUTY"), None)
    if duty is not None:
        main = main[duty + 1:]  # "the first priority is to win": what follows is the order
        if main and main[0].concept in _TARGETS:
            return True
    rest = [t for t in main if t.concept not in ("SHOULD", "WHENEVER", "CANNOT") and t.text not in _LEAD_WORDS]
    if rest and rest[0].concept == "NEG":
        return any(t.concept in _TARGETS or t.concept in _VERBS for t in rest)
    if _prohibition(main):
        return True
    if rest and rest[0].concept in _VERBS:
        # an imperative is the verb's base form: "blocking only reacts" and "takes" are not orders
        return not re.search(r"^\w+(?:ing|s|ed)\b", rest[0].text) or rest[0].text.startswith(("pass", "press"))
    for i, tok in enumerate(main):
        if tok.concept in _VERBS:
            before = main[:i]
            if any(t.text in ("that", "which", "who", "whom", "where") for t in before):
                return False
            modal = next((j for j, t in enumerate(before) if t.concept in ("SHOULD", "WILL")), None)
            if modal is None:
                return False
            actor = next((t.concept for t in reversed(before[:modal]) if t.concept in _ACTORS), "")
            passive = any(t.concept in _TARGETS for t in before[:modal]) and before[modal].concept == "SHOULD"
            return actor in ("SELF", "MARK_X", "MARK_O", "PLAYER") or not actor and passive
    return False


class TicTacToeGrammar:
    lexicon = LEXICON
    concepts = CONCEPTS

    # ------------------------------------------------------------------ targets and conditions as code
    @staticmethod
    def _who(owner: str, me: str, other: str, subject: str, default: str) -> str:
        if owner == "they":
            return subject if subject == other else other
        return {"me": me, "other": other, "subject": subject}.get(owner, default)

    def cells(self, p: Phrase, board: str, me: str, other: str, subject: str = "", context: str = "",
              context_kind: str = "") -> str | None:
        """The cells a phrase aims at, as an expression, for `me` to play on `board`. `subject` is the clause's
        actor; `context` the owner of the threat or fork its condition speaks of and `context_kind` which
        ("threat" or "fork"), for "that cell" and "the crossing cell"."""
        subject = subject or me
        default = context or (other if p.verb == "BLOCK" else me)
        who = self._who(p.owner, me, other, subject, default)
        if p.target in _CELL_GROUPS:
            return f"[c for c in {_CELL_GROUPS[p.target]} if {board}[c] == EMPTY]"
        if p.target == "CELL_NUMBER" and p.number is not None:
            return f"[c for c in [{p.number}] if {board}[c] == EMPTY]"
        if p.target == "OPPOSITE_CORNER":
            return f"[opposite(c) for c in CORNERS if {board}[c] == {other} and {board}[opposite(c)] == EMPTY]"
        if p.target == "ANY_CELL":
            return f"empty_cells({board})"
        if p.target == "TAKEN_CELL":
            return f"[c for c in range(9) if {board}[c] != EMPTY]"
        if p.target == "THAT_CELL" and context:
            who = context  # "put your mark there": the cell is the threat's or fork's, not the mark's owner's
        if p.target in ("THAT_CELL", "CROSSING") and context_kind:
            return _fork_cells(board, who) if context_kind == "fork" else f"winning_cells({board}, {who})"
        if p.target == "THAT_CELL":
            return None  # "it", "that cell" with nothing said before it to point at
        if p.verb == "LEAVE":
            receiver = who if p.owner else other
            if receiver == me:  # "a move that gives you a fork": a move that makes one
                return self.cells(Phrase("CREATE", p.target, "me", p.number), board, me, other, subject)
            return _leaves(board, me, receiver, {"FORK": "fork", "CROSSING": "fork", "LOSS": "loss"}.get(p.target, "threat"))
        if p.target == "LOSS":
            return _leaves(board, me, other, "loss")
        if p.target in ("FORK", "CROSSING"):
            return _fork_cells(board, who)
        if p.verb == "CREATE" and p.target in ("THREAT", "LINE"):
            return f"[c for c in empty_cells({board}) if winning_cells(place({board}, c, {who}), {who})]"
        return f"winning_cells({board}, {who})"

    def condition(self, tokens: list[Token], board: str, me: str, other: str) -> str | None:
        """A guard over `board`, or None when the condition cannot be read; "True" when it adds nothing."""
        groups: list[list[list[Token]]] = [[[]]]
        for tok in tokens:
            if tok.text == "or":
                groups.append([[]])
            elif tok.text in ("and", "nor", "but"):
                groups[-1].append([])
            else:
                groups[-1][-1].append(tok)
        alternatives = []
        for group in groups:
            parts = [self._predicate(part, board, me, other) for part in group if part]
            if not parts or any(p is None for p in parts):
                return None
            kept = [p for p in parts if p != "True"]
            alternatives.append(" and ".join(kept) if kept else "True")
        if "True" in alternatives:
            return "True"
        return " or ".join(f"({a})" if " and " in a and len(alternatives) > 1 else a for a in alternatives)

    @staticmethod
    def context(tokens: list[Token]) -> tuple[str, str]:
        """Whose threat or fork a condition speaks of ("other", "me" or "") and which ("threat", "fork" or "")."""
        for i, tok in enumerate(tokens):
            if tok.concept in ("THREAT", "FORK", "LINE", "LINE3", "WIN", "CROSSING"):
                found = _owner(tokens, i) or _subject(tokens)
                owner = {"they": "other", "subject": _subject(tokens)}.get(found, found)
                return owner, "fork" if tok.concept in ("FORK", "CROSSING") else "threat"
        return "", ""

    def _predicate(self, part: list[Token], board: str, me: str, other: str) -> str | None:
        concepts = [t.concept for t in part if t.concept]
        if not concepts:
            return None
        negated = any(c in ("NEG", "CANNOT") for c in concepts)
        actor = next((c for c in concepts if c in _ACTORS), "")
        who = {"OPP": other, "NOVICE": other, "THEY": other, "SELF": me, "MARK_X": "X", "MARK_O": "O"}.get(actor, "")
        target = next((c for c in concepts if c in _TARGETS or c in ("EMPTY_BOARD", "FULL")), "")
        verbs = [c for c in concepts if c in _VERBS]
        if not target:
            # "when they can", "every move", "it is your turn": no condition at all
            trivial = {"WHENEVER", "SELF", "TAKE", "SHOULD", "WILL", "PLAYER", "OPP", "THEY", "NOVICE", "CAREFUL"}
            marks = [c for c in concepts if c in ("MARK_X", "MARK_O")]
            if len(marks) == 1 and concepts[0] == "SELF" and set(concepts) <= trivial | set(marks) and not negated:
                return f"{me} == {'X' if marks[0] == 'MARK_X' else 'O'}"   # "if you are X": the mover's mark
            return "True" if set(concepts) <= trivial else None
        if who == me and any(v in ("BLOCK", "TAKE", "ANSWER", "LEAVE") for v in verbs):
            return None  # "when you block a fork": the learner's own action, not a state of the board
        if target == "EMPTY_BOARD":
            test = f"len(empty_cells({board})) == 9"
        elif target == "FULL":
            test = f"not empty_cells({board})"
        elif target in _CELL_GROUPS or target == "CELL_NUMBER":
            tok = next(t for t in part if t.concept == target)
            group = _CELL_GROUPS.get(target) or f"[{_number(tok)}]"
            if "IS_EMPTY" in concepts:
                test = f"any({board}[c] == EMPTY for c in {group})"
            elif "IS_TAKEN" in concepts and not who:
                test = f"any({board}[c] != EMPTY for c in {group})"
            elif who:
                test = f"any({board}[c] == {who} for c in {group})"
            else:
                return None
        elif target in ("THREAT", "WIN", "LINE", "LINE3"):
            if not who:
                return None
            test = f"winning_cells({board}, {who})"
        elif target in ("FORK", "CROSSING"):
            if not who:
                return None
            test = _fork_cells(board, who)
        elif target == "THAT_CELL" and ("IS_EMPTY" in concepts or not who):
            return "True"  # "and the third cell is empty": already said by the threat
        else:
            return None
        return f"not {test}" if negated else test

    # ------------------------------------------------------------------ reading a clause
    def read(self, clause: Clause) -> list[Statement]:
        every = clause.condition + clause.main
        concepts = {t.concept for t in every}
        if any(c.startswith("VALUE:") for c in concepts):
            return self._reward(clause)
        listed = clause.joined == ":" and clause.rank is not None and bool(clause.main) and \
            all(t.concept in _TARGETS or t.text in _LIST_WORDS for t in clause.main)   # "Last of all: an edge"
        if listed or _instruction(clause.main) or _does_what_it_says(clause) or clause.relative and len(phrases(clause.main)) > 1 or \
                clause.has("EVAL_GOOD", "NEG_AFTER") and phrases(clause.main):
            return self._policy(clause)
        return self._dynamics(clause)

    @staticmethod
    def _statement(kind: str, clause: Clause, guard: str | None, body: list[str], head: list[str] = (),
                   name: str = "") -> Statement:
        lines = [*head, f"if {guard}:", *("    " + b for b in body)] if guard and guard != "True" else [*head, *body]
        return Statement(kind, lines, clause.rank, clause.sentence, title=clause.text, name=name)

    def _guard(self, clause: Clause, board: str, me: str, other: str) -> tuple[str | None, list[Token]]:
        """The clause's guard (None: unreadable) and its condition tokens; a clause after ":" elaborates the one
        before it and shares its condition."""
        tokens = clause.condition
        unless = clause.unless
        if not tokens and clause.joined == ":" and clause.previous is not None:
            tokens, unless = clause.previous.condition, clause.previous.unless
        if not tokens:
            return "True", tokens
        read = self.condition(tokens, board, me, other)
        if read is None:
            return None, tokens
        return (f"not ({read})" if unless else read), tokens

    def _policy(self, clause: Clause) -> list[Statement]:
        main = clause.main
        cut = next((i for i, t in enumerate(main) if t.concept in ("COND", "UNLESS")), None)
        main = main[:cut]
        subject = _subject(main)
        found = phrases(main)
        if _does_what_it_says(clause):
            # "whenever you can complete a line, do it": what the condition says can be done
            found = [Phrase(p.verb, p.target, p.owner, p.number) for p in phrases(clause.condition)]
            clause = Clause(text=clause.text, sentence=clause.sentence, main=main, rank=clause.rank,
                            paragraph=clause.paragraph, words=clause.words)
        if not found or subject in ("other", "they"):
            return []
        cell = next((p.target for p in found if p.target in _CELL_GROUPS), "")
        if cell:  # "take the centre unless it is occupied": "it" is the centre
            clause.condition = [Token(t.text, cell) if t.concept == "THAT_CELL" else t for t in clause.condition]
        guard, tokens = self._guard(clause, "board", "player", "opponent(player)")
        if guard is None:
            if clause.rank is None:
                return []
            guard = "True"  # a ranked rule whose condition cannot be read applies in its rank's turn
        owner, kind = self.context(tokens)
        drawn: list[int] = []
        if not kind and any(p.target == "THAT_CELL" for p in found) and not clause.has("NEG", "CANNOT"):
            # "Do you have two in a line with the third box empty? Fill that box.": the cell of the sentence before
            for before in reversed(clause.earlier[-2:]):
                # what the clause before checks ("examine whether the opponent holds two ...") before its condition
                owner, kind = self.context(before.main)
                if not kind:
                    owner, kind = self.context(before.words)
                if kind:
                    drawn = [before.sentence]
                    break
        context = {"other": "opponent(player)", "me": "player"}.get(owner, "")
        if subject in ("MARK_X", "MARK_O"):
            mark = "X" if subject == "MARK_X" else "O"
            guard = f"player == {mark}" if guard == "True" else f"player == {mark} and {guard}"
        flip = clause.has("NEG_AFTER") or _passive_prohibition(main)   # "... is a mistake", "X may not be played"
        out, preferred = [], ""
        for p in found:
            avoid = p.negated != flip
            if p.verb == "LEAVE" and not avoid and p.owner != "me":
                continue  # "leave them a line" as advice is nothing a player does
            cells = self.cells(p, "board", "player", "opponent(player)", context=context, context_kind=kind)
            if cells is None:
                continue
            rule_guard = guard
            if p.trigger in _CELL_GROUPS:  # "answer a corner with ...": the opponent holds one
                held = f"any(board[c] == opponent(player) for c in {_CELL_GROUPS[p.trigger]})"
                rule_guard = held if guard == "True" else f"{guard} and {held}"
            body = [f"avoid({cells})"] if avoid else [f"cells = {cells}", "if cells:", "    return choice(cells)"]
            preferred = preferred or ("" if avoid else cells)
            out.append(self._statement("policy", clause, rule_guard, body, name=_name(p, avoid)))
        for p in phrases(clause.aside):   # "instead of B, do A": no B while A can be done
            cells = self.cells(p, "board", "player", "opponent(player)", context=context)
            if cells is not None and preferred:
                aside_guard = preferred if guard == "True" else f"{guard} and {preferred}"
                out.append(self._statement("policy", clause, aside_guard, [f"avoid({cells})"], name=_name(p, True)))
        if clause.relative == "after":
            out.reverse()
        for statement in out:
            statement.drawn_from = drawn
        return out

    def _dynamics(self, clause: Clause) -> list[Statement]:
        every = clause.condition + clause.main
        concepts = [t.concept for t in every]
        subject = _subject(clause.main)
        head = ["after = place(board, action, player)"]
        out: list[Statement] = []
        drawn: list[int] = []
        main_concepts = clause.concepts()
        completes = "END" in main_concepts and "COMPLETE" in main_concepts and "LINE" in main_concepts
        lines_win = ("LINE3" in concepts or "WIN" in main_concepts and "LINE" in main_concepts or completes) and \
            not clause.has("CAUTION") and not any(c in ("NEG", "CANNOT") for c in clause.concepts("condition"))
        if not lines_win and "FULL" not in concepts and ("END" in concepts or "DRAW" in concepts) and \
                not any(c in _TARGETS or c in _VERBS for c in concepts) and subject not in ("other", "they") and \
                any(t.text in ("this", "that", "then", "it", "so") for t in clause.words):
            # "The game stops the moment someone does this.", "Then nobody wins.": the end of what the sentences
            # before describe (three in a line, a full board)
            said = {e.sentence: set(e.concepts("condition") + e.concepts()) for e in clause.earlier[-3:]}
            before = set().union(*said.values()) if said else set()
            lines_win = "LINE3" in before and "END" in concepts
            if "FULL" in before and "LINE3" not in before:
                concepts = [*concepts, "FULL"]
            drawn = [n for n, found in said.items() if "LINE3" in found and lines_win or "FULL" in found and
                     "FULL" in concepts]
        if lines_win and ("WIN" in concepts or "END" in concepts) and "THREAT" not in concepts and \
                "DRAW" not in concepts and subject not in ("other", "they"):
            out.append(self._statement("dynamics", clause, "has_line(after, player)", ["return game_over(player)"],
                                       head, name="line_ends_the_game"))
        if "FULL" in concepts and ("DRAW" in concepts or "END" in concepts):
            out.append(self._statement("dynamics", clause, "not empty_cells(after) and not has_line(after, player)",
                                       ["return game_over(None)"], head, name="full_board_draws"))
        if out:
            for statement in out:
                statement.drawn_from = drawn
            return out
        main = clause.main
        cut = next((i for i, t in enumerate(main) if t.concept in ("COND", "UNLESS")), None)
        main = main[:cut]
        replier = subject in ("other", "they") or any(t.concept == "REPLY" for t in main)
        if replier and any(t.concept in _VERBS for t in main):
            guard, tokens = self._guard(clause, "after", "player", "opponent(player)")
            if guard is None:
                return []
            for p in phrases(main):
                # seen from the replier: "their own line" is its own, "your line" the learner's
                owner = {"subject": "me", "they": "me", "other": "me", "me": "other"}.get(p.owner, "")
                reply = Phrase(p.verb, p.target, owner, p.number, p.negated, p.trigger)
                cells = self.cells(reply, "after", "opponent(player)", "player")
                if cells is None:
                    continue
                if p.negated or clause.negated:
                    body = [f"avoid({cells})"]
                else:
                    body = [f"cells = {cells}", "if cells:", "    return reply(choice(cells))"]
                out.append(self._statement("dynamics", clause, guard, body, head,
                                           name="reply_" + _name(p, p.negated or clause.negated)))
            return out
        if "FORFEIT" in concepts:
            # "a move into an occupied cell is not a move at all; ... it counts as a forfeit": the one who tries
            # loses; the occupied cell may be named in the sentences before ("If you try, it does not count")
            drawn = sorted({c.sentence for c in [*clause.earlier[-2:], clause]
                            if any(t.concept in ("TAKEN_CELL", "IS_TAKEN") for t in c.words)})
            if drawn:
                statement = self._statement("dynamics", clause, "board[action] != EMPTY",
                                            ["return game_over(opponent(player))"], name="occupied_cell_forfeits")
                statement.drawn_from = [n for n in drawn if n != clause.sentence]
                return [statement]
        if "TURNS" in concepts:
            return [self._statement("dynamics", clause, None, ["next_player = opponent(player)"], name="turns_alternate")]
        places = "MARK" in concepts and "TAKE" in concepts and "IS_EMPTY" in concepts and subject in ("player", "me") \
            and not any(c in _TARGETS and c not in ("ANY_CELL", "THAT_CELL") for c in concepts) and not clause.negated
        if places:   # "On your turn you write your own mark in one empty box": what a move is
            return [self._statement("dynamics", clause, None, head, name="a_move_places_a_mark")]
        return []

    def _reward(self, clause: Clause) -> list[Statement]:
        words = [t for t in clause.words if not t.concept.startswith("ORDER:")]
        concepts = [t.concept for t in words]
        values = [i for i, t in enumerate(words) if t.concept.startswith("VALUE:")]
        value = int(words[values[-1]].concept.split(":")[1])
        if "NEUTRAL" in concepts:
            return [Statement("reward", [f"PRIORITY = {LAST}", f"return {value}"], LAST, clause.sentence,
                              title=clause.text, name="reward_any_other_move")]
        subject, rest = words[:values[0]], words[values[-1] + 1:]
        described = [t for t in subject if t.concept not in ("", "REWARD") or t.text not in (
            "a", "an", "the", "such", "this", "that", "each", "every", "and", "is", "are", "s", "at", "as")]
        pronoun = any(t.text in _PRONOUNS for t in subject)
        drawn: list[int] = []
        if not described and not pronoun:       # "Scores: +2 for a win"
            test = self._move_test(rest)
        elif all(t.concept == "THAT_CELL" or t.text in ("move", "one") for t in described) and \
                clause.previous is not None:    # "..., and it scores -2": the move of the clause before
            test = self._move_test(clause.previous.words)
        else:
            test = self._move_test(subject)
        if test is None and rest[:1] and rest[0].text in ("by", "for"):
            # "picking up that plus one by blocking, you'll ...": the move after "by", up to the next clause's subject
            end = next((i for i, t in enumerate(rest) if i and (t.text == "," or t.concept in _ACTORS + ("WILL", "SHOULD"))),
                       len(rest))
            test = self._move_test(rest[:end])
        if test is None and pronoun:
            # "It scores +2.", "That's minus one.", "Such a move is valued at -2": the move the sentences before
            # describe, the nearest that singles one out
            earlier = [c for c in [*clause.earlier, clause.previous] if c is not None][-3:]
            context = [c.words for c in reversed(earlier)]
            for before in reversed(earlier):
                test = self._move_test(before.words, context)
                if test not in (None, "action in empty_cells(board)"):
                    drawn = [before.sentence]
                    break
            else:
                test = None
        if test is None:
            return []
        return [Statement("reward", [f"if {test}:", f"    return {value}"], clause.rank, clause.sentence,
                          title=clause.text, name=f"reward_{'minus_' if value < 0 else ''}{abs(value)}",
                          drawn_from=[n for n in drawn if n != clause.sentence])]

    def _move_test(self, tokens: list[Token], context: Sequence[list[Token]] = ()) -> str | None:
        """What a move must be for a reward to apply, read from the words that describe it; `context`, the clauses
        before (the nearest first), says whose threat a move "somewhere else" ignores."""
        elsewhere = any(t.concept == "ANY_CELL" and re.search(r"\belse(?:where)?\b", t.text) for t in tokens)
        if elsewhere:   # "a novice who plays elsewhere", "puts a mark somewhere else": not where the threat is
            owner, kind = "", ""
            for words in [tokens, *context]:
                owner, kind = self.context(words)
                if kind:
                    break
            if kind == "threat" and owner:
                cells = f"winning_cells(board, {'player' if owner == 'me' else 'opponent(player)'})"
                return f"{cells} and action not in {cells}"
        tokens = [t for t in tokens if t.concept != "THAT_CELL"]
        concepts = [t.concept for t in tokens]
        # a move that loses is what its clause is about; a verb with no target ("fills the box") says least
        found = phrases(tokens)
        if "LOSS" in concepts and all(p.target != "LOSS" for p in found):
            found.append(Phrase("TAKE", "LOSS", ""))  # "that move still loses": the loss is what the move does
        # "... and you don't stop it": a move that leaves undone what it should do is what the score is for
        missed = [p for p in found if p.negated and p.verb in ("BLOCK", "COMPLETE") and not p.target]
        for p in sorted(found, key=lambda p: (p.target != "LOSS", p not in missed, not p.target and not p.negated)):
            if p.target == "LOSS":
                return f"action in {_leaves('board', 'player', 'opponent(player)', 'loss')} or " \
                       f"has_line(next_board, opponent(player))"
            cells = self.cells(p, "board", "player", "opponent(player)")
            if cells is None:
                continue
            if p.verb == "LEAVE":
                return f"action in {cells}"
            return f"{cells} and action not in {cells}" if p.negated else f"action in {cells}"
        if "DRAW" in concepts:
            return "not empty_cells(next_board) and not has_line(next_board, player)"
        return None
