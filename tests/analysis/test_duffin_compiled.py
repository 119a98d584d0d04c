"""The compiled path of Duffin's least damping factor gives the numpy path's numbers, on every model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import Criterion
from stewart_opt.analysis import _duffin_kernel as kernel
from stewart_opt.analysis._duffin import first_scale_at_or_above, scales_and_nu, workspace_max_scale
from stewart_opt.analysis._kernel_algebra import _jit

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")

STRUTS = so.StrutInertia(
    cylinder_mass=3.0, cylinder_com=0.12, cylinder_inertia=0.02, rod_mass=1.5, rod_com=0.15, rod_inertia=0.01
)

#: A ball-screw leg over the asymmetric design's leg lengths: a 12 mm screw of 5 mm lead.
SCREW = so.model.ElectromechanicalActuator(
    lead=0.005,
    screw_diameter=0.012,
    free_length=0.1,
    travel=0.4,
    retracted_length=0.45,
    nut_stiffness=2e8,
    bearing_stiffness=3e8,
    drive_stiffness=50.0,
)

#: One instance of every actuator model, over the same travel [0.45, 0.85] m.
ACTUATORS = [
    so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1.3e-4, 0.45, 1.5e9),
    so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 0.0, 0.0, 0.45, 1.5e9),  # no dead volume: k infinite at the ends
    so.model.PneumaticActuator(2e-2, 1e-2, 0.4, 1e-4, 1e-4, 0.45, 1.4, 6e5, 4e5),
    SCREW,
]


def _kernel_stiffness(L: float, constants: tuple[float, ...]) -> tuple[bool, float]:
    return _actuator_stiffness(L, constants)  # inlined, as in the kernels, with their error model


_actuator_stiffness = kernel._actuator_stiffness
_kernel_stiffness = _jit(_kernel_stiffness)


def _models(cls: type) -> set[type]:
    out = set()
    for sub in cls.__subclasses__():
        out |= _models(sub)
        if not sub.__name__.startswith("_"):
            out.add(sub)
    return out


def test_every_actuator_models_k_in_the_kernel_is_its_stiffness():
    # the kernel inlines StiffnessLaw.evaluate on the constants _arguments gives it: on a grid
    # over the travel, for every model there is, its k(L) is the model's stiffness(L)
    assert _models(so.model.Actuator) == {type(a) for a in ACTUATORS}, "give every actuator model an instance here"
    geometry, body = so.semi_regular(0.5, 0.3, 0.4, 0.3, 0.6), so.RigidBody(5.0, 0.1 * np.eye(3))
    legs = so.Legs.proportional(np.full(6, 1e6), 1e-3)
    for actuator in ACTUATORS:
        platform = so.Platform(geometry, body, legs, extensions=so.ModelExtensions(actuator=actuator))
        constants = kernel._actuator_constants(kernel._arguments(platform)[7])
        lengths = actuator.retracted_length + np.linspace(0.0, actuator.travel, 257)
        with np.errstate(divide="ignore"):
            expected = actuator.stiffness(lengths)
        compiled = np.array([_kernel_stiffness(L, constants)[1] for L in lengths])
        inside = np.array([_kernel_stiffness(L, constants)[0] for L in lengths])
        assert_allclose(compiled, expected, rtol=1e-12, atol=0.0)
        assert np.array_equal(inside, np.isfinite(expected)), type(actuator).__name__
        for outside in (actuator.retracted_length - 1e-3, actuator.retracted_length + actuator.travel + 1e-3, np.nan):
            assert not _kernel_stiffness(outside, constants)[0]


@st.composite
def models(draw: st.DrawFn, asymmetric: tuple) -> tuple[so.Platform, so.Poses]:
    """The asymmetric design with any mix of the model's extensions, and a random part of its poses."""
    geometry, body, legs, poses = asymmetric
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    ratios = 2e-3 * (1 + draw(st.floats(0.0, 0.8)) * rng.uniform(-1, 1, 6))
    legs = so.Legs(legs.stiffness, legs.stiffness * ratios)
    actuator = friction = load = None
    if draw(st.booleans()):
        V0 = draw(st.floats(2e-5, 1e-3))
        kind = draw(st.sampled_from(["hydraulic", "pneumatic", "electromechanical"]))
        if kind == "hydraulic":
            actuator = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, V0, 1.3 * V0, 0.45, draw(st.floats(5e8, 2e9)))
        elif kind == "pneumatic":
            actuator = so.model.PneumaticActuator(2e-2, 1e-2, 0.4, V0, V0, 0.45, 1.4, 6e5, 4e5)
        else:
            actuator = dataclasses.replace(SCREW, free_length=draw(st.floats(0.0, 0.5)))
    if draw(st.booleans()):
        friction = so.model.JointFriction(rng.uniform(0, 40, 6), rng.uniform(0, 40, 6))
    if draw(st.booleans()):
        load = so.model.StaticLoad(
            gravity=[0, 0, -9.81], force=rng.normal(scale=200, size=3), force_point=rng.normal(scale=0.1, size=3)
        )
    joints = None
    if draw(st.booleans()):
        joints = so.model.FlexureJoints(
            base_bending=rng.uniform(0, 2e3, 6),
            base_torsion=rng.uniform(0, 2e3, 6) * draw(st.sampled_from([0.0, 1.0])),
            platform_bending=rng.uniform(0, 2e3, 6),
            platform_torsion=rng.uniform(0, 2e3, 6),
            base_bending_damping=rng.uniform(0, 30, 6),
            base_torsion_damping=rng.uniform(0, 30, 6),
            platform_bending_damping=rng.uniform(0, 30, 6),
            platform_torsion_damping=rng.uniform(0, 30, 6),
        )
    struts = STRUTS if draw(st.booleans()) else None
    extensions = so.ModelExtensions(actuator=actuator, friction=friction, load=load, joints=joints)
    subset = np.sort(rng.choice(len(poses), size=draw(st.integers(20, len(poses))), replace=False))
    return so.Platform(geometry, body, legs, struts, extensions), poses[subset]


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_compiled_maximum_and_yes_no_equal_the_numpy_path(data, asymmetric):
    platform, poses = data.draw(models(asymmetric))
    scales, nu = scales_and_nu(platform, poses)
    found = workspace_max_scale(platform, poses)
    assert found.scale == scales.max() and found.pose_index == int(np.argmax(scales))
    assert found.exact_evaluations <= len(poses)
    for factor in (0.999, 1.001):
        s = factor * scales.max()
        first, _ = first_scale_at_or_above(platform, poses, s)
        expected = np.flatnonzero(scales >= s)
        assert first == (int(expected[0]) if expected.size else None)
    # The kernel builds the numpy path's K, D and N: at each pose's own lambda it certifies a
    # factor a hair above that pose's s*, and not one a hair below.
    lam = -nu
    for p in range(0, len(poses), 7):
        one = poses[p : p + 1]
        above = kernel.uncertified(platform, one.position, one.rotation, scales[p] * (1 + 1e-6), [lam[p]])
        below = kernel.uncertified(platform, one.position, one.rotation, scales[p] * (1 - 1e-6), [lam[p]])
        assert above.size == 0 and below.size == 1, (p, scales[p])


