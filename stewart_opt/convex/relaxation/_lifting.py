"""The geometry relaxation: an upper bound on what any layout of a design space reaches.

Each leg line ``w`` (moment; direction) is lifted to a moment matrix: for every pose the
bound looks at, the leg's line there is a block ``x_u`` of one vector ``z = (1, x_1, x_2,
...)``, and ``Y = z z^T`` is relaxed to ``Y >= 0`` with ``Y[0, 0] = 1``. The stiffness at
a pose is linear in the blocks of ``Y``, so ``max t`` with ``K_p(Y) - t N_p >= 0`` at
every chosen pose is an SDP whose optimum is at least the worst ``mu_min^2`` of every
layout in the design space: every layout's own ``z z^T`` satisfies each constraint
(see :data:`ALL_CUTS` and docs/convex.md). :func:`round_relaxation` turns
the relaxed solution back into layouts.

A joint on the plane ``z = z0`` of its plate's frame at ``(X, Y)`` and a line through it
with direction ``d`` and moment ``m`` about the frame origin give ``(X, Y) d_z = (z0 d_x -
m_y, m_x + z0 d_y) = q``, linear in ``w``; the line oriented from base to platform has
``delta = +-d_z > 0``, so ``q_hat = +-q = delta (X, Y)``. Regions are convex or
reverse-convex sets of ``(X, Y)``, hence of ``q_hat / delta``: linear and second-order
cone constraints in ``z`` and, multiplied by each other, linear ones in ``Y``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._results import Result, deprecated_alias
from ...analysis import convex_reason, least_xi, natural_frequencies
from ...errors import OptionError
from ...model import Legs, Poses, assemble, rpy_to_matrix, skew
from ...problem import MU_MIN_MEASURES, DesignObjective, DesignSpace, OptimizeSettings, Problem, Region, motion_reason
from .._solve import Scales, _cvxpy
from .._solve import _solve as _solve_sdp
from ._legs import _leg_maps, _lifting_scores, leg_groups

__all__ = [
    "RelaxationResult",
    "ALL_CUTS",
    "RELAXED_MEASURES",
    "relaxation_applies",
    "mu_min_squared",
    "objective_bound",
    "best_xi",
    "bound_mu_min_squared",
]


#: The families of valid cuts, each optional (``cuts=``); the bare relaxation has none.
#:
#: - ``disc``: a joint within radius ``r`` of its plate's axis has ``|q|^2 <= r^2 d_z^2``
#:   (and ``>= r_in^2 d_z^2`` in an annulus, ``=`` on a circle), lifted: linear in ``Y``.
#: - ``sector``: the orientation ``delta >= 0``, the two half-planes of an angle sector
#:   narrower than 180 degrees and its chord, the sides of a box: linear in ``z``.
#: - ``stroke``: ``L delta = h`` with ``h`` the joint planes' separation along the
#:   plane normal (an interval at a tilted pose) and ``L`` within the stroke, at every
#:   pose the bound uses (every feasible layout reaches every workspace pose).
#: - ``inclination``: ``delta >= cos(theta_max)`` at the home pose.
#: - ``spacing``: with 3-fold symmetry a joint and its copy turned by 120 degrees are
#:   ``sqrt(3) r`` apart, so ``r >= min_joint_spacing / sqrt(3)``.
#: - ``soc``: ``|q_hat| <= r_out delta`` (a cone in ``z``), and the same multiplied by
#:   every linear cut ``g(z) >= 0``: ``|E[q_hat g]| <= r_out E[delta g]``.
#: - ``rlt``: products ``E[g_a g_b] >= 0`` of pairs of linear cuts of one pose (and of a
#:   pose with the home pose).
ALL_CUTS: tuple[str, ...] = ("disc", "sector", "stroke", "inclination", "spacing", "soc", "rlt")

#: Objectives a bound on ``mu_min^2`` bounds: each is monotone in ``mu_min``.

_ORDER = ("fixed", "circle", "annulus", "box")


@dataclass(frozen=True, eq=False)
class RelaxationResult(Result):
    """The geometry relaxation's bound, verified by eigenvalues.

    Attributes
    ----------
    bound : float or None
        In the objective's own unit and sense: an upper bound on ``margin`` (1) or
        ``fundamental_frequency`` (Hz), a lower bound on ``min_xi`` (s), over every
        feasible layout of the design space, scored as the optimiser scores it.
    t : float or None
        The bound on the worst ``mu_min^2`` over the poses, 1/s^2.
    bare : float or None
        ``bound`` of the relaxation without cuts (same poses), to show what the cuts buy.
    bare_t : float or None
        ``t`` without cuts, 1/s^2.
    success : bool
        Solved and confirmed by the eigenvalue check.
    status : int
        As :class:`SDPResult`: 0 optimal, 1 inaccurate, 2 infeasible, 3 unbounded, 4
        solver error.
    message : str
    solver : str
    objective : str
        The catalogue measure bounded.
    W : (6, 6, 6) ndarray or None
        The relaxed leg-line matrices ``W_i`` at the decisive pose, world frame {F},
        order (moment; direction), m^2, m and 1 blocks (rank one for a real layout).
    moments : tuple of ndarray
        The moment matrices ``Y_j`` of the free legs (two with 3-fold symmetry, else
        six), in the scaled working coordinates; what :func:`round_relaxation` reads.
    poses : Poses or None
        The poses coupled in the final SDP, in the order they were added;
        ``details["decisive_pose"]`` indexes the one whose LMI is tight. ``poses_used`` is its
        deprecated old name (that name counts the poses of an :class:`SDPResult`).
    details : dict
        ``discrepancy`` (the SDP's ``t`` against the least generalised eigenvalue of the
        relaxed ``K_p`` and ``N_p``), ``psd_residual`` (the least eigenvalue of any
        ``Y_j`` over its largest: negative when the solver left it outside the cone),
        ``history_t`` (the bound on ``mu_min^2`` after each added pose), ``cuts``,
        ``times_s``, ``rank_one_ratio`` (second over first eigenvalue of each ``Y_j``:
        near 0 means the relaxation is tight), ``instances`` (lines per free leg),
        ``leg_groups`` (free legs that shared one moment matrix) and ``lifting_scores`` (per
        free leg, what its lifting is worth to ``t`` by the LMI's dual, scaled units; None
        without duals).
    """

    bound: float | None
    t: float | None
    bare: float | None
    bare_t: float | None
    success: bool
    status: int
    message: str
    solver: str
    objective: str
    W: NDArray[np.float64] | None
    moments: tuple[NDArray[np.float64], ...]
    poses: Poses | None
    details: dict[str, Any] = field(default_factory=dict)

    poses_used = deprecated_alias("poses")


def mu_min_squared(measure: str, value: float, xi: float) -> float:
    """The ``mu_min^2`` (1/s^2) an objective value stands for: the quantity the gap is on.

    ``margin = xi^2 mu^2 - 4``, ``min_xi = 2 / mu`` and ``fundamental_frequency = mu /
    2 pi`` are monotone in it, so ``bound / best - 1`` on it is a gap that is positive
    and means the same for all three (a margin can be negative).
    """
    if measure == "margin":
        return (value + 4.0) / xi**2
    if measure == "min_xi":
        return 4.0 / value**2 if value != 0 else float("inf")  # xi* = 0: no pose needs damping
    if measure == "fundamental_frequency":
        return (2.0 * np.pi * value) ** 2
    raise OptionError(f"no bound applies to objective {measure!r}")


#: Objectives the geometry relaxation bounds: those monotone in ``mu_min^2`` and the
#: settling rate (see :func:`objective_bound`).
RELAXED_MEASURES = (*MU_MIN_MEASURES, "settling_rate")


def _xi_range(problem: Problem) -> tuple[tuple[float, ...], float]:
    """The ratios ``xi`` (s) the design space allows — its ends when free, else the legs' one —
    and the cost per second of ``xi`` in the objective."""
    space, settings = problem.design, problem.optimize or OptimizeSettings()
    if space is not None and space.xi is not None:
        return (float(space.xi[0]), float(space.xi[1])), float(settings.xi_cost)
    xi = problem.legs.xi
    return ((float(xi),) if xi is not None else ()), 0.0


def objective_bound(problem: Problem, measure: str, t: float) -> float:
    """The best objective any design whose worst ``mu_min^2`` is at most ``t`` (1/s^2) can
    reach, over the ratios ``xi`` the design space allows, with the ``xi`` cost.

    Each measure is monotone in ``mu_min^2`` at a given ``xi``, so the largest ``mu_min^2``
    bounds it; a free ``xi`` is then chosen at its best:

    - ``margin = xi^2 mu^2 - 4 - c xi`` is convex in ``xi``: its maximum over ``[lo, hi]``
      is at an end;
    - ``min_xi = 2/mu + c xi`` does not depend on the design's ``xi`` but through the cost:
      ``xi = lo``; ``fundamental_frequency = mu / 2 pi - c xi`` the same;
    - ``settling_rate``, the slowest decay rate over poses and modes, is at most the lowest
      mode's, and a mode of frequency ``mu`` with ``D = xi K`` decays at ``xi mu^2 / 2``
      below critical damping (``xi mu < 2``) and at ``mu^2 / (a + sqrt(a^2 - mu^2))``,
      ``a = xi mu^2 / 2``, above it: rising to ``2 / xi`` at critical, falling beyond. So
      the rate is at most ``min(xi t / 2, 2 / xi)``, and ``min(xi t / 2, 2 / xi) - c xi``
      rises then falls in ``xi``: its maximum is at ``lo``, ``hi`` or ``2 / sqrt(t)``
      within them.
    """
    return _objective_and_xi(problem, measure, t)[0]


def best_xi(problem: Problem, measure: str, t: float) -> float | None:
    """The ``xi`` (s) at which :func:`objective_bound` is reached for ``mu_min^2 = t``: the
    ratio to give a layout whose worst ``mu_min^2`` is ``t``; None without a ratio."""
    return _objective_and_xi(problem, measure, t)[1]


def _objective_and_xi(problem: Problem, measure: str, t: float) -> tuple[float, float | None]:
    xis, cost = _xi_range(problem)
    low = min(xis, default=None)
    if measure == "min_xi":
        return (float(least_xi(np.sqrt(t)) + cost * (low or 0.0)) if t > 0 else float("inf")), low
    if measure == "fundamental_frequency":
        return float(np.sqrt(max(t, 0.0)) / (2 * np.pi) - cost * (low or 0.0)), low
    if not xis:
        raise OptionError(f"{measure} needs legs with one ratio xi = delta/k")
    candidates = list(xis)
    if measure == "settling_rate" and len(xis) == 2 and t > 0:
        candidates.append(float(np.clip(least_xi(np.sqrt(t)), xis[0], xis[1])))
    if measure == "margin":
        values = [x**2 * t - 4.0 - cost * x for x in candidates]
    elif measure == "settling_rate":
        values = [min(x * t / 2.0, 2.0 / x) - cost * x for x in candidates]
    else:
        raise OptionError(f"no bound applies to objective {measure!r}")
    i = int(np.argmax(values))
    return float(values[i]), float(candidates[i])


def bound_mu_min_squared(problem: Problem, measure: str, value: float) -> float:
    """The least ``mu_min^2`` (1/s^2) at which :func:`objective_bound` reaches ``value``: the
    quantity the gap is measured on. With a fixed ``xi`` and a ``mu_min`` measure this is
    :func:`mu_min_squared`; otherwise the bound, nondecreasing in ``mu_min^2``, is inverted
    by bisection (to 1e-12 relative)."""
    xis, cost = _xi_range(problem)
    if measure in MU_MIN_MEASURES and cost == 0 and len(xis) <= 1:
        return mu_min_squared(measure, value, xis[0] if xis else 1.0)
    if measure == "min_xi":  # decreasing in mu: 2/mu = value - c lo
        rest = value - cost * min(xis, default=0.0)
        return 4.0 / rest**2 if rest > 0 else float("inf")
    lo, hi = 1e-12, 1.0
    while objective_bound(problem, measure, hi) < value:
        hi *= 4.0
        if hi > 1e30:
            return float("inf")
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        if objective_bound(problem, measure, mid) >= value:
            hi = mid
        else:
            lo = mid
        if hi / lo - 1 < 1e-12:
            break
    return float(hi)


def at_stiffest(problem: Problem) -> Problem:
    """``problem`` with every leg at the largest stiffness its design space allows.

    K is monotone in each ``k_i`` (``sum k_i w_i w_i^T``), so a bound on the worst
    ``mu_min^2`` at the stiffest legs bounds every design of a space with a free stiffness,
    common or per leg. A problem without a free stiffness is returned as it is.
    """
    space = problem.design
    if space is None or space.stiffness is None:
        return problem
    k = np.full(6, float(space.stiffness[1]))
    ratios = problem.legs.damping / problem.legs.stiffness  # kept, unequal ones included
    return dataclasses.replace(problem, legs=Legs(k, ratios * k))


def relaxation_applies(problem: Problem) -> str | None:
    """None when :func:`geometry_bound` gives a bound for ``problem``, else why not."""
    if problem.design is None:
        return "the problem has no [design] section"
    space, settings = problem.design, problem.optimize or OptimizeSettings()
    names = tuple(getattr(settings, "names", (settings.objective,)))
    if len(names) > 1 or getattr(settings, "multi", False):
        return f"a multi-objective run ({', '.join(names)}) has a front, not one value to bound"
    moving = motion_reason(problem)
    if moving is not None:
        return moving
    reason = convex_reason(problem.extensions)
    if reason is not None:
        return f"{reason} the relaxation lifts"
    if problem.struts is not None:
        return "strut inertia makes N depend on the layout: the relaxation needs N fixed"
    if settings.objective not in RELAXED_MEASURES:
        return (
            f"objective {settings.objective!r} has no bound by mu_min: the relaxation bounds "
            f"{', '.join(RELAXED_MEASURES)}"
        )
    if settings.objective in ("margin", "min_xi", "settling_rate") and problem.legs.xi is None and space.xi is None:
        return f"{settings.objective} needs legs with one ratio xi = delta/k (the legs' damping is not proportional)"
    if space.family != "layout":
        return (
            "family semi_regular moves the platform plane with its height: the SDP relaxation needs family layout "
            "(so.convex.box_bound bounds family semi_regular)"
        )
    for plate, region in (("base", space.base), ("platform", space.platform)):
        if region.kind == "box" and region.offset is not None and region.offset[2][1] > region.offset[2][0]:
            return f"the {plate} box region moves joints out of their plane (dz range): the relaxation needs dz fixed"
    return None


# ---------------------------------------------------------------------------- geometry


def _to_frame(p: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """World lines to the frame at ``(p, R)``: ``d' = R^T d``, ``m' = R^T (m - p x d)``."""
    A = np.zeros((6, 6))
    A[:3, :3] = A[3:, 3:] = R.T
    A[:3, 3:] = -R.T @ skew(p)
    return A


@dataclass(frozen=True)
class _Joint:
    """Where one free joint may go, in its plate's frame (world for the base)."""

    plate: str
    z: float
    kind: str
    point: tuple[float, float]
    r_in: float
    r_out: float
    sector: tuple[float, float] | None  # absolute angles (rad), width below pi
    box: tuple[tuple[float, float], tuple[float, float]] | None
    arc: tuple[float, float] | None = None  # the whole angle range (any width); None: all round

    def xy_range(self) -> tuple[tuple[float, float], tuple[float, float]]:
        if self.kind == "box":
            assert self.box is not None
            return self.box
        if self.kind == "fixed":
            return (self.point[0], self.point[0]), (self.point[1], self.point[1])
        return (-self.r_out, self.r_out), (-self.r_out, self.r_out)


