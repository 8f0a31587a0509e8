"""Operations without a server: every flow has a deployment, a bad deployments file is named, the quota switch
and the task retries."""

from __future__ import annotations

from pathlib import Path


def test_every_flow_has_a_deployment_with_the_run_parameters() -> None:
    from flows.serve import runner_deployments

    deps = runner_deployments({"preset": "tiny", "workspace": "/tmp/ws"})
    assert {d.flow_name for d in deps} == {"pipeline", "understand", "rehearse", "introspect", "evaluate"}
    for d in deps:
        assert set(d.parameters) == {"domain", "preset", "model", "workspace"}
        assert d.parameters["preset"] == "tiny" and d.parameters["workspace"] == "/tmp/ws"
    crons = [s.schedule.cron for d in deps for s in d.schedules]
    assert crons == ["0 3 * * *"]
    assert not any(d.schedules for d in runner_deployments(schedules=False))


def test_bad_deployments_file_and_parameter_are_named(tmp_path: Path) -> None:
    import pytest

    from flows.serve import DeploymentsError, runner_deployments

    with pytest.raises(DeploymentsError, match="unknown deployment parameter.*colour"):
        runner_deployments({"colour": "red"})
    bad = tmp_path / "prefect.yaml"
    bad.write_text("deployments:\n  - name: x\n    entrypoint: flows/pipeline.py:no_such_flow\n")
    with pytest.raises(DeploymentsError, match="no_such_flow"):
        runner_deployments(path=bad)
    with pytest.raises(DeploymentsError, match="no deployments file"):
        runner_deployments(path=tmp_path / "missing.yaml")


def test_quota_is_only_the_in_process_bound_without_a_server(make_gateway) -> None:
    """A named limit with no Prefect server configured (ephemeral mode) must not block or fail a call."""
    from conftest import EchoAnswer, prompt

    from uri_core.llm.gateway import prefect_api_url

    assert prefect_api_url() is None
    gw = make_gateway(prefect_concurrency_limit="uri-llm", requests_per_second=50.0)
    answer = gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer)
    assert answer.valid


def test_task_retries_only_transient_trouble() -> None:
    import litellm
    from prefect.states import Failed

    from flows.caching import worth_retrying
    from uri_core.domain import IllegalAction
    from uri_core.errors import InvalidAnswerError, MissingCredentialsError, ProviderError
    from uri_core.llm.gateway import AuthenticationFailed
    from uri_core.understand.ingest import BookError

    def retried(err: Exception) -> bool:
        return worth_retrying(None, None, Failed(data=err))

    def raised_from(err: Exception, cause: Exception) -> Exception:
        err.__cause__ = cause
        return err

    transient = raised_from(ProviderError("APIConnectionError from openai/x after 6 tries"),
                            litellm.APIConnectionError(message="reset", llm_provider="openai", model="x"))
    assert retried(transient)
    assert retried(ConnectionResetError("reset by peer")) and retried(TimeoutError()) and retried(OSError("disk"))

    assert not retried(AuthenticationFailed("authentication failed for openai/x"))
    assert not retried(MissingCredentialsError("needs OPENAI_API_KEY"))
    assert not retried(ProviderError("openai/x refused the request: 400"))
    assert not retried(InvalidAnswerError("extract answer still invalid after 3 tries"))
    assert not retried(BookError("book.md: the file is empty"))
    assert not retried(IllegalAction("cell 4 is taken"))
    assert not retried(ValueError("unknown opponent"))
    assert not retried(FileNotFoundError("datasets/imaginary"))
