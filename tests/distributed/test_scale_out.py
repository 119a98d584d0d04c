"""Shared studies: several worker processes on PostgreSQL (a temporary server on
loopback) and on a journal file, heartbeats and retries after SIGKILL, the global trial
target, problem identity, database loss."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import optuna
import pytest
from pgserver import TemporaryPostgres, free_port, wait_for

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.examples import example_path

pytestmark = [pytest.mark.optuna, pytest.mark.slow]

FAST = ["--heartbeat-interval", "1", "--grace-period", "3", "--quiet"]
# Where no test needs a quick stale verdict: a loaded machine may stall a worker for seconds.
STEADY = ["--heartbeat-interval", "1", "--grace-period", "10", "--quiet"]


def problem_file(tmp_path: Path, samples: int = 256, trials: int = 30) -> Path:
    path = tmp_path / "example.toml"
    text = example_path().read_text()
    text = text.replace("workspace_samples = 256", f"workspace_samples = {samples}")
    text = text.replace("trials = 300", f"trials = {trials}")
    path.write_text(text)
    return path


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "stewart_opt", *args]


def spawn(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(cli(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen[str], timeout: float = 120) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def kill_while(proc: subprocess.Popen[str], evaluating: Callable[[], bool], timeout: float = 90) -> None:
    """SIGKILL ``proc`` while ``evaluating()`` holds, checked again with the process stopped
    (SIGSTOP): a kill sent after a plain check may land once the trial has moved on."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if evaluating():
            os.kill(proc.pid, signal.SIGSTOP)
            try:
                now = evaluating()
            except BaseException:
                proc.kill()  # never leave it stopped
                raise
            if now:
                proc.kill()
                proc.wait(timeout=30)
                return
            os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.02)
    raise AssertionError(("the process never evaluated a trial", finish(proc)))


def trials_of(url: str, study: str) -> tuple[optuna.trial.FrozenTrial, ...]:
    return so.load_run(storage=url, study=study).trials


def study_exists(url: str, study: str) -> bool:
    try:
        return any(r["study"] == study and r["problem"] for r in so.distributed.list_studies(url))
    except (so.errors.StewartOptError, OSError):
        return False


def states(trials) -> dict[str, int]:
    out: dict[str, int] = {}
    for t in trials:
        out[t.state.name] = out.get(t.state.name, 0) + 1
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def read_table(path: Path) -> tuple[list[str], list[list[str]]]:
    """trials.csv as written, cells compared as text (the CSV writer's formatting)."""
    with open(path, newline="") as fh:
        header, *rows = list(csv.reader(fh))
    return header, rows


def check_best_is_best_of_trials(run_dir: Path, url: str, study: str) -> None:
    """The reported best equals the best feasible complete trial, in every view of the study."""
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = [r for r in read_csv(run_dir / "trials.csv") if r["state"] == "COMPLETE" and r["feasible"] == "True"]
    best_row = max(rows, key=lambda r: float(r["objective"]))
    assert summary["best"] == float(best_row["objective"]) and summary["best_trial"] == int(best_row["number"])
    run = so.load_run(storage=url, study=study)
    assert run.best.number == summary["best_trial"] and run.best.value == summary["best"]
    feasible = [t for t in run.trials if t.state.name == "COMPLETE" and t.user_attrs["feasible"]]
    assert run.best.value == max(t.value for t in feasible)
    listed = {r["study"]: r for r in so.distributed.list_studies(url)}[study]
    assert listed["best"] == summary["best"] and listed["best_trial"] == summary["best_trial"]


@pytest.mark.postgres
@pytest.mark.slow
def test_three_workers_reach_exactly_the_target(tmp_path, pg_url):
    path = problem_file(tmp_path, samples=30_000)
    results = tmp_path / "results"
    first = spawn("optimize", str(path), "--storage", pg_url, "--study", "three", "--trials", "36",
                  "--results", str(results), *STEADY)  # fmt: skip
    assert wait_for(lambda: study_exists(pg_url, "three"), 60)
    others = [
        spawn("worker", "--storage", pg_url, "--study", "three", "--results", str(results / f"w{i}"), *STEADY)
        for i in range(2)
    ]
    outcomes = [finish(p) for p in (first, *others)]
    for code, out, err in outcomes:
        assert code == 0 and "Traceback" not in err, (out, err)
    trials = trials_of(pg_url, "three")
    counts = states(trials)
    assert counts.get("COMPLETE") == 36 and "RUNNING" not in counts and "WAITING" not in counts, counts
    # surplus trials (two workers asking at once) are released before evaluation, never complete
    assert all(t.user_attrs.get("stage") == "surplus" for t in trials if t.state.name == "FAIL")
    pids = {t.user_attrs["worker"]["pid"] for t in trials if t.state.name == "COMPLETE"}
    assert len(pids) >= 2  # the workers really shared the study
    run_dir = results / "example-hexapod" / "three"
    assert json.loads((run_dir / "summary.json").read_text())["evaluations"] == 36
    check_best_is_best_of_trials(run_dir, pg_url, "three")
    listing = subprocess.run(cli("runs", "--storage", pg_url), capture_output=True, text=True, timeout=60)
    assert listing.returncode == 0 and "three" in listing.stdout and "36/36" in listing.stdout, listing.stdout


