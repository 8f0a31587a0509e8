"""The LLM gateway's errors and its format re-ask text, by the names the gateway's callers import; they are
defined in uri_core.errors under the root UriError."""

from uri_core.errors import (
    FORMAT_ERROR,
    AnswerCutError,
    InvalidAnswerError,
    LLMError,
    MissingCredentialsError,
    ProviderError,
)

__all__ = ["FORMAT_ERROR", "AnswerCutError", "InvalidAnswerError", "LLMError", "MissingCredentialsError",
           "ProviderError"]
