"""Optimising along a trajectory the platform moves on: the measures are the moving platform's.

The bundled motion-cueing path with one free parameter, the base joints' pair angle, and dampers
strong enough that the layouts are near critical (so margins are of order one, not -3.99; the
problem is docs/examples/optimise_moving.py's, whose table docs/optimization.md shows): held
still, the margin grows as the pair angle closes, so a quasi-static optimum sits at the range's
small end; moving, closely paired legs lose it (the worst instant moves from t = 1.02 s to 0.40 s)
and the moving optimum lies near 8 degrees. Measured by a scan of the angle (2 to 16 degrees, the
0.1 s step): the least factor s* on the dampers held still is 20.63 at 2 degrees and 20.70 at 8,
moving 21.95 and 20.92, in units of the bundled 3e4 N s/m dashpots.
"""

from __future__ import annotations

import dataclasses
import runpy
from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.problem import MOVING_MEASURES, DesignObjective, bundled_problems, motion_reason

pytestmark = [pytest.mark.optuna]

ROOT = Path(__file__).resolve().parents[2]
#: The problem docs/optimization.md shows, from the script that prints its table.
SCRIPT = runpy.run_path(str(ROOT / "docs" / "examples" / "optimise_moving.py"))
BUNDLED = SCRIPT["BUNDLED"]
_problem_text = SCRIPT["problem_text"]


@pytest.fixture(scope="module")
def problems(tmp_path_factory):
    folder = tmp_path_factory.mktemp("moving")
    out = {}
    for dynamics in (False, True):
        path = folder / f"{'moving' if dynamics else 'still'}.toml"
        path.write_text(_problem_text(dynamics))
        out[dynamics] = so.load_problem(path)
    return out


_moving_margin = SCRIPT["margins"]


def test_the_problem_is_the_bundled_path_and_its_measures_move(problems):
    assert BUNDLED in bundled_problems()
    moving, still = problems[True], problems[False]
    assert moving.require_workspace().motion is not None and still.require_workspace().motion is None
    assert motion_reason(still) is None and "dynamics = false" in (motion_reason(moving) or "")
    space, settings = moving.require_design()
    objective = DesignObjective(moving, space, settings)
    evaluation = objective.evaluation(space.build({"base_pair_angle_deg": 10.0}))
    assert evaluation.motion is not None
    analysis = so.analysis.analyze_motion(evaluation.platform, evaluation.motion)
    measured = {name: so.problem.measure(name).evaluate(evaluation) for name in MOVING_MEASURES}
    assert measured["margin"] == pytest.approx(analysis.min_margin, rel=1e-12)
    assert measured["min_xi"] == pytest.approx(analysis.max_damping_scale * moving.legs.xi, rel=1e-12)
    assert measured["fundamental_frequency"] == pytest.approx(analysis.lowest_frequency_hz.min(), rel=1e-12)
    assert measured["settling_rate"] == pytest.approx(float(np.min(-analysis.eigenvalues.real)), rel=1e-12)


def test_no_quasi_static_bound_or_refinement_is_claimed_while_moving(tmp_path):
    from stewart_opt.convex.relaxation import bound_applies, box_bound_applies, relaxation_applies

    # without gravity's preload the paper's model holds, and held still the box branch and bound
    # certifies the margin; moving, the same layouts' margin is another quantity
    loaded = {}
    for dynamics in (False, True):
        (tmp_path / f"{dynamics}.toml").write_text(_problem_text(dynamics, load=False))
        loaded[dynamics] = so.load_problem(tmp_path / f"{dynamics}.toml")
    moving, still = loaded[True], loaded[False]
    assert box_bound_applies(still) is None and bound_applies(still) is None
    for check in (bound_applies, box_bound_applies, relaxation_applies):
        assert "moves along its [workspace] trajectory" in (check(moving) or "")
    with pytest.raises(so.errors.OptionError, match="dynamics = false"):
        so.optimize(moving, method="hybrid", trials=2, results_dir=tmp_path)
    result = so.optimize(moving, method="auto", trials=2, results_dir=tmp_path)
    print(result.summary)


@pytest.mark.slow
def test_a_design_optimised_held_still_loses_margin_moving_and_optimising_moving_recovers_it(problems, tmp_path):
    seeds = (0, 1)
    lost, recovered = [], []
    for seed in seeds:
        run = {}
        for dynamics in (False, True):
            # the search alone for both (held still, auto adds seconds of box branch and bound);
            # held still a trial costs ~1 ms, so that search is given more of them
            result = so.optimize(
                problems[dynamics],
                method="blackbox",
                trials=12 if dynamics else 30,
                seed=seed,
                results_dir=tmp_path / str(dynamics),
            )
            run[dynamics] = _moving_margin(problems[True], result.x)
            if dynamics:  # the run reports the moving margin it optimised
                assert result.margin == pytest.approx(run[True][1], rel=1e-9)
        (still_q, moving_q), (_, moving_m) = run[False], run[True]
        lost.append(still_q - moving_q)
        recovered.append(moving_m - moving_q)
    # held still the quasi-static optimum (2 degrees) is over-damped, margin +0.41; moving it
    # rings, -0.10: a loss of 0.52 (seeds 0 to 2), of which a moving optimum (8 to 10 degrees)
    # gets back 0.39; the thresholds sit at half of those
    assert min(lost) > 0.25, lost
    assert min(recovered) > 0.15, recovered


def test_strut_inertia_while_moving_is_refused_once_not_per_design(problems):
    moving = problems[True]
    space, settings = moving.require_design()
    struts = so.StrutInertia(1.0, 0.1, 0.01, 0.5, 0.1, 0.01)
    with pytest.raises(so.errors.ProblemFileError, match="strut inertia"):
        DesignObjective(dataclasses.replace(moving, struts=struts), space, settings)
