"""The `uri` command line. Every command that reports figures prints one JSON object with --json.

Each command imports what it uses when it runs: `uri --help` loads typer and rich only, an exact
evaluation the game and no LLM client, Prefect, LanceDB or torch (benchmarks/cli_startup.py).
The stage commands are in flows.cli_stages; both modules print through flows.cli_output.
"""

from __future__ import annotations

from typing import Any

import typer

from flows import cli_stages
from flows.cli_output import console, debug, emit, fail, one_line

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="uri: policy learning from tutorial books (Understanding, Rehearsing, Introspecting).")


@app.callback()
def options(show_tracebacks: bool = typer.Option(False, "--debug", envvar="URI_DEBUG",
                                                 help="show the traceback of an error (also URI_DEBUG=1)")) -> None:
    debug.on = show_tracebacks


for command in cli_stages.COMMANDS:
    app.command()(command)


def _load_domain(name: str) -> Any:
    from uri_core.domain import load_domain

    try:
        return load_domain(name)
    except KeyError as err:
        fail(str(err.args[0]))


def _player_deps(spec: str, domain: Any, book: str | None, eps: float | None) -> dict[str, Any]:
    deps: dict[str, Any] = {}
    if eps is not None:
        deps["eps"] = eps
    if not spec.startswith("llm-"):
        return deps
    from uri_core.embed import Embedder
    from uri_core.llm.gateway import open_gateway
    from uri_core.settings import load_settings
    from uri_core.understand.ingest import BookError, ingest

    settings = load_settings()
    deps["gateway"] = open_gateway(settings, domain.name)
    if spec == "llm-rag":
        from pathlib import Path

        try:
            deps["passages"] = [s.text for s in ingest(Path(book) if book else domain.book_path())]
        except BookError as err:
            fail(str(err))
        deps["embedder"] = Embedder(settings.embedding_model, cache=deps["gateway"].cache)
    return deps


