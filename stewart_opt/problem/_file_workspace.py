"""The ``[pose]`` and ``[workspace]`` sections: a pose, ranges, a pose list or a trajectory."""

from __future__ import annotations

import dataclasses
import functools
import warnings

import numpy as np

from ..errors import StewartOptError, StewartOptWarning
from ..model import (
    MAX_SAMPLES,
    RATE_GROSS,
    RATE_WARNING,
    SAMPLERS,
    Geometry,
    Poses,
    WaypointRates,
    Workspace,
    below_base,
    interpolate_trajectory,
    motion_along,
    rate_disagreement,
)
from ._csv import RATE_COLUMNS
from ._file_section import _orientation, _Section, _toml

_POSE = {"position", "rpy_deg", "rotation_matrix"}


_RANGES = ("x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg")
#: Keys of a trajectory's motion: the analysis of the moving platform and the wrench it carries.
_MOTION = ("dynamics", "trajectory_force", "trajectory_force_point", "trajectory_moment")
_WORKSPACE = {*_RANGES, "sampler", "samples", "seed", "poses", "corners", "trajectory", "trajectory_step", *_MOTION}
#: A waypoint's optional rates (world axes): the key, its unit, the factor to SI, the rate it gives.
_RATES = (
    ("velocity", "m/s", 1.0, "velocity"),
    ("angular_velocity", "rad/s", 1.0, "angular_velocity"),
    ("angular_velocity_deg", "deg/s", np.pi / 180, "angular_velocity"),
    ("acceleration", "m/s^2", 1.0, "acceleration"),
    ("angular_acceleration", "rad/s^2", 1.0, "angular_acceleration"),
    ("angular_acceleration_deg", "deg/s^2", np.pi / 180, "angular_acceleration"),
)
_WAYPOINT = {"time", "position", "rpy_deg", "rotation_matrix", "quaternion", "force", *(r[0] for r in _RATES)}
#: The keys of a waypoint that are not its pose.
_NOT_POSE = ("time", "force", *(r[0] for r in _RATES))


#: The most poses a ``[[workspace.poses]]`` list may hold (each is a table read one by one).
MAX_LISTED_POSES = 100_000


def _pose(s: _Section, geometry: Geometry, *, check_base: bool = True) -> Poses:
    """A pose: position and orientation default to the home pose's. ``check_base=False`` leaves
    the check that it has not passed through the base to the caller (a list checks all at once)."""
    s.check_keys(_POSE)
    position = s.array("position", (3,), "m (world frame)", default=geometry.home.position[0])
    R = _orientation(s, "rpy_deg", "rotation_matrix", default=geometry.home.rotation[0])
    pose: Poses = s.build(None, lambda: Poses(position, R))
    if check_base:
        _check_above_base(s, "position", geometry, pose)
    return pose


def _check_above_base(s: _Section, key: str, geometry: Geometry, pose: Poses) -> None:
    """Refuse a pose given in the file whose platform has passed through the base."""
    through = below_base(geometry, pose)
    if through is not None:
        shown = s.data.get(key, pose.position[0].tolist())
        raise s.error(key, f"= {_toml(shown)}: {through[1]}: {through[2]}")


def _check_listed_above_base(sections: list[_Section], geometry: Geometry, poses: Poses) -> None:
    """:func:`_check_above_base` for listed poses, in one batch (a trajectory may list 100,000)."""
    through = below_base(geometry, poses)
    if through is not None:
        _check_above_base(sections[through[0]], "position", geometry, poses[through[0]])