@pytest.mark.parametrize(
    "model",
    [
        "unequal",
        "friction",
        "load",
        "struts",
        "hydraulic",
        "electromechanical",
        "flexure",
        "flexure-dampers",
        "friction-struts",
        "all",
    ],
)
def test_criterion_takes_the_compiled_path_with_the_same_answer(model, asymmetric):
    geometry, body, legs, poses = asymmetric
    unequal = so.Legs(legs.stiffness, legs.damping * np.linspace(0.7, 1.3, 6))
    extensions = {
        "unequal": None,
        "friction": so.ModelExtensions(friction=so.model.JointFriction(20.0, 10.0)),
        "load": so.ModelExtensions(load=so.model.StaticLoad(force=[50.0, 0.0, -300.0], force_point=[0.1, 0, 0])),
        "struts": None,
        "hydraulic": so.ModelExtensions(actuator=so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.45, 1.5e9)),
        "electromechanical": so.ModelExtensions(actuator=SCREW, friction=so.model.JointFriction(20.0, 10.0)),
        "flexure": so.ModelExtensions(
            joints=so.model.FlexureJoints(
                base_bending=800.0,
                platform_bending=500.0,
                base_torsion=300.0,
                platform_torsion=900.0,
                base_bending_damping=20.0,
                platform_bending_damping=5.0,
                platform_torsion_damping=10.0,
            )
        ),
        # flexures without springs and friction with strut inertia: the legs alone settle most poses
        "flexure-dampers": so.ModelExtensions(
            joints=so.model.FlexureJoints(base_bending_damping=20.0, platform_torsion_damping=10.0)
        ),
        "friction-struts": so.ModelExtensions(friction=so.model.JointFriction(20.0, 10.0)),
        "all": so.ModelExtensions(
            actuator=so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.45, 1.5e9),
            friction=so.model.JointFriction(20.0, 10.0),
            load=so.model.StaticLoad(force=[50.0, 0.0, -300.0], force_point=[0.1, 0, 0]),
            joints=so.model.FlexureJoints(base_bending=800.0, platform_bending_damping=5.0),
        ),
    }[model]
    struts = STRUTS if model in ("struts", "friction-struts", "all") else None
    platform = so.Platform(geometry, body, unequal, struts, extensions)
    criterion = Criterion(platform)
    assert criterion.name == "Duffin"
    fast, slow = criterion.evaluate(poses), criterion.evaluate(poses, method="numpy")
    assert fast.worst_index == slow.worst_index and fast.damping_scale == slow.damping_scale
    assert fast.margin == slow.margin and fast.exact_evaluations < slow.exact_evaluations == len(poses)
    for xi_factor in (0.9, 1.1):  # dampers scaled around the least factor: one fails, one passes
        scaled = platform.replace(legs=so.Legs(unequal.stiffness, unequal.damping * xi_factor * fast.damping_scale))
        c = Criterion(scaled)
        assert c.overdamped(poses).ok == c.overdamped(poses, method="numpy").ok == (xi_factor > 1)
        assert c.overdamped(poses).first_failure == c.overdamped(poses, method="numpy").first_failure
    assert_allclose(criterion.worst_damping_scale(poses)[1], slow.damping_scale, rtol=0, atol=0)


