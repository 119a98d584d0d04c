"""Runs read in optuna-dashboard as they are: its JSON API, served on a free port, shows the
trials' real values, the objectives' names and the infeasible trials' constraint values."""

from __future__ import annotations

import json
import threading
import urllib.request
import warnings
from pathlib import Path
from wsgiref.simple_server import WSGIRequestHandler, make_server

import pytest

import stewart_opt as so
from stewart_opt.optimization._storage import open_storage

pytestmark = pytest.mark.optuna
ROOT = Path(__file__).resolve().parents[2]
dashboard = pytest.importorskip("optuna_dashboard", reason="optuna-dashboard is in the test extra")


class _Quiet(WSGIRequestHandler):
    def log_message(self, *args: object) -> None:  # no access log on stderr
        pass


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """One journal with a single-objective run (the isolator: most of its space breaks its
    frequency constraint) and NSGA-II's front of the flight simulator, and the dashboard
    serving it on a free port: ``(base URL, {study name: problem})``."""
    tmp = tmp_path_factory.mktemp("dashboard")
    journal = str(tmp / "studies.journal")
    one = so.load_problem(ROOT / "problems" / "vibration-isolator.toml")
    two = so.load_problem(ROOT / "problems" / "flight-simulator-tradeoff.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the short runs' notes
        so.optimize(one, method="blackbox", trials=12, storage=journal, results_dir=tmp, run_id="one")
        so.optimize(two, method="blackbox", sampler="nsga2", trials=20, storage=journal, results_dir=tmp, run_id="two")
    app = dashboard.wsgi(open_storage(journal, heartbeat_interval=None))
    server = make_server("127.0.0.1", 0, app, handler_class=_Quiet)  # port 0: a free one
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}", {f"{one.name}/one": one, f"{two.name}/two": two}
    server.shutdown()
    thread.join(5)


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as reply:
        return json.loads(reply.read())


def test_the_dashboard_shows_real_values_names_and_constraints(served):
    base, problems = served
    studies = {s["study_name"]: s for s in _get(f"{base}/api/studies")["study_summaries"]}
    assert set(studies) == set(problems)
    for name, problem in problems.items():
        detail = _get(f"{base}/api/studies/{studies[name]['study_id']}")
        assert detail["objective_names"] == list(problem.optimize.names)
        trials = [t for t in detail["trials"] if t["state"] == "Complete"]
        assert len(trials) >= 12
        infeasible = 0
        for t in trials:
            attrs = {a["key"]: a["value"] for a in t["user_attrs"]}
            assert all(abs(v) < 1e3 for v in t["values"]), f"{name} trial {t['number']}: {t['values']}"
            assert t["constraints"], "every complete trial shows its constraint values"
            assert (max(t["constraints"]) > 0) == (attrs["feasible"] == "False")
            infeasible += attrs["feasible"] == "False"
        assert infeasible > 0, f"{name}: the test needs infeasible trials"
