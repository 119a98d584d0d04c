"""SDP formulations on cvxpy (Clarabel by default, SCS as a cross-check).

Every problem is non-dimensionalised before it is solved (a length, a mass and a time
scale: in physical units Clarabel returns inaccurate answers on these LMIs) and every
answer is checked afterwards with an eigenvalue computation over all the poses.

- :func:`min_damping_lmi`: the least ``t = xi^2`` with ``t K_p - 4 N_p >= 0`` at every
  pose; for large pose sets by constraint generation with the compiled Cholesky kernel.
- :func:`allocate_stiffness`: per-leg ``k_i >= 0`` within a budget maximising the worst
  generalised margin ``K_p(k) >= s N_p``.
- :func:`allocate_damping`: the least total ``sum delta_i`` with the hyperbolicity
  certificate ``nu_p^2 N_p + nu_p D_p(delta) + K_p < 0`` at every pose, alternating
  between the LMI in ``delta`` and the best ``nu_p`` of Duffin's test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import per_leg, plain
from ..analysis import (
    below_bound,
    convex_reason,
    damping_scale,
    damping_shape,
    duffin_test,
    feasible_poses,
    least_xi,
    workspace_damping_scale,
    workspace_mu_min,
)
from ..errors import OptionError, SingularConfigurationError
from ..model import (
    Geometry,
    Legs,
    Limits,
    ModelExtensions,
    ModelMatrices,
    Platform,
    Poses,
    RigidBody,
    StrutInertia,
    Workspace,
    assemble,
    damping_matrix,
    leg_lines,
    takes_platform,
)
from ._solve import Scales, SDPResult, _cvxpy, _scales, _solve, _verdict

__all__ = ["min_damping_lmi", "allocate_stiffness", "allocate_damping", "size_damping_per_leg"]


def _model_forms(
    geometry: Geometry, body: RigidBody, legs: Legs, poses: Poses, struts: StrutInertia | None, scales: Scales
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    m = assemble(geometry, body, legs, poses, struts)
    return scales.stiffness_form(m.K), scales.inertia_form(m.N)


#: Poses of the first SDP of constraint generation: the worst pose and a strided few.
FIRST_POSES = 8


def _min_damping_lmi(
    geometry: Geometry,
    body: RigidBody,
    stiffness: ArrayLike | float,
    poses: Poses,
    *,
    struts: StrutInertia | None = None,
    solver: str = "CLARABEL",
    max_poses: int = 1000,
    generate: bool = True,
) -> SDPResult:
    """The loose form of :func:`min_damping_lmi` (the package's own callers)."""
    cp = _cvxpy()
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 1:
        raise OptionError(f"max_poses = {plain(max_poses)}: give a whole number >= 1 of poses per SDP")
    if not isinstance(generate, bool):
        raise OptionError(f"generate = {plain(generate)}: give True (constraint generation) or False (one SDP)")
    if not generate and len(poses) > max_poses:
        raise OptionError(
            f"generate = False solves one SDP over all {len(poses)} poses: give max_poses >= {len(poses)}"
        )
    k = per_leg("stiffness", stiffness)
    legs = Legs(k, np.zeros(6))
    scales = _scales(geometry, body, k)
    P = len(poses)
    try:
        check: Any = workspace_mu_min(Platform(geometry, body, legs, struts), poses)
    except SingularConfigurationError:
        check = None  # K singular somewhere: the SDP says it is infeasible
    if not generate and P <= max_poses:
        active = np.arange(P)
    else:
        first = min(P, FIRST_POSES, max_poses)
        worst = np.array([] if check is None else [check.pose_index], dtype=np.intp)
        active = np.union1d(np.linspace(0, P - 1, first).astype(np.intp), worst)[:max_poses]
    iterations = 0
    while True:
        Kh, Nh = _model_forms(geometry, body, legs, poses[active], struts, scales)
        t = cp.Variable(nonneg=True)
        problem = cp.Problem(cp.Minimize(t), [t * Kh - 4 * Nh >> 0])
        status, message = _solve(problem, solver)
        iterations += 1
        if status >= 2 or t.value is None:
            return SDPResult({}, None, False, status, message, solver, None, None, len(active), iterations)
        xi = float(np.sqrt(t.value)) * scales.time
        if len(active) == P:
            break
        # poses whose mu_min^2 falls below 4/xi^2 (by more than the solver's tolerance)
        violated = below_bound(geometry, body, legs, poses, struts, 4.0 / xi**2 * (1 - 1e-7))
        violated = np.setdiff1d(violated, active)
        if violated.size == 0:
            break
        active = np.union1d(active, violated[: max(1, max_poses // 2)])
    if check is None:
        check = workspace_mu_min(Platform(geometry, body, legs, struts), poses)
    verified = float(least_xi(np.sqrt(check.mu2)))
    discrepancy = abs(xi - verified) / verified
    success, message = _verdict(status, message, discrepancy)
    return SDPResult(
        x={"xi": xi, "damping": (xi * k).tolist()},
        fun=xi,
        success=success,
        status=status,
        message=message,
        solver=solver,
        verified=verified,
        discrepancy=discrepancy,
        poses_used=len(active),
        iterations=iterations,
        details={"worst_pose_index": check.pose_index},
    )


def allocate_stiffness(
    geometry: Geometry,
    body: RigidBody,
    poses: Poses,
    budget: float,
    *,
    cost: ArrayLike | float = 1.0,
    struts: StrutInertia | None = None,
    solver: str = "CLARABEL",
) -> SDPResult:
    """Per-leg stiffness within a budget that maximises the worst ``mu_min^2``.

    Maximises ``s`` subject to ``K_p(k) - s N_p >= 0`` at every pose, ``k_i >= 0`` and
    ``sum c_i k_i <= budget`` (N/m with unit costs: the total stiffness), linear in
    ``k`` and ``s``. ``s`` is the worst squared frequency, so at any ``xi`` the margin
    ``xi^2 s - 4`` is the best any allocation reaches. ``details`` reports the equal
    allocation with the same budget and the gain over it.
    """
    cp = _cvxpy()
    c = per_leg("cost", cost)
    if np.any(c <= 0) or not np.isfinite(budget) or budget <= 0:
        raise OptionError(f"budget = {plain(budget)} and cost = {c.tolist()}: both must be positive")
    equal = np.full(6, budget / float(np.sum(c)))
    scales = _scales(geometry, body, equal)
    lines = leg_lines(geometry, poses)
    Wh = scales.lines(lines)
    outer = np.einsum("pia,pib->ipab", Wh, Wh)  # (6, P, 6, 6)
    m = assemble(geometry, body, Legs(equal, np.zeros(6)), poses, struts)
    Nh = scales.inertia_form(m.N)
    kh = cp.Variable(6, nonneg=True)  # in units of scales.stiffness
    s = cp.Variable()
    Kh = sum(kh[i] * outer[i] for i in range(6))
    # the budget in scaled units too: a constraint with coefficients ~1e7 is what made Clarabel inaccurate
    problem = cp.Problem(cp.Maximize(s), [Kh - s * Nh >> 0, c @ kh <= budget / scales.stiffness])
    status, message = _solve(problem, solver)
    if status >= 2 or kh.value is None:
        return SDPResult({}, None, False, status, message, solver, None, None, len(poses), 1)
    k = np.clip(kh.value, 0.0, None) * scales.stiffness
    mu2 = float(s.value) / scales.time**2
    # eigenvalue checks over every pose, of the answer and of equal legs
    tiny = np.where(k > 1e-9 * k.max(), k, 1e-9 * k.max())  # Legs needs k > 0; a dropped leg keeps a trace
    verified = workspace_mu_min(Platform(geometry, body, Legs(tiny, np.zeros(6)), struts), poses).mu2
    equal_mu2 = workspace_mu_min(Platform(geometry, body, Legs(equal, np.zeros(6)), struts), poses).mu2
    discrepancy = abs(mu2 - verified) / verified
    success, message = _verdict(status, message, discrepancy)
    return SDPResult(
        x={"stiffness": k.tolist()},
        fun=mu2,
        success=success,
        status=status,
        message=message,
        solver=solver,
        verified=float(verified),
        discrepancy=discrepancy,
        poses_used=len(poses),
        iterations=1,
        details={
            "budget": float(budget),
            "cost": c.tolist(),
            "equal_stiffness": equal.tolist(),
            "mu_min_rad_s": float(np.sqrt(verified)),
            "equal_mu_min_rad_s": float(np.sqrt(equal_mu2)),
            "gain": float(np.sqrt(verified / equal_mu2) - 1.0),
        },
    )


def _allocate_damping(
    geometry: Geometry,
    body: RigidBody,
    stiffness: ArrayLike | float,
    poses: Poses,
    *,
    struts: StrutInertia | None = None,
    extensions: ModelExtensions | None = None,
    solver: str = "CLARABEL",
    margin: float = 1e-6,
    max_iterations: int = 20,
    rtol: float = 1e-6,
) -> SDPResult:
    """The loose form of :func:`allocate_damping` (the package's own callers)."""
    cp = _cvxpy()
    k = per_leg("stiffness", stiffness)
    scales = _scales(geometry, body, k)
    m = assemble(geometry, body, Legs(k, np.zeros(6)), poses, struts, extensions)
    start = _proportional_start(geometry, body, k, poses, m, struts=struts, extensions=extensions, solver=solver)
    if isinstance(start, SDPResult):
        return start  # the proportional LMI gave no answer to start from
    delta, nu, kept = start
    lmi = _damping_lmi(m, scales)
    search = _DampingSearch(delta, nu, kept, [float(np.sum(delta))])
    for _ in range(max_iterations):
        if not _damping_step(cp, lmi, search, margin=margin, rtol=rtol, solver=solver):
            break
    return _damping_result(lmi, search, solver, len(poses))


def _proportional_start(
    geometry: Geometry,
    body: RigidBody,
    k: NDArray[np.float64],
    poses: Poses,
    m: ModelMatrices,
    *,
    struts: StrutInertia | None,
    extensions: ModelExtensions | None,
    solver: str,
) -> SDPResult | tuple[NDArray[np.float64], NDArray[np.float64], tuple[int, str]]:
    """The start of :func:`allocate_damping`: proportional damping, its certificates and status.

    Returns ``(delta, nu, (status, message))``, or :func:`min_damping_lmi`'s result when
    that SDP gives no answer (paper's model only).
    """
    F = m.D  # joint friction: damping that is there whatever the legs' dampers
    if convex_reason(extensions) is None:  # the paper's model: the LMI gives the proportional start
        base = _min_damping_lmi(geometry, body, k, poses, struts=struts, solver=solver)
        if base.fun is None:
            return base
        start: tuple[int, str] = (base.status, f"{base.message} (proportional damping from the LMI)")
        xi0 = base.fun * (1 + 1e-6)
        return xi0 * k, np.full(len(poses), -2.0 / xi0), start
    s_star = float(damping_scale(m.K, damping_matrix(m.lines, k), m.N, F).scale.max())
    if not np.isfinite(s_star):
        raise OptionError("no damping of the legs over-damps these poses: check the model")
    delta = s_star * (1 + 1e-6) * k
    nu = duffin_test(m.K, damping_matrix(m.lines, delta) + F, m.N).best_nu
    return delta, nu, (0, "proportional damping at Duffin's least factor")


@dataclass(frozen=True, eq=False)
class _DampingLMI:
    """The data of :func:`allocate_damping`'s LMIs: the model at its poses and its scaled forms."""

    m: ModelMatrices
    F: NDArray[np.float64]  # joint friction damping, N s/m
    Kh: NDArray[np.float64]
    Nh: NDArray[np.float64]
    Fh: NDArray[np.float64]
    outer: NDArray[np.float64]  # (6, P, 6, 6): each leg's scaled line, squared
    time: float  # the time scale, s
    damping_unit: float  # N s/m


def _damping_lmi(m: ModelMatrices, scales: Scales) -> _DampingLMI:
    """The model's forms in the units of ``scales``."""
    F = m.D
    Kh, Nh = scales.stiffness_form(m.K), scales.inertia_form(m.N)
    Fh = scales.stiffness_form(F) / scales.time
    Wh = scales.lines(m.lines)
    outer = np.einsum("pia,pib->ipab", Wh, Wh)
    return _DampingLMI(m, F, Kh, Nh, Fh, outer, scales.time, scales.stiffness * scales.time)


@dataclass
class _DampingSearch:
    """The alternation of :func:`allocate_damping` so far."""

    delta: NDArray[np.float64]  # the last certified damping, N s/m
    nu: NDArray[np.float64]  # every pose's certificate, 1/s
    kept: tuple[int, str]  # the status of delta (a later failed solve keeps it)
    history: list[float]  # the total of each certified delta
    status: int = 0  # the last solve's
    message: str = "optimal"
    iterations: int = 0


def _damping_step(
    cp: Any, lmi: _DampingLMI, search: _DampingSearch, *, margin: float, rtol: float, solver: str
) -> bool:
    """One alternation: the LMI in ``delta`` at the current ``nu``, then the best ``nu`` for its answer.

    Updates ``search`` and returns whether to go on.
    """
    nuh = search.nu * lmi.time  # dimensionless certificates
    dh = cp.Variable(6, nonneg=True)
    fixed = np.broadcast_to(nuh[:, None, None] ** 2, lmi.Nh.shape) * lmi.Nh + nuh[:, None, None] * lmi.Fh + lmi.Kh
    linear: Any = sum(dh[i] * (nuh[:, None, None] * lmi.outer[i]) for i in range(6))  # a cvxpy expression
    constraint = -(fixed + linear) - margin * lmi.Nh >> 0
    problem = cp.Problem(cp.Minimize(cp.sum(dh)), [constraint])
    search.status, search.message = _solve(problem, solver)
    search.iterations += 1
    if search.status >= 2 or dh.value is None:
        return False
    new = np.clip(dh.value, 0.0, None) * lmi.damping_unit
    m = lmi.m
    check = duffin_test(m.K, damping_matrix(m.lines, new) + lmi.F, m.N)
    if not check.overdamped.all():
        return False  # rounding left a pose uncertified: keep the last certified answer
    search.delta = new
    search.kept = (search.status, search.message)
    history = search.history
    history.append(float(np.sum(new)))
    search.nu = np.where(np.isfinite(check.best_nu), check.best_nu, search.nu)
    return not history[-2] - history[-1] <= rtol * history[-2]


def _damping_result(lmi: _DampingLMI, search: _DampingSearch, solver: str, poses_used: int) -> SDPResult:
    """:func:`allocate_damping`'s answer, checked by Duffin's test at every pose."""
    m, delta, kept, history = lmi.m, search.delta, search.kept, search.history
    final = duffin_test(m.K, damping_matrix(m.lines, delta) + lmi.F, m.N)
    total = float(np.sum(delta))
    if search.status >= 2 and kept[0] <= 1:
        message = search.message
        kept = (kept[0], f"{kept[1]} (a later SDP solve failed: {message}; the last certified damping is returned)")
    return SDPResult(
        x={"damping": delta.tolist()},
        fun=total,
        success=bool(final.overdamped.all()) and kept[0] <= 1,
        status=kept[0] if final.overdamped.all() else 2,
        message=kept[1] if final.overdamped.all() else "the damping found does not over-damp every pose",
        solver=solver,
        verified=float(np.min(final.certificate_margin)),
        discrepancy=None,
        poses_used=poses_used,
        iterations=search.iterations,
        details={
            "proportional_total": history[0],
            "saving": 1.0 - total / history[0],
            "history": history,
            "overdamped_everywhere": bool(final.overdamped.all()),
        },
    )


#: Poses whose model matrices the final check of :func:`size_damping_per_leg` holds at once.
_CHECK_BLOCK = 32_768


def _size_damping_per_leg(
    geometry: Geometry,
    body: RigidBody,
    stiffness: ArrayLike | float,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    struts: StrutInertia | None = None,
    extensions: ModelExtensions | None = None,
    solver: str = "CLARABEL",
    max_poses: int = 256,
    rounds: int = 6,
    extra_poses: Poses | None = None,
) -> SDPResult:
    """The loose form of :func:`size_damping_per_leg` (the package's own callers)."""
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 1:
        raise OptionError(f"max_poses = {plain(max_poses)}: give a whole number >= 1")
    k = per_leg("stiffness", stiffness)
    poses = feasible_poses(geometry, workspace, limits or Limits()).poses
    if extra_poses is not None:
        poses = Poses(
            np.concatenate([extra_poses.position, poses.position]),
            np.concatenate([extra_poses.rotation, poses.rotation]),
        )
    shape = damping_shape(Legs(k, np.zeros(6)))  # delta ∝ k: the reference shape to scale
    need = workspace_damping_scale(Platform(geometry, body, shape, struts, extensions), poses)
    chosen = np.union1d(np.argsort(need)[::-1][:max_poses], np.arange(0 if extra_poses is None else len(extra_poses)))
    result: SDPResult | None = None
    worst = np.inf
    solved = 0
    for _ in range(rounds):
        solved = len(chosen)
        result = _allocate_damping(
            geometry, body, k, poses[np.sort(chosen)], struts=struts, extensions=extensions, solver=solver
        )
        if result.fun is None:
            return result
        legs = Legs(k, np.asarray(result.x["damping"]))
        scale = workspace_damping_scale(Platform(geometry, body, legs, struts, extensions), poses)
        worst = float(scale.max())
        missing = np.setdiff1d(np.flatnonzero(scale > 1.0), chosen)
        if missing.size == 0:
            break
        chosen = np.union1d(chosen, missing[np.argsort(scale[missing])[::-1][:64]])
    assert result is not None
    ok = worst <= 1.0
    # the verdict and the certificates over every pose, not over the poses of the last solve; in
    # blocks, as a workspace may hold millions of poses
    delta, verified, everywhere = np.asarray(result.x["damping"]), np.inf, ok
    for start in range(0, len(poses), _CHECK_BLOCK):
        m = assemble(geometry, body, Legs(k, np.zeros(6)), poses[start : start + _CHECK_BLOCK], struts, extensions)
        final = duffin_test(m.K, damping_matrix(m.lines, delta) + m.D, m.N)
        verified = min(verified, float(np.min(final.certificate_margin)))
        everywhere = everywhere and bool(final.overdamped.all())
    return SDPResult(
        x=result.x,
        fun=result.fun,
        success=result.success and ok,
        status=result.status if ok else 2,
        message=result.message if ok else f"the damping found leaves some pose under-damped (factor {worst:.6g})",
        solver=solver,
        verified=verified,
        discrepancy=None,
        poses_used=solved,
        iterations=result.iterations,
        details={
            **result.details,
            "overdamped_everywhere": everywhere,
            "poses_checked": len(poses),
            "max_damping_scale": worst,
        },
    )


#: Catalogue measures that are monotone in ``mu_min^2`` at a fixed ``xi``: the ones the
#: SDP steps of :func:`sdp_refine` (and the geometry relaxation) can target.


# The public forms take one platform; the legs' stiffness is used, their damping is what
# these functions design.


@takes_platform("geometry", "body", "stiffness", "poses")
def min_damping_lmi(
    platform: Platform,
    poses: Poses,
    *,
    solver: str = "CLARABEL",
    max_poses: int = 1000,
    generate: bool = True,
) -> SDPResult:
    """The least ``xi`` with ``xi^2 K_p - 4 N_p`` positive semidefinite at every pose.

    Minimises ``t = xi^2`` subject to ``t K_p - 4 N_p >= 0`` (a batched ``(P, 6, 6)`` PSD
    constraint) by constraint generation: the first SDP holds the worst pose (the
    compiled, pruned minimum of ``mu_min``) and a strided few; the compiled Cholesky test
    then finds every pose the answer violates, up to ``max_poses // 2`` of them are
    added, and the SDP is solved again until none is violated. The answer is verified
    against ``2 / min mu_min`` over every pose.

    Parameters
    ----------
    platform : Platform
        The design on the paper's model (struts allowed, no extensions); its legs'
        stiffness is kept.
    poses : Poses
        P poses to over-damp.
    solver : str
        ``CLARABEL`` (default) or ``SCS``.
    max_poses : int
        Poses added per round at most; without generation, the most one SDP holds.
    generate : bool
        False solves one SDP over every pose (up to ``max_poses`` of them): the reference
        that constraint generation is tested against.
    """
    if convex_reason(platform.extensions) is not None:
        raise OptionError(
            f"min_damping_lmi is the paper's criterion, and this platform's model adds {', '.join(platform.model)}: "
            "use allocate_damping, which applies Duffin's criterion"
        )
    p = platform
    return _min_damping_lmi(
        p.geometry, p.body, p.legs.stiffness, poses, struts=p.struts, solver=solver, max_poses=max_poses,
        generate=generate,
    )  # fmt: skip


@takes_platform("geometry", "body", "stiffness", "poses")
def allocate_damping(
    platform: Platform,
    poses: Poses,
    *,
    solver: str = "CLARABEL",
    margin: float = 1e-6,
    max_iterations: int = 20,
    rtol: float = 1e-6,
) -> SDPResult:
    """The least total damping ``sum delta_i`` that over-damps every pose, legs unequal.

    For fixed certificates ``nu_p < 0`` the condition ``nu_p^2 N_p + nu_p D_p(delta) +
    K_p < 0`` is linear in ``delta``. Starting from the proportional answer (``delta =
    xi* k`` with ``nu = -2/xi*``), each iteration takes every pose's best ``nu_p`` for the
    current ``delta`` (Duffin's test), then solves the LMI in ``delta`` (with
    ``-Q_p >= margin N_p`` in scaled units); the total cannot grow, and the loop stops
    when it falls by less than ``rtol``. The answer is checked by Duffin's test at every
    pose.

    With extensions (actuators, joint friction, static load) K and the fixed friction
    damping come from that model, the legs' stiffness is the home stiffness that shapes the
    start (``delta = s* k`` with Duffin's least factor ``s*``), and
    ``details["proportional_total"]`` is that start's total.

    Parameters
    ----------
    platform : Platform
        The design and its model; its legs' stiffness is kept.
    poses : Poses
        P poses to over-damp.
    solver : str
        ``CLARABEL`` (default) or ``SCS``.
    margin, max_iterations, rtol
        The LMI's margin (scaled units), the most iterations, the relative fall of the
        total that ends them.
    """
    p = platform
    return _allocate_damping(
        p.geometry,
        p.body,
        p.legs.stiffness,
        poses,
        struts=p.struts,
        extensions=p.extensions,
        solver=solver,
        margin=margin,
        max_iterations=max_iterations,
        rtol=rtol,
    )


@takes_platform("geometry", "body", "stiffness", "workspace")
def size_damping_per_leg(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    solver: str = "CLARABEL",
    max_poses: int = 256,
    rounds: int = 6,
    extra_poses: Poses | None = None,
) -> SDPResult:
    """Per-leg damping of least total that over-damps every feasible pose of a workspace.

    :func:`allocate_damping` on the ``max_poses`` poses that need the most damping (by
    Duffin's least factor for ``delta ~ k``); the answer is then checked at every
    feasible pose, poses it leaves under-damped are added, and the SDP is solved again
    (at most ``rounds`` times). ``extra_poses`` (such as a refined decisive pose) are
    always among the poses solved and checked. ``details`` gives ``poses_checked`` and
    ``max_damping_scale`` (the least factor the answer would still need over all the
    poses: at most 1 when it over-damps them all).

    Parameters
    ----------
    platform : Platform
        The design and its model; its legs' stiffness is kept.
    workspace : Workspace
        Poses to cover; poses outside ``limits`` are left out.
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    solver, max_poses, rounds, extra_poses
        As above.
    """
    p = platform
    return _size_damping_per_leg(
        p.geometry,
        p.body,
        p.legs.stiffness,
        workspace,
        limits=limits,
        struts=p.struts,
        extensions=p.extensions,
        solver=solver,
        max_poses=max_poses,
        rounds=rounds,
        extra_poses=extra_poses,
    )
