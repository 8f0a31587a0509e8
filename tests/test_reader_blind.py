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
    # a leading "where" is a condition of the player's rule, not an opponent's reply
    ("tictactoe-manual", "", "Where the opponent already holds the centre, the player shall instead take a corner, which "
     "belongs to three lines and allows the occupant of the centre the fewest opportunities to fork.", "policy", None,
     ["if any(board[c] == opponent(player) for c in [CENTRE]):", "[c for c in CORNERS if board[c] == EMPTY]"]),
    ("tictactoe-manual", "", "Where X occupies the centre and O has taken a corner, X may take the corner diagonally "
     "opposite O's, after which the outcome ordinarily turns on which participant first discovers the available forks.",
     "policy", None, ["player == X", "any(board[c] == O for c in CORNERS)", OPPOSITE]),
    ("tictactoe-manual", "", "Where the opponent would be able to fork on the following move, the player shall either "
     "occupy the intersecting cell or construct a two-in-a-row of his or her own, compelling the opponent to block rather "
     "than fork.", "policy", None, [f"if [c for c in empty_cells(board) if {THEIR_FORK}]:",
                                    "winning_cells(place(board, c, player), player)"]),
    # "if so ... that cell": the cell of the threat the clause before checks for, the opponent's
    ("tictactoe-manual", "", "Where no immediate win exists, the player shall examine whether the opponent holds two "
     "cells of a line whose third cell is vacant, and if so shall occupy that cell without delay, failing which the "
     "opponent wins on the next move.", "policy", None, [f"cells = {THEIR_WIN}"]),
    # failing to block is an error: block
    ("tictactoe-manual", "", "Failure to block is the error most frequently committed by novices.", "policy", None,
     [f"cells = {THEIR_WIN}"]),
    # "where none of the foregoing applies" keeps the stated rank
    ("tictactoe-manual", "", "The seventh priority is to take any vacant corner where none of the foregoing applies, "
     "the corners ranking next in value after the centre.", "policy", 7, ["[c for c in CORNERS if board[c] == EMPTY]"]),
    # scores: "valued at", "incurs", "such a move" referring back, "elsewhere" ignoring the threat
    ("tictactoe-manual", "A move may prove losing although no line is yet under threat, for instance where it leaves "
     "the opponent a cell at which two of the opponent's lines intersect.", "Such a move is valued at -2 all the same.",
     "reward", None, ["has_line(next_board, opponent(player))", "return -2"]),
    ("tictactoe-manual", "", "A neutral move, which neither wins, nor blocks, nor concedes any advantage, is valued at 0.",
     "reward", LAST, ["return 0"]),
    ("tictactoe-manual", "", "Where the opponent holds two cells of a line and the third is vacant, a novice who plays "
     "elsewhere incurs -1 and will in most cases lose on the next move.", "reward", None,
     [f"if {THEIR_WIN} and action not in {THEIR_WIN}:", "return -1"]),
    ("tictactoe-plain", "The other player has two marks in a line, and the last box is free. The new player puts a mark "
     "somewhere else.", "That miss scores -1.", "reward", None, [f"if {THEIR_WIN} and action not in {THEIR_WIN}:",
                                                                "return -1"]),
    ("tictactoe-coach", "The mistake I see most from new players? The missed block.", "That's minus one, and most of "
     "the time you lose on the very next move.", "reward", None, [f"action not in {THEIR_WIN}", "return -1"]),
    ("tictactoe-coach", "", "If your rival is threatening to complete a line and you don't stop it, that's minus one, "
     "because you've just handed them the game.", "reward", None, [f"if {THEIR_WIN} and action not in {THEIR_WIN}:",
                                                                  "return -1"]),
    ("tictactoe-coach", "The mistake I see most from new players? The missed block. Your rival's got two lined up, the "
     "last square is sitting there open, and you go and play somewhere else.", "That's minus one, and most of the time "
     "you lose on the very next move.", "reward", None, [f"if {THEIR_WIN} and action not in {THEIR_WIN}:", "return -1"]),
    ("tictactoe-coach", "", "If you make a habit of picking up that plus one by blocking, you'll never lose to a simple "
     "threat.", "reward", None, [f"if action in {THEIR_WIN}:", "return 1"]),
    ("tictactoe-plain", "", "A plain move that does not win, does not block and gives nothing away scores 0.", "reward",
     LAST, ["return 0"]),
    # rules of play: occupied cells, what a move is, turns, how the game ends
    ("tictactoe-manual", "", "An occupied cell may not be selected on any later turn, and a mark, once placed, remains "
     "in its cell until the game concludes.", "policy", None, ["avoid([c for c in range(9) if board[c] != EMPTY])"]),
    ("tictactoe-plain", "", "You may not pick a box that already has a mark in it.", "policy", None,
     ["avoid([c for c in range(9) if board[c] != EMPTY])"]),
    ("tictactoe-manual", "", "An attempt to place a mark in an occupied cell does not constitute a move; in computer "
     "play it is treated as a forfeit.", "dynamics", None, ["if board[action] != EMPTY:", "game_over(opponent(player))"]),
    ("tictactoe-plain", "You cannot play in a box that is taken.", "If you try, it does not count as a move.", "dynamics",
     None, ["if board[action] != EMPTY:", "game_over(opponent(player))"]),
    ("tictactoe-plain", "", "On your turn you write your own mark in one empty box.", "dynamics", None,
     ["after = place(board, action, player)"]),
    ("tictactoe-plain", "", "Then it is the other player's go.", "dynamics", None, ["next_player = opponent(player)"]),
    ("tictactoe-coach", "", "That's the whole of a turn, really: one blank square picks up the mover's symbol, and then "
     "it's your rival's go.", "dynamics", None, ["next_player = opponent(player)"]),
    ("tictactoe-plain", "You win when three of your marks make a line. The line can go across, up and down, or from "
     "corner to corner.", "The game stops the moment someone does this.", "dynamics", None,
     ["if has_line(after, player):", "return game_over(player)"]),
    ("tictactoe-plain", "Sometimes all nine boxes get filled and nobody has a line.", "Then nobody wins.", "dynamics",
     None, ["not empty_cells(after)", "return game_over(None)"]),
    ("tictactoe-manual", "", "Victory belongs to the first participant to establish three of his or her own marks along "
     "a single line, and the placement completing that line terminates the game immediately.", "dynamics", None,
     ["if has_line(after, player):", "return game_over(player)"]),
    ("tictactoe-coach", "", "Every time, before you put pencil to paper, look for your own win.", "policy", None,
     [f"cells = {MY_WIN}"]),
    ("football-coach", "", "Come off the sprint before you pass.", "policy", None,
     ["sprinting(obs)", "return action_release_sprint"]),
    ("football-coach", "", "Stay on the goal side of your man, always.", "policy", None, ["not we_have_ball(obs)"]),
    ("football-plain", "", "If you are in front of goal, between the posts, just shoot.", "policy", None,
     ["in_front_of_goal(my_zone(obs))", "return action_shot"]),
    # a bare participle after the comma is the order itself
    ("football-manual", "", "When trailing late in the match, the side shall accept greater risk, committing more players "
     "forward, shooting from longer range and playing balls into the box at an earlier stage.", "policy", None,
     ["minute(obs) >= 75", "return action_shot"]),
]


