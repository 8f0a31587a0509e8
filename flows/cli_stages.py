"""`uri` commands that run the stages: understand, knowledge, rehearse, introspect, run, ablate, play, serve.

Each command first settles its settings and workspace and checks its input (flows.preflight: no
Prefect, LanceDB or LLM client yet), so that a mistake is refused at once with exit code 2; only
then does it import its flow, which starts Prefect. A flow that fails prints one line and the path
of its log, `<workspace>/logs/<command>-<time>.log`, which holds every message and traceback.
flows.cli registers COMMANDS on the app.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from flows.cli_output import BAD_INPUT, FAILED, console, debug, emit, fail, one_line

if TYPE_CHECKING:
    from uri_core.settings import Settings

DOMAIN = typer.Argument(..., help="the game, e.g. tictactoe or football")
PRESET = typer.Option("demo", "--preset", help="demo, paper or tiny")
MODEL = typer.Option(None, "--model", help="litellm model string for every role (default sim/<domain>)")
WORKSPACE = typer.Option(None, "--workspace", help="workspace folder (default runs/<domain>-<preset>-<the book's "
                                                   "digest, 8 hex digits>)")
BOOK = typer.Option(None, "--book", help="a book file or folder (default: the game's own); without --workspace "
                                         "it picks the book's workspace")
FRESH = typer.Option(False, "--fresh", help="the workspace holds another book: clear what came from it first")
JSON = typer.Option(False, "--json", help="print one JSON object")


def _refused(fn: Callable[..., Any], *args: Any) -> Any:
    """Run a check; bad input becomes a one-line error and exit code 2."""
    from uri_core.errors import LLMError
    from uri_core.store import WorkspaceError

    try:
        return fn(*args)
    except (WorkspaceError, LLMError, KeyError, ValueError, OSError) as err:  # ValueError: BookError, settings
        fail(one_line(err), BAD_INPUT)


def _checked(domain: str, preset: str, model: str | None, workspace: str | None, book: str | None = None,
             reads_book: bool = False, uses_llm: bool = False, fresh: bool = False,
             overrides: dict[str, Any] | None = None) -> Settings:
    """The command's settings, once its input has passed preflight. `reads_book`: the command reads the book
    (the game's own when none is given); otherwise a book given only picks and checks the workspace.
    `uses_llm`: every role's model must be reachable."""
    from flows.preflight import book_path, preflight, settings_for
    from uri_core.settings import ROLES

    settings = _refused(settings_for, domain, preset, model, workspace, overrides, book)
    path = _refused(book_path, domain, book) if book or reads_book else None
    _refused(preflight, domain, settings, path, ROLES if uses_llm else (), fresh)
    return settings


class _WithoutTraceback(logging.Formatter):
    """Another formatter's lines without the tracebacks (they go to the log file)."""

    def __init__(self, inner: logging.Formatter | None) -> None:
        super().__init__()
        self.inner = inner or logging.Formatter()

    def format(self, record: logging.LogRecord) -> str:
        saved = record.exc_info, record.exc_text, record.stack_info
        record.exc_info = record.exc_text = record.stack_info = None
        try:
            return self.inner.format(record)
        finally:
            record.exc_info, record.exc_text, record.stack_info = saved


@contextmanager
def _logged(workspace: Path, command: str) -> Iterator[Path]:
    """While a command runs, everything logged goes, tracebacks included, to a file in the workspace; the
    terminal shows the same lines without tracebacks (with them under --debug). Import Prefect before:
    it configures logging when imported."""
    path = workspace / "logs" / f"{command}-{time.strftime('%Y%m%d-%H%M%S')}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    root = logging.getLogger()
    terminals = [(h, h.formatter) for h in root.handlers
                 if isinstance(h, logging.StreamHandler) and not isinstance(h, logging.FileHandler)]
    to_file = logging.FileHandler(path, encoding="utf-8")
    to_file.setFormatter(next((f for _, f in terminals if f), None)
                         or logging.Formatter("%(asctime)s | %(levelname)-7s | %(name)s - %(message)s"))
    if not debug.on:
        for handler, formatter in terminals:
            handler.setFormatter(_WithoutTraceback(formatter))
    root.addHandler(to_file)
    try:
        yield path
    finally:
        root.removeHandler(to_file)
        to_file.close()
        for handler, formatter in terminals:
            handler.setFormatter(formatter)


def _run(command: str, settings: Settings, fn: Callable[..., Any], *args: Any) -> Any:
    """Run a flow (or another long step), logged to the workspace; a failure prints one line and the log path."""
    with _logged(settings.workspace, command) as log_path:
        try:
            return fn(*args)
        except Exception as err:  # every failure of a run: its traceback goes to the log
            with log_path.open("a", encoding="utf-8") as log:
                log.write(f"uri {command} failed:\n")
                traceback.print_exception(err, file=log)
            fail(f"{one_line(err)} (log: {log_path})", FAILED)


def _start_fresh(settings: Settings) -> None:
    from uri_core.workspace import start_fresh

    if settings.workspace.is_dir():
        start_fresh(settings.workspace)


def understand(domain: str = DOMAIN, book: str = BOOK, preset: str = PRESET, model: str = MODEL,
               workspace: str = WORKSPACE, fresh: bool = FRESH, as_json: bool = JSON) -> None:
    """Extract knowledge from the book and aggregate it round by round (LanceDB `knowledge`)."""
    s = _checked(domain, preset, model, workspace, book, reads_book=True, uses_llm=True, fresh=fresh)
    from flows.common import task_runner
    from flows.understand import understand_flow

    if fresh:
        _start_fresh(s)
    result = _run("understand", s, understand_flow.with_options(task_runner=task_runner(s)), domain, preset, model,
                  str(s.workspace), book)
    rows = [{"kind": k, **{f"round {i}": n for i, n in enumerate(c)}} for k, c in result["counts"].items()]
    emit({"segments": result["segments"], "counts": result["counts"], "usage": result["usage"]} if as_json else
         {"segments": result["segments"], "pieces per round": rows, "LLM usage": result["usage"]}, as_json)


def knowledge(domain: str = DOMAIN, kind: str = typer.Option(None, "--kind", help="policy, dynamics or reward"),
              trace: str = typer.Option(None, "--trace", help="a piece's id: show its ancestry and book paragraphs"),
              preset: str = PRESET, workspace: str = WORKSPACE, book: str = BOOK, as_json: bool = JSON) -> None:
    """List the aggregated knowledge pieces, or trace one back to the paragraphs it came from."""
    s = _checked(domain, preset, None, workspace, book)
    where = s.workspace / "lancedb"
    if not where.is_dir():
        fail(f"no knowledge in {where}: run `uri understand {domain}` first", FAILED)
    from uri_core.store import Store

    store = Store(s.workspace)
    if trace:
        try:
            pieces, segments = store.trace(trace)
        except KeyError as err:
            fail(one_line(err), FAILED)
        emit({"pieces": [p.model_dump() for p in pieces], "segments": [seg.model_dump() for seg in segments]},
             as_json)
        return
    pieces = store.knowledge(kind)
    if not pieces:
        fail(f"no knowledge in {store.path}: run `uri understand {domain}` first", FAILED)
    rows = [{"id": p.id, "kind": p.kind, "round": p.round, "title": p.title, "segments": len(p.segment_ids)}
            for p in pieces]
    emit([p.model_dump() for p in pieces] if as_json else rows, as_json, title="knowledge")


def rehearse(domain: str = DOMAIN, trajectories: int = typer.Option(None, "--trajectories", help="how many"),
             preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE, book: str = BOOK,
             as_json: bool = JSON) -> None:
    """Scopes, then imaginary rollouts into datasets/imaginary/*.parquet."""
    overrides = {"rehearse": {"trajectories": trajectories}} if trajectories else None
    s = _checked(domain, preset, model, workspace, book, uses_llm=True, overrides=overrides)
    from flows.common import task_runner
    from flows.rehearse import rehearse_flow

    emit(_run("rehearse", s, rehearse_flow.with_options(task_runner=task_runner(s)), domain, preset, model,
              str(s.workspace), overrides), as_json)


def introspect(domain: str = DOMAIN, preset: str = PRESET, workspace: str = WORKSPACE, book: str = BOOK,
               as_json: bool = JSON) -> None:
    """Uncertainty ensemble and CIQL training on the imaginary dataset."""
    s = _checked(domain, preset, None, workspace, book)
    from flows.introspect import introspect_flow

    result = _run("introspect", s, introspect_flow, domain, preset, None, str(s.workspace))
    if result.get("warnings"):
        console.print(f"[yellow]warning[/yellow]: {'; '.join(result['warnings'])}", soft_wrap=True)
    emit(result, as_json)


STAGE_COLUMNS = ("calls", "cache_hits", "reasks", "never_valid", "tokens", "seconds")


def _print_summary(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        emit(summary, True)
        return
    evaluation = [{k: r[k] for k in ("policy", "opponent", "win", "draw", "loss", "net", "exact")}
                  for r in summary["evaluation"]]
    stages = [{"stage": k, **{f: s.get(f) for f in STAGE_COLUMNS}} for k, s in summary["stages"].items()]
    emit({"evaluation": evaluation, "stages": stages}, False)
    console.print(f"reports: {summary['reports']}\nworkspace: {summary['workspace']}")


def run(domain: str = DOMAIN, preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE,
        book: str = BOOK, fresh: bool = FRESH, as_json: bool = JSON) -> None:
    """The whole job: understand, rehearse, introspect, evaluate. Prints reports/summary.json with --json."""
    s = _checked(domain, preset, model, workspace, book, reads_book=True, uses_llm=True, fresh=fresh)
    from flows.pipeline import run as run_pipeline

    if fresh:
        _start_fresh(s)
    _print_summary(_run("run", s, run_pipeline, domain, preset, model, str(s.workspace), book), as_json)


def ablate(domain: str = DOMAIN, preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE,
           book: str = BOOK,
           books: bool = typer.Option(False, "--books", help="the book ablation: no book, and the game's variant "
                                      "books (for Tic-Tac-Toe: no strategy, contrarian, reversed priorities)"),
           as_json: bool = JSON) -> None:
    """URI against its ablations: plain CQL, higher error rates, with and without the game's check of imagined
    states; or, with --books, the book against no book and other books."""
    s = _checked(domain, preset, model, workspace, book, reads_book=True, uses_llm=True)
    from flows.ablate import run_ablations, run_book_ablations

    runner = run_book_ablations if books else run_ablations
    table = _run("ablate", s, runner, domain, preset, model, str(s.workspace), book)
    columns = ("variant", "policy", "opponent", "win", "draw", "loss", "net", "games")
    emit(table if as_json else [{k: r.get(k) for k in columns} for r in table], as_json,
         title="book ablations" if books else "ablations")


def play(domain: str = DOMAIN, policy: str = typer.Option(None, "--policy",
         help="a trained policy file (default: the last checkpoint of the workspace)"),
         preset: str = PRESET, workspace: str = WORKSPACE, book: str = BOOK) -> None:
    """Play a game in the terminal beside a trained policy (Tic-Tac-Toe: you play O against it)."""
    s = _checked(domain, preset, None, workspace, book)
    from uri_core.domain import load_domain

    if load_domain(domain).terminal_side is None:
        fail(f"{domain} cannot be played in the terminal")
    if policy is None:
        from flows.reports import introspected_checkpoints

        checkpoints = introspected_checkpoints(s.workspace)
        if not checkpoints:
            fail(f"no trained policy in {s.workspace}: run `uri run {domain}` first or pass --policy", FAILED)
        policy = checkpoints[-1]
    if not Path(policy).exists():
        fail(f"no policy file {policy}")
    from flows.play import play_terminal

    try:
        play_terminal(domain, policy)
    except (ValueError, OSError) as err:
        fail(one_line(err), FAILED)


def serve(domain: str = typer.Option(None, "--domain", help="default domain of every deployment"),
          preset: str = typer.Option(None, "--preset", help="default preset of every deployment"),
          model: str = MODEL, workspace: str = WORKSPACE,
          schedules: bool = typer.Option(True, "--schedules/--no-schedules", help="keep the cron schedules"),
          limit: int = typer.Option(None, "--limit", min=1, help="most flow runs at once")) -> None:
    """Serve the deployments of deployments/prefect.yaml from this process (needs PREFECT_API_URL)."""
    from flows.serve import DeploymentsError, serve_all
    from uri_core.llm.gateway import prefect_api_url

    if prefect_api_url() is None:
        fail("uri serve needs a Prefect server: start one (prefect server start --host 127.0.0.1) and "
             "set PREFECT_API_URL=http://127.0.0.1:4200/api")
    params = {"domain": domain, "preset": preset, "model": model, "workspace": workspace}
    try:
        serve_all(params, schedules, limit)
    except DeploymentsError as err:
        fail(str(err))


COMMANDS = (understand, knowledge, rehearse, introspect, run, ablate, play, serve)