@pytest.mark.postgres
@pytest.mark.slow
def test_sigkilled_worker_trial_is_failed_and_retried(tmp_path, pg_url):
    path = problem_file(tmp_path, samples=300_000, trials=10)  # slow trials: the victim joins in time
    results = tmp_path / "results"
    keeper = spawn("optimize", str(path), "--storage", pg_url, "--study", "kill", "--results", str(results), *FAST)
    assert wait_for(lambda: study_exists(pg_url, "kill"), 60)
    victim = spawn("worker", "--storage", pg_url, "--study", "kill", "--results", str(tmp_path / "v"), *FAST)
    # kill it while it evaluates: once every parameter is suggested (a kill between two
    # suggestions leaves a partial point, which the retry completes with fresh values)
    n_params = len(so.load_problem(path).design.parameters)

    def victim_running() -> bool:
        return any(
            t.state.name == "RUNNING"
            and t.user_attrs.get("worker", {}).get("pid") == victim.pid
            and len(t.params) == n_params
            for t in trials_of(pg_url, "kill")
        )

    kill_while(victim, victim_running)
    code, out, err = finish(keeper, timeout=180)
    assert code == 0, (out, err)
    trials = trials_of(pg_url, "kill")
    counts = states(trials)
    assert counts.get("COMPLETE") == 10 and "RUNNING" not in counts, counts
    killed = [t for t in trials if t.state.name == "FAIL" and t.user_attrs.get("worker", {}).get("pid") == victim.pid]
    killed = [t for t in killed if t.user_attrs.get("stage") != "surplus"]
    assert len(killed) == 1
    retried = [t for t in trials if t.system_attrs.get("failed_trial") == killed[0].number]
    assert len(retried) == 1 and retried[0].state.name == "COMPLETE"
    assert retried[0].params == killed[0].params
    check_best_is_best_of_trials(results / "example-hexapod" / "kill", pg_url, "kill")


def test_local_workers_share_a_journal_and_survive_a_kill(tmp_path):
    """Several workers on this machine on the default journal file: exactly the target,
    and a killed worker's trial is failed and retried (its process is gone)."""
    path = problem_file(tmp_path, samples=100_000, trials=12)
    results = tmp_path / "results"
    journal = results / "example-hexapod" / "local" / "study.journal"
    args = ["optimize", str(path), "--study", "local", "--results", str(results), "--quiet"]
    workers = [spawn(*args) for _ in range(3)]
    url = str(journal)
    n_params = len(so.load_problem(path).design.parameters)  # killed while it evaluates, as above

    def running_by(pid: int) -> bool:
        if not journal.exists() or os.path.lexists(f"{journal}.lock") or not study_exists(url, "local"):
            return False  # (not while a worker holds the journal's lock: a kill would leave it held)
        return any(
            t.state.name == "RUNNING" and t.user_attrs.get("worker", {}).get("pid") == pid and len(t.params) == n_params
            for t in trials_of(url, "local")
        )

    victim = workers[2]
    kill_while(victim, lambda: running_by(victim.pid))
    for p in workers[:2]:
        code, out, err = finish(p, timeout=180)
        assert code == 0 and "Traceback" not in err, (out, err)
    trials = trials_of(url, "local")
    counts = states(trials)
    assert counts.get("COMPLETE") == 12 and "RUNNING" not in counts, counts
    killed = [t for t in trials if t.state.name == "FAIL" and t.user_attrs.get("stage") != "surplus"]
    assert [t.user_attrs["worker"]["pid"] for t in killed] == [victim.pid]
    retried = [t for t in trials if t.system_attrs.get("failed_trial") == killed[0].number]
    assert len(retried) == 1 and retried[0].state.name == "COMPLETE"
    check_best_is_best_of_trials(journal.parent, url, "local")


