"""The local llama.cpp model as an OpenAI-compatible endpoint on loopback (`uri local-server`).

Routes: POST /v1/chat/completions (non-streaming; response_format with a JSON schema is enforced by
llama.cpp's grammar) and GET /v1/models. Use it as model `openai/<name>` with api_base
`http://127.0.0.1:<port>/v1`.
"""

from __future__ import annotations

import asyncio
import json
import time
import uuid
from collections.abc import Awaitable, Callable
from typing import Any

from litellm.llms.custom_llm import CustomLLMError

from uri_core.llm import local

Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]
MAX_BODY = 16 * 1024 * 1024
PARAMS = ("temperature", "max_tokens", "seed", "response_format")


async def _send_json(send: Send, status: int, body: dict[str, Any]) -> None:
    data = json.dumps(body).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]})
    await send({"type": "http.response.body", "body": data})


def _error(message: str, code: str) -> dict[str, Any]:
    return {"error": {"message": message, "type": "invalid_request_error", "code": code}}


class LocalApp:
    """A plain ASGI app serving one local model under the id `name`."""

    def __init__(self, model: str, name: str | None = None) -> None:
        self.model = model.removeprefix(local.PREFIX)
        self.name = name or local.model_path(self.model).stem
        local.load(self.model)  # fail at start, not on the first request

    async def __call__(self, scope: dict[str, Any], receive: Receive, send: Send) -> None:
        if scope["type"] == "lifespan":
            while (await receive())["type"] != "lifespan.shutdown":
                await send({"type": "lifespan.startup.complete"})
            await send({"type": "lifespan.shutdown.complete"})
            return
        if scope["type"] != "http":
            return
        method, path = scope["method"], scope["path"].rstrip("/")
        if method == "GET" and path == "/v1/models":
            await _send_json(send, 200, {"object": "list", "data": [
                {"id": self.name, "object": "model", "created": 0, "owned_by": "uri-local"}]})
        elif method == "POST" and path == "/v1/chat/completions":
            status, body = await self._chat(await _read_body(receive))
            await _send_json(send, status, body)
        else:
            await _send_json(send, 404, _error(f"no route {method} {path}", "not_found"))

    async def _chat(self, raw: bytes) -> tuple[int, dict[str, Any]]:
        try:
            request = json.loads(raw or b"{}")
        except json.JSONDecodeError as err:
            return 400, _error(f"the body is not JSON: {err.msg}", "invalid_json")
        messages = request.get("messages") if isinstance(request, dict) else None
        if not isinstance(messages, list) or not messages:
            return 400, _error("'messages' must be a non-empty list", "invalid_messages")
        if request.get("stream"):
            return 400, _error("streaming is not supported by uri local-server", "stream_unsupported")
        params = {k: request[k] for k in PARAMS if request.get(k) is not None}
        try:
            out = await asyncio.to_thread(local.chat, self.model, messages, params)
        except CustomLLMError as err:
            return err.status_code, _error(str(err.message), "context_length_exceeded")
        if local.grammar_format(params.get("response_format")):
            for choice in out["choices"]:
                choice["message"]["content"] = local.strict_json(choice["message"].get("content") or "")
        return 200, {"id": f"chatcmpl-{uuid.uuid4().hex[:12]}", "object": "chat.completion",
                     "created": int(time.time()), "model": self.name, "choices": out["choices"],
                     "usage": out.get("usage") or {}}


async def _read_body(receive: Receive) -> bytes:
    body = b""
    while True:
        message = await receive()
        body += message.get("body", b"")
        if len(body) > MAX_BODY:
            return b""
        if not message.get("more_body"):
            return body
