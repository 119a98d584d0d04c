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

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._imports import optional
from .._validate import per_leg
from ..analysis._analyze import feasible_poses
from ..analysis._criteria import damping_scale, duffin_test, workspace_damping_scale, workspace_mu_min
from ..analysis._modal import _reduced
from ..errors import OptionError, StewartOptError
from ..model._geometry import Geometry, leg_lines
from ..model._matrices import Legs, ModelExtensions, RigidBody, StrutInertia, assemble, damping_matrix, stiffness_matrix
from ..model._poses import Poses
from ..model._workspace import Limits, Workspace
from ..problem._measures import MU_MIN_MEASURES
from ..problem._objective import DesignObjective, Outcome

__all__ = [
    "SDPResult",
    "SOLVER_STATUS",
    "Scales",
    "min_damping_lmi",
    "allocate_stiffness",
    "allocate_damping",
    "size_damping_per_leg",
    "sdp_refine",
    "smooth_refine",
    "SmoothResult",
]

#: cvxpy's statuses mapped once to ours: (status code, message).
SOLVER_STATUS: dict[str, tuple[int, str]] = {
    "optimal": (0, "optimal"),
    "optimal_inaccurate": (1, "the solver reports an inaccurate optimum: check the eigenvalue verification"),
    "infeasible": (2, "infeasible: no design satisfies the constraints"),
    "infeasible_inaccurate": (2, "infeasible (inaccurately): no design appears to satisfy the constraints"),
    "unbounded": (3, "unbounded: the problem needs a bound (a budget)"),
    "unbounded_inaccurate": (3, "unbounded (inaccurately): the problem needs a bound"),
    "solver_error": (4, "the solver failed"),
}
SOLVERS = ("CLARABEL", "SCS")

#: An answer (optimal or inaccurate) counts as a success when eigenvalues confirm it this well.
VERIFIED_RTOL = 1e-6


def _verdict(status: int, message: str, discrepancy: float) -> tuple[bool, str]:
    """Success and message once an answer has been checked by eigenvalues."""
    ok = status <= 1 and discrepancy <= VERIFIED_RTOL
    if status <= 1 and not ok:
        message = f"{message}, but the eigenvalue check disagrees"
    return ok, f"{message}; eigenvalue check agrees to {discrepancy:.1e}"


def _cvxpy() -> Any:
    return optional("cvxpy")


