"""`uri` commands that run the stages: understand, knowledge, rehearse, introspect, run, ablate, play."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from flows.cli import app, console, emit, fail
from flows.common import preflight, runtime, settings_for, task_runner

DOMAIN = typer.Argument(..., help="the game, e.g. tictactoe or football")
PRESET = typer.Option("demo", "--preset", help="demo, paper or tiny")
MODEL = typer.Option(None, "--model", help="litellm model string for every role (default sim/<domain>)")
WORKSPACE = typer.Option(None, "--workspace", help="workspace folder (default runs/<domain>-<preset>)")
JSON = typer.Option(False, "--json", help="print one JSON object")


def _guarded(fn, *args: Any, **kwargs: Any) -> Any:
    """Run a stage; known failures become a one-line error and a non-zero exit."""
    from uri_core.llm.errors import LLMError
    from uri_core.rehearse.dataset import DatasetError
    from uri_core.store import WorkspaceError
    from uri_core.understand.ingest import BookError

    try:
        return fn(*args, **kwargs)
    except (BookError, WorkspaceError, LLMError, DatasetError, KeyError, ValueError, RuntimeError) as err:
        fail(str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err))  # str(KeyError) adds quotes


def _settings(domain: str, preset: str, model: str | None, workspace: str | None, book: str | None = None,
              overrides: dict[str, Any] | None = None):
    settings = _guarded(settings_for, domain, preset, model, workspace, overrides)
    _guarded(preflight, domain, settings, book)
    return settings


@app.command()
def understand(domain: str = DOMAIN, book: str = typer.Option(None, "--book", help="a book file or folder"),
               preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE, as_json: bool = JSON) -> None:
    """Extract knowledge from the book and aggregate it round by round (LanceDB `knowledge`)."""
    from flows.understand import understand_flow

    s = _settings(domain, preset, model, workspace, book)
    result = _guarded(understand_flow.with_options(task_runner=task_runner(s)), domain, preset, model, workspace,
                      book)
    rows = [{"kind": k, **{f"round {i}": n for i, n in enumerate(c)}} for k, c in result["counts"].items()]
    emit({"segments": result["segments"], "counts": result["counts"], "usage": result["usage"]} if as_json else
         {"segments": result["segments"], "pieces per round": rows, "LLM usage": result["usage"]}, as_json)


@app.command()
def knowledge(domain: str = DOMAIN, kind: str = typer.Option(None, "--kind", help="policy, dynamics or reward"),
              trace: str = typer.Option(None, "--trace", help="a piece's id: show its ancestry and book paragraphs"),
              preset: str = PRESET, workspace: str = WORKSPACE, as_json: bool = JSON) -> None:
    """List the aggregated knowledge pieces, or trace one back to the paragraphs it came from."""
    s = _settings(domain, preset, None, workspace)
    store = runtime(domain, s).store
    if trace:
        pieces, segments = _guarded(store.trace, trace)
        emit({"pieces": [p.model_dump() for p in pieces], "segments": [seg.model_dump() for seg in segments]},
             as_json)
        return
    pieces = store.knowledge(kind)
    if not pieces:
        fail(f"no knowledge in {store.path}: run `uri understand {domain}` first")
    rows = [{"id": p.id, "kind": p.kind, "round": p.round, "title": p.title, "segments": len(p.segment_ids)}
            for p in pieces]
    emit([p.model_dump() for p in pieces] if as_json else rows, as_json, title="knowledge")


@app.command()
def rehearse(domain: str = DOMAIN, trajectories: int = typer.Option(None, "--trajectories", help="how many"),
             preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE, as_json: bool = JSON) -> None:
    """Scopes, then imaginary rollouts into datasets/imaginary/*.parquet."""
    from flows.rehearse import rehearse_flow

    overrides = {"rehearse": {"trajectories": trajectories}} if trajectories else None
    s = _settings(domain, preset, model, workspace, overrides=overrides)
    result = _guarded(rehearse_flow.with_options(task_runner=task_runner(s)), domain, preset, model, workspace,
                      overrides)
    emit(result, as_json)


@app.command()
def introspect(domain: str = DOMAIN, preset: str = PRESET, workspace: str = WORKSPACE, as_json: bool = JSON) -> None:
    """Uncertainty ensemble and CIQL training on the imaginary dataset."""
    from flows.introspect import introspect_flow

    _settings(domain, preset, None, workspace)
    emit(_guarded(introspect_flow, domain, preset, None, workspace), as_json)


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


@app.command()
def run(domain: str = DOMAIN, preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE,
        book: str = typer.Option(None, "--book", help="a book file or folder (default: the game's own)"),
        as_json: bool = JSON) -> None:
    """The whole job: understand, rehearse, introspect, evaluate. Prints reports/summary.json with --json."""
    from flows.pipeline import run as run_pipeline

    _settings(domain, preset, model, workspace, book)
    _print_summary(_guarded(run_pipeline, domain, preset, model, workspace, book), as_json)


@app.command()
def ablate(domain: str = DOMAIN, preset: str = PRESET, model: str = MODEL, workspace: str = WORKSPACE,
           books: bool = typer.Option(False, "--books", help="the book ablation: no book, and the game's variant "
                                      "books (for Tic-Tac-Toe: no strategy, contrarian, reversed priorities)"),
           as_json: bool = JSON) -> None:
    """URI against its ablations: plain CQL and higher error rates with and without the game's check of
    imagined states; or, with --books, the book against no book and other books."""
    from flows.ablate import run_ablations, run_book_ablations

    s = _settings(domain, preset, model, workspace)
    runner = run_book_ablations if books else run_ablations
    table = _guarded(runner, domain, preset, model, str(s.workspace))
    columns = ("variant", "policy", "opponent", "win", "draw", "loss", "net", "games")
    emit(table if as_json else [{k: r.get(k) for k in columns} for r in table], as_json,
         title="book ablations" if books else "ablations")


@app.command()
def play(domain: str = typer.Argument("tictactoe"), policy: str = typer.Option(None, "--policy",
         help="a trained policy file (default: the last checkpoint of runs/<domain>-demo)"),
         preset: str = PRESET, workspace: str = WORKSPACE) -> None:
    """Play O against a trained policy in the terminal."""
    from flows.play import play_terminal

    s = _settings(domain, preset, None, workspace)
    if policy is None:
        found = s.workspace / "reports" / "introspect.json"
        if not found.exists():
            fail(f"no trained policy in {s.workspace}: run `uri run {domain}` first or pass --policy")
        policy = json.loads(found.read_text())["checkpoints"][-1]
    if not Path(policy).exists():
        fail(f"no policy file {policy}")
    _guarded(play_terminal, domain, policy)


@app.command()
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
