"""Every error uri raises on purpose derives from one root, uri_core.errors.UriError, and keeps the builtin it
derived from and the module it was imported from."""

from __future__ import annotations

import importlib
import inspect

import pytest

from uri_core import errors
from uri_core.errors import UriError

WHERE = {
    "uri_core.llm.errors": ("LLMError", "InvalidAnswerError", "AnswerCutError", "ProviderError",
                            "MissingCredentialsError", "FORMAT_ERROR"),
    "uri_core.llm.gateway": ("AnswerRejected", "ContentFilterError", "AuthenticationFailed"),
    "uri_core.llm.local": ("LocalModelError",),
    "uri_core.llm.context": ("ContextLengthError",),
    "uri_core.sim.pseudocode": ("InterpretError",),
    "uri_core.sim.engine": ("SimFault",),
    "uri_core.domain": ("DomainError", "IllegalAction", "InvalidState"),
    "uri_core.api": ("DomainError", "IllegalAction", "InvalidState"),
    "uri_core.understand.ingest": ("BookError",),
    "uri_core.rehearse.dataset": ("DatasetError",),
    "uri_core.store": ("WorkspaceError",),
    "flows.serve": ("DeploymentsError",),
}
BUILTIN = {"LLMError": RuntimeError, "DatasetError": RuntimeError, "WorkspaceError": RuntimeError,
           "DomainError": ValueError, "AnswerRejected": ValueError, "BookError": ValueError,
           "DeploymentsError": ValueError}


def test_every_error_class_of_the_errors_module_derives_from_the_root() -> None:
    classes = [c for _, c in inspect.getmembers(errors, inspect.isclass) if c.__module__ == errors.__name__]
    assert len(classes) >= 20
    assert all(issubclass(c, UriError) for c in classes), [c for c in classes if not issubclass(c, UriError)]


@pytest.mark.parametrize("module", sorted(WHERE))
def test_the_errors_stay_importable_where_they_were(module: str) -> None:
    found = importlib.import_module(module)
    for name in WHERE[module]:
        assert getattr(found, name) is getattr(errors, name), (module, name)


def test_each_error_keeps_its_builtin_so_existing_handlers_still_catch_it() -> None:
    for name, builtin in BUILTIN.items():
        assert issubclass(getattr(errors, name), builtin), name
    assert issubclass(errors.InvalidState, ValueError) and issubclass(errors.ContextLengthError, RuntimeError)
