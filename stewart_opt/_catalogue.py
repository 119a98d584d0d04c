"""The catalogue of design measures: objectives and constraints, each written once.

Every entry has a name, a sense (``max`` or ``min`` is better), a unit, and a batched
evaluation on a design over a pose set. The optimisers pick entries by name; the SDP
layer will express the convex ones as cvxpy constraints next to these evaluations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ._analysis import slowest_decay_rate
from ._criteria import equivalent_margin, workspace_damping_scale, workspace_mu_min
from ._geometry import Geometry, leg_lines
from ._modal import natural_frequencies, slowest_decay
from ._model import Legs, ModelExtensions, RigidBody, StrutInertia, assemble, is_proportional
from ._poses import Poses
from ._workspace import Limits, limit_excess
from .errors import OptionError, SingularConfigurationError

__all__ = ["Measure", "MEASURES", "DesignEvaluation", "measure", "Bound"]


class DesignEvaluation:
    """A design over a pose set, computing each quantity once and only when asked.

    Parameters
    ----------
    geometry, body, legs, struts
        The design (``legs`` must have one ratio ``xi``).
    poses : Poses
        The workspace poses, P of them.
    limits : Limits
        Stroke and joint angle limits.
    extensions : ModelExtensions, optional
        Actuators, joint friction, static load. With any of them D is not ``xi K`` and
        the damping measures come from Duffin's criterion (:func:`damping_scale`): the
        margin is ``4 (1/s^2 - 1)`` with ``s`` the least factor on the legs' damping, which
        is the paper's margin when ``D = xi K``.
    """

    def __init__(
        self,
        geometry: Geometry,
        body: RigidBody,
        legs: Legs,
        poses: Poses,
        limits: Limits | None = None,
        struts: StrutInertia | None = None,
        extensions: ModelExtensions | None = None,
    ) -> None:
        self.geometry, self.body, self.legs, self.poses = geometry, body, legs, poses
        self.limits = limits or Limits()
        self.struts = struts
        self.extensions = extensions
        self.proportional = is_proportional(legs, extensions)
        # Friction changes D only: the compiled frequency kernel (constant k) still applies.
        self._paper_stiffness = extensions is None or (extensions.actuator is None and extensions.load is None)
        #: ``delta/k`` when common to the legs (None when they differ: Duffin's measures only).
        self.xi: float | None = legs.xi

    @cached_property
    def excess(self) -> dict[str, NDArray[np.float64]]:
        """Per-pose excess over each limit (see :func:`limit_excess`), with ``lengths``."""
        return limit_excess(self.geometry, self.poses, self.limits)

    @cached_property
    def lengths(self) -> NDArray[np.float64]:
        """Leg lengths ``(P, 6)``, m."""
        return self.excess["lengths"]

    @cached_property
    def mu(self) -> NDArray[np.float64]:
        """All frequencies ``(P, 6)``, rad/s (numpy path)."""
        m = assemble(self.geometry, self.body, self.legs, self.poses, self.struts, self.extensions)
        return natural_frequencies(m.K, m.N)

    @cached_property
    def worst(self) -> tuple[float, int]:
        """``(mu_min, index)``: the lowest frequency over the poses (rad/s) and where."""
        if "mu" in self.__dict__ or not self._paper_stiffness:
            i = int(np.argmin(self.mu[:, 0]))
            return float(self.mu[i, 0]), i
        mu2, i, _ = workspace_mu_min(self.geometry, self.body, self.legs, self.poses, struts=self.struts)
        return float(np.sqrt(mu2)), i

    @property
    def mu_min(self) -> float:
        return self.worst[0]

    def _xi(self) -> float:
        if self.xi is None:
            raise OptionError("this measure needs legs with one ratio xi = delta/k: give [legs] xi or a free xi")
        return self.xi

    @cached_property
    def damping_scale(self) -> float:
        """The least factor on the legs' damping that over-damps every pose (Duffin)."""
        if self.proportional:
            xi = self._xi()
            return 2.0 / (xi * self.mu_min) if xi > 0 else np.inf
        scale = workspace_damping_scale(
            self.geometry, self.body, self.legs, self.poses, struts=self.struts, extensions=self.extensions
        )
        return float(scale.max())

    @property
    def margin(self) -> float:
        """``xi^2 mu_min^2 - 4``; with D not ``xi K``, ``4 (1/s^2 - 1)`` (the same when D = xi K)."""
        if self.proportional:
            return self._xi() ** 2 * self.mu_min**2 - 4.0
        return float(equivalent_margin(self.damping_scale))

    @property
    def min_xi(self) -> float:
        """The least ``xi`` (delta_i = xi k_i) over-damped at every pose, s."""
        return 2.0 / self.mu_min if self.proportional else self.damping_scale * self._xi()

    @property
    def settling_rate(self) -> float:
        """The slowest decay rate ``min |Re lambda|`` over the poses, 1/s."""
        if self.proportional:
            return slowest_decay_rate(self.mu, self._xi())
        m = assemble(self.geometry, self.body, self.legs, self.poses, self.struts, self.extensions)
        return slowest_decay(m.K, m.D, m.N)


