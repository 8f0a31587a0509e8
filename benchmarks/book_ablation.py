"""The book ablation: what each book teaches, and what the policy learned from it plays (exact evaluation).

Runs `uri ablate DOMAIN --books` (the demo preset: the game's book, no book, and the game's variant books,
each through the whole pipeline in its own workspace, sharing one LLM cache), then prints per book what the
simulated reader read (sentences read / not read, statements per kind) and the net win rate of the last
checkpoint and of the behaviour policy the data came from against each opponent (minimax: the loss rate).
With --report it prints an earlier run's table instead of running again.

With --reading it prints only what the reader reads of each book, the blind paraphrases included. A blind
paraphrase with labels (`envs/<game>/ablation/blind/labels/<name>.labels.txt`, its instruction sentences:
those that state a move, a rule or a score, labelled by someone who never saw the reader) also gets how many
of those the reader read. With --unread it prints, below the table, each book's labelled sentences not read.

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
from uri_core.sim.report import load_labels, reading_report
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
        labels_file = path.parent / "labels" / f"{path.stem}.labels.txt"
        labels = load_labels(labels_file) if labels_file.is_file() else None
        report = reading_report(grammar, [s.text for s in ingest(path)], examples=1000, labels=labels)
        rows.append({"book": name, **{k: report[k] for k in ("sentences", "read", "not_read")},
                     **report["statements"], "instructions": report.get("instructions"),
                     "instructions_read": report.get("instructions_read"),
                     "unread_instructions": report.get("unread_instructions", [])})
    return rows


def _share(part: int | None, whole: int | None) -> str:
    return f"{part}/{whole} ({part / whole:.0%})" if part is not None and whole else ""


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
    parser.add_argument("--unread", action="store_true", help="with --reading: list the labelled sentences not read")
    args = parser.parse_args()
    print("## What the reader read\n")
    rows = reading_rows(args.domain)
    print("| book | sentences read | instruction sentences read | policy | dynamics | reward |\n"
          "|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['book']} | {_share(r['read'], r['sentences'])} | "
              f"{_share(r['instructions_read'], r['instructions'])} | {r['policy']} | {r['dynamics']} | {r['reward']} |")
    if args.reading:
        for r in rows if args.unread else []:
            if r["unread_instructions"]:
                print(f"\n### {r['book']}: instruction sentences not read\n")
                print("\n".join(f"- {s}" for s in r["unread_instructions"]))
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
