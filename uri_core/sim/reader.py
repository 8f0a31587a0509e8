"""The simulator's reader: English sentences into clauses a game's grammar turns into pseudocode.

The reader knows English, not games. It splits a text into sentences and clauses, maps words and
phrases to concepts through a lexicon (the reader's own words for negation, order and conditions, plus
the game's nouns and verbs), and marks in each clause:

- its condition (`if`, `when`, `whenever`, `once`, `as soon as`, `unless`, a leading `on ...,`
  / `against ...,` / `with ...,` phrase, or a trailing `if ...` / `when ...` / `unless ...`);
- whether its main part is negated (`never`, `not`, `no`, `avoid`, `refrain from`, `stay away from`,
  `... is a mistake`), and what `instead of` / `rather than` sets aside;
- its rank from order words (`first`, `second`, ... `then`, `next`, `finally`, `lastly`, `as a last resort`,
  `otherwise`, `if nothing else`), and the order of `X before Y`, `X comes before Y`, `X over Y`.

Reasons (`because ...`, `since ...`) and parentheses are skipped. The game's grammar reads the concepts of
each clause into statements; a clause it cannot read gives nothing, and is counted as not read.
"""

from __future__ import annotations

import functools
import keyword
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from uri_core.paragraphs import split_paragraphs
from uri_core.sim.rules import LAST
from uri_core.sim.wordnet import Concepts, is_noun

