"""Scale-out benchmark: trials/s of one shared study with 1, 2 and 4 local worker
processes on an evaluation-heavy problem, the speed-up, and the per-trial cost of the
storage (PostgreSQL, journal file) against Optuna's in-memory storage.

    python benchmarks/scale_out.py [--trials 160] [--samples 32768] [--workers 1,2,4]
                                   [--storage postgres|journal] [--url postgresql://...]

Without ``--url`` it starts a temporary PostgreSQL server on loopback (the helper of
the tests, tests/pgserver.py; the server binaries must be installed). Throughput is
counted from the first trial's start to the last trial's end in the storage, so process
start-up (imports, loading the compiled kernels) is left out; the wall time with
start-up is shown too. The workers are ``stewart-opt worker`` processes, exactly as a
user would run them.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import uuid
import warnings
from pathlib import Path

import optuna

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import stewart_opt as so  # noqa: E402
from stewart_opt.examples import example_path  # noqa: E402


def heavy_problem(folder: Path, samples: int) -> Path:
    path = folder / "heavy.toml"
    text = example_path().read_text().replace("workspace_samples = 256", f"workspace_samples = {samples}")
    path.write_text(text)
    return path


def run_workers(url: str, study: str, workers: int, trials: int, results: Path) -> tuple[float, float, int]:
    """(trials/s over the trials' span, wall time with start-up, complete trials)."""
    cmd = [sys.executable, "-m", "stewart_opt", "worker", "--storage", url, "--study", study]
    cmd += ["--trials", str(trials), "--quiet", "--results", str(results), "--heartbeat-interval", "5"]
    start = time.perf_counter()
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for _ in range(workers)
    ]
    for p in procs:
        _, err = p.communicate(timeout=3600)
        if p.returncode != 0:
            raise RuntimeError(f"worker failed: {err}")
    wall = time.perf_counter() - start
    run = so.load_run(storage=url, study=study)
    done = [t for t in run.trials if t.state.name == "COMPLETE" and t.user_attrs.get("stage") != "start"]
    first = min(t.datetime_start for t in done)
    last = max(t.datetime_complete for t in done)
    return len(done) / (last - first).total_seconds(), wall, len(done) + 1


def storage_overhead(storages: dict[str, object], trials: int) -> dict[str, float]:
    """Seconds per trivial trial (ask, five parameters, four attributes, tell) per storage."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = {}
    for name, storage in storages.items():
        study = optuna.create_study(
            storage=storage, study_name=f"overhead-{uuid.uuid4().hex[:8]}", sampler=optuna.samplers.RandomSampler(0)
        )
        beat = getattr(storage, "record_heartbeat", None) if getattr(storage, "heartbeat_interval", None) else None
        start = time.perf_counter()
        for _ in range(trials):
            trial = study.ask()
            if beat is not None:
                beat(trial._trial_id)
            for i in range(5):
                trial.suggest_float(f"x{i}", 0.0, 1.0)
            for key in ("feasible", "objective", "reason", "stage"):
                trial.set_user_attr(key, 1.0)
            study.tell(trial, 1.0)
        out[name] = (time.perf_counter() - start) / trials
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=160, help="complete trials per configuration")
    parser.add_argument("--samples", type=int, default=32768, help="workspace poses per design evaluation")
    parser.add_argument("--workers", default="1,2,4", help="worker counts, comma-separated")
    parser.add_argument("--storage", choices=("postgres", "journal"), default="postgres")
    parser.add_argument("--url", help="an existing PostgreSQL database instead of a temporary server")
    parser.add_argument("--overhead-trials", type=int, default=300)
    args = parser.parse_args()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")
    counts = [int(n) for n in args.workers.split(",")]

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = heavy_problem(folder, args.samples)
        problem = so.load_problem(path)
        server = None
        if args.storage == "postgres" and args.url is None:
            from pgserver import TemporaryPostgres

            server = TemporaryPostgres.start()
        try:

            def fresh(label: str) -> str:
                if args.storage == "journal":
                    return str(folder / f"{label}.journal")
                if server is not None:
                    return server.create_database(label)
                return str(args.url)

            space, settings = problem.require_design()
            from stewart_opt.problem import DesignObjective

            objective = DesignObjective(problem, space, settings)
            objective.evaluate(space.initial())
            t0 = time.perf_counter()
            for _ in range(5):
                objective.evaluate(space.initial())
            per_eval = (time.perf_counter() - t0) / 5

            rows = []
            for n in counts:
                url = fresh(f"w{n}")
                study = f"bench-{n}-{uuid.uuid4().hex[:6]}"
                # The study and its start design first, then n identical worker processes.
                so.run_worker(url, study, problem=problem, create=True, trials=1, results_dir=folder / "r")
                rate, wall, done = run_workers(url, study, n, args.trials + 1, folder / "r")
                rows.append((n, rate, wall, done))

            overhead_storages: dict[str, object] = {"in-memory": optuna.storages.InMemoryStorage()}
            from optuna.storages.journal import JournalFileBackend, JournalStorage

            overhead_storages["journal file"] = JournalStorage(JournalFileBackend(str(folder / "overhead.journal")))
            if args.storage == "postgres":
                from stewart_opt.optimization import open_storage

                pg = fresh("overhead")
                overhead_storages["PostgreSQL"] = open_storage(pg, heartbeat_interval=None)
                overhead_storages["PostgreSQL + heartbeat"] = open_storage(pg, heartbeat_interval=10)
            overhead = storage_overhead(overhead_storages, args.overhead_trials)
        finally:
            if server is not None:
                server.stop()

    cores = os.cpu_count() or 1
    where = "temporary PostgreSQL server on loopback" if args.storage == "postgres" else "journal file"
    print(f"problem: example-hexapod, {args.samples} workspace poses a design, {1e3 * per_eval:.0f} ms an evaluation")
    print(f"storage: {where}; {args.trials} trials per run; {cores} CPU cores on this machine")
    print()
    print(f"{'workers':>7}  {'trials/s':>9}  {'speed-up':>8}  {'efficiency':>10}  {'wall incl. start-up (s)':>23}")
    base = rows[0][1]
    for n, rate, wall, _ in rows:
        speed = rate / base
        print(f"{n:>7}  {rate:9.2f}  {speed:8.2f}  {speed / n:10.0%}  {wall:23.1f}")
    if max(counts) > cores:
        print(
            f"note: this machine has {cores} cores, so more than {cores} workers cannot run faster; "
            "extra workers only share the cores (and the cores may be shared with other jobs)"
        )
    print()
    print(f"per-trial storage overhead ({args.overhead_trials} trivial trials: ask, 5 parameters, 4 attributes, tell)")
    print(f"{'storage':<24} {'ms/trial':>9}  {'x in-memory':>11}  {'share of one evaluation':>23}")
    mem = overhead["in-memory"]
    for name, seconds in overhead.items():
        print(f"{name:<24} {1e3 * seconds:9.2f}  {seconds / mem:11.1f}  {seconds / per_eval:23.1%}")


if __name__ == "__main__":
    main()
