"""Optimising along a trajectory the platform moves on: the measures are the moving platform's.

The bundled motion-cueing path with one free parameter, the base joints' pair angle, and dampers
strong enough that the layouts are near critical (so margins are of order one, not -3.99): held
still, the margin grows as the pair angle closes, so a quasi-static optimum sits at the range's
small end; moving, closely paired legs lose it (the worst instant moves from t = 1.02 s to 0.40 s)
and the moving optimum lies near 10 degrees. Measured by a scan of the angle (2 to 16 degrees):
the least factor s* on the dampers held still is 20.63 at 2 degrees and 20.76 at 10, moving 21.95
and 20.98, in units of the bundled 3e4 N s/m dashpots.
"""

from __future__ import annotations

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.problem import MOVING_MEASURES, DesignEvaluation, DesignObjective, bundled_problems, motion_reason

pytestmark = [pytest.mark.optuna]

BUNDLED = "motion-cueing-simulator"
#: 21.7 times the bundled dashpots: the least factor s* of the layouts here is 0.95 to 1.01.
DAMPING = 6.5e5  # N s/m
DESIGN = """
[design]
family = "semi_regular"
base_pair_angle_deg = [2.0, 16.0]

[optimize]
objective = "margin"
"""


def _problem_text(dynamics: bool, load: bool = True) -> str:
    text = so.load_problem(BUNDLED).text
    if not load:
        start = text.index("[load]\n")
        text = text[:start] + text[text.index("[workspace]\n") :]
    text = text.replace("damping = 3.0e4 ", f"damping = {DAMPING:.3e} ", 1)
    # the waypoints' own 0.1 s instead of the bundled 0.02 s: 41 instants, ~40 ms a moving
    # evaluation, and the same worst instants to 1e-2 in s*
    text = text.replace("trajectory_step = 0.02 ", "trajectory_step = 0.1 ", 1)
    if not dynamics:
        text = text.replace("[workspace]\n", "[workspace]\ndynamics = false\n", 1)
    return text + DESIGN


@pytest.fixture(scope="module")
def problems(tmp_path_factory):
    folder = tmp_path_factory.mktemp("moving")
    out = {}
    for dynamics in (False, True):
        path = folder / f"{'moving' if dynamics else 'still'}.toml"
        path.write_text(_problem_text(dynamics))
        out[dynamics] = so.load_problem(path)
    return out


def _moving_margin(problem: so.Problem, values: dict[str, float]) -> tuple[float, float]:
    """The margin of the design at ``values`` held still and moving, along ``problem``'s motion."""
    space, settings = problem.require_design()
    objective = DesignObjective(problem, space, settings)
    design = space.build(values)
    evaluation = objective.evaluation(design)
    still = DesignEvaluation(evaluation.platform, evaluation.poses, problem.limits)
    return still.margin, evaluation.margin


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
