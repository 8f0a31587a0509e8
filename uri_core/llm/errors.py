"""Typed errors of the LLM gateway. Each names the stage and the request it belongs to."""


class LLMError(RuntimeError):
    """Base class: something went wrong talking to a model."""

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


# The re-ask text for an answer that is not JSON of the required shape; the simulated provider
# recognises it, so that a re-ask after a format fault gives the answer a clean call would have.
FORMAT_ERROR = "the answer is not valid JSON for the required format"
