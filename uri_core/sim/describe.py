"""Pseudocode in words: what the simulated scope role says of a piece, read off its code.

A rule's scope is where its code does something: the conditions of its `if` statements and what it
returns or avoids. The code is unparsed and put into words with the game's glossary (regular expressions
over code, each with its English), so the description holds only what the code holds.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Sequence

from uri_core.sim.pseudocode import InterpretError, functions

Glossary = Sequence[tuple[str, str]]


def _words(expr: ast.AST, glossary: Glossary) -> str:
    text = ast.unparse(expr)
    for pattern, words in glossary:
        text = re.sub(pattern, words, text)
    return re.sub(r"\s+", " ", text).strip()


def _clauses(body: list[ast.stmt], glossary: Glossary, conditions: tuple[str, ...] = (),
             names: dict[str, str] | None = None) -> list[str]:
    """What each return or call of a body does, with the conditions it is under. A condition that only tests
    a variable the rule just filled (`if cells:`) says nothing new and is left out."""
    names = dict(names or {})
    out: list[str] = []

    def words(expr: ast.AST) -> str:
        text = _words(expr, glossary)
        for name, said in names.items():
            text = re.sub(rf"\b{re.escape(name)}\b", said, text)
        return text

    for stmt in body:
        if isinstance(stmt, ast.If):
            test = None if isinstance(stmt.test, ast.Name) and stmt.test.id in names else words(stmt.test)
            inner = (*conditions, test) if test else conditions
            out += _clauses(stmt.body, glossary, inner, names)
            out += _clauses(stmt.orelse, glossary, (*conditions, f"not ({test})") if test else conditions, names)
        elif isinstance(stmt, ast.For):
            out += _clauses(stmt.body, glossary, (*conditions, f"for each of {words(stmt.iter)}"), names)
        elif isinstance(stmt, ast.Return | ast.Expr) and stmt.value is not None and \
                not isinstance(stmt.value, ast.Constant | ast.Name) or isinstance(stmt, ast.Return) and \
                (isinstance(stmt.value, ast.Constant) or isinstance(stmt.value, ast.Name) and stmt.value.id not in names):
            what = words(stmt.value)
            out.append(f"{what} when {' and '.join(conditions)}" if conditions else what)
        elif isinstance(stmt, ast.Assign) and isinstance(stmt.targets[0], ast.Name) and \
                stmt.targets[0].id != "PRIORITY":
            names[stmt.targets[0].id] = words(stmt.value)
    return out


def describe(code: str, glossary: Glossary) -> str:
    """One line per rule of the piece: when it applies and what it does, in the glossary's words."""
    try:
        rules = functions(code)
    except InterpretError:
        return ""
    lines = []
    for fn in rules:
        said = _clauses(fn.body, glossary)
        if said:
            lines.append("; ".join(dict.fromkeys(said)))
    return ". ".join(lines)
