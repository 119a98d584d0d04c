"""``stewart-opt frf``: transmissibility, compliance at a point and the leg plant, as text or JSON."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from .._results import jsonable
from .._validate import MAX_FREQUENCIES, check_band
from ..errors import OptionError
from ..model import MAX_COORDINATE
from ._text import emit

__all__ = ["add_frf"]

#: Rows of the text table (the JSON has every frequency).
TABLE_ROWS = 24
#: The most frequencies ``--full`` prints (three complex 6 x 6 matrices each, ~7 kB of JSON).
FULL_FREQUENCIES = 5000
#: Workspace poses ``--workspace`` evaluates by default (each costs about 4 ms).
WORKSPACE_POSES = 500


def _pose_doc(poses: Any, i: int) -> dict[str, Any]:
    from ..analysis import pose_dict

    return pose_dict(poses[i : i + 1])


def _settings(problem: Any, args: argparse.Namespace) -> dict[str, Any]:
    """The point, band and grid: the options over the file's ``[analysis]`` over the defaults."""
    a = problem.analysis
    point = np.asarray(args.point if args.point is not None else a.point, dtype=float)
    if not np.all(np.isfinite(point)) or np.abs(point).max() > MAX_COORDINATE:
        raise OptionError(f"--point {point.tolist()} m: give three finite coordinates in metres, platform frame")
    band = a.band_hz  # the file's band is checked as the file is read
    if args.band is not None:
        band = check_band(tuple(args.band), "--band")
    count = args.frequencies if args.frequencies is not None else a.frequencies
    if not 2 <= count <= MAX_FREQUENCIES:
        raise OptionError(f"--frequencies {count}: give 2 to {MAX_FREQUENCIES}")
    return {"point": point, "band_hz": band, "count": count, "length_scale": a.length_scale}


def _pose_document(problem: Any, s: dict[str, Any], full: bool) -> dict[str, Any]:
    from ..analysis import frequency_measures, frequency_response, largest_gain

    r = frequency_response(problem.platform, problem.pose, **s)
    band = (float(r.frequencies_hz[0]), float(r.frequencies_hz[-1]))  # peaks refined within the shown band
    m = frequency_measures(
        problem.platform, problem.pose, point=s["point"], band_hz=band, length_scale=s["length_scale"]
    )
    plant = r.plant[0]
    doc: dict[str, Any] = {
        "pose": _pose_doc(problem.pose, 0),
        "point": r.point.tolist(),
        "length_scale": r.length_scale,
        "natural_frequencies_hz": r.natural_frequencies_hz[0].tolist(),
        "frequencies_hz": r.frequencies_hz.tolist(),
        "transmissibility_gain": r.transmissibility_gain[0].tolist() if r.transmissibility_gain is not None else None,
        "transmissibility_note": r.transmissibility_note,
        "compliance_gain": r.compliance_gain[0].tolist(),
        "plant_gain": largest_gain(plant).tolist(),
        "plant_diagonal": np.abs(np.diagonal(plant, axis1=-2, axis2=-1)).tolist(),
        "static_compliance": r.static_compliance[0].tolist(),
        "static_stiffness": float(r.static_stiffness[0]),
        "peak_transmissibility": jsonable(m.peak_transmissibility[0]),
        "peak_transmissibility_hz": jsonable(m.peak_transmissibility_hz[0]),
        "isolation_frequency_hz": jsonable(m.isolation_frequency_hz[0]),
        "peak_compliance": jsonable(m.peak_compliance[0]),
        "peak_compliance_hz": jsonable(m.peak_compliance_hz[0]),
    }
    if full:
        doc["transmissibility"] = jsonable(r.transmissibility[0]) if r.transmissibility is not None else None
        doc["compliance"] = jsonable(r.compliance[0])
        doc["plant"] = jsonable(plant)
    return doc


def _workspace_document(problem: Any, s: dict[str, Any], limit: int) -> dict[str, Any]:
    from ..analysis import feasible_poses, frequency_measures

    feasible = feasible_poses(problem.geometry, problem.require_workspace(), problem.limits)
    poses = feasible.poses[: min(limit, len(feasible.poses))]
    m = frequency_measures(
        problem.platform, poses, point=s["point"], band_hz=s["band_hz"], length_scale=s["length_scale"]
    )

    def worst(values: Any, largest: bool) -> dict[str, Any]:
        finite = np.where(np.isfinite(values), values, np.inf if largest else -np.inf)
        i = int(np.argmax(finite) if largest else np.argmin(values))
        return {"value": jsonable(values[i]), "pose": _pose_doc(poses, i), "pose_index": i}

    return {
        "poses_evaluated": len(poses),
        "poses_feasible": len(feasible.poses),
        "band_hz": list(m.band_hz),
        "peak_transmissibility": worst(m.peak_transmissibility, True),
        "isolation_frequency_hz": worst(m.isolation_frequency_hz, True),
        "peak_compliance": worst(m.peak_compliance, True),
        "static_stiffness": worst(m.static_stiffness, False),
    }


def _finite(x: float | None, fmt: str, unit: str) -> str:
    return "unbounded (an undamped mode)" if x is None else f"{x:{fmt}}{unit}"


