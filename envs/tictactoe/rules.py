"""The vocabulary of Tic-Tac-Toe knowledge the simulated LLM understands: for each rule its kind, how a
tutorial sentence teaching it reads (phrase patterns), its pseudocode, its scope, and what it does.

Pseudocode names each rule with a line `# rule: <name>`, so a rule can be followed from the book
paragraph that taught it, through aggregation and instantiation, to the move the simulated policy plays.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from envs.tictactoe import game


@dataclass(frozen=True)
class Rule:
    name: str
    kind: str
    title: str
    body: tuple[str, ...]                    # pseudocode lines, indented one level inside a function
    scope: str                               # where it applies
    fields: tuple[str, ...]
    require: tuple[str, ...]                 # every pattern must match one sentence
    exclude: tuple[str, ...] = field(default=())


_MOVE = r"\b(take|taking|claim|occupy|play|put|place|grab|start|open|choose|prefer|go|fall back)\w*"

RULES: tuple[Rule, ...] = (
    # ---------------------------------------------------------------- policy, in the book's priority order
    Rule("take_win", "policy", "complete your own line to win",
         ("for line in LINES:", "    if count(line, player) == 2 and count(line, EMPTY) == 1:",
          "        return empty_cell(line)  # the winning move"),
         "the player to move has two marks in a line whose third cell is empty",
         ("board: a line with two of the mover's marks and one empty cell", "player_turn: 1 or 2"),
         (r"(complet|finish)\w* (your|the|a|his|her|their) (own )?(line|row|three)|take the win|winning (move|cell|square)"
          r"|(you|your|mover) (already )?(have|has|hold|own)s? two in a (row|line)",)),
    Rule("block_win", "policy", "block the opponent's two in a row",
         ("for line in LINES:", "    if count(line, opponent(player)) == 2 and count(line, EMPTY) == 1:",
          "        return empty_cell(line)  # block the threat"),
         "the opponent has two marks in a line whose third cell is empty",
         ("board: a line with two of the opponent's marks and one empty cell", "player_turn: 1 or 2"),
         (r"\b(block|stop|deny)\w*", r"two in a (row|line)|(opponent|their|rival)\W*s? (line|row|threat|win)|about to win"
          r"|win (on )?(the |their )?next"),
         (r"\bforks?\b",)),
    Rule("make_fork", "policy", "create a fork: two threats at once",
         ("for cell in empty_cells(board):", "    if len(winning_cells(place(board, cell, player), player)) >= 2:",
          "        return cell  # a fork: two lines to complete, only one can be blocked"),
         "the mover can place a mark that makes two lines with two marks and an empty third cell",
         ("board: two of the mover's lines each missing one mark, crossing at an empty cell", "player_turn: 1 or 2"),
         (r"(creat|mak|set up|build|aim|look|threaten|engineer)\w*[^.]{0,50}\bforks?\b|two (threats|winning lines) at once",),
         (r"(block|stop|prevent|defend|deny|refute|break|foil)\w*[^.]{0,60}\bforks?\b",)),
    Rule("block_fork", "policy", "stop the opponent's fork",
         ("forks = fork_cells(board, opponent(player))", "if forks:",
          "    for cell in empty_cells(board):",
          "        if not fork_cells(place(board, cell, player), opponent(player)):",
          "            return cell  # leaves the opponent no fork",
          "    return forcing_move(board, player)  # make two in a row so the reply is forced elsewhere"),
         "the opponent could place a mark that creates two threats at once",
         ("board: two of the opponent's lines each missing one mark, crossing at an empty cell",
          "player_turn: 1 or 2"),
         (r"(block|stop|prevent|defend|deny|refute|break|foil)\w*[^.]{0,60}\bforks?\b",)),
    Rule("take_centre", "policy", "take the centre",
         ("if board[4] == EMPTY:", "    return 4  # the centre lies on four lines"),
         "the centre cell (4) is empty, most often on the first moves",
         ("board: cell 4 empty, others any", "player_turn: 1 or 2"),
         (r"\bcent(re|er)\b", _MOVE), (r"\breward",)),
    Rule("opposite_corner", "policy", "answer a corner with the opposite corner",
         ("for corner, opposite in ((0, 8), (2, 6), (6, 2), (8, 0)):",
          "    if board[corner] == opponent(player) and board[opposite] == EMPTY:",
          "        return opposite"),
         "the opponent holds a corner whose opposite corner is empty",
         ("board: a corner (0, 2, 6 or 8) of the opponent with its opposite corner empty", "player_turn: 1 or 2"),
         (r"opposite corner",)),
    Rule("take_corner", "policy", "take an empty corner",
         ("for cell in (0, 2, 6, 8):", "    if board[cell] == EMPTY:", "        return cell"),
         "a corner cell (0, 2, 6 or 8) is empty",
         ("board: at least one of cells 0, 2, 6, 8 empty", "player_turn: 1 or 2"),
         (r"(?<!opposite )\bcorners?\b", _MOVE), (r"\breward",)),
    Rule("take_edge", "policy", "play an edge when nothing better is left",
         ("for cell in (1, 3, 5, 7):", "    if board[cell] == EMPTY:", "        return cell"),
         "only edge cells (1, 3, 5, 7) are left, or nothing more urgent applies",
         ("board: at least one of cells 1, 3, 5, 7 empty", "player_turn: 1 or 2"),
         (r"\b(edges?|middle of a side|side cells?)\b", _MOVE + r"|last resort|left"), (r"\breward",)),
    # ---------------------------------------------------------------- dynamics
    Rule("place_mark", "dynamics", "a move puts the mover's mark in an empty cell",
         ("board[action] = player  # only an empty cell can be chosen; occupied cells never change",),
         "every move", ("board: any", "player_turn: 1 or 2"),
         (r"(place|put|write|draw|mark)\w*[^.]{0,40}\b(mark|symbol|x|o)\b[^.]{0,40}\b(empty|vacant|free)\b"
          r"|(occupied|taken|filled) (cell|square)s? (cannot|can't|may not|can never)",)),
    Rule("alternate_turns", "dynamics", "players alternate, X first",
         ("next_player = opponent(player)  # X (1) moves first, then O (2), in turn",),
         "every move", ("player_turn: alternates 1, 2, 1 ...",),
         (r"(take|taking) turns|alternat\w+|turn passes|moves? first|goes first",)),
    Rule("line_wins", "dynamics", "three in a line wins and ends the game",
         ("if any(all(board[i] == player for i in line) for line in LINES):",
          "    return board, True  # the game ends with a win for player"),
         "a move that completes a row, column or diagonal", ("board: a line about to be completed",),
         (r"three[^.]{0,40}\bin a (row|line)|(row|column|diagonal)s?[^.]{0,30}(row|column|diagonal)", r"\b(win|wins|won|winner)\b|\bends?\b"),
         (r"\b(you|your)\b[^.]{0,20}\bshould\b",)),
    Rule("full_board_draw", "dynamics", "a full board without a line is a draw",
         ("if EMPTY not in board:", "    return board, True  # all nine cells filled, no line: a draw"),
         "the last empty cell is filled", ("board: one empty cell left",),
         (r"\bdraw", r"\b(full|filled|nine|every cell|all cells|no empty)\b"), (r"\bforced\b",)),
    Rule("opponent_takes_win", "dynamics", "the opponent completes its own line when it can",
         ("wins = winning_cells(board, opponent(player))", "if wins:",
          "    board[wins[0]] = opponent(player)  # the reply takes the win"),
         "after the move the opponent has two in a line with the third cell empty",
         ("board: an opponent line with two marks and one empty cell",),
         (r"(careful|sound|competent|good|alert|strong) opponent", r"(complet|take|finish|win)\w*"),
         (r"\bblocks?\b",)),
    Rule("opponent_blocks", "dynamics", "the opponent blocks your two in a row",
         ("threats = winning_cells(board, player)", "if threats:",
          "    board[threats[0]] = opponent(player)  # the reply blocks"),
         "after the move the mover has two in a line with the third cell empty",
         ("board: a line of the mover with two marks and one empty cell",),
         (r"(careful|sound|competent|good|alert|strong) opponent", r"\bblock\w*")),
    # ---------------------------------------------------------------- reward (the paper's dense scheme)
    Rule("reward_win", "reward", "+2 for a winning move",
         ("if wins(next_board, player):", "    return 2  # winning move"),
         "the move completes a line of the mover", ("board: a mover's line with one empty cell",),
         (r"(\+2|plus two|two points)[^.]*\bwin|\bwin\w*[^.]*(\+2|plus two|two points)",)),
    Rule("reward_block", "reward", "+1 for blocking the opponent's winning move",
         ("if action in winning_cells(board, opponent(player)):", "    return 1  # blocked a threat"),
         "the opponent threatened to complete a line", ("board: an opponent line with one empty cell",),
         (r"(\+1|plus one|one point)[^.]*\bblock|\bblock\w*[^.]*(\+1|plus one|one point)",)),
    Rule("reward_neutral", "reward", "0 for a neutral move",
         ("return 0  # neither wins, blocks, misses a block nor loses",), "any quiet position",
         ("board: no line with two marks of one player and an empty third cell",),
         (r"(neutral|quiet|ordinary)[^.]*\b(0|zero|nothing)\b|\b(0|zero|nothing)\b[^.]*(neutral|quiet|ordinary)",)),
    Rule("reward_missed_block", "reward", "-1 for missing a block",
         ("if winning_cells(board, opponent(player)) and not blocks(action):", "    return -1  # missed block"),
         "the opponent threatened to complete a line and the move went elsewhere",
         ("board: an opponent line with one empty cell",),
         (r"(-1|−1|minus one)[^.]*(miss|fail|neglect|ignor)|(miss|fail|neglect|ignor)\w*[^.]*(-1|−1|minus one)",)),
    Rule("reward_losing_move", "reward", "-2 for a move that leads to a loss",
         ("if opponent_can_force_win(next_board) and not lost_before(board):", "    return -2  # throws the game"),
         "a move after which the opponent can force a win", ("board: any non-final board",),
         (r"(-2|−2|minus two)[^.]*(los|lead)|(los\w*|leads? to)[^.]*(-2|−2|minus two)",)),
)

BY_NAME = {r.name: r for r in RULES}
ORDER = {r.name: i for i, r in enumerate(RULES)}
# Sentences about scores teach reward, and sentences about how the opponent replies teach dynamics.
_KIND_EXCLUDE = {"policy": (r"[+−-]\d\b|\bscores?\b|\bearns?\b|(careful|sound|competent|alert|strong) opponent",),
                 "dynamics": (r"[+−-]\d\b|\bscores?\b|\bearns?\b",), "reward": ()}
_SENTENCE = re.compile(r"(?<=[.!?;])\s+")
_RULE_LINE = re.compile(r"#\s*rule:\s*([a-z_]+)")
_CALL = re.compile(r"\b(" + "|".join(BY_NAME) + r")\s*\(")


def kind_rules(kind: str) -> list[Rule]:
    return [r for r in RULES if r.kind == kind]


def taught(text: str, kind: str) -> list[str]:
    """The rules of `kind` some sentence of `text` teaches, in the order the text first teaches them."""
    found: dict[str, int] = {}
    for pos, sentence in enumerate(_SENTENCE.split(text)):
        s = sentence.lower()
        if any(re.search(p, s) for p in _KIND_EXCLUDE[kind]):
            continue
        for rule in kind_rules(kind):
            if rule.name in found:
                continue
            if all(re.search(p, s) for p in rule.require) and not any(re.search(p, s) for p in rule.exclude):
                found[rule.name] = pos
    return sorted(found, key=lambda n: (found[n], ORDER[n]))


def mentioned(code: str, kind: str | None = None) -> list[str]:
    """Rule names a piece of pseudocode carries (`# rule: name` lines or calls), in order of appearance."""
    hits: list[tuple[int, str]] = [(m.start(), m.group(1)) for m in _RULE_LINE.finditer(code)]
    hits += [(m.start(), m.group(1)) for m in _CALL.finditer(code)]
    names: list[str] = []
    for _, name in sorted(hits):
        if name in BY_NAME and name not in names and (kind is None or BY_NAME[name].kind == kind):
            names.append(name)
    return names


def by_priority(names: list[str]) -> list[str]:
    return sorted(dict.fromkeys(names), key=ORDER.__getitem__)


def rule_function(name: str) -> str:
    rule = BY_NAME[name]
    head = {"policy": "(board, player)", "dynamics": "(board, player, action)",
            "reward": "(board, player, action, next_board)"}[rule.kind]
    return "\n".join([f"def {name}{head}:", f"    # rule: {name}", *("    " + line for line in rule.body),
                      "    return None"])


def compose(kind: str, names: list[str], comment: str = "") -> str:
    """One main function named after the kind that applies the rules in the given order."""
    head = {"policy": "def policy(board, player):", "dynamics": "def dynamics(board, player, action):",
            "reward": "def reward(board, player, action, next_board):"}[kind]
    lines = [head] + ([f"    # {comment}"] if comment else [])
    for name in names:
        lines += [f"    # rule: {name} - {BY_NAME[name].title}", *("    " + line for line in BY_NAME[name].body)]
    fallback = {"policy": "    return random_choice(empty_cells(board))  # no rule applies",
                "dynamics": "    return board, False",
                "reward": "    return 0"}[kind]
    return "\n".join([*lines, fallback])


# -------------------------------------------------------------------- what the policy rules do

def candidates(name: str, board: game.Board, me: int) -> list[int]:
    """The moves policy rule `name` proposes for `me` on `board` (empty when it does not apply)."""
    opp = game.other(me)
    empty = game.empty_cells(board)
    if name == "take_win":
        return game.winning_cells(board, me)
    if name == "block_win":
        return game.winning_cells(board, opp)
    if name == "make_fork":
        return game.fork_cells(board, me)
    if name == "block_fork":
        if not game.fork_cells(board, opp):
            return []
        safe = [c for c in empty if not game.fork_cells(game.place(board, c, me), opp)]
        if safe:
            return safe
        forks = set(game.fork_cells(board, opp))
        return [c for c in empty if (t := game.winning_cells(game.place(board, c, me), me))
                and not forks.intersection(t)]
    if name == "take_centre":
        return [game.CENTRE] if board[game.CENTRE] == game.EMPTY else []
    if name == "opposite_corner":
        return sorted({game.OPPOSITE[c] for c in game.CORNERS
                       if board[c] == opp and board[game.OPPOSITE[c]] == game.EMPTY})
    if name == "take_corner":
        return [c for c in game.CORNERS if board[c] == game.EMPTY]
    if name == "take_edge":
        return [c for c in game.EDGES if board[c] == game.EMPTY]
    raise KeyError(f"{name!r} is not a policy rule")


def first_applicable(names: list[str], board: game.Board, me: int) -> tuple[str | None, list[int]]:
    for name in names:
        if BY_NAME[name].kind == "policy":
            moves = candidates(name, board, me)
            if moves:
                return name, moves
    return None, game.empty_cells(board)