# ------------------------------------------------------------------------------------------- the words
# Each entry: a regular expression over lower-case text (word boundaries added) and its concept.
ENGLISH: tuple[tuple[str, str], ...] = (
    # negation of what follows
    (r"never|not ever|at no (?:time|point)|under no circumstances?|in no case", "NEG"),
    (r"do not|does not|did not|should not|must not|shall not|may not|need not|ought not to|not|no longer|none|neither"
     r"|nor", "NEG"),
    (r"avoid(?:s|ing|ed)?|refrain(?:s|ing)? from|ceas(?:e|es|ed|ing)(?: to)?|stay(?:s|ing)? away from|steer(?:s|ing)? clear of"
     r"|keep(?:s|ing)? away from|shun(?:s|ning)?|resist(?:s|ing)? (?:the )?(?:urge|temptation) to"
     r"|beware of|be wary of|guard against|forget about", "NEG"),
    (r"instead of|rather than|in place of", "CONTRAST"),
    (r"it is (?:a |an )?(?:\w+ )?(?:mistake|error|blunder|bad idea|bad|wrong|unwise|dangerous|pointless|foolish) to",
     "NEG"),
    (r"(?:is|are|would be|was|remains?) (?:a |an |the )?(?:\w+ )?(?:mistake|error|blunder|bad idea|bad|wrong|weak"
     r"|poor(?: choice| move)?|pointless|useless|dangerous|costly|a waste)", "NEG_AFTER"),
    (r"(?:is|are|would be|remains?) (?:the |a |an )?(?:best|good|strong|right|correct|wise|ideal|sound|excellent"
     r"|recommended|preferred|strongest|safest|safe)(?: (?:move|choice|reply|answer|idea|plan|option|cell|square))?"
     r"|the (?:best|strongest|right|correct|ideal|safest)(?: first| opening| next)? (?:move|choice|reply|answer|play)"
     r" (?:is|are)", "EVAL_GOOD"),
    (r"take care|be careful|watch out|make certain|(?:check|examine|see|ask (?:yourself )?|consider|determine|look to see)"
     r" (?:whether|if)|check that", "CAUTION"),
    (r"cannot|can not|could not|unable to|fails? to|failing to|failed to|failures? to|neglect(?:s|ing)? to|miss(?:es|ing|ed)?"
     r"|forget(?:s|ting)? to|omit(?:s|ting)? to", "CANNOT"),
    # conditions
    (r"if|when|whenever|once|as soon as|in case|provided(?: that)?|assuming|whereever|wherever|as long as"
     r"|in (?:a|any) position where|in positions where", "COND"),
    (r"unless|except when|except if", "UNLESS"),
    # order
    (r"first of all|firstly|first|to begin with|to start with|above all|before anything else|first and foremost"
     r"|top priority|highest priority|the most important(?: rule| thing)?|start by|begin by|first priority",
     "ORDER:1"),
    (r"secondly|second|second priority", "ORDER:2"),
    (r"thirdly|third", "ORDER:3"),
    (r"fourthly|fourth", "ORDER:4"),
    (r"fifthly|fifth", "ORDER:5"),
    (r"sixthly|sixth", "ORDER:6"),
    (r"seventhly|seventh", "ORDER:7"),
    (r"eighthly|eighth", "ORDER:8"),
    (r"ninthly|ninth", "ORDER:9"),
    (r"tenth", "ORDER:10"),
    (r"then|next|after that|afterwards|after this|subsequently|otherwise|failing (?:that|this)|if not|else", "ORDER:NEXT"),
    (r"finally|lastly|last of all|as a last resort|last resort|last|if all else fails"
     r"|as a fallback|(?:if|when) nothing (?:else|more urgent|better)(?: (?:applies|works|is possible|is on the board"
     r"|is left|remains|is available|is there))?|(?:if |when )?none of (?:these|the above|them|those)(?: rules?| ideas?| moves?)?"
     r"(?: (?:applies|apply|fits?|works?|is possible|is available))?|nothing (?:more urgent|better|else)"
     r"|only (?:then|at the end)|lowest priority|least of all|final (?:priority|rule|step|resort)|(?:if|when) (?:none|no \w+)"
     r" (?:of (?:that|this|these|those|the above|them) |above |so far )?(?:applies|apply|fits?|works?|is possible|helps?)|no better (?:choice|option|move)"
     r"|(?:when|if) (?:you have|there is|you have got|you have) no (?:other |better )?choice", "ORDER:LAST"),
    (r"(?:if|when|where) none of (?:the foregoing|the preceding|the previous|the above|the rules above|these|those)"
     r" (?:applies|apply|fits?|holds?)", "ORDER:REST"),
    (r"comes? before|goes? before|takes? precedence over|(?:is|are) more important than|matters? more than"
     r"|ahead of|beats?|trumps?|outranks?|before", "BEFORE"),
    (r"comes? after|(?:is|are) less important than|only after|after", "AFTER"),
    (r"even if|even when|even though|although|though", "CONCESSION"),
    # reasons and asides are skipped
    (r"because|since|for example|for instance|so that|in order that|as this|as it|which is why|that is why"
     r"|so(?= (?:the|that|they|you|it|he|she|your|their|there)\b)", "REASON"),
    (r"(?:on |in |at )?(?:the |their |your |his |her |its )?next (?:move|turn|go|play)|every (?:move|turn|time)"
     r"|each (?:move|turn)|at once|immediately|right away|at all times|any time"
     r"|if so|if that is the case|if (?:they|he|she|it) (?:can|does|do)", "WHENEVER"),   # "If so, stop it."
    # modality and subjects the grammars use
    (r"(?:is|are) to(?! be\b)|(?:is|are)(?= (?:never|not) to\b)", "DUTY"),    # "the first priority is to win"
    (r"always|should|shall|must|ought to|need to|needs to|have to|has to|try to|make sure(?: to)?|be sure to|remember to"
     r"|(?:is|are) (?:advised|required|expected|supposed) to"
     r"|it is (?:best|wise|good) to|you want to|want to|aim to|prefer to|it pays to", "SHOULD"),
    (r"will|would|is going to|are going to|tends? to|usually|often|typically|may|might|can|could", "WILL"),
)
_ABBREVIATIONS = re.compile(r"\b(e\.g|i\.e|etc|vs|cf|approx|no)\.", re.IGNORECASE)
_CONTRACTIONS = ((r"\bcan't\b", "cannot"), (r"\bwon't\b", "will not"), (r"\bn't\b", " not"),
                 (r"(\w)n't\b", r"\1 not"), (r"\bi'm\b", "i am"), (r"'re\b", " are"), (r"'ll\b", " will"),
                 (r"'ve\b", " have"), (r"\blet's\b", "let us"))
