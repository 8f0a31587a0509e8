"""The main job: understand, rehearse, introspect, evaluate; each stage reuses what the workspace holds."""

from __future__ import annotations

import time
from typing import Any

from prefect import flow, get_run_logger
from prefect.artifacts import create_markdown_artifact

from flows.common import markdown_table, runtime, task_runner, usage_rows
from flows.evaluate import run_evaluate
from flows.introspect import run_introspect
from flows.preflight import settings_for
from flows.rehearse import run_rehearse
from flows.reports import totals, usage_delta, write_json
from flows.understand import run_understand
from uri_core.estimate import estimate, side_by_side
from uri_core.settings import ROLES, Settings


def _stage(rt, fn, *args) -> tuple[Any, dict[str, Any]]:
    before, started = usage_rows(rt), time.perf_counter()
    result = fn(*args)
    usage = usage_delta(before, usage_rows(rt))
    t = totals(usage)
    figures = {"calls": int(t["calls"]), "cache_hits": int(t["cache_hits"]), "reasks": int(t["reasks"]),
               "failures": int(t["failures"]), "valid_first": int(t["valid_first"]),
               "valid_after_reask": int(t["valid_after_reask"]), "never_valid": int(t["never_valid"]),
               "tokens": int(t["prompt_tokens"] + t["completion_tokens"]), "cost": round(t["cost"], 6),
               "seconds": round(time.perf_counter() - started, 2), "usage": usage}
    return result, figures


def run_pipeline(domain: str, settings: Settings, book: str | None = None) -> dict[str, Any]:
    log = get_run_logger()
    rt = runtime(domain, settings)
    rt.gateway.check_credentials(ROLES)
    stages: dict[str, dict[str, Any]] = {}
    understood, stages["understand"] = _stage(rt, run_understand, domain, settings, book)
    rehearsed, stages["rehearse"] = _stage(rt, run_rehearse, domain, settings)
    introspected, stages["introspect"] = _stage(rt, run_introspect, domain, settings)
    evaluation, stages["evaluate"] = _stage(rt, run_evaluate, domain, settings, introspected["checkpoints"])
    stages["understand"].update(segments=understood["segments"], knowledge=understood["final"],
                                rounds=understood["counts"],
                                **({"reading": understood["reading"]} if "reading" in understood else {}))
    stages["rehearse"].update({k: rehearsed[k] for k in ("transitions", "trajectories",
                                                         "trajectories_with_transitions", "valid_fraction",
                                                         "calls_per_transition", "instantiate_failures")})
    stages["introspect"].update({k: introspected[k] for k in ("r_t_mean", "r_r_mean", "steps")})
    run_usage = [row for s in stages.values() for row in s.pop("usage")]
    summary = {
        "domain": domain, "preset": settings.preset, "workspace": str(settings.workspace),
        "models": {role: settings.role(role, domain).model for role in ROLES},
        "evaluation": evaluation, "stages": stages,
        "estimate_vs_actual": side_by_side(estimate(settings, rt.domain), run_usage),
        **({"sim_deviations": dict(sorted(rt.gateway.sim.engine.deviations.items()))}
           if settings.sim.realistic.on else {}),
        "reports": str(settings.workspace / "reports"),
    }
    write_json(settings.workspace / "reports" / "summary.json", summary)
    (settings.workspace / "reports" / "summary.md").write_text(
        f"# uri {domain} ({settings.preset})\n\n## Evaluation\n\n{markdown_table(evaluation)}\n\n## Stages\n\n"
        + markdown_table([{"stage": k, **{f: v for f, v in s.items() if not isinstance(v, dict | list)}}
                          for k, s in stages.items()]) + "\n")
    create_markdown_artifact(key="pipeline-stages", markdown="# Stages\n\n" + markdown_table(
        [{"stage": k, **{f: v for f, v in s.items() if not isinstance(v, dict | list)}} for k, s in stages.items()]))
    log.info("summary written to %s", settings.workspace / "reports" / "summary.json")
    return summary


@flow(name="pipeline", flow_run_name="{domain} pipeline ({preset})", log_prints=True)
def pipeline_flow(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                  book: str | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    settings = settings_for(domain, preset, model, workspace, overrides, book)
    return run_pipeline(domain, settings, book)


def run(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
        book: str | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the pipeline flow with the task runner its settings name."""
    settings = settings_for(domain, preset, model, workspace, overrides, book)
    return pipeline_flow.with_options(task_runner=task_runner(settings))(domain, preset, model, workspace, book,
                                                                        overrides)