def _trajectory(s: _Section, geometry: Geometry, rows: tuple[str, list[int]] | None = None) -> Workspace:
    """``trajectory`` waypoints (a list of tables, or the CSV read into one, ``rows`` its name
    and each waypoint's line), interpolated."""
    extra = [k for k in (*_RANGES, "sampler", "samples", "corners", "poses") if s.has(k)]
    if extra:
        raise s.error("trajectory", f"and {', '.join(extra)} are both given: give a trajectory, ranges or poses")
    items = s.data["trajectory"]
    if not isinstance(items, list) or not items:
        raise s.error(
            "trajectory",
            "must be a CSV file name or a non-empty array of waypoints "
            "{ time = 0.0, position = [...], rpy_deg = [...] }",
        )
    if len(items) > MAX_LISTED_POSES:
        raise s.error("trajectory", f"lists {len(items):,} waypoints: give at most {MAX_LISTED_POSES:,}")
    times, positions, rotations, sections, forces = [], [], [], [], []
    given: list[dict[str, tuple[str, np.ndarray]]] = [{} for _ in items]
    for n, item in enumerate(items):
        label = None if rows is None else f"[workspace] trajectory = {rows[0]!r}, line {rows[1][n]}:"
        t = _Section(item, f"workspace.trajectory[{n}]", s.source, label)
        t.check_keys(_WAYPOINT)
        times.append(t.number("time", "s"))
        if t.has("quaternion") and (t.has("rpy_deg") or t.has("rotation_matrix")):
            raise t.error("quaternion", "and another orientation are both given: give one")
        if t.has("quaternion"):
            q = t.array("quaternion", (4,), "(w, x, y, z)")
            position = t.array("position", (3,), "m (world frame)", default=geometry.home.position[0])
            pose: Poses = t.build("quaternion", functools.partial(Poses.from_quaternion, position, q))
        else:
            rest = _Section({k: v for k, v in item.items() if k not in _NOT_POSE}, t.name, s.source, label)
            pose = _pose(rest, geometry, check_base=False)
        if t.has("force"):
            forces.append(t.array("force", (3,), "N (world frame)"))
        for key, unit, factor, rate in _RATES:
            if t.has(key):
                if rate in given[n]:
                    raise t.error(key, f"and another {rate.replace('_', ' ')} are both given: give one")
                given[n][rate] = (key, factor * t.array(key, (3,), f"{unit} (world frame)"))
        sections.append(t)
        positions.append(pose.position[0])
        rotations.append(pose.rotation[0])
    step = s.number("trajectory_step", "s", positive=True) if s.has("trajectory_step") else None
    waypoints = s.build("trajectory", lambda: Poses(np.array(positions), np.array(rotations)))
    _check_listed_above_base(sections, geometry, waypoints)
    if forces and len(forces) != len(items):
        raise s.error("trajectory", "gives a force at some waypoints and not others: give force = [...] at every one")
    rates = _rates(s, given, sections, np.array(times), waypoints)
    if not s.boolean("dynamics", True):
        moving = [k for k in _MOTION[1:] if s.has(k)] + (["force"] if forces else [])
        if moving:
            raise s.error("dynamics", f"= false with {', '.join(moving)}: a force while moving needs dynamics = true")
        if rates is not None:
            raise s.error(
                "dynamics",
                f"= false with the waypoints' {', '.join(rates.given)}: held still, each pose has none; set "
                "dynamics = true for the moving platform, or drop them",
            )
        grid, poses = s.build("trajectory", lambda: interpolate_trajectory(np.array(times), waypoints, step))
        return s.build("trajectory", lambda: Workspace(poses=poses, times=grid))  # type: ignore[no-any-return]
    if len(items) < 2:
        raise s.error(
            "trajectory",
            "has one waypoint: a moving platform needs two or more; set dynamics = false for a pose at rest",
        )
    return _moving(s, np.array(times), waypoints, step, np.array(forces) if forces else None, rates)


def _rates(
    s: _Section,
    given: list[dict[str, tuple[str, np.ndarray]]],
    sections: list[_Section],
    times: np.ndarray,
    waypoints: Poses,
) -> WaypointRates | None:
    """The rates given at the waypoints (at every one or none), checked against the positions'."""
    names = sorted({rate for g in given for rate in g})
    if not names:
        return None
    for rate in names:
        missing = [n for n, g in enumerate(given) if rate not in g]
        if missing:
            raise sections[missing[0]].error(
                None,
                f"has no {rate} where other waypoints give one: give it at every waypoint, or at none for the "
                "spline's own",
            )
    values = {rate: np.array([g[rate][1] for g in given]) for rate in names}
    rates: WaypointRates = s.build("trajectory", lambda: WaypointRates(**values))
    try:
        worst = rate_disagreement(times, waypoints, rates)
    except (StewartOptError, ValueError):  # a path the splines cannot take is refused by motion_along
        return rates
    if worst is None or worst[2] <= RATE_WARNING:
        return rates
    rate, i, share, value, spline = worst
    key = given[i][rate][0]
    factor = next(f for k, _, f, _ in _RATES if k == key)
    unit = next(u for k, u, _, _ in _RATES if k == key)
    shown = f"{_toml((value / factor).round(6).tolist())} {unit}"
    message = (
        f"{shown} differs from the {_toml((spline / factor).round(6).tolist())} {unit} the positions' spline "
        f"gives there by {100 * share:.3g} % of the path's largest {rate.replace('_', ' ')}"
    )
    columns = f" (columns {', '.join(RATE_COLUMNS[rate][0])})" if sections[i].label is not None else ""
    fix = (
        f"check its unit{columns} and that it is {'of the platform frame origin, ' if 'angular' not in rate else ''}"
        "in world axes, at its waypoint's time; or drop it for the spline's"
    )
    if share > RATE_GROSS:
        raise sections[i].error(key, f"{message}: {fix}")
    warnings.warn(f"{sections[i].where(key)} {message}: {fix}", StewartOptWarning, stacklevel=5)
    return rates


