"""Workspaces that stay true, run for real (in process, on an isolated Prefect database): two books never mix,
an edited book is read again, a deleted output is recomputed and only what a change touches runs again."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from helpers import ledger

from flows import caching
from flows.preflight import settings_for
from uri_core.domain import load_domain
from uri_core.store import Store, WorkspaceError
from uri_core.workspace import start_fresh

pytestmark = pytest.mark.slow

# the reruns play one exact opponent and no LLM matches: an evaluation setting changed on purpose
SHORT_EVALUATION = {"evaluate": {"opponents": ["random"], "behaviour_games": 0}}


def first_half_of_the_game_book(path: Path) -> Path:
    paragraphs = load_domain("tictactoe").book_path().read_text().split("\n\n")
    path.write_text("\n\n".join(paragraphs[: len(paragraphs) // 2]) + "\n")
    return path


def understand(workspace: Path | None, book: Path | None = None) -> dict[str, Any]:
    from flows.understand import understand_flow

    return understand_flow("tictactoe", preset="tiny", workspace=str(workspace) if workspace else None,
                           book=str(book) if book else None)


def assert_holds_only(workspace: Path, book_name: str) -> None:
    """Every paragraph, piece and traced source of the workspace is of `book_name`."""
    store = Store(workspace)
    segments = store.segments()
    assert segments and {s.book for s in segments} == {book_name}
    pieces = store.knowledge()
    assert pieces
    for piece in pieces:
        assert {s.book for s in store.trace(piece.id)[1]} == {book_name}, piece.id
    assert json.loads((workspace / "workspace.json").read_text())["book"].endswith(book_name)


def test_two_books_never_share_a_workspace(prefect_harness: None, clean_env: Path, tmp_path: Path) -> None:
    mine = first_half_of_the_game_book(tmp_path / "mybook.md")
    # the scenario: the demo's book, then `uri run tictactoe --book mybook.md`, both default workspaces
    understand(None)
    understand(None, mine)
    own_ws = settings_for("tictactoe", "tiny").workspace
    my_ws = settings_for("tictactoe", "tiny", book=str(mine)).workspace
    assert own_ws != my_ws and own_ws.parent == my_ws.parent == (clean_env / "runs").resolve()
    assert_holds_only(own_ws, "tictactoe.md")
    assert_holds_only(my_ws, "mybook.md")

    # one named workspace: the other book is refused, and replaces the first once started fresh
    named = tmp_path / "named"
    understand(named)
    with pytest.raises(WorkspaceError, match="holds the book"):
        understand(named, mine)
    assert_holds_only(named, "tictactoe.md")
    start_fresh(named)
    understand(named, mine)
    assert_holds_only(named, "mybook.md")


def test_a_book_edited_in_place_is_read_again(prefect_harness: None, clean_env: Path, tmp_path: Path) -> None:
    book = first_half_of_the_game_book(tmp_path / "mybook.md")
    ws = tmp_path / "ws"
    understand(ws, book)
    added = "Whenever the centre is taken, answer in a corner."
    book.write_text(book.read_text() + f"\n{added}\n")
    with pytest.raises(WorkspaceError, match="holds the book"):
        understand(ws, book)
    start_fresh(ws)  # what `--fresh` does; the cached ingest of the old text stays in prefect/
    understand(ws, book)
    assert added in [s.text for s in Store(ws).segments()]


@pytest.fixture
def run_copy(tiny_run: dict[str, Any], tmp_path: Path) -> Path:
    """A copy of the session's tiny run workspace, to change and re-run."""
    assert tiny_run["returncode"] == 0, tiny_run["stderr"][-4000:]
    return Path(shutil.copytree(tiny_run["workspace"], tmp_path / "ws"))


def rerun(workspace: Path) -> dict[str, Any]:
    from flows.pipeline import run

    return run("tictactoe", preset="tiny", workspace=str(workspace), overrides=SHORT_EVALUATION)


def llm_traffic(workspace: Path) -> dict[str, tuple[float, float]]:
    """(calls sent, cache hits) per LLM stage: a task that runs again hits the LLM cache at least."""
    return {stage: (ledger(workspace, stage)["calls"], ledger(workspace, stage)["cache_hits"])
            for stage in ("understand", "rehearse")}


def checkpoints(workspace: Path) -> dict[str, float]:
    return {str(p.relative_to(workspace)): p.stat().st_mtime_ns for p in workspace.glob("models/*/*")}


