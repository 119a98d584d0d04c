"""The ``[legs]`` section and ``[load]``: stiffness, damping, the actuator models, joints and struts.

The actuator table is here: :data:`ACTUATOR_TABLES` maps each model of ``[legs] actuator`` to
the keys of its ``[legs.<name>]`` table and the reader that builds the model from it; a new
model is one row (and its reader), and docs/problem-file.md lists the same keys.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..model import (
    FLEXURE_UNITS,
    MAX_JOINT_DAMPING,
    MAX_JOINT_STIFFNESS,
    MAX_LEG_DAMPING,
    MAX_LEG_STIFFNESS,
    Actuator,
    ElectromechanicalActuator,
    FlexureJoints,
    Geometry,
    HydraulicActuator,
    JointFriction,
    Legs,
    Limits,
    ModelExtensions,
    PneumaticActuator,
    StaticLoad,
    StrutInertia,
    leg_lengths,
    orifice_damping,
    turbulent_flow_pressure_coefficient,
)
from ._file_section import _Section, _toml

_LEGS = {
    "stiffness",
    "damping",
    "xi",
    "stroke",
    "base_joint_max_angle_deg",
    "platform_joint_max_angle_deg",
    "strut",
    "actuator",
    "friction",
    "damper",
    "joints",
}
_CYLINDER = {"bore", "rod_diameter", "travel", "retracted_length", "cap_dead_volume", "rod_dead_volume"}
_HYDRAULIC = {*_CYLINDER, "bulk_modulus", "rated_pressure"}
_PNEUMATIC = {*_CYLINDER, "polytropic_index", "cap_pressure", "rod_pressure"}
_ELECTROMECHANICAL = {
    "lead",
    "screw_diameter",
    "free_length",
    "travel",
    "retracted_length",
    "nut_stiffness",
    "bearing_stiffness",
    "drive_stiffness",
    "youngs_modulus",
    "shear_modulus",
}
_DAMPER = {"bore", "rod_diameter", "flow_pressure_coefficient", "flow", "pressure_drop"}
_FRICTION = {"base", "platform"}
#: ``[legs.joints]``: flexure joints, each key one number or six (N m/rad, N m s/rad).
_JOINTS = FLEXURE_UNITS
_LOAD = {"gravity", "force", "force_point"}
_STRUT = {"cylinder_mass", "cylinder_com", "cylinder_inertia", "rod_mass", "rod_com", "rod_inertia"}


#: The largest cylinder dimension (bore, rod, travel, length), m: beyond, a value is a slip
#: of units, and the chamber areas and volumes computed from it overflow.
MAX_CYLINDER_SIZE = 100.0


def _cylinder(s: _Section, kind: str, stroke: NDArray[np.float64] | None) -> dict[str, float]:
    """Chamber geometry from bore and rod diameters (m); travel and retracted length
    default to the stroke."""
    size = MAX_CYLINDER_SIZE
    bore = s.number("bore", "m", positive=True, maximum=size)
    rod = s.number("rod_diameter", "m", positive=True, maximum=size)
    if rod >= bore:
        raise s.error("rod_diameter", f"= {rod!r} m is not smaller than the bore {bore!r} m: check the diameters")
    travel = _travel(s, f"{kind} cylinder", stroke)
    return {
        "cap_area": math.pi * bore**2 / 4,
        "rod_area": math.pi * (bore**2 - rod**2) / 4,
        "travel": travel["travel"],
        "retracted_length": travel["retracted_length"],
        "cap_dead_volume": s.number("cap_dead_volume", "m^3", 0.0, minimum=0.0),
        "rod_dead_volume": s.number("rod_dead_volume", "m^3", 0.0, minimum=0.0),
    }


def _travel(s: _Section, what: str, stroke: NDArray[np.float64] | None) -> dict[str, float]:
    """``retracted_length`` and ``travel`` (m) of an actuator's table, by default the stroke's."""
    size = MAX_CYLINDER_SIZE
    if stroke is None and not (s.has("travel") and s.has("retracted_length")):
        raise s.error(None, f"the {what} needs travel and retracted_length (m), or [legs] stroke")
    return {
        "retracted_length": s.number(
            "retracted_length", "m", None if stroke is None else float(stroke[0]), positive=True, maximum=size
        ),
        "travel": s.number(
            "travel", "m", None if stroke is None else float(stroke[1] - stroke[0]), positive=True, maximum=size
        ),
    }


def _hydraulic(t: _Section, stroke: NDArray[np.float64] | None) -> Actuator:
    chambers = _cylinder(t, "hydraulic", stroke)
    modulus = t.number("bulk_modulus", "Pa", positive=True)
    # the model checks the rated pressure's range (and names the bar or MPa slip)
    rated = t.number("rated_pressure", "Pa") if t.has("rated_pressure") else None
    return t.build(  # type: ignore[no-any-return]
        None, lambda: HydraulicActuator(**chambers, bulk_modulus=modulus, rated_pressure=rated)
    )


def _pneumatic(t: _Section, stroke: NDArray[np.float64] | None) -> Actuator:
    chambers = _cylinder(t, "pneumatic", stroke)
    n = t.number("polytropic_index", "(1 isothermal to 1.4 adiabatic)", 1.4, positive=True)
    p1 = t.number("cap_pressure", "Pa (absolute)", positive=True)
    p2 = t.number("rod_pressure", "Pa (absolute)", positive=True)
    return t.build(  # type: ignore[no-any-return]
        None, lambda: PneumaticActuator(**chambers, polytropic_index=n, cap_pressure=p1, rod_pressure=p2)
    )


def _electromechanical(t: _Section, stroke: NDArray[np.float64] | None) -> Actuator:
    """A ball screw; the model checks each value's range and names the unit a slip would be in."""
    values = _travel(t, "electromechanical actuator", stroke)
    for key, unit in (
        ("lead", "m per revolution"),
        ("screw_diameter", "m"),
        ("nut_stiffness", "N/m"),
        ("bearing_stiffness", "N/m"),
        ("drive_stiffness", "N m/rad"),
    ):
        values[key] = t.number(key, unit, positive=True)
    values["free_length"] = t.number("free_length", "m", 0.0, minimum=0.0, maximum=MAX_CYLINDER_SIZE)
    for key in ("youngs_modulus", "shear_modulus"):
        if t.has(key):
            values[key] = t.number(key, "Pa", positive=True)
    return t.build(None, lambda: ElectromechanicalActuator(**values))  # type: ignore[no-any-return]


