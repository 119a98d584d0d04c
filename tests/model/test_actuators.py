"""Actuator models: oil and air columns and ball screws as springs that depend on the leg length."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so

CYL = dict(
    cap_area=np.pi * 0.05**2,
    rod_area=np.pi * (0.05**2 - 0.025**2),
    travel=0.4,
    cap_dead_volume=2e-4,
    rod_dead_volume=2e-4,
    retracted_length=0.6,
)


def test_hydraulic_stiffness_is_minus_the_force_gradient():
    act = so.model.HydraulicActuator(bulk_modulus=1.5e9, **CYL)
    for L in (0.62, 0.8, 0.97):
        x0 = L - CYL["retracted_length"]

        def force(x, x0=x0):  # closed chambers, dp = -beta dV / V
            V1 = CYL["cap_dead_volume"] + CYL["cap_area"] * x
            V2 = CYL["rod_dead_volume"] + CYL["rod_area"] * (CYL["travel"] - x)
            V1r = CYL["cap_dead_volume"] + CYL["cap_area"] * x0
            V2r = CYL["rod_dead_volume"] + CYL["rod_area"] * (CYL["travel"] - x0)
            p1 = -1.5e9 * np.log(V1 / V1r)
            p2 = -1.5e9 * np.log(V2 / V2r)
            return p1 * CYL["cap_area"] - p2 * CYL["rod_area"]

        h = 1e-7
        k_fd = -(force(x0 + h) - force(x0 - h)) / (2 * h)
        assert_allclose(act.stiffness(L), k_fd, rtol=1e-6)


def test_pneumatic_stiffness_is_minus_the_force_gradient():
    act = so.model.PneumaticActuator(polytropic_index=1.4, cap_pressure=6e5, rod_pressure=4e5, **CYL)
    L = 0.75
    x0 = L - CYL["retracted_length"]

    def force(x):  # p V^n constant in each chamber
        V1 = CYL["cap_dead_volume"] + CYL["cap_area"] * x
        V2 = CYL["rod_dead_volume"] + CYL["rod_area"] * (CYL["travel"] - x)
        V1r = CYL["cap_dead_volume"] + CYL["cap_area"] * x0
        V2r = CYL["rod_dead_volume"] + CYL["rod_area"] * (CYL["travel"] - x0)
        return 6e5 * (V1r / V1) ** 1.4 * CYL["cap_area"] - 4e5 * (V2r / V2) ** 1.4 * CYL["rod_area"]

    h = 1e-7
    assert_allclose(act.stiffness(L), -(force(x0 + h) - force(x0 - h)) / (2 * h), rtol=1e-6)
    hydraulic = so.model.HydraulicActuator(bulk_modulus=1.5e9, **CYL)
    assert act.stiffness(L) < 1e-3 * hydraulic.stiffness(L)  # air is far more compliant


def test_large_dead_volumes_give_the_papers_constant_spring():
    big = dict(CYL, cap_dead_volume=10.0, rod_dead_volume=10.0)  # m^3, against 3e-3 m^3 swept
    act = so.model.HydraulicActuator(bulk_modulus=1.5e9, **big)
    k = act.stiffness(np.linspace(0.6, 1.0, 50))
    assert np.ptp(k) / k.mean() < 1e-3
    assert_allclose(k.mean(), 1.5e9 * (CYL["cap_area"] ** 2 + CYL["rod_area"] ** 2) / 10.0, rtol=1e-3)


def test_pose_dependent_stiffness_in_the_model(example):
    """k(L) per pose gives K_p; fixed dampers are then not proportional: Duffin decides."""
    g, body = example.geometry, example.body
    act = so.model.HydraulicActuator(bulk_modulus=1.5e9, **dict(CYL, retracted_length=0.42, travel=0.22))
    poses = example.workspace[:20]
    lines = so.model.leg_lines(g, poses)
    k = act.stiffness(so.model.leg_lengths(g, poses))  # (P, 6)
    K = so.model.stiffness_matrix(lines, k)
    assert_allclose(K[3], so.model.stiffness_matrix(lines[3:4], k[3])[0], rtol=1e-14)
    D = so.model.damping_matrix(lines, 1e5)
    assert so.analysis.proportional_xi(K, D) is None
    m = so.assemble(g, body, example.legs, poses)
    result = so.duffin_test(K, D, m.N)
    assert result.overdamped.shape == (20,)


def test_bad_actuator_input():
    with pytest.raises(so.errors.LegParameterError, match="outside the cylinder's travel"):
        so.model.HydraulicActuator(bulk_modulus=1.5e9, **CYL).stiffness(1.2)
    with pytest.raises(so.errors.LegParameterError, match="cap_area"):
        so.model.HydraulicActuator(bulk_modulus=1.5e9, **dict(CYL, cap_area=-1.0))
    with pytest.raises(so.errors.LegParameterError, match="polytropic_index"):
        so.model.PneumaticActuator(polytropic_index=3.0, cap_pressure=6e5, rod_pressure=4e5, **CYL)


#: A ball-screw leg of an electric motion base: a 63 mm screw (55 mm root) of 20 mm lead.
SCREW = dict(
    lead=0.020,
    screw_diameter=0.055,
    free_length=0.15,
    travel=1.15,
    retracted_length=2.131,
    nut_stiffness=2.0e9,
    bearing_stiffness=1.5e9,
    drive_stiffness=2.0e4,
)


def test_ball_screw_stiffness_is_its_springs_in_series():
    act = so.model.ElectromechanicalActuator(**SCREW)
    E, G, d, lead = 206e9, 206e9 / 2.6, SCREW["screw_diameter"], SCREW["lead"]
    A, J = np.pi * d**2 / 4, np.pi * d**4 / 32
    for x in (0.0, 0.3, 0.8, 1.15):
        shaft = SCREW["free_length"] + x  # m of shaft between the fixed bearing and the nut
        springs = [
            E * A / shaft,  # the shaft in tension or compression
            SCREW["nut_stiffness"],
            SCREW["bearing_stiffness"],
            SCREW["drive_stiffness"] * (2 * np.pi / lead) ** 2,  # the servo, seen through the lead
            G * J / shaft * (2 * np.pi / lead) ** 2,  # the shaft's twist between nut and motor
        ]
        k = 1.0 / sum(1.0 / s for s in springs)
        assert_allclose(act.stiffness(SCREW["retracted_length"] + x), k, rtol=1e-12)
    k = act.stiffness(SCREW["retracted_length"] + np.linspace(0.0, SCREW["travel"], 9))
    assert np.all(np.diff(k) < 0) and 1e8 < k[-1] < k[0] < 1e9  # N/m: softest fully extended


def test_every_model_is_an_actuator_with_its_travel():
    models = [
        so.model.HydraulicActuator(bulk_modulus=1.5e9, **CYL),
        so.model.PneumaticActuator(polytropic_index=1.4, cap_pressure=6e5, rod_pressure=4e5, **CYL),
        so.model.ElectromechanicalActuator(**SCREW),
    ]
    for act in models:
        assert isinstance(act, so.model.Actuator)
        law = act.stiffness_law()
        assert (law.retracted_length, law.travel) == (act.retracted_length, act.travel)
        L = act.retracted_length + act.travel * np.array([[0.1, 0.5], [0.7, 0.9]])
        inside, k = so.model.StiffnessLaw.evaluate(L, law.constants)
        assert inside.all() and np.array_equal(act.stiffness(L), k)
        assert act.stiffness(L).shape == (2, 2)
        with pytest.raises(so.errors.LegParameterError, match="travel"):
            act.stiffness(act.retracted_length + 1.01 * act.travel)
    assert so.ModelExtensions(actuator=models[2]).describe() == ["electromechanical actuators"]


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("lead", 20.0, r"lead = 20.0 m per revolution: beyond 0.2 .*give m per revolution \(10 mm = 0.01\)"),
        ("screw_diameter", 55.0, r"screw_diameter = 55.0 m: beyond 1 m.*\(32 mm = 0.032\)"),
        ("nut_stiffness", 2000.0, r"nut_stiffness = 2000.0 N/m: below 100000 N/m.*\(1000 N/um = 1e9\)"),
        ("bearing_stiffness", -1.0, "bearing_stiffness = -1.0 N/m: must be positive"),
        ("drive_stiffness", 0.0, "drive_stiffness = 0.0 N m/rad: must be positive"),
        ("youngs_modulus", 206.0, r"youngs_modulus = 206.0 Pa: below 1e\+09 Pa.*\(206 GPa = 206e9\)"),
        ("free_length", -0.1, "free_length = -0.1 m: must be >= 0"),
        ("travel", 1150.0, "travel = 1150.0 m: beyond 100 m, which no real ball-screw actuator has"),
    ],
)
def test_bad_ball_screw_input_names_the_key_the_value_and_the_fix(key, value, match):
    with pytest.raises(so.errors.LegParameterError, match=match):
        so.model.ElectromechanicalActuator(**dict(SCREW, **{key: value}))


# ------------------------------------------------------------------- rated pressure


def test_a_rated_cylinder_pushes_p_times_the_bore_and_pulls_p_times_the_annulus():
    act = so.model.HydraulicActuator(bulk_modulus=1.5e9, rated_pressure=1.6e7, **CYL)
    push, pull = act.force_limits()
    assert_allclose(push, 1.6e7 * CYL["cap_area"], rtol=1e-15)
    assert_allclose(pull, 1.6e7 * CYL["rod_area"], rtol=1e-15)
    assert so.model.HydraulicActuator(bulk_modulus=1.5e9, **CYL).force_limits() is None  # no rating: no limit
    assert (
        so.model.PneumaticActuator(polytropic_index=1.4, cap_pressure=6e5, rod_pressure=4e5, **CYL).force_limits()
        is None
    )


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (0.0, r"rated_pressure = 0.0 Pa: must be positive .*1.6e7 for 160 bar"),
        (-1.6e7, r"rated_pressure = -16000000.0 Pa: must be positive"),
        (160.0, r"rated_pressure = 160.0 Pa: below 100000 Pa .*give it in Pa \(160 bar = 1.6e\+07"),
        (16.0, r"rated_pressure = 16.0 Pa: .*16 MPa = 1.6e\+07"),
        (1.6e10, r"rated_pressure = 16000000000.0 Pa: beyond 1e\+09 Pa"),
    ],
)
def test_a_rated_pressure_out_of_range_names_the_key_the_value_and_the_unit(value, match):
    with pytest.raises(so.errors.LegParameterError, match=match):
        so.model.HydraulicActuator(bulk_modulus=1.5e9, rated_pressure=value, **CYL)
