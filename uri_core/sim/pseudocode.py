"""The pseudocode language of the simulator, and its interpreter.

Knowledge is Python-style pseudocode. The interpreter parses it with `ast.parse` and walks a restricted
subset over a game's perception primitives; it never calls `exec`, `eval` or `compile`, and it reaches
no name, attribute or module the game did not hand it. What it understands:

- statements: `def`, assignment (to names, tuples of names, list items), augmented assignment, `if` /
  `elif` / `else`, `for`, `while`, `break`, `continue`, `return`, `pass`, expression statements (calls);
- expressions: constants, names, `and` / `or` / `not`, comparisons (`== != < <= > >= in not in is`),
  arithmetic, `x if c else y`, lists / tuples / sets / dicts and their comprehensions, indexing and slices,
  calls of primitives, of the safe builtins below and of functions the code defines, `lambda`,
  attribute access on records (a dict seen as an object: `obs.ball_zone`), and a few methods of
  lists, dicts, sets and strings.

Anything else (imports, classes, `global`, `try`, dunder names, unknown names) is an `InterpretError`;
so is code that does not parse, or that runs longer than its step budget. A role treats a piece that
raises one as no knowledge, as a confused model would.
"""

from __future__ import annotations

import ast
import functools
import operator
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from uri_core.errors import InterpretError

SAFE_BUILTINS: dict[str, Any] = {
    "len": len, "any": any, "all": all, "min": min, "max": max, "sum": sum, "abs": abs, "range": range,
    "sorted": sorted, "list": list, "set": set, "tuple": tuple, "dict": dict, "int": int, "float": float,
    "bool": bool, "str": str, "enumerate": enumerate, "zip": zip, "reversed": reversed, "round": round,
    "True": True, "False": False, "None": None,
}
_METHODS: dict[type, frozenset[str]] = {
    list: frozenset({"append", "count", "index", "copy", "extend", "pop", "remove", "insert", "sort", "reverse"}),
    tuple: frozenset({"count", "index"}),
    dict: frozenset({"get", "keys", "values", "items", "copy", "update", "pop", "setdefault"}),
    set: frozenset({"add", "discard", "remove", "union", "intersection", "difference", "copy", "update"}),
    str: frozenset({"lower", "upper", "startswith", "endswith", "strip", "split", "replace", "format"}),
}
_BINOPS: dict[type, Callable[[Any, Any], Any]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod, ast.Pow: operator.pow,
    ast.BitAnd: operator.and_, ast.BitOr: operator.or_, ast.BitXor: operator.xor,
}
_CMPOPS: dict[type, Callable[[Any, Any], bool]] = {
    ast.Eq: operator.eq, ast.NotEq: operator.ne, ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt,
    ast.GtE: operator.ge, ast.In: lambda a, b: a in b, ast.NotIn: lambda a, b: a not in b,
    ast.Is: operator.is_, ast.IsNot: operator.is_not,
}
_FENCE = re.compile(r"^```[a-zA-Z]*\n|\n?```\s*$")


class Record(dict):
    """A dict whose keys read as attributes, so `obs.ball_zone` works on a state."""


def as_record(value: Any) -> Any:
    if isinstance(value, dict) and not isinstance(value, Record):
        return Record({k: as_record(v) for k, v in value.items()})
    if isinstance(value, list):
        return [as_record(v) for v in value]
    return value


def _read_only(*_: Any, **__: Any) -> Any:
    raise InterpretError("the state is read-only")


class FrozenRecord(Record):
    """A record no pseudocode can change; roles share it between rules instead of copying it."""

    __setitem__ = __delitem__ = update = pop = setdefault = clear = popitem = _read_only  # type: ignore[assignment]

    def __deepcopy__(self, memo: dict[int, Any]) -> FrozenRecord:
        return self


class FrozenList(list):
    """A list no pseudocode can change (see FrozenRecord)."""

    __setitem__ = __delitem__ = append = extend = insert = pop = remove = sort = reverse = clear = _read_only  # type: ignore[assignment]
    __iadd__ = _read_only  # type: ignore[assignment]

    def __deepcopy__(self, memo: dict[int, Any]) -> FrozenList:
        return self


def frozen(value: Any) -> Any:
    """`value` as read-only records and lists (for a large state that many rules read)."""
    if isinstance(value, dict):
        out = FrozenRecord()
        for k, v in value.items():
            dict.__setitem__(out, k, frozen(v))
        return out
    if isinstance(value, list | tuple):
        return FrozenList(frozen(v) for v in value)
    return value