def _joints(space: DesignSpace, plate: str, j: int, spacing: bool) -> _Joint:
    region: Region = space.base if plate == "base" else space.platform
    if region.kind == "fixed":  # as the design space builds it (made exactly symmetric under 3-fold)
        pts = space._plate(plate, region, {})
    else:  # the regions are about the start joints
        pts = space.start.base_points if plate == "base" else space.start.platform_points
    x, y, z = (float(v) for v in pts[j])
    r = float(np.hypot(x, y))
    theta = float(np.arctan2(y, x))
    sector = None
    r_in, r_out = r, r
    box = None
    arc = None
    if region.kind in ("circle", "annulus"):
        lo, hi = np.deg2rad(region.angle_range_deg)
        if hi - lo < 2 * np.pi - 1e-9:
            arc = (theta + float(lo), theta + float(hi))
        if hi - lo < np.pi - 1e-9:
            sector = (theta + float(lo), theta + float(hi))
        if region.kind == "annulus":
            assert region.radius is not None
            r_in, r_out = region.radius
    elif region.kind == "box":
        assert region.offset is not None
        (dx0, dx1), (dy0, dy1), (dz0, _dz1) = region.offset
        box = ((x + dx0, x + dx1), (y + dy0, y + dy1))
        z += dz0  # a fixed dz moves the plane (relaxation_applies refuses a dz range)
        corners = [np.hypot(a, b) for a in box[0] for b in box[1]]
        r_out = float(max(corners))
        r_in = 0.0
    if spacing and space.symmetry == "3-fold" and region.kind != "fixed" and space.min_joint_spacing > 0:
        r_in = max(r_in, space.min_joint_spacing / np.sqrt(3.0))
    return _Joint(plate, z, region.kind, (x, y), float(r_in), float(r_out), sector, box, arc)


