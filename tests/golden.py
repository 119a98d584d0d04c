"""Stored CLI outputs that a restructuring must reproduce.

``python tests/golden.py`` runs ``analyze --workspace``, ``size`` and a short ``optimize``
on every problem in ``problems/`` and writes their ``--json`` documents to
``tests/data/golden/``; ``tests/cli/test_golden.py`` runs the same commands and compares.
Re-make the files only when a change of numbers is intended, and say so in the commit.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "golden"
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
# Keys whose values change from run to run (time, place, versions), left out of the comparison.
VOLATILE = {
    "run_dir",
    "wall_time_s",
    "wall_time_total_s",
    "versions",
    "environment",
    "storage",
    "created",
    "finished",
    "started",
    "report",
    "files",
    "journal",
    "problem_file",
    "duration_s",
    "seconds",
    "time_s",
    "elapsed_s",
    "datetime_start",
    "datetime_complete",
    "path",
    "timings",
}


def commands(results: Path) -> dict[str, list[str]]:
    """Name -> argv of every stored command; optimize writes its runs under ``results``."""
    out: dict[str, list[str]] = {}
    for path in PROBLEMS:
        name = path.stem
        out[f"{name}.analyze"] = ["analyze", str(path), "--workspace", "--json"]
        out[f"{name}.size"] = ["size", str(path), "--json"]
        if "design" not in tomllib.loads(path.read_text()):
            continue
        out[f"{name}.optimize"] = [
            "optimize",
            str(path),
            "--trials",
            "6",
            "--method",
            "blackbox",
            "--seed",
            "1",
            "--quiet",
            "--json",
            "--results",
            str(results),
        ]
    return out


def run(argv: list[str]) -> object:
    """Run one CLI command in this process and parse its JSON output."""
    from stewart_opt.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main(argv)
    if status not in (0, 3):  # 3: a run that found no feasible design, still with its summary
        raise RuntimeError(f"stewart-opt {' '.join(argv)} exited {status}")
    return {"exit_status": status, "output": strip(json.loads(buffer.getvalue()))}


def strip(value: object) -> object:
    """The document without its volatile keys."""
    if isinstance(value, dict):
        return {k: strip(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def main() -> None:
    import tempfile

    GOLDEN.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, argv in commands(Path(tmp)).items():
            (GOLDEN / f"{name}.json").write_text(json.dumps(run(argv), indent=1, sort_keys=True) + "\n")
            print(name, file=sys.stderr)


if __name__ == "__main__":
    main()
