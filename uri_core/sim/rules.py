"""How the simulated roles use knowledge: pieces as functions, their order, and composing and merging them.

A piece of knowledge is pseudocode holding one or more top-level functions (its rules). A rule may state
its rank with `PRIORITY = <n>` as a statement of its body: the reader writes 1, 2, ... where the book said
"first", "second" ..., and LAST where it said "last", "as a last resort", "otherwise". Rules without a rank
keep the order they are given in (the order of the prompt: for instantiation, the retrieved order).

The roles read rules the same way for every game:

- `choose`: every rule is called (so every `avoid(...)` it states is heard); the first proposal, in rule
  order, that is allowed and that no rule avoids, wins. Prohibitions beat preferences.
- `first_value`: the first rule, in order, that returns a value decides (a reward, say).

`compose` writes what the simulated instantiate role answers: the rules in rank order, then a main
function named after the kind that applies them in that order. `merge` writes what the simulated
aggregate role answers: one rule whose body holds each distinct statement of the group once.
"""

from __future__ import annotations

import ast
import copy
import functools
import json
import random
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from uri_core.sim.pseudocode import Function, Interpreter, InterpretError, constant, functions, parse
from uri_core.sim.settings import SimSettings

LAST = 100        # "last", "as a last resort", "otherwise"
UNRANKED = 50     # no order word: between the numbered ranks and the last ones
MAIN = {"policy": ("board", "player"), "dynamics": ("board", "player", "action"),
        "reward": ("board", "player", "action", "next_board")}
_NAME = re.compile(r"[^a-z0-9]+")


@dataclass
class Effects:
    """What rules state besides their return value: the moves they avoid."""

    avoided: list[Any] = field(default_factory=list)
    picks: list[int] = field(default_factory=list)  # how many items each `choice` picked from


    def avoid(self, what: Any) -> None:
        items = what if isinstance(what, list | tuple | set | frozenset) else [what]
        self.avoided.extend(i for i in items if i is not None)


def knowledge_codes(body: str) -> list[str]:
    """The pseudocode texts of a <knowledge> section: a JSON list of pieces ({title, code}) or plain code."""
    try:
        items = json.loads(body)
    except (json.JSONDecodeError, TypeError):
        return [body] if body.strip() else []
    if isinstance(items, str):
        return [items] if items.strip() else []
    if isinstance(items, list):
        return [str(i.get("code", "")) if isinstance(i, dict) else str(i) for i in items]
    return []


def rank_of(fn: ast.FunctionDef) -> int:
    value = constant(fn, "PRIORITY")
    return int(value) if isinstance(value, int | float) and not isinstance(value, bool) else UNRANKED


def rules_of(codes: Iterable[str], main: str | None = None) -> list[ast.FunctionDef]:
    """The rules of the pieces, in rank order (stable: equal ranks keep the given order). Code that does not
    parse gives no rules. A piece's function named `main` (the composed entry point) is not a rule."""
    found: list[ast.FunctionDef] = []
    for code in codes:
        try:
            fns = functions(code)
        except InterpretError:
            continue
        found += [fn for fn in fns if fn.name != main]
    return sorted(found, key=rank_of)


def runnable(codes: Sequence[str], interpreter: Interpreter, main: str) -> list[Function]:
    """The callables a role applies: the pieces' `main` function where a piece has one (a composed answer,
    or a model's single function), else its rules in rank order. Pieces that do not load are skipped."""
    out: list[tuple[int, Function]] = []
    for code in codes:
        try:
            scope = interpreter.load(code)
        except InterpretError:
            continue
        fns = [v for v in scope.values() if isinstance(v, Function)]
        if main in scope and isinstance(scope[main], Function):
            out.append((UNRANKED, scope[main]))
        else:
            out += [(rank_of(f.node), f) for f in fns if isinstance(f.node, ast.FunctionDef)]
    return [f for _, f in sorted(out, key=lambda pair: pair[0])]


@dataclass
class RuleList:
    """What a composed main function hands back (`first_proposal([...], ...)`): the rules it applies."""

    functions: list[Any]


