"""The simulated LLM for Tic-Tac-Toe: a reader and an interpreter, and nothing more.

Every role answers from its prompt's sections only. Extraction reads the book text with the reader
(envs/tictactoe/reading.py); every other role runs the pseudocode it is handed over the perception
primitives (envs/tictactoe/primitives.py). Of the game it knows only those primitives and the mechanics
its sim_info states: a move puts the mover's mark in an empty cell, then the other player replies in an
empty cell, and nobody can move on a full board. Which reply the opponent makes, when the game ends and what
a move is worth come from the knowledge alone. Every random choice draws from the request's `rng`.
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass
from typing import Any

from envs.tictactoe import primitives as P
from envs.tictactoe.observation import state_from_text
from envs.tictactoe.reading import TicTacToeGrammar
from uri_core.settings import SimSettings
from uri_core.sim.pseudocode import Interpreter
from uri_core.sim.request import SimRequest
from uri_core.sim.responder import BaseResponder
from uri_core.sim.rules import (
    Effects,
    agreed,
    all_values,
    bind_composers,
    choose,
    choose_open,
    expand,
    first_value,
    knowledge_codes,
    rng_choice,
    runnable,
)

GRAMMAR = TicTacToeGrammar()

# code -> words, for the scope role (envs/tictactoe/primitives.py names the same things)
GLOSSARY: tuple[tuple[str, str], ...] = (
    (r"len\(winning_cells\(place\((\w+), c, opponent\(player\)\), opponent\(player\)\)\) >= 2",
     "the opponent could make two threats at once there (a fork)"),
    (r"len\(winning_cells\(place\((\w+), c, player\), player\)\) >= 2",
     "the mover could make two threats at once there (a fork)"),
    (r"winning_cells\((\w+), opponent\(player\)\)", "the cells completing the opponent's two in a line"),
    (r"winning_cells\((\w+), player\)", "the cells completing the mover's two in a line"),
    (r"len\(empty_cells\(\w+\)\) == 9", "the board is empty (first move)"),
    (r"\[c for c in \[CENTRE\] if \w+\[c\] == EMPTY\]", "the centre (cell 4) if empty"),
    (r"\[c for c in CORNERS if \w+\[c\] == EMPTY\]", "the empty corners (cells 0, 2, 6, 8)"),
    (r"\[c for c in EDGES if \w+\[c\] == EMPTY\]", "the empty edges (cells 1, 3, 5, 7)"),
    (r"any\(\w+\[c\] == opponent\(player\) for c in \[CENTRE\]\)", "the opponent holds the centre"),
    (r"any\(\w+\[c\] == opponent\(player\) for c in CORNERS\)", "the opponent holds a corner"),
    (r"opponent\(player\)", "the opponent"), (r"\bplayer == X\b", "X is to move"), (r"\bplayer == O\b", "O is to move"),
    (r"\bplayer\b", "the mover"), (r"empty_cells\((\w+)\)", "the empty cells"), (r"\bavoid\b", "never play"),
    (r"reply\(choice\((.*)\)\)", r"the opponent replies in one of \1"), (r"choice\((.*)\)", r"play one of \1"),
    (r"\breply\b", "the opponent replies in"), (r"game_over\(None\)", "a draw"),
    (r"game_over\(([^)]*)\)", r"the game ends, won by \1"), (r"has_line\((\w+), ([^)]*)\)", r"\2 has three in a line"),
    (r"place\(board, action, the mover\)", "the board after the move"),
)


@dataclass(frozen=True)
class Reply:
    """The opponent's imagined reply, as a dynamics rule returns it."""

    cell: int


@dataclass(frozen=True)
class GameOver:
    """The end of the game, as a dynamics rule returns it; winner None for a draw."""

    winner: int | None


def _state(request: SimRequest, tag: str = "observation") -> tuple[list[int], int]:
    """The board and the mark to move of the observation text in section <tag> (observation.state_from_text)."""
    try:
        raw = state_from_text(request.sections.get(tag, ""))
    except ValueError as err:
        raise ValueError(f"the {request.role} prompt has no valid <{tag}> section: {err}") from err
    return [int(v) for v in raw["board"]], int(raw["player_turn"])


def _action(request: SimRequest) -> int:
    found = re.search(r"-?\d+", request.sections.get("action", ""))
    if found is None:
        raise ValueError(f"the {request.role} prompt has no <action> section")
    return int(found.group())