_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[\"'(\[]?[A-Z0-9+\-−])")
# Where a sentence splits into clauses; the separator is kept (a clause after ":" elaborates the one before).
_CLAUSE_SPLIT = re.compile(r"(\s*;\s*|\s*:\s+|,\s+(?=(?:after which|whereupon|at which point)\b)|,\s+(?=(?:but|so|yet|and then|then|and so|or else|otherwise|whereas|while)\b)"
                           r"|\s+(?=(?:but|whereas)\b)|,\s+and\s+(?=(?:you|they|the|a|an|it|we|he|she|x|o|your|their|when|if|whenever"
                           r"|once|unless)\b))",
                           re.IGNORECASE)
_WORD = re.compile(r"[+\-−]?\d+(?:\.\d+)?|[a-z]+(?:-[a-z]+)*|[,]")


@dataclass(frozen=True)
class Token:
    text: str
    concept: str = ""     # "" for a word the lexicon does not know

    def __repr__(self) -> str:
        return self.concept or self.text


@dataclass
class Clause:
    """One clause of a sentence, read as concepts. `sentence` numbers the sentences of the text."""

    text: str
    sentence: int
    main: list[Token]
    condition: list[Token] = field(default_factory=list)
    unless: bool = False            # the condition came with "unless": it must not hold
    negated: bool = False           # the main part is negated
    aside: list[Token] = field(default_factory=list)   # what "instead of" / "rather than" sets aside
    rank: int | None = None
    relative: str = ""              # "before" / "after": the clause orders two things
    paragraph: int = 0
    words: list[Token] = field(default_factory=list)   # every token in the text's order (order words kept)
    joined: str = ""                # the separator before this clause in its sentence ("", ";", ":", ",")
    previous: Clause | None = None  # the clause before it in the same sentence
    earlier: list[Clause] = field(default_factory=list, repr=False)  # the paragraph's clauses before this one

    def concepts(self, part: str = "main") -> list[str]:
        return [t.concept for t in getattr(self, part) if t.concept]

    def has(self, *concepts: str, part: str = "main") -> bool:
        found = self.concepts(part)
        return any(c in found for c in concepts)


@dataclass
class Statement:
    """Pseudocode lines (one indent level below the function head) a grammar read from one clause."""

    kind: str
    lines: list[str]
    rank: int | None
    sentence: int
    title: str = ""
    paragraph: int = 0
    name: str = ""                  # the rule's function name; the title's words when empty
    drawn_from: list[int] = field(default_factory=list)  # earlier sentences it refers back to ("Fill that box.")


class Grammar(Protocol):
    """A game's part of the reader: its words, and how a clause of them becomes statements.

    `lexicon` holds (regular expression, concept) pairs for the game's phrases; `concepts` (optional) maps a
    concept to its seeds, words or WordNet senses (see uri_core/sim/wordnet.py), matched in any inflection
    where no phrase of the lexicon matched."""

    lexicon: Sequence[tuple[str, str]]

    def read(self, clause: Clause) -> list[Statement]: ...


@functools.lru_cache(maxsize=16)
def _compile(lexicon: tuple[tuple[str, str], ...]) -> list[tuple[re.Pattern[str], str]]:
    return [(re.compile(rf"(?<![\w-])(?:{pattern})(?![\w-])"), concept) for pattern, concept in lexicon]


def normalise(text: str) -> str:
    text = text.replace("’", "'").replace("‘", "'").replace("“", '"').replace("”", '"').replace("−", "-")
    text = text.replace("–", " - ").replace("—", " - ").lower()
    for pattern, repl in _CONTRACTIONS:
        text = re.sub(pattern, repl, text)
    return text


