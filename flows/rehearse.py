"""Rehearsing flow: scopes for every piece, then imaginary rollouts batch by batch into Parquet."""

from __future__ import annotations

import logging
import time
from collections import Counter
from typing import Any, NamedTuple

from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact, create_progress_artifact, update_progress_artifact

from flows.caching import LLM_SETTINGS, cached
from flows.common import markdown_table, runtime, usage_rows
from flows.preflight import settings_for
from flows.reports import usage_delta, write_json
from uri_core.rehearse.dataset import read_dataset, write_batch
from uri_core.rehearse.retrieve import Retriever
from uri_core.rehearse.rollout import Rehearsal, rollout_batch, trajectory_ids
from uri_core.rehearse.scope import scope_kind, scope_text
from uri_core.rehearse.starts import start_states
from uri_core.schemas import KINDS, Knowledge, Scope, Transition
from uri_core.settings import Settings

SCOPE_USES = ("rehearse", *LLM_SETTINGS)
ROLLOUT_USES = ("rehearse", "embedding_model", *LLM_SETTINGS)


@task(task_run_name="scope {kind} ({n} pieces)")
def scope_task(domain: str, settings: Settings, kind: str, pieces: list[Knowledge], n: int) -> list[Scope]:
    rt = runtime(domain, settings)
    return rt.gateway.run(scope_kind(pieces, kind, rt.gateway, rt.domain, settings))


class RolloutBatch(NamedTuple):
    """One batch's transitions, and per kind the instantiations in it that never gave usable code."""

    transitions: list[Transition]
    instantiate_failures: dict[str, int]


@task(task_run_name="rollout batch {batch} ({first}-{last})")
def rollout_task(domain: str, settings: Settings, batch: int, first: int, last: int, ids: list[str],
                 initial_states: list[dict], knowledge_ids: list[str]) -> RolloutBatch:
    """`knowledge_ids` is in the inputs so that new knowledge invalidates cached rollouts."""
    rt = runtime(domain, settings)
    retriever = Retriever(rt.store, rt.embedder, settings.rehearse.retrieval, settings.rehearse.n_ret)
    r = Rehearsal(rt.domain, rt.gateway, retriever, settings)
    transitions = rt.gateway.run(rollout_batch(r, ids, initial_states))
    return RolloutBatch(transitions, dict(r.instantiate_failures))


def instantiate_failures(batches: list[dict[str, int]], log: logging.Logger | logging.LoggerAdapter) -> dict[str, int]:
    """Per kind (every kind named, 0 where none failed), the batches' instantiations that never validated;
    a warning in `log` where there are any."""
    total: Counter[str] = Counter({k: 0 for k in KINDS})
    for failures in batches:
        total.update(failures)
    if any(total.values()):
        log.warning("instantiations that never gave valid code, per kind (their steps went without that "
                    "knowledge): %s", dict(total))
    return dict(total)


def dataset_dir(settings: Settings):
    return settings.workspace / "datasets" / "imaginary"


def dataset_summary(table) -> dict[str, Any]:
    n = table.num_rows
    valid = sum(a and s for a, s in zip(table.column("action_valid").to_pylist(),
                                       table.column("state_valid").to_pylist(), strict=True))
    return {"transitions": n, "trajectories_with_transitions": len(set(table.column("trajectory_id").to_pylist())),
            "valid_fraction": round(valid / n, 4) if n else 0.0}


def run_rehearse(domain: str, settings: Settings) -> dict[str, Any]:
    log = get_run_logger()
    rt = runtime(domain, settings)
    started, before = time.perf_counter(), usage_rows(rt, "rehearse")
    knowledge = {k: rt.store.knowledge(k) for k in KINDS}
    if not settings.rehearse.use_knowledge:
        knowledge = {k: [] for k in KINDS}
    elif not any(knowledge.values()):
        raise RuntimeError(f"no knowledge in {rt.store.path}: run the understand stage first")

    scope = cached(scope_task, settings, "rehearse", SCOPE_USES)
    scope_futures = [scope.submit(domain, settings, k, knowledge[k], len(knowledge[k])) for k in KINDS
                     if knowledge[k]]
    scopes = [s for fut in scope_futures for s in fut.result()]
    rt.store.replace_scopes(scopes, rt.embedder.embed([scope_text(s) for s in scopes]))
    log.info("scopes: %s", {k: len(knowledge[k]) for k in KINDS})

    cfg = settings.rehearse
    ids = trajectory_ids(domain, settings.seed, cfg.trajectories)
    initial = start_states(rt.domain, cfg.trajectories, settings.seed, cfg.sampled_starts)
    all_ids = sorted(p.id for ps in knowledge.values() for p in ps)
    rollout = cached(rollout_task, settings, "rehearse", ROLLOUT_USES)
    batches = list(range(0, cfg.trajectories, cfg.batch_size))
    futures = [rollout.submit(domain, settings, b, start, min(start + cfg.batch_size, cfg.trajectories) - 1,
                              ids[start:start + cfg.batch_size], initial[start:start + cfg.batch_size], all_ids)
               for b, start in enumerate(batches)]
    progress = create_progress_artifact(progress=0.0, key="rehearse-progress",
                                        description=f"rollout batches of {domain}")
    folder = dataset_dir(settings)
    failures = []
    for done, (b, fut) in enumerate(zip(range(len(batches)), futures, strict=True), start=1):
        result = fut.result()
        write_batch(folder, b, result.transitions)
        failures.append(result.instantiate_failures)
        update_progress_artifact(progress, progress=100.0 * done / len(batches))
    # drop files of batches beyond this run's count (a smaller re-run must not keep old data)
    for stale in sorted(folder.glob("batch-*.parquet"))[len(batches):]:
        stale.unlink()

    table = read_dataset(folder)
    # trajectories rolled out, and (in the dataset summary) those with at least one transition: a model whose
    # first answer never parses leaves a trajectory empty
    summary = {"trajectories": cfg.trajectories, **dataset_summary(table),
               "instantiate_failures": instantiate_failures(failures, log)}
    usage = usage_delta(before, usage_rows(rt, "rehearse"))
    per_role = {u["role"]: round(u["calls"] / max(1, summary["transitions"]), 3) for u in usage}
    summary.update({"calls_per_transition": per_role, "usage": usage,
                    "cache_hits": sum(u["cache_hits"] for u in usage),
                    "seconds": round(time.perf_counter() - started, 2)})
    create_markdown_artifact(key="rehearse-llm-usage", markdown="# LLM usage: rehearse\n\n" + markdown_table(usage))
    create_markdown_artifact(key="rehearse-dataset", markdown="# Imaginary dataset\n\n" + markdown_table(
        [{k: v for k, v in summary.items() if k in ("transitions", "trajectories", "valid_fraction")}]))
    write_json(rt.workspace / "reports" / "rehearse.json", summary)
    return summary


@flow(name="rehearse", flow_run_name="rehearse {domain}", log_prints=True)
def rehearse_flow(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                  overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    settings = settings_for(domain, preset, model, workspace, overrides)
    return run_rehearse(domain, settings)