@dataclass(frozen=True, eq=False)
class _Instance:
    """One leg line the SDP carries: free leg ``j`` at the (conjugated) pose ``(p, R)``."""

    p: NDArray[np.float64]
    R: NDArray[np.float64]
    home: bool
    uses: list[tuple[int, int]]  # (LMI pose index, rotation k) this line serves


def _instances(poses: Poses, home: Poses, symmetric: bool) -> list[_Instance]:
    """The lines of one free leg: at each pose (and, with 3-fold symmetry, at each pose
    seen from the copies turned by 120 and 240 degrees), and at home."""
    out: list[_Instance] = []
    turns = range(3) if symmetric else range(1)

    def add(p: NDArray[np.float64], R: NDArray[np.float64], use: tuple[int, int] | None, is_home: bool) -> None:
        for inst in out:
            if np.allclose(inst.p, p, atol=1e-12) and np.allclose(inst.R, R, atol=1e-12):
                if use is not None:
                    inst.uses.append(use)
                if is_home:
                    object.__setattr__(inst, "home", True)
                return
        out.append(_Instance(p, R, is_home, [] if use is None else [use]))

    for k in turns:
        Rz = rpy_to_matrix(np.array([0.0, 0.0, 2 * np.pi * k / 3]))
        add(Rz.T @ home.position[0], Rz.T @ home.rotation[0] @ Rz, None, True)
    for i in range(len(poses)):
        for k in turns:
            Rz = rpy_to_matrix(np.array([0.0, 0.0, 2 * np.pi * k / 3]))
            add(Rz.T @ poses.position[i], Rz.T @ poses.rotation[i] @ Rz, (i, k), False)
    return out


