"""Ablations as settings of the same pipeline, evaluated the same way (issue: URI vs its parts).

- uri: CIQL at the default error rates (the main run);
- cql: plain CQL on the same data (eta_T = eta_R = 0);
- uri @0.3 and cql @0.3: both with the simulated dynamics and reward error rates raised to 0.3.
The simulated LLM-as-agent with URI's knowledge (the behaviour the data came from) is in every
evaluation table as `llm-behaviour`. Variants live under <workspace>/ablations/ and share the main
workspace's LLM cache: what a variant asks the same way is not asked twice.
"""

from __future__ import annotations

import re
from typing import Any

from flows.common import task_runner
from flows.pipeline import pipeline_flow
from flows.preflight import settings_for
from flows.reports import write_json

NOISY = {"dynamics_error_rate": 0.3, "reward_error_rate": 0.3}
VARIANTS: dict[str, dict[str, Any]] = {
    "uri (CIQL)": {},
    "plain CQL": {"introspect": {"eta_t": 0.0, "eta_r": 0.0}},
    "uri (CIQL), errors 0.3": {"sim": NOISY},
    "plain CQL, errors 0.3": {"sim": NOISY, "introspect": {"eta_t": 0.0, "eta_r": 0.0}},
}


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def run_ablations(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                  book: str | None = None) -> list[dict[str, Any]]:
    base = settings_for(domain, preset, model, workspace, book=book)
    rows: list[dict[str, Any]] = []
    for name, overrides in VARIANTS.items():
        ws = base.workspace if not overrides else base.workspace / "ablations" / _slug(name)
        merged = {**overrides, "llm_cache": str(base.llm_cache_path)}
        settings = settings_for(domain, preset, model, str(ws), merged)
        summary = pipeline_flow.with_options(task_runner=task_runner(settings))(domain, preset, model, str(ws),
                                                                                book, merged)
        for r in summary["evaluation"]:
            rows.append({"variant": name, **r})
    write_json(base.workspace / "reports" / "ablations.json", rows)
    return rows
