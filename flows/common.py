"""What every flow shares: the per-process runtime (domain, gateway, store, embedder) and the task runner.

Tasks take plain inputs (the domain's name, the Settings, records) so that their cache key
(flows.caching) can recognise a finished task in a later run; the heavy objects they need are
rebuilt here once per process from those inputs.
"""

from __future__ import annotations

import functools
import json
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefect.task_runners import ThreadPoolTaskRunner

from uri_core.domain import Domain, load_domain
from uri_core.embed import Embedder
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import Gateway
from uri_core.settings import Settings
from uri_core.store import Store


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
    cache = ResponseCache(settings.llm_cache_location)
    gateway = Gateway(settings, domain_name, cache)
    embedder = Embedder(settings.embedding_model, cache=cache, api_base=settings.api_base)
    return Runtime(load_domain(domain_name), settings, gateway, store, embedder)


def runtime(domain: str, settings: Settings) -> Runtime:
    with _runtime_lock:
        return _runtime(domain, settings.model_dump_json())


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
