"""Hostile storages and the messages about them: passwords the driver misreads.

A password is masked wherever a driver's message could show a piece of it: no fragment of
three characters or more may reach standard output or standard error. An unreachable port
(``localhost:1``) is enough: the driver refuses, or fails to resolve the host it misread,
and the retries run on a fake clock.
"""

from __future__ import annotations

import types
from pathlib import Path

import pytest

from stewart_opt.cli import main
from stewart_opt.optimization import _storage
from stewart_opt.optimization._storage import redact, redact_url

pytestmark = pytest.mark.optuna

ROOT = Path(__file__).resolve().parents[2]
ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"

# (url, the password the user meant)
MISREAD = [
    ("user:S3C/R@ET@host/db", "S3C/R@ET"),  # no scheme
    ("postgresql://user@localhost:1/db?password=S3CR@ETLONGTAIL", "S3CR@ETLONGTAIL"),  # a raw "@" in the query
    ("postgresql://user@localhost:1/db?sslmode=disable&password=S3CR@ETLONGTAIL", "S3CR@ETLONGTAIL"),
    ("postgresql://user:S3C/R@ET@localhost:1/db", "S3C/R@ET"),  # the driver's host is 'ET@localhost'
]

COMMANDS = {
    "optimize": ["optimize", str(ISOLATOR), "--method", "blackbox", "--trials", "2", "--quiet", "--storage"],
    "runs": ["runs", "--storage"],
    "worker": ["worker", "--study", "s", "--quiet", "--storage"],
}


def fragments(secret: str, url: str = "", shortest: int = 3) -> set[str]:
    """Every substring of ``secret`` of at least ``shortest`` characters, and of the secret
    with the delimiters next to it in ``url`` (``ET@``: the tail of ``S3C/R@ET`` that the
    driver took for the start of the host ``ET@localhost``)."""
    i = url.find(secret)
    text = url[max(i - 1, 0) : i + len(secret) + 1] if i >= 0 else secret
    return {text[a:b] for a in range(len(text)) for b in range(a + shortest, len(text) + 1)}


@pytest.fixture
def no_waiting(monkeypatch):
    """The storage's retries on a clock that each sleep advances: 120 s of backoff at once."""
    now = [0.0]

    def sleep(seconds: float) -> None:
        now[0] += seconds

    monkeypatch.setattr(_storage, "time", types.SimpleNamespace(monotonic=lambda: now[0], sleep=sleep))


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize(("url", "secret"), MISREAD)
def test_no_fragment_of_a_misread_password_reaches_the_output(url, secret, command, no_waiting, tmp_path, capfd):
    status = main([*COMMANDS[command], url, "--results", str(tmp_path)])
    out, err = capfd.readouterr()
    assert status in (2, 4) and err.count("\n") == 1 and "Traceback" not in err, err
    leaked = sorted(f for f in fragments(secret, url) if f in out or f in err)
    assert not leaked, (leaked, err)
    assert not list(tmp_path.rglob("summary.json"))


@pytest.mark.parametrize(("url", "secret"), MISREAD)
def test_the_mask_covers_what_the_driver_reads(url, secret):
    """Each part SQLAlchemy reads that overlaps the password is masked in a driver's message."""
    from stewart_opt.optimization._storage import _driver_parts

    for _, _, part in _driver_parts(url):
        message = redact(f"failed to resolve host '{part}': connection to {url} refused", url)
        assert not [f for f in fragments(secret, url) if f in message], message
    assert not [f for f in fragments(secret, url) if f in redact_url(url)], redact_url(url)
    assert "localhost:1/db" in redact_url(url) or "@host/db" in redact_url(url)  # where it points stays readable


@pytest.mark.parametrize(
    "url",
    [
        *(u for u, _ in MISREAD if "://" in u),
        "postgresql://admin:hunter2@db.example:5432/studies?sslmode=require",
        "postgresql://admin:p%40ss@[::1]:5432/studies",
        "postgresql://u:a@b.c/d@host/db",
        "postgresql://admin@db.example/studies?password=hunter2&sslmode=require",
    ],
)
def test_the_parts_are_read_as_sqlalchemy_reads_them(url):
    """The mask's reading of the driver's parts is SQLAlchemy's own (its pattern, copied)."""
    from urllib.parse import unquote

    from sqlalchemy.engine import make_url

    from stewart_opt.optimization._storage import _driver_parts

    parsed = make_url(url)
    parts = {name: text for name, _, text in _driver_parts(url) if name not in ("key", "value")}
    assert unquote(parts.get("username", "")) == (parsed.username or "")
    assert unquote(parts.get("password", "")) == (parsed.password or "")
    assert (parts.get("ipv4host") or parts.get("ipv6host")) == parsed.host
    assert unquote(parts.get("database", "")) == (parsed.database or "")
