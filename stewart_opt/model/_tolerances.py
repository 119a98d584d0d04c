"""Manufacturing tolerances of a platform, and seeded draws of the platforms they allow."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .._validate import plain, real_number
from ..errors import OptionError
from ._geometry import MAX_COORDINATE, Geometry
from ._matrices import Legs, RigidBody
from ._platform import Platform

__all__ = ["Tolerances", "DISTRIBUTIONS", "MAX_BUILDS", "draw_builds"]

DISTRIBUTIONS = ("uniform", "normal")
#: The most builds of one Monte Carlo run (each is a full workspace evaluation).
MAX_BUILDS = 1_000_000


@dataclass(frozen=True)
class Tolerances:
    """How far each built platform may differ from its design (``[tolerances]``).

    Parameters
    ----------
    joint_position : float
        m, +- on every coordinate of every joint centre (base and platform), independently.
    stiffness, damping : float
        Fractions, +- on each leg's ``k_i`` and ``delta_i``, independently (0.05 is +-5 %).
    mass, inertia : float
        Fractions, +- on the mass and on the inertia tensor as a whole (one factor per build).
    distribution : {"uniform", "normal"}
        Uniform within the +- band, or normal with the band at 3 standard deviations.
    builds : int
        Monte Carlo builds.
    seed : int
        Seed of the draws: the same seed gives the same builds.
    coverage : float
        The fraction of builds the reported ``xi`` must over-damp (0.99: 99 %).
    """

    joint_position: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    mass: float = 0.0
    inertia: float = 0.0
    distribution: Literal["uniform", "normal"] = "uniform"
    builds: int = 1000
    seed: int = 0
    coverage: float = 0.99

    def __post_init__(self) -> None:
        jp = real_number("joint_position", self.joint_position, "m")
        if not 0 <= jp <= MAX_COORDINATE:
            raise OptionError(f"tolerance joint_position = {jp!r} m: give a length >= 0 in metres (e.g. 1e-4)")
        for name in ("stiffness", "damping", "mass", "inertia"):
            value = real_number(name, getattr(self, name), "fraction")
            if not 0 <= value < 1:
                raise OptionError(
                    f"tolerance {name} = {value!r}: give a fraction from 0 to below 1 (0.05 is +-5 %), not percent"
                )
        if self.distribution not in DISTRIBUTIONS:
            raise OptionError(
                f"tolerance distribution = {self.distribution!r}: choose one of {', '.join(DISTRIBUTIONS)}"
            )
        if (
            isinstance(self.builds, bool)
            or not isinstance(self.builds, int | np.integer)
            or not (1 <= self.builds <= MAX_BUILDS)
        ):
            raise OptionError(f"builds = {plain(self.builds)}: give a whole number from 1 to {MAX_BUILDS:_}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise OptionError(f"seed = {plain(self.seed)}: give a whole number >= 0")
        coverage = real_number("coverage", self.coverage, "fraction")
        if not 0 < coverage < 1:
            raise OptionError(f"coverage = {coverage!r}: give a fraction between 0 and 1, e.g. 0.99")

    @property
    def empty(self) -> bool:
        """No tolerance at all: every build is the design."""
        return not any((self.joint_position, self.stiffness, self.damping, self.mass, self.inertia))

    def bands(self, platform: Platform) -> NDArray[np.float64]:
        """The +- band of each of the 55 sensitivity parameters (see ``parameter_names``), in
        their units; the inertia band is per component, the tensor's relative band."""
        legs, body = platform.legs, platform.body
        pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
        return np.concatenate(
            [
                np.full(36, self.joint_position),
                self.stiffness * legs.stiffness,
                self.damping * legs.damping,
                [self.mass * body.mass],
                [self.inertia * abs(body.inertia[a, b]) for a, b in pairs],
            ]
        )


def _unit(rng: np.random.Generator, shape: tuple[int, ...], distribution: str) -> NDArray[np.float64]:
    """Draws scaled so that the band is +-1: uniform on [-1, 1], or normal with sigma 1/3."""
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, shape)
    return rng.normal(0.0, 1.0 / 3.0, shape)


def _first_of_each_joint(points: NDArray[np.float64]) -> NDArray[np.intp]:
    """For each leg, the first leg whose joint centre coincides with its own."""
    tol = 1e-9 * max(float(np.abs(points).max()), 1e-300)
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return np.argmax(d <= tol, axis=1)


def draw_builds(platform: Platform, tolerances: Tolerances, builds: int | None = None) -> list[Platform]:
    """``builds`` (default ``tolerances.builds``) platforms drawn within the tolerances, seeded.

    Every build draws, in this order, 36 joint-coordinate errors, 6 stiffness and 6 damping
    factors, a mass factor and an inertia factor, so a build's draw does not depend on how
    many builds follow it.
    """
    n = tolerances.builds if builds is None else int(builds)
    rng = np.random.default_rng(tolerances.seed)
    t, g, legs, body = tolerances, platform.geometry, platform.legs, platform.body
    # a joint two legs share is one part: it moves as one
    first = [_first_of_each_joint(g.base_points), _first_of_each_joint(g.platform_points)]
    out = []
    for _ in range(n):
        e = _unit(rng, (50,), t.distribution)
        base = g.base_points + t.joint_position * e[:18].reshape(6, 3)[first[0]]
        plat = g.platform_points + t.joint_position * e[18:36].reshape(6, 3)[first[1]]
        geometry = Geometry(base, plat, home=g.home, shared_joints=g.shared_joints)
        built_legs = Legs(legs.stiffness * (1 + t.stiffness * e[36:42]), legs.damping * (1 + t.damping * e[42:48]))
        built_body = RigidBody(body.mass * (1 + t.mass * e[48]), body.inertia * (1 + t.inertia * e[49]), body.com)
        out.append(platform.replace(geometry=geometry, legs=built_legs, body=built_body))
    return out
