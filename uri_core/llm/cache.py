"""Content-addressed response cache and usage ledger: one SQLite file (WAL mode, the embedded default) or
a PostgreSQL database shared by many machines (`URI_LLM_CACHE=postgresql://...`, psycopg 3).

Only validated answers are stored, so a re-run of a partially failed batch re-sends exactly the calls
that had not succeeded. Answers and usage counts are buffered here and written together, one transaction
at a time: at most FLUSH_S after they happen, whenever the gateway's batch ends (Gateway.run), and before
the gateway hands a fresh answer to its caller (Gateway._committed), so a killed process loses no answer
it had received.

Both backends run the same SQL; they differ in placeholders, column types, how a transaction starts, and
claims: on PostgreSQL a process that is about to send a request holds a session advisory lock on its key
until the answer is committed (or the send failed), and another process missing the same key waits for
it instead of sending it again. The server drops a killed process's locks with its connection. The
SQLite file has no claims: the processes of one machine may each send a request that none had cached.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import logging
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

FLUSH_S = 0.5  # answers and usage counts are written in batches, at most this long after they happen
USAGE_FIELDS = ("calls", "cache_hits", "reasks", "failures", "valid_first", "valid_after_reask",
                "never_valid", "prompt_tokens", "completion_tokens", "cost")
POSTGRES_SCHEMES = ("postgresql://", "postgres://")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS responses (
    key TEXT PRIMARY KEY,
    model TEXT NOT NULL,
    stage TEXT NOT NULL,
    answer TEXT NOT NULL,
    created {real} NOT NULL
);
CREATE TABLE IF NOT EXISTS usage (
    stage TEXT NOT NULL,
    role TEXT NOT NULL,
    model TEXT NOT NULL,
    {cols},
    PRIMARY KEY (stage, role, model)
);
CREATE TABLE IF NOT EXISTS embeddings (
    key TEXT PRIMARY KEY,
    vector {blob} NOT NULL
)
"""


def request_key(**parts: Any) -> str:
    """sha256 over the canonical JSON of everything that determines an answer."""
    blob = json.dumps(parts, sort_keys=True, ensure_ascii=False, default=str).encode()
    return hashlib.sha256(blob).hexdigest()


def is_postgres(location: str | Path) -> bool:
    return isinstance(location, str) and location.startswith(POSTGRES_SCHEMES)


