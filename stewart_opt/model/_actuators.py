"""Actuator models: leg stiffness that depends on the leg length (beyond the paper).

The paper's legs are springs of constant ``k``. A real actuator's stiffness follows its
extension: a hydraulic or pneumatic cylinder is stiff because the fluid in its two chambers
is compressed, and the chamber volumes change with the piston position; a ball-screw
actuator's screw shaft is a longer, softer spring the further the nut has run out. With
``k_i(L_i)`` per pose, ``K_p = sum k_i(L_i) w_i w_i^T`` is :func:`stiffness_matrix` with
``(P, 6)`` stiffness; damping that stays fixed is then no longer proportional to K, and the
over-damping test is Duffin's.

Every model is an :class:`Actuator`: its travel (``retracted_length``, ``travel``) and its
``k(L)`` as a :class:`StiffnessLaw`, the one form that both :meth:`Actuator.stiffness` (numpy)
and the compiled kernels evaluate, by the same function (:meth:`StiffnessLaw.evaluate`). A new
model is a class here that says how its parameters make that law, a row of the problem file's
actuator table, and its tests.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import real_number
from ..errors import LegParameterError

__all__ = [
    "Actuator",
    "StiffnessLaw",
    "HydraulicActuator",
    "PneumaticActuator",
    "ElectromechanicalActuator",
    "orifice_damping",
    "turbulent_flow_pressure_coefficient",
]


#: The largest value of a cylinder or fluid parameter, by unit: beyond, no real cylinder
#: (a 100 m bore) and the chamber stiffness overflows. Generous: limit tests go far.
_MAXIMA = {"m": 100.0, "m^2": 1e4, "m^3": 1e9, "Pa": 1e20, "": 2.0, "m^3/s": 1e6, "m^3/(s Pa)": 1e6}


def _positive(name: str, value: float, unit: str, *, zero: bool = False, what: str = "cylinder") -> float:
    x = real_number(name, value, unit)
    if x < 0 or (x == 0 and not zero):
        raise LegParameterError(f"{name} = {x!r} {unit}: must be {'>= 0' if zero else 'positive'}")
    if x > _MAXIMA.get(unit, math.inf):
        raise LegParameterError(
            f"{name} = {x!r} {unit}: beyond {_MAXIMA[unit]:g} {unit}, which no real {what} has: check the units"
        )
    return x


@dataclass(frozen=True)
class StiffnessLaw:
    """An actuator's ``k(L)`` in the one form the numpy path and the compiled kernels evaluate.

    Parameters
    ----------
    retracted_length, travel : float
        The leg length fully retracted and the travel, m: ``L`` runs over
        ``[retracted_length, retracted_length + travel]``.
    extension, retraction : (3,) tuple of float
        ``(s, d, a)`` of the two terms below; ``retraction`` is none, ``(0, 1, 0)``, by default.

    Notes
    -----
    With the extension ``x = L - retracted_length`` (held to ``[0, travel]``),

        k(L) = s1 / (d1 + a1 x) + s2 / (d2 + a2 (travel - x))       (N/m),

    the first term ``extension = (s1, d1, a1)``, the second ``retraction = (s2, d2, a2)``: two
    springs in parallel, each the inverse of a compliance linear in the distance from one end
    of the travel. The cylinders' chambers are the two terms (``s = modulus * area^2``, ``d``
    the dead volume, ``a`` the area); a chain of springs in series whose compliance grows with
    the extension is the first term alone (``s1 = 1``, ``s2 = 0``). The law holds where both
    denominators are positive.
    """

    retracted_length: float
    travel: float
    extension: tuple[float, float, float]
    retraction: tuple[float, float, float] = (0.0, 1.0, 0.0)

    @property
    def constants(self) -> tuple[float, ...]:
        """The 8 numbers :meth:`evaluate` takes: ``(retracted_length, travel, s1, d1, a1, s2, d2, a2)``."""
        return (self.retracted_length, self.travel, *self.extension, *self.retraction)

    @staticmethod
    def evaluate(length: Any, constants: tuple[float, ...]) -> tuple[Any, Any]:
        """``(inside, k)`` at leg length(s) ``length`` (m): ``k`` in N/m, and whether each ``L`` is
        within the travel with both denominators positive. Plain arithmetic on a float or an
        array alike, with no branches: the compiled kernels inline this very function per leg,
        so their ``k(L)`` is this one (``analysis._duffin_kernel``)."""
        retracted, travel, s1, d1, a1, s2, d2, a2 = constants
        x = length - retracted
        inside = (x >= -1e-12 * travel) & (x <= travel * (1.0 + 1e-12))  # False for NaN
        x = np.minimum(np.maximum(x, 0.0), travel)
        V1 = d1 + a1 * x
        V2 = d2 + a2 * (travel - x)
        inside = inside & (V1 > 0.0) & (V2 > 0.0)
        return inside, s1 / V1 + s2 / V2


class Actuator(ABC):
    """An actuator model: a leg whose axial stiffness follows its length, over its travel.

    Every model gives

    - ``retracted_length`` and ``travel`` (m): the leg length runs over
      ``[retracted_length, retracted_length + travel]`` (``[legs] stroke`` by default);
    - :meth:`stiffness_law`: its ``k(L)`` as a :class:`StiffnessLaw`;

    and has :meth:`stiffness`, ``k(L)`` in N/m vectorised over leg lengths. The compiled
    kernels read the same law (:attr:`StiffnessLaw.constants`), so the numpy path and the
    fast path cannot disagree on ``k(L)``.
    """

    retracted_length: float
    travel: float
    #: What the travel error calls the actuator.
    _noun = "actuator"

    @abstractmethod
    def stiffness_law(self) -> StiffnessLaw:
        """The model's ``k(L)``."""

    def force_limits(self) -> tuple[float, float] | None:
        """``(push, pull)``: the largest force the leg can push and pull with, N (both positive),
        or None when the model rates none."""
        return None

    def stiffness(self, length: ArrayLike) -> NDArray[np.float64]:
        """Axial stiffness (N/m) at leg lengths ``length`` (m), any shape.

        Raises
        ------
        LegParameterError
            Where a length is outside the travel.
        """
        L = np.asarray(length, dtype=float)
        x = L - self.retracted_length
        if np.any(x < -1e-12 * self.travel) or np.any(x > self.travel * (1 + 1e-12)):
            bad = float(L.flat[int(np.argmax((x < 0) | (x > self.travel)))])
            raise LegParameterError(
                f"leg length {bad!r} m is outside the {self._noun}'s travel [{self.retracted_length}, "
                f"{self.retracted_length + self.travel}] m: check the pose against the stroke"
            )
        with np.errstate(divide="ignore"):
            return StiffnessLaw.evaluate(L, self.stiffness_law().constants)[1]  # type: ignore[no-any-return]