def test_an_undamped_leg_takes_the_numpy_path(asymmetric):
    geometry, body, legs, poses = asymmetric
    damping = legs.damping.copy()
    damping[2] = 0.0
    platform = so.Platform(geometry, body, so.Legs(legs.stiffness, damping))
    result = Criterion(platform).evaluate(poses)
    assert result.damping_scale == np.inf and result.exact_evaluations == len(poses)


def test_ties_report_the_first_pose_as_the_numpy_path(asymmetric):
    geometry, body, legs, _ = asymmetric
    unequal = so.Legs(legs.stiffness, legs.damping * np.random.default_rng(5).uniform(0.5, 1.5, 6))
    # a grid with the box's corners added: every corner pose appears twice
    poses = so.Workspace([[-0.02, 0.02]] * 3 + [[-0.1, 0.1]] * 3, sampler="grid", samples=64, corners=True).sample(
        geometry.home
    )
    criterion = Criterion(so.Platform(geometry, body, unequal))
    assert criterion.evaluate(poses).worst_index == criterion.evaluate(poses, method="numpy").worst_index


def test_an_unstable_pose_under_load_is_refused_as_by_the_numpy_path(asymmetric):
    geometry, body, _, _ = asymmetric
    poses = so.Workspace([[-0.05, 0.05]] * 3 + [[-0.3, 0.3]] * 3, sampler="random", samples=300, seed=3).sample(
        geometry.home
    )
    load = so.model.StaticLoad(force=[0, 0, -5e4], force_point=[0, 0, 1.5])  # an inverted pendulum: K_g < 0
    k = np.full(6, 1.54e6)  # K indefinite at pose 268 only
    platform = so.Platform(geometry, body, so.Legs(k, 5e-2 * k * np.linspace(0.7, 1.3, 6)), None)
    criterion = Criterion(platform.replace(extensions=so.ModelExtensions(load=load)))
    for method in ("numpy", "auto"):
        with pytest.raises(so.errors.SingularConfigurationError, match="pose 268"):
            criterion.overdamped(poses, method=method)
        with pytest.raises(so.errors.SingularConfigurationError, match="pose 268"):
            criterion.evaluate(poses, method=method)


