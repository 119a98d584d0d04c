"""The catalogue of design measures: objectives and constraints, each written once.

Every entry has a name, a sense (``max`` or ``min`` is better), a unit, and a batched
evaluation on a design over a pose set. The optimisers pick entries by name; the SDP
layer will express the convex ones as cvxpy constraints next to these evaluations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionError, SingularConfigurationError
from ..model import leg_lines

if TYPE_CHECKING:  # the evaluation needs the analysis layer; naming its entries does not
    from ._evaluation import DesignEvaluation

__all__ = ["Measure", "MEASURES", "MU_MIN_MEASURES", "MOVING_MEASURES", "measure", "Bound"]

#: The catalogue entries monotone in the worst ``mu_min^2`` over the poses (on the paper's
#: model): the ones the SDP refinement and the geometry relaxation can bound and improve.
MU_MIN_MEASURES: tuple[str, ...] = ("margin", "min_xi", "fundamental_frequency")

#: The entries measured on the moving platform along a ``[workspace] trajectory`` with
#: ``dynamics = true`` (frozen time, the motion's terms in); the others stay those of the
#: path's poses held still (the leg lengths, the frequency response, the isotropy).
MOVING_MEASURES: tuple[str, ...] = ("margin", "min_xi", "fundamental_frequency", "settling_rate")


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


def _worst(values: NDArray[np.float64], *, largest: bool) -> float:
    # NaN (no isolation within the band) is the worst an isolation frequency can be
    v = np.where(np.isnan(values), np.inf, values)
    return float(v.max() if largest else v.min())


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
            lambda e: e.fundamental_frequency_hz,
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
        Measure(
            "peak_transmissibility",
            "min",
            "1",
            "largest transmissibility gain from base motion over the band and the poses ([analysis])",
            lambda e: _worst(e.frequency.peak_transmissibility, largest=True),
        ),
        Measure(
            "isolation_frequency",
            "min",
            "Hz",
            "frequency above which the transmissibility gain stays below 1, highest over the poses",
            lambda e: _worst(e.frequency.isolation_frequency_hz, largest=True),
        ),
        Measure(
            "peak_compliance",
            "min",
            "m/N",
            "largest dynamic compliance at the [analysis] point over the band and the poses",
            lambda e: _worst(e.frequency.peak_compliance, largest=True),
        ),
        Measure(
            "static_stiffness",
            "max",
            "N/m",
            "least static stiffness at the [analysis] point in any direction over the poses",
            lambda e: float(np.min(e.frequency.static_stiffness)),
        ),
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