def bind_composers(table: dict[str, Any]) -> dict[str, Any]:
    """The names a composed main function calls; each hands its rules back to the role that applies them."""
    def collect(functions: Iterable[Any], *_: Any) -> RuleList:
        return RuleList(list(functions))
    return {**table, "first_proposal": collect, "first_value": collect, "apply_rules": collect}


def expand(functions: Sequence[Function], args: Sequence[Any], main: str) -> list[Callable[..., Any]]:
    """The rules to apply: a `main` function that composes rules gives its rules; one that decides by itself
    (a model's single function) is kept as one rule."""
    out: list[Callable[..., Any]] = []
    for fn in functions:
        if fn.name != main:
            out.append(fn)
            continue
        try:
            value = fn(*copy.deepcopy(list(args)))
        except InterpretError:
            continue
        if isinstance(value, RuleList):
            out += [f for f in value.functions if callable(f)]
        else:
            out.append(fn)
    return out


def choose(rules: Sequence[Callable[..., Any]], args: Sequence[Any], effects: Effects,
           allowed: Callable[[Any], bool], key: Callable[[Any], Any] = lambda v: v) -> Any:
    """The first allowed proposal of `rules` whose key no rule avoids, or None. Each rule gets its own copy
    of the arguments."""
    found = choose_open(rules, args, effects, allowed, key)
    return None if found is None else found[0]


def choose_open(rules: Sequence[Callable[..., Any]], args: Sequence[Any], effects: Effects,
                allowed: Callable[[Any], bool], key: Callable[[Any], Any] = lambda v: v) -> tuple[Any, int] | None:
    """choose(), with how many items the chosen rule's `choice` picked from (1: the rule fixed its value)."""
    proposals = []
    for rule in rules:
        before, picked = len(effects.avoided), len(effects.picks)
        try:
            value = rule(*copy.deepcopy(list(args)))
        except InterpretError:
            del effects.avoided[before:]  # a rule that fails states nothing
            continue
        if value is not None:
            proposals.append((value, max(effects.picks[picked:], default=1)))
    for value, spread in proposals:
        try:
            if allowed(value) and key(value) not in effects.avoided:
                return value, spread
        except (TypeError, AttributeError):  # an odd proposal is no proposal
            continue
    return None


def _accepted(rules: Sequence[Callable[..., Any]], args: Sequence[Any],
              accept: Callable[[Any], bool]) -> Iterator[tuple[Callable[..., Any], Any]]:
    """(rule, value) for each rule, in order and lazily, whose value `accept` takes."""
    for rule in rules:
        try:
            value = rule(*copy.deepcopy(list(args)))
        except InterpretError:
            continue
        try:
            if value is not None and accept(value):
                yield rule, value
        except (TypeError, AttributeError):
            continue


def all_values(rules: Sequence[Callable[..., Any]], args: Sequence[Any],
               accept: Callable[[Any], bool]) -> list[tuple[int, Any]]:
    """(rank, value) of every value, in rule order, that `accept` takes (first_value is the first of them)."""
    out = []
    for rule, value in _accepted(rules, args, accept):
        node = getattr(rule, "node", None)
        out.append((rank_of(node) if isinstance(node, ast.FunctionDef) else UNRANKED, value))
    return out


def first_value(rules: Sequence[Callable[..., Any]], args: Sequence[Any], accept: Callable[[Any], bool]) -> Any:
    """The first value, in rule order, that `accept` takes."""
    return next((value for _, value in _accepted(rules, args, accept)), None)


def error_chance(rate: float, decided: bool, sim: SimSettings) -> float:
    """How likely a model is to get an answer wrong: `rate` where the prompt's knowledge leaves the answer open
    (no rule gives it, rules that apply disagree, or a rule leaves a free pick among several), and
    `sim.covered_error_scale` of it where the knowledge decides it."""
    return rate * (sim.covered_error_scale if decided else 1.0)


def agreed(ranked: Sequence[tuple[int, Any]]) -> bool:
    """At least one rule applies, and those of the first rank that applies give one answer between them (a rule
    ranked after them, such as "any other move", does not disagree with them: it only speaks where they don't)."""
    if not ranked:
        return False
    top = min(rank for rank, _ in ranked)
    values = [v for rank, v in ranked if rank == top]
    return all(v == values[0] for v in values)


# ---------------------------------------------------------------------- instantiate and aggregate answers