def _moving(
    s: _Section,
    times: np.ndarray,
    waypoints: Poses,
    step: float | None,
    forces: np.ndarray | None,
    rates: WaypointRates | None = None,
) -> Workspace:
    """The workspace of a trajectory the platform moves along (splines, the wrench it carries)."""
    force = s.array("trajectory_force", (3,), "N (world frame)", default=[0.0, 0.0, 0.0])
    point = s.array("trajectory_force_point", (3,), "m (platform frame)", default=[0.0, 0.0, 0.0])
    moment = s.array("trajectory_moment", (3,), "N m (world frame)", default=[0.0, 0.0, 0.0])
    if forces is not None and s.has("trajectory_force"):
        raise s.error("trajectory_force", "and a force at the waypoints are both given: give one")
    motion = s.build("trajectory", lambda: motion_along(times, waypoints, step, rates=rates))
    if forces is not None:
        # a force given at the waypoints, linear in time between them
        force = np.column_stack([np.interp(motion.times, times, forces[:, i]) for i in range(3)])
    motion = s.build(
        "trajectory_force",
        lambda: dataclasses.replace(motion, force=force, force_point=point, moment=moment),
    )
    return s.build("trajectory", lambda: Workspace(motion=motion))  # type: ignore[no-any-return]


def _workspace(s: _Section, geometry: Geometry, rows: tuple[str, list[int]] | None = None) -> Workspace:
    s.check_keys(_WORKSPACE)
    if s.has("trajectory_step") and not s.has("trajectory"):
        raise s.error("trajectory_step", "needs a trajectory: give trajectory = [...] or a CSV file name")
    if s.has("trajectory"):
        return _trajectory(s, geometry, rows)
    for key in _MOTION:
        if s.has(key):
            raise s.error(key, "needs a trajectory: give trajectory = [...] or a CSV file name")
    if s.has("poses"):
        extra = [k for k in (*_RANGES, "sampler", "samples", "corners") if s.has(k)]
        if extra:
            raise s.error("poses", f"and {', '.join(extra)} are both given: give ranges or an explicit pose list")
        items = s.data["poses"]
        if not isinstance(items, list) or not items:
            raise s.error("poses", "must be a non-empty array of tables ([[workspace.poses]])")
        if len(items) > MAX_LISTED_POSES:
            raise s.error(
                "poses",
                f"lists {len(items):,} poses: give at most {MAX_LISTED_POSES:,} in the file, or ranges with "
                "samples = N for a sampled workspace",
            )
        positions, rotations, sections = [], [], []
        for n, item in enumerate(items):
            t = _Section(item, f"workspace.poses[{n}]", s.source)
            p = _pose(t, geometry, check_base=False)
            sections.append(t)
            positions.append(p.position[0])
            rotations.append(p.rotation[0])
        poses = Poses(np.array(positions), np.array(rotations))
        _check_listed_above_base(sections, geometry, poses)
        return s.build("poses", lambda: Workspace(poses=poses))  # type: ignore[no-any-return]
    bounds = np.zeros((6, 2))
    for i, key in enumerate(_RANGES):
        if s.has(key):
            unit = "degrees" if key.endswith("_deg") else "m"
            r = s.array(key, (2,), f"{unit} ([min, max] around the home pose)")
            if r[0] > r[1]:
                raise s.error(key, f"= {r.tolist()} has min > max: did you swap the lower and upper bounds?")
            bounds[i] = np.deg2rad(r) if key.endswith("_deg") else r
    sampler = s.text("sampler", "sobol")
    if sampler not in SAMPLERS:
        raise s.error("sampler", f"= {sampler!r} is unknown: choose one of {', '.join(SAMPLERS)}")
    samples = s.integer("samples", 1024, minimum=1, maximum=MAX_SAMPLES)
    seed = s.integer("seed", 0, minimum=0)
    corners = s.boolean("corners", False)
    workspace: Workspace = s.build(
        "samples",
        lambda: Workspace(bounds, sampler, samples, seed, corners=corners),  # type: ignore[arg-type]
    )
    _check_box_above_base(s, geometry, workspace)
    return workspace


def _check_box_above_base(s: _Section, geometry: Geometry, workspace: Workspace) -> None:
    """Refuse a box of poses that reaches through the base at one of its corners."""
    free = workspace.free_axes
    if free.size == 0:
        return
    unit = ((np.arange(2**free.size)[:, None] >> np.arange(free.size)) & 1).astype(float)
    offsets = workspace.coordinates(unit)
    through = below_base(geometry, workspace.poses_at(geometry.home, offsets))
    if through is None:
        return
    corner = offsets[through[0]]
    shown = ", ".join(
        f"{key} = {np.rad2deg(v) if key.endswith('_deg') else v:.4g}" for key, v in zip(_RANGES, corner, strict=True)
    )
    key = "z" if s.has("z") else None
    raise s.error(
        key,
        f"the workspace box reaches through the base at its corner ({shown}): "
        f"{through[1]}: narrow the ranges (offsets from the home pose, m and degrees)",
    )
