"""The one door through which every LLM call passes.

complete() = cache lookup -> the provider's async completion (litellm's, or the gateway's own simulator
for sim/<domain>; retries with backoff on transient faults, a process-wide concurrency bound and optional
rate limit; an answer cut at its token limit asked once more with twice the room) -> the JSON object found
in the answer parsed into the caller's pydantic model -> the caller's domain check -> a bounded re-ask that
quotes the error. Validated answers are cached; usage is counted per (stage, role, model) in the workspace.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import logging
import random
import re
import threading
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable, Iterator
from dataclasses import dataclass, field
from types import UnionType
from typing import Any, Generic, Literal, TypeVar, Union, get_args, get_origin

import litellm
from pydantic import BaseModel, ValidationError

from uri_core.errors import (
    FORMAT_ERROR,
    AnswerCutError,
    AnswerRejected,
    AuthenticationFailed,
    ContentFilterError,
    InvalidAnswerError,
    LLMError,
    ProviderError,
)
from uri_core.llm.cache import ResponseCache, request_key
from uri_core.llm.context import ContextLengthError, answer_reserve, fit, is_context_error, output_limit
from uri_core.llm.credentials import check_credentials
from uri_core.llm.providers import litellm_reply, register_local_provider, sim_client
from uri_core.settings import SIM_PREFIX, RoleModel, Settings
from uri_core.sim.request import PingAnswer, ping_messages

log = logging.getLogger("uri.llm")
litellm.suppress_debug_info = True
litellm.drop_params = True
litellm.telemetry = False

T = TypeVar("T", bound=BaseModel)

# max_tokens of the second ask when a provider's own default limit cut the answer (none was set)
ROOM_AFTER_CUT = 8192
COMMIT_WINDOW_S = 0.005  # a fresh answer waits this long for others to share its cache transaction
CLAIM_POLL_S = 0.05  # how often a request another process is sending looks for its answer

TRANSIENT = (litellm.Timeout, litellm.RateLimitError, litellm.InternalServerError, litellm.ServiceUnavailableError,
             litellm.APIConnectionError, litellm.BadGatewayError)


@dataclass
class Answer(Generic[T]):
    value: T
    valid: bool
    error: str | None
    attempts: int
    model: str
    extras: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------- one event loop and one limiter per process

class _Limiter:
    """At most `concurrency` calls in flight and, optionally, at most `rps` starts per second."""

    def __init__(self, concurrency: int, rps: float | None) -> None:
        self.concurrency, self.rps = concurrency, rps
        self.sem = asyncio.Semaphore(concurrency)
        self.in_flight = 0
        self.peak = 0
        self._next_start = 0.0
        self._rate_lock = asyncio.Lock()

    async def __aenter__(self) -> None:
        await self.sem.acquire()
        try:
            if self.rps:
                async with self._rate_lock:
                    now = time.monotonic()
                    wait = self._next_start - now
                    self._next_start = max(now, self._next_start) + 1.0 / self.rps
                if wait > 0:
                    await asyncio.sleep(wait)
        except BaseException:
            self.sem.release()
            raise
        self.in_flight += 1
        self.peak = max(self.peak, self.in_flight)

    async def __aexit__(self, *exc: object) -> None:
        self.in_flight -= 1
        self.sem.release()
        await asyncio.sleep(0)  # the caller let in starts its send before this one parses and stores its answer


_loop: asyncio.AbstractEventLoop | None = None
_loop_lock = threading.Lock()
_limiter: _Limiter | None = None


def _background_loop() -> asyncio.AbstractEventLoop:
    global _loop
    with _loop_lock:
        if _loop is None or _loop.is_closed():
            _loop = asyncio.new_event_loop()
            threading.Thread(target=_loop.run_forever, name="uri-llm-loop", daemon=True).start()
        return _loop


def process_limiter(concurrency: int, rps: float | None) -> _Limiter:
    """The limiter every gateway of this process shares (resized when the settings change)."""
    global _limiter
    if _limiter is None or (_limiter.concurrency, _limiter.rps) != (concurrency, rps):
        _limiter = _Limiter(concurrency, rps)
    return _limiter


def prefect_api_url() -> str | None:
    """The Prefect API server this process talks to; None in ephemeral mode (no server to share a limit)."""
    try:
        from prefect.settings import get_current_settings
    except ImportError:
        return None
    url = get_current_settings().api.url
    return str(url) if url else None


@contextlib.asynccontextmanager
async def prefect_quota(settings: Settings) -> AsyncIterator[None]:
    """Around one send: slots of the Prefect global concurrency limit `settings.prefect_concurrency_limit`
    (and of its rate limit `<name>-rate` when requests_per_second is set), so that every process and flow
    run that uses the same server shares one provider quota. Without a server only the in-process bound holds."""
    name = settings.prefect_concurrency_limit
    if not name or prefect_api_url() is None:
        yield
        return
    from prefect.concurrency.asyncio import ConcurrencySlotAcquisitionError, concurrency, rate_limit

    try:
        async with contextlib.AsyncExitStack() as stack:
            if settings.requests_per_second:
                await rate_limit(f"{name}-rate", occupy=1, strict=True)
            await stack.enter_async_context(concurrency(name, occupy=1, strict=True))
            yield
    except ConcurrencySlotAcquisitionError as err:
        raise ProviderError(f"Prefect concurrency limit {name!r} is not usable on {prefect_api_url()} ({err}); "
                            f"create it: prefect gcl create {name} --limit 8"
                            + (f" and prefect gcl create {name}-rate --limit 1 --slot-decay-per-second "
                               f"{settings.requests_per_second:g}" if settings.requests_per_second else ""),
                            stage="llm") from err


# ---------------------------------------------------------------- parsing

# Reasoning a model writes before its answer: Qwen's <think>, Claude's <thinking> when asked to think aloud.
_THINKING = re.compile(r"<(think|thinking)>.*?(?:</\1>|\Z)", re.DOTALL | re.IGNORECASE)
_THINKING_END = re.compile(r"</think(?:ing)?>", re.IGNORECASE)
_FENCE = re.compile(r"```([\w+-]*).*?```", re.DOTALL)
_DECODER = json.JSONDecoder(strict=False)  # code strings written with raw newlines and tabs are accepted


def without_thinking(text: str) -> str:
    """The answer without its reasoning: no <think>/<thinking> block, and nothing before a closing tag
    whose opening tag the chat template wrote into the prompt."""
    text = _THINKING.sub("", text)
    ends = list(_THINKING_END.finditer(text))
    return text[ends[-1].end():] if ends else text


def _object_starts(text: str) -> Iterator[int]:
    """Each `{` of the text in order, those inside a code fence of another language than JSON last."""
    code = [m.span() for m in _FENCE.finditer(text) if m[1] and not m[1].lower().startswith("json")] \
        if "```" in text else []
    later = []
    at = text.find("{")
    while at >= 0:
        if any(a < at < b for a, b in code):
            later.append(at)
        else:
            yield at
        at = text.find("{", at + 1)
    yield from later


def find_json(text: str) -> tuple[int, int, Any]:
    """Where the answer's JSON object starts and ends in `text`, and its value: the first `{` that starts a
    complete JSON value, prose around it allowed. A `{` inside an earlier `{`'s broken value (a cut answer's
    inner objects) is not taken for the answer. ValueError (the first broken value's) where none is found."""
    first_error: ValueError | None = None
    broken: list[tuple[int, int]] = []
    for start in _object_starts(text):
        if any(a < start < b for a, b in broken):
            continue
        try:
            value, end = _DECODER.raw_decode(text, start)
        except json.JSONDecodeError as err:
            first_error = first_error or err
            broken.append((start, err.pos))
            continue
        return start, end, value
    raise first_error or ValueError("the answer holds no JSON object")


def extract_json(text: str) -> str:
    """The JSON object in a model's answer (see find_json), or the answer stripped where it holds none."""
    text = without_thinking(text)
    try:
        start, end, _ = find_json(text)
    except ValueError:
        return text.strip()
    return text[start:end]


@functools.cache
def json_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The model's JSON schema, built once (pydantic rebuilds it on every call, ~0.5 ms)."""
    return model.model_json_schema()


def _literal_strings(annotation: Any) -> tuple[str, ...]:
    """The strings a Literal annotation allows (those of each Literal in a union too)."""
    if get_origin(annotation) is Literal:
        return tuple(a for a in get_args(annotation) if isinstance(a, str))
    if get_origin(annotation) in (Union, UnionType):
        return tuple(s for arg in get_args(annotation) for s in _literal_strings(arg))
    return ()


@functools.cache
def _literal_fields(model: type[BaseModel]) -> dict[str, tuple[str, ...]]:
    """The model's top-level fields of Literal strings, each with the strings it allows."""
    fields = {name: _literal_strings(info.annotation) for name, info in model.model_fields.items()}
    return {name: allowed for name, allowed in fields.items() if allowed}


def _fold_case(value: Any, allowed: tuple[str, ...]) -> Any:
    """`value` spelled as the one allowed string it matches but for case and surrounding blanks."""
    if not isinstance(value, str) or value in allowed:
        return value
    matches = [a for a in allowed if a.casefold() == value.strip().casefold()]
    return matches[0] if len(matches) == 1 else value


def _fold_keys(data: dict[str, Any], model: type[BaseModel]) -> None:
    """Keys that differ from one of the model's fields in case only ("Knowledge", "Next_State") renamed to it,
    where the answer does not also hold the field itself."""
    fields = {name.casefold(): name for name in model.model_fields}
    for key in [k for k in data if k not in model.model_fields]:
        name = fields.get(key.strip().casefold())
        if name is not None and name not in data:
            data[name] = data.pop(key)


def parse_answer(text: str, model: type[T]) -> T:
    return parse_answer_extras(text, model)[0]


def parse_answer_extras(text: str, model: type[T]) -> tuple[T, dict[str, Any]]:
    """The answer, and the top-level keys of its JSON object that the model does not have (set aside, not an
    error: models add keys of their own; the simulated provider adds `sim_fault`). The object is found as
    find_json finds it, after any reasoning block; a top-level key or Literal field's value may differ in case."""
    data: dict[str, Any] = find_json(without_thinking(text))[2]
    _fold_keys(data, model)
    extras = {k: data.pop(k) for k in list(data) if k not in model.model_fields}
    for name, allowed in _literal_fields(model).items():
        if name in data:
            data[name] = _fold_case(data[name], allowed)
    return model.model_validate(data), extras


def more_room(model: str, max_tokens: int | None, used: int) -> int | None:
    """The max_tokens to ask again with after an answer of `used` tokens was cut: twice the limit that cut it,
    or where none was set, twice what the answer used and at least ROOM_AFTER_CUT; never past the model's
    known output limit. None where that is no more room than the cut answer had."""
    limit = answer_reserve(model, max_tokens)  # a local model's default applies where none was set
    room = 2 * limit if limit else max(ROOM_AFTER_CUT, 2 * used)
    ceiling = output_limit(model)
    room = min(room, ceiling) if ceiling else room
    return room if room > max(limit, used) else None


def _reask_message(error: str) -> dict[str, str]:
    return {"role": "user", "content": f"<feedback>\nYour answer was rejected: {error}\n</feedback>\n"
                                       "Answer again, in pure JSON that follows the required format."}


def _short_error(err: ValidationError | Exception) -> str:
    if isinstance(err, ValidationError):
        parts = [f"{'.'.join(map(str, e['loc'])) or 'answer'}: {e['msg']}" for e in err.errors()[:5]]
        return "; ".join(parts)
    return str(err)[:500]


def _retry_after(err: Exception) -> float | None:
    headers = getattr(err, "litellm_response_headers", None) or getattr(getattr(err, "response", None), "headers", None)
    try:
        value = headers.get("retry-after") if headers else None
        return float(value) if value is not None else None
    except (TypeError, ValueError):
        return None


# ---------------------------------------------------------------- the gateway

class Gateway:
    def __init__(self, settings: Settings, domain: str, cache: ResponseCache | None = None) -> None:
        self.settings = settings
        self.domain = domain
        self.cache = cache or ResponseCache(settings.llm_cache_location)
        self.limiter = process_limiter(settings.concurrency, settings.requests_per_second)
        self._no_json_mode: set[str] = set()
        self._in_flight: dict[str, asyncio.Future[str]] = {}  # request key -> its send (on the loop's thread)
        self._commit: asyncio.Task[None] | None = None  # the cache transaction fresh answers wait for
        self.sim = sim_client(settings)
        register_local_provider()

    # ------------------------------------------------------------ public API

    def role_model(self, role: str) -> RoleModel:
        return self.settings.role(role, self.domain)

    def _sim_key(self, model: str) -> dict[str, float] | None:
        """The simulator's answers depend on its error rates, so they are part of its cache key."""
        return self.settings.sim.answer_rates() if model.startswith(SIM_PREFIX) else None

    def check_credentials(self, roles: Iterable[str]) -> None:
        """Fail before any work when a role's model needs an API key that is not in the environment."""
        check_credentials(self.settings, self.domain, roles)

    async def acomplete(self, *, stage: str, role: str, messages: list[dict[str, str]], response_model: type[T],
                        seed: int | None = None, check: Callable[[T], None] | None = None,
                        use_cache: bool = True, cut: str | None = None) -> Answer[T]:
        """`cut` names a prompt section (e.g. "text") that may be cut at a paragraph boundary to fit the
        model's context window; without it a prompt too long is refused with ContextLengthError."""
        rm = self.role_model(role)
        model = rm.model or ""
        schema = json_schema(response_model)
        messages = list(messages)
        last_value: T | None = None
        last_extras: dict[str, Any] = {}
        last_error = ""
        cut_answer: AnswerCutError | None = None
        # A malformed answer (cut JSON, a wrong field) and an answer the game rejects each get their own
        # `max_reasks` re-asks: a format error does not use up the re-asks of the content, so a run with wire
        # faults reaches the same final answers as one without.
        format_errors = rejections = 0
        tries = 0
        while True:
            tries += 1
            key = request_key(model=model, api_base=rm.api_base, messages=messages, schema=schema,
                              temperature=rm.temperature, seed=seed, prompt_version=self.settings.prompt_version,
                              extra=rm.extra, sim=self._sim_key(model))
            raw = self.cache.get(key) if use_cache else None
            fresh = raw is None
            if raw is not None:
                self.cache.add_usage(stage, role, model, cache_hits=1)
            else:
                try:
                    raw = await self._send_once(stage, role, rm, messages, response_model, seed, key, cut,
                                                use_cache)
                except AnswerCutError as err:  # asked again with more room already: no use quoting it
                    cut_answer, last_error = err, str(err)
                    break
            try:
                value, extras = parse_answer_extras(raw, response_model)
            except (ValidationError, ValueError) as err:
                self.cache.release(key)
                last_error = f"{FORMAT_ERROR}: {_short_error(err)}"
                format_errors += 1
            else:
                if use_cache:
                    self.cache.put(key, model=model, stage=stage, answer=raw)
                    if fresh:
                        await self._committed()
                last_value, last_extras = value, extras
                try:
                    if check is not None:
                        check(value)
                except AnswerRejected as err:
                    last_error = str(err)
                    rejections += 1
                else:
                    self.cache.add_usage(stage, role, model, **{"valid_first" if tries == 1 else "valid_after_reask": 1})
                    return Answer(value=value, valid=True, error=None, attempts=tries, model=model, extras=extras)
            if format_errors > self.settings.max_reasks or rejections > self.settings.max_reasks:
                break
            self.cache.add_usage(stage, role, model, reasks=1)
            messages = [*messages, {"role": "assistant", "content": raw}, _reask_message(last_error)]
        self.cache.add_usage(stage, role, model, never_valid=1)
        if last_value is None:
            raise cut_answer or InvalidAnswerError(
                f"{role} answer from {model} still invalid after {tries} tries: {last_error}", stage=stage,
                request_key=key)
        return Answer(value=last_value, valid=False, error=last_error, attempts=tries, model=model,
                      extras=last_extras)

    def complete(self, **kwargs: Any) -> Answer:
        return self.run(self.acomplete(**kwargs))

    def run(self, coro: Awaitable[Any]) -> Any:
        """Run a coroutine on the process's LLM event loop and wait for it (callable from any thread).

        The batch's usage counts are on disk when this returns or raises, so another process (or a
        rerun after a crash) reads what the batch spent."""
        try:
            return asyncio.run_coroutine_threadsafe(coro, _background_loop()).result()
        finally:
            self.cache.flush()

    def gather(self, coros: Iterable[Awaitable[Any]], return_exceptions: bool = False) -> list[Any]:
        async def _all() -> list[Any]:
            return await asyncio.gather(*coros, return_exceptions=return_exceptions)
        return self.run(_all())

    def usage(self) -> list[dict[str, Any]]:
        return self.cache.usage_rows()

    async def aping(self, role: str) -> dict[str, Any]:
        """One tiny uncached call to the role's model (uri doctor): does it answer, and how fast."""
        start = time.monotonic()
        error = None
        try:
            self.check_credentials([role])
            answer = await self.acomplete(stage="doctor", role=role, messages=ping_messages(),
                                          response_model=PingAnswer, use_cache=False)
            if not answer.value.ok:
                error = "answered, but not ok"
        except LLMError as err:
            error = str(err)
        return {"role": role, "model": self.role_model(role).model, "answers": error is None,
                "seconds": round(time.monotonic() - start, 3), "error": error}

    # ------------------------------------------------------------ sending, with retries

    async def _send_once(self, stage: str, role: str, rm: RoleModel, messages: list[dict[str, str]],
                         response_model: type[BaseModel], seed: int | None, key: str, cut: str | None,
                         share: bool) -> str:
        """One send per request key at a time: a caller asking what another caller is asking already waits for
        that answer (counted as a cache hit) instead of sending the same request again; so does a process
        asking what another process sharing its PostgreSQL cache is sending (ResponseCache.claim)."""
        if not share:
            return await self._send(stage, role, rm, messages, response_model, seed, key, cut)
        pending = self._in_flight.get(key)
        if pending is not None:
            raw = await asyncio.shield(pending)
            self.cache.add_usage(stage, role, rm.model or "", cache_hits=1)
            return raw
        # the first caller sends itself (a task of its own would start the send only after every other ready one)
        answer = self._in_flight[key] = asyncio.get_running_loop().create_future()
        try:
            raw = await self._claimed(key)
            if raw is not None:
                self.cache.add_usage(stage, role, rm.model or "", cache_hits=1)
            else:
                raw = await self._send(stage, role, rm, messages, response_model, seed, key, cut)
        except BaseException as err:
            self.cache.release(key)
            if isinstance(err, asyncio.CancelledError):
                answer.cancel()
            else:
                answer.set_exception(err)
                answer.exception()  # marked as seen: the callers waiting for it, if any, raise it themselves
            raise
        else:
            answer.set_result(raw)
            return raw
        finally:
            del self._in_flight[key]

    async def _claimed(self, key: str) -> str | None:
        """Claims `key` for this process to send; while another process holds it, waits for that one's answer.
        None: this process sends it. A string: the answer another process committed meanwhile."""
        while True:
            held, raw = self.cache.claim(key)
            if held or raw is not None:
                return raw
            await asyncio.sleep(CLAIM_POLL_S)

    async def _committed(self) -> None:
        """Waits until the answers put so far are committed to the cache, one transaction for every caller
        waiting at once: an answer a caller received survives its process being killed."""
        loop = asyncio.get_running_loop()
        if self._commit is None or self._commit.done() or self._commit.get_loop() is not loop:
            self._commit = loop.create_task(self._commit_soon())
        await asyncio.shield(self._commit)

    async def _commit_soon(self) -> None:
        await asyncio.sleep(COMMIT_WINDOW_S)
        self._commit = None  # a caller from here on waits for the next transaction
        self.cache.flush()

    async def _send(self, stage: str, role: str, rm: RoleModel, messages: list[dict[str, str]],
                    response_model: type[BaseModel], seed: int | None, key: str, cut: str | None = None) -> str:
        model = rm.model or ""
        messages = fit(model, messages, max_tokens=rm.max_tokens, cut=cut, extra=rm.extra, stage=stage, role=role)
        kwargs: dict[str, Any] = dict(model=model, messages=messages, temperature=rm.temperature,
                                      timeout=rm.timeout_s, num_retries=0,
                                      **{k: v for k, v in rm.extra.items() if k != "max_input_tokens"})
        if seed is not None:
            kwargs["seed"] = seed
        if rm.api_base:
            kwargs["api_base"] = rm.api_base
        if rm.max_tokens:
            kwargs["max_tokens"] = rm.max_tokens
        if model not in self._no_json_mode:
            kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                "name": response_model.__name__, "schema": json_schema(response_model), "strict": False}}
        s = self.settings
        attempt = 0  # transient faults only: dropping JSON mode is no retry, nor is asking a cut answer again
        enlarged = False
        while True:
            async with self.limiter, prefect_quota(s):
                try:
                    self.cache.add_usage(stage, role, model, calls=1)
                    if model.startswith(SIM_PREFIX):
                        reply = await self.sim.acompletion(model, messages, seed, kwargs.get("max_tokens"))
                    else:
                        reply = litellm_reply(await litellm.acompletion(**kwargs))
                except TRANSIENT as err:
                    self.cache.add_usage(stage, role, model, failures=1)
                    if attempt == s.max_retries:
                        raise ProviderError(f"{type(err).__name__} from {model} after {attempt + 1} tries: {err}",
                                            stage=stage, request_key=key) from err
                    delay = min(s.backoff_max_s, s.backoff_base_s * 2 ** attempt) * random.uniform(0.5, 1.0)
                    if isinstance(err, litellm.RateLimitError):
                        delay = max(delay, _retry_after(err) or 0.0)
                    log.warning("[%s] %s from %s, retry %d in %.2fs", stage, type(err).__name__, model,
                                attempt + 1, delay)
                except litellm.ContentPolicyViolationError as err:
                    self.cache.add_usage(stage, role, model, failures=1)
                    raise ContentFilterError(f"{model}'s content filter refused the prompt: {err}", stage=stage,
                                             request_key=key) from err
                except litellm.BadRequestError as err:
                    self.cache.add_usage(stage, role, model, failures=1)
                    if is_context_error(err) and enlarged:
                        raise AnswerCutError(f"{model} cut its answer, and a longer one does not fit its context "
                                             f"window: {err}", stage=stage, request_key=key) from err
                    if is_context_error(err):
                        raise ContextLengthError(f"the {role} prompt is too long for {model}: {err}", stage=stage,
                                                 request_key=key) from err
                    if "response_format" in kwargs and re.search(r"response_format|json", str(err), re.I):
                        log.warning("[%s] %s rejects JSON mode; asking for plain text", stage, model)
                        self._no_json_mode.add(model)
                        kwargs.pop("response_format")
                        continue
                    raise ProviderError(f"{model} refused the request: {err}", stage=stage, request_key=key) from err
                except litellm.AuthenticationError as err:
                    self.cache.add_usage(stage, role, model, failures=1)
                    raise AuthenticationFailed(f"authentication failed for {model} (check its API key): {err}",
                                        stage=stage, request_key=key) from err
                except litellm.APIError as err:
                    self.cache.add_usage(stage, role, model, failures=1)
                    raise ProviderError(f"{type(err).__name__} from {model}: {err}", stage=stage,
                                        request_key=key) from err
                else:
                    self.cache.add_usage(stage, role, model, prompt_tokens=reply.prompt_tokens,
                                         completion_tokens=reply.completion_tokens, cost=reply.cost)
                    if reply.finish_reason == "content_filter":
                        raise ContentFilterError(f"{model}'s content filter withheld the answer", stage=stage,
                                                 request_key=key)
                    if reply.finish_reason == "length":
                        kwargs["max_tokens"] = self._room_after_cut(stage, role, model, kwargs.get("max_tokens"),
                                                                    reply.completion_tokens, key, enlarged)
                        enlarged = True
                        continue
                    content = reply.content
                    return content if isinstance(content, str) else json.dumps(content)
            await asyncio.sleep(delay)
            attempt += 1

    def _room_after_cut(self, stage: str, role: str, model: str, max_tokens: int | None, used: int, key: str,
                        enlarged: bool) -> int:
        """The max_tokens to send a cut answer's request again with (the cut reply counted as a failed call);
        AnswerCutError where it was cut with more room already, or the model has no more to give."""
        self.cache.add_usage(stage, role, model, failures=1)
        room = None if enlarged else more_room(model, max_tokens, used)
        if room is None:
            raise AnswerCutError(f"{model} stopped its answer at its token limit after {used} tokens "
                                 f"(max_tokens {max_tokens or 'unset'})", stage=stage, request_key=key)
        log.warning("[%s] %s cut its answer at %d tokens; asking again with max_tokens=%d", stage, model, used,
                    room)
        return room


def open_gateway(settings: Settings, domain: str) -> Gateway:
    return Gateway(settings, domain, ResponseCache(settings.llm_cache_location))
