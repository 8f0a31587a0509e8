"""LanceDB tables of a workspace: segments, knowledge (per aggregation round), scopes, and round marks.

Writes are batched upserts by id (merge_insert) under a file lock, so there is one writer at a time
even across processes. A round of knowledge becomes visible only once its mark in `rounds` says it
is complete: a crash mid-round leaves rows that no reader sees and that the re-run overwrites.
An understanding replaces the one before it (`start_understanding`), and scopes are replaced with the
knowledge they describe (`replace_scopes`): no piece, round or scope of an earlier book or an earlier
configuration stays visible.

lancedb is imported when a Store opens, so that `check_schema_version` costs the command line nothing.
"""

from __future__ import annotations

import fcntl
import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from uri_core.errors import WorkspaceError
from uri_core.schemas import Knowledge, Scope, Segment

SCHEMA_VERSION = 1


def _segments_schema() -> pa.Schema:
    return pa.schema([("id", pa.string()), ("book", pa.string()), ("position", pa.int64()), ("text", pa.string()),
                      ("source", pa.string())])


def _knowledge_schema(dim: int) -> pa.Schema:
    return pa.schema([("id", pa.string()), ("kind", pa.string()), ("round", pa.int64()), ("title", pa.string()),
                      ("code", pa.string()), ("parent_ids", pa.list_(pa.string())),
                      ("segment_ids", pa.list_(pa.string())), ("vector", pa.list_(pa.float32(), dim))])


def _scopes_schema(dim: int) -> pa.Schema:
    return pa.schema([("id", pa.string()), ("knowledge_id", pa.string()), ("kind", pa.string()),
                      ("description", pa.string()), ("fields", pa.list_(pa.string())),
                      ("vector", pa.list_(pa.float32(), dim))])


def _rounds_schema() -> pa.Schema:
    return pa.schema([("id", pa.string()), ("kind", pa.string()), ("round", pa.int64()), ("count", pa.int64()),
                      ("complete", pa.bool_())])


def _quote(value: str) -> str:
    return "'" + value.replace("'", "''") + "'"


TABLES = ("segments", "knowledge", "rounds", "scopes")


def check_schema_version(workspace: Path) -> None:
    """Raise WorkspaceError when the workspace's store was written by another schema version (reads only)."""
    meta = Path(workspace) / "lancedb" / "meta.json"
    if meta.exists():
        found = json.loads(meta.read_text()).get("schema_version")
        if found != SCHEMA_VERSION:
            raise WorkspaceError(f"workspace {workspace} was written with store schema version {found}, "
                                 f"this uri reads version {SCHEMA_VERSION}; use a new workspace")


