"""Whether each role's model can be reached: known to litellm, and its API key in the environment.

litellm is imported only for a model that needs it (not for the in-process `sim/` and `local/` models,
nor one behind an `api_base`): the command line checks this before any work, and quickly. Importing litellm
takes seconds, so a model of a common provider whose key is missing is refused before it (PROVIDER_KEYS).
"""

from __future__ import annotations

import os
from collections.abc import Iterable

from uri_core.errors import MissingCredentialsError, ProviderError
from uri_core.settings import LOCAL_PREFIX, SIM_PREFIX, Settings

IN_PROCESS_PREFIXES = (SIM_PREFIX, LOCAL_PREFIX)
# the keys litellm's validate_environment accepts for these providers' models (any one of a provider's)
PROVIDER_KEYS = {"openai": ("OPENAI_API_KEY",), "anthropic": ("ANTHROPIC_API_KEY", "ANTHROPIC_AUTH_TOKEN"),
                 "gemini": ("GEMINI_API_KEY", "GOOGLE_API_KEY"), "mistral": ("MISTRAL_API_KEY",),
                 "groq": ("GROQ_API_KEY",), "deepseek": ("DEEPSEEK_API_KEY",), "cohere": ("COHERE_API_KEY",),
                 "openrouter": ("OPENROUTER_API_KEY",)}


def check_credentials(settings: Settings, domain: str, roles: Iterable[str]) -> None:
    """Fail when a role's model is unknown to litellm or needs an API key that is not in the environment.
    Needs no gateway, so it runs before anything is written to the workspace."""
    for role in roles:
        rm = settings.role(role, domain)
        model = rm.model or ""
        if model.startswith(IN_PROCESS_PREFIXES) or rm.api_base:
            continue
        keys = PROVIDER_KEYS.get(model.split("/", 1)[0]) if "/" in model else None
        if keys and not any(key in os.environ for key in keys):
            raise MissingCredentialsError(f"model {model!r} for role {role} needs {' or '.join(keys)} in the "
                                          "environment", stage=role)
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
