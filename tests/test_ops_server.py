"""A real Prefect server on loopback: deploy from deployments/prefect.yaml, run through a process worker and
through `uri serve`, then check what the UI shows through the client API. Also the cross-process LLM limit."""

from __future__ import annotations

import asyncio
import os
import re
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from uuid import UUID

import pytest
from helpers import BIN, ROOT, prefect_server, start, stop

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    with prefect_server(tmp_path_factory.mktemp("prefect")) as found:
        yield found


@contextmanager
def _client_settings(url: str) -> Iterator[None]:
    """PREFECT_API_URL for this process, every thread included (the gateway's loop runs on its own). The events
    this process sent there are delivered before the server goes: left queued, the session's last Prefect
    harness spent 340 s at its teardown trying to deliver them to the stopped server."""
    from prefect.context import refresh_global_settings_context
    from prefect.events.worker import EventsWorker

    old = os.environ.get("PREFECT_API_URL")
    os.environ["PREFECT_API_URL"] = url
    refresh_global_settings_context()
    try:
        yield
    finally:
        EventsWorker.drain_all(timeout=30)
        if old is None:
            os.environ.pop("PREFECT_API_URL", None)
        else:
            os.environ["PREFECT_API_URL"] = old
        refresh_global_settings_context()


async def _trigger(deployment: str, parameters: dict) -> UUID:
    from prefect import get_client

    async with get_client() as client:
        dep = await client.read_deployment_by_name(deployment)
        run = await client.create_flow_run_from_deployment(dep.id, parameters=parameters)
        return run.id


async def _wait(run_id: UUID, timeout_s: float, procs: list[subprocess.Popen], logs: list[Path]):
    from prefect import get_client

    deadline = time.monotonic() + timeout_s
    async with get_client() as client:
        while time.monotonic() < deadline:
            run = await client.read_flow_run(run_id)
            if run.state is not None and run.state.is_final():
                return run
            for proc, log in zip(procs, logs, strict=True):
                assert proc.poll() is None, f"{proc.args} exited:\n{log.read_text()[-3000:]}"
            await asyncio.sleep(2)
    raise TimeoutError(f"flow run {run_id} not finished in {timeout_s}s:\n{logs[0].read_text()[-3000:]}")


async def _delete_deployments() -> None:
    from prefect import get_client

    async with get_client() as client:
        for dep in await client.read_deployments():
            await client.delete_deployment(dep.id)


async def _what_the_ui_shows(run_id: UUID):
    from prefect import get_client
    from prefect.client.schemas.filters import (
        ArtifactFilter,
        ArtifactFilterFlowRunId,
        FlowRunFilter,
        FlowRunFilterId,
        LogFilter,
        LogFilterFlowRunId,
    )

    async with get_client() as client:
        tasks: list = []
        while True:  # the server pages at 200
            page = await client.read_task_runs(flow_run_filter=FlowRunFilter(id=FlowRunFilterId(any_=[run_id])),
                                               limit=200, offset=len(tasks))
            tasks += page
            if len(page) < 200:
                break
        artifacts = await client.read_artifacts(
            artifact_filter=ArtifactFilter(flow_run_id=ArtifactFilterFlowRunId(any_=[run_id])))
        logs: list = []
        while True:
            page = await client.read_logs(log_filter=LogFilter(flow_run_id=LogFilterFlowRunId(any_=[run_id])),
                                          limit=200, offset=len(logs))
            logs += page
            if len(page) < 200:
                break
    return tasks, artifacts, logs


