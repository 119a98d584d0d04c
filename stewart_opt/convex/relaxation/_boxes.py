"""Box branch and bound: a certified bound over a design space's parameter box, by affine arithmetic.

No SDP: the design space's geometric parameters (joint angles, radii, offsets; the five
of family ``semi_regular``, the height included) span a box, and over a piece of it the
worst ``mu_min^2`` of every design is bounded from above by Rayleigh quotients. For any
pose ``p`` of the optimiser's evaluation set and any vector ``u`` with ``u^T N u = 1``,

    mu_min^2(theta) <= lambda_min(K_p(theta), N_p) <= u^T K_p(theta) u = sum_i k_i s_i(theta)^2,

``s_i = w_i^T u`` the twist ``u`` stretching leg ``i``. So over a box ``B``
``max_B min_p mu_min^2 <= min_(p, u) max_B sum_i k_i s_i^2``, and the inner maximum is
enclosed by affine arithmetic (:mod:`._affine`), whose excess over the true maximum is
second order in the box's size. Each box takes the worst poses of its centre design and
their lowest modes as ``(p, u)``; as boxes shrink the bound tends to the centre's own
worst ``mu_min^2``, so best-first splitting closes the gap to the best design found
(each box's centre is a design, evaluated when it may beat the best).

A box is dropped when no design in it can be feasible: a leg's length enclosure at some
evaluation pose is outside the stroke, two joints of a plate are closer than
``min_joint_spacing`` all over it, or a leg leans beyond ``max_leg_inclination`` all over
it. Dropping only what cannot be feasible keeps the bound valid.

The lines are taken about the platform's centre of mass, in world axes, so ``N`` at a pose
does not depend on the design (a free height moves the centre of mass with the platform).
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...analysis import convex_reason, least_xi
from ...errors import OptionError
from ...model import rotation_z, rpy_to_matrix
from ...problem import DesignObjective, DesignSpace, OptimizeSettings, Problem, motion_reason
from ._affine import Affine, cos_sin, dot
from ._lifting import RELAXED_MEASURES, RelaxationResult, at_stiffest

__all__ = ["box_bound_applies", "bound_applies", "BOX_MAX_COORDINATES"]

#: Most free geometric parameters the box branch and bound splits (the pieces it needs
#: grow with the dimension; the bundled problems have 2 to 5).
BOX_MAX_COORDINATES = 6

#: Poses and modes of each box's centre that give its Rayleigh quotients.
WORST_POSES = 4
MODES = 2

#: Poses a box hands to its children (its worst, in order), and new ones each child tries.
KEPT_POSES = 24
EXPLORED_POSES = 8

#: Boxes split per round (their children are evaluated in one batch).
BATCH = 64


def single_objective_reason(problem: Problem) -> str | None:
    """None when ``problem`` has a design space and one objective (one value for a box bound), else why not."""
    if problem.design is None:
        return "the problem has no [design] section"
    settings = problem.optimize or OptimizeSettings()
    names = tuple(getattr(settings, "names", (settings.objective,)))
    if len(names) > 1:
        return f"a multi-objective run ({', '.join(names)}) has a front, not one value to bound"
    return None


def box_bound_applies(problem: Problem) -> str | None:
    """None when :func:`box_bound` gives a bound for ``problem``, else why not."""
    single = single_objective_reason(problem)
    if single is not None:
        return single
    assert problem.design is not None
    space, settings = problem.design, problem.optimize or OptimizeSettings()
    moving = motion_reason(problem)
    if moving is not None:
        return moving
    reason = convex_reason(problem.extensions)
    if reason is not None:
        from ._box_extended import extended_reason  # beyond the paper: Duffin's factor or the gain

        beyond = extended_reason(problem)
        return None if beyond is None else f"{reason}, and beyond the paper's model {beyond}"
    if problem.struts is not None:
        return "strut inertia makes N depend on the layout"
    if settings.objective not in RELAXED_MEASURES:
        return (
            f"objective {settings.objective!r} has no bound by mu_min: the bound covers {', '.join(RELAXED_MEASURES)}"
        )
    if settings.objective in ("margin", "min_xi", "settling_rate") and problem.legs.xi is None and space.xi is None:
        return f"{settings.objective} needs legs with one ratio xi = delta/k (the legs' damping is not proportional)"
    count = len(_geometric(space))
    if count == 0:
        return "the design space has no free joint coordinate"
    if count > BOX_MAX_COORDINATES:
        return f"{count} free joint coordinates: the box branch and bound splits at most {BOX_MAX_COORDINATES}"
    return None


def bound_applies(problem: Problem) -> str | None:
    """None when a certified bound applies to ``problem`` (the geometry relaxation or the box
    branch and bound), else why neither does (the box's reason for family ``semi_regular``,
    whose platform plane the relaxation cannot lift, the relaxation's otherwise)."""
    from ._lifting import relaxation_applies

    reason = relaxation_applies(problem)
    if reason is None:
        return None
    boxes = box_bound_applies(problem)
    if boxes is None:
        return None
    return boxes if problem.design is not None and problem.design.family == "semi_regular" else reason


def _geometric(space: DesignSpace) -> list[Any]:
    return [p for p in space.parameters if p.name != "xi" and not p.name.startswith("stiffness")]


# ------------------------------------------------------------------------ the layout as forms


@dataclass(frozen=True)
class _Setting:
    """What every box shares: the parameters, the poses, the body, the legs and the limits."""

    problem: Problem
    space: DesignSpace
    objective: DesignObjective
    names: tuple[str, ...]
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    offsets: NDArray[np.float64] | None  # (P, 6) workspace offsets from home, or None: explicit poses
    positions: NDArray[np.float64]  # (P, 3) pose positions without the design's home
    rotations: NDArray[np.float64]  # (P, 3, 3)
    k: NDArray[np.float64]  # (6,) N/m
    mass: float
    inertia_half: NDArray[np.float64]  # (P, 6, 6) N^(-1/2) at each pose
    rotations_t: NDArray[np.float64]  # (3, P * 3): [j, 3p + i] = R_p[i, j]
    com: NDArray[np.float64]  # (3,) platform frame
    stroke: tuple[float, float] | None
    measure: str
    xi_axis: int | None  # the coordinate log(xi) for the settling rate with a free xi, else None
    xi: float | None  # the legs' ratio when it is not free, s
    cost: float  # the objective's cost per second of xi
    min_t: float  # mu_min^2 below which a design breaks a fundamental_frequency minimum, 1/s^2


def _setting(problem: Problem, *, checked: bool = True, xi_coordinate: bool = False) -> _Setting:
    """What every box of ``problem`` shares. ``checked``: the paper's model is required (the
    bounds beyond it check their own conditions); ``xi_coordinate``: a free ``xi`` is a
    coordinate of the box (always for the settling rate)."""
    reason = (box_bound_applies(problem) or convex_reason(problem.extensions)) if checked else None
    if reason is not None:
        raise OptionError(f"the box bound does not apply: {reason}")
    problem = at_stiffest(problem)
    space, settings = problem.require_design()
    objective = DesignObjective(problem, space, settings)
    params = _geometric(space)
    names = [p.name for p in params]
    low, high = [p.low for p in params], [p.high for p in params]
    xi_axis = None
    if (settings.objective == "settling_rate" or xi_coordinate) and space.xi is not None:
        # the settling rate is not monotone in mu_min: the ratio is a coordinate of the box
        xi_axis = len(names)
        names.append("log_xi")
        low.append(float(np.log(space.xi[0])))
        high.append(float(np.log(space.xi[1])))
    min_t = 0.0
    for bound in settings.constraints:
        if bound.name == "fundamental_frequency" and bound.low is not None and bound.low > 0:
            min_t = max(min_t, (2 * np.pi * float(bound.low)) ** 2)
    home = space.build(space.initial()).geometry.home
    explicit = objective._explicit
    if explicit is not None:
        offsets, positions, rotations = None, explicit.position, explicit.rotation
    else:
        offsets = objective._offsets
        rotations = rpy_to_matrix(offsets[:, 3:]) @ home.rotation
        positions = offsets[:, :3] + (home.position if space.family == "layout" else 0.0)
    w, V = np.linalg.eigh(problem.body.inertia)
    rotations = np.asarray(rotations, dtype=float)
    half = np.zeros((len(rotations), 6, 6))  # N^(-1/2) = diag(m^(-1/2) I, R I^(-1/2) R^T), about the centre of mass
    half[:, :3, :3] = np.eye(3) / np.sqrt(problem.body.mass)
    half[:, 3:, 3:] = rotations @ ((V / np.sqrt(w)) @ V.T) @ np.swapaxes(rotations, -1, -2)
    stroke = problem.limits.stroke
    return _Setting(
        problem,
        space,
        objective,
        tuple(names),
        np.array(low, dtype=float),
        np.array(high, dtype=float),
        offsets,
        np.asarray(positions, dtype=float),
        rotations,
        np.asarray(problem.legs.stiffness, dtype=float),
        float(problem.body.mass),
        half,
        np.ascontiguousarray(rotations.transpose(2, 0, 1).reshape(3, -1)),
        np.asarray(problem.body.com, dtype=float),
        None if stroke is None else (float(stroke[0]), float(stroke[1])),
        settings.objective,
        xi_axis,
        problem.legs.xi,
        float(settings.xi_cost) if space.xi is not None else 0.0,
        min_t,
    )


def _forms(s: _Setting, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple[list[Affine], list[Affine], Affine]:
    """The joints over boxes ``(B, n)``: base (world) and platform ({M}) as ``[x, y, z]`` forms
    of shape ``(B, 6)``, and the home height added to the poses' z (``(B,)``, zero for layouts
    and explicit poses)."""
    n = len(s.names)
    B = len(lo)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    sym = {name: Affine.symbol(centre[:, j], half[:, j], j, n) for j, name in enumerate(s.names)}
    zero = Affine.constant(np.zeros(B), n)
    space = s.space
    if space.family == "semi_regular":
        v = {k: sym.get(k) for k in space.start_values}

        def value(name: str) -> Affine:
            got = v.get(name)
            return got if got is not None else zero + space.start_values[name]

        deg = np.pi / 180.0
        half_b, half_p = value("base_pair_angle_deg").scale(deg / 2), value("platform_pair_angle_deg").scale(deg / 2)
        base_angles, plat_angles = [], []
        for k in range(3):
            c = 2 * np.pi * k / 3
            base_angles += [(-half_b) + c, half_b + c]
            plat_angles += [half_p + (c - np.pi / 3), (-half_p) + (c + np.pi / 3)]
        base = _on_circle(value("base_radius"), base_angles)
        plat = _on_circle(value("platform_radius"), plat_angles)
        height = value("height") if s.offsets is not None else zero
        return base, plat, height
    base = _plate_forms(s, "base", sym, B)
    plat = _plate_forms(s, "platform", sym, B)
    return base, plat, zero


def _stack(items: list[Affine]) -> Affine:
    """Forms of shape ``(B,)`` to one of shape ``(B, len(items))``."""
    return Affine(
        np.stack([a.x0 for a in items], axis=1),
        np.stack([a.x for a in items], axis=1),
        np.stack([a.e for a in items], axis=1),
    )


def _on_circle(radius: Affine, angles: list[Affine]) -> list[Affine]:
    xs, ys = [], []
    for angle in angles:
        c, s_ = cos_sin(angle)
        xs.append(radius * c)
        ys.append(radius * s_)
    z = Affine.constant(np.zeros(xs[0].x0.shape), radius.n)
    return [_stack(xs), _stack(ys), _stack([z] * len(angles))]


def _plate_forms(
    s: _Setting, plate: str, sym: dict[str, Affine], B: int, free: tuple[int, ...] | None = None
) -> list[Affine]:
    """One plate's joints as forms ``(B, 6)``, as :meth:`DesignSpace._plate` builds them; with
    ``free``, only those free joints and their turned copies: ``(B, len(free))``, or three
    times that with 3-fold symmetry (joint ``j``, then its copies ``j + 2``, ``j + 4``)."""
    space, n = s.space, len(s.names)
    region = space.base if plate == "base" else space.platform
    free = tuple(space._free_joints()) if free is None else free
    legs = [j + 2 * k for k in range(3 if space.symmetry == "3-fold" else 1) for j in free]
    if region.kind == "fixed":
        fixed = space._plate(plate, region, {})[legs]  # symmetrised as the design space does
        return [Affine.constant(np.broadcast_to(fixed[:, c], (B, len(legs))).copy(), n) for c in range(3)]
    r, theta, z = space._start_polar(plate)
    pts0 = space._start_points(plate)
    joints: list[list[Affine]] = []
    for j in free:
        if region.kind in ("circle", "annulus"):
            radius = sym[f"{plate}_{j}_radius"] if region.kind == "annulus" else Affine.constant(np.full(B, r[j]), n)
            c, s_ = cos_sin(sym[f"{plate}_{j}_angle_deg"].scale(np.pi / 180.0))
            joints.append([radius * c, radius * s_, Affine.constant(np.full(B, z[j]), n)])
        else:
            assert region.offset is not None
            xyz = []
            for i, (axis, (lo, _hi)) in enumerate(zip("xyz", region.offset, strict=True)):
                key = f"{plate}_{j}_{axis}"
                xyz.append(sym[key] if key in sym else Affine.constant(np.full(B, pts0[j, i] + lo), n))
            joints.append(xyz)
    if space.symmetry == "3-fold":
        for k in (1, 2):
            R = rotation_z(np.deg2rad(120.0 * k))
            for p in joints[: len(free)]:
                joints.append([p[0].scale(R[c, 0]) + p[1].scale(R[c, 1]) + p[2].scale(R[c, 2]) for c in range(3)])
    return [_stack([joint[c] for joint in joints]) for c in range(3)]


# ------------------------------------------------------------------------------ the bounds


def _rotate(R: NDArray[np.float64], v: list[Affine]) -> list[Affine]:
    """``R v`` with ``R`` of shape ``S + (3, 3)`` broadcast against the forms."""
    return [v[0].scale(R[..., c, 0]) + v[1].scale(R[..., c, 1]) + v[2].scale(R[..., c, 2]) for c in range(3)]


def _expand(v: list[Affine]) -> list[Affine]:
    """Forms ``(B, 6)`` to ``(B, 1, 6)``, to broadcast against a pose axis."""
    return [Affine(a.x0[:, None], a.x[:, None], a.e[:, None]) for a in v]


def _legs(
    s: _Setting, base: list[Affine], plat: list[Affine], height: Affine, pose: NDArray[np.int64]
) -> tuple[list[Affine], list[Affine]]:
    """Leg vectors ``l`` (world) and platform joints about the centre of mass ``b - c``
    (world axes) at poses ``pose`` ``(B, Q)``: forms of shape ``(B, Q, 6)``."""
    R = s.rotations[pose][:, :, None]  # (B, Q, 1, 3, 3)
    t = s.positions[pose][:, :, None]  # (B, Q, 1, 3)
    a, b = _expand(base), _expand(plat)
    arm = _rotate(R, [b[c] - s.com[c] for c in range(3)])
    h = Affine(height.x0[:, None, None], height.x[:, None, None], height.e[:, None, None])
    world = [arm[c] + (t[..., c] + R[..., c, :] @ s.com) for c in range(3)]
    world[2] = world[2] + h
    return [world[c] - a[c] for c in range(3)], arm


def _rayleigh(
    s: _Setting,
    base: list[Affine],
    plat: list[Affine],
    height: Affine,
    pose: NDArray[np.int64],
    u: NDArray[np.float64],
    k: NDArray[np.float64] | None = None,
) -> Affine:
    """``sum_i k_i (w_i^T u)^2`` over each box, at poses ``(B, Q)`` and twists ``u`` ``(B, Q, 6)``
    (translation; rotation about the centre of mass, world axes): a form ``(B, Q)``. The legs
    are the forms' last axis, of stiffness ``k`` (default the six legs' ``s.k``)."""
    l, arm = _legs(s, base, plat, height, pose)
    uv, uw = u[..., None, :3], u[..., None, 3:]
    cross = [
        arm[2].scale(uw[..., 1]) - arm[1].scale(uw[..., 2]),
        arm[0].scale(uw[..., 2]) - arm[2].scale(uw[..., 0]),
        arm[1].scale(uw[..., 0]) - arm[0].scale(uw[..., 1]),
    ]
    g = [cross[c] + uv[..., c] for c in range(3)]
    num = dot(l, g)
    q = l[0].square() + l[1].square() + l[2].square()
    terms = (num.square() * q.reciprocal()).scale(s.k if k is None else k)
    return terms.sum(axis=-1)


def _infeasible(
    s: _Setting, base: list[Affine], plat: list[Affine], height: Affine, length: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Boxes no design of which is feasible (see the module's docstring).

    The stroke is tested at the poses where the centre design's legs are longest and
    shortest (``length`` ``(B, P, 6)``): any subset of the evaluation poses may drop a box.
    """
    B = base[0].x0.shape[0]
    out = np.zeros(B, dtype=bool)
    space = s.space
    if s.stroke is not None:
        lo, hi = s.stroke
        pose = np.concatenate([length.argmin(axis=1), length.argmax(axis=1)], axis=1)  # (B, 12)
        l, _ = _legs(s, base, plat, height, pose)
        q = l[0].square() + l[1].square() + l[2].square()
        out |= ((q.high < lo**2) | (q.low > hi**2)).any(axis=(1, 2))
    if space.min_joint_spacing > 0:
        for pts in (base, plat):
            for i in range(6):
                for j in range(i + 1, 6):
                    diff = [pts[c][:, i] - pts[c][:, j] for c in range(3)]
                    d2 = diff[0].square() + diff[1].square() + diff[2].square()
                    out |= d2.high < space.min_joint_spacing**2
    if space.max_leg_inclination is not None and s.offsets is not None:
        l, _ = _home_legs(s, base, plat, height)
        q = l[0].square() + l[1].square() + l[2].square()
        lean = l[2].square() - q.scale(np.cos(space.max_leg_inclination) ** 2)
        out |= (lean.high < 0).any(axis=-1)
    return out


def _home_legs(
    s: _Setting, base: list[Affine], plat: list[Affine], height: Affine
) -> tuple[list[Affine], list[Affine]]:
    """Leg vectors at each box's home pose, forms ``(B, 6)``."""
    home = s.space.start.home
    R = home.rotation[0] if s.space.family == "layout" else np.eye(3)
    t = home.position[0] if s.space.family == "layout" else np.zeros(3)
    world = _rotate(R, plat)
    world = [world[c] + t[c] for c in range(3)]
    world[2] = world[2] + Affine(height.x0[:, None], height.x[:, None], height.e[:, None])
    return [world[c] - base[c] for c in range(3)], world


# ------------------------------------------------------------------------- centre designs


def _centres(
    s: _Setting, lo: NDArray[np.float64], hi: NDArray[np.float64], candidates: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Each box's centre design at its candidate poses ``(B, C)`` (indices into the evaluation
    poses): each pose's score there ``(B, C)`` (``mu_min^2``, or the slowest decay rate, see
    :func:`_centre_values`), the candidates in ascending order of it, the twists ``u`` of the
    modes :func:`_modes` at the first :data:`WORST_POSES` of them ``(B, W, 6, 2)`` (columns,
    ``u^T N u = 1``), and the leg lengths at every pose ``(B, P, 6)``."""
    c = 0.5 * (lo + hi)
    base, plat, height = _forms(s, c, c)
    a = np.stack([f.x0 for f in base], axis=-1)  # (B, 6, 3)
    b = np.stack([f.x0 for f in plat], axis=-1)
    R = s.rotations  # (P, 3, 3)
    # R_p (b_k - com) for every pose at once, as one matrix product
    arm = ((b - s.com).reshape(-1, 3) @ s.rotations_t).reshape(len(lo), 6, -1, 3).swapaxes(1, 2)  # (B, P, 6, 3)
    com = s.positions + R @ s.com  # (P, 3)
    centre = com[None] + height.x0[:, None, None] * np.array([0.0, 0.0, 1.0])
    leg = centre[:, :, None] + arm - a[:, None]
    length = np.linalg.norm(leg, axis=-1)
    rows = np.arange(len(lo))[:, None]
    leg, arm, ell = leg[rows, candidates], arm[rows, candidates], length[rows, candidates]
    d = leg / ell[..., None]
    w = np.concatenate([d, np.cross(arm, d)], axis=-1)  # (B, C, 6, 6): (direction; moment about c)
    G = w @ s.inertia_half[candidates]  # rows w_i^T N^(-1/2), so A = G^T diag(k) G
    A = np.swapaxes(G, -1, -2) @ (G * s.k[:, None])
    mu2 = np.asarray(np.linalg.eigvalsh(A), dtype=float)
    value = _centre_values(s, mu2, c)  # (B, C), the worst first
    order = np.argsort(value, axis=1)
    first = order[:, :WORST_POSES]
    _, V = np.linalg.eigh(A[rows, first])
    U = s.inertia_half[candidates[rows, first]] @ V[..., list(_modes(s))]  # (B, W, 6, MODES), u^T N u = 1
    return value, candidates[rows, order], np.asarray(U), np.asarray(length, dtype=float)


def _modes(s: _Setting) -> tuple[int, ...]:
    """The modes whose twists give each pose's quotients: the two lowest, or for the settling
    rate the lowest and the highest (the slowest decay is the one or the other, see
    :func:`_settling_bound`)."""
    return (0, 5) if s.measure == "settling_rate" else tuple(range(MODES))


def _xi_of(s: _Setting, box: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ratio ``xi`` (s) at coordinates ``box`` ``(B, n)``."""
    if s.xi_axis is not None:
        return np.exp(box[:, s.xi_axis])
    return np.full(len(box), np.nan if s.xi is None else float(s.xi))


def decay_rate(mu2: NDArray[np.float64], xi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The decay rate ``|Re lambda|`` (1/s) of a mode of ``mu^2`` under ``D = xi K``: ``xi mu^2 / 2``
    below critical damping (``xi mu < 2``), ``mu^2 / (a + sqrt(a^2 - mu^2))``, ``a = xi mu^2 / 2``,
    above it (the slow root)."""
    a = 0.5 * xi * mu2
    over = xi * np.sqrt(np.maximum(mu2, 0.0)) >= 2.0
    with np.errstate(divide="ignore", invalid="ignore"):  # the slow root only where over-damped
        slow = mu2 / (a + np.sqrt(np.maximum(a * a - mu2, 0.0)))
    return np.where(over, slow, a)


def _centre_values(s: _Setting, mu2: NDArray[np.float64], centre: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each candidate pose's score at the box centres, the worst lowest: ``mu_min^2`` there, or
    for the settling rate the slowest decay rate (``mu2`` ``(B, C, 6)``)."""
    if s.measure != "settling_rate":
        return mu2[..., 0]
    xi = _xi_of(s, centre)[:, None, None]
    return np.asarray(decay_rate(mu2, xi).min(axis=-1))


def _settling_bound(
    s: _Setting, t1: NDArray[np.float64], m6: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """An upper bound on the settling rate (with the ``xi`` cost) over each box, from an upper
    bound ``t1`` on ``mu_1^2`` and a lower bound ``m6`` on ``mu_6^2`` at each of its poses ``(B, W)``.

    With ``D = xi K`` each mode decays at :func:`decay_rate`, which rises with ``mu`` to
    ``2 / xi`` at critical damping and falls beyond: the slowest of the six is the lowest mode's
    or the highest one's. The lowest decays at most at ``min(xi t1 / 2, 2 / xi)``, largest over
    the box's ``xi`` at ``clip(2 / sqrt(t1))``; the highest, of ``mu_6 >= sqrt(m6)``, at most at
    ``decay_rate(m6, xi)`` past critical (``xi sqrt(m6) >= 2``) and ``2 / xi`` before, which
    falls with ``xi``: largest at the box's least ``xi``. The cost ``c xi`` is least there too.
    """
    xa, xb = _xi_of(s, lo)[:, None], _xi_of(s, hi)[:, None]
    t1 = np.maximum(t1, 0.0)
    with np.errstate(divide="ignore"):
        peak = np.clip(least_xi(np.sqrt(t1)), xa, xb)
    lowest = np.minimum(peak * t1 / 2.0, 2.0 / peak)
    highest = np.where(xa * np.sqrt(np.maximum(m6, 0.0)) >= 2.0, decay_rate(np.maximum(m6, 0.0), xa), 2.0 / xa)
    return np.asarray((np.minimum(lowest, highest) - s.cost * xa).min(axis=1))


def split_halves(
    search: Any, poses: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]] | None:
    """Pop the best ``BATCH`` open boxes of ``search`` that may still beat its incumbent
    ``t_inc`` and halve each across its coordinate of largest split score: the children's
    ``(lo, hi, parent bounds, candidate poses)``, or None when no box is left to split.
    Each child tries its parent's worst poses and a few of the ``poses`` in turn (a child's
    worst may be new)."""
    popped = [heapq.heappop(search.heap) for _ in range(min(BATCH, len(search.heap)))]
    popped = [b for b in popped if -b[0] > search.t_inc]
    if not popped:
        return None
    los, his, parents, cands = [], [], [], []
    for neg, number, lo, hi, score, kept in popped:
        j = int(np.argmax(score))
        mid = 0.5 * (lo[j] + hi[j])
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[j], right_lo[j] = mid, mid
        fresh = (number * EXPLORED_POSES + np.arange(EXPLORED_POSES) * max(1, poses // EXPLORED_POSES)) % poses
        pool = np.concatenate([kept, fresh])  # a pose twice only costs its repeat
        los += [lo, right_lo]
        his += [left_hi, hi]
        parents += [-neg, -neg]
        cands += [pool, pool]
    return np.array(los), np.array(his), np.array(parents), np.array(cands)


def best_first(
    search: Any,
    started: float,
    outer: Callable[[float], float],
    reached: Callable[[float], bool],
    *,
    time_limit: float | None,
    max_boxes: int,
    progress: Callable[[int, float, float | None], None] | None,
    stop: Callable[[], bool] | None,
) -> RelaxationResult:
    """Split the open box of largest bound until ``reached(bound)`` (the target gap to the
    search's incumbent ``t_inc``), the time or box limit, or ``stop()``: the loop of every box
    branch and bound (``search`` has ``heap``, ``history``, ``evaluated``, ``t_inc``,
    ``best_t``, ``split_best()`` and ``result(reason, seconds)``; ``outer`` maps its inner
    values to the objective's)."""
    reason = "target gap reached"
    while search.heap:
        top = -search.heap[0][0]
        search.history.append((search.evaluated, top))
        if progress is not None:
            progress(search.evaluated, outer(top), None if search.best_t is None else outer(search.best_t))
        if np.isfinite(search.t_inc) and reached(top):
            break
        if time_limit is not None and time.perf_counter() - started > time_limit:
            reason = "time limit"
            break
        if search.evaluated >= max_boxes:
            reason = "box limit"
            break
        if stop is not None and stop():
            reason = "stopped"
            break
        search.split_best()
    return search.result(reason, time.perf_counter() - started)  # type: ignore[no-any-return]
