"""Problem files: a platform, its legs and its workspace in TOML.

Every key, unit and default is documented in docs/problem-file.md. Unknown
keys are errors; angles are in degrees only in keys ending ``_deg``. Errors name the
file, the section and key, what is wrong and how to fix it.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import re
import tomllib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import MAX_FREQUENCIES, MAX_MAGNITUDE, MIN_MAGNITUDE, check_band, plain
from ..errors import OptionError, ProblemFileError, StewartOptError, StewartOptWarning
from ..model._actuators import (
    Actuator,
    HydraulicActuator,
    PneumaticActuator,
    orifice_damping,
    turbulent_flow_pressure_coefficient,
)
from ..model._geometry import MAX_COORDINATE, Geometry, below_base, cubic, leg_lengths, semi_regular
from ..model._matrices import (
    FLEXURE_UNITS,
    MASS_RANGE,
    MAX_JOINT_DAMPING,
    MAX_JOINT_STIFFNESS,
    MAX_LEG_DAMPING,
    MAX_LEG_STIFFNESS,
    FlexureJoints,
    JointFriction,
    Legs,
    ModelExtensions,
    RigidBody,
    StaticLoad,
    StrutInertia,
)
from ..model._platform import Platform
from ..model._poses import ROTATION_TOL, Poses, rpy_to_matrix
from ..model._tolerances import MAX_BUILDS, Tolerances
from ..model._workspace import AXES, MAX_SAMPLES, SAMPLERS, Limits, Workspace, check_limits, interpolate_trajectory
from ._csv import read_joints_table, read_trajectory_table
from ._measures import Bound, measure
from ._space import SEMI_REGULAR_PARAMETERS, DesignSpace, Region, semi_regular_range_problem

__all__ = [
    "Problem",
    "OptimizeSettings",
    "load_problem",
    "parse_problem",
    "FAMILIES",
    "OPTIMIZE_SAMPLERS",
    "MULTI_OBJECTIVE_SAMPLERS",
    "ReportSettings",
]

#: Black-box samplers by name; ``auto`` is CMA-ES started from the problem's own design.
OPTIMIZE_SAMPLERS = ("auto", "cmaes", "tpe", "nsga2", "random")
#: The samplers that can search for a Pareto front (TPE is Optuna's multi-objective TPE).
MULTI_OBJECTIVE_SAMPLERS = ("nsga2", "tpe", "random")


@dataclass(frozen=True)
class OptimizeSettings:
    """The ``[optimize]`` section: what to optimise and how (every field has a default).

    Attributes
    ----------
    objective : str
        A catalogue measure (see ``stewart_opt.MEASURES``), optimised in its own sense.
        With several ``objectives``, set to the first of them.
    objectives : tuple of str
        Two or more distinct catalogue measures for a multi-objective run (Pareto
        front), or empty for a single objective. Multi-objective runs use the samplers
        of :data:`MULTI_OBJECTIVE_SAMPLERS` (``nsga2`` by default), take no ``xi_cost``
        and no polish.
    xi_cost : float
        With a free ``xi``: the objective is ``f - xi_cost * xi`` (maximised measures) or
        ``f + xi_cost * xi`` (minimised), in the measure's unit per second.
    constraints : tuple of Bound
        Bounds on catalogue measures.
    workspace_samples : int
        Workspace poses (Sobol, the ``[workspace]`` seed) each design is evaluated on.
    trials : int
        Design evaluations in all, the polish included.
    sampler : str
        One of :data:`OPTIMIZE_SAMPLERS`.
    seed : int
    polish : bool
        Finish with a bounded Nelder-Mead search from the best design.
    """

    objective: str = "margin"
    xi_cost: float = 0.0
    constraints: tuple[Bound, ...] = ()
    workspace_samples: int = 256
    trials: int = 200
    sampler: str = "auto"
    seed: int = 0
    polish: bool = True
    objectives: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        measure(self.objective)
        object.__setattr__(self, "objectives", tuple(self.objectives))
        if self.sampler not in OPTIMIZE_SAMPLERS:
            raise OptionError(f"sampler {self.sampler!r} is unknown: choose one of {', '.join(OPTIMIZE_SAMPLERS)}")
        if not self.objectives:
            return
        for name in self.objectives:
            measure(name)
        if len(self.objectives) < 2:
            raise OptionError(
                f'objectives = {list(self.objectives)}: give two or more measures, or one as objective = "..."'
            )
        if len(set(self.objectives)) != len(self.objectives):
            raise OptionError(f"objectives = {list(self.objectives)}: each measure may appear once")
        object.__setattr__(self, "objective", self.objectives[0])
        if self.sampler not in MULTI_OBJECTIVE_SAMPLERS:
            raise OptionError(
                f"sampler {self.sampler!r} cannot optimise several objectives: choose one of "
                f"{', '.join(MULTI_OBJECTIVE_SAMPLERS)} (nsga2 is the default for objectives = [...])"
            )
        if self.xi_cost > 0:
            raise OptionError(
                "xi_cost applies to a single objective: with objectives = [...] leave it out and read the trade-off "
                "from the front"
            )

    @property
    def names(self) -> tuple[str, ...]:
        """The objectives of the run: ``objectives``, or ``(objective,)``."""
        return self.objectives or (self.objective,)

    @property
    def multi(self) -> bool:
        """Several objectives (a Pareto front)."""
        return len(self.names) > 1


@dataclass(frozen=True)
class ReportSettings:
    """The ``[report]`` section: how ``stewart-opt report`` draws a run.

    Attributes
    ----------
    heatmap_axes : tuple of two str, or None
        Workspace axes (of ``AXES``: ``x``, ``y``, ``z``, ``roll``, ``pitch``, ``yaw``)
        of the heat maps; None lets the report choose the two free axes along which the
        lowest frequency changes most.
    """

    heatmap_axes: tuple[str, str] | None = None

    def __post_init__(self) -> None:
        if self.heatmap_axes is None:
            return
        axes = tuple(self.heatmap_axes)
        bad = [a for a in axes if a not in AXES]
        if len(axes) != 2 or bad or axes[0] == axes[1]:
            raise OptionError(
                f"heatmap_axes = {list(axes)}: give two different workspace axes of "
                f"{', '.join(a if a in ('x', 'y', 'z') else a + '_deg' for a in AXES)}"
            )


@dataclass(frozen=True, eq=False)
class AnalysisSettings:
    """The ``[analysis]`` section: where and over which band the frequency responses look.

    Attributes
    ----------
    point : (3,) ndarray
        The point of interest (a tool tip, an optic), m, platform frame {M}: where the
        compliance and static stiffness are taken and the transmissibility is referred
        to. The platform origin by default.
    band_hz : (float, float) or None
        The frequency band, Hz; None: a decade below the lowest natural frequency to a
        decade above the highest.
    frequencies : int
        Log-spaced frequencies over the band.
    length_scale : float or None
        m: how rotations weigh against translations in the transmissibility gain; None:
        the largest platform-joint distance from the platform origin.
    """

    point: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    band_hz: tuple[float, float] | None = None
    frequencies: int = 400
    length_scale: float | None = None


FAMILIES = ("semi_regular", "cubic")

#: Rotation matrices in files are usually rounded: within this of orthonormal they are
#: projected onto the nearest rotation; further off they are an error.
FILE_ROTATION_TOL = 1e-5

_TOP = {
    "name",
    "description",
    "geometry",
    "body",
    "legs",
    "load",
    "pose",
    "workspace",
    "design",
    "optimize",
    "report",
    "analysis",
    "tolerances",
}
_TOLERANCES = {
    "joint_position",
    "stiffness",
    "damping",
    "mass",
    "inertia",
    "distribution",
    "builds",
    "seed",
    "coverage",
    "poses",
}
_REPORT = {"heatmap_axes"}
_ANALYSIS = {"point", "band_hz", "frequencies", "length_scale"}
_DESIGN = {
    "family",
    *(name for name in SEMI_REGULAR_PARAMETERS),
    "symmetry",
    "base",
    "platform",
    "xi",
    "stiffness",
    "per_leg_stiffness",
    "min_joint_spacing",
    "max_leg_inclination_deg",
}
_REGION = {"region", "angle_range_deg", "radius", "offset"}
_OPTIMIZE = {
    "objective",
    "objectives",
    "xi_cost",
    "constraints",
    "workspace_samples",
    "trials",
    "sampler",
    "seed",
    "polish",
}
_CONSTRAINT = {"name", "min", "max"}
_GEOMETRY = {
    None: {
        "base_points",
        "platform_points",
        "home_position",
        "home_rpy_deg",
        "home_rotation_matrix",
        "shared_joints",
        "joints_csv",
    },
    "semi_regular": {
        "family",
        "base_radius",
        "platform_radius",
        "base_pair_angle_deg",
        "platform_pair_angle_deg",
        "height",
    },
    "cubic": {"family", "edge"},
}
_BODY = {"mass", "com", "inertia", "principal_inertia", "principal_axes_rpy_deg"}
_LEGS = {
    "stiffness",
    "damping",
    "xi",
    "stroke",
    "base_joint_max_angle_deg",
    "platform_joint_max_angle_deg",
    "strut",
    "actuator",
    "hydraulic",
    "pneumatic",
    "friction",
    "damper",
    "joints",
}
#: ``[legs] actuator`` names; ``spring`` is the paper's constant ``k``.
ACTUATORS = ("spring", "hydraulic", "pneumatic")
_CYLINDER = {"bore", "rod_diameter", "travel", "retracted_length", "cap_dead_volume", "rod_dead_volume"}
_HYDRAULIC = {*_CYLINDER, "bulk_modulus"}
_PNEUMATIC = {*_CYLINDER, "polytropic_index", "cap_pressure", "rod_pressure"}
_DAMPER = {"bore", "rod_diameter", "flow_pressure_coefficient", "flow", "pressure_drop"}
_FRICTION = {"base", "platform"}
#: ``[legs.joints]``: flexure joints, each key one number or six (N m/rad, N m s/rad).
_JOINTS = FLEXURE_UNITS
_LOAD = {"gravity", "force", "force_point"}
_STRUT = {"cylinder_mass", "cylinder_com", "cylinder_inertia", "rod_mass", "rod_com", "rod_inertia"}
_POSE = {"position", "rpy_deg", "rotation_matrix"}
#: Angle keys whose readers check a narrower range of their own, with a message to match.
_OWN_ANGLE_CHECKS = {
    "base_joint_max_angle_deg",
    "platform_joint_max_angle_deg",
    "angle_range_deg",
    "base_pair_angle_deg",
    "platform_pair_angle_deg",
}
_RANGES = ("x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg")
_WORKSPACE = {*_RANGES, "sampler", "samples", "seed", "poses", "corners", "trajectory", "trajectory_step"}
_WAYPOINT = {"time", "position", "rpy_deg", "rotation_matrix", "quaternion"}


@dataclass(frozen=True, eq=False)
class Problem:
    """A problem file, validated and turned into the objects of the API.

    Attributes
    ----------
    name, description : str
    geometry : Geometry
    body : RigidBody
    legs : Legs
    struts : StrutInertia or None
    extensions : ModelExtensions or None
        Actuators, joint friction, static load and flexure joints (``[legs] actuator``,
        ``[legs.friction]``, ``[load]``, ``[legs.joints]``); None for the paper's model.
    limits : Limits
    pose : Poses
        The analysis pose (the home pose unless ``[pose]`` says otherwise).
    workspace : Workspace or None
    path : Path or None
        Where it was read from.
    text : str
        The file as read, for provenance.
    """

    name: str
    description: str
    geometry: Geometry
    body: RigidBody
    legs: Legs
    struts: StrutInertia | None
    limits: Limits
    pose: Poses
    workspace: Workspace | None
    path: Path | None
    text: str
    design: DesignSpace | None = None
    optimize: OptimizeSettings | None = None
    data: dict[str, Any] | None = None
    extensions: ModelExtensions | None = None
    report: ReportSettings = ReportSettings()
    analysis: AnalysisSettings = field(default_factory=AnalysisSettings)
    tolerances: Tolerances | None = None

    @property
    def platform(self) -> Platform:
        """The platform the file describes: geometry, body, legs, struts and model extensions."""
        return Platform(self.geometry, self.body, self.legs, self.struts, self.extensions)

    def require_design(self) -> tuple[DesignSpace, OptimizeSettings]:
        """The design space and optimiser settings, or a :class:`ProblemFileError` saying how to add them."""
        if self.design is None:
            raise ProblemFileError(
                f"{self.path or '<problem>'}: there is no [design] section: add one saying what the optimiser may "
                "change (see docs/optimization.md)"
            )
        self.require_workspace()
        return self.design, self.optimize or OptimizeSettings()

    def require_workspace(self) -> Workspace:
        """The workspace, or a :class:`ProblemFileError` saying how to add one."""
        if self.workspace is None:
            raise ProblemFileError(
                f"{self.path or '<problem>'}: there is no [workspace] section: add one with ranges of x, y, z "
                "(m) and roll_deg, pitch_deg, yaw_deg around the home pose (see docs/problem-file.md)"
            )
        return self.workspace


#: The largest cylinder dimension (bore, rod, travel, length), m: beyond, a value is a slip
#: of units, and the chamber areas and volumes computed from it overflow.
MAX_CYLINDER_SIZE = 100.0
#: The most poses a ``[[workspace.poses]]`` list may hold (each is a table read one by one).
MAX_LISTED_POSES = 100_000
#: The most ``[tolerances] builds`` a problem file may ask for: each build is checked over the
#: workspace (thousands of poses), so beyond this a run takes hours, and the coverage's xi is
#: already resolved to a fraction of a per cent (the Python API keeps ``MAX_BUILDS``).
MAX_FILE_BUILDS = 10_000
#: The most workspace poses each trial of an optimisation evaluates: the best design's
#: decisive pose is refined over the whole workspace anyway, so more only slows every trial.
MAX_OPTIMIZE_SAMPLES = 1_000_000
#: Keys whose readers check their own, tighter range (with a message that says more).
_OWN_LIMITS = {"stiffness", "damping", "xi", "base_points", "platform_points"}


def _printable(name: str) -> str:
    """A key or section name as it can be printed on one line (control characters escaped)."""
    return name if name.isprintable() else repr(name)[1:-1]


class _Section:
    """Typed access to one table of the file, with errors that name file, section and key."""

    def __init__(self, data: Any, name: str, source: str, label: str | None = None) -> None:
        # label: where the table came from, when not the problem file's own [section] (a CSV row)
        self.name, self.source, self.label = name, source, label
        if not isinstance(data, dict):
            raise self.error(
                None,
                f"= {_toml(data)} is {_kind(data)}, not a table: give its keys in a section or as {{ key = value }}",
            )
        self.data: dict[str, Any] = data

    def where(self, key: str | None) -> str:
        section = self.label or (f"[{_printable(self.name)}]" if self.name else "top level")
        return f"{self.source}: {section}" + (f" {_printable(key)}" if key else "")

    def error(self, key: str | None, message: str) -> ProblemFileError:
        return ProblemFileError(f"{self.where(key)}: {message}")

    def check_keys(self, allowed: set[str]) -> None:
        for key in self.data:
            if key in allowed:
                continue
            hint = ""
            if f"{key}_deg" in allowed:
                hint = f"; angles are given in degrees in keys ending _deg: write {key}_deg"
            else:
                close = [a for a in sorted(allowed) if a.startswith(key[:3])]
                if close:
                    hint = f"; did you mean {', '.join(close)}?"
            raise self.error(key, f"unknown key{hint} (allowed: {', '.join(sorted(allowed))})")

    def has(self, key: str) -> bool:
        return key in self.data

    def table(self, key: str) -> _Section:
        return _Section(self.data[key], f"{self.name}.{key}" if self.name else key, self.source)

    def text(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing: give a string")
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise self.error(key, f"= {value!r}: expected a string")
        return value

    def numbers(self, key: str, value: Any, expected: str, unit: str = "") -> Any:
        """``value`` with every number, at any depth of nesting, as a float.

        Only TOML integers and floats are numbers: a boolean, a string (even ``"2e7"``), a
        table or a date anywhere inside raises, naming the entry. Integers too large for
        a float become infinity, for the finiteness checks to reject.
        """

        def walk(item: Any, index: tuple[int, ...]) -> Any:
            if isinstance(item, list):
                return [walk(x, (*index, i)) for i, x in enumerate(item)]
            if isinstance(item, bool) or not isinstance(item, int | float):
                entry = f"entry {''.join(f'[{i}]' for i in index)} = " if index else "= "
                hint = "; write the number without quotes" if isinstance(item, str) and _is_float(item) else ""
                raise self.error(key, f"{entry}{_toml(item)} is {_kind(item)}: expected {expected}{hint}")
            try:
                number = float(item)
            except OverflowError:
                return math.inf if item > 0 else -math.inf
            return number

        return walk(value, ())

    def array(self, key: str, shape: tuple[int, ...], unit: str, default: Any = None) -> NDArray[np.float64]:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give {_shape_words(shape)} in {unit}")
            return np.array(default, dtype=float)
        value = self.data[key]
        numbers = self.numbers(key, value, f"{_shape_words(shape)} in {unit}", unit)
        try:
            arr = np.array(numbers, dtype=float)
        except (TypeError, ValueError):
            raise self.error(key, f"= {_toml(value)}: expected {_shape_words(shape)} in {unit}") from None
        if arr.shape != shape:
            raise self.error(key, f"has shape {arr.shape}, expected {_shape_words(shape)} in {unit}")
        if not np.all(np.isfinite(arr)):
            raise self.error(key, f"= {_toml(value)}: every entry must be a finite number")
        self._check_turn(key, value, arr)
        self._check_magnitude(key, value, arr, unit)
        return arr

    def _check_magnitude(self, key: str, value: Any, arr: Any, unit: str) -> None:
        """Numbers of absurd magnitude are a slip of units, named before they overflow the matrices."""
        if key in _OWN_LIMITS:
            return
        a = np.abs(np.asarray(arr, dtype=float))
        bad = (a > MAX_MAGNITUDE) | ((a > 0) & (a < MIN_MAGNITUDE))
        if np.any(bad):
            index = np.unravel_index(int(np.argmax(bad)), a.shape) if a.ndim else ()
            entry = f"entry {''.join(f'[{i}]' for i in index)} = " if index else "= "
            shown = float(np.asarray(arr, dtype=float)[index]) if index else value
            raise self.error(
                key,
                f"{entry}{_toml(shown)} {unit.split(' (')[0]} is beyond any hexapod in SI units (magnitudes from "
                f"{MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}, or 0): check the units",
            )

    def _check_turn(self, key: str, value: Any, arr: Any) -> None:
        """Angles in degrees beyond one turn are a units slip (radians? an exponent?), not a design."""
        if key.endswith("_deg") and key not in _OWN_ANGLE_CHECKS and np.any(np.abs(arr) > 360.0):
            raise self.error(key, f"= {_toml(value)}: angles are in degrees and must lie within +-360")

    def number(
        self,
        key: str,
        unit: str,
        default: float | None = None,
        *,
        positive: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        expected: str = "",
    ) -> float:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give a number in {unit}")
            return default
        value = self.data[key]
        expected = expected or f"a finite number in {unit}"
        if isinstance(value, list):
            raise self.error(key, f"= {_toml(value)} is an array: expected {expected}")
        number = self.numbers(key, value, expected, unit)
        if not math.isfinite(number):
            raise self.error(key, f"= {_toml(value)}: expected {expected}")
        self._check_turn(key, value, number)
        if positive and number <= 0:
            raise self.error(key, f"= {_toml(value)}: must be positive ({unit})")
        if minimum is not None and number < minimum:
            raise self.error(key, f"= {_toml(value)}: must be >= {minimum} ({unit})")
        if maximum is not None and number > maximum:
            raise self.error(key, f"= {_toml(value)}: must be at most {maximum:g} {unit}: check the units")
        if maximum is None:
            self._check_magnitude(key, value, number, unit)
        return float(number)

    def per_leg(self, key: str, unit: str, default: float | None = None) -> NDArray[np.float64]:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give one number for every leg or six numbers, in {unit}")
            return np.full(6, default)
        if not isinstance(self.data[key], list):
            return np.full(6, self.number(key, unit, expected=f"one number for every leg or six numbers, in {unit}"))
        return self.array(key, (6,), unit)

    def integer(self, key: str, default: int, *, minimum: int, maximum: int | None = None) -> int:
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(key, f"= {_toml(value)}: expected a whole number >= {minimum}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"= {_toml(value)}: expected a whole number <= {maximum:_}: give a smaller one")
        return int(value)

    def boolean(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"= {value!r}: expected true or false")
        return value

    def build(self, key: str | None, make: Callable[[], Any]) -> Any:
        """Run a constructor; its own errors gain the file and section."""
        try:
            return make()
        except ProblemFileError:
            raise
        except StewartOptError as exc:
            raise self.error(key, str(exc)) from None


def _toml(value: Any) -> str:
    """``value`` written as in the file (``true``, ``"text"``), for messages."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:60] + "..." + text[-12:]


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return "text"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, int | float):
        return "a number"
    return f"a {type(value).__name__}"


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _shape_words(shape: tuple[int, ...]) -> str:
    if len(shape) == 1:
        return f"a list of {shape[0]} numbers"
    return "a " + "x".join(str(n) for n in shape) + " array (a list of lists)"


