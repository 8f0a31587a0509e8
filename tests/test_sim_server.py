"""`uri sim-server`: the simulated provider over HTTP, with faults, reached by the gateway as openai/<name>."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from conftest import EchoAnswer, prompt

from uri_core.errors import ProviderError
from uri_core.settings import SimSettings
from uri_core.sim.combined import game_responder
from uri_core.sim.engine import SimEngine
from uri_core.sim.server import SimApp, SimServer

KEY = "sk-test-sim-server-key"


@pytest.fixture
def serve(echo_sim):
    servers = []

    def start(api_key: str | None = KEY, **sim) -> tuple[SimApp, SimServer]:
        app = SimApp(SimEngine(SimSettings(**sim), base_seed=0, responders=game_responder), "toy", api_key=api_key)
        servers.append(SimServer(app).start())
        return app, servers[-1]

    yield start
    for server in servers:
        server.stop()


def _answers(gateway, n: int) -> list[tuple[int, str | None]]:
    answers = gateway.gather(gateway.acomplete(stage="s", role="policy", messages=prompt(echo=str(i)),
                                               response_model=EchoAnswer, seed=i) for i in range(n))
    return [(a.value.value, a.value.echo) for a in answers]


def test_same_answers_at_20_percent_faults_as_at_none(serve, make_gateway, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    clean_app, clean = serve()
    faulty_app, faulty = serve(exception_rate=0.04, rate_limit_rate=0.04, retry_after_s=0.05, stall_rate=0.04,
                               stall_s=2.0, drop_rate=0.04, malformed_rate=0.04)
    common = dict(model="openai/sim-toy", timeout_s=0.5, max_retries=10, max_reasks=6, concurrency=8)
    want = _answers(make_gateway("clean", api_base=clean.url, **common), 60)
    got = _answers(make_gateway("faulty", api_base=faulty.url, **common), 60)
    assert got == want and len(set(want)) == 60
    faults = {k: v for k, v in faulty_app.stats.items() if k.startswith("fault_")}
    assert sum(faults.values()) >= 6, faults
    assert len(faults) >= 4, faults  # most kinds of fault were met (seeded, so the same every run)
    assert not any(k.startswith("fault_") for k in clean_app.stats)
    # in-process sim/toy gives the same answers as the server
    assert _answers(make_gateway("inproc"), 60) == want


def test_a_wrong_key_fails_fast_with_one_request(serve, make_gateway, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-wrong")
    app, server = serve()
    gw = make_gateway(model="openai/sim-toy", api_base=server.url, max_retries=5)
    with pytest.raises(ProviderError, match="authentication failed") as info:
        gw.complete(stage="s", role="policy", messages=prompt(), response_model=EchoAnswer)
    assert "sk-test-wrong" not in str(info.value)
    assert app.stats["requests"] == 1 and app.stats["http_401"] == 1


def test_models_route_and_clear_errors_for_bad_requests(serve):
    app, server = serve()
    auth = {"Authorization": f"Bearer {KEY}"}
    models = httpx.get(f"{server.url}/models", headers=auth).json()
    assert [m["id"] for m in models["data"]] == ["sim-toy"]
    bad = httpx.post(f"{server.url}/chat/completions", headers=auth, content=b"{not json")
    assert bad.status_code == 400 and "not JSON" in bad.json()["error"]["message"]
    no_task = httpx.post(f"{server.url}/chat/completions", headers=auth,
                         json={"model": "x", "messages": [{"role": "user", "content": "hello"}]})
    assert no_task.status_code == 400 and "# Task:" in no_task.json()["error"]["message"]
    assert httpx.get(f"{server.url}/nothing", headers=auth).status_code == 404
    assert httpx.get(f"{server.url}/models").status_code == 401


def test_binds_loopback_only(echo_sim):
    app = SimApp(SimEngine(SimSettings(), responders=game_responder), "toy")
    for host in ("0.0.0.0", "192.168.1.4", "example.org"):
        with pytest.raises(ValueError, match="loopback"):
            SimServer(app, host=host)


@pytest.mark.slow
def test_embeddings_route_serves_the_local_model(serve, clean_env, monkeypatch):
    from uri_core.embed import Embedder

    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    _, server = serve()
    texts = ["take the centre", "block the fork", "take the centre"]
    remote = Embedder("openai/text-embedding-3-small", api_base=server.url).embed(texts)
    local = Embedder().embed(texts)
    assert remote.shape == (3, 384)
    np.testing.assert_allclose(remote, local, atol=1e-5)