def test_a_pose_beyond_the_cylinder_is_refused_even_after_a_failing_one(asymmetric):
    geometry, body, legs, _ = asymmetric
    poses = so.Workspace([[-0.02, 0.02]] * 3 + [[-0.1, 0.1]] * 3, sampler="random", samples=600, seed=3).sample(
        geometry.home
    )
    position = poses.position.copy()
    position[500, 2] += 1.0  # pose 500: legs beyond the stroke
    poses = so.Poses(position, poses.rotation)
    cylinder = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.55, 1.5e9)
    criterion = Criterion(so.Platform(geometry, body, legs, None, so.ModelExtensions(actuator=cylinder)))
    for method in ("numpy", "auto"):
        with pytest.raises(so.errors.LegParameterError, match="outside the cylinder's travel"):
            criterion.overdamped(poses, method=method)


def test_a_part_of_a_batch_by_a_tuple_index_is_checked(asymmetric):
    poses = asymmetric[3]
    with pytest.raises(so.errors.StewartOptError):
        poses[:, [0, 0, 0]]
    assert len(poses[np.array([3, 1])]) == 2 and len(poses[poses.position[:, 0] > 0]) > 0


def _cross(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


vectors = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.array)
coefficients = st.floats(-1e3, 1e3)


@settings(deadline=None)  # the first call compiles
@given(b=vectors, u=vectors, cC=coefficients, cY=coefficients, cE=coefficients, cU=coefficients)
def test_the_kernels_joint_blocks_are_those_of_the_joint_jacobians(b, u, cC, cY, cE, cU):
    # C = J_b^T J_b and Y = sym(J_b^T [u]x E), J_b = [-[b]x, I], E = [I, 0]: the kernel's sums
    J = np.hstack([-_cross(b), np.eye(3)])
    E = np.hstack([np.eye(3), np.zeros((3, 3))])
    X = J.T @ _cross(u) @ E
    expected = cC * J.T @ J + cY * 0.5 * (X + X.T) + cE * E.T @ E + cU * E.T @ np.outer(u, u) @ E
    upper = kernel._add_joint(kernel.ZERO, cC, cY, cE, cU, *b, *u)  # the upper triangle, row by row
    got = np.zeros((6, 6))
    got[np.triu_indices(6)] = upper
    got = got + np.triu(got, 1).T
    assert_allclose(got, expected, rtol=0, atol=1e-9 * (1 + np.abs(expected).max()))


def test_the_kernels_leg_tensions_solve_the_equilibrium(asymmetric):
    geometry, body, legs, poses = asymmetric
    W = so.assemble(geometry, body, legs, poses[:1]).lines[0]
    wrench = np.array([3.0, -1.0, 2.0, 10.0, -20.0, -300.0])
    A, t = np.empty((6, 7)), np.empty(6)
    assert kernel._tensions(np.ascontiguousarray(W), *wrench, A, t)
    assert_allclose(t, np.linalg.solve(W.T, -wrench), rtol=1e-12, atol=1e-12 * np.abs(wrench).max())
    singular = np.ascontiguousarray(W.copy())
    singular[5] = singular[4]  # two legs on one line
    assert not kernel._tensions(singular, *wrench, A, t)


@pytest.mark.parametrize("force", [-2e3, -2e4, 2e4])
def test_a_heavy_load_is_never_certified_below_its_least_factor(force, asymmetric):
    # the legs-first test bounds the load's geometric stiffness by a norm: under a heavy load
    # (tensions of 1e4 N and more) it must still certify nothing below a pose's own s*
    geometry, body, legs, poses = asymmetric
    load = so.model.StaticLoad(force=[0.2 * force, 0.0, force], force_point=[0.05, -0.03, 0.3])
    cylinder = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.45, 1.5e9)
    unequal = so.Legs(legs.stiffness, legs.damping * np.linspace(0.7, 1.3, 6))
    for actuator, struts in ((None, STRUTS), (cylinder, STRUTS), (None, None), (cylinder, None)):
        # without struts the legs-first test runs vectorised (_legs_first), with them in the general kernel
        platform = so.Platform(geometry, body, unequal, struts, so.ModelExtensions(actuator=actuator, load=load))
        scales, nu = scales_and_nu(platform, poses)
        for p in range(0, len(poses), 5):
            one = poses[p : p + 1]
            below = kernel.uncertified(platform, one.position, one.rotation, scales[p] * (1 - 1e-6), [-nu[p]])
            above = kernel.uncertified(platform, one.position, one.rotation, scales[p] * (1 + 1e-6), [-nu[p]])
            assert below.size == 1 and above.size == 0, (p, scales[p])
        found = workspace_max_scale(platform, poses)
        assert found.scale == scales.max() and found.pose_index == int(np.argmax(scales))


