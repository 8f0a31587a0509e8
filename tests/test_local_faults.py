"""Provider faults real providers show (context length, content filter, no JSON mode), the local
provider's errors without the model, and per-role model settings from the environment and uri.toml."""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path
from typing import Any

import litellm
import pytest
from litellm.llms.custom_llm import CustomLLM, CustomLLMError
from pydantic import BaseModel

from uri_core.llm import context, local
from uri_core.llm.context import ContextLengthError
from uri_core.llm.gateway import ContentFilterError, Gateway
from uri_core.llm.providers import _set_provider
from uri_core.llm.roles import ROLE_DEFAULTS
from uri_core.settings import RoleModel, Settings


class Count(BaseModel):
    paragraphs: int


def _messages(n_paragraphs: int, words: int = 60) -> list[dict[str, str]]:
    text = "\n\n".join(f"Paragraph {i}. " + " ".join(["word"] * words) for i in range(n_paragraphs))
    return [{"role": "system", "content": "You answer in pure JSON only."},
            {"role": "user", "content": f"# Task: extract\n\n<text>\n{text}\n</text>"}]


class Recorder(CustomLLM):
    """A provider in this process that records what it was sent and answers as told."""

    def __init__(self, answer: Any) -> None:
        super().__init__()
        self.answer = answer
        self.sent: list[dict[str, Any]] = []

    def completion(self, model: str, messages: list, *args: Any, optional_params: dict, **kwargs: Any):
        self.sent.append({"messages": messages, "params": dict(optional_params)})
        return self.answer(messages, optional_params)

    async def acompletion(self, model: str, messages: list, *args: Any, optional_params: dict, **kwargs: Any):
        return self.completion(model, messages, optional_params=optional_params)


