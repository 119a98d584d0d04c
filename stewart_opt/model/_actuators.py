"""Actuator models: leg stiffness that depends on the piston position (beyond the paper).

The paper's legs are springs of constant ``k``. A hydraulic or pneumatic cylinder is
stiff because the fluid in its two chambers is compressed, and the chamber volumes
change with the piston position, so ``k`` depends on the leg length and hence on the
pose. With ``k_i(L_i)`` per pose, ``K_p = sum k_i(L_i) w_i w_i^T`` is
:func:`stiffness_matrix` with ``(P, 6)`` stiffness; damping that stays fixed is then no
longer proportional to K, and the over-damping test is Duffin's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import real_number
from ..errors import LegParameterError

__all__ = [
    "HydraulicActuator",
    "PneumaticActuator",
    "Actuator",
    "orifice_damping",
    "turbulent_flow_pressure_coefficient",
]


#: The largest value of a cylinder or fluid parameter, by unit: beyond, no real cylinder
#: (a 100 m bore) and the chamber stiffness overflows. Generous: limit tests go far.
_MAXIMA = {"m": 100.0, "m^2": 1e4, "m^3": 1e9, "Pa": 1e20, "": 2.0, "m^3/s": 1e6, "m^3/(s Pa)": 1e6}


def _positive(name: str, value: float, unit: str, *, zero: bool = False) -> float:
    x = real_number(name, value, unit)
    if x < 0 or (x == 0 and not zero):
        raise LegParameterError(f"{name} = {x!r} {unit}: must be {'>= 0' if zero else 'positive'}")
    if x > _MAXIMA.get(unit, math.inf):
        raise LegParameterError(
            f"{name} = {x!r} {unit}: beyond {_MAXIMA[unit]:g} {unit}, which no real cylinder has: check the units"
        )
    return x


_CYLINDER_FIELDS = (("cap_area", "m^2"), ("rod_area", "m^2"), ("travel", "m"), ("retracted_length", "m"))


@dataclass(frozen=True)
class _Cylinder:
    """The chambers of a double-acting cylinder; subclasses say what fills them."""

    cap_area: float
    rod_area: float
    travel: float
    cap_dead_volume: float
    rod_dead_volume: float
    retracted_length: float

    def _check_cylinder(self) -> None:
        for name, unit in _CYLINDER_FIELDS:
            object.__setattr__(self, name, _positive(name, getattr(self, name), unit))
        for name in ("cap_dead_volume", "rod_dead_volume"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), "m^3", zero=True))

    def _column(self, length: ArrayLike, cap_modulus: float, rod_modulus: float) -> NDArray[np.float64]:
        """``E1 A1^2 / V1 + E2 A2^2 / V2`` (N/m) with the chamber volumes at ``length``."""
        L = np.asarray(length, dtype=float)
        x = L - self.retracted_length
        if np.any(x < -1e-12 * self.travel) or np.any(x > self.travel * (1 + 1e-12)):
            bad = float(L.flat[int(np.argmax((x < 0) | (x > self.travel)))])
            raise LegParameterError(
                f"leg length {bad!r} m is outside the cylinder's travel [{self.retracted_length}, "
                f"{self.retracted_length + self.travel}] m: check the pose against the stroke"
            )
        x = np.clip(x, 0.0, self.travel)
        V1 = self.cap_dead_volume + self.cap_area * x
        V2 = self.rod_dead_volume + self.rod_area * (self.travel - x)
        with np.errstate(divide="ignore"):
            return cap_modulus * self.cap_area**2 / V1 + rod_modulus * self.rod_area**2 / V2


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

    def __post_init__(self) -> None:
        self._check_cylinder()
        object.__setattr__(self, "bulk_modulus", _positive("bulk_modulus", self.bulk_modulus, "Pa"))

    def stiffness(self, length: ArrayLike) -> NDArray[np.float64]:
        """Oil-column stiffness (N/m) at leg lengths ``length`` (m), any shape."""
        return self._column(length, self.bulk_modulus, self.bulk_modulus)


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

    def stiffness(self, length: ArrayLike) -> NDArray[np.float64]:
        """Air-column stiffness (N/m) at leg lengths ``length`` (m), any shape."""
        n = self.polytropic_index
        return self._column(length, n * self.cap_pressure, n * self.rod_pressure)


#: An actuator model: leg stiffness as a function of the leg length.
Actuator = HydraulicActuator | PneumaticActuator