@functools.lru_cache(maxsize=4096)
def parse(code: str) -> ast.Module:
    """The module of a piece of pseudocode (markdown fences stripped); InterpretError when it does not parse."""
    text = _FENCE.sub("", code.strip())
    try:
        return ast.parse(text)
    except (SyntaxError, ValueError) as err:
        raise InterpretError(f"the pseudocode does not parse: {err}") from err


def functions(code: str) -> list[ast.FunctionDef]:
    """The top-level functions of a piece, in order."""
    return [node for node in parse(code).body if isinstance(node, ast.FunctionDef)]


def constant(fn: ast.FunctionDef, name: str) -> Any:
    """The value of `NAME = <constant>` as a statement of the function's body, or None (e.g. PRIORITY)."""
    for stmt in fn.body:
        if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name)
                and stmt.targets[0].id == name and isinstance(stmt.value, ast.Constant)):
            return stmt.value.value
    return None


class _Return(Exception):
    def __init__(self, value: Any) -> None:
        self.value = value


class _Break(Exception):
    pass


class _Continue(Exception):
    pass


@dataclass
class Function:
    """A function the pseudocode defined, with the scope it was defined in."""

    node: ast.FunctionDef | ast.Lambda
    scope: dict[str, Any]
    interpreter: Interpreter

    @property
    def name(self) -> str:
        return getattr(self.node, "name", "<lambda>")

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.interpreter.call(self, list(args), kwargs)