def _illegal(board: list[int], rng: random.Random) -> int:
    taken = [i for i, v in enumerate(board) if v != P.EMPTY]
    return rng.choice(taken) if taken else 9


def _slip(board: list[int], action: int, answer: dict[str, Any], rng: random.Random) -> dict[str, Any]:
    """A model's slip in imagining the next state: the mark in another cell, no reply, or the wrong turn."""
    state = answer["next_state"]
    final, turn = list(state["board"]), state["player_turn"]
    # once the game is over neither the reply nor the turn means anything: the slip can only misplace the mark
    kind = "cell" if answer["terminal"] else rng.choice(["cell", "reply", "turn"])
    if kind == "cell":
        others = [c for c in range(9) if final[c] == P.EMPTY]
        if others:
            final[action], final[rng.choice(others)] = P.EMPTY, final[action]
    elif kind == "reply":
        replied = [c for c in range(9) if board[c] == P.EMPTY and final[c] != P.EMPTY and c != action]
        if replied:
            final[replied[0]] = P.EMPTY
    else:
        turn = P.opponent(turn)
    return {"thought": answer["thought"], "next_state": {"board": final, "player_turn": turn},
            "terminal": answer["terminal"]}


def interpreter(rng: random.Random, effects: Effects) -> Interpreter:
    table = bind_composers(P.table())
    table.update(choice=rng_choice(rng, effects), avoid=effects.avoid, reply=Reply, game_over=GameOver)
    return Interpreter(table)


def policy_move(codes: list[str], board: list[int], turn: int, legal: list[int], rng: random.Random,
                main: str = "policy") -> tuple[int, str]:
    """The move the knowledge gives (the first allowed proposal no rule avoids), else a uniform move among
    the legal ones it does not avoid; and a sentence saying which."""
    effects = Effects()
    interp = interpreter(rng, effects)
    rules = expand(runnable(codes, interp, main), (board, turn), main)
    move = choose(rules, (board, turn), effects, allowed=lambda v: isinstance(v, int) and v in legal)
    if move is not None:
        return move, f"The knowledge plays {move}."
    free = [c for c in legal if c not in effects.avoided] or list(legal)
    said = f", avoiding {sorted(set(effects.avoided) & set(legal))}" if effects.avoided else ""
    return rng.choice(free), f"No rule of the knowledge proposes a move here; any legal cell{said}."


