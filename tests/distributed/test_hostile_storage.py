"""Hostile storages and the messages about them: passwords the driver misreads, journals of
other tools, two-objective runs read back, a results path that is a file, full disks, SIGTERM.

A password is masked wherever a driver's message could show a piece of it: no fragment of
three characters or more may reach standard output or standard error. An unreachable port
(``localhost:1``) is enough: the driver refuses, or fails to resolve the host it misread,
and the retries run on a fake clock.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import optuna
import pytest
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend

import stewart_opt as so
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


# -- journals that other tools wrote ------------------------------------------------------


def _foreign_journal(path: Path) -> Path:
    """A valid Optuna journal written by Optuna alone: a plain study, one with attributes of
    other types than stewart-opt's, and a two-objective one."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(path)))
    plain = optuna.create_study(storage=storage, study_name="plain")
    plain.optimize(lambda t: t.suggest_float("x", 0, 1) ** 2, n_trials=3)
    odd = optuna.create_study(storage=storage, study_name="odd", direction="maximize")
    for key, value in (("problem_name", {"a": 1}), ("trials", [3]), ("sampler", 5), ("problem_text", 7)):
        odd.set_user_attr(key, value)
    odd.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=2)
    two = optuna.create_study(storage=storage, study_name="two", directions=["minimize", "maximize"])
    two.optimize(lambda t: (t.suggest_float("x", 0, 1), t.suggest_float("y", 0, 1)), n_trials=3)
    return path


