"""Understanding flow: ingest the book, extract knowledge per batch of paragraphs, aggregate round by round."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact

from flows.caching import LLM_SETTINGS, cached
from flows.common import Runtime, markdown_table, runtime, usage_rows
from flows.preflight import book_path, book_record, settings_for
from flows.reports import plot_aggregation, usage_delta, write_json
from uri_core.schemas import KINDS, Knowledge, Segment
from uri_core.settings import SIM_PREFIX, Settings
from uri_core.understand.aggregate import aggregate_round, piece_text, should_stop
from uri_core.understand.extract import extract_batch
from uri_core.understand.ingest import ingest, spread
from uri_core.workspace import check_book, claim

EXTRACT_USES = ("understand", *LLM_SETTINGS)
AGGREGATE_USES = ("understand", "embedding_model", *LLM_SETTINGS)


@task(task_run_name="ingest {book}")
def ingest_task(book: str, digest: str, max_chars: int) -> list[Segment]:
    """Cached on the book's digest, not on its path: an edited book is read again."""
    return ingest(Path(book), max_chars=max_chars)


@task(task_run_name="extract {kind} {first}-{last}")
def extract_task(domain: str, settings: Settings, kind: str, segments: list[Segment], first: int,
                 last: int) -> list[Knowledge]:
    rt = runtime(domain, settings)
    return rt.gateway.run(extract_batch(segments, kind, rt.gateway, rt.domain, settings))


@task(task_run_name="aggregate {kind} round {round_}")
def aggregate_task(domain: str, settings: Settings, kind: str, round_: int, pieces: list[Knowledge]) -> list[Knowledge]:
    rt = runtime(domain, settings)
    vectors = rt.embedder.embed([piece_text(p) for p in pieces])
    return rt.gateway.run(aggregate_round(pieces, vectors, kind, round_, rt.gateway, rt.domain, settings))


def _write_round(rt: Runtime, kind: str, round_: int, pieces: list[Knowledge]) -> None:
    vectors = rt.embedder.embed([piece_text(p) for p in pieces]) if pieces else None
    rt.store.put_round(kind, round_, pieces, vectors)


def run_understand(domain: str, settings: Settings, book: str | None = None) -> dict[str, Any]:
    """The stage's story; called inside a flow so that tasks, artifacts and logs reach Prefect."""
    log = get_run_logger()
    started, cfg = time.perf_counter(), settings.understand
    path, record = book_path(domain, book), book_record(domain, book)
    check_book(settings.workspace, record)  # another book's workspace is refused before anything is written
    segments = cached(ingest_task, settings, "ingest", exclude=("book",))(str(path), record.digest,
                                                                           cfg.max_segment_chars)
    claim(settings.workspace, record)  # the book reads as paragraphs: the workspace is now its
    rt = runtime(domain, settings)
    before = usage_rows(rt, "understand")
    rt.store.start_understanding(segments)  # nothing of the understanding before stays visible
    segments = spread(segments, cfg.max_segments)
    log.info("%d segments from %s", len(segments), path)

    futures = {kind: [] for kind in KINDS}
    extract = cached(extract_task, settings, "understand", EXTRACT_USES)
    for kind in KINDS:
        for start in range(0, len(segments), cfg.extract_batch):
            batch = segments[start:start + cfg.extract_batch]
            futures[kind].append(extract.submit(domain, settings, kind, batch, start, start + len(batch) - 1))
    current: dict[str, list[Knowledge]] = {}
    for kind in KINDS:
        merged: dict[str, Knowledge] = {}
        for fut in futures[kind]:
            for piece in fut.result():
                if piece.id in merged:
                    known = merged[piece.id]
                    known.segment_ids = list(dict.fromkeys([*known.segment_ids, *piece.segment_ids]))
                else:
                    merged[piece.id] = piece
        current[kind] = sorted(merged.values(), key=lambda p: p.id)
        _write_round(rt, kind, 0, current[kind])
    counts = {kind: [len(current[kind])] for kind in KINDS}
    log.info("round 0: %s", {k: len(v) for k, v in current.items()})

    aggregate = cached(aggregate_task, settings, "understand", AGGREGATE_USES)
    active = [k for k in KINDS if len(current[k]) > 1]
    for round_ in range(1, cfg.max_rounds + 1):
        if not active:
            break
        round_futures = {k: aggregate.submit(domain, settings, k, round_, current[k]) for k in active}
        for kind, fut in round_futures.items():
            pieces = fut.result()
            previous = len(current[kind])
            if should_stop(previous, len(pieces), cfg):
                active.remove(kind)
                if len(pieces) >= previous:
                    continue  # a round that does not shrink the set is not kept
            current[kind] = pieces
            counts[kind].append(len(pieces))
            _write_round(rt, kind, round_, pieces)
        log.info("round %d: %s", round_, {k: len(v) for k, v in current.items()})

    reports = rt.workspace / "reports"
    rows = [{"kind": k, **{f"round {i}": n for i, n in enumerate(c)}} for k, c in counts.items()]
    create_markdown_artifact(key="understand-rounds", markdown="# Knowledge pieces per aggregation round\n\n"
                             + markdown_table(rows), description="the paper's figure 3")
    plot_aggregation(counts, reports / "aggregation.png")
    usage = usage_delta(before, usage_rows(rt, "understand"))
    create_markdown_artifact(key="understand-llm-usage", markdown="# LLM usage: understand\n\n" + markdown_table(usage))
    result = {"segments": len(segments), "counts": counts, "final": {k: len(v) for k, v in current.items()},
              "usage": usage, "seconds": round(time.perf_counter() - started, 2)}
    if settings.role("extract", domain).model.startswith(SIM_PREFIX):
        from uri_core.sim.report import reading_report

        grammar = getattr(rt.domain.sim_responder(), "grammar", None)
        if grammar is not None:
            result["reading"] = reading_report(grammar, [s.text for s in segments])
            log.info("the simulated reader read %(read)d of %(sentences)d sentences", result["reading"])
    write_json(reports / "understand.json", result)
    return result


@flow(name="understand", flow_run_name="understand {domain}", log_prints=True)
def understand_flow(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                    book: str | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    settings = settings_for(domain, preset, model, workspace, overrides, book)
    return run_understand(domain, settings, book)