@dataclass
class Interpreter:
    """Runs pseudocode over `primitives` (names -> values or Python callables the game provides)."""

    primitives: dict[str, Any]
    budget: int = 200_000
    steps: int = field(default=0, init=False)

    # ------------------------------------------------------------------ entry points
    def load(self, code: str) -> dict[str, Any]:
        """Run a module's top level (definitions and constants) and return its names."""
        scope: dict[str, Any] = {}
        self._block(parse(code).body, scope)
        return scope

    def call(self, fn: Function, args: list[Any], kwargs: dict[str, Any] | None = None) -> Any:
        node = fn.node
        scope = dict(fn.scope)
        params = node.args
        names = [a.arg for a in params.posonlyargs + params.args]
        defaults = [self._expr(d, fn.scope) for d in params.defaults]
        bound: dict[str, Any] = dict(zip(names[len(names) - len(defaults):], defaults, strict=True))
        if len(args) > len(names):
            if params.vararg is None:
                raise InterpretError(f"{fn.name}() takes {len(names)} arguments, {len(args)} given")
            scope[params.vararg.arg] = tuple(args[len(names):])
            args = args[:len(names)]
        bound.update(zip(names, args, strict=False))
        for key, value in (kwargs or {}).items():
            if key not in names and params.kwarg is None:
                raise InterpretError(f"{fn.name}() has no parameter {key!r}")
            bound[key] = value
        missing = [n for n in names if n not in bound]
        if missing:
            # a model's function may ask for more than the role gives: the rest are unknown
            bound.update(dict.fromkeys(missing))
        scope.update(bound)
        if isinstance(node, ast.Lambda):
            return self._expr(node.body, scope)
        scope[node.name] = fn  # recursion and inner helpers see the function itself
        try:
            self._block(node.body, scope)
        except _Return as ret:
            return ret.value
        return None

    # ------------------------------------------------------------------ statements
    def _tick(self, node: ast.AST) -> None:
        self.steps += 1
        if self.steps > self.budget:
            raise InterpretError(f"the pseudocode ran past its budget of {self.budget} steps (line "
                                 f"{getattr(node, 'lineno', '?')})")

    def _block(self, body: Iterable[ast.stmt], scope: dict[str, Any]) -> None:
        for stmt in body:
            self._stmt(stmt, scope)

    def _stmt(self, node: ast.stmt, scope: dict[str, Any]) -> None:
        self._tick(node)
        match node:
            case ast.FunctionDef():
                scope[node.name] = Function(node, scope, self)
            case ast.Return():
                raise _Return(None if node.value is None else self._expr(node.value, scope))
            case ast.Assign():
                value = self._expr(node.value, scope)
                for target in node.targets:
                    self._assign(target, value, scope)
            case ast.AnnAssign() if node.value is not None:
                self._assign(node.target, self._expr(node.value, scope), scope)
            case ast.AugAssign():
                op = _BINOPS.get(type(node.op))
                if op is None:
                    raise InterpretError(f"line {node.lineno}: unsupported operator {type(node.op).__name__}")
                current = self._expr(_load(node.target), scope)
                self._assign(node.target, op(current, self._expr(node.value, scope)), scope)
            case ast.If():
                self._block(node.body if self._truth(node.test, scope) else node.orelse, scope)
            case ast.For():
                self._for(node, scope)
            case ast.While():
                while self._truth(node.test, scope):
                    self._tick(node)
                    try:
                        self._block(node.body, scope)
                    except _Break:
                        break
                    except _Continue:
                        continue
                else:
                    self._block(node.orelse, scope)
            case ast.Break():
                raise _Break
            case ast.Continue():
                raise _Continue
            case ast.Pass():
                pass
            case ast.Expr():
                if not isinstance(node.value, ast.Constant):  # a docstring is not run
                    self._expr(node.value, scope)
            case _:
                raise InterpretError(f"line {getattr(node, 'lineno', '?')}: {type(node).__name__} statements are "
                                     "not part of the pseudocode language")

    def _for(self, node: ast.For, scope: dict[str, Any]) -> None:
        for item in self._iter(self._expr(node.iter, scope), node):
            self._tick(node)
            self._assign(node.target, item, scope)
            try:
                self._block(node.body, scope)
            except _Break:
                return
            except _Continue:
                continue
        self._block(node.orelse, scope)

    def _assign(self, target: ast.expr, value: Any, scope: dict[str, Any]) -> None:
        match target:
            case ast.Name():
                scope[target.id] = value
            case ast.Tuple() | ast.List():
                items = list(self._iter(value, target))
                if len(items) != len(target.elts):
                    raise InterpretError(f"line {target.lineno}: cannot unpack {len(items)} values into "
                                         f"{len(target.elts)} names")
                for sub, item in zip(target.elts, items, strict=True):
                    self._assign(sub, item, scope)
            case ast.Subscript():
                container = self._expr(target.value, scope)
                if not isinstance(container, list | dict):
                    raise InterpretError(f"line {target.lineno}: only list and dict items can be assigned")
                container[self._expr(target.slice, scope)] = value
            case ast.Attribute() if isinstance(self._expr(target.value, scope), dict):
                self._expr(target.value, scope)[target.attr] = value
            case _:
                raise InterpretError(f"line {getattr(target, 'lineno', '?')}: cannot assign to "
                                     f"{type(target).__name__}")

    # ------------------------------------------------------------------ expressions
    def _truth(self, node: ast.expr, scope: dict[str, Any]) -> bool:
        return bool(self._expr(node, scope))

    def _iter(self, value: Any, node: ast.AST) -> Iterable[Any]:
        if isinstance(value, dict):
            return list(value)
        if isinstance(value, list | tuple | set | frozenset | range | str) or hasattr(value, "__next__"):
            return value
        raise InterpretError(f"line {getattr(node, 'lineno', '?')}: cannot loop over {type(value).__name__}")

    def _name(self, name: str, scope: dict[str, Any], node: ast.AST) -> Any:
        if name.startswith("__"):
            raise InterpretError(f"line {getattr(node, 'lineno', '?')}: the name {name!r} is not allowed")
        for table in (scope, self.primitives, SAFE_BUILTINS):
            if name in table:
                return table[name]
        raise InterpretError(f"line {getattr(node, 'lineno', '?')}: unknown name {name!r}")

    def _expr(self, node: ast.expr, scope: dict[str, Any]) -> Any:
        self._tick(node)
        match node:
            case ast.Constant():
                return node.value
            case ast.Name():
                return self._name(node.id, scope, node)
            case ast.BoolOp():
                result: Any = isinstance(node.op, ast.And)
                for value in node.values:
                    result = self._expr(value, scope)
                    if isinstance(node.op, ast.And) and not result or isinstance(node.op, ast.Or) and result:
                        return result
                return result
            case ast.UnaryOp():
                operand = self._expr(node.operand, scope)
                if isinstance(node.op, ast.Not):
                    return not operand
                if isinstance(node.op, ast.USub):
                    return -operand
                if isinstance(node.op, ast.UAdd):
                    return +operand
                raise InterpretError(f"line {node.lineno}: unsupported operator {type(node.op).__name__}")
            case ast.BinOp():
                op = _BINOPS.get(type(node.op))
                if op is None:
                    raise InterpretError(f"line {node.lineno}: unsupported operator {type(node.op).__name__}")
                return self._guard(lambda: op(self._expr(node.left, scope), self._expr(node.right, scope)), node)
            case ast.Compare():
                left = self._expr(node.left, scope)
                for op, comparator in zip(node.ops, node.comparators, strict=True):
                    right = self._expr(comparator, scope)
                    if not self._guard(lambda a=left, b=right, o=op: _CMPOPS[type(o)](a, b), node):
                        return False
                    left = right
                return True
            case ast.IfExp():
                return self._expr(node.body if self._truth(node.test, scope) else node.orelse, scope)
            case ast.List():
                return [self._expr(e, scope) for e in node.elts]
            case ast.Tuple():
                return tuple(self._expr(e, scope) for e in node.elts)
            case ast.Set():
                return {self._expr(e, scope) for e in node.elts}
            case ast.Dict():
                return {self._expr(k, scope): self._expr(v, scope) for k, v in zip(node.keys, node.values, strict=True)
                        if k is not None}
            case ast.ListComp() | ast.SetComp() | ast.GeneratorExp():
                items = self._comprehension(node.generators, scope, lambda s: self._expr(node.elt, s))
                return set(items) if isinstance(node, ast.SetComp) else items
            case ast.DictComp():
                pairs = self._comprehension(node.generators, scope,
                                            lambda s: (self._expr(node.key, s), self._expr(node.value, s)))
                return dict(pairs)
            case ast.Subscript():
                container = self._expr(node.value, scope)
                key = self._expr(node.slice, scope)
                return self._guard(lambda: container[key], node)
            case ast.Slice():
                parts = [None if p is None else self._expr(p, scope) for p in (node.lower, node.upper, node.step)]
                return slice(*parts)
            case ast.Attribute():
                return self._attribute(self._expr(node.value, scope), node)
            case ast.Call():
                return self._call(node, scope)
            case ast.Lambda():
                return Function(node, dict(scope), self)
            case ast.JoinedStr():
                return "".join(str(self._expr(v.value, scope)) if isinstance(v, ast.FormattedValue) else
                               str(getattr(v, "value", "")) for v in node.values)
            case _:
                raise InterpretError(f"line {getattr(node, 'lineno', '?')}: {type(node).__name__} expressions are "
                                     "not part of the pseudocode language")

    def _comprehension(self, generators: list[ast.comprehension], scope: dict[str, Any],
                       element: Callable[[dict[str, Any]], Any]) -> list[Any]:
        out: list[Any] = []
        inner = dict(scope)

        def walk(i: int) -> None:
            if i == len(generators):
                out.append(element(inner))
                return
            gen = generators[i]
            for item in self._iter(self._expr(gen.iter, inner), gen.iter):
                self._tick(gen.iter)
                self._assign(gen.target, item, inner)
                if all(self._truth(cond, inner) for cond in gen.ifs):
                    walk(i + 1)

        walk(0)
        return out

    def _attribute(self, value: Any, node: ast.Attribute) -> Any:
        if node.attr.startswith("_"):
            raise InterpretError(f"line {node.lineno}: the attribute {node.attr!r} is not allowed")
        if isinstance(value, dict) and node.attr in value:
            return value[node.attr]
        allowed = next((names for kind, names in _METHODS.items() if isinstance(value, kind)), frozenset())
        if node.attr in allowed:
            return getattr(value, node.attr)
        if isinstance(value, dict):
            raise InterpretError(f"line {node.lineno}: the record has no field {node.attr!r}")
        raise InterpretError(f"line {node.lineno}: {type(value).__name__} has no attribute {node.attr!r} here")

    def _call(self, node: ast.Call, scope: dict[str, Any]) -> Any:
        fn = self._expr(node.func, scope)
        args: list[Any] = []
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                args.extend(self._iter(self._expr(arg.value, scope), arg))
            else:
                args.append(self._expr(arg, scope))
        kwargs = {kw.arg: self._expr(kw.value, scope) for kw in node.keywords if kw.arg is not None}
        if isinstance(fn, Function):
            return self.call(fn, args, kwargs)
        if not callable(fn):
            raise InterpretError(f"line {node.lineno}: {type(fn).__name__} is not callable")
        return self._guard(lambda: fn(*args, **kwargs), node)

    @staticmethod
    def _guard(thunk: Callable[[], Any], node: ast.AST) -> Any:
        """A Python error inside the pseudocode (an index out of range, a wrong type) as an InterpretError."""
        try:
            return thunk()
        except (InterpretError, _Return, _Break, _Continue):
            raise
        except Exception as err:  # the pseudocode is data: any failure of it is the piece's fault
            raise InterpretError(f"line {getattr(node, 'lineno', '?')}: {type(err).__name__}: {err}") from err


def _load(target: ast.expr) -> ast.expr:
    """The expression that reads an assignment target (for `x += 1`)."""
    clone = ast.parse(ast.unparse(target), mode="eval").body
    return ast.copy_location(clone, target)
