"""Content-addressed response cache and usage ledger in one SQLite file (WAL mode).

Only validated answers are stored, so a re-run of a partially failed batch re-sends exactly the
calls that had not succeeded. WAL plus a busy timeout makes it safe for several processes at once.
Answers and usage counts are written in batches, one transaction at most every FLUSH_S and whenever
the gateway's batch ends (Gateway.run), so a crash loses at most the last FLUSH_S of answers.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

FLUSH_S = 0.5  # answers and usage counts are written in batches, at most this long after they happen
USAGE_FIELDS = ("calls", "cache_hits", "reasks", "failures", "valid_first", "valid_after_reask",
                "never_valid", "prompt_tokens", "completion_tokens", "cost")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS responses (
    key TEXT PRIMARY KEY,
    model TEXT NOT NULL,
    stage TEXT NOT NULL,
    answer TEXT NOT NULL,
    created REAL NOT NULL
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
    vector BLOB NOT NULL
);
""".format(cols=",\n    ".join(f"{f} REAL NOT NULL DEFAULT 0" for f in USAGE_FIELDS))


def request_key(**parts: Any) -> str:
    """sha256 over the canonical JSON of everything that determines an answer."""
    blob = json.dumps(parts, sort_keys=True, ensure_ascii=False, default=str).encode()
    return hashlib.sha256(blob).hexdigest()


class ResponseCache:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._conn = sqlite3.connect(self.path, timeout=60, check_same_thread=False, isolation_level=None)
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=NORMAL")
        self._conn.execute("PRAGMA busy_timeout=60000")
        with self._lock:
            self._conn.executescript(_SCHEMA)
        self._pending: dict[tuple[str, str, str], dict[str, float]] = {}
        self._pending_answers: dict[str, tuple[str, str, str, float]] = {}  # key -> (model, stage, answer, time)
        self._last_flush = time.monotonic()
        self._closed = False
        atexit.register(self.flush)

    def get(self, key: str) -> str | None:
        with self._lock:
            pending = self._pending_answers.get(key)
            if pending is not None:
                return pending[2]
            row = self._conn.execute("SELECT answer FROM responses WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    def put(self, key: str, *, model: str, stage: str, answer: str) -> None:
        with self._lock:
            self._pending_answers.setdefault(key, (model, stage, answer, time.time()))
        self._flush_if_due()

    def count(self) -> int:
        self.flush()
        with self._lock:
            return self._conn.execute("SELECT COUNT(*) FROM responses").fetchone()[0]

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
        """Write the pending answers and usage counts, all in one transaction."""
        sets = ", ".join(f"{c} = {c} + excluded.{c}" for c in USAGE_FIELDS)
        sql = (f"INSERT INTO usage (stage, role, model, {', '.join(USAGE_FIELDS)}) "
               f"VALUES (?, ?, ?, {', '.join('?' * len(USAGE_FIELDS))}) "
               f"ON CONFLICT (stage, role, model) DO UPDATE SET {sets}")
        with self._lock:
            self._last_flush = time.monotonic()
            if self._closed or not (self._pending or self._pending_answers):
                return
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                self._conn.executemany(
                    "INSERT OR IGNORE INTO responses (key, model, stage, answer, created) VALUES (?, ?, ?, ?, ?)",
                    [(key, *row) for key, row in self._pending_answers.items()])
                self._conn.executemany(sql, [(*key, *[row.get(c, 0.0) for c in USAGE_FIELDS])
                                             for key, row in self._pending.items()])
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise
            self._conn.execute("COMMIT")
            self._pending, self._pending_answers = {}, {}

    def usage_rows(self) -> list[dict[str, Any]]:
        self.flush()
        with self._lock:
            cur = self._conn.execute(f"SELECT stage, role, model, {', '.join(USAGE_FIELDS)} FROM usage "
                                     "ORDER BY stage, role, model")
            names = [d[0] for d in cur.description]
            return [dict(zip(names, row, strict=True)) for row in cur.fetchall()]

    # ------------------------------------------------------------ embeddings

    def get_embeddings(self, keys: list[str]) -> dict[str, bytes]:
        out: dict[str, bytes] = {}
        with self._lock:
            for i in range(0, len(keys), 500):
                chunk = keys[i:i + 500]
                q = f"SELECT key, vector FROM embeddings WHERE key IN ({', '.join('?' * len(chunk))})"
                out.update(self._conn.execute(q, chunk).fetchall())
        return out

    def put_embeddings(self, items: dict[str, bytes]) -> None:
        with self._lock:
            self._conn.execute("BEGIN")
            self._conn.executemany("INSERT OR IGNORE INTO embeddings (key, vector) VALUES (?, ?)", items.items())
            self._conn.execute("COMMIT")

    def close(self) -> None:
        self.flush()
        with self._lock:
            self._closed = True
            self._conn.close()
