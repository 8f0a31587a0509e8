"""The simulated provider as an OpenAI-compatible HTTP endpoint (`uri sim-server`).

Routes: POST /v1/chat/completions, POST /v1/embeddings (the local embedding model), GET /v1/models.
The answers are SimEngine's, so a client pointed here with model `openai/<name>` and
api_base `http://127.0.0.1:<port>/v1` gets what the in-process `sim/<domain>` provider gives.
Faults come from the engine's settings (SimSettings): 500s, 429s with Retry-After, stalls past the
client's timeout, truncated JSON answers and connections dropped mid-answer; a 401 when an API key
is required and a wrong one is given. The server binds loopback addresses only.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import logging
import socket
import threading
import time
import uuid
from collections import Counter
from collections.abc import Awaitable, Callable
from typing import Any

from uri_core.sim.engine import SimEngine
from uri_core.sim.request import count_tokens

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]

MAX_BODY = 16 * 1024 * 1024
_INCOMPLETE = "ASGI callable returned without completing response."


def check_loopback(host: str) -> None:
    """Refuse any address but a loopback one: the simulator is for this machine only."""
    if host == "localhost":
        return
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        raise ValueError(f"sim-server binds loopback addresses only (127.0.0.1, ::1, localhost), not {host!r}")


class HTTPError(Exception):
    def __init__(self, status: int, message: str, code: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status, self.code, self.headers = status, code, headers or {}


class SimApp:
    """A plain ASGI application around a SimEngine. `stats` counts requests, faults and answers."""

    def __init__(self, engine: SimEngine, domain: str, api_key: str | None = None) -> None:
        self.engine = engine
        self.domain = domain
        self._api_key = api_key
        self.stats: Counter[str] = Counter()
        self._embedder: Any = None

    @property
    def model_id(self) -> str:
        return f"sim-{self.domain}"

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "lifespan":
            await _lifespan(receive, send)
            return
        if scope["type"] != "http":
            return
        method, path = scope["method"], scope["path"].rstrip("/")
        self.stats["requests"] += 1
        try:
            self._authorise(scope)
            if method == "GET" and path == "/v1/models":
                await _send_json(send, 200, {"object": "list", "data": [
                    {"id": self.model_id, "object": "model", "created": 0, "owned_by": "uri"}]})
            elif method == "POST" and path in ("/v1/chat/completions", "/v1/embeddings"):
                body = await _read_json(receive)
                fault = await self._inject(send)
                if fault == "drop":
                    return  # returning before the body is complete makes uvicorn close the connection
                if path == "/v1/chat/completions":
                    await _send_json(send, 200, self._chat(body, truncate=fault == "malformed"))
                else:
                    await _send_json(send, 200, await self._embeddings(body))
                self.stats["answered"] += 1
            else:
                raise HTTPError(404, f"no route {method} {scope['path']}", "not_found")
        except HTTPError as err:
            self.stats[f"http_{err.status}"] += 1
            await _send_json(send, err.status, {"error": {"message": str(err), "type": "invalid_request_error"
                                                          if err.status < 500 else "server_error",
                                                          "code": err.code}}, err.headers)

    def _authorise(self, scope: Scope) -> None:
        if self._api_key is None:
            return
        given = dict(scope["headers"]).get(b"authorization", b"").decode("latin-1")
        if not hmac.compare_digest(given.encode(), f"Bearer {self._api_key}".encode()):
            raise HTTPError(401, "invalid API key for the simulated provider", "invalid_api_key")

    async def _inject(self, send: Send) -> str | None:
        """Draw and apply this call's fault: raise it as an HTTP error, or return it (drop, malformed)."""
        sim = self.engine.sim
        if sim.latency_s:
            await asyncio.sleep(sim.latency_s)
        fault = self.engine.draw_fault()
        if fault is None:
            return None
        self.stats[f"fault_{fault}"] += 1
        if fault == "error":
            raise HTTPError(500, "simulated provider fault", "server_error")
        if fault == "rate_limit":
            raise HTTPError(429, "simulated rate limit", "rate_limit_exceeded",
                            {"retry-after": f"{sim.retry_after_s:g}"})
        if fault == "stall":
            await asyncio.sleep(sim.stall_s)
            raise HTTPError(504, "simulated stall", "timeout")
        if fault == "drop":
            await send({"type": "http.response.start", "status": 200,
                        "headers": [(b"content-type", b"application/json"), (b"content-length", b"1000")]})
            await send({"type": "http.response.body", "body": b'{"id": "chatcmpl-', "more_body": True})
        return fault

    def _chat(self, body: dict[str, Any], truncate: bool = False) -> dict[str, Any]:
        messages = body.get("messages")
        if not isinstance(messages, list) or not all(isinstance(m, dict) for m in messages):
            raise HTTPError(400, "'messages' must be a list of message objects", "invalid_messages")
        if body.get("stream"):
            raise HTTPError(400, "streaming is not supported by the simulated provider", "unsupported")
        seed = body.get("seed")
        try:
            max_tokens = body.get("max_tokens")
            written = self.engine.written(self.domain, messages, seed if isinstance(seed, int) else None,
                                          max_tokens if isinstance(max_tokens, int) else None)
        except (ValueError, KeyError) as err:
            raise HTTPError(400, str(err), "invalid_request") from err
        content, finish = written.text, written.finish_reason
        if truncate:
            content = self.engine.truncate(content)
        prompt = sum(count_tokens(str(m.get("content", ""))) for m in messages)
        completion = max_tokens if finish == "length" else count_tokens(content)
        return {"id": f"chatcmpl-{uuid.uuid4().hex[:24]}", "object": "chat.completion", "created": int(time.time()),
                "model": str(body.get("model") or self.model_id),
                "choices": [{"index": 0, "finish_reason": finish, "logprobs": None,
                             "message": {"role": "assistant", "content": content}}],
                "usage": {"prompt_tokens": prompt, "completion_tokens": completion,
                          "total_tokens": prompt + completion}}

    async def _embeddings(self, body: dict[str, Any]) -> dict[str, Any]:
        texts = body.get("input")
        if isinstance(texts, str):
            texts = [texts]
        if not isinstance(texts, list) or not texts or not all(isinstance(t, str) for t in texts):
            raise HTTPError(400, "'input' must be a string or a non-empty list of strings", "invalid_input")
        if self._embedder is None:
            from uri_core.embed import Embedder
            self._embedder = Embedder()
        vectors = await asyncio.to_thread(self._embedder.embed, texts)
        tokens = sum(count_tokens(t) for t in texts)
        return {"object": "list", "model": str(body.get("model") or self._embedder.model),
                "data": [{"object": "embedding", "index": i, "embedding": v.tolist()} for i, v in enumerate(vectors)],
                "usage": {"prompt_tokens": tokens, "total_tokens": tokens}}


