"""Whether each role's model can be reached: known to litellm, and its API key in the environment.

litellm is imported only for a model that needs it (not for the in-process `sim/` and `local/` models,
nor one behind an `api_base`): the command line checks this before any work, and quickly.
"""

from __future__ import annotations

from collections.abc import Iterable

from uri_core.llm.errors import MissingCredentialsError, ProviderError
from uri_core.settings import Settings

IN_PROCESS_PREFIXES = ("sim/", "local/")


def check_credentials(settings: Settings, domain: str, roles: Iterable[str]) -> None:
    """Fail when a role's model is unknown to litellm or needs an API key that is not in the environment.
    Needs no gateway, so it runs before anything is written to the workspace."""
    for role in roles:
        rm = settings.role(role, domain)
        model = rm.model or ""
        if model.startswith(IN_PROCESS_PREFIXES) or rm.api_base:
            continue
        import litellm

        try:
            litellm.get_llm_provider(model)
            env = litellm.validate_environment(model=model)
        except Exception as err:  # litellm raises for models it cannot map to a provider
            raise ProviderError(f"unknown model {model!r} for role {role}: litellm knows no provider for it "
                                "(use provider/model, e.g. openai/gpt-4o-mini, or sim/<domain>)", stage=role) from err
        if not env.get("keys_in_environment", True):
            missing = ", ".join(env.get("missing_keys", [])) or "its API key"
            raise MissingCredentialsError(f"model {model!r} for role {role} needs {missing} in the environment",
                                          stage=role)
