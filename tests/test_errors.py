"""Every user error raises its specific exception from ``stewart_opt.errors``.

Each check asserts the class, that it is also the builtin it resembles (so ``except
ValueError`` keeps working), and that the message names the offending key or value and
says how to fix it (docs/development.md: messages quote the bad value and suggest the fix).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt import (
    Geometry,
    Legs,
    Limits,
    Platform,
    Poses,
    RigidBody,
    assemble,
    cubic,
    harmonic_screws,
    impulse_response,
    semi_regular,
    workspace_margin,
)
from stewart_opt._validate import plain, real_number
from stewart_opt.analysis import all_overdamped, natural_frequencies
from stewart_opt.errors import (
    CoincidentJointsError,
    GeometryError,
    InertiaError,
    LegParameterError,
    NonFiniteError,
    OptionError,
    PoseError,
    ShapeError,
    SingularConfigurationError,
    StewartOptError,
    ZeroLengthLegError,
)
from stewart_opt.model import leg_lengths, leg_lines, quaternion_to_matrix
from stewart_opt.model._matrices import MAX_LEG_DAMPING, MAX_LEG_STIFFNESS


@contextmanager
def raises(error: type[StewartOptError], builtin: type[Exception], *substrings: str) -> Iterator[None]:
    """``error`` is raised, is a ``builtin`` and a StewartOptError, and its message
    contains every one of ``substrings``."""
    with pytest.raises(error) as info:
        yield
    assert isinstance(info.value, builtin), f"{type(info.value).__name__} is not a {builtin.__name__}"
    assert isinstance(info.value, StewartOptError)
    message = str(info.value)
    for text in substrings:
        assert text in message, f"{text!r} not in message {message!r}"


@pytest.fixture
def geo() -> Geometry:
    return semi_regular(0.5, 0.3, np.deg2rad(20.0), np.deg2rad(30.0), 0.6)


@pytest.fixture
def body() -> RigidBody:
    return RigidBody.from_principal(20.0, [1.0, 1.2, 1.5])


@pytest.fixture
def legs() -> Legs:
    return Legs.proportional(1e7, 1e-3)


# --------------------------------------------------------------------------- the hierarchy


@pytest.mark.parametrize(
    ("error", "builtin"),
    [
        (ShapeError, ValueError),
        (NonFiniteError, ValueError),
        (GeometryError, ValueError),
        (CoincidentJointsError, GeometryError),
        (ZeroLengthLegError, GeometryError),
        (InertiaError, ValueError),
        (LegParameterError, ValueError),
        (PoseError, ValueError),
        (SingularConfigurationError, ValueError),
    ],
)
def test_every_error_is_a_stewart_opt_error_and_its_builtin(error: type, builtin: type) -> None:
    assert issubclass(error, StewartOptError)
    assert issubclass(error, builtin)


# --------------------------------------------------------------------------- joints


@pytest.mark.parametrize("plate", ["base_points", "platform_points"])
def test_coincident_joints_on_one_plate(geo: Geometry, plate: str) -> None:
    points = {"base_points": geo.base_points.copy(), "platform_points": geo.platform_points.copy()}
    points[plate][3] = points[plate][1]
    with raises(CoincidentJointsError, ValueError, f"{plate}[1]", f"{plate}[3]", "coincide", "shared_joints=True"):
        Geometry(points["base_points"], points["platform_points"], home=geo.home)


def test_shared_joints_allows_double_joints(geo: Geometry, body: RigidBody, legs: Legs) -> None:
    base = geo.base_points.copy()
    base[1] = base[2]  # legs 1 and 2 now share a base joint, as in a 3-6 layout
    shared = Geometry(base, geo.platform_points, home=geo.home, shared_joints=True)
    assert_allclose(shared.base_points[1], shared.base_points[2], rtol=0.0, atol=0.0)
    model = assemble(shared, body, legs, shared.home)
    assert np.all(natural_frequencies(model.K, model.N) > 0)


@pytest.mark.parametrize("shared_joints", [False, True])
def test_two_legs_joining_the_same_joints_always_fail(geo: Geometry, shared_joints: bool) -> None:
    base, platform = geo.base_points.copy(), geo.platform_points.copy()
    base[4], platform[4] = base[0], platform[0]
    with raises(CoincidentJointsError, ValueError, "legs 0 and 4", "same base joint", "move one"):
        Geometry(base, platform, home=geo.home, shared_joints=shared_joints)


def test_zero_length_leg_names_the_pose(geo: Geometry) -> None:
    # A pose that puts platform joint 0 exactly on base joint 0.
    bad = geo.base_points[0] - geo.platform_points[0]
    poses = Poses([geo.home.position[0], geo.home.position[0] + [0.01, 0.0, 0.0], bad])
    for function in (leg_lengths, leg_lines):
        with raises(ZeroLengthLegError, ValueError, "leg 0", "pose 2", str(bad.tolist()), "move the pose"):
            function(geo, poses)


def test_zero_length_leg_at_home(geo: Geometry) -> None:
    bad = geo.base_points[5] - geo.platform_points[5]
    with raises(ZeroLengthLegError, GeometryError, "leg 5", "pose 0"):
        Geometry(geo.base_points, geo.platform_points, home=Poses(bad))


def test_home_must_be_one_pose(geo: Geometry) -> None:
    with raises(GeometryError, ValueError, "home", "single pose"):
        Geometry(geo.base_points, geo.platform_points, home=Poses(np.tile(geo.home.position, (2, 1))))


@pytest.mark.parametrize("argument", ["base_pair_angle", "platform_pair_angle"])
def test_semi_regular_angle_in_degrees_by_mistake(argument: str) -> None:
    angles = {"base_pair_angle": np.deg2rad(20.0), "platform_pair_angle": np.deg2rad(30.0)}
    angles[argument] = 30.0  # meant 30 degrees
    with raises(GeometryError, ValueError, f"{argument} = 30", "radians"):
        semi_regular(0.5, 0.3, angles["base_pair_angle"], angles["platform_pair_angle"], 0.6)


@pytest.mark.parametrize("argument", ["base_radius", "platform_radius", "height"])
@pytest.mark.parametrize("value", [0.0, -0.5, np.nan])
def test_semi_regular_lengths_must_be_positive(argument: str, value: float) -> None:
    sizes = {"base_radius": 0.5, "platform_radius": 0.3, "height": 0.6}
    sizes[argument] = value
    with raises(GeometryError, ValueError, f"{argument} = {value!r}", "positive length"):
        semi_regular(sizes["base_radius"], sizes["platform_radius"], 0.3, 0.4, sizes["height"])


# --------------------------------------------------------------------------- rigid body


def test_non_symmetric_inertia() -> None:
    inertia = [[1.0, 0.1, 0.0], [0.0, 1.2, 0.0], [0.0, 0.0, 1.5]]
    with raises(InertiaError, ValueError, "not symmetric", "0.1", "I[i][j] must equal I[j][i]"):
        RigidBody(10.0, inertia)


@pytest.mark.parametrize("moments", [[1.0, 1.0, 0.0], [1.0, 1.0, -1.0], [-1.0, -1.0, -1.0]])
def test_inertia_not_positive_definite(moments: list[float]) -> None:
    with raises(InertiaError, ValueError, "not positive definite", "principal moment", "must be positive"):
        RigidBody(10.0, np.diag(moments))


@pytest.mark.parametrize("mass", [-1.0, 0.0, np.nan, np.inf])
def test_mass_must_be_positive_and_finite(mass: float) -> None:
    with raises(InertiaError, ValueError, f"mass = {mass!r} kg", "positive, finite"):
        RigidBody(mass, np.eye(3))
    with raises(InertiaError, ValueError, f"mass = {mass!r} kg"):
        RigidBody.from_principal(mass, [1.0, 1.0, 1.0])


def test_principal_moments_violate_triangle_inequality() -> None:
    with raises(InertiaError, ValueError, "triangle inequality", "[1.0, 1.0, 3.0] kg m^2", "check the units"):
        RigidBody.from_principal(10.0, [1.0, 3.0, 1.0])
    # The same body with its principal axes turned: the check is on the eigenvalues.
    with raises(InertiaError, ValueError, "triangle inequality", "I1 + I2 >= I3"):
        RigidBody.from_principal(10.0, [1.0, 3.0, 1.0], principal_axes_rpy=[0.3, -0.2, 0.1])


def test_triangle_inequality_limit_is_accepted() -> None:
    # A thin flat plate: I1 + I2 = I3 exactly is a real (limiting) body.
    body = RigidBody.from_principal(10.0, [1.0, 2.0, 3.0])
    assert_allclose(body.principal()[0], [1.0, 2.0, 3.0], rtol=1e-12, atol=0.0)


# --------------------------------------------------------------------------- non-finite input


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points(geo: Geometry, bad: float) -> None:
    base = geo.base_points.copy()
    base[2, 1] = bad
    with raises(NonFiniteError, ValueError, "base_points[2, 1]", str(bad), "finite"):
        Geometry(base, geo.platform_points, home=geo.home)
    platform = geo.platform_points.copy()
    platform[5, 0] = bad
    with raises(NonFiniteError, ValueError, "platform_points[5, 0]", "finite"):
        Geometry(geo.base_points, platform, home=geo.home)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_poses(bad: float) -> None:
    with raises(NonFiniteError, ValueError, "position[0, 2]", "finite"):
        Poses([0.0, 0.0, bad])
    with raises(NonFiniteError, ValueError, "position[1, 0]", "finite"):
        Poses([[0.0, 0.0, 1.0], [bad, 0.0, 1.0]])
    rotation = np.eye(3)
    rotation[1, 1] = bad
    with raises(NonFiniteError, ValueError, "rotation[0, 1, 1]", "finite"):
        Poses([0.0, 0.0, 1.0], rotation)


def test_non_finite_body_and_legs() -> None:
    with raises(NonFiniteError, ValueError, "com[1]", "finite"):
        RigidBody(10.0, np.eye(3), [0.0, np.nan, 0.0])
    inertia = np.eye(3)
    inertia[2, 2] = np.inf
    with raises(NonFiniteError, ValueError, "inertia[2, 2]", "finite"):
        RigidBody(10.0, inertia)
    with raises(NonFiniteError, ValueError, "stiffness[3]", "finite"):
        Legs([1e6, 1e6, 1e6, np.nan, 1e6, 1e6], 0.0)


# --------------------------------------------------------------------------- shapes


@pytest.mark.parametrize(
    ("plate", "shape"), [("base_points", (5, 3)), ("base_points", (6, 2)), ("platform_points", (6,))]
)
def test_geometry_point_shapes(geo: Geometry, plate: str, shape: tuple[int, ...]) -> None:
    points = {"base_points": geo.base_points, "platform_points": geo.platform_points}
    points[plate] = np.ones(shape)
    with raises(ShapeError, ValueError, plate, "(6, 3)", str(shape)):
        Geometry(points["base_points"], points["platform_points"], home=geo.home)


@pytest.mark.parametrize(("position", "expected"), [(np.zeros(2), "(n, 3)"), (np.zeros((4, 2)), "(4, 2)")])
def test_poses_position_shape(position: np.ndarray, expected: str) -> None:
    with raises(ShapeError, ValueError, "position", expected):
        Poses(position)


@pytest.mark.parametrize("rotation", [np.eye(2), np.ones(3), np.ones((2, 3, 2))])
def test_poses_rotation_shape(rotation: np.ndarray) -> None:
    with raises(ShapeError, ValueError, "rotation", "(n, 3, 3)"):
        Poses([0.0, 0.0, 1.0], rotation)


def test_poses_count_mismatch() -> None:
    with raises(ShapeError, ValueError, "position has 1 poses but rotation has 2", "one rotation per position"):
        Poses([0.0, 0.0, 1.0], np.stack([np.eye(3), np.eye(3)]))


def test_poses_empty_batch() -> None:
    with raises(ShapeError, ValueError, "empty", "at least one pose"):
        Poses(np.zeros((0, 3)))


@pytest.mark.parametrize("position", [[[0.0, 0.0, 1.0], [0.0, 0.0]], "abc"])
def test_poses_ragged_or_non_numeric_position(position: object) -> None:
    with raises(ShapeError, ValueError, "position"):
        Poses(position)  # type: ignore[arg-type]


@pytest.mark.parametrize(("name", "value"), [("inertia", np.ones(3)), ("inertia", np.eye(2)), ("com", np.zeros(2))])
def test_rigid_body_shapes(name: str, value: np.ndarray) -> None:
    kwargs = {"inertia": np.eye(3), "com": np.zeros(3), name: value}
    with raises(ShapeError, ValueError, name, str(value.shape)):
        RigidBody(10.0, **kwargs)
    with raises(ShapeError, ValueError, "principal_inertia", "(3,)"):
        RigidBody.from_principal(10.0, [1.0, 1.0])


def test_leg_parameter_shapes() -> None:
    with raises(ShapeError, ValueError, "stiffness", "(6,)", "(5,)"):
        Legs([1e6] * 5, 0.0)
    with raises(ShapeError, ValueError, "damping", "(6,)", "(7,)"):
        Legs(1e6, [1.0] * 7)


@pytest.fixture
def one_pose(geo: Geometry, body: RigidBody, legs: Legs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = assemble(geo, body, legs, geo.home)
    return model.K[0], model.D[0], model.N[0]


@pytest.mark.parametrize(
    ("argument", "value", "expected"),
    [
        ("K", np.zeros((2, 6, 6)), "(2, 6, 6)"),
        ("D", np.zeros((5, 5)), "(5, 5)"),
        ("N", np.zeros(6), "(6,)"),
        ("impulse", np.zeros(3), "(3,)"),
        ("times", np.zeros((2, 2)), "1-D"),
        ("times", np.array([0.0, -1.0]), "non-negative"),
        ("points", np.zeros(2), "(2,)"),
        ("points", np.zeros((4, 2)), "(4, 2)"),
    ],
)
def test_impulse_response_shapes(
    one_pose: tuple[np.ndarray, ...], argument: str, value: np.ndarray, expected: str
) -> None:
    K, D, N = one_pose
    kwargs = {"K": K, "D": D, "N": N, "impulse": np.ones(6), "times": np.linspace(0.0, 0.1, 5), "points": np.zeros(3)}
    kwargs[argument] = value
    with raises(ShapeError, ValueError, f"{argument}:", expected):
        impulse_response(**kwargs)


# --------------------------------------------------------------------------- poses


@pytest.mark.parametrize(
    ("rotation", "why"),
    [
        (np.diag([1.0, 1.0, 2.0]), "max |R^T R - I| = 3.00e+00"),
        (np.eye(3) + 1e-6, "max |R^T R - I|"),
        (np.diag([1.0, 1.0, -1.0]), "det = -1.0"),  # a reflection is orthonormal but not a rotation
    ],
)
def test_rotation_that_is_not_a_rotation(rotation: np.ndarray, why: str) -> None:
    poses = np.stack([np.eye(3), rotation])
    with raises(PoseError, ValueError, "rotation[1]", why, "orthonormal", "Poses.from_rpy"):
        Poses(np.zeros((2, 3)), poses)


def test_zero_quaternion() -> None:
    with raises(PoseError, ValueError, "zero norm", "[w, x, y, z]"):
        quaternion_to_matrix([0.0, 0.0, 0.0, 0.0])
    with raises(PoseError, ValueError, "zero norm"):
        Poses.from_quaternion(np.zeros((2, 3)), [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])


def test_unnormalised_quaternion_is_accepted() -> None:
    poses = Poses.from_quaternion([0.0, 0.0, 1.0], [2.0, 0.0, 0.0, 0.0])
    assert_allclose(poses.rotation[0], np.eye(3), rtol=0.0, atol=1e-15)


# --------------------------------------------------------------------------- legs


@pytest.mark.parametrize("value", [-1e6, 0.0])
def test_leg_stiffness_must_be_positive(value: float) -> None:
    stiffness = [1e6, 1e6, value, 1e6, 1e6, 1e6]
    # The message quotes numpy scalars as np.float64(...), so the number is checked on its own.
    with raises(LegParameterError, ValueError, "stiffness[2] = ", repr(value), "N/m", "must be positive"):
        Legs(stiffness, 0.0)


def test_leg_damping_must_not_be_negative() -> None:
    with raises(LegParameterError, ValueError, "damping[4] = ", "-1.0", "N s/m", ">= 0"):
        Legs(1e6, [1.0, 1.0, 1.0, 1.0, -1.0, 1.0])
    with raises(LegParameterError, ValueError, "xi = -0.001 s", ">= 0"):
        Legs.proportional(1e6, -1e-3)


def test_workspace_margin_needs_proportional_legs(geo: Geometry, body: RigidBody) -> None:
    legs = Legs(1e7, [1e4, 1e4, 1e4, 1e4, 1e4, 2e4])
    for function in (workspace_margin, all_overdamped):
        with raises(LegParameterError, ValueError, "delta/k", "duffin_test", "Legs.proportional"):
            function(Platform(geo, body, legs), geo.home)


# --------------------------------------------------------------------------- singular configurations


def _vertical_legs(geo: Geometry) -> Geometry:
    """Every base joint straight under its platform joint: six parallel legs."""
    base = geo.platform_points.copy()
    base[:, 2] = 0.0
    return Geometry(base, geo.platform_points, home=geo.home)


def _legs_through_one_point(geo: Geometry) -> Geometry:
    """Base joints on the lines from the platform joints (at home) through the world
    origin: every leg line passes through the origin, so no leg resists a rotation about it."""
    joints = geo.platform_points + geo.home.position[0]
    return Geometry(-0.8 * joints, geo.platform_points, home=geo.home)


@pytest.mark.parametrize("layout", [_vertical_legs, _legs_through_one_point])
@pytest.mark.parametrize("function", [natural_frequencies, harmonic_screws])
def test_singular_layout_from_matrices(
    geo: Geometry, body: RigidBody, legs: Legs, layout: Callable[[Geometry], Geometry], function: Callable
) -> None:
    singular = layout(geo)
    model = assemble(singular, body, legs, singular.home)
    with raises(SingularConfigurationError, ValueError, "singular at pose 0", "move the pose"):
        function(model.K, model.N)
    with pytest.raises(SingularConfigurationError) as info:
        function(model.K, model.N)
    assert info.value.pose_index == 0
    assert info.value.position == ()  # only matrices were given
    # The escape hatch gives the null screws a frequency of zero.
    mu = natural_frequencies(model.K, model.N, check_singular=False)
    assert_allclose(mu[0, :3], 0.0, rtol=0.0, atol=1e-5 * mu[0, -1])


def test_singular_layout_in_workspace_margin(geo: Geometry, body: RigidBody, legs: Legs) -> None:
    singular = _vertical_legs(geo)
    # Pure translations keep every leg vertical: each pose is singular.
    poses = Poses(singular.home.position + [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.0]])
    for method in ("numpy", "numba"):
        with raises(SingularConfigurationError, ValueError, "singular at pose 0", "[0.0, 0.0, 0.6]"):
            workspace_margin(Platform(singular, body, legs), poses, method=method)


SINGULAR_INDEX = 9


@pytest.fixture
def batch_with_one_singular_pose(geo: Geometry) -> Poses:
    """50 poses near home; pose 9 is the semi-regular hexapod's singularity, the
    platform turned by 90 degrees about the vertical at home height."""
    rng = np.random.default_rng(0)
    position = geo.home.position + rng.uniform(-0.02, 0.02, (50, 3))
    rpy = rng.uniform(-0.1, 0.1, (50, 3))
    position[SINGULAR_INDEX], rpy[SINGULAR_INDEX] = [0.0, 0.0, 0.6], [0.0, 0.0, np.pi / 2]
    return Poses.from_rpy(position, rpy)


def test_singular_pose_index_from_matrices(
    geo: Geometry, body: RigidBody, legs: Legs, batch_with_one_singular_pose: Poses
) -> None:
    model = assemble(geo, body, legs, batch_with_one_singular_pose)
    with pytest.raises(SingularConfigurationError) as info:
        natural_frequencies(model.K, model.N)
    assert info.value.pose_index == SINGULAR_INDEX
    assert f"pose {SINGULAR_INDEX}" in str(info.value)
    # Every other pose is regular.
    others = np.delete(np.arange(50), SINGULAR_INDEX)
    assert np.all(natural_frequencies(model.K[others], model.N[others])[:, 0] > 1.0)


@pytest.mark.parametrize(
    "method",
    [
        "numpy",
        "numba",
    ],
)
def test_workspace_margin_names_the_singular_pose(
    geo: Geometry, body: RigidBody, legs: Legs, batch_with_one_singular_pose: Poses, method: str
) -> None:
    with pytest.raises(SingularConfigurationError) as info:
        workspace_margin(Platform(geo, body, legs), batch_with_one_singular_pose, method=method)
    error = info.value
    assert_allclose(error.position, [0.0, 0.0, 0.6], rtol=0.0, atol=1e-15)
    assert "[0.0, 0.0, 0.6]" in str(error)
    assert error.pose_index == SINGULAR_INDEX
    assert f"pose {SINGULAR_INDEX}" in str(error)


ZERO_LENGTH_INDEX = 10  # not in the numba path's strided subset (every 3rd of 50 poses)


@pytest.fixture
def batch_with_one_zero_length_leg(geo: Geometry) -> Poses:
    """50 poses near home; pose 10 puts platform joint 0 on base joint 0."""
    rng = np.random.default_rng(0)
    position = geo.home.position + rng.uniform(-0.02, 0.02, (50, 3))
    rpy = rng.uniform(-0.1, 0.1, (50, 3))
    position[ZERO_LENGTH_INDEX] = geo.base_points[0] - geo.platform_points[0]
    rpy[ZERO_LENGTH_INDEX] = 0.0
    return Poses.from_rpy(position, rpy)


@pytest.mark.parametrize(
    "method",
    [
        "numpy",
        "numba",
    ],
)
def test_workspace_margin_names_the_zero_length_pose(
    geo: Geometry, body: RigidBody, legs: Legs, batch_with_one_zero_length_leg: Poses, method: str
) -> None:
    with raises(ZeroLengthLegError, ValueError, "leg 0", f"pose {ZERO_LENGTH_INDEX} "):
        workspace_margin(Platform(geo, body, legs), batch_with_one_zero_length_leg, method=method)


@pytest.mark.parametrize(
    "method",
    [
        "numpy",
        "numba",
    ],
)
def test_all_overdamped_rejects_a_zero_length_leg(
    geo: Geometry, body: RigidBody, legs: Legs, batch_with_one_zero_length_leg: Poses, method: str
) -> None:
    with raises(ZeroLengthLegError, ValueError, "leg 0", f"pose {ZERO_LENGTH_INDEX} "):
        all_overdamped(Platform(geo, body, legs.with_xi(0.1)), batch_with_one_zero_length_leg, method=method)


def test_non_positive_definite_spatial_inertia_from_matrices() -> None:
    N = np.stack([np.eye(6), np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])])
    with raises(InertiaError, ValueError, "pose 1", "not positive definite", "check the mass"):
        natural_frequencies(np.stack([np.eye(6)] * 2), N)


# --------------------------------------------------------------------------- contract gaps


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(lambda K, D, N: impulse_response(K, D, N, [np.nan, 0, 0, 0, 0, 0], [0.0, 0.1]), id="impulse"),
        pytest.param(lambda K, D, N: impulse_response(K, D, N, np.ones(6), [0.0, np.nan]), id="times"),
        pytest.param(
            lambda K, D, N: impulse_response(K, D, N, np.ones(6), [0.0, 0.1], points=[0.0, np.inf, 0.0]), id="points"
        ),
        pytest.param(lambda K, D, N: natural_frequencies(np.where(np.eye(6) > 0, np.nan, K), N), id="K"),
    ],
)
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_arguments_of_modal_functions(one_pose: tuple[np.ndarray, ...], call: Callable) -> None:
    with pytest.raises(NonFiniteError):
        call(*one_pose)


def test_unknown_method_names_list_the_valid_ones(
    geo: Geometry, body: RigidBody, legs: Legs, one_pose: tuple[np.ndarray, ...]
) -> None:
    K, D, N = one_pose
    with pytest.raises(ValueError, match="method = 'bogus'.*'auto', 'numba' or 'numpy'"):
        workspace_margin(Platform(geo, body, legs), geo.home, method="bogus")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method = 'bogus'.*'auto', 'modal' or 'state_space'"):
        impulse_response(K, D, N, np.ones(6), [0.0], method="bogus")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="D = xi K.*method='state_space'"):
        impulse_response(K, D + 1e-3 * np.diag(np.arange(6.0)), N, np.ones(6), [0.0], method="modal")


@pytest.mark.parametrize("case", ["workspace_margin", "impulse_response", "modal_needs_proportional"])
def test_method_errors_are_stewart_opt_errors(
    geo: Geometry, body: RigidBody, legs: Legs, one_pose: tuple[np.ndarray, ...], case: str
) -> None:
    K, D, N = one_pose
    with pytest.raises(StewartOptError):
        if case == "workspace_margin":
            workspace_margin(Platform(geo, body, legs), geo.home, method="bogus")  # type: ignore[arg-type]
        elif case == "impulse_response":
            impulse_response(K, D, N, np.ones(6), [0.0], method="bogus")  # type: ignore[arg-type]
        else:
            impulse_response(K, D + 1e-3 * np.diag(np.arange(6.0)), N, np.ones(6), [0.0], method="modal")


# --------------------------------------------------------------------------- scalar arguments


@pytest.mark.parametrize(
    ("value", "expected"),
    [(3, 3.0), (2.5, 2.5), (np.float32(0.5), 0.5), (np.int64(7), 7.0), (np.array(1.25), 1.25), (10**400, np.inf)],
)
def test_real_number_accepts_numbers(value: object, expected: float) -> None:
    number = real_number("x", value, "m", finite=False)
    assert type(number) is float and number == expected


@pytest.mark.parametrize(
    ("value", "got"),
    [
        ("1", "got text"),
        (True, "got a boolean"),
        (np.bool_(False), "got a boolean"),
        (np.array([1.0, 2.0]), "got an array of shape (2,)"),
        ([1.0], "got a list of 1"),
        (None, "got a NoneType"),
    ],
)
def test_real_number_refuses_anything_else(value: object, got: str) -> None:
    with raises(ShapeError, ValueError, f"x = {plain(value)}: expected one number in m", got):  # np.False_ as False
        real_number("x", value, "m")


@pytest.mark.parametrize("value", [np.nan, np.inf, 10**400])
def test_real_number_refuses_non_finite_values(value: object) -> None:
    with raises(NonFiniteError, ValueError, "x = ", "m: must be a finite number"):
        real_number("x", value, "m")


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        pytest.param(lambda: RigidBody("60", np.eye(3)), "mass = '60': expected one number in kg", id="mass-text"),
        pytest.param(lambda: RigidBody(np.array([1, 2]), np.eye(3)), "mass = [1, 2]: expected", id="mass-array"),
        pytest.param(lambda: RigidBody.from_principal(True, [1, 1, 1]), "mass = True", id="mass-bool"),
        pytest.param(lambda: semi_regular("a", 0.3, 0.3, 0.4, 0.6), "base_radius = 'a'", id="semi-regular-radius"),
        pytest.param(lambda: semi_regular(0.5, 0.3, 0.3, "0.4", 0.6), "platform_pair_angle = '0.4'", id="semi-angle"),
        pytest.param(lambda: semi_regular(0.5, 0.3, 0.3, 0.4, [0.6]), "height = [0.6]", id="semi-regular-height"),
        pytest.param(lambda: cubic("1"), "edge = '1': expected one number in m", id="cubic-edge"),
        pytest.param(lambda: Legs.proportional(1e7, "a"), "xi = 'a': expected one number in s", id="xi"),
        pytest.param(lambda: Legs("2e7", 0.0), "stiffness = '2e7': expected one number in N/m", id="stiffness-text"),
        pytest.param(lambda: Legs(1e7, True), "damping = True", id="damping-bool"),
        pytest.param(lambda: Limits(base_joint_max_angle="a"), "base_joint_max_angle = 'a'", id="joint-angle"),
        pytest.param(lambda: Geometry([["1", 0, 0]] * 6, np.ones((6, 3))), "base_points", id="points-text"),
        pytest.param(lambda: Legs([True] * 6, 0.0), "stiffness: expected numbers", id="stiffness-booleans"),
        pytest.param(lambda: Poses(["0", "0", "1"]), "position: expected numbers", id="position-text"),
        pytest.param(lambda: Poses.from_rpy(["0", "0", "1"], [0, 0, 0]), "position", id="from-rpy-text"),
        pytest.param(lambda: RigidBody.from_principal(1.0, [1, 1, 1], com=["a", 0, 0]), "com", id="com-text"),
    ],
)
def test_numbers_must_be_numbers(make: Callable[[], object], expected: str) -> None:
    with raises(ShapeError, ValueError, expected):
        make()


def test_huge_integer_mass_is_an_inertia_error() -> None:
    with raises(InertiaError, ValueError, "mass = inf kg", "positive, finite"):
        RigidBody(10**400, np.eye(3))
    assert RigidBody(10**11, np.eye(3)).mass == 1e11
    with raises(InertiaError, ValueError, "mass = 1e+20 kg", "check the units"):
        RigidBody(10**20, np.eye(3))


def test_absurd_leg_stiffness_and_damping() -> None:
    with raises(LegParameterError, ValueError, "stiffness[0] = 1e+308 N/m", "below 1e+15 N/m", "check the units"):
        Legs(1e308, 0.0)
    with raises(LegParameterError, ValueError, "damping[3] = 1000000000000000.0 N s/m", "below 1e+15 N s/m"):
        Legs(1e7, [0.0, 0.0, 0.0, MAX_LEG_DAMPING, 0.0, 0.0])
    with raises(LegParameterError, ValueError, "xi = 1e+300 s", "give xi in seconds"):
        Legs.proportional(1e7, 1e300)
    assert Legs(0.999 * MAX_LEG_STIFFNESS, 0.0).stiffness[0] == 0.999 * MAX_LEG_STIFFNESS


def test_legs_xi_uses_the_proportional_tolerance_of_the_modal_functions() -> None:
    from stewart_opt.model._matrices import PROPORTIONAL_RTOL

    assert PROPORTIONAL_RTOL == 1e-9
    k = np.array([1e7, 2e7, 1.5e7, 1e7, 1e7, 1e7])
    # ratios equal to ~2e-10 (damping rounded to 11 digits): proportional at 1e-9, not at 1e-12
    delta = np.array([float(f"{v:.10e}") for v in 4.5e-3 * k * (1 + 3e-11 * np.arange(6))])
    assert Legs(k, delta).xi is not None
    assert Legs(k, 4.5e-3 * k * (1 + 1e-8 * np.arange(6))).xi is None


# Wrong answers the API used to give silently: each is now a specific error (or the right answer).


@pytest.fixture(scope="module")
def model_at_home():
    from stewart_opt.examples import example_problem

    p = example_problem()
    m = p.platform.assemble(p.pose)
    return p, m.K[0], m.N[0]


@pytest.mark.parametrize(
    ("xi", "error", "needle"),
    [
        (-0.0045, LegParameterError, "negative"),  # unstable: eigenvalues with positive real part
        (float("nan"), NonFiniteError, "finite"),
        (float("inf"), NonFiniteError, "finite"),
        ([0.1, 0.2], ShapeError, "one per pose"),
        ("0.1", OptionError, "seconds"),
    ],
)
def test_overdamping_margin_refuses_a_bad_ratio(model_at_home, xi, error, needle):
    _, K, N = model_at_home
    with pytest.raises(error, match=needle):
        so.analysis.overdamping_margin(K, N, xi)


def test_overdamping_margin_takes_one_ratio_per_pose(model_at_home):
    _, K, N = model_at_home
    batch_K, batch_N = np.stack([K, K]), np.stack([N, N])
    both = so.analysis.overdamping_margin(batch_K, batch_N, [0.01, 0.02])
    assert_allclose(both, [so.analysis.overdamping_margin(K, N, x) for x in (0.01, 0.02)], rtol=1e-14)


def test_non_symmetric_matrices_are_refused(model_at_home):
    _, K, N = model_at_home
    bent = K.copy()
    bent[0, 1] += 1e-3 * np.abs(K).max()
    for call in (
        lambda: so.analysis.natural_frequencies(bent, N),
        lambda: so.analysis.natural_frequencies(K, bent / np.abs(K).max() + N),
        lambda: so.duffin_test(bent, 0.01 * K, N),
        lambda: so.duffin_test(K, 0.01 * bent, N),
        lambda: so.analysis.eigenstiffnesses(bent),
    ):
        with pytest.raises(ShapeError, match="not symmetric"):
            call()
    # rounding-level asymmetry is accepted, in double precision and in single
    so.analysis.natural_frequencies(K + 1e-12 * np.abs(K).max() * np.triu(np.ones((6, 6)), 1), N)
    lines = np.random.default_rng(0).normal(size=(6, 6)).astype(np.float32)
    K32 = (lines.T * np.float32(2e7)) @ lines  # a K built in float32
    assert so.analysis.natural_frequencies(K32, N).shape == (6,)


def test_per_leg_damping_refuses_a_negative_ratio_or_stiffness(model_at_home):
    p, _, _ = model_at_home
    with pytest.raises(LegParameterError, match="negative"):
        so.analysis.per_leg_damping(p.legs.stiffness, -1)
    with pytest.raises(LegParameterError, match="positive"):
        so.analysis.per_leg_damping(-p.legs.stiffness, 0.01)
    assert_allclose(so.analysis.per_leg_damping(2e7, 0.01), np.full(6, 2e5), rtol=1e-15)


def test_a_huge_quaternion_is_the_rotation_it_names():
    huge = Poses.from_quaternion([0.0, 0.0, 0.0], [1e300, 1e300, 0.0, 0.0])
    tiny = Poses.from_quaternion([0.0, 0.0, 0.0], [1e-300, 1e-300, 0.0, 0.0])
    unit = Poses.from_quaternion([0.0, 0.0, 0.0], [np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])  # 90 deg about x
    assert_allclose(huge.rotation, unit.rotation, rtol=0, atol=1e-15)
    assert_allclose(tiny.rotation, unit.rotation, rtol=0, atol=1e-15)
    with pytest.raises(NonFiniteError):
        Poses.from_quaternion([0.0, 0.0, 0.0], [np.inf, 0.0, 0.0, 0.0])


def test_float32_rotations_are_accepted_and_made_orthonormal():
    R = Poses.from_rpy([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]).rotation[0]
    p32 = Poses(np.zeros(3, np.float32), R.astype(np.float32))
    assert_allclose(p32.rotation[0], R, rtol=0, atol=1e-7)
    assert_allclose(p32.rotation[0].T @ p32.rotation[0], np.eye(3), rtol=0, atol=1e-14)
    with pytest.raises(PoseError):  # a float32 matrix that is no rotation is still refused
        Poses(np.zeros(3), (1.01 * R).astype(np.float32))


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda K, N: so.analysis.natural_frequencies(np.eye(6, dtype=bool), N), "booleans"),
        (lambda K, N: so.analysis.natural_frequencies(K.astype(str), N), "text"),
        (lambda K, N: so.analysis.natural_frequencies(K + 1j, N), "complex numbers"),
        (lambda K, N: so.analysis.harmonic_screws(K + np.triu(K, 1) * 0.01, N), "not symmetric"),
        (lambda K, N: so.analysis.damped_spectrum(K, np.triu(K, 1) * 1e-3, N), "not symmetric"),
        (lambda K, N: so.Poses([0.0, 0.0, 0.45 + 1j]), "complex numbers"),
    ],
)
def test_matrices_of_the_wrong_kind_are_refused(make, words):
    from stewart_opt.examples import example_platform

    ex = example_platform(samples=1, seed=0)
    m = so.assemble(ex.geometry, ex.body, ex.legs, ex.geometry.home)
    with pytest.raises(ShapeError, match=words):
        make(m.K[0], m.N[0])


def _wrong_types():
    p = so.load_problem(Path(__file__).resolve().parents[1] / "problems" / "precision-positioner.toml")
    m = so.assemble(p.geometry, p.body, p.legs, p.geometry.home)
    return {
        "a pose given as text": lambda: so.analyze_pose(p.platform, "home"),
        "a workspace given as a dict": lambda: so.analyze_workspace(p.platform, {"samples": 5}),
        "poses where a workspace goes": lambda: so.analyze_workspace(p.platform, p.geometry.home),
        "limits given as text": lambda: so.analyze_workspace(p.platform, p.require_workspace(), "x"),
        "legs given as a dict": lambda: so.assemble(p.geometry, p.body, {"stiffness": 1e7}, p.geometry.home),
        "a path given as a number": lambda: so.load_problem(123),
        "a problem given as a dict": lambda: so.optimize({"a": 1}),
        "fractional iterations": lambda: so.analysis.duffin_test(m.K, m.D, m.N, iterations=2.5),
        "no iterations": lambda: so.analysis.duffin_test(m.K, m.D, m.N, iterations=0),
        "a negative tolerance": lambda: so.analysis.eigenstiffnesses(m.K, rtol=-1.0),
        "a negative ratio": lambda: so.analysis.damping_ratios(np.ones(6), -1.0),
    }


@pytest.mark.parametrize("case", list(_wrong_types()))
def test_wrong_types_and_values_are_one_clear_error(case):
    with pytest.raises(so.errors.StewartOptError) as info:
        _wrong_types()[case]()
    assert "\n" not in str(info.value) and "give" in str(info.value)