class TicTacToeResponder(BaseResponder):
    game = "tictactoe"
    grammar = GRAMMAR
    glossary = GLOSSARY
    illegal_thought = "Playing the cell I like best."
    correction = " Correcting the rejected move."
    agent_illegal_thought = "This cell looks strong."

    def read_state(self, request: SimRequest) -> tuple[list[int], int]:
        return _state(request)

    def default_legal(self, state: tuple[list[int], int]) -> list[int]:
        return P.empty_cells(state[0])

    def illegal_action(self, state: tuple[list[int], int], rng: random.Random) -> int:
        return _illegal(state[0], rng)

    def knowledge_move(self, codes: list[str], state: tuple[list[int], int], legal: list[int],
                       rng: random.Random) -> tuple[int, str]:
        return policy_move(codes, *state, legal, rng)

    def scope_fields(self, code: str, situation: str) -> list[str]:
        return ["board: any", "player_turn: 1 (X)" if "X is to move" in situation else "player_turn: 1 or 2"]

    @staticmethod
    def slip_state(state: dict[str, Any], rng: random.Random) -> dict[str, Any]:
        """A next state as a model writes it in its own terms (the realistic mode): the board as three rows,
        or its cells as 'X', 'O' and ' ' and the turn as a mark, in place of the game's 0/1/2 encoding."""
        board = state.get("board")
        if not isinstance(board, list) or len(board) != 9:
            return state
        if rng.random() < 0.5:
            return {**state, "board": [board[0:3], board[3:6], board[6:9]]}
        marks = {0: " ", 1: "X", 2: "O"}
        return {**state, "board": [marks.get(c, c) for c in board],
                "player_turn": marks.get(state.get("player_turn"), state.get("player_turn"))}

    # ------------------------------------------------------------------ rehearsing
    def _dynamics(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        action = _action(request)
        if action not in P.empty_cells(board):
            raise ValueError(f"dynamics was asked about an illegal action {action}")
        opp = P.opponent(turn)
        effects = Effects()
        interp = interpreter(rng, effects)
        rules = expand(runnable(knowledge_codes(request.sections.get("knowledge", "")), interp, "dynamics"),
                       (board, turn, action), "dynamics")
        after = P.place(board, action, turn)
        ends = first_value(rules, (board, turn, action), accept=lambda v: isinstance(v, GameOver))
        if ends is not None or not P.empty_cells(after):
            why = "the knowledge ends the game" if ends is not None else "no empty cell is left"
            answer = {"thought": f"Mark at {action}; {why}.", "next_state": {"board": after, "player_turn": opp},
                      "terminal": True}
            covered = True  # the end of the game is the knowledge's or the mechanics'
        else:
            empty = P.empty_cells(after)
            chosen = choose_open(rules, (board, turn, action), effects,
                                 allowed=lambda v: isinstance(v, Reply) and v.cell in empty, key=lambda v: v.cell)
            covered = chosen is not None and chosen[1] <= 1  # the knowledge fixes the reply, not a free pick
            if chosen is not None:
                reply, how = chosen[0].cell, "as the knowledge says the opponent replies"
            else:
                reply = rng.choice([c for c in empty if c not in effects.avoided] or empty)
                how = "any empty cell (the knowledge says nothing of this reply)"
            final = P.place(after, reply, opp)
            ends = first_value(rules, (after, opp, reply), accept=lambda v: isinstance(v, GameOver))
            answer = {"thought": f"Mark at {action}; the reply at {reply}, {how}.",
                      "next_state": {"board": final, "player_turn": turn},
                      "terminal": ends is not None or not P.empty_cells(final)}
        if self.state_error(sim, covered, rng):
            wrong = _slip(board, action, answer, rng)
            if wrong != answer:
                return {**wrong, "sim_fault": "state"}
        return answer

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        action = _action(request)
        try:
            next_board, _ = _state(request, "next_observation")
        except ValueError:
            next_board = P.place(board, action, turn) if 0 <= action < 9 else list(board)
        effects = Effects()
        interp = interpreter(rng, effects)
        rules = expand(runnable(knowledge_codes(request.sections.get("knowledge", "")), interp, "reward"),
                       (board, turn, action, next_board), "reward")
        given = all_values(rules, (board, turn, action, next_board),
                           accept=lambda v: isinstance(v, int | float) and not isinstance(v, bool))
        value = given[0][1] if given else None
        covered = agreed(given)
        why = "the reward knowledge gives" if covered else "no reward rule applies, so"
        value = 0 if value is None else value
        if self.reward_error(sim, covered, rng):
            value = rng.choice([v for v in (-2, -1, 0, 1, 2) if v != value])
            return {"thought": f"I misjudge the move: {value}.", "reward": value, "sim_fault": "reward"}
        return {"thought": f"{why} {value}.", "reward": value}

    # ------------------------------------------------------------------ writing a tutorial (appendix A.2)
    def _book(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        trajectories = request.json("trajectories", [])
        return {"paragraphs": [describe_game(t) for t in trajectories if t.get("actions")]}


_NAMES = {0: "the top-left corner", 1: "the top edge", 2: "the top-right corner", 3: "the left edge",
          4: "the centre", 5: "the right edge", 6: "the bottom-left corner", 7: "the bottom edge",
          8: "the bottom-right corner"}


def describe_game(trajectory: dict[str, Any]) -> str:
    """A tutorial paragraph about one game of the prompt, saying what each of X's moves did on the board."""
    board = [P.EMPTY] * 9
    parts = []
    for i, action in enumerate(trajectory["actions"]):
        player = P.X if i % 2 == 0 else P.O
        why = ""
        if player == P.X:
            if action in P.winning_cells(board, P.X):
                why = ", completing the line to win"
            elif action in P.winning_cells(board, P.O):
                why = ", to block O's two in a row"
            elif len(P.winning_cells(P.place(board, action, P.X), P.X)) >= 2:
                why = ", creating a fork with two threats at once"
        parts.append(f"{'X' if player == P.X else 'O'} plays {_NAMES[action]} (cell {action}){why}")
        board = P.place(board, action, player)
    outcome = {"win": "X wins", "draw": "the game is a draw", "loss": "O wins"}[trajectory.get("outcome", "draw")]
    return "In this game " + "; ".join(parts) + f". In the end {outcome}."

