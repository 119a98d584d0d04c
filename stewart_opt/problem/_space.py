"""Design spaces: which joint positions, damping ratio and stiffness an optimiser may choose.

A design space maps a point of named, bounded parameters to a concrete design
(:class:`Geometry` and :class:`Legs`). Angles are parameters in degrees, so their names
end in ``_deg`` like every angle a user types; everything else is SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .._validate import plain
from ..errors import OptionError
from ..model import Geometry, Legs, leg_vectors, rotation_z, semi_regular

__all__ = [
    "Parameter",
    "Region",
    "DesignSpace",
    "Design",
    "SEMI_REGULAR_PARAMETERS",
    "REGIONS",
]

SEMI_REGULAR_PARAMETERS = ("base_radius", "platform_radius", "base_pair_angle_deg", "platform_pair_angle_deg", "height")
REGIONS = ("fixed", "circle", "annulus", "box")
#: The largest angle between the two joints of a pair, degrees: the three pairs are 120
#: degrees apart, so a wider pair would overlap its neighbours.
MAX_PAIR_ANGLE_DEG = 120.0
_LENGTH_WORDS = {
    "base_radius": "the base joint circle's radius",
    "platform_radius": "the platform joint circle's radius",
    "height": "the height of the platform joints over the base joints",
}


def semi_regular_range_problem(name: str, low: float, high: float) -> str | None:
    """What is wrong with ``[low, high]`` as the range of semi-regular parameter ``name``, or None.

    Lengths must stay positive over the whole range, and pair angles within
    ``[0, MAX_PAIR_ANGLE_DEG)`` degrees: an optimiser would otherwise spend its trials on
    layouts that cannot be built.
    """
    if name.endswith("_deg"):
        if low < 0 or high >= MAX_PAIR_ANGLE_DEG:
            return (
                f"the angle between the two joints of a pair must lie in [0, {MAX_PAIR_ANGLE_DEG:g}) degrees (the "
                "three pairs are 120 degrees apart; 0 makes one shared joint): give a range within it, e.g. [5, 60]"
            )
        return None
    if low <= 0:
        return (
            f"{_LENGTH_WORDS.get(name, name)} must be positive over the whole range: give a lower bound above 0 m "
            "(lengths are in m)"
        )
    return None


@dataclass(frozen=True)
class Parameter:
    """One free design variable: ``name`` in ``[low, high]`` (units in the name or SI)."""

    name: str
    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.low) and np.isfinite(self.high)) or self.low >= self.high:
            raise OptionError(
                f"design parameter {self.name}: bounds [{self.low}, {self.high}] need low < high "
                "(did you swap the lower and upper bounds?)"
            )
        if self.log and self.low <= 0:
            raise OptionError(f"design parameter {self.name}: a log scale needs positive bounds")


@dataclass(frozen=True)
class Region:
    """Where the joints of one plate may go, around their start positions.

    ``circle``: on the start circle (radius and height kept), each angle free within
    ``angle_range_deg`` of its start; ``annulus``: also the radius free in
    ``radius`` = ``[r_in, r_out]`` (a disc has ``r_in = 0``); ``box``: each joint
    within ``offset`` = ``[[dx], [dy], [dz]]`` ranges (m) of its start position (a
    zero-width range ``[d, d]`` moves the joint by ``d`` and keeps it there);
    ``fixed``: the joints do not move.
    """

    kind: Literal["fixed", "circle", "annulus", "box"] = "fixed"
    angle_range_deg: tuple[float, float] = (-30.0, 30.0)
    radius: tuple[float, float] | None = None
    offset: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.kind not in REGIONS:
            raise OptionError(f"region {self.kind!r} is unknown: choose one of {', '.join(REGIONS)}")
        if self.kind == "annulus" and self.radius is None:
            raise OptionError("an annulus region needs radius = [r_in, r_out] in m")
        if self.kind == "box" and self.offset is None:
            raise OptionError("a box region needs offset = [[dx_min, dx_max], [dy_min, dy_max], [dz_min, dz_max]] in m")
        lo, hi = self.angle_range_deg
        if not (-180.0 <= lo < hi <= 180.0):
            raise OptionError(
                f"angle_range_deg = [{lo}, {hi}]: give -180 <= low < high <= 180 degrees "
                "around each joint's start angle"
            )
        if self.radius is not None and not (0.0 <= self.radius[0] < self.radius[1]):
            raise OptionError(f"radius = {plain(list(self.radius))} m: give 0 <= r_in < r_out")
        if self.offset is not None and any(a > b for a, b in self.offset):
            raise OptionError(f"offset = {plain([list(o) for o in self.offset])} m has a min > max: did you swap them?")


@dataclass(frozen=True, eq=False)
class Design:
    """A concrete design: what one point of a design space stands for."""

    geometry: Geometry
    legs: Legs
    values: dict[str, float]


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """What an optimiser may change, with bounds, and how a point becomes a design.

    Parameters
    ----------
    start : Geometry
        The problem's own layout: the start point, and the fixed values.
    legs : Legs
        The problem's legs (stiffness and damping ratio when those are not free).
    family : {"semi_regular", "layout"}
        ``semi_regular``: the five parameters of :func:`semi_regular` (those in
        ``semi_regular_bounds`` are free, the others keep ``start_values``); ``layout``:
        every joint moves in its plate's :class:`Region`.
    semi_regular_bounds : dict
        ``name -> (low, high)`` for names of :data:`SEMI_REGULAR_PARAMETERS`.
    start_values : dict
        The five semi-regular values of the start design.
    base, platform : Region
        For ``layout``.
    symmetry : {"none", "3-fold"}
        ``3-fold``: joints 0 and 1 of each plate are free; joints ``2k, 2k+1`` are them
        turned by ``120k`` degrees about z.
    xi : (low, high), optional
        A free damping ratio ``delta/k`` (s).
    stiffness : (low, high), optional
        A free leg stiffness (N/m), common to the legs or per leg (``per_leg_stiffness``;
        per pair with 3-fold symmetry).
    min_joint_spacing : float
        Joints of one plate closer than this (m) make the design infeasible.
    max_leg_inclination : float, optional
        Largest angle of a leg from the vertical at home (rad).
    """

    start: Geometry
    legs: Legs
    family: Literal["semi_regular", "layout"] = "layout"
    semi_regular_bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    start_values: dict[str, float] = field(default_factory=dict)
    base: Region = field(default_factory=Region)
    platform: Region = field(default_factory=Region)
    symmetry: Literal["none", "3-fold"] = "none"
    xi: tuple[float, float] | None = None
    stiffness: tuple[float, float] | None = None
    per_leg_stiffness: bool = False
    min_joint_spacing: float = 0.0
    max_leg_inclination: float | None = None

    def __post_init__(self) -> None:
        if self.family not in ("semi_regular", "layout"):
            raise OptionError(f"design family {self.family!r} is unknown: choose semi_regular or layout")
        if self.symmetry not in ("none", "3-fold"):
            raise OptionError(f"symmetry {self.symmetry!r} is unknown: choose none or 3-fold")
        if self.family == "semi_regular":
            unknown = set(self.semi_regular_bounds) - set(SEMI_REGULAR_PARAMETERS)
            if unknown:
                raise OptionError(
                    f"semi_regular has no parameter {', '.join(sorted(unknown))}: "
                    f"choose from {', '.join(SEMI_REGULAR_PARAMETERS)}"
                )
            missing = set(SEMI_REGULAR_PARAMETERS) - set(self.start_values)
            if missing:
                raise OptionError(f"semi_regular design needs start values for {', '.join(sorted(missing))}")
            for name, (low, high) in self.semi_regular_bounds.items():
                why = semi_regular_range_problem(name, low, high)
                if why is not None:
                    raise OptionError(f"design parameter {name} = [{low:g}, {high:g}]: {why}")
        if not self.parameters:
            raise OptionError("the design space has no free parameter: give bounds for at least one")
        if self.max_leg_inclination is not None and not 0 < self.max_leg_inclination <= np.pi / 2:
            raise OptionError(f"max_leg_inclination = {plain(self.max_leg_inclination)} rad: must lie in (0, pi/2]")
        if self.per_leg_stiffness and self.stiffness is None:
            raise OptionError("per_leg_stiffness needs stiffness = [low, high] (N/m) to free the stiffness")
        if self.family == "semi_regular" and (
            self.symmetry != "none" or self.base.kind != "fixed" or self.platform.kind != "fixed"
        ):
            raise OptionError("symmetry and [design.base]/[design.platform] regions belong to family layout")
        if self.family == "layout" and self.symmetry == "3-fold":
            R = rotation_z(np.deg2rad(120.0))
            for plate, pts in (("base", self.start.base_points), ("platform", self.start.platform_points)):
                off = max(np.abs(pts[2:4] - pts[0:2] @ R.T).max(), np.abs(pts[4:6] - pts[2:4] @ R.T).max())
                if off > 1e-3 * self.start.scale:  # measured layouts are symmetric to ~0.1 mm per m
                    raise OptionError(
                        f"symmetry = 3-fold, but the start layout's {plate} joints 2-5 are not joints 0-1 turned by "
                        f"120 and 240 degrees (off by {off:.3g} m): make [geometry] 3-fold symmetric or drop symmetry"
                    )

    @cached_property
    def parameters(self) -> tuple[Parameter, ...]:
        """The free parameters, in a fixed order."""
        out: list[Parameter] = []
        if self.family == "semi_regular":
            for name in SEMI_REGULAR_PARAMETERS:
                if name in self.semi_regular_bounds:
                    lo, hi = self.semi_regular_bounds[name]
                    out.append(Parameter(name, lo, hi))
        else:
            for plate, region in (("base", self.base), ("platform", self.platform)):
                for j in self._free_joints():
                    out.extend(self._joint_parameters(plate, j, region))
        if self.xi is not None:
            out.append(Parameter("xi", *self.xi, log=True))
        if self.stiffness is not None:
            if self.per_leg_stiffness:
                for i in range(2 if self.symmetry == "3-fold" else 6):
                    out.append(Parameter(f"stiffness_{i}", *self.stiffness, log=True))
            else:
                out.append(Parameter("stiffness", *self.stiffness, log=True))
        return tuple(out)

    def _free_joints(self) -> range:
        return range(2) if self.symmetry == "3-fold" else range(6)

    def _joint_parameters(self, plate: str, j: int, region: Region) -> list[Parameter]:
        if region.kind == "fixed":
            return []
        out = []
        if region.kind in ("circle", "annulus"):
            start = self._start_polar(plate)[1][j]
            lo, hi = region.angle_range_deg
            out.append(Parameter(f"{plate}_{j}_angle_deg", start + lo, start + hi))
        if region.kind == "annulus":
            assert region.radius is not None
            out.append(Parameter(f"{plate}_{j}_radius", *region.radius))
        if region.kind == "box":
            assert region.offset is not None
            p0 = self._start_points(plate)[j]
            for axis, (lo, hi) in zip("xyz", region.offset, strict=True):
                if hi > lo:
                    out.append(Parameter(f"{plate}_{j}_{axis}", p0["xyz".index(axis)] + lo, p0["xyz".index(axis)] + hi))
        return out

    def _start_points(self, plate: str) -> NDArray[np.float64]:
        return self.start.base_points if plate == "base" else self.start.platform_points

    def _start_polar(self, plate: str) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        pts = self._start_points(plate)
        return np.hypot(pts[:, 0], pts[:, 1]), np.rad2deg(np.arctan2(pts[:, 1], pts[:, 0])), pts[:, 2]

    def initial(self) -> dict[str, float]:
        """The start design as parameter values, clipped into the bounds."""
        values: dict[str, float] = {}
        for p in self.parameters:
            if p.name in self.start_values:
                v = self.start_values[p.name]
            elif p.name == "xi":
                v = self.legs.xi if self.legs.xi is not None else np.sqrt(p.low * p.high)
            elif p.name.startswith("stiffness"):
                i = int(p.name.split("_")[1]) if "_" in p.name else 0
                v = float(self.legs.stiffness[i])
            else:
                plate, j_text, what = p.name.split("_", 2)
                j = int(j_text)
                r, theta, z = self._start_polar(plate)
                pts = self._start_points(plate)
                v = {"angle_deg": theta[j], "radius": r[j], "x": pts[j, 0], "y": pts[j, 1], "z": pts[j, 2]}[what]
            values[p.name] = float(np.clip(v, p.low, p.high))
        return values

    def _plate(self, plate: str, region: Region, values: dict[str, float]) -> NDArray[np.float64]:
        pts = self._start_points(plate).copy()
        if region.kind == "fixed":
            if self.symmetry != "3-fold":
                return pts
            # the nearest exactly symmetric plate: joints 0-1 become the mean of the three
            # pairs turned back, and their copies follow below (the relaxation assumes it)
            pts[0:2] = sum(pts[2 * k : 2 * k + 2] @ rotation_z(np.deg2rad(-120.0 * k)).T for k in range(3)) / 3.0
        r, theta, z = self._start_polar(plate)
        for j in self._free_joints() if region.kind != "fixed" else ():
            if region.kind in ("circle", "annulus"):
                angle = np.deg2rad(values[f"{plate}_{j}_angle_deg"])
                radius = values[f"{plate}_{j}_radius"] if region.kind == "annulus" else r[j]
                pts[j] = [radius * np.cos(angle), radius * np.sin(angle), z[j]]
            else:
                assert region.offset is not None
                for i, (axis, (lo, _hi)) in enumerate(zip("xyz", region.offset, strict=True)):
                    key = f"{plate}_{j}_{axis}"
                    if key in values:
                        pts[j, i] = values[key]
                    else:
                        pts[j, i] += lo  # a zero-width range: the start moved by that offset
        if self.symmetry == "3-fold":
            for k in (1, 2):
                R = rotation_z(np.deg2rad(120.0 * k))
                pts[2 * k : 2 * k + 2] = pts[0:2] @ R.T
        return pts

    def build(self, values: dict[str, float]) -> Design:
        """The design at ``values`` (a value for every free parameter).

        Raises
        ------
        GeometryError
            The layout cannot be built (coincident joints, a zero-length leg at home).
        """
        missing = [p.name for p in self.parameters if p.name not in values]
        if missing:
            raise OptionError(f"no value for design parameter(s) {', '.join(missing)}")
        if self.family == "semi_regular":
            v = {**self.start_values, **{k: values[k] for k in self.semi_regular_bounds}}
            geometry = semi_regular(
                v["base_radius"],
                v["platform_radius"],
                np.deg2rad(v["base_pair_angle_deg"]),
                np.deg2rad(v["platform_pair_angle_deg"]),
                v["height"],
            )
        else:
            a = self._plate("base", self.base, values)
            b = self._plate("platform", self.platform, values)
            geometry = Geometry(a, b, self.start.home, self.start.shared_joints)
        if self.stiffness is None:
            k = self.legs.stiffness
        elif self.per_leg_stiffness:
            pair = [values[f"stiffness_{i}"] for i in range(2 if self.symmetry == "3-fold" else 6)]
            k = np.array(pair * 3 if self.symmetry == "3-fold" else pair)
        else:
            k = np.full(6, values["stiffness"])
        if self.xi is not None:
            return Design(geometry, Legs.proportional(k, values["xi"]), dict(values))
        xi = self.legs.xi
        # Without a free xi the damping keeps its ratio to k, or its values when the legs differ in delta/k.
        legs = Legs.proportional(k, xi) if xi is not None else Legs(k, self.legs.damping)
        return Design(geometry, legs, dict(values))

    def joint_derivatives(
        self, values: dict[str, float]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
        """How the joints and the leg stiffness move with each parameter, for family ``layout``.

        Parameters
        ----------
        values : dict
            A point of the space (every free parameter).

        Returns
        -------
        (d_base, d_platform, d_stiffness) or None
            ``d_base, d_platform`` ``(n, 6, 3)``: the derivative of each joint's position
            (m, base frame and platform frame) by each of the ``n`` parameters, per unit of
            the parameter (per degree for an angle); ``d_stiffness`` ``(n, 6)``, N/m per
            unit. ``xi`` moves nothing. None for ``semi_regular``, whose home pose moves
            with its height.
        """
        if self.family != "layout":
            return None
        names = [p.name for p in self.parameters]
        missing = [name for name in names if name not in values]
        if missing:
            raise OptionError(f"no value for design parameter(s) {', '.join(missing)}")
        n = len(names)
        d_plates = {"base": np.zeros((n, 6, 3)), "platform": np.zeros((n, 6, 3))}
        d_k = np.zeros((n, 6))
        r0 = {plate: self._start_polar(plate)[0] for plate in d_plates}
        for m, name in enumerate(names):
            if name.startswith("stiffness"):
                if name == "stiffness":
                    d_k[m] = 1.0
                else:  # per leg, or per pair (legs i, i + 2, i + 4) with 3-fold symmetry
                    i = int(name.removeprefix("stiffness_"))
                    d_k[m, slice(i, None, 2) if self.symmetry == "3-fold" else slice(i, i + 1)] = 1.0
                continue
            if name == "xi":
                continue
            plate, j_text, what = name.split("_", 2)
            j, d = int(j_text), d_plates[plate][m]
            angle_key, radius_key = f"{plate}_{j}_angle_deg", f"{plate}_{j}_radius"
            if what == "angle_deg":
                angle = np.deg2rad(values[angle_key])
                radius = values.get(radius_key, r0[plate][j])
                d[j] = np.deg2rad(1.0) * radius * np.array([-np.sin(angle), np.cos(angle), 0.0])
            elif what == "radius":
                angle = np.deg2rad(values[angle_key])
                d[j] = [np.cos(angle), np.sin(angle), 0.0]
            else:
                d[j, "xyz".index(what)] = 1.0
            if self.symmetry == "3-fold":
                for k in (1, 2):
                    d[2 * k + j] = d[j] @ rotation_z(np.deg2rad(120.0 * k)).T
        return d_plates["base"], d_plates["platform"], d_k

    def joint_spacing(self, geometry: Geometry) -> float:
        """The smallest distance between two joints of one plate, m."""
        out = np.inf
        for pts in (geometry.base_points, geometry.platform_points):
            d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
            out = min(out, float(d[np.triu_indices(6, 1)].min()))
        return out

    def leg_inclination(self, geometry: Geometry) -> float:
        """The largest angle of a leg from the vertical at home, rad."""
        d = leg_vectors(geometry, geometry.home)[0]
        return float(np.max(np.arccos(np.clip(np.abs(d[:, 2]) / np.linalg.norm(d, axis=1), 0.0, 1.0))))
