"""The answers every game's simulator gives alike: extraction (the reader's pieces of a text) and aggregation
(the merge of pieces into one). A game passes its grammar and, where its rules take other arguments than the
frame's default, their parameters."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

from uri_core.paragraphs import split_paragraphs
from uri_core.sim import reader
from uri_core.sim.rules import merge

KINDS = ("policy", "dynamics", "reward")
_CONTINUES = re.compile(r"(:|as follows\.?|the following\.?)\s*$", re.IGNORECASE)


def extract(sections: Mapping[str, str], grammar: reader.Grammar,
            params: Mapping[str, Sequence[str]] | None = None) -> dict[str, Any]:
    """The extract answer for a request's sections (knowledge_type, the newest paragraph in text, the ones
    before it in context): the pieces the text gives read with its context, less those the context gives alone."""
    kind = sections.get("knowledge_type", "").strip()
    if kind not in KINDS:
        raise ValueError(f"extract needs <knowledge_type> policy, dynamics or reward, got {kind!r}")
    text, context = sections.get("text", ""), sections.get("context", "")
    last = split_paragraphs(text.strip())
    if last and _CONTINUES.search(last[-1].strip()):
        return {"status": "more", "thought": "The text announces an explanation it does not yet give.",
                "snippets": []}
    kind_params = ", ".join(params[kind]) if params else None
    reading = reader.read(f"{context}\n\n{text}" if context.strip() else text, grammar)
    given = set(reader.pieces(reader.read(context, grammar), kind, params=kind_params)) if context.strip() else set()
    snippets = [{"title": title, "code": code} for title, code in reader.pieces(reading, kind, params=kind_params)
                if (title, code) not in given]
    said = f"I read {len(reading.read)} of {len(reading.sentences)} sentences"
    if not snippets:
        return {"status": "none", "thought": f"{said}; the newest paragraph adds nothing to the {kind} of the game.",
                "snippets": []}
    return {"status": "knowledge", "thought": f"{said}; the newest paragraph adds {len(snippets)} piece(s) of the "
                                              f"{kind}.", "snippets": snippets}


def aggregate(kind: str, pieces: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The aggregate answer: the pieces merged into one, or kept as they are when none of their codes parses."""
    codes = [str(p.get("code", "")) for p in pieces]
    title = "; ".join(dict.fromkeys(str(p.get("title", "")).strip() for p in pieces if p.get("title")))[:160]
    merged = merge(codes, kind, title or kind)
    if merged is None:
        return {"thought": "None of the codes parses; I keep them as they are.",
                "snippets": [{"title": str(p.get("title", "")), "code": str(p.get("code", ""))} for p in pieces]}
    return {"thought": f"Merged {len(pieces)} codes into one, each statement once.",
            "snippets": [{"title": merged[0], "code": merged[1]}]}
