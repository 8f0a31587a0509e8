"""What every flow shares: the per-process runtime (domain, gateway, store, embedder) and task caching.

Tasks take plain, hashable inputs (the domain's name, the Settings, records) so that Prefect's
`INPUTS + TASK_SOURCE` cache policy can recognise a finished task in a later run; the heavy objects
they need are rebuilt here once per process from those inputs.
"""

from __future__ import annotations

import functools
import json
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefect.cache_policies import INPUTS, TASK_SOURCE
from prefect.task_runners import ThreadPoolTaskRunner

from uri_core.domain import Domain, load_domain
from uri_core.embed import Embedder
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import Gateway
from uri_core.settings import Settings, load_settings, preset_for
from uri_core.store import Store

TASK_RETRIES = 2


def settings_for(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                 overrides: dict[str, Any] | None = None) -> Settings:
    """The settings of one run: the domain's own variant of the preset where there is one (football-demo for
    football's demo); the workspace defaults to runs/<domain>-<preset>."""
    overrides = dict(overrides or {})
    if workspace is None and "home" not in overrides and "name" not in overrides \
            and not os.environ.get("URI_HOME") and not os.environ.get("URI_NAME"):
        overrides["name"] = f"{domain}-{preset}"
    return load_settings(preset=preset_for(domain, preset), model=model, home=workspace, **overrides)


def task_runner(settings: Settings) -> Any:
    """Threads by default; Dask (prefect-dask, a local cluster unless DASK_SCHEDULER_ADDRESS is set) to fan out."""
    if settings.task_runner == "dask":
        try:
            from prefect_dask import DaskTaskRunner
        except ImportError as err:
            raise RuntimeError("task_runner 'dask' needs prefect-dask: pip install prefect-dask") from err
        address = os.environ.get("DASK_SCHEDULER_ADDRESS")
        return DaskTaskRunner(address=address) if address else DaskTaskRunner(
            cluster_kwargs={"n_workers": 2, "threads_per_worker": 1, "processes": True})
    return ThreadPoolTaskRunner(max_workers=8)


@dataclass
class Runtime:
    domain: Domain
    settings: Settings
    gateway: Gateway
    store: Store
    embedder: Embedder

    @property
    def workspace(self) -> Path:
        return self.settings.workspace


_runtime_lock = threading.Lock()


@functools.lru_cache(maxsize=8)
def _runtime(domain_name: str, settings_json: str) -> Runtime:
    settings = Settings.model_validate_json(settings_json)
    ws = settings.workspace
    store = Store(ws)
    cache = ResponseCache(settings.llm_cache_path)
    gateway = Gateway(settings, domain_name, cache)
    embedder = Embedder(settings.embedding_model, cache=cache, api_base=settings.api_base)
    return Runtime(load_domain(domain_name), settings, gateway, store, embedder)


def runtime(domain: str, settings: Settings) -> Runtime:
    with _runtime_lock:
        return _runtime(domain, settings.model_dump_json())


def cached(task: Any, settings: Settings) -> Any:
    """`task` with its results persisted in the workspace and cached on its inputs and source."""
    root = settings.workspace / "prefect"
    return task.with_options(
        persist_result=True,
        result_storage=root / "results",
        cache_policy=(INPUTS + TASK_SOURCE).configure(key_storage=str(root / "cache-keys")),
        retries=TASK_RETRIES,
        retry_delay_seconds=[1, 5],
        retry_condition_fn=worth_retrying,
    )


def worth_retrying(task: Any, task_run: Any, state: Any) -> bool:
    """A task retry helps after transient trouble, never after bad credentials or a refused prompt."""
    from uri_core.llm.context import ContextLengthError
    from uri_core.llm.errors import MissingCredentialsError
    from uri_core.llm.gateway import AuthenticationFailed, ContentFilterError

    error = state.result(raise_on_failure=False)
    return not isinstance(error, AuthenticationFailed | MissingCredentialsError | ContentFilterError
                          | ContextLengthError)


def usage_rows(rt: Runtime, stage: str | None = None) -> list[dict[str, Any]]:
    rows = rt.gateway.usage()
    return [r for r in rows if stage is None or r["stage"] == stage]


def markdown_table(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "(none)"
    columns = list(dict.fromkeys(k for row in rows for k in row))

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return json.dumps(v) if isinstance(v, list | dict) else str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(row.get(c, "")) for c in columns) + " |" for row in rows]
    return "\n".join(lines)


def preflight(domain: str, settings: Settings, book: str | None = None) -> Runtime:
    """Fail before any work: an unknown domain, a missing API key, a bad book path, an unusable workspace."""
    from uri_core.llm.gateway import check_credentials
    from uri_core.settings import ROLES
    from uri_core.understand.ingest import book_files

    game = load_domain(domain)
    check_credentials(settings, domain, ROLES)
    book_files(Path(book) if book else game.book_path())
    return runtime(domain, settings)  # the first step that writes to the workspace
