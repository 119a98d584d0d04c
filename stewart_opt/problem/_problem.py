"""What a problem file becomes: the :class:`Problem` and the settings of its run sections."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._results import Summary, summary_html, summary_repr
from ..errors import OptionError, ProblemFileError
from ..model import (
    AXES,
    Geometry,
    Legs,
    Limits,
    ModelExtensions,
    Platform,
    Poses,
    RigidBody,
    StrutInertia,
    Tolerances,
    Workspace,
)
from ._measures import Bound, measure
from ._space import DesignSpace

__all__ = [
    "Problem",
    "OptimizeSettings",
    "ReportSettings",
    "AnalysisSettings",
    "OPTIMIZE_SAMPLERS",
    "MULTI_OBJECTIVE_SAMPLERS",
    "motion_reason",
]


#: Black-box samplers by name; ``auto`` is CMA-ES started from the problem's own design.
OPTIMIZE_SAMPLERS = ("auto", "cmaes", "tpe", "nsga2", "random")
#: The samplers that can search for a Pareto front (TPE is Optuna's multi-objective TPE);
#: ``auto`` is the epsilon-constraint front for two objectives (NSGA-II fills it), NSGA-II
#: for more.
MULTI_OBJECTIVE_SAMPLERS = ("auto", "nsga2", "tpe", "random")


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
        of :data:`MULTI_OBJECTIVE_SAMPLERS` (``auto`` by default), take no ``xi_cost``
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
    levels : tuple of float
        Levels of the second of two objectives, in its unit, that an epsilon-constraint
        front solves besides those it places (a footprint a designer must keep).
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
    levels: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        measure(self.objective)
        object.__setattr__(self, "objectives", tuple(self.objectives))
        object.__setattr__(self, "levels", tuple(float(x) for x in self.levels))
        if self.levels and len(self.objectives) != 2:
            raise OptionError(
                f"levels = {list(self.levels)}: levels belong to a front of two objectives "
                "(objectives = [a, b]); for one objective give a constraint instead"
            )
        if not all(np.isfinite(self.levels)):
            raise OptionError(f"levels = {list(self.levels)}: every level must be a finite number")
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
                f"{', '.join(MULTI_OBJECTIVE_SAMPLERS)} (auto, the default for objectives = [...], is the "
                "epsilon-constraint front)"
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


@dataclass(frozen=True, eq=False, repr=False)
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

    @cached_property
    def platform(self) -> Platform:
        """The platform the file describes: geometry, body, legs, struts and model extensions
        (one value, built once; ``dataclasses.replace`` on the problem builds a new one)."""
        return Platform(self.geometry, self.body, self.legs, self.struts, self.extensions)

    def _summary(self) -> Summary:
        ws = self.workspace
        rows: list[tuple[str, Any, str]] = [
            ("description", self.description, ""),
            ("file", str(self.path) if self.path else None, ""),
            ("mass", self.body.mass, "kg"),
            ("leg stiffness", self.legs.stiffness, "N/m"),
            ("leg damping", self.legs.damping, "N s/m"),
            ("stroke", self.limits.stroke, "m"),
            ("model adds", ", ".join(self.extensions.describe()) if self.extensions is not None else "", ""),
        ]
        if ws is not None:
            kind = f"{len(ws.poses)} listed poses" if ws.poses is not None else f"{ws.samples} {ws.sampler} samples"
            rows.append(("workspace", kind, ""))
        if self.design is not None:
            rows.append(("design parameters", ", ".join(p.name for p in self.design.parameters), ""))
            rows.append(("objectives", ", ".join((self.optimize or OptimizeSettings()).names), ""))
        return Summary(
            "Problem", self.name, [r for r in rows if r[1] is not None and not isinstance(r[1], str) or r[1]]
        )

    def __repr__(self) -> str:
        return summary_repr(self._summary())

    def _repr_html_(self) -> str:
        return summary_html(self._summary())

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


def motion_reason(problem: Problem) -> str | None:
    """Why a bound or refinement built on the platform held still does not cover ``problem``'s
    measures, or None when it does.

    Along a ``[workspace] trajectory`` the platform moves on (``dynamics = true``), the
    optimiser measures the moving platform (frozen time, the motion's terms in): its margin may
    lie above or below the quasi-static one, so a bound on the quasi-static margin bounds nothing.
    """
    ws = problem.workspace
    if ws is None or ws.motion is None:
        return None
    return (
        "the platform moves along its [workspace] trajectory (dynamics = true) and the optimiser measures it "
        "moving, which the quasi-static model behind the bound does not cover: set [workspace] dynamics = false "
        "for the quasi-static problem and its bound"
    )