def test_deploy_run_through_a_worker_and_see_it_in_the_ui(server, tmp_path: Path) -> None:
    url, env = server
    for cmd in (["work-pool", "create", "uri-process", "--type", "process"],
                ["--no-prompt", "deploy", "--all", "--prefect-file", "deployments/prefect.yaml"]):
        done = subprocess.run([str(BIN / "prefect"), *cmd], env=env, cwd=ROOT, capture_output=True, text=True,
                              timeout=180)
        assert done.returncode == 0, done.stdout + done.stderr
    worker_log = tmp_path / "worker.log"
    worker = start([str(BIN / "prefect"), "worker", "start", "--pool", "uri-process"], env, worker_log)
    try:
        with _client_settings(url):
            workspace = tmp_path / "ws"
            run_id = asyncio.run(_trigger("pipeline/uri-pipeline", {"preset": "tiny", "workspace": str(workspace)}))
            run = asyncio.run(_wait(run_id, 420, [worker], [worker_log]))
            assert run.state.is_completed(), f"{run.state}\n{worker_log.read_text()[-4000:]}"
            assert run.name == "tictactoe pipeline (tiny)"
            tasks, artifacts, logs = asyncio.run(_what_the_ui_shows(run_id))
    finally:
        stop(worker)

    names = {t.name for t in tasks}
    for pattern in (r"ingest .*book", r"extract policy \d+-\d+", r"scope policy \(\d+ pieces\)",
                    r"rollout batch 0 \(0-3\)", r"rollout batch 1 \(4-7\)", r"fit uncertainty ensemble",
                    r"train CIQL \(200 steps\)", r"evaluate .* vs "):
        assert any(re.fullmatch(pattern, n) or re.match(pattern, n) for n in names), (pattern, sorted(names))
    assert not [n for n in names if re.fullmatch(r"\w+_task-\w+", n)], "a task run kept Prefect's default name"
    assert all(t.state.is_completed() for t in tasks)

    by_key = {a.key: a for a in artifacts}
    progress = by_key["rehearse-progress"]
    assert progress.type == "progress" and float(progress.data) == 100.0
    for key in ("understand-llm-usage", "rehearse-llm-usage", "rehearse-dataset", "understand-rounds",
                "introspect-summary", "evaluation", "pipeline-stages"):
        assert by_key[key].type == "markdown", key
        assert "|---|" in by_key[key].data, key
    usage = by_key["rehearse-llm-usage"].data
    for column in ("calls", "cache_hits", "reasks", "failures", "prompt_tokens", "cost"):
        assert column in usage
    assert re.search(r"\| rehearse \| policy \| sim/tictactoe \| [1-9]", usage)
    assert "random" in by_key["evaluation"].data.lower() or "opponent" in by_key["evaluation"].data
    assert (workspace / "reports" / "summary.json").is_file()
    messages = [entry.message for entry in logs]
    assert any("summary written to" in m for m in messages)


def test_uri_serve_runs_a_triggered_deployment(server, tmp_path: Path) -> None:
    url, env = server
    with _client_settings(url):
        asyncio.run(_delete_deployments())  # a pool's deployment of the same name would keep its pull steps
    workspace = tmp_path / "ws"
    serve_log = tmp_path / "serve.log"
    served = start([str(BIN / "uri"), "serve", "--preset", "tiny", "--workspace", str(workspace), "--no-schedules"],
                   env, serve_log)
    try:
        with _client_settings(url):
            deadline = time.monotonic() + 120
            while True:  # serve registers its deployments, then polls for runs
                try:
                    run_id = asyncio.run(_trigger("understand/uri-understand", {}))
                    break
                except Exception:
                    assert served.poll() is None, serve_log.read_text()[-3000:]
                    assert time.monotonic() < deadline, serve_log.read_text()[-3000:]
                    time.sleep(1)
            run = asyncio.run(_wait(run_id, 300, [served], [serve_log]))
            assert run.state.is_completed(), f"{run.state}\n{serve_log.read_text()[-4000:]}"
            assert run.parameters["preset"] == "tiny"
            tasks, artifacts, _ = asyncio.run(_what_the_ui_shows(run_id))
    finally:
        stop(served)
    assert any(t.name.startswith("extract ") for t in tasks)
    assert "understand-llm-usage" in {a.key for a in artifacts}
    assert (workspace / "reports" / "understand.json").is_file()


def test_gateway_takes_the_prefect_global_concurrency_limit(server, make_gateway) -> None:
    """Limit 1 on the server: four calls of 0.3 s each, allowed 8 at once in-process, take at least 1.2 s."""
    from conftest import EchoAnswer, prompt
    from prefect import get_client
    from prefect.client.schemas.actions import GlobalConcurrencyLimitCreate

    from uri_core.errors import ProviderError

    url, _ = server
    with _client_settings(url):
        async def create() -> None:
            async with get_client() as client:
                await client.create_global_concurrency_limit(GlobalConcurrencyLimitCreate(name="uri-llm-test",
                                                                                          limit=1))
        asyncio.run(create())
        gw = make_gateway(concurrency=8, prefect_concurrency_limit="uri-llm-test", sim={"latency_s": 0.3})
        coros = [gw.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)), response_model=EchoAnswer)
                 for i in range(4)]
        started = time.monotonic()
        assert all(a.valid for a in gw.gather(coros))
        assert time.monotonic() - started >= 1.2

        missing = make_gateway("ws2", prefect_concurrency_limit="no-such-limit")
        with pytest.raises(ProviderError, match="no-such-limit.*prefect gcl create no-such-limit"):
            missing.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer)
