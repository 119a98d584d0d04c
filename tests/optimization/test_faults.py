"""Files that are not what they claim, torn journals, stale locks and full disks: no traceback,
no lost study."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stewart_opt.cli import main
from stewart_opt.errors import NotAJournalError
from stewart_opt.optimization._storage import check_journal

pytestmark = pytest.mark.optuna

ROOT = Path(__file__).resolve().parents[2]
PROBLEM = ROOT / "problems" / "vibration-isolator.toml"


def _complete(journal: Path) -> set[int]:
    """Trial ids told COMPLETE in a journal (op code 6 sets a trial's state; state 1 is COMPLETE)."""
    done = set()
    for line in journal.read_bytes().split(b"\n"):
        try:
            record = json.loads(line)
        except ValueError:
            continue
        if record.get("op_code") == 6 and record.get("state") == 1:
            done.add(record["trial_id"])
    return done


def _run(tmp_path: Path, trials: int, *extra: str) -> tuple[int, str]:
    argv = ["optimize", str(PROBLEM), "--method", "blackbox", "--trials", str(trials), "--results", str(tmp_path)]
    code = main([*argv, "--quiet", *extra])  # the search alone: these tests are about the run, not its bound
    return code, ""


@pytest.mark.parametrize(
    "content",
    [
        PROBLEM.read_bytes(),  # a TOML file
        b'{"problem": "x"}\n',  # JSON, but not a journal record
        b"hello",  # one torn line that is no record either
        b'{"op_code": 0, "worker_id": "a"}\nnot json\n{"op_code": 1}\n',  # broken inside
    ],
)
@pytest.mark.parametrize(
    "command",
    [
        ["runs", "--storage", "@"],
        ["optimize", str(PROBLEM), "--storage", "@", "--trials", "2", "--quiet"],
        ["optimize", str(PROBLEM), "--storage", "@", "--study", "s", "--trials", "2", "--quiet"],
        ["worker", "--storage", "@", "--study", "s", "--quiet"],
        ["report", "--storage", "@", "--study", "s"],
    ],
)
def test_a_file_that_is_not_a_journal_is_refused(content, command, tmp_path, capsys):
    journal = tmp_path / "fake.journal"
    journal.write_bytes(content)
    argv = [str(journal) if a == "@" else a for a in command] + ["--results", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "journal" in err, err
    assert journal.read_bytes() == content  # left as it was


def test_a_folder_as_journal_is_refused(tmp_path):
    (tmp_path / "x.journal").mkdir()
    with pytest.raises(NotAJournalError, match="is not a file"):
        check_journal(tmp_path / "x.journal")


@pytest.mark.slow
def test_a_torn_last_record_is_set_aside_and_the_run_resumes(tmp_path, capsys):
    assert _run(tmp_path, 6)[0] == 0
    journal = next(tmp_path.rglob("study.journal"))
    before = _complete(journal)
    data = journal.read_bytes()
    journal.write_bytes(data + b'{"op_code": 4, "worker_id": "x", "stu')  # killed mid-append
    capsys.readouterr()
    assert _run(tmp_path, 9)[0] == 0
    err = capsys.readouterr().err
    assert "note:" in err and "study.journal.torn-1" in err and err.count("\n") == 1, err
    assert (journal.parent / "study.journal.torn-1").read_bytes() == b'{"op_code": 4, "worker_id": "x", "stu'
    assert before <= _complete(journal) and len(_complete(journal)) == 9
    summary = json.loads((journal.parent / "summary.json").read_text())
    assert summary["evaluations"] == 9


@pytest.mark.slow
def test_a_stale_lock_does_not_stall_the_next_run(tmp_path):
    assert _run(tmp_path, 3)[0] == 0
    journal = next(tmp_path.rglob("study.journal"))
    lock = journal.with_name("study.journal.lock")
    os.symlink(journal, lock)  # what a process killed while appending leaves
    old = time.time() - 60
    os.utime(lock, (old, old), follow_symlinks=False)
    start = time.monotonic()
    assert _run(tmp_path, 5)[0] == 0
    assert time.monotonic() - start < 20  # Optuna alone waits out a 30 s grace period


@pytest.mark.slow
def test_report_into_a_folder_named_like_its_file_is_one_line(tmp_path, capsys):
    assert _run(tmp_path, 3)[0] == 0
    run = next(tmp_path.rglob("summary.json")).parent
    (run / "report.html").mkdir()
    assert main(["report", str(run)]) == 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a folder" in err, err
    shutil.rmtree(run / "report.html")
    shutil.rmtree(run / "report_figures", ignore_errors=True)
    (run / "report_figures").write_text("not a folder")
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "report_figures" in err, err


@pytest.mark.slow
def test_a_run_with_a_broken_summary_is_one_line_in_report(tmp_path, capsys):
    assert _run(tmp_path, 3)[0] == 0
    run = next(tmp_path.rglob("summary.json")).parent
    summary = json.loads((run / "summary.json").read_text())
    for broken in (json.dumps({k: None for k in summary}), "[" * 100_000 + "]" * 100_000):
        (run / "summary.json").write_text(broken)
        assert main(["report", "--json", str(run)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "summary" in err or "nested too deeply" in err, err


FILL = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the limit fails with EFBIG instead
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
from stewart_opt.cli import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.slow
def test_a_full_disk_ends_the_run_in_one_line_and_loses_no_trial(tmp_path):
    """A file-size limit stands for the full disk: the journal's append fails part-way."""
    # the search alone: the journal's writes are the test, not the hybrid's bound (seconds each session)
    argv = ["optimize", str(PROBLEM), "--method", "blackbox", "--results", str(tmp_path), "--quiet"]
    limit = 30_000  # bytes: the journal passes it after a dozen trials
    full = subprocess.run(
        [sys.executable, "-c", FILL, str(limit), *argv, "--trials", "40"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert full.returncode == 5, full.stderr
    assert full.stderr.count("\n") == 1 and "cannot write" in full.stderr and "resumes" in full.stderr
    assert "Traceback" not in full.stderr
    journal = next(tmp_path.rglob("study.journal"))
    kept = _complete(journal)
    assert 0 < len(kept) < 40
    still_full = subprocess.run(  # resuming on a disk that is still full: the same one line
        [sys.executable, "-c", FILL, str(limit), *argv, "--trials", "40"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    lines = still_full.stderr.splitlines()  # the torn record set aside (a note), then the one error
    assert still_full.returncode == 5 and [line.split(":")[1] for line in lines] == [" note", " error"], lines
    assert kept <= _complete(journal)
    resumed = subprocess.run(
        [sys.executable, "-m", "stewart_opt", *argv, "--trials", "40"], capture_output=True, text=True, cwd=ROOT
    )
    assert resumed.returncode == 0, resumed.stderr
    assert kept <= _complete(journal) and len(_complete(journal)) == 40


@pytest.mark.slow
@pytest.mark.parametrize(
    "bad", [b"[1, 2]", b"{not json", b'{"problem": "x", "evaluations": "many"}', b'{"problem": 3}', b"\xff\xfe"]
)
def test_one_malformed_summary_does_not_hide_the_other_runs(bad, tmp_path, capsys):
    assert _run(tmp_path, 2)[0] == 0
    broken = tmp_path / "other" / "run"
    broken.mkdir(parents=True)
    (broken / "summary.json").write_bytes(bad)
    capsys.readouterr()
    assert main(["runs", "--results", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert "vibration-isolator" in out and "auto-seed0" in out
    assert err.count("\n") == 1 and "note:" in err and "skipped" in err and str(broken) in err, err
    assert main(["runs", "--results", str(tmp_path), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 1


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--run-id", ""], "run id ''"),
        (["--results", ""], "results folder ''"),
        (["--branch-time", "inf"], "number of seconds from 0"),
        (["--branch-time", "1e300"], "to 86400"),
        (["--study", "s", "--heartbeat-interval", "0"], "heartbeat interval = 0"),
        (["--study", "s", "--grace-period", "-5"], "grace period = -5"),
        (["--study", "s", "--max-retry", "-1"], "max retry = -1"),
        (["--study", "s", "--max-retry", "1000000000000"], "give at most 1000"),
        (["--study", "s", "--heartbeat-interval", "100000"], "more than a day"),
        (["--study", "s", "--db-retry-timeout", "1e300"], "from 0 to 86400"),
        (["--storage", "sqlite:////nonexistent/dir/x.db"], "there is no folder /nonexistent/dir"),
        (["--storage", "sqlite:///x.db?password=S3cr3t"], "takes only the arguments"),
    ],
)
def test_silently_accepted_options_are_refused(extra, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["optimize", str(PROBLEM), "--trials", "2", "--quiet", *extra]
    if "--results" not in extra:
        argv += ["--results", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "S3cr3t" not in err, err
    assert not list(tmp_path.rglob("summary.json")) and not list(tmp_path.rglob("*.db"))


@pytest.mark.parametrize("extra", [["--run-id", "../up"], ["--results", ""], ["--storage", "nowhere"]])
def test_a_bad_name_is_refused_before_the_relaxation_runs(extra, tmp_path, capsys):
    machine = ROOT / "problems" / "hydraulic-machine-tool.toml"  # a relaxation of some 20 s
    argv = ["optimize", str(machine), "--method", "hybrid", "--trials", "2", *extra]
    assert main(argv if "--results" in extra else [*argv, "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "relaxation" not in err, err


def test_study_names_that_differ_get_different_folders():
    from stewart_opt.distributed import study_folder_name

    names = ["a/b", "a-b", "a b", "a\\b", "a-b-", "", "..", "x" * 300, "x" * 301]
    folders = [study_folder_name(n) for n in names]
    assert len(set(folders)) == len(names), folders
    assert study_folder_name("plain-name_1.2") == "plain-name_1.2"  # a name that can be a folder is kept
    assert all(len(f) <= 130 and f[0] not in ".-" for f in folders), folders


@pytest.mark.parametrize("storage", ["missing.journal", "sqlite:///missing.db"])
@pytest.mark.parametrize("command", [["runs", "--storage"], ["report", "--study", "s", "--storage"]])
def test_reading_a_storage_never_creates_one(storage, command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*command, storage, "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "there is no storage file missing" in err, err
    assert not (tmp_path / "missing.journal").exists() and not (tmp_path / "missing.db").exists()


@pytest.mark.slow
def test_the_summary_times_the_whole_run_and_each_stage(tmp_path):
    assert _run(tmp_path, 3)[0] == 0
    summary = json.loads(next(tmp_path.rglob("summary.json")).read_text())
    t = summary["timings"]
    assert set(t) == {"relaxation_s", "trials_s", "branch_s", "total_s"}
    assert t["relaxation_s"] == 0 and t["trials_s"] == summary["wall_time_s"]
    assert t["total_s"] >= t["trials_s"] + t["branch_s"] > 0


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "stewart_opt", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )


@pytest.mark.slow
@pytest.mark.sdp
def test_ctrl_c_during_the_relaxation_stops_at_once(tmp_path):
    import signal

    proc = _start(["optimize", "problems/hydraulic-machine-tool.toml", "--results", str(tmp_path), "--quiet"])
    time.sleep(6.0)  # imports done, the relaxation (about 10 s here) under way
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in err and "Traceback" not in err and "no feasible design" not in out + err
    # at most the SDP solve that was running (a few seconds), not the relaxation and the trials
    # after it: generous, as a loaded CI machine runs it at half speed (15.5 s seen under load)
    assert time.monotonic() - sent < 45
    assert not list(tmp_path.rglob("summary.json"))


@pytest.mark.slow
def test_sigterm_writes_the_outputs_as_ctrl_c_does_and_the_run_resumes(tmp_path):
    import signal

    argv = ["optimize", str(PROBLEM), "--method", "blackbox", "--trials", "300", "--results", str(tmp_path), "--quiet"]
    proc = _start(argv)
    journal = tmp_path / "vibration-isolator" / "auto-seed0" / "study.journal"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not journal.exists() or journal.stat().st_size < 40_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, (out, err)
    summary = json.loads((journal.parent / "summary.json").read_text())
    assert summary["status"] == 1 and 0 < summary["evaluations"] < 300
    kept = _complete(journal)
    done = _start(argv)
    done.communicate(timeout=600)
    assert done.returncode == 0
    assert kept <= _complete(journal) and len(_complete(journal)) == 300
