"""``stewart-opt export``: the design as a model for another tool (MJCF for MuJoCo)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptionError, PoseError, WriteError
from ._text import emit

__all__ = ["add_export"]

FORMATS = ("mjcf",)


def _pose(problem: Any, values: list[float] | None) -> Any:
    from ..model import Poses, below_base, check_limits

    if values is None:
        pose = problem.pose
    else:
        v = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(v)) or np.abs(v[:3]).max() > 1e5 or np.abs(v[3:]).max() > 360:
            raise OptionError(f"--pose {v.tolist()}: give X Y Z (m, world frame) and ROLL PITCH YAW (deg), finite")
        pose = Poses.from_rpy(v[:3], np.deg2rad(v[3:]))
        through = below_base(problem.geometry, pose)
        if through is not None:
            raise PoseError(f"--pose {v.tolist()}: {through[1]}: {through[2]}")
    feasible = check_limits(problem.geometry, pose, problem.limits)
    if not feasible.ok[0]:
        broken = ", ".join(k for k, n in feasible.counts.items() if n)
        raise OptionError(f"--pose {values}: breaks the problem's limits ({broken}): give a pose within the stroke")
    return pose


def _cmd_export(args: argparse.Namespace) -> int:
    from ..analysis import natural_frequencies
    from ..model import to_mjcf
    from ..optimization import write_error, write_file
    from ..problem import load_problem

    problem = load_problem(args.problem)
    pose = _pose(problem, args.pose)
    m = problem.platform.assemble(pose)
    natural_frequencies(m.K, m.N)  # a singular layout (a free motion) is refused, as analyze refuses it
    text = to_mjcf(problem.platform, pose, problem.name)
    if args.output is None:
        emit(text, end="")
        return 0
    out = Path(args.output)
    if not out.parent.is_dir():
        raise OptionError(f"--output {out}: the folder {out.parent} does not exist: create it or give another path")
    try:
        write_file(out, text, resumes=False, hint=" or give another --output")  # a model: nothing to resume
    except WriteError:
        raise
    except OSError as exc:
        raise write_error(out, exc, resumes=False, hint=" or give another --output") from None
    emit(f"{problem.name}: MJCF model written to {out} (load it with mujoco.MjModel.from_xml_path)")
    return 0


def add_export(sub: Any) -> None:
    """The ``export`` command's arguments."""
    ex = sub.add_parser("export", help="write the design as a MuJoCo model (MJCF) at a pose")
    ex.add_argument("problem", help="problem file (TOML)")
    ex.add_argument("--format", choices=FORMATS, default="mjcf", help="the model format (default mjcf)")
    ex.add_argument(
        "--pose",
        nargs=6,
        type=float,
        metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
        help="the pose, m (world frame) and deg; the problem's analysis pose by default",
    )
    ex.add_argument("--output", "-o", help="file to write (default: print to standard output)")
    ex.set_defaults(func=_cmd_export)
