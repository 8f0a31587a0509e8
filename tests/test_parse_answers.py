"""Answers as real models write them (thinking first, fences and prose around the JSON, raw newlines in code,
other cases, bare code strings) parse; an answer the provider cut at its token limit is asked again once
with more room."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import litellm
import pytest
from conftest import prompt
from litellm.llms.custom_llm import CustomLLM, CustomLLMError
from pydantic import ValidationError

from uri_core.errors import AnswerCutError, InvalidAnswerError
from uri_core.llm.gateway import (
    ROOM_AFTER_CUT,
    AnswerRejected,
    Gateway,
    extract_json,
    more_room,
    parse_answer,
    parse_answer_extras,
)
from uri_core.llm.providers import _set_provider
from uri_core.schemas import AggregateAnswer, ExtractAnswer, snippet_title
from uri_core.settings import RoleModel, Settings

ANSWER = {"status": "knowledge", "thought": "the text teaches a rule",
          "snippets": [{"title": "take the centre", "code": "def act(s):\n    return 4"}]}


# ---------------------------------------------------------------- where the JSON object is

def test_json_after_a_thinking_block_with_fences_and_braces_is_found():
    text = ("<think>\nThe answer should look like {\"status\": \"none\"}, maybe:\n```json\n{\"status\": \"more\"}\n```\n"
            "and a set {1, 2}.\n</think>\n\n" + json.dumps(ANSWER))
    assert parse_answer(text, ExtractAnswer) == ExtractAnswer.model_validate(ANSWER)


def test_thinking_closed_without_its_opening_tag_is_left_out():
    """A chat template that opens <think> in the prompt leaves only the closing tag in the answer."""
    text = 'Maybe {"status": "none"} fits.\n</think>\n' + json.dumps(ANSWER)
    assert parse_answer(text, ExtractAnswer).status == "knowledge"
    assert parse_answer("<thinking>{\"status\": \"none\"}</thinking>" + json.dumps(ANSWER), ExtractAnswer).snippets


def test_a_fenced_answer_between_prose_is_found():
    text = ("Here is the answer in the {status, snippets} format:\n\n```json\n" + json.dumps(ANSWER, indent=2)
            + "\n```\n\nI hope this helps! Each snippet is {title, code}.")
    assert parse_answer(text, ExtractAnswer) == ExtractAnswer.model_validate(ANSWER)


def test_prose_after_the_json_is_tolerated():
    assert parse_answer(json.dumps(ANSWER) + '\n\nNote: a second object {"status": "none"} is not read.',
                        ExtractAnswer).status == "knowledge"


def test_a_dict_in_a_python_fence_before_the_answer_is_not_taken_for_it():
    text = ("The rule in Python:\n```python\nCORNERS = {\"a\": 0, \"b\": 2}\n```\nThe answer:\n```json\n"
            + json.dumps(ANSWER) + "\n```")
    assert parse_answer(text, ExtractAnswer).status == "knowledge"


def test_extract_json_gives_the_object_text_alone():
    assert json.loads(extract_json("<think>{}</think>Sure!\n```json\n{\"a\": [1, {\"b\": 2}]}\n``` Done.")) == {
        "a": [1, {"b": 2}]}
    assert extract_json("  no json here ") == "no json here"


def test_raw_newlines_and_tabs_in_a_code_string_are_accepted():
    text = '{"status": "knowledge", "snippets": [{"title": "t", "code": "def act(s):\n\treturn 4"}]}'
    assert parse_answer(text, ExtractAnswer).snippets[0].code == "def act(s):\n\treturn 4"


def test_a_cut_answer_is_a_json_error_not_one_of_its_inner_objects():
    text = json.dumps({**ANSWER, "snippets": ANSWER["snippets"] * 2})[:-40]
    with pytest.raises(json.JSONDecodeError):
        parse_answer(text, ExtractAnswer)


def test_an_answer_without_json_is_a_value_error():
    with pytest.raises(ValueError, match="no JSON object"):
        parse_answer("I cannot answer that.", ExtractAnswer)


# ---------------------------------------------------------------- values

def test_literal_values_match_whatever_their_case():
    assert parse_answer('{"status": "Knowledge"}', ExtractAnswer).status == "knowledge"
    assert parse_answer('{"status": " NONE "}', ExtractAnswer).status == "none"
    with pytest.raises(ValidationError, match="status"):
        parse_answer('{"status": "maybe"}', ExtractAnswer)


def test_keys_the_model_does_not_have_are_set_aside():
    value, extras = parse_answer_extras(json.dumps({**ANSWER, "confidence": 0.9, "sim_fault": "state"}),
                                        ExtractAnswer)
    assert value == ExtractAnswer.model_validate(ANSWER)
    assert extras == {"confidence": 0.9, "sim_fault": "state"}


def test_snippets_given_as_bare_code_strings():
    """The paper's own format: a list of code strings in place of titled pieces."""
    codes = ["def block_win(state):\n    return state['threat']", "# Take the centre first\nif s[4] == 0: return 4"]
    extract = parse_answer(json.dumps({"status": "knowledge", "snippets": codes}), ExtractAnswer)
    assert [(s.title, s.code) for s in extract.snippets] == [("block_win", codes[0]), ("Take the centre first",
                                                                                       codes[1])]
    mixed = parse_answer(json.dumps({"snippets": [codes[0], ANSWER["snippets"][0]]}), AggregateAnswer)
    assert [s.title for s in mixed.snippets] == ["block_win", "take the centre"]


