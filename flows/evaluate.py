"""Evaluation flow: the trained policy and the behaviour it learned from against every built-in opponent.

Two rows per opponent for the learned policy: its last checkpoint, and the mean of its best 3
checkpoints against that opponent (the paper's figure; labelled as such, since choosing checkpoints
by their evaluation score flatters the result), and one row per baseline the game names
(Domain.baselines: Blackjack's optimal policy, say). Exact where both move distributions are known,
matches otherwise.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact

from flows.caching import worth_retrying
from flows.common import Runtime, markdown_table, runtime
from flows.preflight import settings_for
from flows.reports import introspected_checkpoints, plot_evaluation, write_json
from uri_core.domain import Opponent
from uri_core.evaluate import exact_match, load_player, play_match
from uri_core.rehearse.behaviour import BehaviourPlayer
from uri_core.rehearse.retrieve import Retriever
from uri_core.rehearse.rollout import Rehearsal
from uri_core.schemas import MatchResult
from uri_core.settings import Settings

LAST = "uri (last checkpoint)"
BEST = "uri (best-{k} mean, optimistic)"  # checkpoints chosen on the very score reported
BEHAVIOUR = "llm-behaviour (data policy)"


def opponent_player(rt: Runtime, name: str) -> Opponent:
    return load_player(rt.domain, name, gateway=rt.gateway, passages=[s.text for s in rt.store.segments()],
                       embedder=rt.embedder)


def behaviour_player(rt: Runtime, settings: Settings) -> BehaviourPlayer:
    retriever = Retriever(rt.store, rt.embedder, settings.rehearse.retrieval, settings.rehearse.n_ret)
    return BehaviourPlayer(Rehearsal(rt.domain, rt.gateway, retriever, settings, stage="evaluate"))


@task(task_run_name="evaluate {label} vs {opponent}", retries=1, retry_condition_fn=worth_retrying)
def match_task(domain: str, settings: Settings, label: str, policy: str, opponent: str) -> MatchResult:
    """`policy` is a checkpoint path, a built-in player's name, or 'behaviour' for the LLM policy the data came
    from."""
    rt = runtime(domain, settings)
    if policy == "behaviour":
        player: Opponent = behaviour_player(rt, settings)
    elif policy in rt.domain.players():
        player = opponent_player(rt, policy)
    else:
        player = load_player(rt.domain, policy)
    opp = opponent_player(rt, opponent)
    result = exact_match(rt.domain, player, opp)
    if result is None:
        games = settings.evaluate.games
        if policy == "behaviour" and settings.evaluate.behaviour_games is not None:
            games = settings.evaluate.behaviour_games
        result = play_match(rt.domain, player, opp, games, settings.seed, **settings.evaluate.env)
    return result.model_copy(update={"policy": label})


def mean_result(label: str, results: list[MatchResult]) -> MatchResult:
    n = len(results)
    win, draw, loss = (sum(getattr(r, f) for r in results) / n for f in ("win", "draw", "loss"))
    return MatchResult(policy=label, opponent=results[0].opponent, win=win, draw=draw, loss=loss, net=win - loss,
                       games=sum(r.games for r in results), exact=all(r.exact for r in results),
                       extra={"checkpoints": float(n)})


def run_evaluate(domain: str, settings: Settings, checkpoints: list[str]) -> list[dict[str, Any]]:
    log = get_run_logger()
    rt = runtime(domain, settings)
    started = time.perf_counter()
    if not checkpoints:
        raise RuntimeError("no policy checkpoints to evaluate: run the introspect stage first")
    known = list(rt.domain.opponents())
    opponents = settings.evaluate.opponents or known
    unknown = [o for o in opponents if o not in known]
    if unknown:
        raise ValueError(f"unknown opponent(s) {', '.join(unknown)} for {domain}; built-in: {', '.join(known)}")
    futures = {(cp, opp): match_task.submit(domain, settings, Path(cp).stem, cp, opp)
               for cp in checkpoints for opp in opponents}
    behaviour = {opp: match_task.submit(domain, settings, BEHAVIOUR, "behaviour", opp) for opp in opponents} \
        if settings.evaluate.behaviour_games != 0 else {}
    baselines = {(name, opp): match_task.submit(domain, settings, name, name, opp)
                 for name in rt.domain.baselines for opp in opponents}
    rows: list[MatchResult] = []
    k = settings.evaluate.best_k
    for opp in opponents:
        per_cp = [futures[(cp, opp)].result() for cp in checkpoints]
        rows.append(per_cp[-1].model_copy(update={"policy": LAST}))
        best = sorted(per_cp, key=lambda r: r.net, reverse=True)[:k]
        rows.append(mean_result(BEST.format(k=len(best)), best))
        if opp in behaviour:
            rows.append(behaviour[opp].result())
        rows += [baselines[(name, opp)].result() for name in rt.domain.baselines]
    table = [{"policy": r.policy, "opponent": r.opponent, "win": round(r.win, 4), "draw": round(r.draw, 4),
              "loss": round(r.loss, 4), "net": round(r.net, 4), "games": r.games, "exact": r.exact} for r in rows]
    create_markdown_artifact(key="evaluation", markdown="# Evaluation\n\n" + markdown_table(table))
    reports = rt.workspace / "reports"
    plot_evaluation(table, reports / "evaluation.png")
    write_json(reports / "evaluation.json", table)
    log.info("evaluation done in %.1fs", time.perf_counter() - started)
    return table


@flow(name="evaluate", flow_run_name="evaluate {domain}", log_prints=True)
def evaluate_flow(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                  overrides: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    settings = settings_for(domain, preset, model, workspace, overrides)
    checkpoints = introspected_checkpoints(settings.workspace)
    if checkpoints is None:
        raise RuntimeError(f"no {settings.workspace / 'reports' / 'introspect.json'}: run the introspect stage first")
    return run_evaluate(domain, settings, checkpoints)