@app.command("evaluate")
def evaluate_cmd(
    domain_name: str = typer.Argument(..., metavar="DOMAIN"),
    policy: str = typer.Option(..., "--policy", help="an opponent name or a trained policy's path (plays first)"),
    opponent: str = typer.Option("random", "--opponent", help="an opponent name or a trained policy's path"),
    exact: bool = typer.Option(False, "--exact", help="exact expected outcome by enumerating the game tree"),
    games: int | None = typer.Option(None, "--games", help="matches to play (default: settings evaluate.games)"),
    seed: int = typer.Option(0, "--seed"),
    eps: float | None = typer.Option(None, "--eps", help="minimax-noise's random-move rate (default 0.3)"),
    book: str | None = typer.Option(None, "--book", help="for llm-rag: the book whose passages it retrieves "
                                    "(default: the game's own)"),
    level: str | None = typer.Option(None, "--level", help="play the game's built-in AI at this level instead of "
                                     "--opponent (football: paper-easy ... stock-hard)"),
    override: bool = typer.Option(False, "--override", help="with --level: football's B.3 low-level control"),
    max_steps: int | None = typer.Option(None, "--max-steps", help="with --level: end each match after N steps"),
    workers: int = typer.Option(2, "--workers", help="with --level: matches played in parallel processes"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Match a policy against an opponent: win, draw, loss and net win rate, exactly or over N games."""
    from uri_core.evaluate import evaluate, load_player
    from uri_core.settings import load_settings

    domain = _load_domain(domain_name)
    if exact and games is not None:
        fail("give either --exact or --games, not both")
    if level is not None:
        if not domain.levels():
            fail(f"{domain_name} has no built-in AI levels; use --opponent")
        if level not in domain.levels():
            fail(f"unknown level {level!r} for {domain_name}; levels: {', '.join(domain.levels())}")
        if exact:
            fail("--exact does not apply to --level matches")
        try:
            n = games if games is not None else load_settings().evaluate.games
            result = domain.evaluate_level(policy, level, n, seed=seed, workers=workers, override=override,
                                           max_steps=max_steps, **_player_deps(policy, domain, book, eps))
        except (ValueError, FileNotFoundError) as err:
            fail(str(err))
        emit(result.model_dump(), as_json)
        return
    try:
        player = load_player(domain, policy, **_player_deps(policy, domain, book, eps))
        rival = load_player(domain, opponent, **_player_deps(opponent, domain, book, eps))
        n = games if games is not None else load_settings().evaluate.games
        result = evaluate(domain, player, rival, exact=exact, games=n, seed=seed)
    except (ValueError, FileNotFoundError) as err:
        fail(str(err))
    emit(result.model_dump(), as_json)


@app.command("book")
def book_cmd(
    domain_name: str = typer.Argument(..., metavar="DOMAIN"),
    model: str | None = typer.Option(None, "--model", help="litellm model string (default: the settings' model)"),
    out: str | None = typer.Option(None, "--out", help="file to write (default: <workspace>/book/<domain>.md)"),
    seed: int = typer.Option(0, "--seed"),
    batch: int = typer.Option(8, "--batch", help="trajectories per prompt"),
    all_openings: bool = typer.Option(False, "--all-openings", help="every first move, not one random one"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Write a tutorial from expert trajectories the paper's way (appendix A.2, Prompt 1)."""
    from pathlib import Path

    from uri_core.llm.gateway import open_gateway
    from uri_core.settings import RoleModel, load_settings

    domain = _load_domain(domain_name)
    settings = load_settings()
    if model:
        settings.models["extract"] = RoleModel(model=model)
    target = Path(out) if out else settings.workspace / "book" / f"{domain.name}.md"
    try:
        report = domain.generate_tutorial(open_gateway(settings, domain.name), target, seed=seed, batch=batch,
                                          all_openings=all_openings)
    except (ValueError, NotImplementedError) as err:
        fail(str(err))
    emit(report, as_json)


DOCTOR_PACKAGES = ("torch", "prefect", "d3rlpy", "litellm", "lancedb", "pyarrow", "gymnasium", "pydantic",
                   "sentence-transformers")


@app.command()
def doctor(domain: str | None = typer.Option(None, help="the game whose sim/<game> model the roles use (default: "
                                                        "the first installed game, by name)"),
           embedding: bool = typer.Option(True, help="also embed one text with the embedding model"),
           as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Installed versions, the workspace, and whether each role's model answers (one tiny call each)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    from uri_core.llm.gateway import Gateway
    from uri_core.settings import ROLES, load_settings

    versions = {"python": platform.python_version()}
    for name in DOCTOR_PACKAGES:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = "not installed"
    settings = load_settings()
    domain = domain or _first_game()
    # a doctor answers quickly: one retry, no re-ask
    gateway = Gateway(settings.model_copy(update={"max_retries": 1, "max_reasks": 0}), domain)
    roles = gateway.gather(gateway.aping(role) for role in ROLES)
    if embedding:
        roles.append(_ping_embedding(settings))
    report = {"versions": versions, "workspace": str(settings.workspace), "preset": settings.preset,
              "roles": roles}
    emit(report, as_json, "uri doctor")
    if not all(r["answers"] for r in roles):
        raise typer.Exit(1)


def _first_game() -> str:
    from uri_core.domain import domain_names

    names = domain_names()
    if not names:
        fail("no game is installed (none registered under the uri.domains entry point)")
    return names[0]


def _ping_embedding(settings: Any) -> dict[str, Any]:
    import time

    from uri_core.embed import Embedder

    start = time.monotonic()
    try:
        dim = int(Embedder(settings.embedding_model, api_base=settings.api_base).embed(["ping"]).shape[1])
        error = None
    except Exception as err:  # any failure is what the doctor reports
        dim, error = None, f"{type(err).__name__}: {err}"
    return {"role": "embedding", "model": settings.embedding_model, "answers": error is None,
            "seconds": round(time.monotonic() - start, 3), "error": error, "dim": dim}


@app.command("sim-server")
def sim_server(host: str = typer.Option("127.0.0.1", help="a loopback address"),
               port: int = typer.Option(8765, min=1, max=65535),
               domain: str | None = typer.Option(None, help="the game whose simulated answers it serves (default: "
                                                 "the first installed game, by name)"),
               api_key: str | None = typer.Option(None, envvar="URI_SIM_SERVER_API_KEY", show_default=False,
                                                  help="require this bearer token (401 otherwise)")) -> None:
    """The simulated provider as an OpenAI-compatible endpoint: point any client at http://HOST:PORT/v1.

    Error rates and faults come from the settings (URI_SIM__*, e.g. URI_SIM__EXCEPTION_RATE=0.05)."""
    from uri_core.settings import load_settings
    from uri_core.sim.combined import game_responder
    from uri_core.sim.engine import SimEngine
    from uri_core.sim.server import SimApp, SimServer, check_loopback

    try:
        check_loopback(host)
    except ValueError as err:
        fail(str(err))
    settings = load_settings()
    domain = domain or _first_game()
    server = SimServer(SimApp(SimEngine(settings.sim, settings.seed, responders=game_responder), domain, api_key), host, port, log_level="info")
    console.print(f"sim-server for {domain!r} on {server.url} (model openai/sim-{domain}, api_base {server.url})")
    server.serve()


@app.command("local-server")
def local_server(model: str = typer.Option("local/smollm2", help="local/<alias> or local/<path to .gguf>"),
                 host: str = typer.Option("127.0.0.1", help="a loopback address"),
                 port: int = typer.Option(8766, min=1, max=65535),
                 name: str | None = typer.Option(None, help="the model id it answers to (default: the file's name)"),
                 ) -> None:
    """The local llama.cpp model as an OpenAI-compatible endpoint: use model openai/NAME with api_base
    http://HOST:PORT/v1."""
    import uvicorn

    from uri_core.errors import ProviderError
    from uri_core.llm.local_server import LocalApp
    from uri_core.sim.server import check_loopback

    try:
        check_loopback(host)
        app_ = LocalApp(model, name)
    except (ValueError, ProviderError) as err:
        fail(str(err))
    console.print(f"local-server for {model!r} on http://{host}:{port}/v1 (model openai/{app_.name}, "
                  f"api_base http://{host}:{port}/v1)")
    uvicorn.run(app_, host=host, port=port, log_level="info")


@app.command("estimate")
def estimate_cmd(domain: str = typer.Argument(..., help="the game, e.g. tictactoe"),
                 preset: str = typer.Option("paper", help="paper, demo or tiny"),
                 model: str | None = typer.Option(None, help="litellm model string for every role not overridden"),
                 episode_steps: float | None = typer.Option(None, help="mean learner steps per game (default: "
                                                                       "measured from random play)"),
                 as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Expected LLM calls, tokens and cost per role of a run with these settings, before running it."""
    from pydantic import ValidationError

    from uri_core.estimate import Assumptions, estimate
    from uri_core.settings import load_settings, preset_for

    game = _load_domain(domain)
    try:
        settings = load_settings(preset=preset_for(domain, preset), model=model)
    except ValidationError as err:
        fail(one_line(err))
    result = estimate(settings, game, Assumptions(episode_steps=episode_steps))
    out = result.model_dump()
    if not as_json:
        out.pop("assumptions")
        out["roles"] = [{**r, "cost_usd": "unknown" if r["cost_usd"] is None else r["cost_usd"]}
                        for r in out["roles"]]
        if out["total_cost_usd"] is None:
            out["total_cost_usd"] = "unknown (litellm has no price for a model)"
    emit(out, as_json, f"uri estimate {domain} --preset {preset}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