class _SqliteDb:
    param, real, blob = "?", "REAL", "BLOB"

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(path, timeout=60, check_same_thread=False, isolation_level=None)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=NORMAL")
        self.conn.execute("PRAGMA busy_timeout=60000")

    @contextmanager
    def transaction(self, immediate: bool = True) -> Iterator[None]:
        self.conn.execute("BEGIN IMMEDIATE" if immediate else "BEGIN")
        try:
            yield
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    def create(self, statements: list[str]) -> None:
        with self.transaction():
            for sql in statements:
                self.conn.execute(sql)

    def execute(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        return self.conn.execute(sql, params).fetchall()

    def executemany(self, sql: str, rows: list[Sequence[Any]]) -> None:
        self.conn.executemany(sql, rows)

    def write(self, batches: list[tuple[str, list[Sequence[Any]]]], release: list[str]) -> None:
        with self.transaction():
            for sql, rows in batches:
                self.conn.executemany(sql, rows)

    def claim(self, key: str, sql_get: str) -> tuple[bool, str | None]:
        rows = self.execute(sql_get, (key,))
        return True, rows[0][0] if rows else None

    def release(self, keys: list[str]) -> None:
        pass

    def close(self) -> None:
        self.conn.close()


class _PostgresDb:
    param, real, blob = "%s", "DOUBLE PRECISION", "BYTEA"
    _SCHEMA_LOCK = 0x75726963  # serialises CREATE TABLE IF NOT EXISTS between processes starting at once

    def __init__(self, url: str) -> None:
        try:
            import psycopg
        except ImportError as err:  # pragma: no cover - psycopg is a dependency
            raise RuntimeError("a postgresql:// LLM cache needs psycopg: pip install 'psycopg[binary]'") from err
        try:
            self.conn = psycopg.connect(url, autocommit=True)
        except psycopg.OperationalError as err:
            raise ConnectionError(f"cannot reach the LLM cache database {_redact(url)}: {err}") from err
        # a commit returns before the server's WAL reaches its disk: a killed client loses nothing it had
        # committed; only a crash of the server itself may lose its last fraction of a second
        self.conn.execute("SET synchronous_commit TO off")

    @contextmanager
    def transaction(self, immediate: bool = True) -> Iterator[None]:
        with self.conn.transaction():
            yield

    def create(self, statements: list[str]) -> None:
        with self.transaction():
            self.conn.execute("SELECT pg_advisory_xact_lock(%s)", (self._SCHEMA_LOCK,))
            for sql in statements:
                self.conn.execute(sql)

    def execute(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        cur = self.conn.execute(sql, params)
        return cur.fetchall() if cur.description else []

    def executemany(self, sql: str, rows: list[Sequence[Any]]) -> None:
        with self.conn.cursor() as cur:
            cur.executemany(sql, rows)

    def write(self, batches: list[tuple[str, list[Sequence[Any]]]], release: list[str]) -> None:
        """One transaction, then the claims given up: one round trip (a pipeline runs them in order, so no
        waiter is let in before the answers are visible)."""
        with self.conn.pipeline(), self.conn.cursor() as cur:
            with self.conn.transaction():
                for sql, rows in batches:
                    cur.executemany(sql, rows)
            if release:
                cur.execute(self._SQL_RELEASE, ([_lock_id(k) for k in release],))

    def claim(self, key: str, sql_get: str) -> tuple[bool, str | None]:
        """The lock, then the answer as committed once the lock is held (the next statement's snapshot):
        one round trip."""
        with self.conn.pipeline():
            lock = self.conn.execute("SELECT pg_try_advisory_lock(%s)", (_lock_id(key),))
            get = self.conn.execute(sql_get, (key,))
        held = bool(lock.fetchone()[0])
        row = get.fetchone()
        return held, row[0] if row else None

    _SQL_RELEASE = "SELECT pg_advisory_unlock(k) FROM unnest(%s::bigint[]) AS k"

    def release(self, keys: list[str]) -> None:
        if keys:
            self.conn.execute(self._SQL_RELEASE, ([_lock_id(k) for k in keys],))

    def close(self) -> None:
        self.conn.close()


def _lock_id(key: str) -> int:
    return int.from_bytes(bytes.fromhex(key[:16]), "big", signed=True)


def _redact(url: str) -> str:
    """The URL without its password, for messages."""
    scheme, _, rest = url.partition("://")
    creds, at, host = rest.rpartition("@")
    return f"{scheme}://{creds.split(':')[0]}:***@{host}" if at and ":" in creds else url


class ResponseCache:
    def __init__(self, location: str | Path) -> None:
        """`location`: a path of an SQLite file or a postgresql:// URL (libpq's; PGPASSWORD and ~/.pgpass
        keep the password out of it)."""
        if is_postgres(location):
            self.location = str(location)
            self._db: _SqliteDb | _PostgresDb = _PostgresDb(self.location)
        else:
            path = Path(location).resolve()
            self.location = str(path)
            self._db = _SqliteDb(path)
        p = self._db.param
        self._sql_get = f"SELECT answer FROM responses WHERE key = {p}"
        self._sql_put = (f"INSERT INTO responses (key, model, stage, answer, created) VALUES ({p}, {p}, {p}, {p}, {p}) "
                         "ON CONFLICT (key) DO NOTHING")
        sets = ", ".join(f"{c} = usage.{c} + excluded.{c}" for c in USAGE_FIELDS)
        self._sql_usage = (f"INSERT INTO usage (stage, role, model, {', '.join(USAGE_FIELDS)}) "
                           f"VALUES ({', '.join([p] * (3 + len(USAGE_FIELDS)))}) "
                           f"ON CONFLICT (stage, role, model) DO UPDATE SET {sets}")
        self._sql_put_embedding = f"INSERT INTO embeddings (key, vector) VALUES ({p}, {p}) ON CONFLICT (key) DO NOTHING"
        self._lock = threading.Lock()
        schema = _SCHEMA.format(real=self._db.real, blob=self._db.blob,
                                cols=",\n    ".join(f"{f} {self._db.real} NOT NULL DEFAULT 0" for f in USAGE_FIELDS))
        with self._lock:
            self._db.create([s for s in schema.split(";") if s.strip()])
        self._pending: dict[tuple[str, str, str], dict[str, float]] = {}
        self._pending_answers: dict[str, tuple[str, str, str, float]] = {}  # key -> (model, stage, answer, time)
        self._claims: set[str] = set()
        self._last_flush = time.monotonic()
        self._closed = False
        atexit.register(self._flush_at_exit)

    def get(self, key: str) -> str | None:
        with self._lock:
            pending = self._pending_answers.get(key)
            if pending is not None:
                return pending[2]
            rows = self._db.execute(self._sql_get, (key,))
        return rows[0][0] if rows else None

    def put(self, key: str, *, model: str, stage: str, answer: str) -> None:
        with self._lock:
            self._pending_answers.setdefault(key, (model, stage, answer, time.time()))
        self._flush_if_due()

    def count(self) -> int:
        self.flush()
        with self._lock:
            return self._db.execute("SELECT COUNT(*) FROM responses")[0][0]

    # ------------------------------------------------------------ claims (PostgreSQL; SQLite always grants)

    def claim(self, key: str) -> tuple[bool, str | None]:
        """(held, answer): held when this process may send `key` because no other process holds it, until
        the key's answer is committed by flush() or release() gives it up; the answer where one is cached
        (then nothing is held)."""
        with self._lock:
            pending = self._pending_answers.get(key)
            if pending is not None:
                return False, pending[2]
            if key in self._claims:
                return True, None
            if self._closed:
                return False, None
            held, answer = self._db.claim(key, self._sql_get)
            if held and answer is not None:
                self._db.release([key])
            elif held:
                self._claims.add(key)
            return held and answer is None, answer

    def release(self, key: str) -> None:
        """Give up a claim without an answer (the send failed or its answer did not validate)."""
        with self._lock:
            if key in self._claims and not self._closed:
                self._claims.discard(key)
                self._db.release([key])

    # ------------------------------------------------------------ usage ledger

    def add_usage(self, stage: str, role: str, model: str, **counts: float) -> None:
        unknown = set(counts) - set(USAGE_FIELDS)
        if unknown:
            raise ValueError(f"unknown usage fields: {sorted(unknown)}")
        with self._lock:
            row = self._pending.setdefault((stage, role, model), {})
            for col, value in counts.items():
                row[col] = row.get(col, 0.0) + value
        self._flush_if_due()

    def _flush_if_due(self) -> None:
        if time.monotonic() - self._last_flush >= FLUSH_S:
            self.flush()

    def flush(self) -> None:
        """Write the pending answers and usage counts, all in one transaction, then give up the claims of
        the answers written. Rows go in key order, so two writers lock shared rows in the same order."""
        with self._lock:
            self._last_flush = time.monotonic()
            if self._closed or not (self._pending or self._pending_answers):
                return
            answers = sorted(self._pending_answers.items())
            done = [key for key, _ in answers if key in self._claims]
            self._db.write([(self._sql_put, [(key, *row) for key, row in answers]),
                            (self._sql_usage, [(*key, *[row.get(c, 0.0) for c in USAGE_FIELDS])
                                               for key, row in sorted(self._pending.items())])], done)
            self._pending, self._pending_answers = {}, {}
            self._claims.difference_update(done)

    def _flush_at_exit(self) -> None:
        try:
            self.flush()
        except Exception as err:  # the database went away first (a server stopped before this process)
            log.warning("the LLM cache %s could not write its last answers and usage counts: %s",
                        _redact(self.location), err)

    def usage_rows(self) -> list[dict[str, Any]]:
        self.flush()
        with self._lock:
            rows = self._db.execute(f"SELECT stage, role, model, {', '.join(USAGE_FIELDS)} FROM usage "
                                    "ORDER BY stage, role, model")
        names = ("stage", "role", "model", *USAGE_FIELDS)
        return [dict(zip(names, row, strict=True)) for row in rows]

    # ------------------------------------------------------------ embeddings

    def get_embeddings(self, keys: list[str]) -> dict[str, bytes]:
        out: dict[str, bytes] = {}
        p = self._db.param
        with self._lock:
            for i in range(0, len(keys), 500):
                chunk = keys[i:i + 500]
                q = f"SELECT key, vector FROM embeddings WHERE key IN ({', '.join([p] * len(chunk))})"
                out.update((k, bytes(v)) for k, v in self._db.execute(q, chunk))
        return out

    def put_embeddings(self, items: dict[str, bytes]) -> None:
        with self._lock, self._db.transaction(immediate=False):
            self._db.executemany(self._sql_put_embedding, sorted(items.items()))

    def close(self) -> None:
        self.flush()
        with self._lock:
            self._closed = True
            self._claims.clear()
            self._db.close()
