"""The compiled path of Duffin's least damping factor gives the numpy path's numbers, on every model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import Criterion
from stewart_opt.analysis import _duffin_kernel as kernel
from stewart_opt.analysis._duffin import first_scale_at_or_above, scales_and_nu, workspace_max_scale

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")

STRUTS = so.StrutInertia(
    cylinder_mass=3.0, cylinder_com=0.12, cylinder_inertia=0.02, rod_mass=1.5, rod_com=0.15, rod_inertia=0.01
)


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
        if draw(st.booleans()):
            actuator = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, V0, 1.3 * V0, 0.45, draw(st.floats(5e8, 2e9)))
        else:
            actuator = so.model.PneumaticActuator(2e-2, 1e-2, 0.4, V0, V0, 0.45, 1.4, 6e5, 4e5)
    if draw(st.booleans()):
        friction = so.model.JointFriction(rng.uniform(0, 40, 6), rng.uniform(0, 40, 6))
    if draw(st.booleans()):
        load = so.model.StaticLoad(
            gravity=[0, 0, -9.81], force=rng.normal(scale=200, size=3), force_point=rng.normal(scale=0.1, size=3)
        )
    struts = STRUTS if draw(st.booleans()) else None
    extensions = so.ModelExtensions(actuator=actuator, friction=friction, load=load)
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


@pytest.mark.parametrize("model", ["unequal", "friction", "load", "struts", "hydraulic"])
def test_criterion_takes_the_compiled_path_with_the_same_answer(model, asymmetric):
    geometry, body, legs, poses = asymmetric
    unequal = so.Legs(legs.stiffness, legs.damping * np.linspace(0.7, 1.3, 6))
    extensions = {
        "unequal": None,
        "friction": so.ModelExtensions(friction=so.model.JointFriction(20.0, 10.0)),
        "load": so.ModelExtensions(load=so.model.StaticLoad(force=[50.0, 0.0, -300.0], force_point=[0.1, 0, 0])),
        "struts": None,
        "hydraulic": so.ModelExtensions(actuator=so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.45, 1.5e9)),
    }[model]
    platform = so.Platform(geometry, body, unequal, STRUTS if model == "struts" else None, extensions)
    criterion = Criterion(platform)
    assert criterion.name == "Duffin"
    fast, slow = criterion.evaluate(poses), criterion.evaluate(poses, method="numpy")
    assert fast.worst_index == slow.worst_index and fast.damping_scale == slow.damping_scale
    assert fast.margin == slow.margin and fast.evaluations < slow.evaluations == len(poses)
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
    assert result.damping_scale == np.inf and result.evaluations == len(poses)