def _rotation(section: _Section, key: str) -> NDArray[np.float64]:
    R = section.array(key, (3, 3), "a rotation matrix (rows)")
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > FILE_ROTATION_TOL or np.linalg.det(R) <= 0:
        raise section.error(
            key,
            f"is not a rotation (max |R^T R - I| = {err:.1e}, det = {np.linalg.det(R):.4f}): give an orthonormal "
            "matrix with det +1, or use rpy_deg",
        )
    if err > ROTATION_TOL:
        U, _, Vt = np.linalg.svd(R)  # nearest rotation, for matrices rounded in the file
        R = U @ Vt
    return R


def _orientation(
    section: _Section, rpy_key: str, matrix_key: str, default: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """The rotation given by ``rpy_key`` or ``matrix_key``; ``default`` (the identity when None) if neither."""
    if section.has(rpy_key) and section.has(matrix_key):
        raise section.error(matrix_key, f"and {rpy_key} are both given: give one orientation")
    if section.has(matrix_key):
        return _rotation(section, matrix_key)
    if section.has(rpy_key):
        return rpy_to_matrix(np.deg2rad(section.array(rpy_key, (3,), "degrees")))
    return np.eye(3) if default is None else default


def _geometry(s: _Section) -> Geometry:
    family = s.text("family") if s.has("family") else None
    if family is not None and family not in FAMILIES:
        raise s.error(
            "family",
            f"= {family!r} is unknown: choose one of {', '.join(FAMILIES)}, or leave family out and give base_points",
        )
    s.check_keys(_GEOMETRY[family])
    if family == "semi_regular":
        args = (
            s.number("base_radius", "m", positive=True),
            s.number("platform_radius", "m", positive=True),
            np.deg2rad(_pair_angle_deg(s, "base_pair_angle_deg")),
            np.deg2rad(_pair_angle_deg(s, "platform_pair_angle_deg")),
            s.number("height", "m", positive=True),
        )
        return s.build(None, lambda: semi_regular(*args))  # type: ignore[no-any-return]
    if family == "cubic":
        edge = s.number("edge", "m", positive=True)
        return s.build("edge", lambda: cubic(edge))  # type: ignore[no-any-return]
    a = s.array("base_points", (6, 3), "m (world frame)")
    b = s.array("platform_points", (6, 3), "m (platform frame)")
    home_position = s.array("home_position", (3,), "m", default=[0.0, 0.0, 0.0])
    home_R = _orientation(s, "home_rpy_deg", "home_rotation_matrix")
    shared = s.boolean("shared_joints", False)
    return s.build(None, lambda: Geometry(a, b, Poses(home_position, home_R), shared))  # type: ignore[no-any-return]


def _pair_angle_deg(s: _Section, key: str) -> float:
    angle = s.number(key, "degrees")
    if not 0 <= angle < 120:
        raise s.error(
            key,
            f"= {_toml(s.data[key])} degrees: the angle between the two joints of a pair must lie in [0, 120) "
            "degrees (0 makes them one shared joint; the pairs are 120 degrees apart)",
        )
    return angle


def _body(s: _Section) -> RigidBody:
    s.check_keys(_BODY)
    mass = s.number("mass", "kg", positive=True, minimum=MASS_RANGE[0], maximum=MASS_RANGE[1])
    com = s.array("com", (3,), "m (platform frame)", default=[0.0, 0.0, 0.0])
    principal = [key for key in ("principal_inertia", "principal_axes_rpy_deg") if s.has(key)]
    if s.has("inertia") and principal:
        raise s.error(
            "inertia",
            f"and {' and '.join(principal)} are both given: give the tensor (inertia) or the principal moments "
            "(principal_inertia, with principal_axes_rpy_deg), not both",
        )
    if s.has("inertia"):
        inertia = s.array("inertia", (3, 3), "kg m^2 (about the centre of mass, platform axes)")
        return s.build("inertia", lambda: RigidBody(mass, inertia, com))  # type: ignore[no-any-return]
    if not s.has("principal_inertia"):
        raise s.error(None, "needs inertia (3x3, kg m^2) or principal_inertia (3 numbers, kg m^2)")
    moments = s.array("principal_inertia", (3,), "kg m^2")
    axes = np.deg2rad(s.array("principal_axes_rpy_deg", (3,), "degrees", default=[0.0, 0.0, 0.0]))
    return s.build(  # type: ignore[no-any-return]
        "principal_inertia", lambda: RigidBody.from_principal(mass, moments, com, axes)
    )


def _cylinder(s: _Section, kind: str, stroke: NDArray[np.float64] | None) -> dict[str, float]:
    """Chamber geometry from bore and rod diameters (m); travel and retracted length
    default to the stroke."""
    size = MAX_CYLINDER_SIZE
    bore = s.number("bore", "m", positive=True, maximum=size)
    rod = s.number("rod_diameter", "m", positive=True, maximum=size)
    if rod >= bore:
        raise s.error("rod_diameter", f"= {rod!r} m is not smaller than the bore {bore!r} m: check the diameters")
    if stroke is None and not (s.has("travel") and s.has("retracted_length")):
        raise s.error(None, f"the {kind} cylinder needs travel and retracted_length (m), or [legs] stroke")
    retracted = s.number(
        "retracted_length", "m", None if stroke is None else float(stroke[0]), positive=True, maximum=size
    )
    travel = s.number(
        "travel", "m", None if stroke is None else float(stroke[1] - stroke[0]), positive=True, maximum=size
    )
    return {
        "cap_area": math.pi * bore**2 / 4,
        "rod_area": math.pi * (bore**2 - rod**2) / 4,
        "travel": travel,
        "retracted_length": retracted,
        "cap_dead_volume": s.number("cap_dead_volume", "m^3", 0.0, minimum=0.0),
        "rod_dead_volume": s.number("rod_dead_volume", "m^3", 0.0, minimum=0.0),
    }


def _actuator(s: _Section, stroke: NDArray[np.float64] | None) -> Actuator | None:
    """The ``[legs]`` actuator model (None for the paper's spring)."""
    kind = s.text("actuator", "spring")
    if kind not in ACTUATORS:
        raise s.error("actuator", f"= {kind!r} is unknown: choose one of {', '.join(ACTUATORS)}")
    for other in ("hydraulic", "pneumatic"):
        if s.has(other) and other != kind:
            raise s.error(other, f"is given but actuator = {kind!r}: set actuator = {other!r} or remove [legs.{other}]")
    if kind == "spring":
        return None
    if not s.has(kind):
        raise s.error(kind, f"is missing: actuator = {kind!r} needs a [legs.{kind}] table (see docs/problem-file.md)")
    if s.has("stiffness"):
        raise s.error("stiffness", f"is given with actuator = {kind!r}: the {kind} model gives it; remove it")
    t = s.table(kind)
    t.check_keys(_HYDRAULIC if kind == "hydraulic" else _PNEUMATIC)
    chambers = _cylinder(t, kind, stroke)
    if kind == "hydraulic":
        modulus = t.number("bulk_modulus", "Pa", positive=True)
        return t.build(None, lambda: HydraulicActuator(**chambers, bulk_modulus=modulus))  # type: ignore[no-any-return]
    n = t.number("polytropic_index", "(1 isothermal to 1.4 adiabatic)", 1.4, positive=True)
    p1 = t.number("cap_pressure", "Pa (absolute)", positive=True)
    p2 = t.number("rod_pressure", "Pa (absolute)", positive=True)
    return t.build(  # type: ignore[no-any-return]
        None, lambda: PneumaticActuator(**chambers, polytropic_index=n, cap_pressure=p1, rod_pressure=p2)
    )


def _damper(s: _Section) -> float:
    """Leg damping (N s/m) of the ``[legs.damper]`` table: a through-rod hydraulic dashpot."""
    t = s.table("damper")
    t.check_keys(_DAMPER)
    bore = t.number("bore", "m", positive=True)
    rod = t.number("rod_diameter", "m", 0.0, minimum=0.0)
    if rod >= bore:
        raise t.error("rod_diameter", f"= {rod!r} m is not smaller than the bore {bore!r} m: check the diameters")
    orifice = [key for key in ("flow", "pressure_drop") if t.has(key)]
    if t.has("flow_pressure_coefficient") == bool(orifice) or len(orifice) == 1:
        raise t.error(
            None,
            "give flow_pressure_coefficient (m^3/(s Pa)), or flow (m^3/s) and pressure_drop (Pa) of a turbulent "
            "orifice at the operating point",
        )
    if orifice:
        q0, dp0 = t.number("flow", "m^3/s", positive=True), t.number("pressure_drop", "Pa", positive=True)
        c = turbulent_flow_pressure_coefficient(q0, dp0)
    else:
        c = t.number("flow_pressure_coefficient", "m^3/(s Pa)", positive=True)
    return orifice_damping(math.pi * (bore**2 - rod**2) / 4, c)


def _joints(s: _Section) -> FlexureJoints:
    """The ``[legs.joints]`` table: flexure joints' stiffness and damping, each >= 0, zero if not given."""
    t = s.table("joints")
    t.check_keys(set(_JOINTS))
    if not t.data:
        raise t.error(None, f"is empty: give at least one of {', '.join(_JOINTS)} (N m/rad, N m s/rad)")
    values = {}
    for key, unit in _JOINTS.items():
        v = t.per_leg(key, unit, 0.0)
        scalar = not isinstance(t.data.get(key), list)
        limit = MAX_JOINT_DAMPING if unit == "N m s/rad" else MAX_JOINT_STIFFNESS
        for bad, why in ((v < 0, "must be >= 0 (0 is a free rotation)"), (v >= limit, None)):
            if np.any(bad):
                i = int(np.argmax(bad))
                where = key if scalar else f"{key}[{i}]"
                why = why or (
                    f"is far beyond any flexure: give less than {limit:.0e} {unit} (check the units: {unit}; "
                    "real flexures are about 1 to 1e4)"
                )
                raise t.error(where, f"= {float(v[i])!r} {unit}: {why}")
        values[key] = v
    return t.build(None, lambda: FlexureJoints(**values))  # type: ignore[no-any-return]


def _extensions(top: _Section, legs: _Section, actuator: Actuator | None) -> ModelExtensions | None:
    friction = load = joints = None
    if legs.has("joints"):
        joints = _joints(legs)
    if legs.has("friction"):
        t = legs.table("friction")
        t.check_keys(_FRICTION)
        base, platform = t.per_leg("base", "N m s/rad", 0.0), t.per_leg("platform", "N m s/rad", 0.0)
        friction = t.build(None, lambda: JointFriction(base, platform))
    if top.has("load"):
        t = top.table("load")
        t.check_keys(_LOAD)
        load = StaticLoad(
            t.array("gravity", (3,), "m/s^2 (world frame)", default=[0.0, 0.0, -9.81]),
            t.array("force", (3,), "N (world frame)", default=[0.0, 0.0, 0.0]),
            t.array("force_point", (3,), "m (platform frame)", default=[0.0, 0.0, 0.0]),
        )
    ext = ModelExtensions(actuator, friction, load, joints)
    return None if ext.empty else ext


def _legs(s: _Section, geometry: Geometry) -> tuple[Legs, StrutInertia | None, Limits, Actuator | None]:
    s.check_keys(_LEGS)
    stroke = s.array("stroke", (2,), "m ([min, max] leg length)") if s.has("stroke") else None
    actuator = _actuator(s, stroke)
    if actuator is None:
        k = _leg_values(s, "stiffness", "N/m", None, positive=True, below=MAX_LEG_STIFFNESS)
    else:
        home = leg_lengths(geometry, geometry.home)[0]
        k = s.build("actuator", lambda: actuator.stiffness(home))
        if stroke is None:  # the cylinder's travel is the stroke
            stroke = np.array([actuator.retracted_length, actuator.retracted_length + actuator.travel])
    if s.has("damper"):
        given = [key for key in ("damping", "xi") if s.has(key)]
        if given:
            raise s.error(given[0], "and [legs.damper] are both given: the damper sets the damping; give one of them")
        damper = _damper(s)
        return (*_legs_rest(s, s.build("damper", lambda: Legs(k, np.full(6, damper))), stroke), actuator)
    if s.has("damping") and s.has("xi"):
        raise s.error("xi", "and damping are both given: give damping (N s/m per leg) or xi = delta/k (s)")
    if s.has("xi"):
        xi = s.number("xi", "s", minimum=0.0)
        if xi * k.max() >= MAX_LEG_DAMPING:
            raise s.error(
                "xi",
                f"= {_toml(s.data['xi'])} s gives leg damping xi k = {xi * k.max():.3g} N s/m, more than "
                f"{MAX_LEG_DAMPING:.0e} N s/m: give xi in seconds (delta/k, typically a few milliseconds)",
            )
        legs = s.build("xi", lambda: Legs.proportional(k, xi))
    else:
        delta = _leg_values(s, "damping", "N s/m", 0.0, positive=False, below=MAX_LEG_DAMPING)
        legs = s.build("damping", lambda: Legs(k, delta))
    return (*_legs_rest(s, legs, stroke), actuator)


def _legs_rest(s: _Section, legs: Legs, stroke: NDArray[np.float64] | None) -> tuple[Legs, StrutInertia | None, Limits]:
    struts = None
    if s.has("strut"):
        t = s.table("strut")
        t.check_keys(_STRUT)
        units = {"mass": "kg", "com": "m", "inertia": "kg m^2"}
        values = {key: t.per_leg(key, units[key.split("_")[1]], default=0.0) for key in sorted(_STRUT)}
        struts = t.build(None, lambda: StrutInertia(**values))

    def angle(key: str) -> float | None:
        if not s.has(key):
            return None
        degrees = s.number(key, "degrees")
        if not 0 < degrees <= 180:
            raise s.error(
                key,
                f"= {_toml(s.data[key])} degrees: the largest angle a joint may turn from its home direction "
                "must lie in (0, 180] degrees",
            )
        return float(np.deg2rad(degrees))

    base_angle, platform_angle = angle("base_joint_max_angle_deg"), angle("platform_joint_max_angle_deg")
    limits = s.build("stroke", lambda: Limits(stroke, base_angle, platform_angle))
    return legs, struts, limits


def _leg_values(
    s: _Section, key: str, unit: str, default: float | None, *, positive: bool, below: float
) -> NDArray[np.float64]:
    """One value per leg, positive (or >= 0) and below an upper bound that catches unit slips."""
    values = s.per_leg(key, unit, default)
    scalar = not isinstance(s.data.get(key), list)
    bad = values <= 0 if positive else values < 0
    if np.any(bad):
        i = int(np.argmax(bad))
        raise s.error(
            key if scalar else f"{key}[{i}]",
            f"= {float(values[i])!r} {unit}: must be {'positive' if positive else '>= 0'}",
        )
    if np.any(values >= below):
        i = int(np.argmax(values >= below))
        raise s.error(
            key if scalar else f"{key}[{i}]",
            f"= {float(values[i])!r} {unit} is far beyond any real leg: give less than {below:.0e} {unit} "
            f"(check the units: {unit})",
        )
    return values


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
    times, positions, rotations, sections = [], [], [], []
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
            rest = _Section({k: v for k, v in item.items() if k != "time"}, t.name, s.source, label)
            pose = _pose(rest, geometry, check_base=False)
        sections.append(t)
        positions.append(pose.position[0])
        rotations.append(pose.rotation[0])
    step = s.number("trajectory_step", "s", positive=True) if s.has("trajectory_step") else None
    waypoints = s.build("trajectory", lambda: Poses(np.array(positions), np.array(rotations)))
    _check_listed_above_base(sections, geometry, waypoints)
    grid, poses = s.build("trajectory", lambda: interpolate_trajectory(np.array(times), waypoints, step))
    return s.build("trajectory", lambda: Workspace(poses=poses, times=grid))  # type: ignore[no-any-return]


def _workspace(s: _Section, geometry: Geometry, rows: tuple[str, list[int]] | None = None) -> Workspace:
    s.check_keys(_WORKSPACE)
    if s.has("trajectory_step") and not s.has("trajectory"):
        raise s.error("trajectory_step", "needs a trajectory: give trajectory = [...] or a CSV file name")
    if s.has("trajectory"):
        return _trajectory(s, geometry, rows)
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


def _bounds(s: _Section, key: str, unit: str, *, positive: bool = False) -> tuple[float, float]:
    """``[low, high]`` with low < high; with ``positive``, low > 0 (a range searched on a log scale)."""
    r = s.array(key, (2,), f"{unit} ([low, high])")
    if r[0] >= r[1]:
        raise s.error(key, f"= {r.tolist()} needs low < high: did you swap the lower and upper bounds?")
    if positive and r[0] <= 0:
        raise s.error(
            key, f"= {r.tolist()} {unit}: both bounds must be positive (the range is searched on a log scale)"
        )
    return float(r[0]), float(r[1])


_REGION_KEYS = {
    "fixed": {"region"},
    "circle": {"region", "angle_range_deg"},
    "annulus": {"region", "angle_range_deg", "radius"},
    "disc": {"region", "angle_range_deg", "radius"},
    "box": {"region", "offset"},
}


def _region(s: _Section) -> Region:
    s.check_keys(_REGION)
    kind = s.text("region", "fixed")
    if kind in _REGION_KEYS:
        extra = sorted(set(s.data) - _REGION_KEYS[kind])
        if extra:
            raise s.error(
                extra[0], f"does not apply to region = {kind!r} (it takes {', '.join(sorted(_REGION_KEYS[kind]))})"
            )
    if kind == "disc":
        radius = s.number("radius", "m", positive=True)
        return s.build("region", lambda: Region("annulus", _angle_range(s), (0.0, radius)))  # type: ignore[no-any-return]
    if kind not in ("fixed", "circle", "annulus", "box"):
        raise s.error("region", f"= {kind!r} is unknown: choose fixed, circle, annulus, disc or box")
    radius_range = _bounds(s, "radius", "m") if kind == "annulus" else None
    offset = None
    if kind == "box":
        off = s.array("offset", (3, 2), "m ([[dx_min, dx_max], [dy_min, dy_max], [dz_min, dz_max]] around each joint)")
        if np.any(off[:, 0] > off[:, 1]):
            raise s.error("offset", f"= {off.tolist()} has a min > max: did you swap the lower and upper bounds?")
        offset = tuple((float(lo), float(hi)) for lo, hi in off)
    return s.build(  # type: ignore[no-any-return]
        "region",
        lambda: Region(kind, _angle_range(s), radius_range, offset),  # type: ignore[arg-type]
    )


def _angle_range(s: _Section) -> tuple[float, float]:
    return _bounds(s, "angle_range_deg", "degrees") if s.has("angle_range_deg") else (-30.0, 30.0)


def _design(s: _Section, geometry: Geometry, legs: Legs, geometry_section: _Section) -> DesignSpace:
    s.check_keys(_DESIGN)
    family = s.text("family")
    if family not in ("semi_regular", "layout"):
        raise s.error("family", f"= {family!r} is unknown: choose semi_regular or layout")
    bounds: dict[str, tuple[float, float]] = {}
    start_values: dict[str, float] = {}
    if family == "semi_regular":
        if geometry_section.data.get("family") != "semi_regular":
            raise s.error("family", 'semi_regular needs [geometry] family = "semi_regular" as the start design')
        for name in SEMI_REGULAR_PARAMETERS:
            start_values[name] = float(geometry_section.data[name])
            if s.has(name):
                unit = "degrees" if name.endswith("_deg") else "m"
                bounds[name] = _bounds(s, name, unit)
                why = semi_regular_range_problem(name, *bounds[name])
                if why is not None:
                    raise s.error(name, f"= {_toml(s.data[name])} {unit}: {why}")
    else:
        for name in SEMI_REGULAR_PARAMETERS:
            if s.has(name):
                raise s.error(name, "belongs to family semi_regular; a layout design moves joints ([design.base])")
    xi = _bounds(s, "xi", "s", positive=True) if s.has("xi") else None
    stiffness = _bounds(s, "stiffness", "N/m", positive=True) if s.has("stiffness") else None
    if stiffness is not None and stiffness[1] >= MAX_LEG_STIFFNESS:
        raise s.error(
            "stiffness",
            f"= {list(stiffness)} N/m: the upper bound must be below {MAX_LEG_STIFFNESS:.0e} N/m, far beyond any "
            "real leg (check the units: N/m)",
        )
    inclination = (
        s.number("max_leg_inclination_deg", "degrees", positive=True) if s.has("max_leg_inclination_deg") else None
    )
    return s.build(  # type: ignore[no-any-return]
        None,
        lambda: DesignSpace(
            start=geometry,
            legs=legs,
            family=family,  # type: ignore[arg-type]
            semi_regular_bounds=bounds,
            start_values=start_values,
            base=_region(s.table("base")) if s.has("base") else Region(),
            platform=_region(s.table("platform")) if s.has("platform") else Region(),
            symmetry=s.text("symmetry", "none"),  # type: ignore[arg-type]
            xi=xi,
            stiffness=stiffness,
            per_leg_stiffness=s.boolean("per_leg_stiffness", False),
            min_joint_spacing=s.number("min_joint_spacing", "m", 0.0, minimum=0.0),
            max_leg_inclination=None if inclination is None else float(np.deg2rad(inclination)),
        ),
    )


def _optimize(s: _Section) -> OptimizeSettings:
    s.check_keys(_OPTIMIZE)
    constraints = []
    items = s.data.get("constraints", [])
    if not isinstance(items, list):
        raise s.error("constraints", 'must be an array of tables, e.g. [{ name = "stroke", max = 0.1 }]')
    for n, item in enumerate(items):
        t = _Section(item, f"optimize.constraints[{n}]", s.source)
        t.check_keys(_CONSTRAINT)
        name = t.text("name")
        low = t.number("min", "the measure's unit") if t.has("min") else None
        high = t.number("max", "the measure's unit") if t.has("max") else None
        constraints.append(t.build("name", functools.partial(Bound, name, low, high)))
    objectives: tuple[str, ...] = ()
    if s.has("objectives"):
        if s.has("objective"):
            raise s.error("objectives", "is given with objective: keep one (objectives = [...] for a front)")
        items = s.data["objectives"]
        if isinstance(items, list) and len(items) < 2:
            raise s.error(
                "objectives",
                f'= {_toml(items)}: give two or more measures for a front, or one as objective = "..."',
            )
        if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
            raise s.error("objectives", f'= {items!r}: give a list of measure names, e.g. ["min_xi", "footprint"]')
        for name in items:
            s.build("objectives", functools.partial(measure, name))
        objectives = tuple(items)
    objective = objectives[0] if objectives else s.text("objective", "margin")
    s.build("objective", lambda: measure(objective))
    return s.build(  # type: ignore[no-any-return]
        None,
        lambda: OptimizeSettings(
            objective=objective,
            objectives=objectives,
            xi_cost=s.number("xi_cost", "the objective's unit per second", 0.0, minimum=0.0),
            constraints=tuple(constraints),
            workspace_samples=s.integer("workspace_samples", 256, minimum=1, maximum=MAX_OPTIMIZE_SAMPLES),
            trials=s.integer("trials", 200, minimum=1),
            sampler=s.text("sampler", "nsga2" if objectives else "auto"),
            seed=s.integer("seed", 0, minimum=0),
            polish=s.boolean("polish", True),
        ),
    )


def _report(s: _Section) -> ReportSettings:
    s.check_keys(_REPORT)
    if not s.has("heatmap_axes"):
        return ReportSettings()
    items = s.data["heatmap_axes"]
    if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
        raise s.error("heatmap_axes", f'= {items!r}: give two axis names, e.g. ["x", "roll_deg"]')
    for name in items:
        if name in ("roll", "pitch", "yaw"):
            raise s.error("heatmap_axes", f"{name!r}: angles are named with _deg here: {name}_deg")
    file_names = {"x": "x", "y": "y", "z": "z", "roll_deg": "roll", "pitch_deg": "pitch", "yaw_deg": "yaw"}
    axes: Any = tuple(file_names.get(x, x) for x in items)  # ReportSettings checks there are two
    return s.build("heatmap_axes", lambda: ReportSettings(axes))  # type: ignore[no-any-return]


def _analysis(s: _Section) -> AnalysisSettings:
    s.check_keys(_ANALYSIS)
    point = s.array("point", (3,), "m (platform frame)", default=[0.0, 0.0, 0.0])
    if np.abs(point).max() > MAX_COORDINATE:
        raise s.error("point", f"= {point.tolist()} m: beyond {MAX_COORDINATE:.0e} m of the platform: check the units")
    band: tuple[float, float] | None = None
    if s.has("band_hz"):
        lo, hi = s.array("band_hz", (2,), "Hz")
        if lo <= 0 or hi <= lo:
            raise s.error("band_hz", f"= {plain([lo, hi])}: give [low, high] with 0 < low < high (Hz), e.g. [0.5, 500]")
        # the limits frf applies, here at once: an optimiser's every trial would fail on them
        band = check_band((float(lo), float(hi)), f"{s.where('band_hz')} =", ProblemFileError)
    count = s.integer("frequencies", 400, minimum=2, maximum=MAX_FREQUENCIES)
    scale = s.number("length_scale", "m", positive=True) if s.has("length_scale") else None
    return AnalysisSettings(point, band, count, scale)


def _tolerances(s: _Section) -> Tolerances:
    s.check_keys(_TOLERANCES)
    values: dict[str, Any] = {}
    for key in ("stiffness", "damping", "mass", "inertia"):
        if s.has(key):
            values[key] = s.number(key, "fraction", minimum=0.0, maximum=0.999)
    if s.has("joint_position"):
        values["joint_position"] = s.number("joint_position", "m", minimum=0.0, maximum=1.0)
    if s.has("coverage"):
        values["coverage"] = s.number("coverage", "fraction", positive=True, maximum=0.999999)
    if s.has("distribution"):
        values["distribution"] = s.text("distribution")
    builds = s.integer("builds", 1000, minimum=1, maximum=MAX_BUILDS)
    if builds > MAX_FILE_BUILDS:
        raise s.error(
            "builds",
            f"= {builds}: at most {MAX_FILE_BUILDS:,} builds are run from a problem file (each is checked over the "
            f"workspace, so {builds:,} would take hours; 1000 give a 99 % coverage to within about 0.3 %): give "
            "fewer builds",
        )
    values["builds"] = builds
    values["seed"] = s.integer("seed", 0, minimum=0, maximum=2**63 - 1)
    if s.has("poses"):
        # every build is checked at every feasible sample now: a subset could pass a build that rings
        warnings.warn(
            f"{s.where('poses')} = {plain(s.data['poses'])} is no longer used: every build is checked at every "
            "feasible workspace sample and its own refined worst pose; delete the key",
            StewartOptWarning,
            stacklevel=2,
        )
    return s.build(None, lambda: Tolerances(**values))


def _check_stroke(s: _Section, geometry: Geometry, pose: Poses, limits: Limits, what: str) -> None:
    if limits.stroke is None:
        return
    if not check_limits(geometry, pose, Limits(limits.stroke)).ok[0]:
        lengths = leg_lengths(geometry, pose)[0]
        raise s.error(
            "stroke",
            f"= {limits.stroke.tolist()} m, but at the {what} the legs measure "
            f"[{', '.join(f'{x:.4f}' for x in lengths)}] m: widen the stroke or move the joints",
        )


#: Where the rows of a table read into the document came from: the file's name as given and the
#: line of each row (leg or waypoint), by section.
_Rows = dict[str, tuple[str, list[int]]]


def _resolve_tables(data: dict[str, Any], source: str, path: Path | None) -> tuple[dict[str, Any], list[str], _Rows]:
    """The document with ``[geometry] joints_csv`` and a ``[workspace] trajectory`` file read
    into it (paths relative to the problem file's folder), the files read, and their rows' lines."""
    geometry, workspace = data.get("geometry"), data.get("workspace")
    wants_joints = isinstance(geometry, dict) and "joints_csv" in geometry
    wants_path = isinstance(workspace, dict) and isinstance(workspace.get("trajectory"), str)
    if not (wants_joints or wants_path):
        return data, [], {}
    folder = path.parent if path is not None else Path.cwd()
    resolved = copy.deepcopy(data)
    used: list[str] = []
    rows: _Rows = {}
    if wants_joints:
        g = resolved["geometry"]
        name = g.pop("joints_csv")
        where = f"{source}: [geometry] joints_csv"
        if not isinstance(name, str) or not name:
            raise ProblemFileError(f'{where} = {name!r}: give the CSV file\'s name, e.g. "joints.csv"')
        clash = [k for k in ("base_points", "platform_points", "family") if k in g]
        if clash:
            raise ProblemFileError(f"{where} and {', '.join(clash)} are both given: give the joints one way")
        try:
            points, lines = read_joints_table(folder / name)
        except ProblemFileError as exc:
            raise ProblemFileError(f"{where} = {name!r}: {exc}") from None
        g.update(points)
        used.append(name)
        rows["geometry"] = (name, lines)
    if wants_path:
        w = resolved["workspace"]
        name = w["trajectory"]
        try:
            w["trajectory"], lines = read_trajectory_table(folder / name)
        except ProblemFileError as exc:
            raise ProblemFileError(f"{source}: [workspace] trajectory = {name!r}: {exc}") from None
        used.append(name)
        rows["workspace"] = (name, lines)
    return resolved, used, rows


def _joints_from(rows: _Rows, exc: ProblemFileError) -> ProblemFileError:
    """A geometry error about joints read from a CSV, with the line each joint named came from."""
    if "geometry" not in rows:
        return exc
    name, lines = rows["geometry"]
    message = str(exc)
    named = sorted(
        {int(i) for i in re.findall(r"(?:base|platform)_points\[(\d)\]", message)}
        | {int(i) for pair in re.findall(r"\blegs? (\d)(?: and (\d))?", message) for i in pair if i}
    )
    if not named:
        return ProblemFileError(f"{message} (the joints are read from {name})")
    where = ", ".join(f"{i} on line {lines[i]}" for i in named)
    return ProblemFileError(f"{message} (the joints are read from {name}: index {where})")


def parse_problem(data: dict[str, Any], source: str = "<problem>", text: str = "", path: Path | None = None) -> Problem:
    """Build a :class:`Problem` from a parsed TOML document; errors name ``source``.

    ``[geometry] joints_csv`` and a ``[workspace] trajectory`` file name are read (relative
    to ``path``'s folder) into the document; the problem's ``text`` and ``data`` are then
    that self-contained document, so a run's copy of the file needs nothing beside it.
    """
    data, used, rows = _resolve_tables(data, source, path) if isinstance(data, dict) else (data, [], {})
    if used:
        import tomli_w

        text = f"# {source}, with {', '.join(used)} read into it by stewart-opt\n" + tomli_w.dumps(data)
    top = _Section(data, "", source)
    top.check_keys(_TOP)
    for required in ("geometry", "body", "legs"):
        if not top.has(required):
            raise ProblemFileError(f"{source}: the [{required}] section is missing: add it (see docs/problem-file.md)")
    try:
        geometry = _geometry(top.table("geometry"))
    except ProblemFileError as exc:
        raise _joints_from(rows, exc) from None
    body = _body(top.table("body"))
    legs_section = top.table("legs")
    legs, struts, limits, actuator = _legs(legs_section, geometry)
    extensions = _extensions(top, legs_section, actuator)
    _check_stroke(legs_section, geometry, geometry.home, limits, "home pose")
    pose = _pose(top.table("pose"), geometry) if top.has("pose") else geometry.home
    _check_stroke(legs_section, geometry, pose, limits, "analysis pose ([pose])")
    workspace = _workspace(top.table("workspace"), geometry, rows.get("workspace")) if top.has("workspace") else None
    design = None
    if top.has("design"):
        geometry_table = top.table("geometry")
        design = _design(top.table("design"), geometry, legs, geometry_table)
    if design is not None and design.stiffness is not None and actuator is not None:
        raise ProblemFileError(
            f"{source}: [design] stiffness cannot be free with [legs] actuator = {legs_section.text('actuator')!r}: "
            "the actuator model sets the leg stiffness; remove [design] stiffness"
        )
    settings = _optimize(top.table("optimize")) if top.has("optimize") else OptimizeSettings()
    if top.has("optimize") and design is None:
        raise ProblemFileError(f"{source}: [optimize] needs a [design] section saying what the optimiser may change")
    if settings.xi_cost > 0 and (design is None or design.xi is None):
        raise ProblemFileError(
            f"{source}: [optimize] xi_cost applies only with a free damping ratio: add [design] xi = [low, high] (s)"
        )
    name = top.text("name", Path(source).stem if path else "problem")
    problem = Problem(
        name=name,
        description=top.text("description", ""),
        geometry=geometry,
        body=body,
        legs=legs,
        struts=struts,
        limits=limits,
        pose=pose,
        workspace=workspace,
        path=path,
        text=text,
        design=design,
        optimize=settings,
        data=data,
        extensions=extensions,
        report=_report(top.table("report")) if top.has("report") else ReportSettings(),
        analysis=_analysis(top.table("analysis")) if top.has("analysis") else AnalysisSettings(),
        **_tolerance_fields(top),
    )
    _warn_implausible_lengths(top, problem)
    return problem


#: A length more than this many times the platform's own size (its largest joint radius or leg
#: length) is taken for a slip of units, mm where m go, and warned of: it is legal, but no design.
IMPLAUSIBLE_RATIO = 10.0
#: A joint position tolerance above this fraction of the shortest leg or of the closest two
#: joints of a plate is warned of the same way (50 mm on a 1 m platform is 0.05 m typed for 0.05 mm).
IMPLAUSIBLE_TOLERANCE = 0.1


def _implausible(
    s: _Section, key: str, length: float, reference: float, what: str, *, ratio: float = IMPLAUSIBLE_RATIO
) -> None:
    """Warn in one line when ``length`` (m, what ``key`` gives) exceeds ``ratio`` times ``reference`` (m),
    ``what`` names the reference: the one rule for lengths implausible against the platform's size."""
    if not length > ratio * reference:
        return
    share = f"{ratio:g} times" if ratio >= 1 else f"{100 * ratio:g} % of"
    given = _toml(s.data[key]) if key in s.data else ""
    given = given if len(given) <= 40 else ""  # a trajectory's waypoints: the length says enough
    warnings.warn(
        f"{s.where(key)}{f' = {given} m' if given else ''}: {length:.4g} m is more than {share} {what}, "
        f"{reference:.4g} m: did you give mm? (lengths are in m)",
        StewartOptWarning,
        stacklevel=4,
    )


def _warn_implausible_lengths(top: _Section, p: Problem) -> None:
    """Lengths that are legal but orders of magnitude off the platform's own size, each a warning."""
    g = p.geometry
    home_legs = leg_lengths(g, g.home)[0]
    size = max(g.scale, float(home_legs.max()))
    platform = "the platform's size (its largest joint radius or leg length)"
    home = g.home.position[0]
    if top.has("analysis"):
        s = top.table("analysis")
        if s.has("point"):
            _implausible(s, "point", float(np.linalg.norm(p.analysis.point)), size, platform)
        if s.has("length_scale") and p.analysis.length_scale is not None:
            _implausible(s, "length_scale", p.analysis.length_scale, size, platform)
    if top.table("body").has("com"):
        _implausible(top.table("body"), "com", float(np.linalg.norm(p.body.com)), size, platform)
    load = p.extensions.load if p.extensions is not None else None
    if load is not None and top.table("load").has("force_point"):
        _implausible(top.table("load"), "force_point", float(np.linalg.norm(load.force_point)), size, platform)
    if top.has("pose") and top.table("pose").has("position"):
        away = float(np.linalg.norm(p.pose.position[0] - home))
        _implausible(top.table("pose"), "position", away, size, f"{platform}, from the home position")
    legs = top.table("legs")
    for table in ("hydraulic", "pneumatic", "damper"):
        if legs.has(table):
            t = legs.table(table)
            for key in ("bore", "rod_diameter"):
                if t.has(key):
                    _implausible(t, key, t.number(key, "m"), size, platform)
    if legs.has("strut") and p.struts is not None:
        t = legs.table("strut")
        for key in ("cylinder_com", "rod_com"):
            if t.has(key):
                _implausible(t, key, float(np.max(getattr(p.struts, key))), float(home_legs.max()), "the longest leg")
    if p.workspace is not None:
        _warn_implausible_workspace(top.table("workspace"), p, size, platform)
    if p.tolerances is not None and top.table("tolerances").has("joint_position"):
        d = np.linalg.norm(g.base_points[:, None] - g.base_points[None], axis=-1)
        e = np.linalg.norm(g.platform_points[:, None] - g.platform_points[None], axis=-1)
        gaps = np.concatenate([d[np.triu_indices(6, 1)], e[np.triu_indices(6, 1)]])
        spacing = float(gaps[gaps > 0].min()) if np.any(gaps > 0) else np.inf
        reference = min(float(home_legs.min()), spacing)
        what = "the shortest leg" if reference < spacing else "the closest two joints of a plate"
        _implausible(
            top.table("tolerances"),
            "joint_position",
            p.tolerances.joint_position,
            reference,
            what,
            ratio=IMPLAUSIBLE_TOLERANCE,
        )
    if p.design is not None:
        s = top.table("design")
        if s.has("min_joint_spacing"):
            _implausible(s, "min_joint_spacing", p.design.min_joint_spacing, size, platform)
        for name, (_low, high) in p.design.semi_regular_bounds.items():
            if not name.endswith("_deg"):
                _implausible(s, name, high, size, platform)


def _warn_implausible_workspace(s: _Section, p: Problem, size: float, platform: str) -> None:
    """Workspace ranges or poses farther from home than any leg could reach, each a warning."""
    workspace, g = p.workspace, p.geometry
    assert workspace is not None
    stroke = p.limits.stroke
    reach = max(size, float(stroke[1])) if stroke is not None else size
    what = platform if stroke is None or reach == size else "the longest leg the stroke allows"
    for i, key in enumerate(("x", "y", "z")):
        if s.has(key):
            _implausible(s, key, float(np.abs(workspace.bounds[i]).max()), reach, what)
    if workspace.poses is not None:
        key = "trajectory" if s.has("trajectory") else "poses"
        away = np.linalg.norm(workspace.poses.position - g.home.position[0], axis=1)
        _implausible(s, key, float(away.max()), reach, f"{what}, from the home position (its farthest pose)")


def _tolerance_fields(top: _Section) -> dict[str, Any]:
    if not top.has("tolerances"):
        return {}
    return {"tolerances": _tolerances(top.table("tolerances"))}


#: The largest problem file read, bytes: a problem file is a few kB; a path such as
#: /dev/zero or a multi-gigabyte file by mistake must not fill the memory.
MAX_PROBLEM_BYTES = 16 * 2**20


def _read_problem_text(path: Path) -> str:
    """The file's text (UTF-8, a byte-order mark allowed), at most :data:`MAX_PROBLEM_BYTES`."""
    try:
        if path.is_dir():
            raise ProblemFileError(f"{path}: is a folder, not a problem file: give the path of a .toml file")
        if path.exists() and not path.is_file() and not path.is_char_device():
            # a FIFO or socket would block the read until someone writes to it
            raise ProblemFileError(f"{path}: is not a regular file (a pipe or socket): give the path of a .toml file")
    except OSError as exc:  # a name too long, a path through a file
        raise ProblemFileError(f"{str(path)[:80]}...: cannot be read ({exc.strerror or exc})") from None
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_PROBLEM_BYTES + 1)
    except FileNotFoundError:
        raise ProblemFileError(f"{path}: no such file: check the path") from None
    except OSError as exc:
        raise ProblemFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_PROBLEM_BYTES:
        raise ProblemFileError(
            f"{path}: is larger than {MAX_PROBLEM_BYTES // 2**20} MiB, which no problem file is: check the path"
        )
    try:
        return raw.decode("utf-8-sig")  # a byte-order mark, as some editors write, is read
    except UnicodeDecodeError as exc:
        raise ProblemFileError(f"{path}: cannot be read as UTF-8 text ({exc})") from None


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file.

    Raises
    ------
    ProblemFileError
        The file is missing, is not TOML, or has a wrong, missing or unknown key; the
        message names the file, the key and the fix.
    """
    if not isinstance(path, str | os.PathLike):
        raise ProblemFileError(f"path = {path!r} ({type(path).__name__}): give the problem file's path, a str or Path")
    path = Path(path)
    text = _read_problem_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: is not valid TOML ({exc}): check the syntax") from None
    except RecursionError:  # tomllib recurses per level of nested arrays and inline tables
        raise ProblemFileError(f"{path}: nests arrays or tables too deeply to be a problem file") from None
    except ValueError as exc:  # an integer of thousands of digits: Python refuses to convert it
        raise ProblemFileError(f"{path}: holds a number no problem file has ({exc}): check the values") from None
    return parse_problem(data, str(path), text, path)