def _rule_name(fn: ast.FunctionDef, taken: set[str]) -> str:
    base = _NAME.sub("_", fn.name.lower()).strip("_") or "rule"
    name, n = base, 2
    while name in taken:
        name, n = f"{base}_{n}", n + 1
    taken.add(name)
    return name


def compose(kind: str, codes: Sequence[str], note: str = "", params: Sequence[str] | None = None) -> str:
    """One module: the rules of `codes` in rank order (retrieved order within a rank), renamed apart, and a
    main function `kind` applying them in that order; its parameters are `params` (default: MAIN's)."""
    return _compose(kind, tuple(codes), note, tuple(params or MAIN.get(kind, ("state",))))


@functools.lru_cache(maxsize=1024)
def _compose(kind: str, codes: tuple[str, ...], note: str, main_params: tuple[str, ...]) -> str:
    rules = rules_of(codes, main=kind)
    taken: set[str] = set(MAIN) | {kind}
    defs, names = [], []
    for fn in rules:
        clone = ast.parse(ast.unparse(fn)).body[0]
        assert isinstance(clone, ast.FunctionDef)
        clone.name = _rule_name(fn, taken)
        names.append(clone.name)
        defs.append(ast.unparse(clone))
    params = ", ".join(main_params)
    apply = {"policy": "first_proposal", "reward": "first_value"}.get(kind, "apply_rules")
    head = f"def {kind}({params}):"
    doc = f"    # {note}\n" if note else ""
    main = f"{head}\n{doc}    return {apply}([{', '.join(names)}], {params})"
    return "\n\n".join([*defs, main])


def _is_priority(stmt: ast.stmt) -> bool:
    return (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name)
            and stmt.targets[0].id == "PRIORITY")


def _only_avoids(body: list[ast.stmt]) -> bool:
    """Whether a rule body states prohibitions only (calls avoid, returns nothing)."""
    nodes = [n for stmt in body for n in ast.walk(stmt)]
    calls = any(isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "avoid" for n in nodes)
    return calls and not any(isinstance(n, ast.Return) for n in nodes)


def merge(codes: Sequence[str], kind: str, title: str) -> tuple[str, str] | None:
    """One piece for a group: per rank, one rule whose body holds each distinct rule body of the group once, in
    the given order (prohibitions first, so a merged rule still states every one); None if no code parses."""
    rules = rules_of(codes, main=kind)
    if not rules:
        return None
    params = max(rules, key=lambda fn: len(fn.args.args)).args
    by_rank: dict[int, list[list[ast.stmt]]] = {}
    seen: set[str] = set()
    for fn in rules:
        body = [stmt for stmt in fn.body if not _is_priority(stmt)]
        key = ast.dump(ast.Module(body=body, type_ignores=[]))
        if body and key not in seen:
            seen.add(key)
            by_rank.setdefault(rank_of(fn), []).append(body)
    base = rules[0].name
    defs = []
    for n, (rank, bodies) in enumerate(sorted(by_rank.items())):
        only_avoid = [b for b in bodies if _only_avoids(b)]
        merged = [stmt for b in only_avoid + [b for b in bodies if not _only_avoids(b)] for stmt in b]
        if rank != UNRANKED:
            merged.insert(0, ast.parse(f"PRIORITY = {rank}").body[0])
        name = base if n == 0 else f"{base}_{n + 1}"
        defs.append(ast.FunctionDef(name=name, args=params, body=merged, decorator_list=[], returns=None,
                                    type_params=[]))
    module = ast.fix_missing_locations(ast.Module(body=defs, type_ignores=[]))
    return title, ast.unparse(module)


def rng_choice(rng: random.Random, effects: Effects | None = None) -> Callable[[Sequence[Any]], Any]:
    """The `choice(items)` primitive: a uniform pick from the request's own random stream (None if empty); with
    `effects`, each pick's number of items is noted there."""
    def choice(items: Sequence[Any]) -> Any:
        items = list(items)
        if effects is not None:
            effects.picks.append(len(items))
        return rng.choice(items) if items else None
    return choice


def normalise(code: str) -> str:
    """A piece's code in canonical form (what two pieces with the same meaning-bearing text share)."""
    return ast.unparse(parse(code))