_CYLINDER_FIELDS = (("cap_area", "m^2"), ("rod_area", "m^2"), ("travel", "m"), ("retracted_length", "m"))


@dataclass(frozen=True)
class _Cylinder(Actuator):
    """The chambers of a double-acting cylinder; subclasses say what fills them."""

    cap_area: float
    rod_area: float
    travel: float
    cap_dead_volume: float
    rod_dead_volume: float
    retracted_length: float
    _noun = "cylinder"

    def _check_cylinder(self) -> None:
        for name, unit in _CYLINDER_FIELDS:
            object.__setattr__(self, name, _positive(name, getattr(self, name), unit))
        for name in ("cap_dead_volume", "rod_dead_volume"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), "m^3", zero=True))

    def _columns(self, cap_modulus: float, rod_modulus: float) -> StiffnessLaw:
        """``E1 A1^2 / V1 + E2 A2^2 / V2`` (N/m), the chamber volumes ``V1 = V01 + A1 x`` and
        ``V2 = V02 + A2 (travel - x)`` at the extension ``x``."""
        return StiffnessLaw(
            self.retracted_length,
            self.travel,
            (cap_modulus * self.cap_area**2, self.cap_dead_volume, self.cap_area),
            (rod_modulus * self.rod_area**2, self.rod_dead_volume, self.rod_area),
        )