def test_snippet_title_is_the_function_name_or_the_first_line():
    assert snippet_title("\n\nasync def fork(s):\n    pass") == "fork"
    assert snippet_title("return 4  # the centre") == "return 4  # the centre"
    assert snippet_title("") == ""


# ---------------------------------------------------------------- through the gateway, on a scripted provider

class Scripted(CustomLLM):
    """A provider in this process: `answer(messages, max_tokens)` gives (content, finish_reason); each call's
    messages and max_tokens are recorded."""

    def __init__(self, answer: Callable[[list[dict[str, Any]], int | None], tuple[str, str]]) -> None:
        super().__init__()
        self.answer = answer
        self.sent: list[tuple[list[dict[str, Any]], int | None]] = []

    async def acompletion(self, model: str, messages: list, *args: Any, optional_params: dict, **kwargs: Any):
        max_tokens = optional_params.get("max_tokens")
        self.sent.append((messages, max_tokens))
        content, finish = self.answer(messages, max_tokens)
        used = (max_tokens or 4096) if finish == "length" else 50
        return litellm.ModelResponse(choices=[{"index": 0, "finish_reason": finish,
                                               "message": {"role": "assistant", "content": content}}],
                                     usage={"prompt_tokens": 10, "completion_tokens": used, "total_tokens": 10 + used})


def _scripted_gateway(tmp_path: Path, answer: Callable, max_tokens: int | None = 100) -> tuple[Gateway, Scripted]:
    provider = Scripted(answer)
    _set_provider("scripted", provider)
    settings = Settings(home=tmp_path / "ws", max_reasks=1, max_retries=0,
                        models={"extract": RoleModel(model="scripted/m", max_tokens=max_tokens)})
    return Gateway(settings, "tictactoe"), provider


def _cut_below(room: int) -> Callable[[list, int | None], tuple[str, str]]:
    full = json.dumps(ANSWER)
    return lambda messages, max_tokens: (full, "stop") if (max_tokens or 0) >= room else (full[:30], "length")


def _usage(gateway: Gateway) -> dict[str, float]:
    (row,) = [r for r in gateway.usage() if r["stage"] == "s"]
    return row


def _ask(gateway: Gateway, **kwargs: Any):
    return gateway.complete(stage="s", role="extract", messages=prompt("extract", text="t"),
                            response_model=ExtractAnswer, **kwargs)


