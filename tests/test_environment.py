"""What a run records of the machine its numbers came from."""

from __future__ import annotations

import json

import pytest

import stewart_opt as so
from stewart_opt._environment import environment, versions


def test_the_environment_names_the_cpu_the_blas_and_numbas_target(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")  # read as set; the loaded BLAS is not changed
    env = environment()
    assert env["cpu"] and env["machine"] and env["openblas_coretype"] == "Prescott"
    assert env["blas"] and all({"library", "version", "core_type", "threads"} <= set(b) for b in env["blas"])
    assert env["numba_target"]["cpu_name"] and env["numba_target"]["set_by"] in ("host", "NUMBA_CPU_NAME")
    json.dumps(env)  # JSON-ready
    v = versions()
    assert {"python", "stewart-opt", "numpy", "scipy", "numba", "optuna"} <= set(v)


@pytest.mark.optuna
def test_summary_json_records_versions_and_environment(tmp_path, capsys):
    from stewart_opt.cli import main
    from stewart_opt.examples import example_path

    r = so.optimize(so.load_problem(example_path()), method="blackbox", trials=3, results_dir=tmp_path)
    summary = json.loads((r.run_dir / "summary.json").read_text())
    assert summary["versions"]["numpy"] and summary["environment"]["blas"]
    assert main(["runs", "--results", str(tmp_path), "--environment"]) == 0
    out = capsys.readouterr().out
    blas = summary["environment"]["blas"][0]
    assert summary["environment"]["cpu"] in out and str(blas["core_type"]) in out and "numpy" in out