def _render(problem: Any, doc: dict[str, Any]) -> list[str]:
    f = np.asarray(doc["frequencies_hz"])
    out = [f"{problem.name}: {problem.description}" if problem.description else problem.name]
    pose = doc["pose"]
    rpy = (np.round(pose["rpy_deg"], 3) + 0.0).tolist()
    out.append(
        f"pose: position {np.round(pose['position'], 4).tolist()} m, rpy {rpy} deg; "
        f"point {np.round(doc['point'], 4).tolist()} m (platform frame)"
    )
    out.append(
        f"band {f[0]:.4g}-{f[-1]:.4g} Hz, {len(f)} frequencies; natural frequencies (Hz): "
        + ", ".join(f"{x:.2f}" for x in doc["natural_frequencies_hz"])
    )
    iso = doc["isolation_frequency_hz"]
    out.append(
        f"transmissibility from the base (rotations weighed by {doc['length_scale']:.4g} m): peak "
        f"{_finite(doc['peak_transmissibility'], '.4g', '')} at {doc['peak_transmissibility_hz']:.4g} Hz; "
        + (f"isolates (gain < 1) above {iso:.4g} Hz" if iso is not None else "no isolation within the band")
    )
    out.append(f"  model: {doc['transmissibility_note']}")
    out.append(
        f"at the point: static stiffness {doc['static_stiffness']:.4g} N/m (weakest direction); "
        f"peak dynamic compliance {_finite(doc['peak_compliance'], '.4g', ' m/N')} "
        f"at {doc['peak_compliance_hz']:.4g} Hz"
    )
    out.append("   f (Hz)  transmissibility  compliance (m/N)  plant (m/N)")
    rows = np.unique(np.linspace(0, len(f) - 1, min(TABLE_ROWS, len(f))).round().astype(int))
    for i in rows:
        out.append(
            f"{f[i]:9.4g}  {doc['transmissibility_gain'][i]:16.4g}  {doc['compliance_gain'][i]:16.4g}"
            f"  {doc['plant_gain'][i]:11.4g}"
        )
    out.append(
        "(gains: largest singular values; the plant is leg elongation per leg force; --json has every frequency)"
    )
    return out


def _render_workspace(doc: dict[str, Any]) -> list[str]:
    def where(entry: dict[str, Any]) -> str:
        p = entry["pose"]
        return (
            f"at position {np.round(p['position'], 4).tolist()} m, rpy {(np.round(p['rpy_deg'], 3) + 0.0).tolist()} deg"
        )

    out = [
        f"workspace: {doc['poses_evaluated']} of {doc['poses_feasible']} feasible poses, band "
        f"{doc['band_hz'][0]:.4g}-{doc['band_hz'][1]:.4g} Hz"
    ]
    iso = doc["isolation_frequency_hz"]["value"]
    out.append(
        f"  highest peak transmissibility {_finite(doc['peak_transmissibility']['value'], '.4g', '')} "
        + where(doc["peak_transmissibility"])
    )
    out.append(
        "  highest isolation frequency "
        + (f"{iso:.4g} Hz " if iso is not None else "beyond the band ")
        + where(doc["isolation_frequency_hz"])
    )
    out.append(
        f"  highest peak compliance {_finite(doc['peak_compliance']['value'], '.4g', ' m/N')} "
        + where(doc["peak_compliance"])
    )
    out.append(f"  least static stiffness {doc['static_stiffness']['value']:.4g} N/m " + where(doc["static_stiffness"]))
    return out


def _cmd_frf(args: argparse.Namespace) -> int:
    from ..problem import load_problem

    if args.full and not args.json:
        raise OptionError("frf --full adds the complex responses to the JSON document: give it with --json")
    if args.poses is not None and not args.workspace:
        raise OptionError(f"frf --poses {args.poses} counts workspace poses: give it with --workspace, or leave it out")
    problem = load_problem(args.problem)
    s = _settings(problem, args)
    if args.full and s["count"] > FULL_FREQUENCIES:
        raise OptionError(
            f"--full with {s['count']} frequencies would print about {s['count'] * 7 // 1000} MB of JSON: "
            f"give --frequencies {FULL_FREQUENCIES} or fewer"
        )
    doc: dict[str, Any] = {
        "name": problem.name,
        "description": problem.description,
        **_pose_document(problem, s, args.full),
    }
    if args.workspace:
        poses = WORKSPACE_POSES if args.poses is None else args.poses
        if poses < 1:
            raise OptionError(f"--poses {poses}: give at least 1")
        doc["workspace"] = _workspace_document(problem, s, poses)
    if args.json:
        emit(json.dumps(doc, indent=2))
        return 0
    lines = _render(problem, doc)
    if args.workspace:
        lines += _render_workspace(doc["workspace"])
    emit("\n".join(lines))
    return 0


def add_frf(sub: Any) -> None:
    """The ``frf`` command's arguments."""
    fr = sub.add_parser(
        "frf", help="frequency responses: transmissibility from the floor, compliance at a point, the leg plant"
    )
    fr.add_argument("problem", help="problem file (TOML)")
    fr.add_argument(
        "--point",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        help="point of interest, m, platform frame (default [analysis] point, else the platform origin)",
    )
    fr.add_argument(
        "--band",
        nargs=2,
        type=float,
        metavar=("F0", "F1"),
        help="frequency band, Hz (default: a decade either side of the natural frequencies)",
    )
    fr.add_argument("--frequencies", type=int, help="log-spaced frequencies over the band (default 400)")
    fr.add_argument("--workspace", action="store_true", help="also the worst of each measure over the workspace")
    fr.add_argument(
        "--poses",
        type=int,
        help=f"workspace poses to evaluate with --workspace (default {WORKSPACE_POSES})",
    )
    fr.add_argument("--json", action="store_true", help="print one JSON document instead of the report")
    fr.add_argument("--full", action="store_true", help="with --json, also the complex matrices at every frequency")
    fr.set_defaults(func=_cmd_frf)
