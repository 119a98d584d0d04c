"""Optimising along a trajectory: a layout optimised held still, and one optimised moving.

The bundled ``motion-cueing-simulator`` path (0.4 g surge, 0.5 rad/s yaw) with one free
parameter, the base joints' pair angle (2 to 16 degrees), dampers of 6.5e5 N s/m (21.7 times
the bundled ones, so that the layouts are near critical and margins are of order one) and the
waypoints' own 0.1 s step. Each seed runs the black-box search twice: with ``[workspace]
dynamics = false`` (the quasi-static margin, 30 trials, each ~1 ms) and with ``dynamics = true``
(the moving margin, 12 trials, each ~40 ms); both best layouts are then measured held still and
moving. tests/optimization/test_moving.py optimises the same problem (``problem_text``).

Run from the repository: ``python docs/examples/optimise_moving.py``; it prints the table
docs/optimization.md shows ("Optimising along a trajectory"), in about 20 s.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import stewart_opt as so
from stewart_opt.problem import DesignEvaluation, DesignObjective

BUNDLED = "motion-cueing-simulator"
DAMPING = 6.5e5  # N s/m
DESIGN = """
[design]
family = "semi_regular"
base_pair_angle_deg = [2.0, 16.0]

[optimize]
objective = "margin"
"""


def problem_text(dynamics: bool, load: bool = True) -> str:
    """The bundled path as a problem file with the design space above (``load=False``: without gravity)."""
    text = so.load_problem(BUNDLED).text
    if not load:
        text = text[: text.index("[load]\n")] + text[text.index("[workspace]\n") :]
    text = text.replace("damping = 3.0e4 ", f"damping = {DAMPING:.3e} ", 1)
    text = text.replace("trajectory_step = 0.02 ", "trajectory_step = 0.1 ", 1)
    if not dynamics:
        text = text.replace("[workspace]\n", "[workspace]\ndynamics = false\n", 1)
    return text + DESIGN


def margins(moving: so.Problem, values: dict[str, float]) -> tuple[float, float]:
    """The layout at ``values`` held still and moving along ``moving``'s path."""
    space, settings = moving.require_design()
    evaluation = DesignObjective(moving, space, settings).evaluation(space.build(values))
    still = DesignEvaluation(evaluation.platform, evaluation.poses, moving.limits)
    return still.margin, evaluation.margin


def main() -> None:
    folder = Path(tempfile.mkdtemp())
    problems = {}
    for dynamics in (False, True):
        (folder / f"{dynamics}.toml").write_text(problem_text(dynamics))
        problems[dynamics] = so.load_problem(folder / f"{dynamics}.toml")
    print("| seed | optimised | base pair angle (deg) | margin held still | margin moving |")
    print("|---|---|---|---|---|")
    for seed in (0, 1, 2):
        for dynamics in (False, True):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = so.optimize(
                    problems[dynamics],
                    method="blackbox",
                    trials=12 if dynamics else 30,
                    seed=seed,
                    results_dir=folder / f"results-{dynamics}",
                )
            still, moving = margins(problems[True], result.x)
            how = "moving (`dynamics = true`)" if dynamics else "held still (`dynamics = false`)"
            print(f"| {seed} | {how} | {result.x['base_pair_angle_deg']:.2f} | {still:+.3f} | {moving:+.3f} |")


if __name__ == "__main__":
    main()
