"""One storage opener with one set of rules, for single runs and shared studies alike."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart_opt.cli import main
from stewart_opt.errors import OptionError
from stewart_opt.optimization import open_storage, redact_url

ROOT = Path(__file__).resolve().parents[2]


def test_a_path_is_a_journal_only_with_its_suffix(tmp_path):
    assert type(open_storage(str(tmp_path / "a.journal"), heartbeat_interval=None)).__name__ == "JournalStorage"
    with pytest.raises(OptionError, match=r"RDB URL \(sqlite:///path.db"):
        open_storage(str(tmp_path / "a.db"), heartbeat_interval=None)
    rdb = open_storage(f"sqlite:///{tmp_path / 'a.db'}", heartbeat_interval=None)
    assert type(rdb).__name__ == "RDBStorage"


@pytest.mark.parametrize(
    "command", [["runs", "--storage"], ["optimize", "problems/vibration-isolator.toml", "--storage"]]
)
def test_the_same_rule_on_every_command(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main([*command, str(tmp_path / "studies.db"), "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RDB URL" in err


def test_a_single_runs_storage_error_hides_the_password(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    url = "mysql+nodriver://admin:hunter2@db.example/studies"
    status = main(["optimize", "problems/vibration-isolator.toml", "--storage", url, "--results", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 2 and "hunter2" not in err and "admin:***@" in err, err
    assert redact_url(url) == "mysql+nodriver://admin:***@db.example/studies"


HOSTILE = [
    # (url, the secret, what the masked form keeps)
    ("postgresql://admin:hunter2@db.example:5432/studies", "hunter2", "admin:***@db.example:5432/studies"),
    ("postgresql://admin:hun@ter/2@db.example/studies", "hun@ter/2", "admin:***@db.example/studies"),
    ("postgresql://admin:p%40ss%2Fw0rd@db.example/studies", "p%40ss%2Fw0rd", "admin:***@db.example/studies"),
    ("postgresql://admin@db.example/studies?password=hunter2&sslmode=require", "hunter2", "password=***&sslmode"),
    ("postgresql://admin@db.example/studies?sslmode=require&PWD=hunter2", "hunter2", "PWD=***"),
    ("postgres+nodriver://admin:hunter2@db.example/studies", "hunter2", "admin:***@db.example/studies"),
    ("postgresql://admin:a:b:c@[::1]:5432/studies", "a:b:c", "admin:***@[::1]:5432/studies"),
    ("postgresql://admin:se?cret@127.0.0.1:notaport/studies", "se?cret", "admin:***@127.0.0.1"),
    ("postgresql://admin:p@ss?word@db.example/studies", "p@ss?word", "admin:***@db.example/studies"),
    ("postgresql://admin:s3cr  et@db.example/studies", "s3cr  et", "admin:***@db.example/studies"),
    ("postgresql://admin@db.example/studies?sslpassword=hunter2", "hunter2", "sslpassword=***"),
    # a raw "@" the driver then reads as part of the host, and a password inside another parameter
    ("postgresql://u:p@S3cr3t-Pw@127.0.0.1:1/db", "S3cr3t-Pw", "u:***@127.0.0.1:1/db"),
    ("postgresql://u@127.0.0.1:1/db?options=-c%20password%3DS3cr3t-Pw", "S3cr3t-Pw", "options=***"),
]


@pytest.mark.parametrize(("url", "secret", "kept"), HOSTILE)
def test_every_form_of_password_is_masked(url, secret, kept):
    from urllib.parse import unquote

    from stewart_opt.optimization._storage import redact

    masked = redact_url(url)
    assert secret not in masked and unquote(secret) not in masked and kept in masked, masked
    # a driver's message may quote the URL, or the password alone, decoded or not
    message = redact(f"could not connect to {url}: password {unquote(secret)!r} rejected ({secret})", url)
    assert secret not in message and unquote(secret) not in message and kept in message, message
    squeezed = " ".join(message.split())  # masked first, then reformatted: as the messages are made
    assert secret.split()[0] not in squeezed or len(secret.split()[0]) < 4, squeezed
    assert redact_url("results/run/study.journal") == "results/run/study.journal"


def _unreachable(url: str, how: str) -> str:
    """``url`` with a driver that is not there, or a mistyped scheme: refused before any connection."""
    scheme, _, rest = url.partition("://")
    return f"postgresql+nodriver://{rest}" if how == "driver" else f"postgresq://{rest}"


@pytest.mark.parametrize(("url", "secret"), [(u, s) for u, s, _ in HOSTILE])
@pytest.mark.parametrize("how", ["driver", "scheme"])
@pytest.mark.parametrize(
    "command", [["runs", "--storage"], ["optimize", "problems/vibration-isolator.toml", "--storage"]]
)
def test_no_command_prints_a_password(url, secret, how, command, tmp_path, capsys, monkeypatch):
    from urllib.parse import unquote

    monkeypatch.chdir(ROOT)
    status = main([*command, _unreachable(url, how), "--results", str(tmp_path)])
    captured = capsys.readouterr()
    for text in (captured.out, captured.err):
        assert secret not in text and unquote(secret) not in text, text
    assert status == 2 and captured.err.count("\n") == 1, captured.err
    assert not list(tmp_path.rglob("summary.json"))


def test_a_url_without_its_scheme_is_masked_in_the_refusal(capsys):
    from stewart_opt.cli import main

    assert main(["runs", "--storage", "u:S3cr3t-Pw@127.0.0.1:1/db"]) == 2
    err = capsys.readouterr().err
    assert "S3cr3t-Pw" not in err and "u:***@127.0.0.1:1/db" in err