def _interval_dot(
    c: NDArray[np.float64], ranges: tuple[tuple[float, float], tuple[float, float]]
) -> tuple[float, float]:
    lo = sum(min(c[i] * a, c[i] * b) for i, (a, b) in enumerate(ranges))
    hi = sum(max(c[i] * a, c[i] * b) for i, (a, b) in enumerate(ranges))
    return float(lo), float(hi)


def _separations(inst: _Instance, base: _Joint, platform: _Joint) -> tuple[tuple[float, float], tuple[float, float]]:
    """Signed separations of the joint planes along each plate's normal: world ``b_z - a_z``
    over the platform region, and in {M} ``z_b - (R^T (a - p))_z`` over the base region."""
    p, R = inst.p, inst.R
    lo, hi = _interval_dot(R[2, :2], platform.xy_range())
    world = (p[2] + R[2, 2] * platform.z + lo - base.z, p[2] + R[2, 2] * platform.z + hi - base.z)
    lo, hi = _interval_dot(R[:2, 2], base.xy_range())
    const = platform.z - (R[2, 2] * base.z - R[:, 2] @ p)
    return world, (const - hi, const - lo)


# ---------------------------------------------------------------------------- the SDP

#: Clarabel's static regularisation, tried in turn: the optimal face of these relaxations
#: is degenerate (the legs' blocks are interchangeable), and with its default of 1e-8
#: Clarabel stops with a numerical error on some of them; 1e-7 solves every case here.
CLARABEL_REGULARISATION = (1e-7, 1e-6)


