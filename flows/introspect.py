"""Introspecting flow: uncertainty of the imaginary data, then Conservative Imaginary Q-Learning."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact

from flows.caching import cached
from flows.common import markdown_table, runtime
from flows.preflight import settings_for
from flows.rehearse import dataset_dir
from flows.reports import plot_tsne, write_json
from uri_core.domain import require_symmetries
from uri_core.rehearse.dataset import arrays, read_dataset, write_table
from uri_core.settings import Settings

INTROSPECT_USES = ("introspect", "seed")


def dataset_fingerprint(folder: Path) -> str:
    """A hash of the batch files' bytes: the cache key of everything trained on them."""
    digest = hashlib.sha256()
    for path in sorted(Path(folder).glob("batch-*.parquet")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


@task(task_run_name="fit uncertainty ensemble ({n} transitions)")
def uncertainty_task(domain: str, settings: Settings, fingerprint: str, n: int) -> dict[str, Any]:
    """The paper's R_T, R_R and the row-level residual scores of every trainable transition, and the ensemble's
    report (uri_core.introspect.diagnostics.ensemble_report)."""
    from uri_core.introspect.diagnostics import ensemble_report
    from uri_core.introspect.ensemble import fit_ensemble, residual_scores, uncertainties

    rt = runtime(domain, settings)
    log = get_run_logger()
    a = arrays(trainable(read_dataset(dataset_dir(settings)), rt.domain.n_actions))

    def progress(epoch: int, train_nll: float, improved: int) -> None:
        log.info("ensemble epoch %d of at most %d: training NLL %.2f, %d of %d members improved on the holdout",
                 epoch, settings.introspect.ens_epochs, train_nll, improved, settings.introspect.n_ens)

    ens = fit_ensemble(a["obs"], a["actions"], a["next_obs"], a["rewards"], rt.domain.n_actions, settings.introspect,
                       settings.seed, progress)
    r_t, r_r = uncertainties(ens, a["obs"], a["actions"])
    res_t, res_r = residual_scores(ens, a["obs"], a["actions"], a["next_obs"], a["rewards"])
    return {"std": (r_t, r_r), "residual": (res_t, res_r), "ensemble": ensemble_report(ens, a["obs"], a["actions"])}


@task(task_run_name="train CIQL ({steps} steps)")
def ciql_task(domain: str, settings: Settings, fingerprint: str, steps: int, eta_t: float,
              eta_r: float) -> list[str]:
    """The checkpoints' paths relative to the workspace (a copied workspace's cached result is its own)."""
    from uri_core.introspect.augment import augment_symmetries
    from uri_core.introspect.ciql import train_ciql

    rt = runtime(domain, settings)
    table = read_dataset(settings.workspace / "datasets" / "imaginary_scored.parquet")
    if settings.introspect.augment_symmetries:
        table = augment_symmetries(table, rt.domain)
    a = arrays(table)
    cfg = settings.introspect.model_copy(update={"eta_t": eta_t, "eta_r": eta_r})
    paths = train_ciql(a["obs"], a["actions"], a["rewards"], a["terminals"], a["timeouts"], rt.domain.n_actions, cfg,
                       models_dir(settings), settings.seed, next_obs=a["next_obs"],
                       r_t=table.column("r_t").to_numpy(), r_r=table.column("r_r").to_numpy())
    return [str(Path(p).relative_to(settings.workspace)) for p in paths]


def trainable(table: pa.Table, n_actions: int) -> pa.Table:
    """The transitions whose action lies in the action space (an illegal move kept for the record may not);
    such a move always ends its trajectory, so dropping it leaves the trajectory cut, not broken."""
    actions = table.column("action")
    return table.filter(pc.and_(pc.greater_equal(actions, 0), pc.less(actions, n_actions)))


def models_dir(settings: Settings) -> Path:
    """One folder per variant of the backup, so that an ablation never overwrites another's checkpoints."""
    c = settings.introspect
    kind = "" if c.uncertainty == "std" else f"-{c.uncertainty}"
    images = "-symmetries" if c.augment_symmetries else ""
    return (settings.workspace / "models"
            / f"ciql{kind}-etaT{_g(c.eta_t)}-etaR{_g(c.eta_r)}-alpha{c.alpha:g}{images}")


def _g(eta: float | str) -> str:
    return eta if isinstance(eta, str) else f"{eta:g}"


def run_introspect(domain: str, settings: Settings) -> dict[str, Any]:
    from uri_core.introspect.diagnostics import fault_report, penalty_report, summary, warnings
    from uri_core.introspect.penalty import penalty_weights

    log = get_run_logger()
    started = time.perf_counter()
    folder = dataset_dir(settings)
    rt = runtime(domain, settings)
    cfg = settings.introspect
    if cfg.augment_symmetries:
        require_symmetries(rt.domain)
    full = read_dataset(folder)
    table = trainable(full, rt.domain.n_actions)
    if table.num_rows < full.num_rows:
        log.warning("%d transitions name an action outside the action space; they are not trained on",
                    full.num_rows - table.num_rows)
    if full.num_rows == 0:
        raise RuntimeError(f"no transitions in {folder}: every trajectory ended at its first step (the model's "
                           "answers were never valid; see reports/rehearse.json), so there is nothing to train on")
    if table.num_rows == 0:
        raise RuntimeError(f"no trainable transitions in {folder}: every imagined action was out of range")
    fingerprint = dataset_fingerprint(folder)
    scores = cached(uncertainty_task, settings, "introspect", INTROSPECT_USES)(domain, settings, fingerprint,
                                                                                table.num_rows)
    r_t, r_r = scores[cfg.uncertainty]
    a = arrays(table)
    eta_t, eta_r = penalty_weights(a["rewards"], r_t, r_r, cfg)
    scored = table.append_column("r_t", pa.array(r_t, pa.float32())).append_column("r_r", pa.array(r_r, pa.float32()))
    write_table(settings.workspace / "datasets" / "imaginary_scored.parquet", scored)
    penalty = penalty_report(a["rewards"], r_t, r_r, eta_t, eta_r)
    diagnostics = {"uncertainty": cfg.uncertainty, "r_t": summary(r_t), "r_r": summary(r_r), **penalty,
                   "ensemble": scores["ensemble"],
                   "faults": fault_report(table.column("sim_fault").to_pylist(), *scores["std"], scores["residual"],
                                          keys=list(zip(table.column("state_json").to_pylist(),
                                                        table.column("action").to_pylist(), strict=True)))}
    diagnostics["warnings"] = warnings(r_t, r_r, penalty)
    log.info("uncertainty (%s): R_T mean %.3f (cv %.2f), R_R mean %.3f (cv %.2f); eta_T %.4g, eta_R %.4g; mean "
             "penalty %.3f against the rewards' std %.3f", cfg.uncertainty, r_t.mean(), diagnostics["r_t"]["cv"],
             r_r.mean(), diagnostics["r_r"]["cv"], eta_t, eta_r, penalty["penalty"]["mean"], penalty["reward_std"])
    for line in diagnostics["warnings"]:
        log.warning("introspection: %s", line)
    states = rt.domain.reference_states(1500, settings.seed)
    if states:
        plot_tsne(a["obs"], r_t + r_r, [rt.domain.state_vector(s) for s in states],
                  settings.workspace / "reports" / "states_tsne.png", settings.seed)
    train = cached(ciql_task, settings, "introspect", INTROSPECT_USES)
    checkpoints = [str(settings.workspace / p) for p in train(domain, settings, fingerprint, cfg.steps, eta_t, eta_r)]
    if not all(Path(p).is_file() for p in checkpoints):  # a cached result whose files were deleted
        log.info("checkpoints missing from %s: training again", models_dir(settings))
        checkpoints = [str(settings.workspace / p) for p in
                       train.with_options(refresh_cache=True)(domain, settings, fingerprint, cfg.steps, eta_t, eta_r)]
    result = {"transitions": table.num_rows, "r_t_mean": float(r_t.mean()), "r_r_mean": float(r_r.mean()),
              "eta_t": eta_t, "eta_r": eta_r, "alpha": cfg.alpha, "steps": cfg.steps,
              "checkpoints": checkpoints, "seconds": round(time.perf_counter() - started, 2)}
    create_markdown_artifact(key="introspect-summary", markdown=artifact_markdown(result, diagnostics))
    # the report names checkpoints inside the workspace, so a moved or copied workspace still finds its own
    write_json(settings.workspace / "reports" / "introspect.json",
               {**result, "checkpoints": [str(Path(p).relative_to(settings.workspace)) for p in checkpoints],
                "diagnostics": diagnostics})
    return {**result, "warnings": diagnostics["warnings"]}


def artifact_markdown(result: dict[str, Any], diagnostics: dict[str, Any]) -> str:
    """The Prefect artifact: the run's figures, the uncertainties' spread, the penalty and the members."""
    lines = ["# Introspection", "", markdown_table([{k: v for k, v in result.items() if k != "checkpoints"}]), ""]
    lines += [f"> warning: {w}" for w in diagnostics["warnings"]] + [""]
    lines += ["## Uncertainty", "", markdown_table([{"": name, **diagnostics[name]} for name in ("r_t", "r_r")]), ""]
    penalty = {k: diagnostics[k] for k in ("eta_t", "eta_r", "reward_std", "penalty_mean_over_reward_std")}
    lines += ["## Penalty", "", markdown_table([{**penalty, "penalty_mean": diagnostics["penalty"]["mean"],
                                                 "penalty_cv": diagnostics["penalty"]["cv"]}]), ""]
    if diagnostics["faults"]:
        lines += ["## Injected faults found (AUC)", "", markdown_table([diagnostics["faults"]]), ""]
    ens = diagnostics["ensemble"]
    lines += ["## Ensemble members", "", markdown_table(ens["members"]), ""]
    if ens["fit"]:
        fit = {k: v for k, v in ens["fit"].items() if k in ("epochs", "holdout_rows", "elites", "masked_outputs",
                                                              "stopped_early")}
        lines += [markdown_table([fit])]
    return "\n".join(lines)


@flow(name="introspect", flow_run_name="introspect {domain}", log_prints=True)
def introspect_flow(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                    overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    settings = settings_for(domain, preset, model, workspace, overrides)
    return run_introspect(domain, settings)