class Store:
    def __init__(self, workspace: Path) -> None:
        import lancedb

        self.workspace = Path(workspace)
        self.path = self.workspace / "lancedb"
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._lock_path = self.path / ".write.lock"
            self._lock_path.touch(exist_ok=True)
        except OSError as err:
            raise WorkspaceError(f"workspace {self.workspace} is not writable: {err.strerror}") from err
        check_schema_version(self.workspace)
        meta = self.path / "meta.json"
        if not meta.exists():
            meta.write_text(json.dumps({"schema_version": SCHEMA_VERSION}))
        self.db = lancedb.connect(str(self.path))

    @contextmanager
    def _writer(self) -> Iterator[None]:
        with open(self._lock_path, "w") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def _names(self) -> list[str]:
        return list(self.db.list_tables().tables)

    def _table(self, name: str, schema: pa.Schema | None = None):
        if name in self._names():
            table = self.db.open_table(name)
            if schema is not None and table.schema != schema:
                raise WorkspaceError(f"table {name} in {self.path} has schema {table.schema}, expected {schema}; "
                                     "it was written by another version or embedding model: use a new workspace")
            return table
        if schema is None:
            return None
        return self.db.create_table(name, schema=schema)

    def _upsert(self, name: str, schema: pa.Schema, rows: list[dict[str, Any]]) -> None:
        if not rows:
            return
        data = pa.Table.from_pylist(rows, schema=schema)
        with self._writer():
            table = self._table(name, schema)
            table.merge_insert("id").when_matched_update_all().when_not_matched_insert_all().execute(data)

    def _rows(self, name: str, where: str | None = None) -> list[dict[str, Any]]:
        table = self._table(name)
        if table is None:
            return []
        query = table.search()
        if where:
            query = query.where(where)
        return query.limit(None).to_arrow().to_pylist() if table.count_rows() else []

    # ------------------------------------------------------------ segments

    def start_understanding(self, segments: list[Segment]) -> None:
        """Replace the book's paragraphs, and drop every piece, round mark and scope of the understanding
        before (another book's or another configuration's: a higher round of it would otherwise win)."""
        self.clear(*TABLES)
        self.put_segments(segments)

    def put_segments(self, segments: list[Segment]) -> None:
        self._upsert("segments", _segments_schema(), [s.model_dump() for s in segments])

    def segments(self, ids: list[str] | None = None) -> list[Segment]:
        where = None if ids is None else f"id IN ({', '.join(_quote(i) for i in ids)})" if ids else "false"
        rows = self._rows("segments", where)
        return sorted((Segment(**r) for r in rows), key=lambda s: (s.book, s.position))

    # ------------------------------------------------------------ knowledge, by round

    def put_round(self, kind: str, round_: int, pieces: list[Knowledge], vectors: np.ndarray) -> None:
        """Write a round's pieces, then mark the round complete (the mark is what makes it visible)."""
        if pieces:
            dim = int(vectors.shape[1])
            rows = [{**p.model_dump(), "vector": v.astype(np.float32).tolist()} for p, v in
                    zip(pieces, vectors, strict=True)]
            self._upsert("knowledge", _knowledge_schema(dim), rows)
        mark = {"id": f"{kind}:{round_}", "kind": kind, "round": round_, "count": len(pieces), "complete": True}
        self._upsert("rounds", _rounds_schema(), [mark])

    def rounds(self, kind: str | None = None) -> list[dict[str, Any]]:
        where = f"kind = {_quote(kind)}" if kind else None
        rows = [r for r in self._rows("rounds", where) if r["complete"]]
        return sorted(rows, key=lambda r: (r["kind"], r["round"]))

    def last_round(self, kind: str) -> int | None:
        rounds = self.rounds(kind)
        return rounds[-1]["round"] if rounds else None

    def knowledge(self, kind: str | None = None, round_: int | None = None, with_vectors: bool = False,
                  ) -> list[Knowledge] | tuple[list[Knowledge], np.ndarray]:
        """Pieces of one completed round (the last one when `round_` is None), of one kind or of all kinds."""
        kinds = [kind] if kind else sorted({r["kind"] for r in self.rounds()})
        pieces: list[Knowledge] = []
        vectors: list[list[float]] = []
        for k in kinds:
            r = self.last_round(k) if round_ is None else round_
            if r is None or r not in {m["round"] for m in self.rounds(k)}:
                continue
            for row in sorted(self._rows("knowledge", f"kind = {_quote(k)} AND round = {r}"), key=lambda x: x["id"]):
                vectors.append(row.pop("vector"))
                row.pop("_distance", None)
                pieces.append(Knowledge(**row))
        if with_vectors:
            return pieces, np.asarray(vectors, dtype=np.float32)
        return pieces

    def piece(self, knowledge_id: str) -> Knowledge | None:
        rows = self._rows("knowledge", f"id = {_quote(knowledge_id)}")
        if not rows:
            return None
        row = rows[0]
        row.pop("vector")
        row.pop("_distance", None)
        return Knowledge(**row)

    def trace(self, knowledge_id: str) -> tuple[list[Knowledge], list[Segment]]:
        """The piece, all its ancestors down to round 0, and the book paragraphs they came from."""
        seen: dict[str, Knowledge] = {}
        frontier = [knowledge_id]
        while frontier:
            kid = frontier.pop()
            if kid in seen:
                continue
            piece = self.piece(kid)
            if piece is None:
                raise KeyError(f"no knowledge piece with id {kid!r}")
            seen[kid] = piece
            frontier.extend(piece.parent_ids)
        segment_ids = sorted({s for p in seen.values() for s in p.segment_ids})
        return sorted(seen.values(), key=lambda p: -p.round), self.segments(segment_ids)

    def knowledge_search(self, vector: np.ndarray, kind: str, limit: int) -> list[Knowledge]:
        """Plain vector retrieval: the pieces of the last round nearest to `vector` (cosine)."""
        r = self.last_round(kind)
        table = self._table("knowledge")
        if r is None or table is None:
            return []
        rows = (table.search(vector.astype(np.float32)).distance_type("cosine")
                .where(f"kind = {_quote(kind)} AND round = {r}", prefilter=True).limit(limit).to_arrow().to_pylist())
        return [Knowledge(**{k: v for k, v in row.items() if k not in ("vector", "_distance")}) for row in rows]

    # ------------------------------------------------------------ scopes

    def put_scopes(self, scopes: list[Scope], vectors: np.ndarray) -> None:
        if not scopes:
            return
        rows = [{**s.model_dump(), "vector": v.astype(np.float32).tolist()} for s, v in
                zip(scopes, vectors, strict=True)]
        self._upsert("scopes", _scopes_schema(int(vectors.shape[1])), rows)

    def replace_scopes(self, scopes: list[Scope], vectors: np.ndarray) -> None:
        """The scopes of the current knowledge, and no scope of a piece that is gone."""
        self.clear("scopes")
        self.put_scopes(scopes, vectors)

    def scopes(self, kind: str | None = None) -> list[Scope]:
        rows = self._rows("scopes", f"kind = {_quote(kind)}" if kind else None)
        return sorted((Scope(**{k: v for k, v in r.items() if k not in ("vector", "_distance")}) for r in rows),
                      key=lambda s: s.id)

    def scope_search(self, vector: np.ndarray, kind: str, limit: int) -> list[tuple[Scope, float]]:
        """The `limit` scopes of `kind` nearest to `vector`, with their cosine similarity, best first."""
        table = self._table("scopes")
        if table is None or table.count_rows() == 0:
            return []
        rows = (table.search(vector.astype(np.float32)).distance_type("cosine")
                .where(f"kind = {_quote(kind)}", prefilter=True).limit(limit).to_arrow().to_pylist())
        out = []
        for row in rows:
            distance = row.pop("_distance")
            row.pop("vector")
            out.append((Scope(**row), 1.0 - float(distance)))
        return out

    def scope_search_many(self, vectors: np.ndarray, kind: str, limit: int) -> list[list[tuple[Scope, float]]]:
        """scope_search for each row of `vectors`, in one query (one scan of the table for all of them)."""
        table = self._table("scopes")
        out: list[list[tuple[Scope, float]]] = [[] for _ in range(len(vectors))]
        if table is None or table.count_rows() == 0 or not len(vectors):
            return out
        for i, row in self._search_many(table, vectors, f"kind = {_quote(kind)}", limit):
            distance = row.pop("_distance")
            row.pop("vector")
            out[i].append((Scope(**row), 1.0 - float(distance)))
        return out

    def knowledge_search_many(self, vectors: np.ndarray, kind: str, limit: int) -> list[list[Knowledge]]:
        """knowledge_search for each row of `vectors`, in one query."""
        r = self.last_round(kind)
        table = self._table("knowledge")
        out: list[list[Knowledge]] = [[] for _ in range(len(vectors))]
        if r is None or table is None or not len(vectors):
            return out
        for i, row in self._search_many(table, vectors, f"kind = {_quote(kind)} AND round = {r}", limit):
            out[i].append(Knowledge(**{k: v for k, v in row.items() if k not in ("vector", "_distance")}))
        return out

    @staticmethod
    def _search_many(table: Any, vectors: np.ndarray, where: str, limit: int) -> Iterator[tuple[int, dict[str, Any]]]:
        """(query index, row) of a multi-vector query: LanceDB answers each vector, nearest first."""
        rows = (table.search(list(np.asarray(vectors, dtype=np.float32))).distance_type("cosine")
                .where(where, prefilter=True).limit(limit).to_arrow().to_pylist())
        for row in rows:
            yield int(row.pop("query_index", 0)), row

    def pieces_by_id(self, ids: list[str]) -> dict[str, Knowledge]:
        if not ids:
            return {}
        rows = self._rows("knowledge", f"id IN ({', '.join(_quote(i) for i in ids)})")
        return {r["id"]: Knowledge(**{k: v for k, v in r.items() if k not in ("vector", "_distance")}) for r in rows}

    def clear(self, *names: str) -> None:
        with self._writer():
            for name in names:
                if name in self._names():
                    self.db.drop_table(name)

    def clear_all(self) -> None:
        self.clear(*TABLES)