#: Slack added to the bound, by status (optimal, inaccurate): the solver's answer is a
#: primal point, whose value may fall short of the SDP's optimum by the duality gap it
#: stopped at (Clarabel stops at an absolute or a relative gap of 1e-8 when optimal, of
#: its reduced 5e-5 when inaccurate), so the bound is raised by ten times that,
#: relative with an absolute floor (:func:`_raised`), and stays an upper bound.
GAP_SLACK = (1e-7, 5e-4)


def _raised(t: float, status: int) -> float:
    """A solver's (scaled, dimensionless) optimum raised by the gap it may have stopped at."""
    return t + GAP_SLACK[min(status, 1)] * max(abs(t), 1.0)


def _solve(problem: Any, solver: str, time_limit: float | None = None) -> tuple[int, str]:
    """Clarabel with more regularisation than its default, then more again if it fails."""
    options = tuple({"static_regularization_constant": r} for r in CLARABEL_REGULARISATION)
    return _solve_sdp(problem, solver, options, time_limit)


@dataclass
class _Build:
    """The numeric pieces of one relaxation: forms as rows over ``z = (1, x_1, ...)``."""

    n: int
    instances: list[_Instance]
    nonneg: list[list[int]]  # per instance, indices into forms of linear cuts g(z) >= 0
    forms: list[NDArray[np.float64]]
    fixed: list[NDArray[np.float64]]  # rows f with Y f = 0
    equal: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]
    discs: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, float, str]]
    socs: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]]
    unit: list[NDArray[np.int64]]
    plucker: list[tuple[NDArray[np.int64], NDArray[np.int64]]]
    point: list[dict[str, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]]


class _Frame:
    """The working coordinates ``x = T w`` of world lines: moments about ``origin`` in
    units of ``length``, so the entries of ``Y`` are of order one."""

    def __init__(self, origin: NDArray[np.float64], length: float) -> None:
        shift = np.eye(6)
        shift[:3, 3:] = -skew(origin)
        self.T = np.diag([1 / length] * 3 + [1.0] * 3) @ shift
        self.Tinv = np.linalg.inv(self.T)
        self.length = length


