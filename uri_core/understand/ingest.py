"""Book ingestion: .txt, .md or .jsonl files (or a folder of them) into paragraph segments.

A segment's id hashes the book, its position and its text, so ingesting the same book twice gives
the same segments. Paragraphs longer than the limit are split at sentence boundaries. Every error
names the file and line, and nothing is returned (so nothing is written) when any file is bad.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from uri_core.errors import BookError
from uri_core.paragraphs import paragraph_spans
from uri_core.schemas import Segment, stable_id

SUFFIXES = (".txt", ".md", ".jsonl")
_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z0-9\"'(])")


def _decode(path: Path) -> str:
    data = path.read_bytes()
    if not data.strip():
        raise BookError(f"{path}: the file is empty")
    if b"\x00" in data[:8192]:
        raise BookError(f"{path}: looks like a binary file, not text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise BookError(f"{path}:{line}: not UTF-8 text (byte {data[err.start]:#04x} at offset {err.start})") from err


def _paragraphs_text(path: Path, text: str) -> list[tuple[int, str]]:
    """(line number, paragraph) for blank-line separated paragraphs, each on one line; markdown markers are
    dropped."""
    out: list[tuple[int, str]] = []
    for start, written in paragraph_spans(text):
        paragraph = " ".join(line.strip() for line in written.splitlines())
        if path.suffix == ".md":
            paragraph = re.sub(r"^(#+|[-*>]|\d+\.)\s+", "", paragraph)
        out.append((start, paragraph))
    return out


def _paragraphs_jsonl(path: Path, text: str, field: str) -> list[tuple[int, str]]:
    out: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as err:
            raise BookError(f"{path}:{number}: not valid JSON: {err.msg}") from err
        if not isinstance(record, dict) or field not in record:
            raise BookError(f"{path}:{number}: no field {field!r} in this line")
        value = record[field]
        if not isinstance(value, str):
            raise BookError(f"{path}:{number}: field {field!r} is {type(value).__name__}, not text")
        if value.strip():
            out.append((number, value.strip()))
    return out


def split_long(paragraph: str, max_chars: int) -> list[str]:
    """Split at sentence boundaries so that each part is at most max_chars (a longer sentence stays whole)."""
    if len(paragraph) <= max_chars:
        return [paragraph]
    parts, current = [], ""
    for sentence in _SENTENCE_END.split(paragraph):
        if current and len(current) + 1 + len(sentence) > max_chars:
            parts.append(current)
            current = sentence
        else:
            current = f"{current} {sentence}".strip()
    if current:
        parts.append(current)
    return parts


def book_files(path: Path) -> list[Path]:
    path = Path(path)
    if not path.exists():
        raise BookError(f"{path}: no such file or folder")
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.is_file() and p.suffix in SUFFIXES)
        if not files:
            raise BookError(f"{path}: the folder holds no {', '.join(SUFFIXES)} file")
        return files
    if path.suffix not in SUFFIXES:
        raise BookError(f"{path}: unsupported book format {path.suffix or '(none)'}; use {', '.join(SUFFIXES)}")
    return [path]


def ingest(path: Path, max_chars: int = 1200, jsonl_field: str = "text") -> list[Segment]:
    """All segments of a book file or folder, in reading order."""
    root = Path(path)
    segments: list[Segment] = []
    for file in book_files(root):
        text = _decode(file)
        if file.suffix == ".jsonl":
            paragraphs = _paragraphs_jsonl(file, text, jsonl_field)
        else:
            paragraphs = _paragraphs_text(file, text)
        if not paragraphs:
            raise BookError(f"{file}: holds no paragraph of text")
        book = file.name if root.is_file() else str(file.relative_to(root))
        for line, paragraph in paragraphs:
            for part in split_long(paragraph, max_chars):
                position = len(segments)
                segments.append(Segment(id=stable_id(book, position, part), book=book, position=position,
                                        text=part, source=f"{book}:{line}"))
    return segments


def spread(segments: list[Segment], n: int | None) -> list[Segment]:
    """At most n segments spread evenly over the book (a small preset still sees every chapter)."""
    if not n or n >= len(segments):
        return segments
    step = len(segments) / n
    return [segments[int(i * step)] for i in range(n)]