async def _lifespan(receive: Receive, send: Send) -> None:
    while True:
        message = await receive()
        if message["type"] == "lifespan.startup":
            await send({"type": "lifespan.startup.complete"})
        elif message["type"] == "lifespan.shutdown":
            await send({"type": "lifespan.shutdown.complete"})
            return


async def _read_json(receive: Receive) -> dict[str, Any]:
    chunks, size = [], 0
    while True:
        message = await receive()
        chunk = message.get("body", b"")
        size += len(chunk)
        if size > MAX_BODY:
            raise HTTPError(413, f"request body over {MAX_BODY} bytes", "too_large")
        chunks.append(chunk)
        if not message.get("more_body"):
            break
    try:
        body = json.loads(b"".join(chunks) or b"null")
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise HTTPError(400, f"request body is not JSON: {err}", "invalid_json") from err
    if not isinstance(body, dict):
        raise HTTPError(400, "request body must be a JSON object", "invalid_json")
    return body


async def _send_json(send: Send, status: int, obj: Any, headers: dict[str, str] | None = None) -> None:
    data = json.dumps(obj, ensure_ascii=False).encode()
    raw = [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]
    raw += [(k.encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": data})


class _QuietDrops(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return record.getMessage() != _INCOMPLETE


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class SimServer:
    """uvicorn serving a SimApp: `serve()` blocks (the CLI), `start()`/`stop()` run it on a thread (tests)."""

    def __init__(self, app: SimApp, host: str = "127.0.0.1", port: int = 0, log_level: str = "warning") -> None:
        import uvicorn

        check_loopback(host)
        self.app, self.host = app, host
        self.port = port or free_port(host)
        logging.getLogger("uvicorn.error").addFilter(_QuietDrops())
        self._server = uvicorn.Server(uvicorn.Config(app, host=host, port=self.port, log_level=log_level,
                                                     access_log=False, lifespan="on"))
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/v1"

    def serve(self) -> None:
        self._server.run()

    def start(self, timeout_s: float = 10.0) -> SimServer:
        self._thread = threading.Thread(target=self._server.run, name="uri-sim-server", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError(f"sim-server did not start on {self.host}:{self.port}")
            time.sleep(0.02)
        return self

    def stop(self) -> None:
        self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10)

    def __enter__(self) -> SimServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