# (paraphrase, sentence, kind, what no statement of that kind may contain): readings the reader used to give wrongly
WRONG = [
    ("tictactoe-coach", "If your rival is threatening to complete a line and you don't stop it, that's minus one, "
     "because you've just handed them the game.", "reward", f"action in {MY_WIN}"),
    ("tictactoe-coach", "If you make a habit of picking up that plus one by blocking, you'll never lose to a simple "
     "threat.", "reward", "has_line(next_board"),
    ("tictactoe-manual", "Failure to block is the error most frequently committed by novices.", "policy",
     f"avoid({THEIR_WIN})"),
    ("tictactoe-manual", "Where the opponent already holds the centre, the player shall instead take a corner, which "
     "belongs to three lines and allows the occupant of the centre the fewest opportunities to fork.", "dynamics", ""),
    ("tictactoe-manual", "The seventh priority is to take any vacant corner where none of the foregoing applies, the "
     "corners ranking next in value after the centre.", "policy", "[CENTRE]"),
    ("tictactoe-manual", "Where X occupies the centre and O has taken a corner, X may take the corner diagonally "
     "opposite O's, after which the outcome ordinarily turns on which participant first discovers the available forks.",
     "policy", "[c for c in CORNERS if board[c] == EMPTY]"),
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


@pytest.mark.parametrize(("paraphrase", "sentence", "kind", "never"), WRONG, ids=[f"{c[0]}:{c[1][:40]}" for c in WRONG])
def test_a_blind_paraphrase_sentence_does_not_yield_its_misreading(paraphrase, sentence, kind, never):
    assert _flat(sentence) in _flat(_book(paraphrase).read_text(encoding="utf-8"))
    reading = reader.read(sentence, GRAMMARS[paraphrase.split("-")[0]])
    assert reading.statements, f"{sentence!r} gave nothing"
    wrong = [s.lines for s in reading.of(kind) if never in "\n".join(s.lines)]
    assert not wrong, f"{sentence!r} gave {kind} statements holding {never!r}: {wrong}"


def test_an_ordinal_before_a_noun_describes_it_and_ranks_nothing():
    grammar = GRAMMARS["tictactoe"]
    lex = tuple(grammar.lexicon) + reader.ENGLISH
    concepts = reader.grammar_concepts(grammar)
    assert reader.clauses("If the third cell is empty, take it.", lex, concepts)[0].rank is None
    assert reader.clauses("The first player to get three in a row wins.", lex, concepts)[0].rank is None
    assert reader.clauses("Third, take the centre.", lex, concepts)[0].rank == 3
    assert reader.clauses("Your second priority is to block.", lex, concepts)[0].rank == 2
    assert reader.clauses("Take an edge last.", lex, concepts)[0].rank == LAST


def test_should_inverted_before_its_subject_is_a_condition():
    grammar = GRAMMARS["tictactoe"]
    statements = reader.read("Should the opponent hold the centre, take a corner.", grammar).of("policy")
    assert statements and "if any(board[c] == opponent(player) for c in [CENTRE]):" in statements[0].lines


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


def test_a_sentence_that_a_statement_refers_back_to_is_read():
    """"Do you have two in a line with the third box empty? Fill that box.": the question is the order's condition,
    so it is read; a sentence nothing refers back to is not."""
    text = ("Before each move, check for your own win. Do you have two in a line with the third box empty? "
            "Fill that box. You win.")
    assert _flat(text) in _flat(_book("tictactoe-plain").read_text(encoding="utf-8"))
    reading = reader.read(text, GRAMMARS["tictactoe"])
    fill = [s for s in reading.of("policy") if s.sentence == 2]
    assert fill and f"cells = {MY_WIN}" in fill[0].lines and fill[0].drawn_from == [1]
    assert 1 in reading.read and 3 not in reading.read
