"""The book ablation: what each book teaches, and what the policy learned from it plays (exact evaluation).

Runs `uri ablate DOMAIN --books` (the demo preset: the game's book, no book, and the game's variant books,
each through the whole pipeline in its own workspace, sharing one LLM cache), then prints per book what the
simulated reader read (sentences read / not read, statements per kind) and the net win rate of the last
checkpoint and of the behaviour policy the data came from against each opponent (minimax: the loss rate).
With --report it prints an earlier run's table instead of running again.

With --reading it prints only what the reader reads of each book, the blind paraphrases included.

Run: python benchmarks/book_ablation.py [--domain tictactoe] [--workspace runs/book-ablation] [--report | --reading]
"""

from __future__ import annotations

import argparse
import inspect
import json
import time
from pathlib import Path

from flows.ablate import NO_BOOK, book_variants, run_book_ablations
from uri_core.domain import load_domain
from uri_core.sim.report import reading_report
from uri_core.understand.ingest import ingest


def reading_rows(domain: str) -> list[dict]:
    """What the reader reads of each book: the game's, its ablation variants, and the blind paraphrases
    (`envs/<game>/ablation/blind/*.md`, written by people who never saw the reader)."""
    game = load_domain(domain)
    grammar = game.sim_responder().grammar
    books = {name: Path(book) if book else game.book_path() for name, (book, _) in book_variants(domain).items()
             if name != NO_BOOK}
    blind = Path(inspect.getfile(type(game))).parent / "ablation" / "blind"
    books |= {f"blind: {path.stem}": path for path in sorted(blind.glob("*.md")) if path.name != "HOW.md"}
    rows = []
    for name, path in books.items():
        report = reading_report(grammar, [s.text for s in ingest(path)])
        rows.append({"book": name, **{k: report[k] for k in ("sentences", "read", "not_read")},
                     **report["statements"]})
    return rows


def table(rows: list[dict]) -> str:
    opponents = list(dict.fromkeys(r["opponent"] for r in rows))
    out = ["| variant | policy | " + " | ".join(f"{o} ({'loss' if o == 'minimax' else 'net'})" for o in opponents)
           + " |", "|---|---|" + "---|" * len(opponents)]
    cells: dict[tuple[str, str], dict[str, str]] = {}
    for r in rows:
        value = r["loss"] if r["opponent"] == "minimax" else r["net"]
        cells.setdefault((r["variant"], r["policy"]), {})[r["opponent"]] = f"{value:+.3f}" if r["opponent"] != \
            "minimax" else f"{value:.3f}"
    for (variant, policy), by in cells.items():
        out.append(f"| {variant} | {policy} | " + " | ".join(by.get(o, "") for o in opponents) + " |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="tictactoe")
    parser.add_argument("--preset", default="demo")
    parser.add_argument("--workspace", default="runs/book-ablation")
    parser.add_argument("--report", action="store_true", help="print the last run's table, do not run")
    parser.add_argument("--reading", action="store_true", help="print only what the reader reads of each book")
    args = parser.parse_args()
    print("## What the reader read\n")
    rows = reading_rows(args.domain)
    print("| book | sentences | read | not read | policy | dynamics | reward |\n|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['book']} | {r['sentences']} | {r['read']} | {r['not_read']} | {r['policy']} | "
              f"{r['dynamics']} | {r['reward']} |")
    if args.reading:
        return
    started = time.perf_counter()
    if args.report:
        results = json.loads((Path(args.workspace) / "reports" / "book_ablations.json").read_text())
    else:
        results = run_book_ablations(args.domain, args.preset, workspace=args.workspace)
    print("\n## What the policy learned from each book\n")
    print(table(results))
    if not args.report:
        print(f"\nwall time: {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