def orifice_damping(piston_area: float, flow_pressure_coefficient: float) -> float:
    """Damping (N s/m) of a hydraulic dashpot beside the actuator, linearised.

    Parameters
    ----------
    piston_area : float
        ``A``, m^2: the damper piston's effective area (the annulus of a through-rod
        damper).
    flow_pressure_coefficient : float
        ``c = dq/dp``, m^3/(s Pa), of its orifice at the operating point; for a turbulent
        orifice :func:`turbulent_flow_pressure_coefficient`.

    Notes
    -----
    The piston pushes oil, taken as incompressible in the damper, through the orifice:
    ``q = A v`` and ``p = q / c``, so the force ``A p = (A^2 / c) v``: a dashpot of
    ``delta = A^2 / c``, in parallel with the actuator's spring as the paper's leg has it.
    A valve or bypass on the actuator's own chambers is different: the oil column and the
    orifice then share the flow and act in series (a Maxwell element with an extra
    state), which a spring and dashpot in parallel cannot represent; give such damping as
    an equivalent viscous coefficient.
    """
    A = _positive("piston_area", piston_area, "m^2")
    c = _positive("flow_pressure_coefficient", flow_pressure_coefficient, "m^3/(s Pa)")
    return A**2 / c


def turbulent_flow_pressure_coefficient(flow: float, pressure_drop: float) -> float:
    """``dq/dp = q0 / (2 dp0)`` (m^3/(s Pa)) of a turbulent orifice, ``q ~ sqrt(dp)``, at the
    operating flow ``q0`` (m^3/s) and pressure drop ``dp0`` (Pa)."""
    return _positive("flow", flow, "m^3/s") / (2.0 * _positive("pressure_drop", pressure_drop, "Pa"))


@dataclass(frozen=True)
class HydraulicActuator(_Cylinder):
    """A double-acting hydraulic cylinder with both chambers closed (valves centred).

    Parameters
    ----------
    cap_area, rod_area : float
        Piston areas on the cap side and on the rod (annulus) side, m^2.
    travel : float
        Piston travel, m.
    cap_dead_volume, rod_dead_volume : float
        Oil volumes that do not sweep (lines, valve block, ends), m^3.
    retracted_length : float
        Leg length with the piston fully retracted, m.
    bulk_modulus : float
        Effective bulk modulus of the oil (with hoses and entrained air), Pa; 1.4-1.7 GPa
        for mineral oil, lower with hoses.
    rated_pressure : float, optional
        The cylinder's rated (nominal) pressure, Pa: 16 MPa for the ISO 6020-2 series,
        25 MPa for ISO 6022. The leg then pushes at most ``p A1`` and pulls at most ``p A2``
        (:meth:`force_limits`). None (the default): no limit.

    Notes
    -----
    With the piston at ``x = L - retracted_length`` the chambers hold ``V1 = V01 + A1 x``
    and ``V2 = V02 + A2 (travel - x)``; a small motion ``dx`` changes their pressures by
    ``-beta A1 dx / V1`` and ``+beta A2 dx / V2``, so the oil column is a spring of
    stiffness ``k = beta (A1^2 / V1 + A2^2 / V2)`` (N/m), stiffest near the ends and
    softest near mid-travel. As the dead volumes grow against the swept ones ``k`` stops
    depending on ``x``: the paper's constant spring.
    """

    bulk_modulus: float
    rated_pressure: float | None = None

    def __post_init__(self) -> None:
        self._check_cylinder()
        object.__setattr__(self, "bulk_modulus", _positive("bulk_modulus", self.bulk_modulus, "Pa"))
        if self.rated_pressure is not None:
            object.__setattr__(self, "rated_pressure", rated_pressure(self.rated_pressure))

    def stiffness_law(self) -> StiffnessLaw:
        """The oil column's ``k(L)``: both chambers with the bulk modulus."""
        return self._columns(self.bulk_modulus, self.bulk_modulus)

    def force_limits(self) -> tuple[float, float] | None:
        """``(p A1, p A2)`` at the rated pressure ``p``, N: what the cylinder can push with on the
        cap side and pull with on the rod side (the other chamber at tank pressure); None
        without a rated pressure."""
        if self.rated_pressure is None:
            return None
        return self.rated_pressure * self.cap_area, self.rated_pressure * self.rod_area


#: The range of a hydraulic cylinder's rated pressure, Pa: 1 bar to 10 kbar. Catalogue series
#: are rated 16-35 MPa (160-350 bar); a value below is most likely given in bar or MPa.
RATED_PRESSURE_RANGE = (1e5, 1e9)


