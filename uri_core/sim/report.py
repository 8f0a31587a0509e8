"""How much of a book the simulated reader read: sentences read and not read, statements per kind, and, where
a book comes with labels, how many of its instruction sentences it read."""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from uri_core.sim import reader


def _key(sentence: str) -> str:
    """A sentence as words only: labels and the reader split the same text with different punctuation rules."""
    text = re.sub(r"\([^()]*\)", " ", reader.normalise(sentence))
    return " ".join(re.findall(r"[a-z0-9]+", text))


def _inside(part: str, whole: str) -> bool:
    """Whether `part` is a run of at least three whole words of `whole` ("shoot" is not inside "shoot from ...")."""
    return len(part.split()) >= 3 and f" {part} " in f" {whole} "


def load_labels(path: Path) -> list[str]:
    """The instruction sentences of a labels file: one sentence per line, quoted from its book."""
    lines = [ln.strip() for ln in Path(path).read_text(encoding="utf-8").splitlines()]
    return [ln for ln in lines if ln]


def instructions_read(labels: Sequence[str], sentences: Sequence[str], read: set[int]) -> tuple[int, list[str]]:
    """(how many labelled sentences the reader read, the labelled sentences it did not). A label is read when a
    read sentence of the reader is the label, or lies inside it, or holds it, as a run of three words or more
    (the two split some sentences differently, and the reader drops parentheses)."""
    keys = [_key(s) for s in sentences]
    found = 0
    unread: list[str] = []
    for label in labels:
        want = _key(label)
        hits = [i for i, k in enumerate(keys) if k and want and (k == want or _inside(k, want) or _inside(want, k))]
        if any(i in read for i in hits):
            found += 1
        else:
            unread.append(label)
    return found, unread


def reading_report(grammar: reader.Grammar, paragraphs: Iterable[str], examples: int = 12,
                   labels: Sequence[str] | None = None) -> dict[str, Any]:
    """Per book: how many sentences the reader read (gave at least one statement) and did not read, the
    statements it wrote per kind, and the first unread sentences; with `labels` (the book's instruction
    sentences), how many of those it read and the first it did not."""
    all_sentences: list[str] = []
    read: set[int] = set()
    statements: Counter[str] = Counter()
    for text in paragraphs:
        reading = reader.read(text, grammar)
        read |= {len(all_sentences) + i for i in reading.read}
        all_sentences += reading.sentences
        statements.update(s.kind for s in reading.statements)
    unread = [s for i, s in enumerate(all_sentences) if i not in read]
    out: dict[str, Any] = {
        "sentences": len(all_sentences), "read": len(read), "not_read": len(all_sentences) - len(read),
        "statements": {k: statements.get(k, 0) for k in ("policy", "dynamics", "reward")},
        "unread_examples": unread[:examples]}
    if labels is not None:
        found, missed = instructions_read(labels, all_sentences, read)
        out |= {"instructions": len(labels), "instructions_read": found, "unread_instructions": missed[:examples]}
    return out