def _reply(content: str, finish_reason: str = "stop") -> litellm.ModelResponse:
    return litellm.ModelResponse(choices=[{"index": 0, "finish_reason": finish_reason,
                                           "message": {"role": "assistant", "content": content}}],
                                 usage={"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2})


def _gateway(tmp_path: Path, model: str, **role: Any) -> Gateway:
    settings = Settings(home=tmp_path / "ws", max_reasks=0, max_retries=0,
                        models={"extract": RoleModel(model=model, **role)})
    return Gateway(settings, "tictactoe")


def _paragraphs_sent(messages: list[dict[str, Any]]) -> int:
    user = next(m for m in messages if m["role"] == "user")["content"]
    body = user.split("<text>\n", 1)[1].split("\n</text>", 1)[0]
    return len(body.split("\n\n"))


# ---------------------------------------------------------------- context length

def test_too_long_prompt_is_refused_before_sending(clean_env: Path, tmp_path: Path) -> None:
    gateway = _gateway(tmp_path, "openai/gpt-4o-mini")
    with pytest.raises(ContextLengthError, match=r"does not fit openai/gpt-4o-mini's context window of 128000"):
        gateway.complete(stage="understand", role="extract", messages=_messages(2000, words=80),
                         response_model=Count)
    assert not any(row["calls"] for row in gateway.usage())  # nothing was sent


def test_fit_cuts_the_named_section_at_a_paragraph_boundary() -> None:
    messages = _messages(12)
    full = context.token_counter("openai/gpt-4o-mini")(messages)
    limit = full // 2
    cut = context.fit("openai/gpt-4o-mini", messages, cut="text", extra={"max_input_tokens": limit})
    kept = _paragraphs_sent(cut)
    assert 1 <= kept < 12
    assert context.token_counter("openai/gpt-4o-mini")(cut) <= limit
    original = messages[1]["content"].split("<text>\n")[1].split("\n</text>")[0].split("\n\n")
    assert cut[1]["content"].split("<text>\n")[1].split("\n</text>")[0].split("\n\n") == original[-kept:]
    assert messages[1]["content"].count("Paragraph") == 12  # the caller's messages are untouched
    # one more paragraph would not have fitted
    assert context.token_counter("openai/gpt-4o-mini")(context._cut(messages, "text", kept + 1)) > limit


def test_fit_refuses_when_even_one_paragraph_is_too_long() -> None:
    with pytest.raises(ContextLengthError, match="even cut to one paragraph of <text>"):
        context.fit("openai/gpt-4o-mini", _messages(3, words=400), cut="text", extra={"max_input_tokens": 100})


def test_gateway_sends_the_cut_prompt_where_the_caller_allows(clean_env: Path, tmp_path: Path) -> None:
    provider = Recorder(lambda messages, params: _reply(json.dumps({"paragraphs": _paragraphs_sent(messages)})))
    _set_provider("recorder", provider)
    gateway = _gateway(tmp_path, "recorder/m", extra={"max_input_tokens": 400})
    answer = gateway.complete(stage="understand", role="extract", messages=_messages(10), response_model=Count,
                              cut="text")
    assert answer.valid and 1 <= answer.value.paragraphs < 10
    assert "max_input_tokens" not in provider.sent[0]["params"]  # our setting, not the provider's
    with pytest.raises(ContextLengthError):
        gateway.complete(stage="understand", role="extract", messages=_messages(11), response_model=Count)
    assert len(provider.sent) == 1


def test_provider_context_error_becomes_context_length_error(clean_env: Path, tmp_path: Path) -> None:
    def refuse(messages: Any, params: Any) -> Any:
        raise CustomLLMError(400, "This model's maximum context length is 4096 tokens")
    _set_provider("shortctx", Recorder(refuse))
    with pytest.raises(ContextLengthError, match="too long for shortctx/m"):
        _gateway(tmp_path, "shortctx/m").complete(stage="understand", role="extract", messages=_messages(1),
                                                  response_model=Count)


# ---------------------------------------------------------------- content filter and JSON mode

def test_content_policy_violation_is_a_typed_error(clean_env: Path, tmp_path: Path) -> None:
    def refuse(messages: Any, params: Any) -> Any:
        raise litellm.ContentPolicyViolationError("flagged", model="m", llm_provider="filtered")
    _set_provider("filtered", Recorder(refuse))
    with pytest.raises(ContentFilterError, match="content filter refused"):
        _gateway(tmp_path, "filtered/m").complete(stage="understand", role="extract", messages=_messages(1),
                                                  response_model=Count)


def test_content_filter_finish_reason_is_a_typed_error(clean_env: Path, tmp_path: Path) -> None:
    _set_provider("withheld", Recorder(lambda m, p: _reply("", finish_reason="content_filter")))
    with pytest.raises(ContentFilterError, match="withheld the answer"):
        _gateway(tmp_path, "withheld/m").complete(stage="understand", role="extract", messages=_messages(1),
                                                  response_model=Count)


def test_model_without_json_mode_falls_back_to_plain_text(clean_env: Path, tmp_path: Path) -> None:
    def answer(messages: Any, params: dict) -> Any:
        if "response_format" in params:
            raise CustomLLMError(400, "response_format is not supported by this model")
        return _reply('Sure! Here is the JSON you asked for:\n```json\n{"paragraphs": 3}\n```\nAnything else?')
    provider = Recorder(answer)
    _set_provider("nojson", provider)
    gateway = _gateway(tmp_path, "nojson/m")
    first = gateway.complete(stage="understand", role="extract", messages=_messages(1), response_model=Count)
    assert first.valid and first.value.paragraphs == 3
    assert ["response_format" in s["params"] for s in provider.sent] == [True, False]
    gateway.complete(stage="understand", role="extract", messages=_messages(2), response_model=Count)
    assert "response_format" not in provider.sent[-1]["params"]  # remembered: no second refusal
    assert len(provider.sent) == 3


# ---------------------------------------------------------------- the local provider without its model

def test_missing_local_model_path_errors_clearly(clean_env: Path, tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "model.gguf"
    with pytest.raises(local.LocalModelError, match=f"local model file not found: {missing}"):
        local.model_path(f"local/{missing}")
    gateway = _gateway(tmp_path, f"local/{missing}")
    with pytest.raises(local.LocalModelError, match="local/smollm2"):
        gateway.complete(stage="understand", role="extract", messages=_messages(1), response_model=Count)


def test_local_model_that_is_not_gguf_is_refused(tmp_path: Path) -> None:
    other = tmp_path / "weights.bin"
    other.write_bytes(b"x")
    with pytest.raises(local.LocalModelError, match="not a .gguf file"):
        local.model_path(str(other))


def test_without_llama_cpp_the_error_says_run_make_setup_local(monkeypatch: pytest.MonkeyPatch,
                                                               tmp_path: Path) -> None:
    fake = tmp_path / "m.gguf"
    fake.write_bytes(b"GGUF")
    monkeypatch.setitem(sys.modules, "llama_cpp", None)
    with pytest.raises(local.LocalModelError, match="llama-cpp-python is not installed: run `make setup-local`"):
        local.load(str(fake))


def test_response_format_becomes_llama_cpp_grammar_format() -> None:
    schema = Count.model_json_schema()
    openai = {"type": "json_schema", "json_schema": {"name": "Count", "schema": schema, "strict": False}}
    assert local.grammar_format(openai) == {"type": "json_object", "schema": schema}
    assert local.grammar_format({"type": "json_object"}) == {"type": "json_object"}
    assert local.grammar_format({"type": "text"}) is None
    assert local.grammar_format(None) is None


# ---------------------------------------------------------------- per-role models (issue 9 item 3)

def test_per_role_models_from_environment(clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("URI_MODEL", "openai/gpt-4o-mini")
    monkeypatch.setenv("URI_MODELS__INSTANTIATE__MODEL", "openai/gpt-4o")
    monkeypatch.setenv("URI_MODELS__POLICY__MODEL", "ollama/qwen2.5")
    monkeypatch.setenv("URI_MODELS__POLICY__API_BASE", "http://127.0.0.1:11434")
    monkeypatch.setenv("URI_MODELS__POLICY__TEMPERATURE", "0.1")
    s = Settings()
    assert s.role("instantiate", "tictactoe").model == "openai/gpt-4o"
    policy = s.role("policy", "tictactoe")
    assert (policy.model, policy.api_base, policy.temperature) == ("ollama/qwen2.5", "http://127.0.0.1:11434", 0.1)
    assert s.role("extract", "tictactoe").model == "openai/gpt-4o-mini"


def test_per_role_models_from_uri_toml(clean_env: Path) -> None:
    (clean_env / "uri.toml").write_text(
        'model = "openai/gpt-3.5-turbo"\n\n[models.instantiate]\nmodel = "openai/gpt-4"\nmax_tokens = 800\n\n'
        '[models.reward]\nmodel = "local/smollm2"\nextra = { n_ctx = 4096 }\n', encoding="utf-8")
    s = Settings()
    assert s.role("instantiate", "tictactoe").model == "openai/gpt-4"
    assert s.role("instantiate", "tictactoe").max_tokens == 800
    assert s.role("reward", "tictactoe").extra == {"n_ctx": 4096}
    assert s.role("dynamics", "tictactoe").model == "openai/gpt-3.5-turbo"


def test_unknown_role_in_uri_toml_is_named(clean_env: Path) -> None:
    (clean_env / "uri.toml").write_text('[models.instantiation]\nmodel = "openai/gpt-4"\n', encoding="utf-8")
    with pytest.raises(ValueError, match="unknown role.*instantiation"):
        Settings()


def test_raw_control_characters_in_grammar_output_are_re_encoded() -> None:
    # llama-cpp-python's JSON-schema grammar admits a raw newline inside a string; strict JSON does not
    raw = '{"title": "centre", "code": "def policy(board):\n    return 4"}'
    with pytest.raises(ValueError):
        json.loads(raw)
    fixed = local.strict_json(raw)
    assert json.loads(fixed) == {"title": "centre", "code": "def policy(board):\n    return 4"}
    assert local.strict_json('{"cut": "trunc') == '{"cut": "trunc'


def test_close_all_frees_every_model_but_one_still_generating(monkeypatch: pytest.MonkeyPatch) -> None:
    class Model:
        closed = 0

        def close(self) -> None:
            self.closed += 1

    idle, busy = Model(), Model()
    monkeypatch.setattr(local, "_models", {("a.gguf", 1): idle, ("b.gguf", 1): busy})
    monkeypatch.setattr(local, "_run_locks", {("a.gguf", 1): threading.Lock(), ("b.gguf", 1): threading.Lock()})
    monkeypatch.setattr(local, "CLOSE_WAIT_S", 0.05)
    local._run_locks[("b.gguf", 1)].acquire()  # a generation in progress
    local.close_all()
    assert (idle.closed, busy.closed) == (1, 0) and not local._models and not local._run_locks
    local.close_all()  # closing again closes nothing twice
    assert idle.closed == 1


# ---------------------------------------------------------------- each role's call parameters on the wire

def test_a_role_is_sent_its_default_temperature_and_max_tokens(clean_env: Path, tmp_path: Path) -> None:
    provider = Recorder(lambda messages, params: _reply(json.dumps({"paragraphs": 1})))
    _set_provider("recorder", provider)
    _gateway(tmp_path, "recorder/m").complete(stage="understand", role="extract", messages=_messages(1),
                                              response_model=Count)
    _gateway(tmp_path / "own", "recorder/m", temperature=0.6, max_tokens=300).complete(
        stage="understand", role="extract", messages=_messages(1), response_model=Count)
    sent = [(s["params"]["temperature"], s["params"]["max_tokens"]) for s in provider.sent]
    assert sent == [(ROLE_DEFAULTS["extract"].temperature, ROLE_DEFAULTS["extract"].max_tokens), (0.6, 300)]


# ---------------------------------------------------------------- the window that counts, and the refusal

def test_the_refusal_names_the_role_the_prompt_and_the_window(clean_env: Path, tmp_path: Path) -> None:
    gateway = _gateway(tmp_path, "openai/gpt-4o-mini", extra={"max_input_tokens": 100})
    messages = _messages(3)
    used = context.token_counter("openai/gpt-4o-mini")(messages)
    with pytest.raises(ContextLengthError, match=rf"the extract prompt of {used} tokens does not fit "
                                                 r"openai/gpt-4o-mini's context window of 100 tokens"):
        gateway.complete(stage="understand", role="extract", messages=messages, response_model=Count)
    assert not any(row["calls"] for row in gateway.usage())


def test_an_ollama_window_is_its_configured_num_ctx_and_holds_the_answer(clean_env: Path, tmp_path: Path) -> None:
    assert context.context_window("ollama/qwen2.5", {"num_ctx": 16384}) == 16384
    assert context.context_window("ollama_chat/qwen2.5", {}) == context.OLLAMA_DEFAULT_NUM_CTX
    assert context.context_window("ollama/qwen2.5", {"num_ctx": 16384, "max_input_tokens": 2000}) == 2000
    messages = _messages(3)
    used = context.token_counter("ollama/qwen2.5")(messages)
    # the prompt fits num_ctx, but not with the answer's max_tokens beside it
    assert context.fit("ollama/qwen2.5", messages, max_tokens=100, extra={"num_ctx": used + 100}) == messages
    gateway = _gateway(tmp_path, "ollama/qwen2.5", max_tokens=100, extra={"num_ctx": used + 50})
    with pytest.raises(ContextLengthError, match=rf"the extract prompt of {used} tokens does not fit "
                                                 rf"ollama/qwen2.5's context window of {used + 50} tokens \(100 "
                                                 r"kept for the answer\); .*models\.extract\.extra\.num_ctx"):
        gateway.complete(stage="understand", role="extract", messages=messages, response_model=Count)
    with pytest.raises(ContextLengthError, match=rf"window of {context.OLLAMA_DEFAULT_NUM_CTX} tokens.*none is set"):
        context.fit("ollama/qwen2.5", _messages(80), role="dynamics")
    assert not any(row["calls"] for row in gateway.usage())  # refused before sending: no server was needed
