"""How text is split into paragraphs, everywhere in uri: a paragraph is a run of non-blank lines, and a blank
line holds white space only."""

from __future__ import annotations


def paragraph_spans(text: str) -> list[tuple[int, str]]:
    """(the number of its first line, from 1; its text as written, line breaks inside kept) of each paragraph."""
    spans: list[tuple[int, str]] = []
    start, lines = 0, []
    for number, line in enumerate([*text.splitlines(keepends=True), ""], start=1):
        if line.strip():
            if not lines:
                start = number
            lines.append(line)
        elif lines:
            last = lines[-1]
            lines[-1] = last[:len(last.rstrip("\r\n"))] if last.endswith(("\n", "\r")) else last
            spans.append((start, "".join(lines)))
            lines = []
    return spans


def split_paragraphs(text: str) -> list[str]:
    """The paragraphs of `text`, each as written."""
    return [paragraph for _, paragraph in paragraph_spans(text)]