def test_worker_refuses_a_different_problem_and_takes_the_study_one(tmp_path):
    path = problem_file(tmp_path, trials=6)
    results = tmp_path / "results"
    r = so.run_worker(None, "same", problem=so.load_problem(path), create=True, results_dir=results)
    assert r.nfev == 6 and r.summary["shared"]
    url = str(results / "example-hexapod" / "same" / "study.journal")
    changed = tmp_path / "changed.toml"
    changed.write_text(path.read_text().replace("mass = 60.0", "mass = 61.0"))
    bad = subprocess.run(
        cli("worker", str(changed), "--storage", url, "--study", "same", "--quiet"),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert bad.returncode == 2 and "differs from the problem of study 'same'" in bad.stderr, bad.stderr
    assert bad.stderr.count("\n") == 1
    # only [optimize] trials may differ; without a file the study's own problem is used
    more = so.run_worker(url, "same", problem=so.load_problem(path), trials=8, results_dir=results)
    assert more.nfev == 8 and more.nit == 2
    again = so.run_worker(url, "same", trials=9, results_dir=results)
    assert again.nfev == 9 and again.summary["problem"] == "example-hexapod"
    with pytest.raises(so.errors.StudyError, match="uses sampler 'auto'"):
        so.run_worker(url, "same", problem=so.load_problem(path), sampler="tpe", results_dir=results, create=True)
    with pytest.raises(so.errors.StudyError, match="there is no study 'other'"):
        so.run_worker(url, "other", results_dir=results)
    run = so.load_run(results / "example-hexapod" / "same")
    assert run.name == "same" and run.counts["COMPLETE"] == 9 and run.problem.name == "example-hexapod"
    header, rows = run.table()
    assert header[:3] == ["number", "state", "stage"] and len(rows) == len(run.trials)
    assert run.best_design() is not None
    # any study exports to a run folder like optimize's, for tools that read run folders
    exported = run.export(tmp_path / "exported")
    assert exported.fun == run.best.value and exported.nfev == 9
    assert {p.name for p in (tmp_path / "exported").iterdir()} == {
        "problem.toml",
        "trials.csv",
        "summary.json",
        "best.toml",
    }
    assert len(read_csv(tmp_path / "exported" / "trials.csv")) == len(run.trials)
    assert so.load_problem(tmp_path / "exported" / "best.toml").design is None
    # a single-process run folder reads back the same way
    single = so.optimize(so.load_problem(path), method="blackbox", trials=5, results_dir=tmp_path / "single")
    back = so.load_run(single.run_dir)
    assert back.name == "example-hexapod/auto-seed0" and back.best.value == single.fun
    header, rows = back.table()
    as_text = [["" if v is None else str(v) for v in row] for row in rows]
    assert (header, as_text) == read_table(single.run_dir / "trials.csv")


def test_exact_target_when_workers_ask_at_once(tmp_path):
    """Workers started together on a tiny target: exactly that many complete trials."""
    path = problem_file(tmp_path, trials=4)
    results = tmp_path / "results"
    so.run_worker(None, "race", problem=so.load_problem(path), create=True, trials=1, results_dir=results)
    url = str(results / "example-hexapod" / "race" / "study.journal")
    procs = [
        spawn("worker", "--storage", url, "--study", "race", "--trials", "5", "--results", str(results), "--quiet")
        for _ in range(3)
    ]
    for p in procs:
        code, out, err = finish(p)
        assert code == 0, err
    assert states(trials_of(url, "race")).get("COMPLETE") == 5


@pytest.mark.postgres
def test_dead_database_port_is_a_one_line_error(tmp_path, postgres):
    url = f"postgresql://postgres@127.0.0.1:{free_port()}/none"
    start = time.monotonic()
    r = subprocess.run(
        cli("worker", "--storage", url, "--study", "s", "--db-retry-timeout", "1.5", "--quiet"),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 4 and "Traceback" not in r.stderr, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "did not answer" in last and "run the same command again" in last, r.stderr
    assert time.monotonic() - start < 60


@pytest.mark.postgres
@pytest.mark.slow
def test_worker_rides_out_a_restart_then_gives_up_when_the_server_is_gone(tmp_path):
    """A server of its own (this test stops it): a short outage is retried through, a
    long one ends the worker with one clear line and exit status 4."""
    server = TemporaryPostgres.start()
    try:
        url = server.create_database("loss")
        path = problem_file(tmp_path, samples=30_000, trials=400)
        proc = spawn("optimize", str(path), "--storage", url, "--study", "loss", "--results", str(tmp_path),
                     "--db-retry-timeout", "15", *FAST)  # fmt: skip

        def complete() -> int:
            return states(trials_of(url, "loss")).get("COMPLETE", 0) if study_exists(url, "loss") else 0

        assert wait_for(lambda: complete() >= 3, 90)
        server.halt()
        time.sleep(1.0)
        server.restart()
        before = complete()
        assert wait_for(lambda: complete() >= before + 3, 60), finish(proc)
        assert proc.poll() is None
        server.halt()
        code, out, err = finish(proc, timeout=120)
        assert code == 4 and "Traceback" not in err, (out, err)
        assert "lost the database" in err
        assert "did not answer" in err.strip().splitlines()[-1]
        server.restart()
        counts = states(trials_of(url, "loss"))
        assert counts.get("COMPLETE", 0) >= before + 3
    finally:
        server.stop()


def test_runs_storage_lists_studies_and_cli_options(tmp_path, capsys):
    """In process (the CLI's main), apart from one real command."""
    path = problem_file(tmp_path, trials=5)
    code = subprocess.run(
        cli("optimize", str(path), "--study", "a b", "--results", str(tmp_path), "--quiet"),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert code.returncode == 0, code.stderr
    (folder,) = (tmp_path / "example-hexapod").glob("a-b-*")  # 'a b' is not a folder name: a checksum is added
    url = str(folder / "study.journal")
    assert main(["runs", "--storage", url, "--json"]) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row["study"] == "a b" and row["complete"] == 5 and row["problem"] == "example-hexapod"
    assert main(["runs", "--storage", url]) == 0
    assert "5/5" in capsys.readouterr().out
    sqlite = "sqlite:///" + str(tmp_path / "s.db")
    opt = ["optimize", str(path), "--results", str(tmp_path), "--quiet"]
    for args, needle in [
        ([*opt, "--study", "x", "--run-id", "y"], "exclude each other"),
        (["worker", "--storage", str(tmp_path / "nothing.journal"), "--study", "x"], "no journal file"),
        ([*opt, "--heartbeat-interval", "2"], "applies to shared studies"),
        (
            [*opt, "--study", "g", "--heartbeat-interval", "2", "--grace-period", "2", "--storage", sqlite],
            "must exceed the heartbeat interval",
        ),
        ([*opt, "--study", "g", "--trials", "0"], "from 1 to"),
        (
            [*opt, "--study", "g", "--storage", "postgres://u:secret@127.0.0.1:1/x", "--db-retry-timeout", "-1"],
            "retry timeout",
        ),
    ]:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "secret" not in err, (args, err)
    assert not (tmp_path / "nothing.journal").exists()


def test_missing_postgres_skips_unless_ci(monkeypatch):
    from conftest import _missing_postgres

    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true but no server"):
        _missing_postgres("no server")
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="no server"):
        _missing_postgres("no server")


@pytest.mark.postgres
def test_unclaimed_running_trial_is_failed_after_the_grace_period(tmp_path, pg_url):
    """A RUNNING trial that no worker claimed (an ask whose reply was lost, a worker killed
    before its first heartbeat) has no heartbeat for Optuna to go stale: it is failed
    after the grace period, and the target is still met exactly."""
    path = problem_file(tmp_path, trials=3)
    so.run_worker(pg_url, "orphan", problem=so.load_problem(path), create=True, results_dir=tmp_path)
    storage = optuna.storages.RDBStorage(pg_url.replace("postgresql://", "postgresql+psycopg://"))
    optuna.load_study(study_name="orphan", storage=storage).ask()  # never told
    r = so.run_worker(pg_url, "orphan", trials=6, heartbeat_interval=1, grace_period=2, results_dir=tmp_path)
    counts = so.load_run(storage=pg_url, study="orphan").counts
    assert r.nfev == 6 and counts["COMPLETE"] == 6 and counts["RUNNING"] == 0 and counts["FAIL"] == 1, counts


def test_a_shared_study_refuses_several_objectives(tmp_path, multi_problem_file, capsys):
    assert main(["optimize", str(multi_problem_file), "--study", "front", "--results", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "shared studies run one objective" in err and err.count("\n") == 1


@pytest.mark.postgres
def test_report_of_a_postgresql_study(tmp_path, pg_url, capsys):
    path = problem_file(tmp_path, samples=16, trials=6)
    args = ["optimize", str(path), "--storage", pg_url, "--study", "rep", "--results", str(tmp_path / "w"), *FAST]
    assert main(args) == 0
    capsys.readouterr()
    assert (
        main(["report", "--storage", pg_url, "--study", "rep", "--results", str(tmp_path / "r"), "--poses", "32"]) == 0
    )
    out = capsys.readouterr().out
    page = tmp_path / "r" / "example-hexapod" / "rep" / "report.html"
    assert page.exists() and str(page) in out
    assert main(["report", "--storage", pg_url]) == 2  # --study missing: one line, exit 2
    assert capsys.readouterr().err.count("\n") == 1


def _write_many(path: str, tag: int) -> None:
    from stewart_opt.optimization import write_file

    for k in range(200):
        write_file(Path(path), f"{tag} {k}\n" * 2000)


def test_workers_sharing_a_run_folder_write_whole_files(tmp_path):
    """Three processes rewriting one file at once: no error, no torn file, no temporary left."""
    import multiprocessing

    target = tmp_path / "summary.json"
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_write_many, args=(str(target), i)) for i in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    assert [p.exitcode for p in procs] == [0, 0, 0]
    lines = target.read_text().splitlines()
    assert len(lines) == 2000 and len(set(lines)) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_failed_trial_whose_retry_is_not_queued_yet_keeps_its_place():
    """Failing a trial and queueing its retry are two writes: in between, the trial is
    owed a retry (it counts towards the target, so no fresh trial takes its place)."""
    from stewart_opt.distributed._liveness import _retry_pending, _Watch
    from stewart_opt.optimization import stale_trial_callback

    fail = optuna.trial.TrialState.FAIL
    dist = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}
    study = optuna.create_study()
    study.add_trial(optuna.trial.create_trial(state=fail, params={"x": 0.5}, distributions=dist))
    failed = study.get_trials()[0]
    assert _retry_pending(failed, study.get_trials(), max_retry=3)
    assert _retry_pending(failed, study.get_trials(), max_retry=None)
    assert not _retry_pending(failed, study.get_trials(), max_retry=0)  # no retry will come
    surplus = optuna.trial.create_trial(state=fail, user_attrs={"stage": "surplus"})
    assert not _retry_pending(surplus, [surplus], max_retry=3)
    stale_trial_callback(3)(study, failed)
    trials = study.get_trials()
    assert trials[1].state.name == "WAITING" and trials[1].params == failed.params
    assert not _retry_pending(trials[0], trials, max_retry=3)  # its retry is queued
    # the retry fails too: its own retry is owed in turn, up to max_retry
    again = optuna.trial.create_trial(
        state=fail, params={"x": 0.5}, distributions=dist, system_attrs=dict(trials[1].system_attrs)
    )
    study.add_trial(again)
    again = study.get_trials()[2]
    assert _retry_pending(again, study.get_trials(), max_retry=2)
    assert not _retry_pending(again, study.get_trials(), max_retry=1)
    # waiting is timed on the worker's own clock, per trial and state
    now = [100.0]
    watch = _Watch(lambda: now[0])
    assert watch(failed) == 0.0
    now[0] = 104.5
    assert watch(failed) == 4.5 and watch(again) == 0.0


def test_a_retry_lost_between_fail_and_queue_is_queued_by_a_worker(tmp_path, monkeypatch):
    """A trial failed by a worker that died before queueing its retry: the next worker
    waits a little, queues the retry itself and runs it; the target stays exact."""
    import stewart_opt.distributed._worker as dist

    monkeypatch.setattr(dist, "RETRY_WINDOW", 0.3)
    path = problem_file(tmp_path, trials=2)
    results = tmp_path / "results"
    so.run_worker(None, "lost", problem=so.load_problem(path), create=True, trials=2, results_dir=results)
    url = str(results / "example-hexapod" / "lost" / "study.journal")
    study = optuna.load_study(study_name="lost", storage=so.optimization.open_storage(url, heartbeat_interval=None))
    done = study.get_trials()[1]
    point = {k: v * 1.01 for k, v in done.params.items()}  # a point of its own, failed with no retry
    study.add_trial(
        optuna.trial.create_trial(
            state=optuna.trial.TrialState.FAIL, params=point, distributions=done.distributions,
            user_attrs={"stage": "search"},
        )
    )  # fmt: skip
    r = so.run_worker(url, "lost", trials=3, results_dir=results)
    trials = trials_of(url, "lost")
    assert states(trials) == {"COMPLETE": 3, "FAIL": 1}, states(trials)
    retried = [t for t in trials if t.system_attrs.get("failed_trial") == 2]
    assert len(retried) == 1 and retried[0].state.name == "COMPLETE" and retried[0].params == point
    assert r.nfev == 3 and r.nit == 1  # the study's complete trials; this worker ran the retry only
