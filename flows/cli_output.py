"""What the `uri` commands print: one JSON object (--json) or rich tables, and errors as one line.

Exit codes: 2 refuses bad input before any work (a bad book, an unknown game or preset, a missing API
key, an unusable workspace), 1 is a run that failed or found nothing to show. A traceback is shown
only with `uri --debug` or URI_DEBUG=1; a stage command writes it to its log file in any case.
"""

from __future__ import annotations

import io
import json
import sys
import traceback
from collections.abc import Iterable
from types import SimpleNamespace
from typing import Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table

console = Console(stderr=True)

_UNBOUNDED = 100_000  # the width tables are measured at, off a terminal

BAD_INPUT = 2
FAILED = 1


debug = SimpleNamespace(on=False)  # set by `uri --debug` or URI_DEBUG=1 (flows.cli)


def emit(obj: Any, as_json: bool, title: str = "") -> None:
    """Print `obj` as one JSON object (--json) or as rich tables on the terminal."""
    if as_json:
        sys.stdout.write(json.dumps(obj, indent=2, default=str) + "\n")
        return
    if isinstance(obj, list) and obj and isinstance(obj[0], dict):
        parts: list[Any] = [table(obj, title)]
    elif isinstance(obj, dict):
        parts = [table(value, key) if isinstance(value, list) and value and isinstance(value[0], dict)
                 else f"[bold]{key}[/bold]: {value}" for key, value in obj.items()]
    else:
        parts = [obj]
    out = stdout_console(t for t in parts if isinstance(t, Table))
    for part in parts:
        out.print(part)


def stdout_console(tables: Iterable[Table] = ()) -> Console:
    """A console on stdout. Off a terminal (a log, a pipe) it is as wide as the widest table, so that a table
    is printed whole instead of being cut at rich's default 80 columns."""
    out = Console()
    if out.is_terminal:
        return out
    probe = Console(width=_UNBOUNDED, file=io.StringIO())
    widest = max((probe.measure(t).maximum for t in tables), default=0)
    return Console(width=max(out.width, widest))


def table(rows: list[dict[str, Any]], title: str = "") -> Table:
    t = Table(title=title or None)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    for col in columns:
        t.add_column(str(col))
    for row in rows:
        t.add_row(*[_fmt(row.get(c)) for c in columns])
    return t


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    return "" if value is None else str(value)


def one_line(err: BaseException) -> str:
    """An error's message on one line: a validation error's first complaint, a KeyError without its quotes."""
    from pydantic import ValidationError

    if isinstance(err, ValidationError):
        first = err.errors()[0]
        where = ".".join(map(str, first["loc"]))
        message = str(first["msg"]).removeprefix("Value error, ")
        text = f"{where}: {message}" if where else message
    elif isinstance(err, KeyError) and err.args:
        text = str(err.args[0])
    else:
        text = str(err) or type(err).__name__
    return " ".join(text.split())


def fail(message: str, code: int = BAD_INPUT) -> NoReturn:
    """One line on stderr (the traceback of the error being handled before it, with --debug), then exit."""
    from rich.markup import escape

    if debug.on and sys.exc_info()[1] is not None:
        traceback.print_exc()
    console.print(f"[red]error:[/red] {escape(message)}", soft_wrap=True)  # one line, "[stage]" kept
    raise typer.Exit(code)
