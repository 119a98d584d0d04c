"""A throw-away PostgreSQL server on loopback, for the tests and the scale-out benchmark.

``TemporaryPostgres`` finds ``initdb`` and ``pg_ctl`` (on PATH, then in
``/usr/lib/postgresql/<version>/bin``, newest first), creates a cluster in a fresh
temporary folder, starts it on a free port of 127.0.0.1 with trust authentication and
its Unix socket in the same folder, and removes everything on ``stop()``.

PostgreSQL refuses to run as root. As root (CI runs so), the cluster belongs to the
``postgres`` system account when it exists (the Debian package creates it) and to
``nobody`` otherwise; the commands run under that account through ``subprocess``'s
``user=``/``group=`` arguments (no sudo, runuser or su needed), and the temporary
folder, created directly under the system temporary directory, is handed to it.
``fsync`` and ``full_page_writes`` are off (the data is thrown away anyway), but commits
stay synchronous: with ``synchronous_commit=off`` an immediate stop would lose the last
commits, which the database-loss test must not see.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path


def find_binaries() -> Path | None:
    """The folder holding ``initdb`` and ``pg_ctl``, or None."""
    on_path = shutil.which("initdb")
    if on_path and shutil.which("pg_ctl"):
        return Path(os.path.realpath(on_path)).parent
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin"), key=lambda p: int(Path(p).parent.name), reverse=True)
    for folder in candidates:
        if (Path(folder) / "initdb").exists() and (Path(folder) / "pg_ctl").exists():
            return Path(folder)
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _account() -> tuple[int, int] | None:
    """(uid, gid) to run the server as, or None to run as the current user."""
    if os.geteuid() != 0:
        return None
    for name in ("postgres", "nobody"):
        try:
            entry = pwd.getpwnam(name)
        except KeyError:
            continue
        return entry.pw_uid, entry.pw_gid
    raise RuntimeError("running as root, and there is neither a 'postgres' nor a 'nobody' account to run PostgreSQL")


@dataclass
class TemporaryPostgres:
    """A running temporary server; ``url`` is its ``postgres`` database."""

    bin_dir: Path
    folder: Path
    port: int
    account: tuple[int, int] | None

    @property
    def data(self) -> Path:
        return self.folder / "data"

    def url(self, database: str = "postgres") -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/{database}"

    def _run(self, *args: str, check: bool = True, timeout: float = 120) -> subprocess.CompletedProcess[str]:
        kwargs: dict = {}
        if self.account is not None:
            kwargs = {"user": self.account[0], "group": self.account[1], "extra_groups": []}
        env = {**os.environ, "LC_ALL": "C", "PGTZ": "UTC"}
        return subprocess.run(
            args, capture_output=True, text=True, check=check, timeout=timeout, cwd=self.folder, env=env, **kwargs
        )

    @classmethod
    def start(cls, bin_dir: Path | None = None, attempts: int = 3) -> TemporaryPostgres:
        bin_dir = bin_dir or find_binaries()
        if bin_dir is None:
            raise FileNotFoundError("PostgreSQL server binaries (initdb, pg_ctl) not found")
        account = _account()
        folder = Path(tempfile.mkdtemp(prefix="stewart-pg-", dir="/tmp" if os.path.isdir("/tmp") else None))
        if account is not None:
            os.chown(folder, *account)
        server = cls(bin_dir, folder, 0, account)
        try:
            server._run(
                str(bin_dir / "initdb"), "-D", str(server.data), "-U", "postgres", "--auth=trust", "-E", "UTF8",
                "--no-sync",
            )  # fmt: skip
            last = ""
            for _ in range(attempts):  # a free port can be taken between the probe and the bind
                server.port = free_port()
                r = server._pg_start()
                if r.returncode == 0:
                    return server
                last = r.stdout + r.stderr + server.log()
            raise RuntimeError(f"PostgreSQL did not start: {last}")
        except BaseException:
            server.stop()
            raise

    def _pg_start(self) -> subprocess.CompletedProcess[str]:
        options = (
            f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 -c fsync=off "
            "-c full_page_writes=off -c max_connections=100"
        )
        return self._run(
            str(self.bin_dir / "pg_ctl"), "-D", str(self.data), "-l", str(self.folder / "log"), "-o", options,
            "-w", "-t", "60", "start", check=False,
        )  # fmt: skip

    def restart(self) -> None:
        """Start a halted server again on the same port."""
        r = self._pg_start()
        if r.returncode != 0:
            raise RuntimeError(f"PostgreSQL did not restart: {r.stdout}{r.stderr}{self.log()}")

    def log(self) -> str:
        try:
            return (self.folder / "log").read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, mode: str = "immediate") -> None:
        """Stop the server (if running) and delete its folder."""
        self.halt(mode)
        shutil.rmtree(self.folder, ignore_errors=True)

    def halt(self, mode: str = "immediate") -> None:
        """Stop the server and keep its data (``restart`` brings it back)."""
        if (self.data / "postmaster.pid").exists():
            self._run(str(self.bin_dir / "pg_ctl"), "-D", str(self.data), "-m", mode, "-w", "stop", check=False)

    def create_database(self, name: str) -> str:
        """A new empty database; returns its URL."""
        import psycopg

        with psycopg.connect(
            host="127.0.0.1", port=self.port, user="postgres", dbname="postgres", autocommit=True
        ) as c:
            c.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)


def wait_for(predicate, timeout: float, interval: float = 0.05) -> bool:  # type: ignore[no-untyped-def]
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())