def test_a_changed_evaluation_setting_reruns_nothing_before_it(prefect_harness: None, clean_env: Path,
                                                                run_copy: Path) -> None:
    traffic, trained = llm_traffic(run_copy), checkpoints(run_copy)
    summary = rerun(run_copy)
    assert llm_traffic(run_copy) == traffic  # no understanding or rehearsal task ran again
    assert checkpoints(run_copy) == trained  # no training
    assert {r["opponent"] for r in summary["evaluation"]} == {"random"}
    introspected = json.loads((run_copy / "reports" / "introspect.json").read_text())
    assert all(not Path(p).is_absolute() and (run_copy / p).is_file() for p in introspected["checkpoints"])


def test_deleted_checkpoints_are_trained_again_and_nothing_else(prefect_harness: None, clean_env: Path,
                                                                run_copy: Path) -> None:
    rerun(run_copy)  # the short evaluation's run, so that only the deletion differs below
    traffic, trained = llm_traffic(run_copy), checkpoints(run_copy)
    shutil.rmtree(run_copy / "models")
    summary = rerun(run_copy)
    assert llm_traffic(run_copy) == traffic
    assert checkpoints(run_copy).keys() == trained.keys()  # the same checkpoints, written again
    assert summary["evaluation"] and summary["stages"]["introspect"]["steps"] == 200


def test_a_changed_stage_module_reruns_that_stage(prefect_harness: None, clean_env: Path, run_copy: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    rerun(run_copy)
    (calls_u, hits_u), (calls_r, hits_r) = llm_traffic(run_copy).values()
    trained = checkpoints(run_copy)
    real = caching.code_version
    monkeypatch.setattr(caching, "code_version",
                        lambda stage, domain: real(stage, domain) + ("+edit" if stage == "rehearse" else ""))
    rerun(run_copy)
    traffic = llm_traffic(run_copy)
    assert traffic["understand"] == (calls_u, hits_u)  # understanding untouched
    assert traffic["rehearse"][1] > hits_r  # the rollouts ran again...
    assert traffic["rehearse"][0] == calls_r  # ...answered from the LLM cache: the prompts did not change
    assert checkpoints(run_copy) == trained  # the same imaginary data: nothing to train again


def test_a_failed_flow_prints_one_line_and_its_log(prefect_harness: None, clean_env: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from flows.cli import app

    ws = tmp_path / "empty"
    result = CliRunner().invoke(app, ["introspect", "tictactoe", "--preset", "tiny", "--workspace", str(ws)])
    assert result.exit_code == 1
    # Prefect's own progress lines reach stderr too when its logging is first set up inside this runner
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith("error: no imaginary data in"), result.stderr
    assert "Traceback" not in result.stderr
    log = Path(errors[0].rsplit("(log: ", 1)[1].rstrip(")"))
    assert log.parent == ws.resolve() / "logs" and log.name.startswith("introspect-")
    text = log.read_text()
    assert "Traceback" in text and "DatasetError" in text


def test_a_rehearsal_that_imagined_nothing_says_so_before_training(prefect_harness: None, clean_env: Path,
                                                                  tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from flows.cli import app
    from uri_core.rehearse.dataset import write_batch

    ws = tmp_path / "nothing"
    write_batch(ws / "datasets" / "imaginary", 0, [])     # every trajectory ended at its first step
    result = CliRunner().invoke(app, ["introspect", "tictactoe", "--preset", "tiny", "--workspace", str(ws)])
    assert result.exit_code == 1
    assert "no transitions in" in result.stderr and "answers were never valid" in result.stderr, result.stderr
    assert not (ws / "models").exists()


def test_only_transient_faults_are_retried_in_a_flow(prefect_harness: None, clean_env: Path, tmp_path: Path) -> None:
    from prefect import flow, task

    from uri_core.settings import Settings
    from uri_core.understand.ingest import BookError

    tries = {"bad book": 0, "dropped connection": 0}

    @task
    def read_bad_book(name: str) -> None:
        tries[name] += 1
        raise BookError("mybook.md: the file is empty")

    @task
    def call_flaky_service(name: str) -> str:
        tries[name] += 1
        if tries[name] <= caching.TASK_RETRIES:
            raise ConnectionResetError("connection reset by peer")
        return "answered"

    settings = Settings(home=tmp_path / "ws")

    @flow
    def job() -> str:
        with pytest.raises(BookError):
            caching.cached(read_bad_book, settings, "ingest")("bad book")
        return caching.cached(call_flaky_service, settings, "ingest")("dropped connection")

    assert job() == "answered"
    assert tries == {"bad book": 1, "dropped connection": caching.TASK_RETRIES + 1}