@pytest.mark.parametrize("model", ["hydraulic", "pneumatic", "electromechanical", "load", "all"])
def test_the_vectorised_legs_first_test_settles_what_the_general_kernel_does(model, asymmetric):
    # uncertified_and_broken runs the legs-first test vectorised over blocks of 32 poses
    # (200 poses: six blocks and a tail of eight), then the general kernel on the rest; the
    # general kernel alone, with its own legs-first test, must flag the same poses
    geometry, body, legs, poses = asymmetric
    hydraulic = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.45, 1.5e9)
    pneumatic = so.model.PneumaticActuator(2e-2, 1e-2, 0.4, 1e-4, 1e-4, 0.45, 1.4, 6e5, 4e5)
    load = so.model.StaticLoad(force=[50.0, 0.0, -300.0], force_point=[0.1, 0, 0])
    extensions = {
        "hydraulic": so.ModelExtensions(actuator=hydraulic),
        "pneumatic": so.ModelExtensions(actuator=pneumatic),
        "electromechanical": so.ModelExtensions(actuator=SCREW, load=load),
        "load": so.ModelExtensions(load=load),
        "all": so.ModelExtensions(actuator=hydraulic, friction=so.model.JointFriction(20.0, 10.0), load=load),
    }[model]
    unequal = so.Legs(legs.stiffness, legs.damping * np.linspace(0.7, 1.3, 6))
    platform = so.Platform(geometry, body, unequal, None, extensions)
    position = poses.position.copy()
    position[37] = geometry.base_points[2] - poses.rotation[37] @ geometry.platform_points[2]  # leg 2: zero length
    position[101, 2] += 1.0  # beyond the stroke: out of the cylinders' travel
    poses = so.Poses(position, poses.rotation)
    scales, nu = scales_and_nu(platform, poses[np.setdiff1d(np.arange(len(poses)), [37, 101])])
    args = kernel._arguments(platform)
    a, b, k, delta, c, inertia, mass, actuator, friction, load_, struts, flexure, options, tiny2 = args
    for quantile in (0.1, 0.5, 0.9, 1.0):
        s = float(np.quantile(scales, quantile)) * 1.001
        lams = [float(np.median(-nu)), float(-nu.min())]
        todo, broken = kernel.uncertified_and_broken(platform, poses.position, poses.rotation, s, lams)
        flags, gone = np.zeros(len(poses), dtype=np.bool_), np.zeros(len(poses), dtype=np.bool_)
        kernel._uncertified(
            a, b, k, delta, c, inertia, mass, kernel._readonly(poses.position), kernel._readonly(poses.rotation),
            actuator, friction, load_, struts, flexure, options, s, np.array(lams), flags, gone, float(tiny2), True,
        )  # fmt: skip
        assert np.array_equal(todo, np.flatnonzero(flags)) and np.array_equal(broken, np.flatnonzero(gone))
        expected_broken = [37, 101] if options[0] else [37]
        assert np.array_equal(broken, expected_broken), broken
        # and nothing certified is at or above s (the numpy path's s* at every pose)
        fine = np.setdiff1d(np.arange(len(poses)), todo)
        kept = np.setdiff1d(np.arange(len(poses)), [37, 101])
        assert np.all(scales[np.searchsorted(kept, fine)] < s)


def test_a_lambda_that_is_not_positive_certifies_nothing(asymmetric):
    # M(lambda) = A - lambda N - K / lambda: a negative lambda would add to M and prove anything
    geometry, body, legs, poses = asymmetric
    load = so.model.StaticLoad(force=[50.0, 0.0, -300.0], force_point=[0.1, 0, 0])
    for extensions in (None, so.ModelExtensions(load=load)):
        platform = so.Platform(geometry, body, so.Legs(legs.stiffness, legs.damping * np.linspace(0.7, 1.3, 6)))
        platform = platform.replace(extensions=extensions)
        s = 1e3 * workspace_max_scale(platform, poses).scale  # damping enough for any positive lambda
        assert len(kernel.uncertified(platform, poses.position, poses.rotation, s, [500.0])) == 0
        for lams in ([-500.0], [0.0], [np.nan, -np.inf]):
            assert len(kernel.uncertified(platform, poses.position, poses.rotation, s, lams)) == len(poses)
