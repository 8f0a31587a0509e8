"""Ablations as settings of the same pipeline, evaluated the same way.

Two families (`uri ablate DOMAIN [--books]`), each variant in its own workspace under
<workspace>/ablations/, sharing the main workspace's LLM cache (what a variant asks the same way is not
asked twice):

- introspection (the default): CIQL against plain CQL (eta_T = eta_R = 0), at the default error rates and
  with the simulated dynamics and reward error rates raised to 0.3, with the game's check of every imagined
  next state (which re-asks a wrong one) and without it (a wrong state is kept and trained on);
- books (--books): the game's book against no book (rollouts retrieve no knowledge) and the variants the
  game ships (`Domain.ablation_books`: for Tic-Tac-Toe the book without its strategy, a contrarian book,
  and the book with its priorities reversed).

Every row is the last checkpoint's result; the behaviour policy the data came from (`llm-behaviour`) is
evaluated beside it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from flows.common import task_runner
from flows.pipeline import pipeline_flow
from flows.preflight import settings_for
from flows.reports import write_json
from uri_core.domain import load_domain

NOISY = {"dynamics_error_rate": 0.3, "reward_error_rate": 0.3}
CQL = {"eta_t": 0.0, "eta_r": 0.0}
UNCHECKED = {"check_dynamics": False}
VARIANTS: dict[str, dict[str, Any]] = {
    "uri (CIQL)": {},
    "plain CQL": {"introspect": CQL},
    "uri (CIQL), unchecked": {"rehearse": UNCHECKED},
    "plain CQL, unchecked": {"rehearse": UNCHECKED, "introspect": CQL},
    "uri (CIQL), errors 0.3": {"sim": NOISY},
    "plain CQL, errors 0.3": {"sim": NOISY, "introspect": CQL},
    "uri (CIQL), errors 0.3, unchecked": {"sim": NOISY, "rehearse": UNCHECKED},
    "plain CQL, errors 0.3, unchecked": {"sim": NOISY, "rehearse": UNCHECKED, "introspect": CQL},
}
SHIPPED, NO_BOOK = "shipped book", "no book"
ROW_POLICIES = ("uri (last checkpoint)", "llm-behaviour (data policy)")


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def variant_workspace(workspace: Path, name: str) -> Path:
    """Where the variant `name` of an ablation run in `workspace` lies (one that changes nothing: `workspace`)."""
    return workspace / "ablations" / _slug(name)


def _run_variants(domain: str, preset: str, model: str | None, workspace: str | None,
                  variants: dict[str, tuple[str | None, dict[str, Any]]], report: str,
                  book: str | None = None) -> list[dict[str, Any]]:
    """Each variant (its book or None for `book`, and its settings) in its own workspace, sharing the LLM cache."""
    base = settings_for(domain, preset, model, workspace, book=book)
    rows: list[dict[str, Any]] = []
    for name, (variant_book, overrides) in variants.items():
        own = variant_book is not None or overrides
        ws = variant_workspace(base.workspace, name) if own else base.workspace
        merged = {**overrides, "llm_cache": base.llm_cache_location}
        settings = settings_for(domain, preset, model, str(ws), merged)
        summary = pipeline_flow.with_options(task_runner=task_runner(settings))(domain, preset, model, str(ws),
                                                                                variant_book or book, merged)
        rows_of = (*ROW_POLICIES, *load_domain(domain).baselines)
        for r in summary["evaluation"]:
            if r["policy"] in rows_of:
                rows.append({"variant": name, **r})
    write_json(base.workspace / "reports" / report, rows)
    return rows


def run_ablations(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                  book: str | None = None) -> list[dict[str, Any]]:
    return _run_variants(domain, preset, model, workspace, {k: (None, v) for k, v in VARIANTS.items()},
                         "ablations.json", book)


def book_variants(domain: str) -> dict[str, tuple[str | None, dict[str, Any]]]:
    game = load_domain(domain)
    # the behaviour policy plays by matches (LLM calls per move); the exact opponents keep the table cheap
    exact = {"evaluate": {"opponents": game.exact_opponents()}} if game.exact_opponents() else {}
    out: dict[str, tuple[str | None, dict[str, Any]]] = {
        SHIPPED: (None, exact), NO_BOOK: (None, {**exact, "rehearse": {"use_knowledge": False}})}
    for name, path in game.ablation_books().items():
        out[name] = (str(Path(path)), exact)
    return out


def run_book_ablations(domain: str, preset: str = "demo", model: str | None = None, workspace: str | None = None,
                       book: str | None = None, only: tuple[str, ...] | None = None,
                       report: str = "book_ablations.json") -> list[dict[str, Any]]:
    """`book` (default: the game's) is the first row; the other books are the game's own variants (`only`:
    those of book_variants named there)."""
    variants = book_variants(domain)
    if only is not None:
        unknown = set(only) - set(variants)
        if unknown:
            raise ValueError(f"unknown book variant(s) {sorted(unknown)}; known: {', '.join(variants)}")
        variants = {k: v for k, v in variants.items() if k in only}
    return _run_variants(domain, preset, model, workspace, variants, report, book)
