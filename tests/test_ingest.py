"""Book ingestion: formats, stable ids, sentence splitting, and each bad input rejected by file and line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uri_core.store import Store
from uri_core.understand.ingest import BookError, ingest, split_long

BOOK_MD = """# Opening moves

Take the centre on the first move.
It lies on four lines.

- Answer a corner with the opposite corner.

A third paragraph closes the chapter.
"""


def test_txt_and_md_paragraphs_and_sources(tmp_path: Path) -> None:
    md = tmp_path / "book.md"
    md.write_text(BOOK_MD, encoding="utf-8")
    segs = ingest(md)
    assert [s.text for s in segs] == ["Opening moves", "Take the centre on the first move. It lies on four lines.",
                                      "Answer a corner with the opposite corner.",
                                      "A third paragraph closes the chapter."]
    assert [s.source for s in segs] == ["book.md:1", "book.md:3", "book.md:6", "book.md:8"]
    assert [s.position for s in segs] == [0, 1, 2, 3]
    txt = tmp_path / "book.txt"
    txt.write_text("# not a heading in txt\n\nSecond.\n", encoding="utf-8")
    assert [s.text for s in ingest(txt)] == ["# not a heading in txt", "Second."]


def test_ingest_is_idempotent_and_ids_depend_on_text_and_position(tmp_path: Path) -> None:
    md = tmp_path / "book.md"
    md.write_text(BOOK_MD, encoding="utf-8")
    first, second = ingest(md), ingest(md)
    assert first == second
    assert len({s.id for s in first}) == len(first)
    store = Store(tmp_path / "ws")
    store.put_segments(first)
    store.put_segments(second)
    assert store.segments() == first  # upsert by id: nothing doubled
    md.write_text(BOOK_MD.replace("third", "last"), encoding="utf-8")
    changed = ingest(md)
    assert [a.id == b.id for a, b in zip(first, changed, strict=True)] == [True, True, True, False]


def test_jsonl_named_field_and_folder(tmp_path: Path) -> None:
    folder = tmp_path / "book"
    (folder / "part2").mkdir(parents=True)
    (folder / "a.jsonl").write_text("\n".join(json.dumps({"para": t, "n": i}) for i, t in
                                              enumerate(["First line.", "Second line."])) + "\n", encoding="utf-8")
    (folder / "part2" / "b.txt").write_text("Third.\n\nFourth.\n", encoding="utf-8")
    (folder / "notes.csv").write_text("ignored,file\n", encoding="utf-8")
    segs = ingest(folder, jsonl_field="para")
    assert [(s.book, s.text, s.source) for s in segs] == [
        ("a.jsonl", "First line.", "a.jsonl:1"), ("a.jsonl", "Second line.", "a.jsonl:2"),
        ("part2/b.txt", "Third.", "part2/b.txt:1"), ("part2/b.txt", "Fourth.", "part2/b.txt:3")]
    assert [s.position for s in segs] == [0, 1, 2, 3]


def test_long_paragraph_split_at_sentence_boundaries(tmp_path: Path) -> None:
    sentences = [f"Sentence number {i} says something about the board." for i in range(30)]
    paragraph = " ".join(sentences)
    parts = split_long(paragraph, 200)
    assert len(parts) > 1 and all(len(p) <= 200 for p in parts)
    assert " ".join(parts) == paragraph
    assert all(p.endswith(".") and p[0].isupper() for p in parts)  # cut between sentences only
    book = tmp_path / "long.txt"
    book.write_text(paragraph + "\n\nShort one.\n", encoding="utf-8")
    segs = ingest(book, max_chars=200)
    assert [s.text for s in segs] == [*parts, "Short one."]
    assert {s.source for s in segs[:-1]} == {"long.txt:1"}
    unbroken = ("One very long sentence without an end " * 10).strip()
    assert split_long(unbroken, 50) == [unbroken]


@pytest.mark.parametrize(("name", "content", "message"), [
    ("empty.txt", b"  \n\n", r"empty\.txt: the file is empty"),
    ("binary.md", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"binary\.md: looks like a binary file"),
    ("latin1.txt", "Line one.\n\nCaf\u00e9 au lait.\n".encode("latin-1"), r"latin1\.txt:3: not UTF-8"),
    ("book.jsonl", b'{"text": "fine"}\n{"body": "no text field"}\n', r"book\.jsonl:2: no field 'text'"),
    ("bad.jsonl", b'{"text": "fine"}\n\n{"text": oops}\n', r"bad\.jsonl:3: not valid JSON"),
    ("book.pdf", b"%PDF-1.4", r"book\.pdf: unsupported book format \.pdf"),
])
def test_bad_input_names_file_and_line_and_writes_nothing(tmp_path: Path, name: str, content: bytes,
                                                          message: str) -> None:
    folder = tmp_path / "book"
    folder.mkdir()
    (folder / "a_good.txt").write_text("A good paragraph.\n", encoding="utf-8")
    bad = folder / name
    bad.write_bytes(content)
    store = Store(tmp_path / "ws")
    with pytest.raises(BookError, match=message):
        store.put_segments(ingest(bad))
    if bad.suffix != ".pdf":  # a folder skips files of other formats
        with pytest.raises(BookError, match=message):
            store.put_segments(ingest(folder))  # the good file before it is not written either
    assert store.segments() == []


def test_missing_path_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(BookError, match=r"nowhere\.md: no such file or folder"):
        ingest(tmp_path / "nowhere.md")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BookError, match=r"empty: the folder holds no \.txt, \.md, \.jsonl file"):
        ingest(tmp_path / "empty")


def test_one_splitter_gives_each_paragraph_as_written_with_its_first_line() -> None:
    from uri_core.paragraphs import paragraph_spans, split_paragraphs

    text = "# Title\n\nFirst line\n  second line  \n \t \n\n\nLast\r\nparagraph\r\n"
    assert paragraph_spans(text) == [(1, "# Title"), (3, "First line\n  second line  "), (8, "Last\r\nparagraph")]
    assert split_paragraphs(text) == ["# Title", "First line\n  second line  ", "Last\r\nparagraph"]
    assert split_paragraphs(" \n\t\n") == [] and split_paragraphs("one") == ["one"]
