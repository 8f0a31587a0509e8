"""Context-length handling: a prompt too long for its model is cut at a paragraph boundary (where the
caller names a section that may be cut) or refused with a clear message, never sent to fail.

The window is the role's configured one where it has one (extra.max_input_tokens; for Ollama extra.num_ctx,
which is also sent to the server), else the model's own. Ollama's window holds the answer too, and a
prompt past it is cut by the server without a word, so an Ollama model with no window configured is held to
Ollama's smallest default.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import litellm

from uri_core.errors import ContextLengthError
from uri_core.paragraphs import split_paragraphs
from uri_core.settings import SIM_PREFIX

Messages = list[dict[str, Any]]

OLLAMA_PREFIXES = ("ollama/", "ollama_chat/")
# Ollama's num_ctx where neither the request nor the server sets one (its default below 24 GiB of VRAM)
OLLAMA_DEFAULT_NUM_CTX = 4096


def _is_local(model: str) -> bool:
    return model.startswith("local/")


def _is_ollama(model: str) -> bool:
    return model.startswith(OLLAMA_PREFIXES)


def _window_holds_answer(model: str, extra: dict[str, Any]) -> bool:
    """Whether the window is a llama.cpp context, shared by the prompt and the answer (a local model's n_ctx,
    Ollama's num_ctx), rather than a limit on the prompt alone (max_input_tokens)."""
    return _is_local(model) or (_is_ollama(model) and not extra.get("max_input_tokens"))


def context_window(model: str, extra: dict[str, Any] | None = None) -> int | None:
    """The most prompt tokens `model` takes, where known: the configured max_input_tokens, the GGUF's n_ctx,
    Ollama's num_ctx (configured, or its default), or litellm's max_input_tokens."""
    extra = extra or {}
    if extra.get("max_input_tokens"):
        return int(extra["max_input_tokens"])
    if _is_ollama(model):
        return int(extra.get("num_ctx") or OLLAMA_DEFAULT_NUM_CTX)
    if _is_local(model):
        from uri_core.llm import local
        return local.context_window(model, extra.get("n_ctx"))
    if model.startswith(SIM_PREFIX):
        return None
    return _model_info(model, "max_input_tokens")


def output_limit(model: str) -> int | None:
    """The most answer tokens `model` gives, where litellm knows it (its max_output_tokens)."""
    if _is_local(model) or model.startswith(SIM_PREFIX):
        return None
    return _model_info(model, "max_output_tokens")


def _model_info(model: str, key: str) -> int | None:
    """One token count of litellm's model map, None where it has no such figure for `model`."""
    try:
        info = litellm.get_model_info(model)
    except Exception:  # litellm raises for models it has not mapped; their figures are unknown
        return None
    value = info.get(key)
    return int(value) if value else None


def token_counter(model: str, extra: dict[str, Any] | None = None) -> Callable[[Messages], int]:
    """How `model` counts a prompt's tokens (its own tokenizer for a local model, litellm's otherwise)."""
    if _is_local(model):
        from uri_core.llm import local
        n_ctx = (extra or {}).get("n_ctx")
        return lambda messages: local.count_tokens(model, messages, n_ctx)
    return lambda messages: int(litellm.token_counter(model=model, messages=messages))


def _cut(messages: Messages, tag: str, keep: int) -> Messages | None:
    """The messages with section <tag> of the first user message cut to its last `keep` paragraphs: the cut section
    is the context before the text a prompt asks about (extraction's <context>), so the nearest paragraphs stay."""
    out = [dict(m) for m in messages]
    for message in out:
        if message.get("role") != "user":
            continue
        content = str(message.get("content", ""))
        found = re.search(rf"<{tag}>\n?(.*?)\n?</{tag}>", content, re.DOTALL)
        if found is None:
            return None
        paragraphs = split_paragraphs(found.group(1))
        if keep >= len(paragraphs) or keep < 1:
            return None
        body = "\n\n".join(paragraphs[-keep:])
        message["content"] = content[:found.start(1)] + body + content[found.end(1):]
        return out
    return None


def answer_reserve(model: str, max_tokens: int | None) -> int:
    """Tokens kept free for the answer: a local model's window holds prompt and answer together."""
    if max_tokens:
        return max_tokens
    if _is_local(model):
        from uri_core.llm.local import DEFAULT_MAX_TOKENS
        return DEFAULT_MAX_TOKENS
    return 0


def fit(model: str, messages: Messages, *, max_tokens: int | None = None, cut: str | None = None,
        extra: dict[str, Any] | None = None, stage: str = "", role: str = "") -> Messages:
    """`messages` if they fit the model's window less the answer's tokens; else, where `cut` names a
    section, that section cut at the last paragraph boundary that fits; else ContextLengthError, which names
    the role, the prompt's tokens and the window."""
    extra = extra or {}
    window = context_window(model, extra)
    if window is None:
        return messages
    reserve = answer_reserve(model, max_tokens) if _window_holds_answer(model, extra) else 0
    budget = window - reserve
    count = token_counter(model, extra)
    used = count(messages)
    if used <= budget:
        return messages
    if cut:
        n_paragraphs = _paragraph_count(messages, cut)
        for keep in range(n_paragraphs - 1, 0, -1):
            shorter = _cut(messages, cut, keep)
            if shorter is not None and count(shorter) <= budget:
                return shorter
    where = f" even cut to one paragraph of <{cut}>" if cut else ""
    raise ContextLengthError(
        f"the {role or 'LLM'} prompt of {used} tokens does not fit {model}'s context window of {window} tokens "
        f"({reserve} kept for the answer){where}; {_longer_window_hint(model, role, extra)}", stage=stage)


def _longer_window_hint(model: str, role: str, extra: dict[str, Any]) -> str:
    """What the user can do about a prompt too long for the window."""
    if _is_ollama(model) and not extra.get("max_input_tokens"):
        where = f"models.{role}.extra" if role else "extra"
        configured = "" if extra.get("num_ctx") else f" (none is set: Ollama's default {OLLAMA_DEFAULT_NUM_CTX})"
        return f"give the model a longer window with {where}.num_ctx{configured}, or shorter input"
    return "use a model with a longer context, or shorter input (understand.max_segment_chars)"


def _paragraph_count(messages: Messages, tag: str) -> int:
    for message in messages:
        if message.get("role") == "user":
            found = re.search(rf"<{tag}>\n?(.*?)\n?</{tag}>", str(message.get("content", "")), re.DOTALL)
            return len(split_paragraphs(found.group(1))) if found else 0
    return 0


def is_context_error(err: Exception) -> bool:
    """A provider's refusal that means the prompt was too long."""
    if isinstance(err, litellm.ContextWindowExceededError):
        return True
    return bool(re.search(r"context (length|window)|maximum context|too many tokens|prompt is too long",
                          str(err), re.I))
