"""`uri serve`: the deployments of deployments/prefect.yaml, served from one process (no pool, no worker).

The YAML is the one list of deployments: `prefect deploy --all` sends it to a work pool, and this module
turns the same entries into `RunnerDeployment`s for `prefect.serve`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import yaml
from prefect import Flow

from uri_core.errors import DeploymentsError

PREFECT_YAML = Path(__file__).resolve().parent.parent / "deployments" / "prefect.yaml"
PARAMETERS = ("domain", "preset", "model", "workspace")


def read_deployments(path: Path = PREFECT_YAML) -> list[dict[str, Any]]:
    if not path.is_file():
        raise DeploymentsError(f"no deployments file {path}")
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise DeploymentsError(f"{path} is not valid YAML: {err}") from err
    entries = spec.get("deployments") if isinstance(spec, dict) else None
    if not isinstance(entries, list) or not entries:
        raise DeploymentsError(f"{path} declares no deployments")
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or not entry.get("name") or ":" not in str(entry.get("entrypoint", "")):
            raise DeploymentsError(f"{path}: deployment {i} needs a name and an entrypoint 'file.py:flow'")
    return entries


def load_flow(entrypoint: str) -> Flow:
    """`flows/pipeline.py:pipeline_flow` -> the flow object of the installed package (any working directory)."""
    file, attr = entrypoint.split(":", 1)
    module = file.removesuffix(".py").replace("/", ".")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise DeploymentsError(f"entrypoint {entrypoint!r} names no flow: {err}") from err
    if not isinstance(obj, Flow):
        raise DeploymentsError(f"entrypoint {entrypoint!r} is not a Prefect flow")
    return obj


def runner_deployments(parameters: dict[str, Any] | None = None, schedules: bool = True,
                       path: Path = PREFECT_YAML) -> list[Any]:
    """One RunnerDeployment per YAML entry; `parameters` (None values ignored) replace the YAML's defaults."""
    given = {k: v for k, v in (parameters or {}).items() if v is not None}
    unknown = set(given) - set(PARAMETERS)
    if unknown:
        raise DeploymentsError(f"unknown deployment parameter(s) {', '.join(sorted(unknown))}; "
                               f"they are {', '.join(PARAMETERS)}")
    out = []
    for entry in read_deployments(path):
        crons = [s["cron"] for s in entry.get("schedules") or [] if isinstance(s, dict) and s.get("cron")]
        out.append(load_flow(entry["entrypoint"]).to_deployment(
            name=entry["name"], description=entry.get("description"), tags=entry.get("tags"),
            parameters={**(entry.get("parameters") or {}), **given},
            cron=crons[0] if crons and schedules else None))
    return out


def serve_all(parameters: dict[str, Any] | None = None, schedules: bool = True, limit: int | None = None) -> None:
    """Block, running every flow run triggered on these deployments (and their schedules)."""
    from prefect import serve

    serve(*runner_deployments(parameters, schedules), limit=limit)
