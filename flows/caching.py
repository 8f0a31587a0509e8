"""Task caching and retries: what makes a re-run reuse a finished task, and only when it should.

Prefect's `INPUTS + TASK_SOURCE` is not enough here: TASK_SOURCE hashes the task function's own text
only, not the uri code it calls; an input that cannot be hashed silently drops out of the key; and
with the whole Settings among the inputs, any setting (evaluate.games) re-runs every task. So the key
of a cached task (`StageKey`) holds:

- the task function's source;
- its inputs, except `settings` and those the task names in `exclude` (a book's path: its digest is an
  input too, so that the key holds what the book says, not where it lies);
- the settings fields the task reads (`uses`), and no others;
- the code version of its stage (`code_version`): uri's version, the versions of the libraries the
  stage computes with, and a hash of the files of the modules it runs, the game's package included.
  The LLM stages include the simulator's modules, whose answers change with them; the LLM response
  cache is keyed on the prompt, so such a re-run only pays for the prompts that changed.

A key that cannot be computed raises, and Prefect then runs the task without caching it.
Results are persisted in the workspace (`prefect/`): deleting a result there recomputes its task.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import json
import sys
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from prefect.cache_policies import TASK_SOURCE, CachePolicy
from pydantic_core import to_jsonable_python

import uri_core
from uri_core.domain import load_domain
from uri_core.settings import Settings

TASK_RETRIES = 2

# The settings an LLM call's answer depends on (the simulator's through its answer rates).
LLM_SETTINGS = ("model", "models", "api_base", "temperature", "extra", "seed", "max_reasks", "prompt_version", "sim")

GAME = "<game>"  # the package of the game's Domain class
STAGE_MODULES: dict[str, tuple[str, ...]] = {
    "ingest": ("uri_core.understand.ingest", "uri_core.schemas"),
    "understand": ("uri_core.understand", "uri_core.prompts", "uri_core.llm", "uri_core.sim", "uri_core.embed",
                   "uri_core.schemas", "uri_core.domain", GAME),
    "rehearse": ("uri_core.rehearse", "uri_core.prompts", "uri_core.llm", "uri_core.sim", "uri_core.embed",
                 "uri_core.store", "uri_core.schemas", "uri_core.domain", GAME),
    "introspect": ("uri_core.introspect", "uri_core.rehearse.dataset", "uri_core.schemas", "uri_core.domain", GAME),
}
STAGE_LIBRARIES: dict[str, tuple[str, ...]] = {"introspect": ("d3rlpy", "torch")}


def _module_files(name: str) -> list[tuple[str, Path]]:
    """(a location-free name, path) of every file of a module or package, found where its parent package was
    imported from; none for a module that does not exist (uri_core.sim before it is written)."""
    parent, _, leaf = name.rpartition(".")
    if parent:
        folders = [Path(f) for f in importlib.import_module(parent).__path__]
    else:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None and not spec.submodule_search_locations:
            return []
        folders = ([Path(f).parent for f in spec.submodule_search_locations] if spec.submodule_search_locations
                   else [Path(spec.origin).parent])
    for folder in folders:
        if (folder / leaf).is_dir():
            return [(f"{name}/{p.relative_to(folder / leaf)}", p) for p in (folder / leaf).rglob("*")
                    if p.is_file() and "__pycache__" not in p.parts]
        if (folder / f"{leaf}.py").is_file():
            return [(name, folder / f"{leaf}.py")]
    return []


def _game_package(domain: str | None) -> str:
    if domain is None:
        raise ValueError("this stage runs the game's code: its task needs a `domain` input")
    module = sys.modules[type(load_domain(domain)).__module__]
    return module.__package__ or module.__name__


@functools.cache
def code_version(stage: str, domain: str | None) -> str:
    """uri's version, the stage's libraries' versions and a hash of the files of the modules it runs."""
    digest = hashlib.sha256(f"uri {uri_core.__version__}\0".encode())
    for library in STAGE_LIBRARIES.get(stage, ()):
        try:
            digest.update(f"{library} {version(library)}\0".encode())
        except PackageNotFoundError:
            digest.update(f"{library} missing\0".encode())
    for module in STAGE_MODULES[stage]:
        for name, path in sorted(_module_files(_game_package(domain) if module == GAME else module)):
            digest.update(f"{name}\0".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def used_settings(settings: Settings, uses: tuple[str, ...]) -> dict[str, Any]:
    data = settings.model_dump(mode="json", include=set(uses))
    if "sim" in data:
        data["sim"] = settings.sim.answer_rates()  # its fault rates and latency change no valid answer
    return data


def _hash(obj: Any) -> str:
    return hashlib.sha256(json.dumps(to_jsonable_python(obj), sort_keys=True).encode()).hexdigest()


@dataclass
class StageKey(CachePolicy):
    """The cache key of one task of a stage (module docstring)."""

    stage: str = ""
    uses: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()

    def compute_key(self, task_ctx: Any, inputs: dict[str, Any], flow_parameters: dict[str, Any],
                    **kwargs: Any) -> str:
        settings = inputs.get("settings")
        return _hash({
            "source": TASK_SOURCE.compute_key(task_ctx, inputs, flow_parameters),
            "inputs": {k: v for k, v in inputs.items() if k != "settings" and k not in self.exclude},
            "settings": used_settings(settings, self.uses) if settings is not None else None,
            "code": code_version(self.stage, inputs.get("domain")),
        })


def cached(task: Any, settings: Settings, stage: str, uses: tuple[str, ...] = (),
           exclude: tuple[str, ...] = ()) -> Any:
    """`task` with its result persisted in the workspace and cached on its StageKey, retried on transient
    trouble only. Each result lies with its record under prefect/results/<key>: a record kept apart (Prefect's
    key_storage) names its result by absolute path, which breaks once the workspace is moved or copied."""
    return task.with_options(
        persist_result=True,
        result_storage=settings.workspace / "prefect" / "results",
        cache_policy=StageKey(stage=stage, uses=uses, exclude=exclude),
        retries=TASK_RETRIES,
        retry_delay_seconds=[1, 5],
        retry_condition_fn=worth_retrying,
    )


# Permanent even though an OSError: a retry reads the same missing or forbidden file.
_PERMANENT_OS_ERRORS = (FileNotFoundError, FileExistsError, IsADirectoryError, NotADirectoryError, PermissionError)


def is_transient(error: BaseException) -> bool:
    """A provider fault that outlasted the call-level retries (a timeout, a rate limit, a 5xx, a dropped
    connection), or an OS-level hiccup. Bad input (a BookError, a DomainError, a ValueError of a
    validation), an answer that never validated, a refused request and refused credentials are not."""
    from uri_core.errors import ProviderError

    if isinstance(error, ProviderError):
        from uri_core.llm.gateway import TRANSIENT

        return isinstance(error.__cause__, TRANSIENT)
    return isinstance(error, OSError) and not isinstance(error, _PERMANENT_OS_ERRORS)


def worth_retrying(task: Any, task_run: Any, state: Any) -> bool:
    """Prefect's retry condition: retry a task only after transient trouble."""
    return is_transient(state.result(raise_on_failure=False))
