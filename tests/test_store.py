"""The LanceDB store: upserts by id, rounds visible only once marked complete, traces, vector search."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uri_core.schemas import Knowledge, Scope, Segment
from uri_core.store import Store, WorkspaceError, _knowledge_schema


def unit(*values: float) -> np.ndarray:
    v = np.asarray(values, dtype=np.float32)
    return v / np.linalg.norm(v)


def piece(pid: str, kind: str = "policy", round_: int = 0, parents=(), segments=()) -> Knowledge:
    return Knowledge(id=pid, kind=kind, round=round_, title=f"title {pid}", code=f"code {pid}",
                     parent_ids=list(parents), segment_ids=list(segments))


def test_round_is_invisible_until_marked_complete(tmp_path: Path) -> None:
    store = Store(tmp_path)
    r0 = [piece("a", segments=["s1"]), piece("b", segments=["s2"])]
    store.put_round("policy", 0, r0, np.stack([unit(1, 0, 0, 0), unit(0, 1, 0, 0)]))
    assert [p.id for p in store.knowledge("policy")] == ["a", "b"]
    # a crash after the rows of round 1 were written but before its mark: readers must not see them
    half = [{**piece("m", round_=1, parents=["a", "b"]).model_dump(), "vector": unit(1, 1, 0, 0).tolist()}]
    store._upsert("knowledge", _knowledge_schema(4), half)
    assert store.db.open_table("knowledge").count_rows("round = 1") == 1
    assert store.last_round("policy") == 0
    assert [p.id for p in store.knowledge("policy")] == ["a", "b"]
    assert store.knowledge("policy", round_=1) == []
    assert [p.id for p in store.knowledge_search(unit(1, 1, 0, 0), "policy", 5)] in (["a", "b"], ["b", "a"])
    store.put_round("policy", 1, [piece("m", round_=1, parents=["a", "b"])], np.stack([unit(1, 1, 0, 0)]))
    assert [p.id for p in store.knowledge("policy")] == ["m"]
    assert [(r["kind"], r["round"], r["count"]) for r in store.rounds()] == [("policy", 0, 2), ("policy", 1, 1)]


def test_upserts_by_id_never_duplicate(tmp_path: Path) -> None:
    store = Store(tmp_path)
    vectors = np.stack([unit(1, 0, 0, 0), unit(0, 1, 0, 0)])
    for _ in range(2):
        store.put_round("reward", 0, [piece("a", "reward"), piece("b", "reward")], vectors)
        store.put_segments([Segment(id="s1", book="b.md", position=0, text="t", source="b.md:1")])
    assert store.db.open_table("knowledge").count_rows() == 2
    assert store.db.open_table("segments").count_rows() == 1
    assert store.db.open_table("rounds").count_rows() == 1
    changed = piece("a", "reward").model_copy(update={"title": "new title"})
    store.put_round("reward", 0, [changed], vectors[:1])
    assert {p.id: p.title for p in store.knowledge("reward")} == {"a": "new title", "b": "title b"}


def test_trace_goes_back_to_segments(tmp_path: Path) -> None:
    store = Store(tmp_path)
    store.put_segments([Segment(id=f"s{i}", book="b.md", position=i, text=f"para {i}", source=f"b.md:{i}")
                        for i in range(4)])
    v = np.stack([unit(1, 0, 0, 0), unit(0, 1, 0, 0), unit(0, 0, 1, 0)])
    store.put_round("dynamics", 0, [piece("a", "dynamics", segments=["s0", "s1"]),
                                    piece("b", "dynamics", segments=["s2"]),
                                    piece("c", "dynamics", segments=["s3"])], v)
    store.put_round("dynamics", 1, [piece("ab", "dynamics", 1, ["a", "b"], ["s0", "s1", "s2"]),
                                    piece("c1", "dynamics", 1, ["c"], ["s3"])], v[:2])
    store.put_round("dynamics", 2, [piece("top", "dynamics", 2, ["ab"], ["s0", "s1", "s2"])], v[:1])
    pieces, segments = store.trace("top")
    assert [(p.id, p.round) for p in pieces][0] == ("top", 2)
    assert {p.id for p in pieces} == {"top", "ab", "a", "b"}
    assert [s.text for s in segments] == ["para 0", "para 1", "para 2"]
    with pytest.raises(KeyError, match="nope"):
        store.trace("nope")


def test_scope_search_filters_kind_and_ranks_by_cosine(tmp_path: Path) -> None:
    store = Store(tmp_path)
    scopes = [Scope(id=f"{k}{i}", knowledge_id=f"k-{k}{i}", kind=k, description=f"{k} {i}")
              for k in ("policy", "reward") for i in range(3)]
    vectors = np.stack([unit(1, 0, 0, 0), unit(1, 1, 0, 0), unit(0, 0, 1, 0)] * 2)
    store.put_scopes(scopes, vectors)
    hits = store.scope_search(unit(1, 0.2, 0, 0), "reward", 3)
    assert [s.id for s, _ in hits] == ["reward0", "reward1", "reward2"]
    sims = [sim for _, sim in hits]
    assert sims == sorted(sims, reverse=True) and sims[0] == pytest.approx(float(unit(1, 0.2, 0, 0)[0]), abs=1e-5)
    assert len(store.scope_search(unit(1, 0, 0, 0), "policy", 2)) == 2
    assert store.scope_search(unit(1, 0, 0, 0), "dynamics", 5) == []


def test_schema_version_and_dimension_mismatch_are_refused(tmp_path: Path) -> None:
    store = Store(tmp_path)
    store.put_round("policy", 0, [piece("a")], np.stack([unit(1, 0, 0, 0)]))
    with pytest.raises(WorkspaceError, match="expected"):
        store.put_round("policy", 1, [piece("b", round_=1)], np.ones((1, 8), dtype=np.float32))
    (tmp_path / "lancedb" / "meta.json").write_text(json.dumps({"schema_version": 99}))
    with pytest.raises(WorkspaceError, match="schema version 99"):
        Store(tmp_path)


def test_a_new_understanding_replaces_the_old_one(tmp_path: Path) -> None:
    """Another book's pieces, rounds and scopes are gone once the next book's understanding starts, even
    where the first book reached a higher round than the second one ever will."""
    store = Store(tmp_path)
    first = [Segment(id="a1", book="a.md", position=0, text="first book", source="a.md:1")]
    store.start_understanding(first)
    store.put_round("policy", 0, [piece("a", segments=["a1"]), piece("b", segments=["a1"])],
                    np.stack([unit(1, 0, 0, 0), unit(0, 1, 0, 0)]))
    store.put_round("policy", 1, [piece("ab", round_=1, parents=["a", "b"], segments=["a1"])], np.stack([unit(1, 1, 0, 0)]))
    store.put_scopes([Scope(id="sc-ab", knowledge_id="ab", kind="policy", description="anywhere")],
                     np.stack([unit(1, 1, 0, 0)]))

    second = [Segment(id="b1", book="b.md", position=0, text="second book", source="b.md:1")]
    store.start_understanding(second)
    store.put_round("policy", 0, [piece("x", segments=["b1"])], np.stack([unit(0, 0, 1, 0)]))
    assert [p.id for p in store.knowledge()] == ["x"]
    assert [(r["kind"], r["round"]) for r in store.rounds()] == [("policy", 0)]
    assert store.scopes() == [] and store.scope_search(unit(1, 1, 0, 0), "policy", 5) == []
    assert [s.id for s in store.segments()] == ["b1"]
    with pytest.raises(KeyError):
        store.trace("ab")


def test_scopes_are_replaced_with_the_knowledge_they_describe(tmp_path: Path) -> None:
    store = Store(tmp_path)
    store.replace_scopes([Scope(id="old", knowledge_id="gone", kind="policy", description="d")],
                         np.stack([unit(1, 0, 0, 0)]))
    store.replace_scopes([Scope(id="new", knowledge_id="x", kind="policy", description="d")],
                         np.stack([unit(1, 0, 0, 0)]))
    assert [s.id for s in store.scopes()] == ["new"]