def _plate_forms(
    M: NDArray[np.float64], joint: _Joint, sign: float, length: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``q_hat_x, q_hat_y`` (in units of ``length``) and ``delta`` as rows over ``x``,
    with ``M`` the map from ``x`` to lines in the plate's frame."""
    z0 = joint.z
    qx = sign * np.array([0.0, -1.0, 0.0, z0, 0.0, 0.0]) @ M / length
    qy = sign * np.array([1.0, 0.0, 0.0, 0.0, z0, 0.0]) @ M / length
    dz = sign * np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]) @ M
    return qx, qy, dz


def _build(
    space: DesignSpace,
    problem: Problem,
    j: int,
    instances: list[_Instance],
    frame: _Frame,
    cuts: tuple[str, ...],
    regions: dict[str, _Joint] | None = None,
) -> _Build:
    n = 1 + 6 * len(instances)
    joints = regions or {plate: _joints(space, plate, j, "spacing" in cuts) for plate in ("base", "platform")}
    stroke = problem.limits.stroke
    incl = space.max_leg_inclination
    L0 = frame.length
    b = _Build(n, instances, [], [], [], [], [], [], [], [], [])

    def lift(row: NDArray[np.float64], u: int, const: float = 0.0) -> NDArray[np.float64]:
        out = np.zeros(n)
        out[0] = const
        out[1 + 6 * u : 7 + 6 * u] = row
        return out

    def add_nonneg(u: int, row: NDArray[np.float64]) -> None:
        b.forms.append(row)
        b.nonneg[u].append(len(b.forms) - 1)

    for u, inst in enumerate(instances):
        b.nonneg.append([])
        block = np.arange(1 + 6 * u, 7 + 6 * u)
        b.unit.append(block[3:])
        b.plucker.append((block[:3], block[3:]))
        (wlo, whi), (mlo, mhi) = _separations(inst, joints["base"], joints["platform"])
        if wlo * whi <= 0 or mlo * mhi <= 0:
            raise OptionError(
                f"leg {j}: the base and platform joint planes may cross at a workspace pose (separations "
                f"[{wlo:.3g}, {whi:.3g}] m and [{mlo:.3g}, {mhi:.3g}] m): the relaxation needs the plates apart"
            )
        maps = {"base": frame.Tinv, "platform": _to_frame(inst.p, inst.R) @ frame.Tinv}
        seps = {"base": (wlo, whi), "platform": (mlo, mhi)}
        b.point.append({})
        for plate, joint in joints.items():
            lo, hi = seps[plate]
            sign = 1.0 if lo > 0 else -1.0
            h_lo, h_hi = sorted((abs(lo), abs(hi)))
            qx, qy, dz = (lift(r, u) for r in _plate_forms(maps[plate], joint, sign, L0))
            b.point[u][plate] = (qx, qy, dz)
            if joint.kind == "fixed":
                a = np.array([joint.point[0], joint.point[1], joint.z])
                C = np.hstack([np.eye(3), -skew(a)]) @ maps[plate] / L0  # m - a x d = 0
                b.fixed.extend(lift(row, u) for row in C)
            if "sector" in cuts:
                add_nonneg(u, dz)
            if joint.kind != "fixed":
                _region_cuts(b, u, qx, qy, dz, joint, L0, cuts, add_nonneg)
            # the stroke holds at the poses the optimiser scores, which need not include home
            if "stroke" in cuts and stroke is not None and inst.uses:
                lmin, lmax = float(stroke[0]), float(stroke[1])
                add_nonneg(u, dz - lift(np.zeros(6), u, h_lo / lmax))
                if lmin > 0 and h_hi / lmin < 1:
                    add_nonneg(u, lift(np.zeros(6), u, h_hi / lmin) - dz)
            if "inclination" in cuts and incl is not None and inst.home and plate == "base":
                add_nonneg(u, dz - lift(np.zeros(6), u, float(np.cos(incl))))
    # one joint, the same point in every line of the leg: X_u delta_v = X_v delta_u
    for plate in ("base", "platform"):
        if joints[plate].kind == "fixed":
            continue
        for u in range(len(instances)):
            for v in range(u + 1, len(instances)):
                qxu, qyu, du = b.point[u][plate]
                qxv, qyv, dv = b.point[v][plate]
                b.equal.append((qxu, dv, qxv, du))
                b.equal.append((qyu, dv, qyv, du))
    return b