class _ActuatorTable(NamedTuple):
    """One row of the actuator table: a model's ``[legs.<name>]`` table."""

    keys: set[str]
    read: Callable[[_Section, NDArray[np.float64] | None], Actuator]
    #: Its keys in m that are sizes of the actuator: warned of beyond the platform's size (mm?).
    lengths: tuple[str, ...]


#: The actuator table: each ``[legs] actuator`` model's ``[legs.<name>]`` keys, its reader, and the
#: lengths the plausibility warnings compare with the platform (``spring``, the paper's constant
#: ``k``, has no table).
ACTUATOR_TABLES: dict[str, _ActuatorTable] = {
    "hydraulic": _ActuatorTable(_HYDRAULIC, _hydraulic, ("bore", "rod_diameter")),
    "pneumatic": _ActuatorTable(_PNEUMATIC, _pneumatic, ("bore", "rod_diameter")),
    "electromechanical": _ActuatorTable(_ELECTROMECHANICAL, _electromechanical, ("screw_diameter", "free_length")),
}
#: ``[legs] actuator`` names; ``spring`` is the paper's constant ``k``.
ACTUATORS = ("spring", *ACTUATOR_TABLES)


def _actuator(s: _Section, stroke: NDArray[np.float64] | None) -> Actuator | None:
    """The ``[legs]`` actuator model (None for the paper's spring)."""
    kind = s.text("actuator", "spring")
    if kind not in ACTUATORS:
        raise s.error("actuator", f"= {kind!r} is unknown: choose one of {', '.join(ACTUATORS)}")
    for other in ACTUATOR_TABLES:
        if s.has(other) and other != kind:
            raise s.error(other, f"is given but actuator = {kind!r}: set actuator = {other!r} or remove [legs.{other}]")
    if kind == "spring":
        return None
    if not s.has(kind):
        raise s.error(kind, f"is missing: actuator = {kind!r} needs a [legs.{kind}] table (see docs/problem-file.md)")
    if s.has("stiffness"):
        raise s.error("stiffness", f"is given with actuator = {kind!r}: the {kind} model gives it; remove it")
    t = s.table(kind)
    row = ACTUATOR_TABLES[kind]
    t.check_keys(row.keys)
    return row.read(t, stroke)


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
    s.check_keys(_LEGS | set(ACTUATOR_TABLES))  # and each model's table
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