@dataclass(frozen=True)
class Measure:
    """One catalogue entry.

    Attributes
    ----------
    name : str
    sense : {"max", "min"}
        Which way is better.
    unit : str
    description : str
    evaluate : callable
        ``DesignEvaluation -> float``.
    """

    name: str
    sense: Literal["max", "min"]
    unit: str
    description: str
    evaluate: Callable[[DesignEvaluation], float]

    @property
    def direction(self) -> Literal["maximize", "minimize"]:
        return "maximize" if self.sense == "max" else "minimize"


def _actuator_force(e: DesignEvaluation) -> float:
    # Leg forces f balance a wrench W = J^T f, J the rows w_i; moments are scaled by the
    # platform radius so that a "unit wrench" mixes N and N m consistently.
    J = leg_lines(e.geometry, e.poses)
    ell = max(float(np.linalg.norm(e.geometry.platform_points[:, :2], axis=1).max()), 1e-12)
    try:
        JinvT = np.linalg.inv(np.swapaxes(J, -1, -2))
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "the leg lines are linearly dependent at some pose: no leg forces balance every wrench", pose_index=-1
        ) from None
    scaled = JinvT * np.array([ell, ell, ell, 1.0, 1.0, 1.0])
    return float(np.linalg.norm(scaled, axis=-1).max())


def _footprint(e: DesignEvaluation) -> float:
    a = e.geometry.base_points[:, :2]
    return float(np.linalg.norm(a - a.mean(axis=0), axis=1).max())


MEASURES: dict[str, Measure] = {
    m.name: m
    for m in (
        Measure(
            "margin",
            "max",
            "1",
            "worst over-damping margin xi^2 mu_min^2 - 4 over the poses (4 (1/s^2 - 1) beyond the paper)",
            lambda e: e.margin,
        ),
        Measure("min_xi", "min", "s", "xi* = 2 / mu_min over the poses (Duffin beyond the paper)", lambda e: e.min_xi),
        Measure(
            "fundamental_frequency",
            "max",
            "Hz",
            "lowest natural frequency over the poses",
            lambda e: e.mu_min / (2 * np.pi),
        ),
        Measure(
            "settling_rate",
            "max",
            "1/s",
            "slowest decay rate |Re lambda| over the poses at the design's xi",
            lambda e: e.settling_rate,
        ),
        Measure(
            "isotropy",
            "min",
            "1",
            "worst ratio mu_max / mu_min over the poses",
            lambda e: float(np.max(e.mu[:, -1] / e.mu[:, 0])),
        ),
        Measure(
            "stroke",
            "min",
            "m",
            "largest leg length range needed to cover the poses",
            lambda e: float(np.max(e.lengths.max(axis=0) - e.lengths.min(axis=0))),
        ),
        Measure(
            "actuator_force",
            "min",
            "N/N",
            "worst leg force per unit wrench (moments over the platform radius) over the poses",
            _actuator_force,
        ),
        Measure("footprint", "min", "m", "radius of the base joints about their centroid", _footprint),
    )
}


def measure(name: str) -> Measure:
    """The catalogue entry ``name``; an unknown name lists the valid ones."""
    try:
        return MEASURES[name]
    except KeyError:
        raise OptionError(f"unknown measure {name!r}: choose one of {', '.join(MEASURES)}") from None


@dataclass(frozen=True)
class Bound:
    """A constraint on a catalogue measure: ``low <= value <= high`` (either may be None)."""

    name: str
    low: float | None = None
    high: float | None = None

    def __post_init__(self) -> None:
        measure(self.name)
        if self.low is None and self.high is None:
            raise OptionError(f"constraint on {self.name} needs min or max")
        if self.low is not None and self.high is not None and self.low > self.high:
            raise OptionError(f"constraint on {self.name}: min {self.low} > max {self.high}: did you swap them?")

    def violation(self, value: float) -> float:
        """Relative violation, <= 0 when satisfied (Optuna's convention)."""
        out = -np.inf
        # relative to the threshold, or to the value when the threshold is 0 (margin >= 0)
        if self.low is not None:
            out = max(out, (self.low - value) / max(abs(self.low), abs(value), 1e-12))
        if self.high is not None:
            out = max(out, (value - self.high) / max(abs(self.high), abs(value), 1e-12))
        return float(out)