def _region_cuts(
    b: _Build,
    u: int,
    qx: NDArray[np.float64],
    qy: NDArray[np.float64],
    dz: NDArray[np.float64],
    joint: _Joint,
    L0: float,
    cuts: tuple[str, ...],
    add_nonneg: Any,
) -> None:
    """The ``disc``, ``soc`` and ``sector`` cuts of one movable joint of line ``u``."""
    if "disc" in cuts:
        b.discs.append((qx, qy, dz, joint.r_in / L0, joint.r_out / L0, joint.kind))
    if "soc" in cuts:
        b.socs.append((qx, qy, dz, joint.r_out / L0))
    if "sector" not in cuts:
        return
    if joint.sector is not None:
        t0, t1 = joint.sector
        # (x, y) on the inner side of each edge; beyond the chord at r_in cos(half width)
        add_nonneg(u, np.sin(t1) * qx - np.cos(t1) * qy)
        add_nonneg(u, -np.sin(t0) * qx + np.cos(t0) * qy)
        mid, half = (t0 + t1) / 2, (t1 - t0) / 2
        add_nonneg(u, np.cos(mid) * qx + np.sin(mid) * qy - joint.r_in / L0 * np.cos(half) * dz)
    if joint.box is not None:
        (x0, x1), (y0, y1) = joint.box
        add_nonneg(u, qx - x0 / L0 * dz)
        add_nonneg(u, x1 / L0 * dz - qx)
        add_nonneg(u, qy - y0 / L0 * dz)
        add_nonneg(u, y1 / L0 * dz - qy)


def _constraints(Y: Any, b: _Build, cuts: tuple[str, ...]) -> list[Any]:
    cp = _cvxpy()
    cons = [Y[0, 0] == 1]
    for idx in b.unit:
        cons.append(cp.sum(cp.hstack([Y[i, i] for i in idx])) == 1)
    for m, d in b.plucker:
        cons.append(cp.sum(cp.hstack([Y[i, k] for i, k in zip(m, d, strict=True)])) == 0)
    if b.fixed:
        F = np.array(b.fixed)
        cons.append(Y @ F.T == 0)
    if b.equal:
        A1 = np.array([e[0] for e in b.equal])
        B1 = np.array([e[1] for e in b.equal])
        A2 = np.array([e[2] for e in b.equal])
        B2 = np.array([e[3] for e in b.equal])
        cons.append(cp.sum(cp.multiply(A1 @ Y, B1), axis=1) == cp.sum(cp.multiply(A2 @ Y, B2), axis=1))
    for qx, qy, dz, r_in, r_out, kind in b.discs:
        q2 = qx @ Y @ qx + qy @ Y @ qy
        d2 = dz @ Y @ dz
        if kind == "circle":
            cons.append(q2 == r_out**2 * d2)
        else:
            cons.append(q2 <= r_out**2 * d2)
            if r_in > 0:
                cons.append(q2 >= r_in**2 * d2)
    G = np.array(b.forms) if b.forms else np.zeros((0, b.n))
    if len(G):
        cons.append(G @ Y[:, 0] >= 0)
    for qx, qy, dz, r_out in b.socs:
        e0 = np.zeros(b.n)
        e0[0] = 1.0
        rows = np.vstack([e0, G])
        # |E[q_hat g]| <= r E[delta g] for g = 1 and every linear cut g >= 0 of any line of the
        # leg: on the machine tool the other lines' cuts lower the bound by 3 %
        Q = cp.vstack([qx @ Y @ rows.T, qy @ Y @ rows.T])
        cons.append(cp.norm(Q, 2, axis=0) <= r_out * (dz @ Y @ rows.T))
    if "rlt" in cuts and len(G):
        home = [i for u, inst in enumerate(b.instances) if inst.home for i in b.nonneg[u]]
        pairs = set()
        for u in range(len(b.instances)):
            own = b.nonneg[u]
            for a in own:
                for c in own + home:
                    pairs.add((min(a, c), max(a, c)))
        if pairs:
            ia, ic = (np.array(x) for x in zip(*sorted(pairs), strict=True))
            cons.append(cp.sum(cp.multiply(G[ia] @ Y, G[ic]), axis=1) >= 0)
    return cons


@dataclass(frozen=True, eq=False)
class _Solved:
    status: int
    message: str
    t: float | None  # scaled
    Y: list[NDArray[np.float64]]
    K: NDArray[np.float64] | None  # (P, 6, 6) scaled relaxed stiffness
    decisive: int
    scores: NDArray[np.float64] | None = None  # (legs,) what each leg's lifting gains t (:func:`_lifting_scores`)
    groups: tuple[tuple[int, ...], ...] = ()  # the legs that shared one moment matrix (:func:`leg_groups`)


