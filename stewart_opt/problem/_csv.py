"""Tables a problem file may point at: joint coordinates from CAD, and trajectories.

Both are CSV with a header row whose column names carry their units, ``base_x (mm)``,
``base_x [mm]`` or ``base_x_mm``; blank lines and lines starting with ``#`` are skipped.
Every error is a :class:`~stewart_opt.errors.ProblemFileError` naming the file, the line
and the fix.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path
from typing import Any

from .._validate import MAX_MAGNITUDE, MIN_MAGNITUDE
from ..errors import ProblemFileError
from ..model import MAX_COORDINATE

__all__ = [
    "read_joints_csv",
    "read_trajectory_csv",
    "read_joints_table",
    "read_trajectory_table",
    "LENGTH_UNITS",
    "ANGLE_UNITS",
    "MAX_TABLE_BYTES",
    "RATE_COLUMNS",
]

#: Length units a column may carry, in metres.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "µm": 1e-6, "in": 0.0254}
#: Angle units, in degrees.
ANGLE_UNITS = {"deg": 1.0, "rad": 180.0 / math.pi}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
#: Units of the optional rate columns of a trajectory, in SI.
VELOCITY_UNITS = {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2, "in/s": 0.0254, "m/min": 1 / 60, "mm/min": 1e-3 / 60}
ANGULAR_RATE_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180}
ACCELERATION_UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "mm/s^2": 1e-3, "mm/s2": 1e-3, "g": 9.80665}
ANGULAR_ACCELERATION_UNITS = {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": math.pi / 180, "deg/s2": math.pi / 180}
#: A trajectory's optional rate columns (world axes): the waypoint key each group gives (in SI),
#: its three columns, their units and what they are.
RATE_COLUMNS: dict[str, tuple[tuple[str, str, str], dict[str, float], str]] = {
    "velocity": (("vx", "vy", "vz"), VELOCITY_UNITS, "velocities of the platform frame's origin"),
    "angular_velocity": (("wx", "wy", "wz"), ANGULAR_RATE_UNITS, "angular velocities"),
    "acceleration": (("ax", "ay", "az"), ACCELERATION_UNITS, "accelerations of the platform frame's origin"),
    "angular_acceleration": (("alphax", "alphay", "alphaz"), ANGULAR_ACCELERATION_UNITS, "angular accelerations"),
}
_SI = {"velocity": "m/s", "angular_velocity": "rad/s", "acceleration": "m/s^2", "angular_acceleration": "rad/s^2"}
#: The largest table read: a trajectory of a million rows is ~100 MB.
MAX_TABLE_BYTES = 256 * 2**20
_JOINT_COLUMNS = tuple(f"{side}_{axis}" for side in ("base", "platform") for axis in "xyz")
_NAME = re.compile(
    r"^\s*([A-Za-z_][A-Za-z0-9_]*?)\s*(?:[\[(]\s*([^\])]+?)\s*[\])]|_(m|mm|cm|um|µm|in|deg|rad|s|ms))?\s*$"
)


def _read(path: Path, what: str) -> list[tuple[int, list[str]]]:
    """The file's non-blank, non-comment rows with their line numbers."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ProblemFileError(f"{path}: the {what} file cannot be read ({exc.strerror}): check the path") from None
    if not path.is_file():
        raise ProblemFileError(f"{path}: the {what} file is not a regular file: give a CSV file")
    if size > MAX_TABLE_BYTES:
        raise ProblemFileError(
            f"{path}: {size:,} bytes is no {what} table (at most {MAX_TABLE_BYTES:,}): check the path"
        )
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemFileError(
            f"{path}: the {what} file is not readable UTF-8 text ({exc}): export it as CSV"
        ) from None
    rows = []
    for n, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        rows.append((n, [c.strip() for c in row]))
    if not rows:
        raise ProblemFileError(f"{path}: the {what} file is empty: give a header row and the data")
    return rows


def _header(path: Path, line: int, cells: list[str]) -> list[tuple[str, str | None]]:
    out = []
    for cell in cells:
        m = _NAME.match(cell)
        if m is None:
            raise ProblemFileError(
                f"{path}:{line}: column {cell!r} is not a name with a unit, e.g. 'base_x (mm)' or 'time (s)'"
            )
        out.append((m.group(1).lower(), m.group(2) or m.group(3)))
    names = [n for n, _ in out]
    for name in names:
        if names.count(name) > 1:
            raise ProblemFileError(f"{path}:{line}: column {name!r} appears twice: keep one")
    return out


def _factor(path: Path, line: int, name: str, unit: str | None, units: dict[str, float], kind: str) -> float:
    if unit is None:
        raise ProblemFileError(
            f"{path}:{line}: column {name!r} has no unit: write it in the header, e.g. '{name} "
            f"({next(iter(units))})' ({kind}: {', '.join(units)})"
        )
    if unit not in units:
        raise ProblemFileError(f"{path}:{line}: column {name!r} is in {unit!r}: give {kind} in {', '.join(units)}")
    return units[unit]


