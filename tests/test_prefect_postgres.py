"""Prefect's server on PostgreSQL (PREFECT_API_DATABASE_CONNECTION_URL, asyncpg), the form a team runs: a
flow run by a client process is kept in that database."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from helpers import ROOT, prefect_server

pytestmark = pytest.mark.slow

FLOW = """
from prefect import flow, task

@task
def double(x: int) -> int:
    return 2 * x

@flow(name="on-postgres")
def on_postgres(n: int) -> int:
    return sum(double.map(range(n)).result())

print("result", on_postgres(4))
"""


def test_a_prefect_server_on_postgres_keeps_the_flow_runs_of_its_clients(pg_database: str, tmp_path: Path) -> None:
    import psycopg

    asyncpg_url = pg_database.replace("postgresql://", "postgresql+asyncpg://", 1)
    with prefect_server(tmp_path / "server", PREFECT_API_DATABASE_CONNECTION_URL=asyncpg_url) as (url, env):
        done = subprocess.run([sys.executable, "-c", FLOW], cwd=ROOT, env={**env, "PREFECT_API_URL": url},
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "result 12" in done.stdout
    assert not (tmp_path / "server" / "prefect.db").exists()  # not the SQLite default
    with psycopg.connect(pg_database) as conn:
        runs = conn.execute("SELECT f.name, r.state_type FROM flow_run r JOIN flow f ON f.id = r.flow_id").fetchall()
        tasks = conn.execute("SELECT count(*) FROM task_run WHERE state_type = 'COMPLETED'").fetchone()[0]
    assert runs == [("on-postgres", "COMPLETED")]
    assert tasks == 4
