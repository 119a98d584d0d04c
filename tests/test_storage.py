"""One storage opener with one set of rules, for single runs and shared studies alike."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart_opt.cli import main
from stewart_opt.errors import OptionError
from stewart_opt.optimization import open_storage, redact_url

ROOT = Path(__file__).resolve().parents[1]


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