def test_a_cut_answer_is_asked_again_with_twice_the_room(clean_env: Path, tmp_path: Path):
    gateway, provider = _scripted_gateway(tmp_path, _cut_below(200))
    answer = _ask(gateway)
    assert answer.valid and answer.attempts == 1 and answer.value == ExtractAnswer.model_validate(ANSWER)
    assert [m for _, m in provider.sent] == [100, 200]
    assert provider.sent[1][0] == provider.sent[0][0]  # the same request: no cut text, no format complaint
    u = _usage(gateway)
    assert (u["calls"], u["failures"], u["reasks"], u["valid_first"]) == (2, 1, 0, 1)


def test_a_cut_answer_with_no_max_tokens_sent_gets_the_default_room(clean_env: Path, tmp_path: Path):
    """max_tokens 0 sends none: the provider's own limit applies, and a cut answer gets ROOM_AFTER_CUT."""
    gateway, provider = _scripted_gateway(tmp_path, _cut_below(ROOM_AFTER_CUT), max_tokens=0)
    assert _ask(gateway).valid
    assert [m for _, m in provider.sent] == [None, ROOM_AFTER_CUT]


def test_an_answer_cut_again_raises_its_own_error_kind(clean_env: Path, tmp_path: Path):
    gateway, provider = _scripted_gateway(tmp_path, _cut_below(10**9))
    with pytest.raises(AnswerCutError, match="token limit") as info:
        _ask(gateway)
    assert isinstance(info.value, InvalidAnswerError) and "not valid JSON" not in str(info.value)
    assert [m for _, m in provider.sent] == [100, 200]
    u = _usage(gateway)
    assert (u["calls"], u["failures"], u["reasks"], u["never_valid"]) == (2, 2, 0, 1)


def test_a_longer_answer_that_does_not_fit_the_window_is_a_cut_error(clean_env: Path, tmp_path: Path):
    def answer(messages: list, max_tokens: int | None) -> tuple[str, str]:
        if max_tokens and max_tokens > 100:
            raise CustomLLMError(400, "This model's maximum context length is 150 tokens")
        return "{", "length"

    gateway, provider = _scripted_gateway(tmp_path, answer)
    with pytest.raises(AnswerCutError, match="does not fit its context window"):
        _ask(gateway)
    assert len(provider.sent) == 2


def test_a_cut_after_a_rejection_keeps_the_last_answer(clean_env: Path, tmp_path: Path):
    def answer(messages: list, max_tokens: int | None) -> tuple[str, str]:
        asked_again = any("<feedback>" in str(m["content"]) for m in messages)
        return ('{"status": "kno', "length") if asked_again else (json.dumps(ANSWER), "stop")

    def reject(value: ExtractAnswer) -> None:
        raise AnswerRejected("the snippet plays an illegal move")

    gateway, provider = _scripted_gateway(tmp_path, answer)
    result = _ask(gateway, check=reject)
    assert not result.valid and result.value.status == "knowledge" and "token limit" in result.error
    assert [m for _, m in provider.sent] == [100, 100, 200]


def test_more_room_stays_within_the_models_output_limit():
    assert more_room("openai/gpt-4o-mini", 1000, 1000) == 2000
    assert more_room("openai/gpt-4o-mini", 12000, 12000) == 16384
    assert more_room("openai/gpt-4o-mini", 16384, 16384) is None
    assert more_room("openai/gpt-4o-mini", None, 16384) is None
    assert more_room("local/qwen.gguf", None, 512) == 1024  # twice the local provider's default
    assert more_room("scripted/m", None, 6000) == 12000


def test_an_answer_as_qwen_writes_it_is_valid_at_the_first_try(clean_env: Path, tmp_path: Path):
    qwen = ("<think>\nThe text says to take the centre. Format: {\"status\": ...}\n```python\ndef act(s): ...\n```\n"
            "</think>\n\n```json\n{\"status\": \"Knowledge\", \"snippets\": [\"def act(s):\n\treturn 4\"]}\n```")
    gateway, _ = _scripted_gateway(tmp_path, lambda messages, max_tokens: (qwen, "stop"))
    answer = _ask(gateway)
    assert answer.valid and answer.attempts == 1
    assert answer.value.status == "knowledge" and answer.value.snippets[0].title == "act"
