"""Velocities and accelerations in a trajectory CSV and in waypoints: read in their units, checked
against the positions (finite differences of a closed-form path), refused with the line and fix."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import ProblemFileError, StewartOptWarning
from stewart_opt.examples import example_path
from stewart_opt.problem import load_problem

EXAMPLE = example_path().read_text()
W = 2 * np.pi * 0.5  # rad/s
TIMES = np.linspace(0.0, 2.0, 21)


def _without(section: str, text: str = EXAMPLE) -> str:
    i = text.index(f"[{section}]")
    j = text.find("\n[", i + 3)
    return text[:i] + (text[j + 1 :] if j >= 0 else "")


def closed_form(t: np.ndarray) -> dict[str, np.ndarray]:
    """Surge 20 mm and yaw 5 deg at 0.5 Hz about the example's home height 0.5 m: the path, its
    velocity (mm/s), yaw rate (deg/s) and acceleration (mm/s^2), exactly."""
    yaw = 5.0 * np.sin(W * t)
    return {
        "x_mm": 20.0 * np.sin(W * t),
        "v_mm": 20.0 * W * np.cos(W * t),
        "a_mm": -20.0 * W**2 * np.sin(W * t),
        "yaw_deg": yaw,
        "w_deg": 5.0 * W * np.cos(W * t),
    }


def csv_text(scale_v: float = 1.0, unit_v: str = "mm/s", accelerations: bool = True) -> str:
    f = closed_form(TIMES)
    head = (
        "time (s),x (mm),y (mm),z (mm),roll (deg),pitch (deg),yaw (deg),vx (%s),vy (%s),vz (%s),wx (deg/s),wy (deg/s),wz (deg/s)"
        % ((unit_v,) * 3)
    )
    head += ",ax (mm/s^2),ay (mm/s^2),az (mm/s^2)" if accelerations else ""
    rows = [head]
    for i, t in enumerate(TIMES):
        row = [t, f["x_mm"][i], 0, 500, 0, 0, f["yaw_deg"][i], scale_v * f["v_mm"][i], 0, 0, 0, 0, f["w_deg"][i]]
        row += [f["a_mm"][i], 0, 0] if accelerations else []
        rows.append(",".join(f"{x:.10g}" for x in row))
    return "\n".join(rows) + "\n"


def write(tmp_path, text: str, extra: str = "") -> str:
    (tmp_path / "path.csv").write_text(text)
    path = tmp_path / "t.toml"
    path.write_text(_without("workspace") + f'\n[workspace]\ntrajectory = "path.csv"\n{extra}')
    return str(path)


def test_csv_rates_are_read_in_their_units_and_taken_at_the_rows(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", StewartOptWarning)
        motion = load_problem(write(tmp_path, csv_text())).require_workspace().motion
    assert motion is not None and motion.waypoint_rates is not None
    f = closed_form(TIMES)
    omega = motion.twist[:, :3]
    assert_allclose(omega[:, 2], np.deg2rad(f["w_deg"]), rtol=0, atol=1e-9)
    p_dot = motion.twist[:, 3:] + np.cross(omega, motion.poses.position)
    assert_allclose(p_dot[:, 0], 1e-3 * f["v_mm"], rtol=0, atol=1e-9)
    p_ddot = motion.acceleration[:, 3:] + np.cross(motion.acceleration[:, :3], motion.poses.position)
    p_ddot += np.cross(omega, p_dot)
    assert_allclose(p_ddot[:, 0], 1e-3 * f["a_mm"], rtol=0, atol=1e-9)
    # between the rows the path follows the closed form closer than the splines through the positions
    step = load_problem(write(tmp_path, csv_text(), "trajectory_step = 0.01\n")).require_workspace().motion
    plain = so.model.motion_along(TIMES, motion.poses, 0.01)
    exact = 1e-3 * closed_form(step.times)["v_mm"]
    v_given = step.twist[:, 3] + np.cross(step.twist[:, :3], step.poses.position)[:, 0]
    v_plain = plain.twist[:, 3] + np.cross(plain.twist[:, :3], plain.poses.position)[:, 0]
    assert np.abs(v_given - exact).max() < 0.1 * np.abs(v_plain - exact).max()
    # a knock while moving resamples the same Hermite path
    problem = load_problem(write(tmp_path, csv_text()))
    knock = so.analysis.simulate(problem.platform, motion, knock_time=0.5, duration=0.05)
    assert knock.knock_time_s == 0.5 and np.isfinite(knock.difference)
    resampled = motion.resample(TIMES[3:6])
    assert_allclose(resampled.twist, motion.twist[3:6], rtol=0, atol=1e-12)


def inline(skip: int | None = None, also: str = "", after: str = "") -> str:
    """The closed-form path as inline waypoints with velocity and angular_velocity_deg (one left
    out at waypoint ``skip``; ``also`` added to every waypoint, ``after`` after the list)."""
    f = closed_form(TIMES)
    items = []
    for i, t in enumerate(TIMES):
        w = "" if i == skip else f", angular_velocity_deg = [0.0, 0.0, {f['w_deg'][i]:.9f}]"
        items.append(
            f"  {{ time = {t:.3f}, position = [{1e-3 * f['x_mm'][i]:.9f}, 0.0, 0.5], rpy_deg = [0.0, 0.0, "
            f"{f['yaw_deg'][i]:.9f}], velocity = [{1e-3 * f['v_mm'][i]:.9f}, 0.0, 0.0]{w}{also} }},"
        )
    return _without("workspace") + "\n[workspace]\ntrajectory = [\n" + "\n".join(items) + f"\n]\n{after}"


def test_waypoint_rates_inline_with_degrees(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text(inline())
    motion = load_problem(path).require_workspace().motion
    assert_allclose(motion.twist[:, 2], np.deg2rad(closed_form(TIMES)["w_deg"]), rtol=0, atol=1e-9)
    bad = {
        inline(skip=3): r"trajectory\[3\]\]: has no angular_velocity",
        inline(after="dynamics = false\n"): "dynamics",
        inline(also=", angular_velocity = [0.0, 0.0, 0.1]"): "both given",
    }
    for changed, match in bad.items():
        path.write_text(changed)
        with pytest.raises(ProblemFileError, match=match):
            load_problem(path)


def test_rates_far_from_the_positions_are_refused_naming_the_line_and_the_unit(tmp_path, capsys):
    # mm/s written as m/s: a thousand times the positions' velocity
    path = write(tmp_path, csv_text(unit_v="m/s"))
    with pytest.raises(
        ProblemFileError,
        match=r"path.csv', line \d+: velocity: \[.*\] m/s differs .*check its unit \(columns vx, vy, vz\)",
    ):
        load_problem(path)
    assert main(["analyze", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "velocity" in err and "Traceback" not in err
    # 30 % off: not a wrong unit, but worth a warning
    with pytest.warns(StewartOptWarning, match="velocity .* differs"):
        load_problem(write(tmp_path, csv_text(scale_v=1.3)))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t: t.replace(",vz (mm/s)", "").replace(",0,0,0,0,", ",0,0,0,", 1), "missing column"),
        (lambda t: t.replace("wx (deg/s)", "wx (rpm)"), "is in 'rpm'"),
        (lambda t: t.replace("vx (mm/s)", "vx"), "no unit"),
    ],
)
def test_bad_rate_columns_are_named(tmp_path, change, match):
    with pytest.raises(ProblemFileError, match=match):
        load_problem(write(tmp_path, change(csv_text(accelerations=False))))
