"""The evaluable design objective: a point of a design space, evaluated on a problem's poses.

:class:`DesignObjective` turns parameter values into an :class:`Outcome` (objective values,
constraint violations, catalogue measures, feasibility and its reason). The black-box search,
the SDP refinements and the shared-study workers all evaluate designs through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._results import Result
from ..errors import OptionError, ProblemFileError, StewartOptError
from ..model import NominalMotion, Poses, Workspace
from ._evaluation import DesignEvaluation
from ._file import OptimizeSettings, Problem
from ._measures import Measure, measure
from ._space import Design, DesignSpace, Parameter

__all__ = ["Outcome", "DesignObjective", "PENALTY", "check_damping", "ranking_value"]

#: Added (in the study's bad direction) to the objective of an infeasible design, times
#: one plus its total relative violation, for the searches without constraint handling
#: (CMA-ES's ranking, the Nelder-Mead polish): they rank every infeasible design below every
#: feasible one, and nearer-feasible ones higher. Only :attr:`Outcome.value` holds it: a
#: study records the real objective values and the constraint values (see ``record_outcome``).
PENALTY = 1.0e6


def ranking_value(objective: float | None, sign: float, violation: float) -> float:
    """The value a search without constraint handling ranks a design by.

    Parameters
    ----------
    objective : float or None
        The design's objective (in its own unit); None or not finite counts as 0.
    sign : float
        1 for an objective to maximise, -1 for one to minimise.
    violation : float
        The design's total relative violation, the sum of its positive constraint values
        (0 for a feasible design).

    Returns
    -------
    float
        ``objective`` for a feasible design; for an infeasible one the objective moved by
        ``PENALTY * (1 + violation)`` the bad way.
    """
    value = objective if objective is not None and np.isfinite(objective) else 0.0
    if violation <= 0:
        return float(value)
    return float(value - sign * PENALTY * (1.0 + violation))


@dataclass(frozen=True, eq=False)
class Outcome(Result):
    """What one design evaluation found.

    Attributes
    ----------
    value : float
        The ranking value of the first objective (:func:`ranking_value`): the objective
        (with the xi cost), or for an infeasible design the objective moved by
        ``PENALTY * (1 + total violation)`` the bad way, for the searches without constraint
        handling (the Nelder-Mead polish). A study records ``objectives`` and the constraints.
    objective : float or None
        The objective with the xi cost, None when it could not be computed.
    feasible : bool
    violations : dict
        Constraint name -> relative violation (positive means broken).
    measures : dict
        Catalogue values computed for the design (objective and constrained measures).
    reason : str
        Empty, or which constraints the design broke and why.
    values : tuple of float
        The ranking value of each objective (``(value,)`` for one objective).
    objectives : tuple of float or None
        Each objective, None where it could not be computed.
    evaluated : bool
        Whether the design could be evaluated: False for a degenerate layout, a singular
        pose or a NaN (its trial is FAIL, with ``reason``); True for every feasible design
        and for an infeasible one whose objectives and constraints all have values (its
        trial is COMPLETE with the real objectives and its constraint values).
    """

    value: float
    objective: float | None
    feasible: bool
    violations: dict[str, float]
    measures: dict[str, float]
    reason: str
    values: tuple[float, ...] = ()
    objectives: tuple[float | None, ...] = ()
    evaluated: bool = True

    @property
    def constraints(self) -> tuple[float, ...]:
        """The constraint values in the order of ``DesignObjective.constraint_names``
        (``> 0`` broken), as a study records them."""
        return tuple(self.violations.values())


class DesignObjective:
    """Evaluates points of a design space for one problem and its optimiser settings.

    The workspace is sampled once (Sobol, ``workspace_samples`` poses, the problem's
    seed, plus the box's corners, where the worst pose usually lies) as offsets from the
    home pose, so designs with different home heights are compared over the same
    motions. Every sampled pose must respect the stroke and joint limits: a design that
    cannot reach the whole workspace is infeasible. Along a ``[workspace] trajectory`` the
    platform moves on (``dynamics = true``) the poses are the path's instants and the damping
    and frequency measures (:data:`MOVING_MEASURES`) are those of the moving platform. With
    several objectives (``settings.objectives``) every outcome carries one value per objective.
    """

    def __init__(self, problem: Problem, space: DesignSpace, settings: OptimizeSettings) -> None:
        self.problem, self.space, self.settings = problem, space, settings
        #: The objectives' catalogue entries, in order; ``measure`` is the first.
        self.measures: tuple[Measure, ...] = tuple(measure(n) for n in settings.names)
        self.measure: Measure = self.measures[0]
        self.signs = np.array([1.0 if m.sense == "max" else -1.0 for m in self.measures])
        self.sign = float(self.signs[0])
        ws = problem.require_workspace()
        self._explicit: Poses | None = ws.poses
        #: Along a trajectory the platform moves on, the nominal motion: the damping and frequency
        #: measures are then the moving platform's (``MOVING_MEASURES``).
        self._motion: NominalMotion | None = ws.motion
        if ws.motion is not None and problem.struts is not None:  # every design would fail alike
            raise ProblemFileError(
                f"{problem.path or '<problem>'}: [workspace] trajectory with dynamics = true and strut inertia: the "
                "massive legs' own velocity terms are not modelled while moving; drop the legs' strut masses or set "
                "[workspace] dynamics = false (quasi-static)"
            )
        # The worst pose of a box workspace is usually at a corner: always include them.
        self._workspace = Workspace(ws.bounds, "sobol", settings.workspace_samples, ws.seed, corners=True)
        self._offsets = self._workspace.coordinates(self._workspace.unit_samples())
        self._poses_at: tuple[tuple[bytes, bytes], Poses] | None = None
        self.parameters: tuple[Parameter, ...] = space.parameters
        keys = ["geometry", "singular"]
        if space.min_joint_spacing > 0:
            keys.append("joint_spacing")
        if space.max_leg_inclination is not None:
            keys.append("leg_inclination")
        limits = problem.limits
        if limits.stroke is not None:
            keys += ["stroke_min", "stroke_max"]
        if limits.base_joint_max_angle is not None:
            keys.append("base_joint_angle")
        if limits.platform_joint_max_angle is not None:
            keys.append("platform_joint_angle")
        #: ``(push, pull)`` the legs can hold a load with, N (a rated cylinder), or None.
        self.force_limits = problem.platform.leg_force_limits
        if self.force_limits is not None:
            keys.append("leg_force")
        check_damping(problem, space, settings)
        names = [settings.objective, *(bound.name for bound in settings.constraints)]
        if "min_xi" in names and space.xi is None and space.legs.xi is None:
            raise OptionError(
                "min_xi needs legs with one ratio xi = delta/k: give [legs] xi or free xi in [design], or optimise "
                "the margin (Duffin's 4 (1/s*^2 - 1) for any damping)"
            )
        self._bound_keys = _bound_keys(settings.constraints)
        keys += self._bound_keys
        #: The constraint names every outcome reports, in this order.
        self.constraint_names: tuple[str, ...] = tuple(keys)

    def poses(self, design: Design) -> Poses:
        """The evaluation poses of a design (around its own home pose)."""
        if self._explicit is not None:
            return self._explicit
        home = design.geometry.home
        key = (home.position.tobytes(), home.rotation.tobytes())
        if self._poses_at is None or self._poses_at[0] != key:  # a layout family keeps its home
            self._poses_at = (key, self._workspace.poses_at(home, self._offsets))
        return self._poses_at[1]

    def evaluation(self, design: Design) -> DesignEvaluation:
        """The catalogue's view of ``design`` over its evaluation poses."""
        platform = self.problem.platform.replace(geometry=design.geometry, legs=design.legs)
        return DesignEvaluation(
            platform, self.poses(design), self.problem.limits, self.problem.analysis, motion=self._motion
        )

    def limit_terms(self, design: Design, evaluation: DesignEvaluation) -> dict[str, NDArray[np.float64]]:
        """Every term of the layout's own constraints, as fractions of the limit (``> 0``
        broken): joint spacing and leg inclination (one term each), the stroke per pose and
        leg ``(P * 6,)``, the joint angles per pose ``(P,)``, and the leg forces that hold the
        load per pose and leg ``(P * 6,)`` against what a rated cylinder pushes or pulls with.

        Raises what the leg-length computation raises for a degenerate layout.
        """
        space, limits = self.space, self.problem.limits
        out: dict[str, NDArray[np.float64]] = {}
        if space.min_joint_spacing > 0:
            gap = space.joint_spacing(design.geometry)
            out["joint_spacing"] = np.array([(space.min_joint_spacing - gap) / space.min_joint_spacing])
        if space.max_leg_inclination is not None:
            tilt = space.leg_inclination(design.geometry)
            out["leg_inclination"] = np.array([(tilt - space.max_leg_inclination) / space.max_leg_inclination])
        excess = evaluation.excess
        if limits.stroke is not None:
            lo, hi = (float(v) for v in limits.stroke)
            lengths = excess["lengths"].ravel()
            out["stroke_min"] = (lo - lengths) / (hi - lo)
            out["stroke_max"] = (lengths - hi) / (hi - lo)
        for name, limit in (
            ("base_joint_angle", limits.base_joint_max_angle),
            ("platform_joint_angle", limits.platform_joint_max_angle),
        ):
            if limit is not None:
                out[name] = np.asarray(excess[name], dtype=float) / limit
        if self.force_limits is not None:
            out["leg_force"] = force_excess(evaluation.leg_forces, self.force_limits).ravel()
        return out

    def limit_violations(self, design: Design, evaluation: DesignEvaluation) -> dict[str, float]:
        """The worst term of each of :meth:`limit_terms` (``> 0`` broken)."""
        return {name: float(terms.max()) for name, terms in self.limit_terms(design, evaluation).items()}

    def evaluate(self, values: dict[str, float]) -> Outcome:
        """Evaluate the design at ``values``; never raises for a bad design, it is infeasible."""
        violations: dict[str, float] = {}
        measures: dict[str, float] = {}
        reasons: list[str] = []
        try:
            design = self.space.build(values)
        except StewartOptError as exc:
            return self._infeasible(None, {"geometry": 1.0}, measures, f"geometry: {exc}")
        evaluation = self.evaluation(design)
        try:
            violations.update(self.limit_violations(design, evaluation))
            raws = []
            for m in self.measures:
                measures[m.name] = m.evaluate(evaluation)
                raws.append(measures[m.name])
            for key, bound in zip(self._bound_keys, self.settings.constraints, strict=True):
                value = measure(bound.name).evaluate(evaluation)
                measures[bound.name] = value
                violations[key] = bound.violation(value)
            evaluation.mu_min  # noqa: B018 - every objective needs a non-singular design
        except (StewartOptError, np.linalg.LinAlgError) as exc:  # a singular pose or a zero-length leg
            return self._infeasible(None, {**violations, "singular": 1.0}, measures, f"singular: {exc}")
        objectives: list[float | None] = list(raws)
        if self.space.xi is not None and self.settings.xi_cost > 0:  # one objective (several take no xi cost)
            objectives[0] = raws[0] - self.sign * self.settings.xi_cost * design.legs.xi  # type: ignore[operator]
        undefined = [m.name for m, v in zip(self.measures, objectives, strict=True) if v is None or np.isnan(v)]
        undefined += [k for k, v in violations.items() if np.isnan(v)]
        if undefined:  # nothing to rank it by: a failed trial, not an infeasible one
            return self._infeasible(None, violations, measures, f"not a number: {', '.join(undefined)}")
        broken = {k: v for k, v in violations.items() if v > 0}
        for name, v in broken.items():
            reasons.append(f"{name} (by {100 * v:.3g} %)")
        if broken:
            return self._infeasible(objectives, violations, measures, "broke " + ", ".join(reasons))
        done = tuple(float(v) for v in objectives if v is not None)
        return Outcome(done[0], done[0], True, self._complete(violations), measures, "", done, tuple(objectives))

    def _complete(self, violations: dict[str, float]) -> dict[str, float]:
        # Every outcome carries every constraint (Optuna compares them trial to trial).
        return {k: float(np.clip(violations.get(k, -1.0), -1.0, np.inf)) for k in self.constraint_names}

    def _infeasible(
        self,
        objectives: list[float | None] | None,
        violations: dict[str, float],
        measures: dict[str, float],
        reason: str,
    ) -> Outcome:
        """An infeasible outcome; ``objectives`` None: the design could not be evaluated (a failed trial)."""
        total = sum(v for v in violations.values() if v > 0) or 1.0  # NaN alone still ranks it infeasible
        known = objectives if objectives is not None else [None] * len(self.measures)
        values = tuple(ranking_value(v, sign, total) for v, sign in zip(known, self.signs, strict=True))
        complete = self._complete({k: v for k, v in violations.items() if not np.isnan(v)})
        return Outcome(
            values[0], known[0], False, complete, measures, reason, values, tuple(known), objectives is not None
        )

    def to_unit(self, values: dict[str, float]) -> NDArray[np.float64]:
        """Parameter values to the unit cube (log parameters on a log scale)."""
        out = []
        for p in self.parameters:
            v = values[p.name]
            if p.log:
                out.append((np.log(v) - np.log(p.low)) / (np.log(p.high) - np.log(p.low)))
            else:
                out.append((v - p.low) / (p.high - p.low))
        return np.clip(np.array(out), 0.0, 1.0)

    def from_unit(self, u: NDArray[np.float64]) -> dict[str, float]:
        """The inverse of :meth:`to_unit`."""
        u = np.clip(u, 0.0, 1.0)
        out = {}
        for p, x in zip(self.parameters, u, strict=True):
            if p.log:
                out[p.name] = float(np.exp(np.log(p.low) + x * (np.log(p.high) - np.log(p.low))))
            else:
                out[p.name] = float(p.low + x * (p.high - p.low))
        return out


#: The measures that read the damping the legs are given: with none, every layout scores the
#: same (margin -4, settling rate 0). ``min_xi`` is the damping a layout needs and reads none.
DAMPED_MEASURES = ("margin", "settling_rate")


def force_excess(forces: NDArray[np.float64] | None, limits: tuple[float, float]) -> NDArray[np.float64]:
    """How far each leg force goes past its limit, as a fraction of it (``> 0`` broken).

    Parameters
    ----------
    forces : (P, 6) ndarray or None
        Leg forces, N, positive pushing; None (no load): zero.
    limits : (float, float)
        ``(push, pull)``, N, both positive.

    Returns
    -------
    (P, 6) ndarray
        ``max(t / push, -t / pull) - 1``: -1 for an unloaded leg, 0 at either limit.
    """
    push, pull = limits
    t = np.zeros((1, 6)) if forces is None else np.asarray(forces, dtype=float)
    return np.asarray(np.maximum(t / push, -t / pull) - 1.0)


def check_damping(problem: Problem, space: DesignSpace, settings: OptimizeSettings) -> None:
    """Refuse objectives and constraints that read the given damping when there is none.

    Raises
    ------
    ProblemFileError
        When ``margin`` or ``settling_rate`` is an objective or a constraint, ``xi`` is not
        free and nothing damps the platform: no leg damping, joint friction or flexure damping.
    """
    used = [n for n in (*settings.names, *(b.name for b in settings.constraints)) if n in DAMPED_MEASURES]
    if not used or space.xi is not None or np.any(space.legs.damping > 0):
        return
    ext = problem.extensions
    if ext is not None and (ext.friction is not None or _flexure_damping(ext.joints)):
        return  # the joints damp even without leg dampers: the measures still differ between layouts
    name = used[0]
    role = "objective" if name in settings.names else "constraint on"
    flat = "margin = -4" if name == "margin" else "settling_rate = 0 1/s"
    raise ProblemFileError(
        f"[optimize] {role} {name} needs the legs' damping, but [legs] gives none (no xi or damping, or 0): "
        f"every layout would score {flat}; give [legs] xi (s, delta/k) or damping (N s/m), a free xi = [low, high] "
        "in [design], or optimise min_xi, the least xi a layout needs, which reads no damping"
    )


def _flexure_damping(joints: Any) -> bool:
    """Flexure joints with any damping (they add to D whatever the legs' dampers)."""
    if joints is None:
        return False
    names = ("base_bending_damping", "base_torsion_damping", "platform_bending_damping", "platform_torsion_damping")
    return any(np.any(np.asarray(getattr(joints, n, 0.0)) > 0) for n in names)


def _bound_keys(bounds: tuple[Any, ...]) -> list[str]:
    """Constraint names, numbered when one measure has several bounds."""
    names = [b.name for b in bounds]
    return [n if names.count(n) == 1 else f"{n}#{names[:i].count(n) + 1}" for i, n in enumerate(names)]
