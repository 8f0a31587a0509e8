"""A PostgreSQL server of one's own from the system's binaries (Debian's `postgresql` package): a data
directory made by initdb, listening on loopback only, trust authentication for its one user `uri`.

For the tests, the benchmarks and trying the shared LLM cache and a Prefect server on PostgreSQL on one
machine (`make postgres`); a team's server is set up by its administrator. Run as root, the server runs
as the `postgres` system user (initdb refuses root), in a data directory handed to that user.

    python -m uri_core.postgres_server start DIR [--port 5432] [--database prefect]   # prints the URL
    python -m uri_core.postgres_server stop DIR
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

USER = "uri"
SYSTEM_USER = "postgres"


def bindir() -> Path:
    """The directory of initdb and pg_ctl: Debian keeps them under /usr/lib/postgresql/<version>/bin."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"), key=lambda p: int(Path(p).parts[4]))
    initdb = found[-1] if found else shutil.which("initdb")
    if not initdb:
        raise FileNotFoundError("PostgreSQL's initdb is not installed: apt-get install postgresql (Debian)")
    return Path(initdb).parent


def _as_server_user() -> list[str]:
    return ["runuser", "-u", SYSTEM_USER, "--"] if os.geteuid() == 0 else []


def _run(cmd: list[str]) -> None:
    done = subprocess.run(_as_server_user() + cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:2])} exited {done.returncode}: {done.stderr.strip() or done.stdout.strip()}")


def url(port: int, database: str = USER) -> str:
    return f"postgresql://{USER}@127.0.0.1:{port}/{database}"


def start(data: Path, port: int, fsync: bool = True) -> str:
    """initdb `data` where it holds no cluster yet, start the server on 127.0.0.1:`port`; its URL.
    fsync=False (tests): a crash of the machine may corrupt the cluster; a killed client loses nothing."""
    data = Path(data).resolve()
    data.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        shutil.chown(data, SYSTEM_USER, SYSTEM_USER)
        data.chmod(0o700)
    bins = bindir()
    fresh = not (data / "PG_VERSION").exists()
    if fresh:
        _run([str(bins / "initdb"), "-D", str(data), "-U", USER, "--auth=trust", "-E", "UTF8", "--no-instructions"])
    options = f"-p {port} -c listen_addresses=127.0.0.1 -k {data} -c max_connections=200"
    if not fsync:
        options += " -c fsync=off -c full_page_writes=off"
    status = subprocess.run(_as_server_user() + [str(bins / "pg_ctl"), "-D", str(data), "status"], capture_output=True)
    if status.returncode != 0:  # 0: running already
        _run([str(bins / "pg_ctl"), "-D", str(data), "-l", str(data / "server.log"), "-o", options, "-w", "-t", "60",
              "start"])
    if fresh:
        create_database(url(port, "postgres"), USER)
    return url(port)


def stop(data: Path) -> None:
    _run([str(bindir() / "pg_ctl"), "-D", str(Path(data).resolve()), "-m", "fast", "-w", "stop"])


def create_database(server_url: str, name: str, exist_ok: bool = False) -> str:
    """A new empty database on the server (or, with exist_ok, the one of that name); its URL."""
    import psycopg

    with psycopg.connect(server_url, autocommit=True) as conn:
        exists = conn.execute("SELECT 1 FROM pg_database WHERE datname = %s", (name,)).fetchone()
        if exists and not exist_ok:
            raise ValueError(f"database {name!r} exists already")
        if not exists:
            conn.execute(f'CREATE DATABASE "{name}"')
    return server_url.rsplit("/", 1)[0] + f"/{name}"


@contextmanager
def running(data: Path, port: int, fsync: bool = True) -> Iterator[str]:
    server = start(data, port, fsync)
    try:
        yield server
    finally:
        stop(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("start", "stop"))
    parser.add_argument("data", type=Path)
    parser.add_argument("--port", type=int, default=5432)
    parser.add_argument("--database", action="append", default=[], help="also make sure this database exists")
    args = parser.parse_args()
    if args.action == "start":
        server = start(args.data, args.port)
        for name in args.database:
            create_database(server, name, exist_ok=True)
        print(server)
    else:
        stop(args.data)


if __name__ == "__main__":
    main()
