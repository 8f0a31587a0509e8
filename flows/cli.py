"""The `uri` command line. Every command that reports figures prints one JSON object with --json."""

from __future__ import annotations

import json
import sys
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="uri: policy learning from tutorial books (Understanding, Rehearsing, Introspecting).")
console = Console(stderr=True)


def emit(obj: Any, as_json: bool, title: str = "") -> None:
    """Print `obj` as one JSON object (--json) or as rich tables on the terminal."""
    if as_json:
        sys.stdout.write(json.dumps(obj, indent=2, default=str) + "\n")
        return
    out = Console()
    if isinstance(obj, list) and obj and isinstance(obj[0], dict):
        out.print(table(obj, title))
    elif isinstance(obj, dict):
        for key, value in obj.items():
            if isinstance(value, list) and value and isinstance(value[0], dict):
                out.print(table(value, key))
            else:
                out.print(f"[bold]{key}[/bold]: {value}")
    else:
        out.print(obj)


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


def fail(message: str, code: int = 1) -> None:
    console.print(f"[red]error:[/red] {message}")
    raise typer.Exit(code)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