def _number(path: Path, line: int, name: str, cell: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise ProblemFileError(f"{path}:{line}: {name} = {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise ProblemFileError(f"{path}:{line}: {name} = {cell!r}: every entry must be a finite number")
    return value


def _check_cell(path: Path, line: int, header: list[str], column: str, cell: str, value: float, unit: str) -> None:
    """Refuse a cell whose value (in ``unit``: m, s, degrees, or "" for a quaternion's part) no
    hexapod has, naming the file, line, column and the cell as written: the unit in the header
    is the usual slip, and the problem file's own checks could name only the waypoint or joint."""
    size = abs(value)
    if unit == "degrees":
        bad, why = size > 360.0, "beyond one turn"
    elif unit == "m":
        bad, why = size > MAX_COORDINATE, f"beyond {MAX_COORDINATE:.0e} m, which no hexapod reaches"
    else:
        bad = size > MAX_MAGNITUDE or 0 < size < MIN_MAGNITUDE
        why = f"beyond any hexapod (magnitudes from {MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}, or 0)"
    if bad:
        i = _column_index(header, column)
        raise ProblemFileError(
            f"{path}:{line}: column {i + 1} ({header[i]!r}) = {cell!r} is {f'{value:g} {unit}'.strip()}, {why}: "
            "check the value and the unit in the header"
        )


def _column_index(header: list[str], column: str) -> int:
    """The index of ``column`` (a name without its unit) among the header's cells."""
    return next(i for i, cell in enumerate(header) if (m := _NAME.match(cell)) and m.group(1).lower() == column)


def read_joints_csv(path: Path) -> dict[str, Any]:
    """``base_points`` and ``platform_points`` (m) from a CSV of six joints, one row per leg.

    Columns ``base_x``, ``base_y``, ``base_z`` (world frame) and ``platform_x``,
    ``platform_y``, ``platform_z`` (platform frame), each with its unit, and optionally
    ``leg`` (1 to 6, or 0 to 5, each once), which orders the rows.
    """
    return read_joints_table(path)[0]


def read_joints_table(path: Path) -> tuple[dict[str, Any], list[int]]:
    """:func:`read_joints_csv`, and the line of the file each leg (in the result's order) came from."""
    rows = _read(path, "joints")
    (line, cells), data = rows[0], rows[1:]
    header = _header(path, line, cells)
    names = [n for n, _ in header]
    missing = [c for c in _JOINT_COLUMNS if c not in names]
    if missing:
        raise ProblemFileError(
            f"{path}:{line}: missing column(s) {', '.join(missing)}: the header needs "
            f"{', '.join(c + ' (mm)' for c in _JOINT_COLUMNS)} (and optionally leg)"
        )
    unknown = [n for n in names if n not in (*_JOINT_COLUMNS, "leg")]
    if unknown:
        raise ProblemFileError(f"{path}:{line}: unknown column(s) {', '.join(unknown)}: give only the joints and leg")
    factors = {n: _factor(path, line, n, u, LENGTH_UNITS, "lengths") for n, u in header if n != "leg"}
    if len(data) != 6:
        raise ProblemFileError(f"{path}: {len(data)} joint rows: a Stewart platform has six legs, one row each")
    legs: list[int] = []
    points = []
    for n, row in data:
        if len(row) != len(header):
            raise ProblemFileError(f"{path}:{n}: {len(row)} entries, but the header has {len(header)} columns")
        values = dict(zip(names, row, strict=True))
        if "leg" in values:
            try:
                legs.append(int(values["leg"]))
            except ValueError:
                raise ProblemFileError(f"{path}:{n}: leg = {values['leg']!r} is not a whole number") from None
        point = [_number(path, n, c, values[c]) * factors[c] for c in _JOINT_COLUMNS]
        for c, x in zip(_JOINT_COLUMNS, point, strict=True):
            _check_cell(path, n, cells, c, values[c], x, "m")
        points.append(point)
    lines = [n for n, _ in data]
    if legs:
        base = 1 if min(legs) == 1 else 0
        if sorted(legs) != list(range(base, base + 6)):
            raise ProblemFileError(f"{path}: leg numbers {legs}: give each of 1 to 6 (or 0 to 5) once")
        order = sorted(range(6), key=lambda i: legs[i])
        points, lines = [points[i] for i in order], [lines[i] for i in order]
    for i in range(6):
        for j in range(i):
            if points[i] == points[j]:
                raise ProblemFileError(
                    f"{path}: legs {j + 1} and {i + 1} have the same base and platform joints (a duplicated row): "
                    "each leg needs its own line"
                )
    return {"base_points": [p[:3] for p in points], "platform_points": [p[3:] for p in points]}, lines


def read_trajectory_csv(path: Path) -> list[dict[str, Any]]:
    """Waypoints ``{time, position, rpy_deg}`` (or ``quaternion``) from a CSV, one row per instant.

    Columns ``time`` (s or ms), ``x``, ``y``, ``z`` (a length unit, world frame), and the
    orientation as ``roll``, ``pitch``, ``yaw`` (deg or rad) or ``qw``, ``qx``, ``qy``,
    ``qz`` (no unit). Optionally, in world axes and each group of three whole: the velocity of
    the platform frame's origin ``vx``, ``vy``, ``vz`` (m/s, mm/s, mm/min, ...), the angular
    velocity ``wx``, ``wy``, ``wz`` (rad/s, deg/s), the acceleration ``ax``, ``ay``, ``az``
    (m/s^2, mm/s^2, g) and the angular acceleration ``alphax``, ``alphay``, ``alphaz`` (rad/s^2,
    deg/s^2): they become the waypoints' ``velocity``, ``angular_velocity``, ``acceleration``
    and ``angular_acceleration`` (SI).
    """
    return read_trajectory_table(path)[0]


def read_trajectory_table(path: Path) -> tuple[list[dict[str, Any]], list[int]]:
    """:func:`read_trajectory_csv`, and the line of the file each waypoint came from."""
    rows = _read(path, "trajectory")
    (line, cells), data = rows[0], rows[1:]
    header = _header(path, line, cells)
    names = [n for n, _ in header]
    units = dict(header)
    need = ["time", "x", "y", "z"]
    quaternion = all(q in names for q in ("qw", "qx", "qy", "qz"))
    need += ["qw", "qx", "qy", "qz"] if quaternion else ["roll", "pitch", "yaw"]
    missing = [c for c in need if c not in names]
    if missing:
        raise ProblemFileError(
            f"{path}:{line}: missing column(s) {', '.join(missing)}: give time (s), x, y, z (m or mm) and roll, "
            "pitch, yaw (deg) or qw, qx, qy, qz"
        )
    groups = {key: group for key, group in RATE_COLUMNS.items() if any(c in names for c in group[0])}
    for columns, _, what in groups.values():
        absent = [c for c in columns if c not in names]
        if absent:
            raise ProblemFileError(
                f"{path}:{line}: missing column(s) {', '.join(absent)}: the {what} take all three of "
                f"{', '.join(columns)}, or none"
            )
    optional = [c for columns, _, _ in RATE_COLUMNS.values() for c in columns]
    unknown = [n for n in names if n not in need and n not in optional]
    if unknown:
        raise ProblemFileError(
            f"{path}:{line}: unknown column(s) {', '.join(unknown)}: give {', '.join(need)} and optionally "
            f"{', '.join(optional)}"
        )
    fr = {c: _factor(path, line, c, units[c], g[1], g[2]) for g in groups.values() for c in g[0]}
    ft = _factor(path, line, "time", units["time"], TIME_UNITS, "times")
    fl = {c: _factor(path, line, c, units[c], LENGTH_UNITS, "lengths") for c in "xyz"}
    fa = (
        {}
        if quaternion
        else {c: _factor(path, line, c, units[c], ANGLE_UNITS, "angles") for c in ("roll", "pitch", "yaw")}
    )
    if not data:
        raise ProblemFileError(f"{path}: no rows after the header: give one row per instant")
    out: list[dict[str, Any]] = []
    previous = (line, "")
    for n, row in data:
        if len(row) != len(header):
            raise ProblemFileError(f"{path}:{n}: {len(row)} entries, but the header has {len(header)} columns")
        cell = dict(zip(names, row, strict=True))
        v = {c: _number(path, n, c, text) for c, text in cell.items()}
        point: dict[str, Any] = {"time": v["time"] * ft, "position": [v[c] * fl[c] for c in "xyz"]}
        if quaternion:
            point["quaternion"] = [v["qw"], v["qx"], v["qy"], v["qz"]]
        else:
            point["rpy_deg"] = [v[c] * fa[c] for c in ("roll", "pitch", "yaw")]
        _check_cell(path, n, cells, "time", cell["time"], point["time"], "s")
        for c, x in zip("xyz", point["position"], strict=True):
            _check_cell(path, n, cells, c, cell[c], x, "m")
        for c, x in zip(("roll", "pitch", "yaw"), point.get("rpy_deg", ()), strict=False):
            _check_cell(path, n, cells, c, cell[c], x, "degrees")
        for c in ("qw", "qx", "qy", "qz") if quaternion else ():
            _check_cell(path, n, cells, c, cell[c], v[c], "")
        for key, (columns, _, _) in groups.items():
            point[key] = [v[c] * fr[c] for c in columns]
            for c, x in zip(columns, point[key], strict=True):
                if abs(x) > MAX_MAGNITUDE:  # small values are a path at rest: only the large refused
                    _check_cell(path, n, cells, c, cell[c], x, _SI[key])
        if out and point["time"] <= out[-1]["time"]:
            before, text = previous
            raise ProblemFileError(
                f"{path}:{n}: time = {cell['time']!r} is not after {text!r} on line {before}: a trajectory's "
                "instants must increase from one row to the next"
            )
        previous = (n, cell["time"])
        out.append(point)
    return out, [n for n, _ in data]
