"""How much of a book the simulated reader read: sentences read and not read, statements per kind."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any

from uri_core.sim import reader


def reading_report(grammar: reader.Grammar, paragraphs: Iterable[str], examples: int = 12) -> dict[str, Any]:
    """Per book: how many sentences the reader read (gave at least one statement) and did not read, the
    statements it wrote per kind, and the first unread sentences."""
    sentences = read = 0
    unread: list[str] = []
    statements: Counter[str] = Counter()
    for text in paragraphs:
        reading = reader.read(text, grammar)
        sentences += len(reading.sentences)
        read += len(reading.read)
        unread += reading.unread
        statements.update(s.kind for s in reading.statements)
    return {"sentences": sentences, "read": read, "not_read": sentences - read,
            "statements": {k: statements.get(k, 0) for k in ("policy", "dynamics", "reward")},
            "unread_examples": unread[:examples]}
