"""Every public result type has ``to_dict()``: JSON-ready, its keys exactly its attribute names.

The result types are found, not listed: every dataclass or NamedTuple a room exports or a
public function returns, less the inputs a user builds (:data:`INPUTS`). Each is made for
real below (:func:`instances`), so a new result type without a maker fails here.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import operator
import typing
import warnings
from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt._results import deprecated_alias
from stewart_opt.examples import example_path, example_problem

pytestmark = [pytest.mark.slow, pytest.mark.sdp, pytest.mark.optuna]

ROOT = Path(__file__).resolve().parent.parent

ROOMS = (
    "stewart_opt",
    "stewart_opt.model",
    "stewart_opt.analysis",
    "stewart_opt.problem",
    "stewart_opt.optimization",
    "stewart_opt.convex",
    "stewart_opt.convex.relaxation",
    "stewart_opt.distributed",
    "stewart_opt.report",
    "stewart_opt.cli",
    "stewart_opt.examples",
)

#: What a user builds and passes in (the model, the problem and its settings, the criterion and
#: its words), not an answer: these need no ``to_dict`` (a pose's has its own keys).
INPUTS = {
    "Geometry",
    "RigidBody",
    "Legs",
    "StrutInertia",
    "JointFriction",
    "FlexureJoints",
    "StaticLoad",
    "ModelExtensions",
    "HydraulicActuator",
    "PneumaticActuator",
    "ElectromechanicalActuator",
    "StiffnessLaw",
    "Platform",
    "Poses",
    "Workspace",
    "WaypointRates",
    "Limits",
    "Tolerances",
    "Problem",
    "OptimizeSettings",
    "ReportSettings",
    "AnalysisSettings",
    "Measure",
    "Bound",
    "Parameter",
    "Region",
    "Design",
    "DesignSpace",
    "Scales",
    "Criterion",
    "PaperCriterion",
    "DuffinCriterion",
    "CriterionWords",
    "ExamplePlatform",
    "RunPlan",
    "RunSession",
}


def _record(t: object) -> bool:
    return inspect.isclass(t) and (
        dataclasses.is_dataclass(t) or (issubclass(t, tuple) and hasattr(t, "_fields"))  # type: ignore[arg-type]
    )


def result_types() -> set[type]:
    """Every record type a room exports or a public function of a room returns, less the inputs."""
    found: set[type] = set()

    def returned(t: object) -> None:
        if _record(t):
            found.add(t)  # type: ignore[arg-type]
        for a in typing.get_args(t):
            returned(a)

    for room in ROOMS:
        module = importlib.import_module(room)
        for name in module.__all__:
            obj = getattr(module, name)
            if _record(obj):
                found.add(obj)
            elif inspect.isfunction(obj) or (callable(obj) and not inspect.isclass(obj)):
                returned(typing.get_type_hints(obj).get("return"))
    return {t for t in found if t.__name__ not in INPUTS}


def attribute_names(result: object) -> set[str]:
    """What a reader can get from ``result``: its public, non-callable attributes, without the
    deprecated old names (they read a current one)."""
    names = set()
    for name in dir(result):
        if name.startswith("_"):
            continue
        static = inspect.getattr_static(result, name)
        if isinstance(static, deprecated_alias):
            continue
        if not callable(getattr(result, name)) or isinstance(static, property):
            names.add(name)
    return names


@pytest.fixture(scope="module")
def instances(tmp_path_factory) -> dict[type, object]:
    """One real instance of every result type, on the example and two of the problems."""
    import stewart_opt.convex as cx
    from stewart_opt.analysis import Criterion
    from stewart_opt.convex.relaxation import outer_front

    out: list[object] = []
    p = example_problem()
    platform, limits = p.platform, p.limits
    ws = so.Workspace(p.require_workspace().bounds, "sobol", 16, seed=1)
    feasible = so.analysis.feasible_poses(p.geometry, ws, limits)
    poses, pose = feasible.poses, p.pose
    m = so.assemble(p.geometry, p.body, p.legs, pose)
    K, D, N = m.K[0], m.D[0], m.N[0]
    modes = so.harmonic_screws(K, N)
    rubbing = platform.replace(extensions=so.ModelExtensions(friction=so.model.JointFriction(2.0, 1.0)))
    out += [feasible, m, modes, so.model.check_limits(p.geometry, poses, limits)]
    out += [so.model.load_stiffness(p.geometry, p.body, pose)]
    motion = so.model.motion_along([0.0, 0.5, 1.0], poses[:3])
    out += [motion, so.model.linearise_motion(platform, motion), so.analysis.analyze_motion(platform, motion)]
    out += [so.analysis.simulate(platform, motion, knock_time=0.0, duration=0.05)]
    out += [so.analyze_pose(platform, pose), so.analyze_workspace(platform, ws, limits)]
    out += [so.analysis.damping_scale(K, D, N), so.duffin_test(K, D, N), so.analysis.eigenstiffnesses(K - N)]
    out += [so.analysis.workspace_mu_min(platform, poses), so.analysis.all_overdamped(platform, poses)]
    out += [so.workspace_margin(platform, poses), Criterion(platform).evaluate(poses)]
    every = so.assemble(p.geometry, p.body, p.legs, poses)
    mu = so.analysis.natural_frequencies(every.K, every.N)
    out += [Criterion(platform).at_pose(m, modes), Criterion(platform).over(poses, mu)]
    out += [so.analysis.frequency_measures(platform, pose), so.analysis.frequency_response(platform, pose, count=8)]
    out += [so.damped_spectrum(K, D, N), so.analysis.screw_axis(modes.screws[:, 0])]
    out += [so.analysis.state_space(platform, pose, inputs=("force", "base"), outputs=("platform", "point"))]
    out += [so.impulse_response(K, D, N, np.eye(6)[0], np.linspace(0.0, 0.1, 5))]
    lines = so.model.leg_lines(p.geometry, pose)[0]
    out += [so.analysis.modal_participation(K, N, lines, p.legs.stiffness, p.body.com)]
    out += [so.analysis.sensitivities(platform, pose)]
    refined = so.analysis.refine_worst_pose(platform, ws, limits=limits, starts=1)
    out += [refined, refined.worst]
    out += [so.size_damping(rubbing, ws, starts=1), so.size_damping(platform, ws, limits=limits, starts=1)]
    out += [so.analysis.design_verdict(platform, ws, limits=limits, starts=1)]
    out += [so.analysis.tolerance_analysis(platform, poses[:4], so.model.Tolerances(builds=2), refine=False)]
    space, settings = p.require_design()
    objective = so.problem.DesignObjective(p, space, settings)
    out += [objective.evaluate(space.initial())]
    out += [cx.min_damping_lmi(platform, poses)]
    machine = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    space, settings = machine.require_design()
    machine_objective = so.problem.DesignObjective(machine, space, settings)
    out += [cx.smooth_refine(machine_objective, space.initial(), stages=((5.0, 1e2),), max_iter=2)]
    out += [cx.geometry_bound(machine, max_poses=1)]
    out += [outer_front(so.load_problem(ROOT / "problems" / "hydraulic-machine-tool-tradeoff.toml"), levels=(2.2,))]
    folder = tmp_path_factory.mktemp("run")
    text = example_path().read_text()
    (folder / "example.toml").write_text(text.replace("workspace_samples = 256", "workspace_samples = 16"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        run = so.optimize(so.load_problem(folder / "example.toml"), method="blackbox", trials=3, results_dir=folder)
        report = so.build_report(run.run_dir, max_poses=16)
    out += [run, so.load_run(run.run_dir), report, report.designs[0], report.designs[0].figures]
    out += [so.plot.joints_at(platform), so.plot.mode_axes(platform), so.plot.trials_of(run)]
    out += [so.plot.workspace_slice(platform, p.require_workspace(), ("x", "y"), through=pose, ticks=3)]
    return {type(r): r for r in out}


def test_every_result_type_is_made_here(instances):
    missing = {t.__name__ for t in result_types()} - {t.__name__ for t in instances}
    assert not missing, f"make an instance of {sorted(missing)} in instances() (or list an input in INPUTS)"


@pytest.mark.parametrize("name", sorted(t.__name__ for t in result_types()))
def test_to_dict_is_json_with_the_attribute_names(instances, name):
    [result] = [r for t, r in instances.items() if t.__name__ == name]
    assert callable(getattr(result, "to_dict", None)), f"{name} has no to_dict()"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # no old name is read on the way
        doc = result.to_dict()
    json.dumps(doc, allow_nan=False)
    assert set(doc) == attribute_names(result), name


def test_deprecated_names_read_the_new_ones_and_stay_out_of_to_dict(instances):
    aliases = [(t, name, v) for t in instances for name, v in vars(t).items() if isinstance(v, deprecated_alias)]
    assert {(t.__name__, name) for t, name, _ in aliases} >= {
        ("CriterionResult", "evaluations"),
        ("WorstPose", "evaluations"),
        ("WorkspaceAnalysis", "damping_scale"),
        ("OptimizeResult", "evaluations"),
        ("SmoothResult", "evaluations"),
    }
    for t, name, alias in aliases:
        result = instances[t]
        with pytest.warns(DeprecationWarning, match=f"{t.__name__}.{name} is deprecated.*use {alias.new}"):
            old = getattr(result, name)
        new = operator.attrgetter(alias.new)(result)  # a dotted name reads through
        assert old is new or old == new
        assert name not in result.to_dict()