def _relax(
    problem: Problem,
    space: DesignSpace,
    poses: Poses,
    scales: Scales,
    frame: _Frame,
    cuts: tuple[str, ...],
    solver: str,
    regions: list[dict[str, _Joint]] | None = None,
    time_limit: float | None = None,
    reduce: bool = True,
) -> _Solved:
    """The SDP on ``poses`` (joint ``regions`` per free leg, the design space's by default).

    With ``reduce`` the legs of one :func:`leg_groups` group share a moment matrix (the same
    optimum, fewer variables); ``Y`` still has one matrix per free leg.
    """
    cp = _cvxpy()
    symmetric = space.symmetry == "3-fold"
    free = 2 if symmetric else 6
    instances = _instances(poses, space.start.home, symmetric)
    k = np.asarray(problem.legs.stiffness, dtype=float) / scales.stiffness
    P = len(poses)
    m = assemble(space.start, problem.body, Legs(problem.legs.stiffness, np.zeros(6)), poses)
    Nh = scales.inertia_form(m.N)
    joints = regions or [
        {plate: _joints(space, plate, j, "spacing" in cuts) for plate in ("base", "platform")} for j in range(free)
    ]
    # with 3-fold symmetry the two free legs carry the six legs' stiffnesses in turn: kept apart
    groups = leg_groups(joints, k) if reduce and not symmetric else tuple((j,) for j in range(free))
    builds = [_build(space, problem, g[0], instances, frame, cuts, joints[g[0]]) for g in groups]
    Ys = [cp.Variable((b.n, b.n), PSD=True) for b in builds]
    cons: list[Any] = []
    for Y, b in zip(Ys, builds, strict=True):
        cons += _constraints(Y, b, cuts)
    maps = _leg_maps(scales, frame, instances, symmetric)
    parts: list[list[Any]] = [[] for _ in range(P)]
    for g, Y in zip(groups, Ys, strict=True):
        for u, inst in enumerate(instances):
            X = Y[1 + 6 * u : 7 + 6 * u, 1 + 6 * u : 7 + 6 * u]
            for (p, turn), F in zip(inst.uses, maps[u], strict=True):
                weight = sum(k[2 * turn + j if symmetric else j] for j in g)
                parts[p].append(weight * (F @ X @ F.T))
    Kh = [cp.sum(parts[p]) if len(parts[p]) > 1 else parts[p][0] for p in range(P)]
    t = cp.Variable()
    stacked = cp.reshape(cp.hstack([cp.vec(e, order="C") for e in Kh]), (P, 6, 6), order="C")
    lmi = stacked - t * Nh >> 0  # one batched (P, 6, 6) constraint
    problem_ = cp.Problem(cp.Maximize(t), [*cons, lmi])
    status, message = _solve(problem_, solver, time_limit)
    if status >= 2 or t.value is None:
        return _Solved(status, message, None, [], None, 0)
    shared = [np.asarray(Y.value) for Y in Ys]
    Yv = [shared[next(i for i, g in enumerate(groups) if j in g)] for j in range(free)]
    Kv = np.array([np.asarray(e.value) for e in Kh])
    Kv = (Kv + np.swapaxes(Kv, 1, 2)) / 2
    mu2 = _generalised_min(Kv, Nh)
    scores = _lifting_scores(lmi.dual_value, Nh, Yv, k, instances, maps, symmetric)
    return _Solved(status, message, float(t.value), Yv, Kv, int(np.argmin(mu2)), scores, groups)


def _generalised_min(K: NDArray[np.float64], N: NDArray[np.float64]) -> NDArray[np.float64]:
    """``lambda_min(K_p, N_p)`` for each pose (N positive definite)."""
    L = np.linalg.cholesky(N)
    Li = np.linalg.inv(L)
    return np.asarray(np.linalg.eigvalsh(Li @ K @ np.swapaxes(Li, 1, 2))[:, 0], dtype=np.float64)


# ---------------------------------------------------------------------------- front door


def _objective(problem: Problem) -> tuple[DesignSpace, OptimizeSettings, DesignObjective]:
    reason = relaxation_applies(problem)
    if reason is not None:
        raise OptionError(f"no geometry bound for {problem.name}: {reason}")
    space, settings = problem.require_design()
    return space, settings, DesignObjective(problem, space, settings)


def _in_units(problem: Problem, objective: str, t: float | None) -> float | None:
    return None if t is None else objective_bound(problem, objective, t)


def _per_pose_mu2(space: DesignSpace, problem: Problem, values: dict[str, float], poses: Poses) -> NDArray[np.float64]:
    design = space.build(values)
    m = assemble(design.geometry, problem.body, design.legs, poses)
    return natural_frequencies(m.K, m.N, check_singular=False)[:, 0] ** 2