@dataclass(frozen=True, eq=False)
class Scales:
    """The frame and units problems are solved in.

    Screws are taken about ``origin`` (m, world frame: the platform's centre of mass at
    home), along ``axes`` (columns, world frame: its principal axes at home), with the
    rotations scaled by the radii of gyration ``gyration`` (m) about them; ``mass`` (kg)
    and ``stiffness`` (N/m) divide N and K, so the time scale is ``sqrt(mass /
    stiffness)`` (s). At home N becomes the identity.
    """

    gyration: tuple[float, float, float]
    mass: float
    stiffness: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axes: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))

    @property
    def time(self) -> float:
        return float(np.sqrt(self.mass / self.stiffness))

    @property
    def D(self) -> NDArray[np.float64]:
        """The congruence ``M -> D^T M D``: moves the reference point to ``origin`` (a twist
        about it is ``[[I, 0], [[c]x, I]]`` times the twist about the world origin, seen
        from the world) and gives every entry of K the unit N/m and of N the unit kg."""
        c = np.asarray(self.origin)
        move = np.eye(6)
        move[3:, :3] = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        turn = np.zeros((6, 6))
        turn[:3, :3] = turn[3:, 3:] = self.axes
        return move @ turn @ np.diag([1 / r for r in self.gyration] + [1.0] * 3)

    def stiffness_form(self, M: NDArray[np.float64]) -> NDArray[np.float64]:
        """``D^T M D / stiffness``: a stiffness-like matrix made dimensionless, ``(..., 6, 6)``."""
        D = self.D
        return D.T @ M @ D / self.stiffness

    def inertia_form(self, M: NDArray[np.float64]) -> NDArray[np.float64]:
        """``D^T M D / mass``."""
        D = self.D
        return D.T @ M @ D / self.mass

    def lines(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Leg lines (rows) in these units: ``w^T D``, so ``D^T (w w^T) D`` is their outer product."""
        return w @ self.D


def _scales(geometry: Geometry, body: RigidBody, stiffness: NDArray[np.float64]) -> Scales:
    home = geometry.home
    com = home.position[0] + home.rotation[0] @ body.com
    moments, axes = body.principal()
    gyration = tuple(float(x) for x in np.sqrt(moments / body.mass))
    return Scales(
        gyration,  # type: ignore[arg-type]
        body.mass,
        float(np.mean(stiffness)),
        tuple(float(x) for x in com),  # type: ignore[arg-type]
        home.rotation[0] @ axes,
    )


@dataclass(frozen=True, eq=False)
class SDPResult:
    """The outcome of an SDP formulation, verified by eigenvalues.

    Attributes
    ----------
    x : dict
        The solution in physical units (``xi`` in s, ``stiffness`` in N/m, ``damping`` in
        N s/m...).
    fun : float or None
        The objective in physical units.
    success : bool
    status : int
        0 optimal, 1 inaccurate, 2 infeasible, 3 unbounded, 4 solver error (of the
        answer returned; :func:`sdp_refine`, a search, gives 0 once it has a design and
        the last solve's status in ``message``).
    message : str
    solver : str
    verified : float or None
        The same quantity computed by eigenvalues from the solution, over every pose.
    discrepancy : float or None
        ``|fun - verified| / |verified|``.
    poses_used : int
        Poses in the final SDP (constraint generation may use fewer than all).
    iterations : int
        SDP solves.
    details : dict
        Formulation-specific numbers (the gain over equal legs, certificates...).
    """

    x: dict[str, Any]
    fun: float | None
    success: bool
    status: int
    message: str
    solver: str
    verified: float | None
    discrepancy: float | None
    poses_used: int
    iterations: int
    details: dict[str, Any] = field(default_factory=dict)


def _solve(problem: Any, solver: str) -> tuple[int, str]:
    cp = _cvxpy()
    if solver not in SOLVERS:
        raise OptionError(f"solver {solver!r} is unknown: choose one of {', '.join(SOLVERS)}")
    try:
        with warnings.catch_warnings():
            # (P, 6, 6) PSD constraints canonicalise on the SciPy backend; cvxpy says so each time.
            warnings.filterwarnings("ignore", message="The problem has an expression with dimension greater than 2")
            # inaccuracy is reported as a status, and checked by eigenvalues
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            if solver == "SCS":
                problem.solve(solver=solver, eps=1e-8, max_iters=100_000)
            else:
                problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        return 4, f"the solver failed: {exc}"
    return SOLVER_STATUS.get(problem.status, (4, f"unexpected solver status {problem.status!r}"))


def _model_forms(
    geometry: Geometry, body: RigidBody, legs: Legs, poses: Poses, struts: StrutInertia | None, scales: Scales
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    m = assemble(geometry, body, legs, poses, struts)
    return scales.stiffness_form(m.K), scales.inertia_form(m.N)


def min_damping_lmi(
    geometry: Geometry,
    body: RigidBody,
    stiffness: ArrayLike | float,
    poses: Poses,
    *,
    struts: StrutInertia | None = None,
    solver: str = "CLARABEL",
    max_poses: int = 1000,
) -> SDPResult:
    """The least ``xi`` with ``xi^2 K_p - 4 N_p`` positive semidefinite at every pose.

    Minimises ``t = xi^2`` subject to ``t K_p - 4 N_p >= 0`` (one batched ``(P, 6, 6)``
    PSD constraint). Up to ``max_poses`` poses are solved at once; beyond, by constraint
    generation: solve on a strided subset, find every pose the answer violates with the
    compiled Cholesky test, add up to ``max_poses // 2`` of them, repeat until none is
    violated. The answer
    is verified against ``2 / min mu_min`` over every pose.
    """
    cp = _cvxpy()
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 1:
        raise OptionError(f"max_poses = {max_poses!r}: give a whole number >= 1 of poses per SDP")
    k = per_leg("stiffness", stiffness)
    legs = Legs(k, np.zeros(6))
    scales = _scales(geometry, body, k)
    P = len(poses)
    if P <= max_poses:
        active = np.arange(P)
    else:
        stride = max(1, P // max_poses)
        active = np.arange(0, P, stride)[:max_poses]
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
        if P <= max_poses:
            break
        from ..analysis import _kernels

        # poses whose mu_min^2 falls below 4/xi^2 (by more than the solver's tolerance)
        violated = _kernels.below_bound(geometry, body, legs, poses, struts, 4.0 / xi**2 * (1 - 1e-7))
        violated = np.setdiff1d(violated, active)
        if violated.size == 0:
            break
        active = np.union1d(active, violated[: max(1, max_poses // 2)])
    check = workspace_mu_min(geometry, body, legs, poses, struts=struts)
    verified = 2.0 / float(np.sqrt(check.mu2))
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
        raise OptionError(f"budget = {budget!r} and cost = {c.tolist()}: both must be positive")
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
    verified = workspace_mu_min(geometry, body, Legs(tiny, np.zeros(6)), poses, struts=struts).mu2
    equal_mu2 = workspace_mu_min(geometry, body, Legs(equal, np.zeros(6)), poses, struts=struts).mu2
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


def allocate_damping(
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
    """The least total damping ``sum delta_i`` that over-damps every pose, legs unequal.

    For fixed certificates ``nu_p < 0`` the condition ``nu_p^2 N_p + nu_p D_p(delta) +
    K_p < 0`` is linear in ``delta``. Starting from the proportional answer (``delta =
    xi* k`` with ``nu = -2/xi*``), each iteration takes every pose's best ``nu_p`` for the
    current ``delta`` (Duffin's test), then solves the LMI in ``delta`` (with
    ``-Q_p >= margin N_p`` in scaled units); the total cannot grow, and the loop stops
    when it falls by less than ``rtol``. The answer is checked by Duffin's test at every
    pose.

    With ``extensions`` (actuators, joint friction, static load) K and the fixed friction
    damping come from that model, ``stiffness`` is the home stiffness that shapes the
    start (``delta = s* k`` with Duffin's least factor ``s*``), and
    ``details["proportional_total"]`` is that start's total.
    """
    cp = _cvxpy()
    k = per_leg("stiffness", stiffness)
    scales = _scales(geometry, body, k)
    m = assemble(geometry, body, Legs(k, np.zeros(6)), poses, struts, extensions)
    F = m.D  # joint friction: damping that is there whatever the legs' dampers
    if extensions is None or extensions.empty:
        base = min_damping_lmi(geometry, body, k, poses, struts=struts, solver=solver)
        if base.fun is None:
            return base
        start: tuple[int, str] = (base.status, f"{base.message} (proportional damping from the LMI)")
        xi0 = base.fun * (1 + 1e-6)
        delta = xi0 * k
        nu = np.full(len(poses), -2.0 / xi0)
    else:
        s_star = float(damping_scale(m.K, damping_matrix(m.lines, k), m.N, F).scale.max())
        if not np.isfinite(s_star):
            raise OptionError("no damping of the legs over-damps these poses: check the model")
        delta = s_star * (1 + 1e-6) * k
        nu = duffin_test(m.K, damping_matrix(m.lines, delta) + F, m.N).best_nu
        start = (0, "proportional damping at Duffin's least factor")
    Kh, Nh = scales.stiffness_form(m.K), scales.inertia_form(m.N)
    Fh = scales.stiffness_form(F) / scales.time
    Wh = scales.lines(m.lines)
    outer = np.einsum("pia,pib->ipab", Wh, Wh)
    damping_unit = scales.stiffness * scales.time  # N s/m
    history = [float(np.sum(delta))]
    status, message, iterations = 0, "optimal", 0
    kept = start  # the status of the answer in hand (a later failed solve keeps it)
    for _ in range(max_iterations):
        nuh = nu * scales.time  # dimensionless certificates
        dh = cp.Variable(6, nonneg=True)
        fixed = np.broadcast_to(nuh[:, None, None] ** 2, Nh.shape) * Nh + nuh[:, None, None] * Fh + Kh
        linear = sum(dh[i] * (nuh[:, None, None] * outer[i]) for i in range(6))
        constraint = -(fixed + linear) - margin * Nh >> 0
        problem = cp.Problem(cp.Minimize(cp.sum(dh)), [constraint])
        status, message = _solve(problem, solver)
        iterations += 1
        if status >= 2 or dh.value is None:
            break
        new = np.clip(dh.value, 0.0, None) * damping_unit
        check = duffin_test(m.K, damping_matrix(m.lines, new) + F, m.N)
        if not check.overdamped.all():
            break  # rounding left a pose uncertified: keep the last certified answer
        delta = new
        kept = (status, message)
        history.append(float(np.sum(delta)))
        nu = np.where(np.isfinite(check.best_nu), check.best_nu, nu)
        if history[-2] - history[-1] <= rtol * history[-2]:
            break
    final = duffin_test(m.K, damping_matrix(m.lines, delta) + F, m.N)
    total = float(np.sum(delta))
    if status >= 2 and kept[0] <= 1:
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
        poses_used=len(poses),
        iterations=iterations,
        details={
            "proportional_total": history[0],
            "saving": 1.0 - total / history[0],
            "history": history,
            "overdamped_everywhere": bool(final.overdamped.all()),
        },
    )


def size_damping_per_leg(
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
    """Per-leg damping of least total that over-damps every feasible pose of a workspace.

    :func:`allocate_damping` on the ``max_poses`` poses that need the most damping (by
    Duffin's least factor for ``delta ~ k``); the answer is then checked at every
    feasible pose, poses it leaves under-damped are added, and the SDP is solved again
    (at most ``rounds`` times). ``extra_poses`` (such as a refined decisive pose) are
    always among the poses solved and checked. ``details`` gives ``poses_checked`` and
    ``max_damping_scale`` (the least factor the answer would still need over all the
    poses: at most 1 when it over-damps them all).
    """
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 1:
        raise OptionError(f"max_poses = {max_poses!r}: give a whole number >= 1")
    k = per_leg("stiffness", stiffness)
    poses = feasible_poses(geometry, workspace, limits or Limits()).poses
    if extra_poses is not None:
        poses = Poses(
            np.concatenate([extra_poses.position, poses.position]),
            np.concatenate([extra_poses.rotation, poses.rotation]),
        )
    shape = Legs(k, k * 1e-3)
    need = workspace_damping_scale(geometry, body, shape, poses, struts=struts, extensions=extensions)
    chosen = np.union1d(np.argsort(need)[::-1][:max_poses], np.arange(0 if extra_poses is None else len(extra_poses)))
    result: SDPResult | None = None
    worst = np.inf
    for _ in range(rounds):
        result = allocate_damping(
            geometry, body, k, poses[np.sort(chosen)], struts=struts, extensions=extensions, solver=solver
        )
        if result.fun is None:
            return result
        legs = Legs(k, np.asarray(result.x["damping"]))
        scale = workspace_damping_scale(geometry, body, legs, poses, struts=struts, extensions=extensions)
        worst = float(scale.max())
        missing = np.setdiff1d(np.flatnonzero(scale > 1.0), chosen)
        if missing.size == 0:
            break
        chosen = np.union1d(chosen, missing[np.argsort(scale[missing])[::-1][:64]])
    assert result is not None
    ok = worst <= 1.0
    return SDPResult(
        x=result.x,
        fun=result.fun,
        success=result.success and ok,
        status=result.status if ok else 2,
        message=result.message if ok else f"the damping found leaves some pose under-damped (factor {worst:.6g})",
        solver=solver,
        verified=result.verified,
        discrepancy=None,
        poses_used=len(chosen),
        iterations=result.iterations,
        details={**result.details, "poses_checked": len(poses), "max_damping_scale": worst},
    )


#: Catalogue measures that are monotone in ``mu_min^2`` at a fixed ``xi``: the ones the
#: SDP steps of :func:`sdp_refine` (and the geometry relaxation) can target.


def _model_at(objective: DesignObjective, u: NDArray[np.float64]) -> tuple[Any, Any]:
    design = objective.space.build(objective.from_unit(u))
    problem = objective.problem
    return design, assemble(design.geometry, problem.body, design.legs, objective.poses(design), problem.struts)


#: :func:`sdp_refine` linearises the constraints within this fraction of their limits,
#: and keeps its steps this far inside them (the linearisation's error).
CONSTRAINT_WINDOW = 0.05
CONSTRAINT_SLACK = 1e-6


def _limits_at(objective: DesignObjective, design: Any) -> NDArray[np.float64] | None:
    """Every term of the layout's limits as one vector (:meth:`DesignObjective.limit_terms`):
    the stroke per pose and leg, since the worst leg changes from step to step and its
    length is not a smooth function; None for a degenerate layout."""
    try:
        terms = objective.limit_terms(design, objective.evaluation(design))
    except (StewartOptError, np.linalg.LinAlgError):
        return None
    return np.concatenate(list(terms.values())) if terms else np.zeros(0)


def sdp_refine(
    objective: DesignObjective,
    values: dict[str, float],
    *,
    evaluate: Callable[[dict[str, float]], Outcome] | None = None,
    max_steps: int = 20,
    radius: float = 0.05,
    min_radius: float = 1e-3,
    max_poses: int = 128,
    solver: str = "CLARABEL",
    start_value: float | None = None,
) -> SDPResult:
    """Trust-region SDP steps on the worst-pose ``mu_min^2`` from a design (issue: sequential SDP).

    Parameters
    ----------
    objective : DesignObjective
        The problem, its design space and its settings; the objective must be one of
        :data:`MU_MIN_MEASURES` (monotone in ``mu_min^2``) and the model the paper's.
    values : dict
        The start design (a value for every free parameter), e.g. the best of a search.
    evaluate : callable, optional
        ``values -> Outcome``; :meth:`DesignObjective.evaluate` by default. The optimiser
        passes one that records each step as a trial of its study.
    max_steps : int
        Evaluated steps at most.
    radius, min_radius : float
        Initial and smallest trust region, a box in the unit cube of the parameters.
    max_poses : int
        The lowest-``mu_min`` evaluation poses kept in each SDP.
    start_value : float, optional
        The start design's objective when already known (it is then not evaluated again).

    Notes
    -----
    Each step linearises the stiffness in the parameters by central differences,
    ``K_p(u + d) ~ K_p(u) + sum_j d_j dK_p/du_j`` (exact for leg stiffness parameters),
    and solves ``max t`` subject to ``K_p(u) + sum_j d_j dK_p/du_j >= t N_p`` at the
    poses (one batched PSD constraint, non-dimensionalised), ``|d_j| <= r`` and
    ``0 <= u + d <= 1``, and the layout's constraints within 5 % of their limits
    linearised the same way (``v + grad v . d <= 0``: stroke, joint angles, spacing,
    inclination), so steps slide along an active limit rather than being refused by
    it. The SDP handles the repeated lowest eigenvalues that defeat
    gradient steps (symmetric layouts have them). A step is kept when the evaluated
    objective improves (constraints included); then the region grows, otherwise it
    halves, and the search stops below ``min_radius``, after ``max_steps``, or when the
    SDP predicts no gain. A free ``xi`` is held fixed (it does not change ``mu_min``).
    """
    cp = _cvxpy()
    _require_refinable(objective, "SDP")
    evaluate = evaluate or objective.evaluate
    sign = objective.sign
    free = [j for j, p in enumerate(objective.parameters) if p.name != "xi"]
    u = objective.to_unit(values)
    if start_value is None:
        start = evaluate(objective.from_unit(u))
        best_value = start.objective if start.feasible else None
    else:
        best_value = start_value
    history: list[float | None] = [best_value]
    accepted = steps = iterations = 0
    status, message, r, h = 0, "optimal", radius, 1e-4
    used = 0
    while steps < max_steps and r >= min_radius and best_value is not None:
        design, m = _model_at(objective, u)
        scales = _scales(design.geometry, objective.problem.body, design.legs.stiffness)
        mu2 = np.linalg.eigvalsh(_reduced(m.K, m.N)[0])[:, 0]
        keep = np.argsort(mu2)[:max_poses]
        used = len(keep)
        Kh, Nh = scales.stiffness_form(m.K[keep]), scales.inertia_form(m.N[keep])
        limits = _limits_at(objective, design)
        grads: list[NDArray[np.float64]] = []
        slopes: list[NDArray[np.float64]] | None = [] if limits is not None else None
        for j in free:
            e = np.zeros_like(u)
            e[j] = h
            hi, lo = np.clip(u + e, 0, 1), np.clip(u - e, 0, 1)
            (d_hi, m_hi), (d_lo, m_lo) = _model_at(objective, hi), _model_at(objective, lo)
            dK = (m_hi.K[keep] - m_lo.K[keep]) / (hi[j] - lo[j])
            grads.append(scales.stiffness_form(dK))
            l_hi, l_lo = _limits_at(objective, d_hi), _limits_at(objective, d_lo)
            if slopes is not None and limits is not None and l_hi is not None and l_lo is not None:
                slopes.append((l_hi - l_lo) / (hi[j] - lo[j]))
            else:
                slopes = None
        d = cp.Variable(len(free))
        t = cp.Variable()
        lin = Kh + sum(d[i] * grads[i] for i in range(len(free)))
        cons = [lin - cp.multiply(t, Nh) >> 0, cp.abs(d) <= r, u[free] + d >= 0, u[free] + d <= 1]
        # the layout's constraints near their limits, linearised: steps slide along them
        if limits is not None and slopes:
            G = np.column_stack(slopes)
            near = (limits > -CONSTRAINT_WINDOW) & np.isfinite(G).all(axis=1) & (np.abs(G).sum(axis=1) > 0)
            if near.any():
                cons.append(limits[near] + G[near] @ d <= -CONSTRAINT_SLACK)
        problem = cp.Problem(cp.Maximize(t), cons)
        status, message = _solve(problem, solver)
        iterations += 1
        if status >= 2 or d.value is None:
            break
        t_now = float(np.min(np.linalg.eigvalsh(_reduced(Kh, Nh)[0])[:, 0]))
        if float(t.value) <= t_now * (1 + 1e-9):
            break  # the linear model sees no gain: a (local) optimum of mu_min
        # backtrack along the step (unrecorded) while it breaks a limit or loses; the
        # point kept is then evaluated, and recorded, once
        for fraction in (1.0, 0.5, 0.25):
            trial = u.copy()
            trial[free] = np.clip(u[free] + fraction * d.value, 0.0, 1.0)
            probe = objective.evaluate(objective.from_unit(trial))
            if probe.feasible and probe.objective is not None and sign * (probe.objective - best_value) > 0:
                break
        outcome = evaluate(objective.from_unit(trial))
        steps += 1
        if outcome.feasible and outcome.objective is not None and sign * (outcome.objective - best_value) > 0:
            u, best_value = trial, outcome.objective
            accepted += 1
            r = min(2 * r, 0.5)
        else:
            r /= 2
        history.append(best_value)
    x = objective.from_unit(u)
    return SDPResult(
        x=x,
        fun=best_value,
        success=best_value is not None,
        status=0 if best_value is not None else 2,  # the last solve's status ends the search; it is in message
        message=f"{steps} SDP steps evaluated, {accepted} kept (last solver status: {message})"
        if best_value is not None
        else "the start design is infeasible: nothing to refine",
        solver=solver,
        verified=best_value,
        discrepancy=None,
        poses_used=used,
        iterations=iterations,
        details={
            "start": history[0],
            "steps": steps,
            "accepted": accepted,
            "history": history,
            "final_radius": r,
        },
    )


@dataclass(frozen=True)
class SmoothResult:
    """A design polished by :func:`smooth_refine`.

    Attributes
    ----------
    x : dict
        The polished parameter values (the start's when nothing better was found).
    mu2_start, mu2 : float
        The worst ``mu_min^2`` over the evaluation poses at the start and at ``x``, 1/s^2.
    feasible : bool
        ``x`` passes :meth:`DesignObjective.evaluate` (every constraint of the problem).
    evaluations : int
        Model evaluations spent (none of them recorded as trials).
    """

    x: dict[str, float]
    mu2_start: float
    mu2: float
    feasible: bool
    evaluations: int


#: Sharpness of the soft minimum, in units of the start's worst ``mu_min^2``, and the
#: penalty weight on broken constraints, raised together stage by stage.
SMOOTH_STAGES: tuple[tuple[float, float], ...] = ((5.0, 1e2), (20.0, 1e3), (100.0, 1e4), (500.0, 1e5), (2000.0, 1e6))


def _require_refinable(objective: DesignObjective, which: str) -> None:
    """The refinements target ``mu_min`` of the paper's model: refuse anything else."""
    settings = objective.settings
    names = getattr(settings, "objectives", None) or (settings.objective,)
    if len(names) != 1 or names[0] not in MU_MIN_MEASURES:
        raise OptionError(
            f"the {which} refinement targets mu_min: objective {', '.join(names)} is not one of "
            f"{', '.join(MU_MIN_MEASURES)}"
        )
    extensions = objective.problem.extensions
    if extensions is not None and not extensions.empty:
        raise OptionError(
            f"the {which} refinement works on the paper's model: this problem has {', '.join(extensions.describe())}"
        )


def smooth_refine(
    objective: DesignObjective,
    values: dict[str, float],
    *,
    stages: tuple[tuple[float, float], ...] = SMOOTH_STAGES,
    max_iter: int = 150,
    interior: float = 2e-3,
) -> SmoothResult:
    """Raise the worst-pose ``mu_min^2`` from a design by a smoothed local search.

    The worst ``mu_min^2`` over poses is not differentiable where two poses or two
    modes tie, which is where optima lie. Each stage maximises the soft minimum
    ``m - log(sum exp(-beta (lambda - m))) / beta`` of every generalised eigenvalue
    ``lambda`` of ``(K_p, N_p)`` over the evaluation poses (normalised by the start's
    worst, so ``beta`` is a relative resolution), less ``rho * sum max(0, v + interior)^2``
    over the layout's constraint violations ``v`` (:meth:`DesignObjective.limit_violations`,
    fractions of each limit), by L-BFGS-B in the unit cube of the parameters; ``beta``
    and ``rho`` grow stage by stage (:data:`SMOOTH_STAGES`) so the first stages average
    the poses and the last resolves the worst to 0.05 %. A free ``xi`` is held (it does
    not change ``mu_min``).

    Parameters
    ----------
    objective : DesignObjective
        Its objective must be one of :data:`MU_MIN_MEASURES` on the paper's model.
    values : dict
        The start design.
    stages : tuple of (beta, rho)
    max_iter : int
        L-BFGS-B iterations per stage.
    interior : float
        The polish aims this far inside every constraint (a fraction of the limit), so
        the result stays feasible.

    Returns
    -------
    SmoothResult
        ``x`` is the polished design when it is feasible and better than the start,
        else the start itself; :func:`sdp_refine` finishes from it.
    """
    from scipy.optimize import minimize

    _require_refinable(objective, "smooth")
    free = np.array([j for j, p in enumerate(objective.parameters) if p.name != "xi"], dtype=int)
    u0 = objective.to_unit(values)
    count = 0

    problem = objective.problem
    cache: dict[str, Any] = {}

    def spectrum(u: NDArray[np.float64]) -> tuple[NDArray[np.float64], dict[str, float]] | None:
        nonlocal count
        count += 1
        try:
            design = objective.space.build(objective.from_unit(u))
            poses = objective.poses(design)
            key = (poses.position.tobytes(), poses.rotation.tobytes())
            if problem.struts is not None or cache.get("key") != key:
                # N depends on the layout only through strut inertia: factor it once otherwise
                m = assemble(design.geometry, problem.body, design.legs, poses, problem.struts)
                cache.update(key=key, Linv=_reduced(m.K, m.N)[1])
            w = leg_lines(design.geometry, poses)
            K = stiffness_matrix(w, design.legs.stiffness)
            Linv = cache["Linv"]
            violations = objective.limit_violations(design, objective.evaluation(design))
            lam = np.linalg.eigvalsh(Linv @ K @ np.swapaxes(Linv, -1, -2))
        except (StewartOptError, np.linalg.LinAlgError):
            return None
        return lam, violations

    first = spectrum(u0)
    if first is None or not np.isfinite(first[0]).all():
        return SmoothResult(dict(values), float("nan"), float("nan"), False, count)
    scale = max(float(first[0][:, 0].min()), 1e-12 * float(np.abs(first[0]).max()))

    def full(x: NDArray[np.float64]) -> NDArray[np.float64]:
        u = u0.copy()
        u[free] = x
        return u

    def cost(x: NDArray[np.float64], beta: float, rho: float) -> float:
        got = spectrum(full(x))
        if got is None:
            return 1e6
        lam = got[0].ravel() / scale
        low = float(lam.min())
        soft = low - float(np.log(np.sum(np.exp(-beta * (lam - low))))) / beta
        penalty = sum(max(0.0, v + interior) ** 2 for v in got[1].values())
        return -soft + rho * penalty

    x = u0[free].copy()
    bounds = [(0.0, 1.0)] * len(free)
    for beta, rho in stages:
        x = np.clip(
            minimize(
                cost,
                x,
                args=(beta, rho),
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": max_iter, "ftol": 1e-10, "gtol": 1e-7},
            ).x,
            0.0,
            1.0,
        )
    start_mu2 = float(first[0][:, 0].min())
    best, best_mu2, feasible = dict(values), start_mu2, False
    start_outcome = objective.evaluate(dict(values))
    feasible = start_outcome.feasible
    # blend back towards the start until the polished layout is feasible
    for s in (1.0, 0.9, 0.75, 0.5, 0.25):
        cand = objective.from_unit(full((1 - s) * u0[free] + s * x))
        got = spectrum(objective.to_unit(cand))
        if got is None:
            continue
        mu2 = float(got[0][:, 0].min())
        if mu2 <= best_mu2 and feasible:
            break
        if objective.evaluate(cand).feasible:
            best, best_mu2, feasible = cand, mu2, True
            break
    return SmoothResult(best, start_mu2, best_mu2, feasible, count)
