"""The simulated reader on sentences of the blind paraphrases (envs/<game>/ablation/blind/, written by people who
never saw the reader): for each sentence, what it means, written as the statement it must yield.

Each case quotes its sentence, with the sentence before it where the sentence refers back ("It scores +2."),
from the paraphrase it names; the test checks the quote is in that file, so a case cannot drift from its book.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from envs.football.reading import FootballGrammar
from envs.tictactoe.reading import TicTacToeGrammar
from uri_core.sim import reader
from uri_core.sim.report import instructions_read, load_labels
from uri_core.sim.rules import LAST
from uri_core.sim.wordnet import Concepts, base_forms, seed_words

ROOT = Path(__file__).resolve().parent.parent
GRAMMARS = {"tictactoe": TicTacToeGrammar(), "football": FootballGrammar()}

MY_WIN = "winning_cells(board, player)"
THEIR_WIN = "winning_cells(board, opponent(player))"
THEIR_FORK = "len(winning_cells(place(board, c, opponent(player)), opponent(player))) >= 2"
OPPOSITE = "opposite(c) for c in CORNERS if board[c] == opponent(player)"
THEY_HOLD_A_CORNER = "any(board[c] == opponent(player) for c in CORNERS)"

# (paraphrase, sentence before or "", the sentence, kind, rank or None for any, what its code must contain)
CASES = [
    ("tictactoe-plain", "", "One: finish your own line and win.", "policy", 1, [MY_WIN]),
    ("tictactoe-plain", "", "Two: block your opponent's two in a row.", "policy", 2, [THEIR_WIN]),
    ("tictactoe-plain", "Seven: take an empty corner.", "Last of all: an edge.", "policy", LAST,
     ["[c for c in EDGES if board[c] == EMPTY]"]),
    ("tictactoe-plain", "A move that finishes your line of three wins.", "It scores +2.", "reward", None,
     [f"action in {MY_WIN}", "return 2"]),
    ("tictactoe-plain", "Do they have two in a line with the third box empty?", "Put your mark there straight away.",
     "policy", None, [THEIR_WIN]),
    ("tictactoe-plain", "", "If no tip above fits, take any empty corner.", "policy", LAST,
     ["[c for c in CORNERS if board[c] == EMPTY]"]),
    ("tictactoe-plain", "Your opponent may be able to fork on their next go.", "If so, stop it.", "policy", None,
     [THEIR_FORK]),
    ("tictactoe-plain", "", "If you can finish a line, do it, even if your opponent also has a threat.", "policy", None,
     [f"cells = {MY_WIN}"]),
    ("tictactoe-coach", "", "Sixth, if they've gone in a corner, take the one across from it.", "policy", 6,
     [THEY_HOLD_A_CORNER, OPPOSITE]),
    ("tictactoe-coach", "", "Whenever your rival has two lined up with an open square to finish them, you'll want to "
     "block that square straight away, because otherwise they'll win on their next turn.", "policy", None,
     [f"if {THEIR_WIN}:", f"cells = {THEIR_WIN}"]),
    ("tictactoe-coach", "", "If none of that applies, just take any empty corner.", "policy", LAST,
     ["[c for c in CORNERS if board[c] == EMPTY]"]),
    ("tictactoe-coach", "", "Even though no line was under attack when you moved, that move still loses, and it gets "
     "marked minus two.", "reward", None, ["has_line(next_board, opponent(player))", "return -2"]),
    ("tictactoe-coach", "Either grab the square where their lines meet, or line up two of your own so your rival has "
     "to spend their turn blocking you instead of forking.", "", "policy", None, [THEIR_FORK]),
    ("tictactoe-manual", "", "The first priority is to win.", "policy", 1, [MY_WIN]),
    ("tictactoe-manual", "", "The second priority is to block.", "policy", 2, [THEIR_WIN]),
    ("tictactoe-manual", "", "The fourth priority is to prevent the opponent's fork, which depends upon anticipation.",
     "policy", 4, [THEIR_FORK]),
    ("tictactoe-manual", "", "The sixth priority is to meet a corner with the corner facing it.", "policy", 6,
     [THEY_HOLD_A_CORNER, OPPOSITE]),
    ("tictactoe-manual", "", "The final priority is to play an edge.", "policy", LAST,
     ["[c for c in EDGES if board[c] == EMPTY]"]),
    ("football-coach", "", "Letting in a goal is the worst result there is for a defender.", "reward", None,
     ["if conceded(obs, nxt):", "return -2"]),
    ("football-coach", "", "Don't dive in.", "policy", None, ["avoid(action_sliding)"]),
    ("football-coach", "", "Once a goal goes in, we restart from the centre circle, and it's the team that let it in "
     "who kicks off.", "dynamics", None, ["kickoff_by('conceding')"]),
    ("football-manual", "", "The player shall cease sprinting before passing: precision diminishes at full speed, and "
     "in the simulator a pass executed while sprinting is more prone to error.", "policy", None,
     ["avoid(action_sprint)"]),
    ("football-manual", "", "Any opponent positioned on the line joining passer and recipient, or standing within one "
     "zone of the recipient, may intercept it.", "dynamics", None, ["is_pass(action)", "return intercepted("]),
    ("football-manual", "", "A winger who receives possession in a wide position close to the opposing box shall either "
     "move infield towards goal or cross into the penalty area for the forwards to attack.", "policy", None,
     ["on_wing(my_zone(obs))", "return action_high_pass"]),
    ("football-plain", "", "Stop sprinting first, then pass.", "policy", None,
     ["if sprinting(obs):", "return action_release_sprint"]),
    ("football-plain", "", "Don't pass into a crowd of opponents.", "policy", None, ["avoid(action_short_pass)"]),
    ("football-plain", "", "Scoring is the best thing you can do.", "reward", None, ["if scored(obs, nxt):", "return 2"]),
]


def _book(paraphrase: str) -> Path:
    game = paraphrase.split("-")[0]
    return ROOT / "envs" / game / "ablation" / "blind" / f"{paraphrase}.md"


def _flat(text: str) -> str:
    return " ".join(text.split())


@pytest.mark.parametrize(("paraphrase", "before", "sentence", "kind", "rank", "code"), CASES,
                         ids=[f"{c[0]}:{(c[2] or c[1])[:40]}" for c in CASES])
def test_a_blind_paraphrase_sentence_yields_what_it_means(paraphrase, before, sentence, kind, rank, code):
    book = _flat(_book(paraphrase).read_text(encoding="utf-8"))
    for quoted in (before, sentence):
        assert _flat(quoted) in book, f"not a sentence of {paraphrase}: {quoted!r}"
    text = f"{before} {sentence}".strip()
    grammar = GRAMMARS[paraphrase.split("-")[0]]
    reading = reader.read(text, grammar)
    last = len(reading.sentences) - 1 if sentence else 0
    mine = [s for s in reading.statements if s.sentence == last and s.kind == kind]
    assert mine, f"{sentence or before!r} gave no {kind} statement: {reading.statements}"
    matching = [s for s in mine if all(c in "\n".join(s.lines) for c in code)]
    assert matching, f"no {kind} statement of {sentence or before!r} holds {code}: {[s.lines for s in mine]}"
    if rank is not None:
        assert any(s.rank == rank for s in matching), [s.rank for s in matching]


def test_a_contrary_sentence_reads_as_its_contrary():
    """The same words with the order reversed: the reader follows the words, not a list of right answers."""
    grammar = GRAMMARS["tictactoe"]
    good = reader.read("The first priority is to block.", grammar).of("policy")
    bad = reader.read("The first priority is never to block.", grammar).of("policy")
    assert f"cells = {THEIR_WIN}" in good[0].lines and bad and f"avoid({THEIR_WIN})" in bad[0].lines


# ---------------------------------------------------------------- WordNet

def test_wordnet_gives_the_base_forms_of_inflected_words():
    assert "take" in base_forms("took") and "go" in base_forms("gone") and "box" in base_forms("boxes")
    assert base_forms("+2") == frozenset({"+2"})


def test_a_sense_seed_brings_its_synonyms_and_a_bad_sense_is_named():
    assert {"stop", "halt", "block"} <= set(seed_words("stop.v.03"))
    assert seed_words("cut off") == ["cut off"]
    with pytest.raises(ValueError, match="block.v.99"):
        seed_words("block.v.99")
    with pytest.raises(TypeError, match="TAKE"):
        Concepts({"TAKE": "take"})


def test_concepts_match_the_longest_phrase_in_any_inflection():
    concepts = Concepts({"TAKE": ("take", "go in"), "BLOCK": ("stop.v.03",)})
    words = "they went in and halted it then took".split()
    assert list(concepts.match(words)) == [(1, 3, "TAKE"), (4, 5, "BLOCK"), (7, 8, "TAKE")]


def test_a_word_only_wordnet_relates_to_a_seed_reads_as_its_concept():
    """"kibosh" is in no hand list of the game: WordNet's synonym set of the seed brings it."""
    grammar = GRAMMARS["tictactoe"]
    assert "kibosh" not in Path(ROOT / "envs/tictactoe/reading.py").read_text()
    assert any(THEIR_WIN in "\n".join(s.lines)
               for s in reader.read("Always kibosh your opponent's two in a row.", grammar).of("policy"))


# ---------------------------------------------------------------- the measure

def test_labels_count_a_read_sentence_that_the_reader_split_differently():
    sentences = ["Two.", "Block your opponent's two in a row.", "The board has nine cells."]
    labels = ["Two: block your opponent's two in a row.", "The board has nine cells.", "A sentence nobody wrote."]
    assert instructions_read(labels, sentences, {1}) == (1, labels[1:])
    assert instructions_read(["Shoot from the spot."], ["Shoot"], {0}) == (0, ["Shoot from the spot."])


@pytest.mark.parametrize("game", ["tictactoe", "football"])
def test_every_label_quotes_its_paraphrase(game):
    folder = ROOT / "envs" / game / "ablation" / "blind"
    files = sorted((folder / "labels").glob("*.labels.txt"))
    assert [f.name.removesuffix(".labels.txt") for f in files] == sorted(
        p.stem for p in folder.glob("*.md") if p.name != "HOW.md")  # every paraphrase has its labels
    for labels in files:
        book = _flat((folder / labels.name.replace(".labels.txt", ".md")).read_text(encoding="utf-8"))
        missing = [ln for ln in load_labels(labels) if _flat(ln) not in book]
        assert not missing, f"{labels.name}: {missing[:3]}"
