"""Shared fixtures. `EchoResponder` stands in for a game's simulated answers in the foundation's tests."""

from __future__ import annotations

import importlib.util
import logging
import os
import random
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel

from uri_core.llm.gateway import Gateway
from uri_core.settings import Settings, SimSettings
from uri_core.sim.engine import SimEngine
from uri_core.sim.request import SimRequest


def _keep_absl_off_pytest_capture() -> None:
    """gfootball imports absl, whose log handler keeps the sys.stderr of import time: under pytest, pytest's
    capture file. Prefect's logging setup (dictConfig) closes every existing handler, and absl's close()
    closes that file unless it is a standard stream, which breaks pytest's capture for the rest of the run.
    Pointing the handler at the real stderr (never closed) avoids it; outside tests the stream is the
    real stderr already."""
    try:
        import absl.logging
    except ImportError:
        return
    absl.logging.get_absl_handler().python_handler.stream = sys.__stderr__


_keep_absl_off_pytest_capture()


def require_installed(modules: tuple[str, ...], what: str, setup: str) -> None:
    """At a test module's top: skip it when one of `modules` is missing, except under CI (CI=true), where a
    missing dependency is an error that names the make target installing it."""
    if all(importlib.util.find_spec(m) is not None for m in modules):
        return
    if os.environ.get("CI", "").lower() in ("1", "true"):
        raise RuntimeError(f"{what} is not installed: run `make {setup}`")
    pytest.skip(f"{what} is not installed (make {setup})", allow_module_level=True)


@pytest.fixture(autouse=True)
def _no_log_handler_left_on_a_closed_stream():
    """A CLI test runs flows in process under typer's CliRunner, whose stderr is closed afterwards; Prefect's
    console handlers created meanwhile keep it, and the next in-process flow's logging then fails. After
    each test, a handler left on a closed stream is pointed back at the current stderr."""
    yield
    loggers = [logging.getLogger(), *(lg for lg in logging.Logger.manager.loggerDict.values()
                                      if isinstance(lg, logging.Logger))]
    for logger in loggers:
        for handler in logger.handlers:
            stream = getattr(handler, "stream", None)
            if isinstance(handler, logging.StreamHandler) and stream is not None and getattr(stream, "closed", False):
                handler.stream = sys.stderr  # not setStream(): it would flush the closed stream first
                console = getattr(handler, "console", None)  # Prefect's handler prints through a rich Console
                if console is not None:
                    console.file = sys.stderr


class EchoAnswer(BaseModel):
    value: int
    role: str
    attempt: int = 0
    feedback: str | None = None
    echo: str | None = None
    dynamics_error_rate: float | None = None


class EchoResponder:
    """Answers from the prompt alone: a seeded number, the role, the re-ask it saw, the <echo> section, and
    the simulator's dynamics error rate (so a test sees which settings answered).

    A prompt with an <incomplete> section gets an answer missing `value` until it has been re-asked.
    """

    def respond(self, request: SimRequest, rng: random.Random, sim: SimSettings) -> dict[str, Any]:
        answer: dict[str, Any] = {"value": rng.randint(0, 10**9), "role": request.role, "attempt": request.attempt,
                                  "feedback": request.feedback, "echo": request.sections.get("echo"),
                                  "dynamics_error_rate": sim.dynamics_error_rate}
        if "incomplete" in request.sections and request.feedback is None:
            del answer["value"]
        return answer


def prompt(role: str = "policy", **sections: str) -> list[dict[str, str]]:
    body = "\n\n".join(f"<{tag}>\n{text}\n</{tag}>" for tag, text in sections.items())
    return [{"role": "system", "content": "You answer in pure JSON only."},
            {"role": "user", "content": f"# Task: {role}\n\n{body}"}]


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """No URI_* variable and no uri.toml leaks in: the working directory is an empty temporary folder."""
    import os

    for key in list(os.environ):
        if key.startswith("URI_"):
            monkeypatch.delenv(key)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return cwd


@pytest.fixture
def echo_sim(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every simulated domain answers with EchoResponder."""
    monkeypatch.setattr(SimEngine, "responder", lambda self, domain: EchoResponder())


@pytest.fixture
def make_gateway(clean_env: Path, echo_sim: None, tmp_path: Path) -> Callable[..., Gateway]:
    """make_gateway(name="ws", **settings) -> a Gateway on sim/toy with its workspace under tmp_path."""

    def make(name: str = "ws", **overrides: Any) -> Gateway:
        overrides.setdefault("backoff_base_s", 0.01)
        return Gateway(Settings(home=tmp_path / name, **overrides), "toy")

    return make


@pytest.fixture(scope="session")
def prefect_harness(tmp_path_factory: pytest.TempPathFactory):
    """One isolated Prefect database for the session, with task results stored under a temporary folder."""
    from prefect.testing.utilities import prefect_test_harness

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PREFECT_LOCAL_STORAGE_PATH", str(tmp_path_factory.mktemp("prefect-storage")))
        with prefect_test_harness(server_startup_timeout=90):
            yield


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One `uri run tictactoe --preset tiny --json` for the session (about 2 minutes on two cores):
    {"workspace", "returncode", "stdout", "stderr"}. Its Prefect database and results are temporary."""
    import os
    import subprocess
    import sys

    root = tmp_path_factory.mktemp("tiny-run")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("URI_", "PREFECT_"))}
    env |= {"PREFECT_HOME": str(root / "prefect-home"), "PREFECT_LOCAL_STORAGE_PATH": str(root / "prefect-storage")}
    workspace = root / "ws"
    uri = Path(sys.executable).with_name("uri")  # the console script (`python -m flows.cli` lacks the stage commands)
    done = subprocess.run([str(uri), "run", "tictactoe", "--preset", "tiny", "--workspace",
                           str(workspace), "--json"], cwd=root, env=env, capture_output=True, text=True, timeout=900)
    return {"workspace": workspace, "returncode": done.returncode, "stdout": done.stdout, "stderr": done.stderr}


@pytest.fixture(scope="session")
def postgres() -> Any:
    """A PostgreSQL server for the session (Debian's binaries, a temporary data directory, loopback, a free
    port), stopped at the end; yields its URL. Skips where PostgreSQL is not installed, except under CI."""
    import shutil
    import tempfile

    from uri_core import postgres_server
    from uri_core.sim.server import free_port

    try:
        postgres_server.bindir()
        import psycopg  # noqa: F401
    except (FileNotFoundError, ImportError) as err:
        if os.environ.get("CI", "").lower() in ("1", "true"):
            raise RuntimeError(f"PostgreSQL for the tests is missing ({err}): run `make setup-postgres`") from err
        pytest.skip(f"PostgreSQL is missing ({err}): make setup-postgres")
    data = Path(tempfile.mkdtemp(prefix="uri-pg-"))  # not under pytest's root-only folders: the server's user reads it
    try:
        with postgres_server.running(data, free_port(), fsync=False) as url:
            yield url
    finally:
        shutil.rmtree(data, ignore_errors=True)


@pytest.fixture
def pg_database(postgres: str, request: pytest.FixtureRequest) -> str:
    """A fresh database on the session's PostgreSQL server, for one test; its URL."""
    import re
    import uuid

    from uri_core.postgres_server import create_database

    name = re.sub(r"\W", "_", request.node.name.lower())[:40] + "_" + uuid.uuid4().hex[:8]
    return create_database(postgres, name)