def paragraphs(text: str) -> list[list[str]]:
    """The sentences of each paragraph: headings, list markers and parentheses dropped."""
    out: list[list[str]] = []
    for paragraph in split_paragraphs(text):
        lines = [ln.strip() for ln in paragraph.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        body = " ".join(re.sub(r"^(?:[-*]|\d+[.)])\s+", "", ln) for ln in lines)
        body = re.sub(r"\([^()]*\)", " ", body)
        body = _ABBREVIATIONS.sub(lambda m: m.group(1).replace(".", ""), body)
        found = [s.strip() for s in _SENTENCE_END.split(body) if s.strip()]
        if found:
            out.append(found)
    return out


def sentences(text: str) -> list[str]:
    return [s for paragraph in paragraphs(text) for s in paragraph]


@functools.lru_cache(maxsize=16)
def concepts_of(seeds: tuple[tuple[str, tuple[str, ...]], ...]) -> Concepts:
    return Concepts(dict(seeds))


def grammar_concepts(grammar: Grammar) -> Concepts | None:
    seeds = getattr(grammar, "concepts", None)
    return concepts_of(tuple((k, tuple(v)) for k, v in seeds.items())) if seeds else None


def _words(text: str, concepts: Concepts | None) -> list[Token]:
    found = _WORD.findall(text)
    if concepts is None:
        return [Token(w) for w in found]
    out: list[Token] = []
    pos = 0
    for start, stop, concept in concepts.match(found):
        out += [Token(w) for w in found[pos:start]]
        out.append(Token(" ".join(found[start:stop]), concept))
        pos = stop
    return out + [Token(w) for w in found[pos:]]


def tokens(text: str, lexicon: tuple[tuple[str, str], ...], concepts: Concepts | None = None) -> list[Token]:
    """Words and phrases as tokens: the longest lexicon phrase wins, the game's phrases before English ones;
    between them, the game's concepts by the words' base forms."""
    low = normalise(text)
    spans: list[tuple[int, int, str]] = []
    for rank, (regex, concept) in enumerate(_compile(lexicon)):
        for m in regex.finditer(low):
            if m.end() > m.start():
                spans.append((m.start(), m.end(), f"{rank:04d}{concept}"))
    spans.sort(key=lambda s: (s[0], -(s[1] - s[0]), s[2]))
    chosen: list[tuple[int, int, str]] = []
    end = -1
    for start, stop, concept in spans:
        if start >= end:
            chosen.append((start, stop, concept[4:]))
            end = stop
    out: list[Token] = []
    pos = 0
    for start, stop, concept in chosen:
        out += _words(low[pos:start], concepts)
        out.append(Token(low[start:stop], concept))
        pos = stop
    return out + _words(low[pos:], concepts)


def _split_off(part: list[Token], concept: str) -> tuple[list[Token], list[Token]]:
    """(before, after) the first token of `concept`; after is empty when there is none."""
    for i, tok in enumerate(part):
        if tok.concept == concept:
            return part[:i], part[i + 1:]
    return part, []


def _until_comma(part: list[Token]) -> tuple[list[Token], list[Token]]:
    for i, tok in enumerate(part):
        if tok.text == ",":
            return part[:i], part[i + 1:]
    return part, []


_LEADING_CONDITION = ("on", "against", "with", "in", "at", "during", "after", "before", "given", "for")


def _opens_condition(toks: list[Token]) -> bool:
    """Whether a clause opens with a condition: "if", "when", "unless" ..., a leading "where" ("Where the opponent
    holds the centre, take a corner"), or "should" inverted before its subject ("Should they fork, ...")."""
    if not toks:
        return False
    if toks[0].concept in ("COND", "UNLESS"):
        return True
    return toks[0].text in ("where", "should") and any(t.text == "," for t in toks[2:])


def _split_condition(toks: list[Token]) -> tuple[list[Token], list[Token], bool]:
    """(condition, main, unless) of a clause's tokens."""
    if _opens_condition(toks):
        unless = toks[0].concept == "UNLESS"
        head, rest = _until_comma(toks[1:])
        if rest:
            return head, rest, unless
        body = toks[1:]  # no comma: the main part starts at "then" or at a modal ("should", "always" ...)
        cut = next((i for i, t in enumerate(body) if i > 0 and (t.text == "then" or t.concept == "SHOULD")), None)
        return (body[:cut], body[cut:], unless) if cut is not None else ([], body, unless)
    if toks and toks[0].text in _LEADING_CONDITION and any(t.text == "," for t in toks):
        head, rest = _until_comma(toks[1:])
        return head, rest, False
    modal = next((i for i, t in enumerate(toks) if t.concept == "SHOULD"), None)
    if toks and toks[0].text in _LEADING_CONDITION and modal is not None and modal >= 3:
        # "On an empty board the player shall occupy ...": the phrase before the subject of the modal
        return toks[1:modal - 1], toks[modal - 1:], False
    for i, tok in enumerate(toks):
        if tok.concept in ("COND", "UNLESS") and i > 0:
            return toks[i + 1:], toks[:i], tok.concept == "UNLESS"
    return [], toks, False


_ORDINALS = frozenset("first second third fourth fifth sixth seventh eighth ninth tenth last final next".split())
# nouns after which an ordinal ranks ("the second priority"); before any other noun it only describes ("the third cell")
_RANKING_NOUNS = frozenset("priority priorities rule rules step steps thing things tip tips job duty concern principle "
                           "task order choice preference option idea resort".split())


def _describes(toks: list[Token], i: int) -> bool:
    """Whether the ordinal at i is an adjective of a noun ("the third cell is vacant", "the last box is free",
    "the first participant to ..."), not an order word: inside the clause and followed by a word that is not a
    ranking noun."""
    if toks[i].text not in _ORDINALS:
        return False
    following = toks[i + 1] if i + 1 < len(toks) else None
    if following is not None and following.text in _RANKING_NOUNS:
        return False
    if i > 1 and toks[i - 1].text == "the":
        return True    # "... and the third is vacant": the ordinal stands for a noun said before
    if following is None or not following.text.isalpha():
        return False
    if following.concept.startswith("ORDER:") or following.concept in ("SHOULD", "DUTY", "NEG", "COND"):
        return False
    return is_noun(following.text.split()[-1]) and following.text not in ("you", "we", "i", "always", "try", "take")


def _rank(toks: list[Token], previous_rank: int | None) -> tuple[list[Token], int | None]:
    """The tokens without their order words, and the rank those words give; an ordinal that describes a noun
    ("the third cell") stays a word."""
    rank: int | None = None
    kept: list[Token] = []
    for i, tok in enumerate(toks):
        if not tok.concept.startswith("ORDER:"):
            kept.append(tok)
            continue
        if _describes(toks, i):
            kept.append(Token(tok.text))
            continue
        value = tok.concept.split(":", 1)[1]
        if value == "LAST":
            rank = LAST
        elif value == "REST":
            rank = LAST if rank is None else rank  # "the seventh priority ..., where none of the above applies"
        elif value == "NEXT":
            if rank is None and previous_rank is not None and previous_rank < LAST:
                rank = previous_rank + 1
        elif rank is None:
            rank = int(value)
    return kept, rank


def _without_participle(toks: list[Token]) -> list[Token]:
    """The tokens before a trailing participial phrase, which says what the clause brings about, not what to do
    ("..., compelling the opponent to block", "..., thereby closing the diagonal", "..., the corners ranking next")."""
    for i, tok in enumerate(toks):
        if tok.text != "," or i < 3 or any(t.concept in ("COND", "UNLESS", "SHOULD", "WILL", "DUTY") for t in toks[i:]):
            continue   # a later modal is the sentence's own verb ("Any player ..., or standing ..., may ...")
        for j in range(i + 1, min(i + 4, len(toks))):
            word = toks[j]
            participle = not word.concept and len(word.text) > 5 and word.text.endswith("ing") and \
                word.text not in ("nothing", "something", "anything", "everything")
            # a consequence ("thereby ...", "compelling ..."), or a participle with its own subject ("the corners
            # ranking next"); a bare participle may be the order itself ("..., committing more players forward")
            if word.text in _CONSEQUENCE or participle and j > i + 1:
                return toks[:i]
            if word.concept and word.concept not in _ACTOR_LIKE:
                break
    return toks


_CONSEQUENCE = frozenset("thereby thus hence compelling forcing obliging causing whereby".split())
_ACTOR_LIKE = ("OPP", "THEY", "SELF", "PLAYER", "MARK_X", "MARK_O", "CORNER", "CENTRE", "EDGE")


def clause(text: str, sentence: int, lexicon: tuple[tuple[str, str], ...], previous_rank: int | None,
           concepts: Concepts | None = None) -> Clause | None:
    toks = tokens(text, lexicon, concepts)
    cut = next((i for i, tok in enumerate(toks) if tok.concept == "REASON"), None)
    if cut == 0:
        return None  # a reason or an example on its own
    toks = _without_participle(toks[:cut])
    conceded = next((i for i, tok in enumerate(toks) if tok.concept == "CONCESSION"), None)
    if conceded == 0 and any(t.text == "," for t in toks):
        toks = _until_comma(toks)[1]   # "Even though X, do Y": X sets no condition on Y
    elif conceded:
        toks = toks[:conceded]         # "do it, even if X"
    leading: list[Token] = []
    while toks and (toks[0].text == "," or toks[0].concept.startswith("ORDER:") or
                    toks[0].concept == "WHENEVER" and len(toks) > 1 and toks[1].text == ","):
        leading.append(toks[0])  # "Otherwise, if ...": the order word does not hide the condition
        toks = toks[1:]
    condition, main, unless = _split_condition(toks)
    if condition and main and main[0].text == "then":  # "if A, then B": "then" joins, it does not rank
        main = main[1:]
    main = [*leading, *main]
    main, rank_main = _rank(main, previous_rank)
    condition, rank_condition = _rank(condition, previous_rank)
    rank = rank_main if rank_main is not None else rank_condition
    aside: list[Token] = []
    if main and main[0].concept == "CONTRAST":       # "instead of B, do A"
        aside, main = _until_comma(main[1:])
    else:
        main, aside = _split_off(main, "CONTRAST")   # "do A instead of B"
    main = [t for t in main if t.text != ","]
    aside = [t for t in aside if t.text != ","]
    condition = [t for t in condition if t.text != ","]
    relative = next((t.concept.lower() for i, t in enumerate(main) if i > 0 and t.concept in ("BEFORE", "AFTER")), "")
    negated = any(t.concept in ("NEG", "NEG_AFTER") for t in main)
    return Clause(text=text, sentence=sentence, main=main, condition=condition, unless=unless, negated=negated,
                  aside=aside, rank=rank, relative=relative, words=[*leading, *toks])


def _parts(sentence: str) -> list[tuple[str, str]]:
    """(separator, clause) of a sentence; a part that is only a leading condition ("If you can, then ...")
    joins the next."""
    pieces = _CLAUSE_SPLIT.split(sentence.rstrip(".!?"))
    out: list[tuple[str, str]] = []
    separator = ""
    for i, piece in enumerate(pieces):
        if i % 2:
            separator = piece.strip() or ","
            continue
        part = re.sub(r"^(?:but|so|yet|and then|and so|or else|whereas|while|and|after which|whereupon|at which point)\s+", "", piece.strip(),
                      flags=re.IGNORECASE)
        if not part:
            continue
        if out and re.match(r"^(?:if|when|whenever|once|unless|where)\b", out[-1][1], re.IGNORECASE) and \
                "," not in out[-1][1]:
            out[-1] = (out[-1][0], f"{out[-1][1]}, {part}")
        else:
            out.append((separator, part))
    return out


_NUMBER_WORDS = {w: i for i, w in enumerate("one two three four five six seven eight nine ten".split(), 1)}


def _label_rank(label: Clause) -> int | None:
    """The rank a list label gives the clause after its ":": a number ("Two", "3") or order words only."""
    words = [t.text for t in label.words if t.text != ","]
    if len(words) == 1 and (words[0] in _NUMBER_WORDS or words[0].isdigit()):
        return _NUMBER_WORDS.get(words[0]) or int(words[0])
    return label.rank if not label.main else None


def clauses(text: str, lexicon: Sequence[tuple[str, str]], concepts: Concepts | None = None) -> list[Clause]:
    """Every clause of every sentence of `text`, numbered by sentence and paragraph; "then" and "next" rank
    after the rank before them in the same paragraph."""
    lex = tuple(lexicon) + ENGLISH
    out: list[Clause] = []
    n = 0
    for p, paragraph in enumerate(paragraphs(text)):
        previous: int | None = None
        so_far: list[Clause] = []
        for sentence in paragraph:
            before: Clause | None = None
            for separator, part in _parts(sentence):
                c = clause(part, n, lex, previous, concepts)
                if c is not None and separator == ":" and c.rank is None and before is not None:
                    c.rank = _label_rank(before)  # "Two: block ...", "Last of all: an edge"
                if c is not None:
                    c.paragraph, c.joined, c.previous, c.earlier = p, separator, before, list(so_far)
                    out.append(c)
                    so_far.append(c)
                    before = c
                    previous = c.rank if c.rank is not None else previous
            n += 1
    return out


@dataclass
class Reading:
    """What the reader made of a text: statements per kind, and which sentences gave any."""

    statements: list[Statement]
    sentences: list[str]
    read: set[int]

    def of(self, kind: str) -> list[Statement]:
        return [s for s in self.statements if s.kind == kind]

    @property
    def unread(self) -> list[str]:
        return [s for i, s in enumerate(self.sentences) if i not in self.read]


def read(text: str, grammar: Grammar) -> Reading:
    found: list[Statement] = []
    read_ids: set[int] = set()
    for c in clauses(text, grammar.lexicon, grammar_concepts(grammar)):
        got = grammar.read(c)
        for statement in got:
            statement.paragraph = c.paragraph
        if got:
            read_ids.add(c.sentence)
            read_ids.update(n for st in got for n in st.drawn_from)  # a sentence a statement refers back to is read
            found += got
    return Reading(found, sentences(text), read_ids)


_PARAMS = {"policy": "board, player", "dynamics": "board, player, action", "reward": "board, player, action, next_board"}
_SLUG = re.compile(r"[^a-z0-9]+")


def _function(statement: Statement, params: str, taken: set[str]) -> str:
    words = _SLUG.sub(" ", normalise(statement.name or statement.title)).split()
    base = "_".join(w for w in words if w not in ("the", "a", "an", "of", "to"))[:48].strip("_") or statement.kind
    if base[0].isdigit() or keyword.iskeyword(base):
        base = f"rule_{base}"
    name, n = base, 2
    while name in taken:
        name, n = f"{base}_{n}", n + 1
    taken.add(name)
    rank = [] if statement.rank is None or statement.lines[0].startswith("PRIORITY") else [f"PRIORITY = {statement.rank}"]
    body = "\n".join("    " + line for line in [*rank, *statement.lines])
    return f"def {name}({params}):\n{body}"


def pieces(reading: Reading, kind: str, params: str | None = None) -> list[tuple[str, str]]:
    """(title, code) per paragraph: one function per statement of `kind`, in the text's order."""
    by_paragraph: dict[int, list[Statement]] = {}
    for statement in reading.of(kind):
        by_paragraph.setdefault(statement.paragraph, []).append(statement)
    out = []
    for group in by_paragraph.values():
        seen: set[str] = set()
        unique = []
        for st in group:
            key = "\n".join(st.lines) + f"#{st.rank}"
            if key not in seen:
                seen.add(key)
                unique.append(st)
        taken: set[str] = set()
        code = "\n\n".join(_function(st, params or _PARAMS[kind], taken) for st in unique)
        title = unique[0].title.strip()
        out.append((title[:1].upper() + title[1:80], code))
    return out
