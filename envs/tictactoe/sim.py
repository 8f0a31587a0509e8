"""The simulated LLM for Tic-Tac-Toe: every role answered from the prompt's tagged sections only.

Understanding reads the book text it is given (phrase detection, see rules.py); rehearsing follows
only the rules present in the knowledge it is handed; dynamics and reward follow the true rules with
the configured error rates. Every random choice draws from the request's `rng`.
"""

from __future__ import annotations

import json
import random
import re
from typing import Any

from envs.tictactoe import game, rules
from uri_core.llm.sim import SimRequest
from uri_core.settings import SimSettings

_CONTINUES = re.compile(r"(:|as follows\.?|the following\.?)\s*$", re.IGNORECASE)


def _state(request: SimRequest, tag: str = "state_json") -> tuple[game.Board, int]:
    raw = request.json(tag)
    if raw is None:
        raise ValueError(f"the {request.role} prompt has no <{tag}> section")
    return game.parse_state(raw)



def _illegal(board: game.Board, rng: random.Random) -> int:
    taken = [i for i, v in enumerate(board) if v != game.EMPTY]
    return rng.choice(taken) if taken else 9


class TicTacToeResponder:
    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        handler = getattr(self, f"_{request.role}", None)
        if handler is None:
            raise ValueError(f"the tictactoe simulator has no answer for role {request.role!r}")
        return handler(request, rng, sim)

    # ------------------------------------------------------------------ understanding
    def _extract(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "").strip()
        text = request.sections.get("text", "")
        if kind not in ("policy", "dynamics", "reward"):
            raise ValueError(f"extract needs <knowledge_type> policy, dynamics or reward, got {kind!r}")
        last = [p for p in re.split(r"\n\s*\n", text.strip()) if p.strip()]
        if last and _CONTINUES.search(last[-1].strip()):
            return {"status": "more", "thought": "The text announces an explanation it does not yet give.",
                    "snippets": []}
        names = rules.taught(text, kind)
        if not names:
            return {"status": "none", "thought": f"The text teaches nothing about the {kind} of the game.",
                    "snippets": []}
        snippets = [{"title": rules.BY_NAME[n].title, "code": rules.rule_function(n)} for n in names]
        return {"status": "knowledge", "thought": f"The text teaches: {', '.join(names)}.", "snippets": snippets}

    def _aggregate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "").strip() or None
        pieces = request.json("pieces", [])
        groups: list[list[str]] = []      # rule names, merged where pieces overlap
        loose: list[dict[str, str]] = []  # pieces that name no rule, kept once each
        for piece in pieces:
            names = rules.mentioned(str(piece.get("code", "")), kind)
            if not names:
                if all(p["code"] != piece.get("code") for p in loose):
                    loose.append({"title": str(piece.get("title", "piece")), "code": str(piece.get("code", ""))})
                continue
            touching = [g for g in groups if set(g) & set(names)]
            merged = rules.by_priority([n for g in touching for n in g] + names)
            groups = [g for g in groups if g not in touching] + [merged]
        snippets = []
        for names in sorted(groups, key=lambda g: rules.ORDER[g[0]]):
            if len(names) == 1:
                snippets.append({"title": rules.BY_NAME[names[0]].title, "code": rules.rule_function(names[0])})
            else:
                snippets.append({"title": "; then ".join(rules.BY_NAME[n].title for n in names),
                                 "code": rules.compose(kind or rules.BY_NAME[names[0]].kind, names)})
        return {"thought": f"Merged {len(pieces)} pieces into {len(snippets) + len(loose)}.",
                "snippets": snippets + loose}

    def _scope(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        pieces = request.json("pieces", [])
        scopes = []
        for pos, piece in enumerate(pieces):
            index = int(piece.get("index", pos))
            names = rules.mentioned(str(piece.get("code", "")))
            if names:
                description = "; or ".join(rules.BY_NAME[n].scope for n in names)
                fields = list(dict.fromkeys(f for n in names for f in rules.BY_NAME[n].fields))
            else:
                description = f"any board where '{piece.get('title', 'this piece')}' applies"
                fields = ["board: any", "player_turn: 1 or 2"]
            scopes.append({"index": index, "description": description, "fields": fields})
        return {"scopes": scopes}

    # ------------------------------------------------------------------ rehearsing
    def _instantiate(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        kind = request.sections.get("knowledge_type", "policy").strip() or "policy"
        board, turn = _state(request)
        knowledge = request.json("knowledge", [])
        names = rules.by_priority([n for k in knowledge for n in rules.mentioned(str(k.get("code", "")), kind)])
        if kind == "policy":
            applies = [n for n in names if rules.candidates(n, board, turn)]
            thought = (f"Rules that apply now: {', '.join(applies)}." if applies else "No retrieved rule applies now.")
        else:
            thought = f"Composing the {kind} rules {', '.join(names) or '(none)'}."
        comment = "" if names else "no tutorial knowledge was retrieved"
        return {"thought": thought, "code": rules.compose(kind, names, comment)}

    def _policy(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        legal = request.json("legal_actions") or game.empty_cells(board)
        names = rules.mentioned(request.knowledge_text(), "policy")
        if request.attempt == 0 and rng.random() < sim.illegal_action_rate:
            return {"thought": "Playing the cell I like best.", "action": _illegal(board, rng)}
        if rng.random() < sim.policy_random_rate:
            return {"thought": "Trying a move of my own.", "action": rng.choice(legal)}
        rule, moves = rules.first_applicable(names, board, turn)
        moves = [m for m in moves if m in legal] or list(legal)
        fix = " Correcting the rejected move." if request.attempt else ""
        thought = (f"The rule {rule} applies: {moves}." if rule else "No rule in the knowledge applies; any legal cell.")
        return {"thought": thought + fix, "action": rng.choice(moves)}

    def _agent(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        legal = request.json("legal_actions") or game.empty_cells(board)
        if request.attempt == 0 and rng.random() < sim.illegal_action_rate:
            return {"thought": "This cell looks strong.", "action": _illegal(board, rng)}
        text = request.knowledge_text()
        names = rules.mentioned(text, "policy") or rules.taught(text, "policy")
        if names and rng.random() < 0.5:
            rule, moves = rules.first_applicable(names, board, turn)
            moves = [m for m in moves if m in legal] or list(legal)
            return {"thought": f"Following the knowledge ({rule}).", "action": rng.choice(moves)}
        return {"thought": "Picking an open cell.", "action": rng.choice(legal)}

    def _dynamics(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        action = int(json.loads(request.sections.get("action", "null")))
        if action not in game.empty_cells(board):
            raise ValueError(f"dynamics was asked about an illegal action {action}")
        opp = game.other(turn)
        names = rules.mentioned(request.knowledge_text(), "dynamics")
        error = rng.choice(["cell", "reply", "turn"]) if rng.random() < sim.dynamics_error_rate else None
        cell = action
        if error == "cell" and len(game.empty_cells(board)) > 1:
            cell = rng.choice([c for c in game.empty_cells(board) if c != action])
        after = game.place(board, cell, turn)
        if game.is_over(after):
            return {"thought": f"{'X' if turn == 1 else 'O'} plays {cell} and the game ends.",
                    "next_state": game.make_state(after, opp), "terminal": True}
        if error == "reply":
            return {"thought": f"Placing the mark at {cell}.", "next_state": game.make_state(after, turn),
                    "terminal": False}
        reply, how = None, "a uniform empty cell"
        if "opponent_takes_win" in names and (wins := game.winning_cells(after, opp)):
            reply, how = rng.choice(wins), "the opponent completes its line"
        elif "opponent_blocks" in names and (threats := game.winning_cells(after, turn)):
            reply, how = rng.choice(threats), "the opponent blocks"
        if reply is None:
            reply = rng.choice(game.empty_cells(after))
        final = game.place(after, reply, opp)
        next_turn = opp if error == "turn" else turn
        return {"thought": f"Mark at {cell}; the reply at {reply} is {how}.",
                "next_state": game.make_state(final, next_turn), "terminal": game.is_over(final)}

    def _reward(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        board, turn = _state(request)
        action = int(json.loads(request.sections.get("action", "null")))
        value, why = dense_reward(board, turn, action)
        if rng.random() < sim.reward_error_rate:
            value = rng.choice([v for v in (-2, -1, 0, 1, 2) if v != value])
        return {"thought": why, "reward": value}

    # ------------------------------------------------------------------ writing a tutorial (appendix A.2)
    def _book(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        trajectories = request.json("trajectories", [])
        return {"paragraphs": [describe(t) for t in trajectories if t.get("actions")]}


def dense_reward(board: game.Board, turn: int, action: int) -> tuple[int, str]:
    """The paper's dense reward of `turn` playing `action` on `board`."""
    if action not in game.empty_cells(board):
        raise ValueError(f"reward was asked about an illegal action {action}")
    opp = game.other(turn)
    after = game.place(board, action, turn)
    if game.winner(after) == turn:
        return 2, "The move completes a line: a winning move."
    threats = game.winning_cells(board, opp)
    if action in threats:
        return 1, "The move blocks the opponent's winning cell."
    if threats:
        return -1, f"The opponent could win at {threats} and the move did not block it."
    if not game.is_over(after) and game.value(after, opp) == 1 and game.value(board, turn) > -1:
        return -2, "After this move the opponent can force a win: it leads to a loss."
    return 0, "A neutral move."


_NAMES = {0: "the top-left corner", 1: "the top edge", 2: "the top-right corner", 3: "the left edge",
          4: "the centre", 5: "the right edge", 6: "the bottom-left corner", 7: "the bottom edge",
          8: "the bottom-right corner"}


def describe(trajectory: dict[str, Any]) -> str:
    """A tutorial paragraph about one expert game, using the phrases a reader of the book would."""
    board: game.Board = (0,) * 9
    parts = []
    for i, action in enumerate(trajectory["actions"]):
        player = game.X if i % 2 == 0 else game.O
        mark = "X" if player == game.X else "O"
        why = ""
        if player == game.X:
            if action in game.winning_cells(board, game.X):
                why = ", completing the line to win"
            elif action in game.winning_cells(board, game.O):
                why = ", to block O's two in a row"
            elif action in game.fork_cells(board, game.X):
                why = ", creating a fork with two threats at once"
        parts.append(f"{mark} plays {_NAMES[action]} (cell {action}){why}")
        board = game.place(board, action, player)
    outcome = {"win": "X wins", "draw": "the game is a draw", "loss": "O wins"}[trajectory.get("outcome", "draw")]
    return "In this game " + "; ".join(parts) + f". In the end {outcome}."
