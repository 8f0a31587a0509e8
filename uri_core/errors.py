"""Every error uri raises on purpose, under one root: `except UriError` catches any of them.

Each also derives from the builtin it was before (ValueError for bad input, RuntimeError for a failure), so code
that catches those keeps working. The modules that raise them import them from here and keep their names.
"""

from __future__ import annotations


class UriError(Exception):
    """The root: something uri cannot do or refuses to do; the message says what and where."""


# ------------------------------------------------------------------ the LLM gateway
class LLMError(UriError, RuntimeError):
    """Something went wrong talking to a model. Each names the stage and the request it belongs to."""

    def __init__(self, message: str, *, stage: str = "", request_key: str = "") -> None:
        self.stage = stage
        self.request_key = request_key
        where = f"[{stage}] " if stage else ""
        key = f" (request {request_key[:12]})" if request_key else ""
        super().__init__(f"{where}{message}{key}")


class InvalidAnswerError(LLMError):
    """The model's answer did not parse or validate after the bounded number of re-asks."""


class AnswerCutError(InvalidAnswerError):
    """The provider stopped the answer at its token limit (finish_reason "length"), even when asked again
    with more room."""


class ProviderError(LLMError):
    """The provider refused or failed the call (after retries where a retry made sense)."""


class MissingCredentialsError(LLMError):
    """A model needs an API key that is not set in the environment."""


class ContentFilterError(ProviderError):
    """The provider's content filter refused the prompt or cut the answer."""


class AuthenticationFailed(ProviderError):
    """The provider rejected the credentials (401/403): retrying cannot help."""


class ContextLengthError(ProviderError):
    """The prompt does not fit the model's context window."""


class LocalModelError(ProviderError):
    """The local model cannot be found or loaded."""


class AnswerRejected(UriError, ValueError):
    """Raised by a caller's check when a well-formed answer is wrong for the game (an illegal move...)."""


# The re-ask text for an answer that is not JSON of the required shape; the simulated provider
# recognises it, so that a re-ask after a format fault gives the answer a clean call would have.
FORMAT_ERROR = "the answer is not valid JSON for the required format"


# ------------------------------------------------------------------ the simulated provider
class SimFault(UriError):
    """A fault the simulator was asked to inject; carries an HTTP-like status code."""

    def __init__(self, status_code: int, message: str, retry_after: float | None = None) -> None:
        super().__init__(message)
        self.status_code = status_code
        self.retry_after = retry_after


class InterpretError(UriError):
    """The pseudocode cannot be parsed or run; the message says where and why."""


# ------------------------------------------------------------------ games, books, workspaces
class DomainError(UriError, ValueError):
    """An LLM's proposal is wrong for the game; the message says what is wrong."""


class IllegalAction(DomainError):
    pass


class InvalidState(DomainError):
    pass


class BookError(UriError, ValueError):
    """A book file that cannot be read as paragraphs; the message names the file and line."""


class DatasetError(UriError, RuntimeError):
    """The imaginary dataset cannot be read or written as it is."""


class WorkspaceError(UriError, RuntimeError):
    """The workspace cannot be used as it is (not writable, another schema version...)."""


class DeploymentsError(UriError, ValueError):
    """deployments/prefect.yaml is missing, malformed, or names a flow that does not exist."""