def rated_pressure(value: float) -> float:
    """``value`` checked as a rated pressure in Pa (:data:`RATED_PRESSURE_RANGE`).

    Raises
    ------
    LegParameterError
        Not positive, or outside the range: the message names the unit slip it most likely is.
    """
    p = real_number("rated_pressure", value, "Pa")
    low, high = RATED_PRESSURE_RANGE
    if not p > 0:
        raise LegParameterError(
            f"rated_pressure = {p!r} Pa: must be positive (the cylinder's rated pressure, e.g. 1.6e7 for 160 bar)"
        )
    if p < low:
        raise LegParameterError(
            f"rated_pressure = {p!r} Pa: below {low:g} Pa (1 bar), which no hydraulic cylinder is rated at: "
            f"give it in Pa ({p:g} bar = {p * 1e5:g}, {p:g} MPa = {p * 1e6:g})"
        )
    if p > high:
        raise LegParameterError(
            f"rated_pressure = {p!r} Pa: beyond {high:g} Pa (10 kbar), which no hydraulic cylinder is rated at: "
            "give it in Pa (160 bar = 1.6e7)"
        )
    return p


@dataclass(frozen=True)
class PneumaticActuator(_Cylinder):
    """A double-acting pneumatic cylinder with both chambers closed.

    Parameters
    ----------
    cap_area, rod_area, travel, cap_dead_volume, rod_dead_volume, retracted_length
        As for :class:`HydraulicActuator`.
    polytropic_index : float
        1 for slow (isothermal) motion, 1.4 for fast (adiabatic) motion of air.
    cap_pressure, rod_pressure : float
        Absolute chamber pressures at the operating point, Pa.

    Notes
    -----
    ``p V^n`` is constant in each chamber, so ``dp = -n p dV / V`` and the air is a
    spring of ``k = n (p1 A1^2 / V1 + p2 A2^2 / V2)``: the hydraulic formula with the
    bulk modulus replaced by ``n p``, a few hundred kPa instead of about 1.5 GPa, which
    is why pneumatic platforms are so much more compliant.
    """

    polytropic_index: float
    cap_pressure: float
    rod_pressure: float

    def __post_init__(self) -> None:
        self._check_cylinder()
        n = _positive("polytropic_index", self.polytropic_index, "")
        if not 1.0 <= n <= 1.67:
            raise LegParameterError(f"polytropic_index = {n!r}: between 1 (isothermal) and 1.4 (adiabatic air)")
        for name in ("cap_pressure", "rod_pressure"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), "Pa"))

    def stiffness_law(self) -> StiffnessLaw:
        """The air column's ``k(L)``: each chamber with ``n p`` for the modulus."""
        n = self.polytropic_index
        return self._columns(n * self.cap_pressure, n * self.rod_pressure)


#: Steel's Young's modulus, Pa: 2.06e5 N/mm^2, the value the ball-screw catalogues' rigidity
#: formulas use (THK, NSK: "axial rigidity of the screw shaft").
STEEL_YOUNGS_MODULUS = 206e9
#: Steel's shear modulus, Pa: ``E / (2 (1 + nu))`` with Poisson's ratio 0.3.
STEEL_SHEAR_MODULUS = STEEL_YOUNGS_MODULUS / 2.6

#: The plausible range of each ball-screw parameter, with what its unit is: outside it, the
#: value is a slip of units (a lead in mm, a rigidity in N/um, a modulus in GPa).
_SCREW_RANGES = {
    "lead": (0.0, 0.2, "m per revolution", "10 mm = 0.01"),
    "screw_diameter": (0.0, 1.0, "m", "32 mm = 0.032"),
    "nut_stiffness": (1e5, 1e13, "N/m", "1000 N/um = 1e9"),
    "bearing_stiffness": (1e5, 1e13, "N/m", "1000 N/um = 1e9"),
    "drive_stiffness": (0.0, 1e12, "N m/rad", "servo stiffness is about 1e2 to 1e5"),
    "youngs_modulus": (1e9, 1e13, "Pa", "206 GPa = 206e9"),
    "shear_modulus": (1e9, 1e13, "Pa", "79 GPa = 79e9"),
}