def test_a_journal_of_another_tool_is_listed(tmp_path, capsys):
    journal = _foreign_journal(tmp_path / "other.journal")
    assert main(["runs", "--storage", str(journal)]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert len(lines) == 4 and [line.split()[0] for line in lines[1:]] == ["odd", "plain", "two"], out
    assert not err, err
    assert main(["runs", "--storage", str(journal), "--json"]) == 0
    rows = {r["study"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["odd"]["problem"] is None and rows["odd"]["trials_requested"] is None and rows["odd"]["sampler"] is None
    assert rows["two"]["complete"] == 3 and rows["two"]["best"] is None


@pytest.mark.parametrize(
    ("record", "needle"),
    [
        ('{"op_code": 11, "worker_id": "x", "study_id": 0}', "op_code 11"),  # a kind this Optuna does not know
        ('{"op_code": 6, "worker_id": "x"}', "cannot replay"),  # a known kind without its fields
    ],
)
@pytest.mark.parametrize("command", [["runs", "--storage"], ["report", "--study", "plain", "--storage"]])
def test_a_journal_this_optuna_cannot_replay_is_one_line(record, needle, command, tmp_path, capsys):
    journal = _foreign_journal(tmp_path / "other.journal")
    with journal.open("a") as f:
        f.write(record + "\n")
    content = journal.read_bytes()
    assert main([*command, str(journal), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(journal) in err and needle in err, err
    assert journal.read_bytes() == content


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("small")
    argv = ["optimize", str(ISOLATOR), "--method", "blackbox", "--trials", "2", "--quiet", "--results", str(folder)]
    assert main(argv) == 0
    return next(folder.rglob("study.journal"))


@pytest.mark.parametrize(
    ("key", "value"),
    [("op_code", [1]), ("directions", -1), ("distributions", [1]), ("params", {"a": 1}), ("distribution", "zz")],
)
def test_a_journal_record_edited_by_hand_is_one_line(key, value, small_run, tmp_path, capsys):
    """A record whose value another tool (or a hand) changed: Optuna's replay or its reading
    back failed with AssertionError, TypeError, AttributeError, KeyError or JSONDecodeError."""
    lines = small_run.read_text().splitlines()
    i = next(n for n, line in enumerate(lines) if key in json.loads(line))
    record = json.loads(lines[i])
    record[key] = value
    lines[i] = json.dumps(record)
    journal = tmp_path / "edited.journal"
    journal.write_text("\n".join(lines) + "\n")
    for command in (["runs", "--storage", str(journal)], ["report", "--storage", str(journal), "--study", "x"]):
        status = main([*command, "--results", str(tmp_path / "r")])
        err = capsys.readouterr().err
        assert status in (0, 2) and err.count("\n") == (status == 2) and "Traceback" not in err, err
    try:
        so.load_run(storage=str(journal))
    except so.errors.StewartOptError:
        pass


# -- two-objective runs read back ------------------------------------------------------------


@pytest.fixture(scope="module")
def two_objective_run(tmp_path_factory):
    from conftest import multi_objective_text

    folder = tmp_path_factory.mktemp("two")
    problem = folder / "tradeoff.toml"
    problem.write_text(multi_objective_text())
    argv = ["optimize", str(problem), "--trials", "12", "--method", "blackbox", "--quiet", "--results", str(folder)]
    assert main(argv) == 0
    return next(folder.rglob("summary.json")).parent


def test_a_two_objective_run_loads(two_objective_run, tmp_path):
    summary = json.loads((two_objective_run / "summary.json").read_text())
    run = so.load_run(two_objective_run)
    assert run.objectives == tuple(summary["objectives"]) and len(run.objectives) == 2
    assert [t.number for t in run.front] == [d["trial"] for d in summary["front"]]
    assert run.best is not None and run.best.number == summary["knee_trial"]
    assert run.best_design() is not None
    again = run.export(tmp_path / "again")  # a run folder of it, as optimize writes one
    assert [d["trial"] for d in again.summary["front"]] == [d["trial"] for d in summary["front"]]


def test_runs_lists_a_two_objective_run_with_its_front(two_objective_run, capsys):
    summary = json.loads((two_objective_run / "summary.json").read_text())
    journal = str(two_objective_run / "study.journal")
    assert main(["runs", "--storage", journal]) == 0
    out, err = capsys.readouterr()
    assert f"front of {len(summary['front'])}" in out and "min_xi,footprint" in out and not err, (out, err)
    assert "best on the front: min_xi = " in out
    assert main(["runs", "--storage", journal, "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["objectives"] == ["min_xi", "footprint"] and row["front_size"] == len(summary["front"])
    assert row["best"] is None
    ends = {e["objective"]: e for e in row["best_per_objective"]}
    values = {d["trial"]: d["values"] for d in summary["front"]}
    assert ends["min_xi"]["best"] == min(v[0] for v in values.values())
    assert ends["footprint"]["best"] == min(v[1] for v in values.values())


# -- a results path that is a file ------------------------------------------------------


def test_runs_refuses_a_results_path_that_is_a_file(tmp_path, capsys):
    path = tmp_path / "summary.json"
    path.write_text("{}")
    assert main(["runs", "--results", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "is a file" in err, err
    assert main(["runs", "--results", str(tmp_path / "none-yet")]) == 0  # a folder not made yet: no runs yet


# -- full disks, signals and resumes: processes of their own --------------------------------

FILL = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the limit fails with EFBIG instead
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
from stewart_opt.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _limited(limit: int, *argv: str) -> subprocess.CompletedProcess[str]:
    """The CLI under a file-size limit (a full disk, as tests/optimization/test_faults.py has it)."""
    return subprocess.run(
        [sys.executable, "-c", FILL, str(limit), *argv], capture_output=True, text=True, cwd=ROOT, timeout=600
    )


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "stewart_opt", *argv], capture_output=True, text=True, cwd=ROOT, timeout=600
    )


def _optimize(results: Path, trials: int) -> list[str]:
    return [
        "optimize",
        str(ISOLATOR),
        "--method",
        "blackbox",
        "--trials",
        str(trials),
        "--quiet",
        "--results",
        str(results),
    ]


def test_a_failed_export_promises_no_resume(tmp_path):
    done = _limited(200, "export", str(ISOLATOR), "--output", str(tmp_path / "model.xml"))
    assert done.returncode == 5 and done.stderr.count("\n") == 1, done.stderr
    assert "model.xml" in done.stderr and "--output" in done.stderr and "resume" not in done.stderr, done.stderr
    assert not list(tmp_path.iterdir())  # nothing half-written


@pytest.mark.slow
def test_a_failed_report_promises_no_resume(two_objective_run):
    done = _limited(20_000, "report", str(two_objective_run), "--poses", "16")
    assert done.returncode == 5 and done.stderr.count("\n") == 1, done.stderr
    assert "cannot write" in done.stderr and "resume" not in done.stderr and "trials are kept" not in done.stderr


@pytest.mark.slow
def test_sigterm_says_nothing_of_ctrl_c(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "stewart_opt", *_optimize(tmp_path, 300)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    journal = tmp_path / "vibration-isolator" / "auto-seed0" / "study.journal"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not journal.exists() or journal.stat().st_size < 20_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Ctrl-C" not in err and not err.startswith("\n"), err


@pytest.mark.slow
def test_a_full_disk_piles_up_no_torn_files(tmp_path):
    assert _cli(*_optimize(tmp_path, 4)).returncode == 0
    journal = next(tmp_path.rglob("study.journal"))
    tail = b'{"op_code": 8, "worker_id": "x", "trial_id": 3, "user_attr": {"measures": "' + b"x" * 400
    journal.write_bytes(journal.read_bytes() + tail)  # a record torn by a full disk
    content = journal.read_bytes()
    for _ in range(3):  # retried on a disk so full that even the torn record cannot be kept
        done = _limited(100, *_optimize(tmp_path, 8))
        assert done.returncode == 5 and done.stderr.count("\n") == 1, done.stderr
        assert "study.journal.torn-1" in done.stderr and "free some space" in done.stderr, done.stderr
        assert sorted(p.name for p in journal.parent.glob("*.torn*")) == [], done.stderr
        assert journal.read_bytes() == content  # nothing changed
    torn = 0
    for _ in range(3):  # retried on a disk with room for the torn record, not for the run
        torn += not journal.read_bytes().endswith(b"\n")  # a record to set aside (unless the limit fell between two)
        done = _limited(len(content) + 300, *_optimize(tmp_path, 40))
        assert done.returncode == 5, done.stderr
    assert [p.name for p in journal.parent.glob("*.torn*")] == ["study.journal.torn-1"]
    kept = (journal.parent / "study.journal.torn-1").read_bytes().split(b"\n")
    assert kept[0] == tail and len(kept) == torn >= 2 and all(kept), kept  # one file, one torn record a line
    assert _cli(*_optimize(tmp_path, 8)).returncode == 0


@pytest.mark.slow
def test_resuming_after_a_write_limit_prints_no_optuna_warning(tmp_path):
    assert _cli(*_optimize(tmp_path, 3)).returncode == 0
    journal = next(tmp_path.rglob("study.journal"))
    # the write limit struck between a trial's constraints and its tell: the trial is left running
    storage = JournalStorage(JournalFileBackend(str(journal)))
    study = optuna.load_study(study_name=optuna.get_all_study_names(storage)[0], storage=storage)
    study.ask().set_constraint("geometry", 0.0)
    done = _cli(*_optimize(tmp_path, 5))
    assert done.returncode == 0, done.stderr
    ours = [line for line in done.stderr.splitlines() if line.startswith("stewart-opt:")]
    assert ours == done.stderr.splitlines() and "UserWarning" not in done.stderr, done.stderr


@pytest.mark.optuna
def test_a_run_read_back_knows_its_trial_target(tmp_path):
    """A single run's study records its target, so a run read back says how far it got of it (it
    said '3 of 300', the problem file's default)."""
    from stewart_opt.examples import example_path

    r = so.optimize(so.load_problem(example_path()), method="blackbox", trials=3, results_dir=tmp_path)
    assert so.load_run(r.run_dir).trials_requested == 3
    r = so.optimize(so.load_problem(example_path()), method="blackbox", trials=5, results_dir=tmp_path)  # resumed
    assert so.load_run(r.run_dir).trials_requested == 5