@dataclass(frozen=True, kw_only=True)
class ElectromechanicalActuator(Actuator):
    """A ball-screw actuator, as electric motion simulators use: the screw shaft in series
    with its ball nut, its support bearings and the servo motor that holds it.

    Parameters
    ----------
    lead : float
        Screw lead, m per revolution.
    screw_diameter : float
        Root diameter of the screw shaft, m (the catalogues' ``d1``).
    free_length : float
        Shaft length between the fixed support bearing and the nut with the leg fully
        retracted, m (>= 0); it grows by the extension.
    travel, retracted_length : float
        Travel and leg length fully retracted (joint to joint), m.
    nut_stiffness : float
        Axial rigidity of the (preloaded) ball nut, N/m: ``1e9`` N/m is the 1000 N/um class of
        the catalogues' 32-40 mm nuts.
    bearing_stiffness : float
        Axial rigidity of the support bearings with their housing, N/m: a preloaded pair of
        angular-contact thrust bearings is of the same order as the nut.
    drive_stiffness : float
        Torsional stiffness that holds the screw against turning, N m/rad: the servo's
        position loop (at the frequencies of interest), with the coupling in series.
    youngs_modulus, shear_modulus : float
        Of the screw shaft, Pa; steel's by default (206 GPa, and 206 / 2.6 GPa).

    Notes
    -----
    The screw is fixed axially at the motor end and free at the other ("fixed-free", the
    usual mounting inside an electric cylinder), and the nut rides on the inner end of the
    push tube, so the shaft carries the leg force over ``l = free_length + x``, ``x = L -
    retracted_length`` the extension. Along the load path the compliances add:

        1/k = 1/k_nut + 1/k_bearing + l / (E A) + (lead / 2 pi)^2 (1/k_theta + l / (G J))

    with ``A = pi d^2 / 4`` and ``J = pi d^4 / 32`` of the root diameter. The last term is
    the torsion reflected through the lead: the nut advances ``lead / 2 pi`` per radian the
    screw turns against the motor, so a torsional stiffness ``k_theta`` (the drive's, or
    the shaft's ``G J / l`` between nut and motor) acts axially as ``(2 pi / lead)^2
    k_theta``. It is the catalogues' rigidity of the feed screw system ``1/K = 1/K_S + 1/K_N
    + 1/K_B + 1/K_H`` (THK, NSK, Bosch Rexroth ball-screw catalogues; ``K_S = A E / l`` for a
    fixed-free shaft, ``E = 2.06e5 N/mm^2``), with the housing ``K_H`` taken into the bearings
    and the drive's torsion added. ``k`` is softest at full extension. Left out: the preloaded
    nut's and bearings' rigidity growing with load (taken at their catalogue values), the
    push tube, housing and joints (taken rigid axially), and the rotor's inertia (the motor's
    reflected inertia ``(2 pi / lead)^2 J_rotor`` is mass in series with the leg: with
    ``StrutInertia`` it can be given as part of the rod's mass).
    """

    lead: float
    screw_diameter: float
    free_length: float
    travel: float
    retracted_length: float
    nut_stiffness: float
    bearing_stiffness: float
    drive_stiffness: float
    youngs_modulus: float = STEEL_YOUNGS_MODULUS
    shear_modulus: float = STEEL_SHEAR_MODULUS

    def __post_init__(self) -> None:
        what = "ball-screw actuator"
        for name in ("travel", "retracted_length"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), "m", what=what))
        object.__setattr__(self, "free_length", _positive("free_length", self.free_length, "m", zero=True, what=what))
        for name, (low, high, unit, example) in _SCREW_RANGES.items():
            x = real_number(name, getattr(self, name), unit)
            if not x > 0:
                raise LegParameterError(f"{name} = {x!r} {unit}: must be positive")
            if not low <= x <= high:
                raise LegParameterError(
                    f"{name} = {x!r} {unit}: {'below' if x < low else 'beyond'} {low if x < low else high:g} "
                    f"{unit}, which no ball-screw actuator has: give {unit} ({example})"
                )
            object.__setattr__(self, name, x)

    def stiffness_law(self) -> StiffnessLaw:
        """``1 / (c0 + c1 x)``: the compliance at full retraction ``c0`` and the shaft's per
        metre of extension ``c1`` (m/N per m)."""
        d = self.screw_diameter
        area = math.pi * d**2 / 4
        polar = math.pi * d**4 / 32
        reflect = (self.lead / (2 * math.pi)) ** 2  # m^2/rad^2: torsion seen axially
        per_length = 1.0 / (self.youngs_modulus * area) + reflect / (self.shear_modulus * polar)
        fixed = 1.0 / self.nut_stiffness + 1.0 / self.bearing_stiffness + reflect / self.drive_stiffness
        return StiffnessLaw(
            self.retracted_length, self.travel, (1.0, fixed + self.free_length * per_length, per_length)
        )
