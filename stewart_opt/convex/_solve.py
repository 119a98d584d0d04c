"""Solving, scaling and verifying the SDPs: one place for cvxpy, Clarabel and SCS.

Every problem is non-dimensionalised before it is solved (a length, a mass and a time
scale: in physical units Clarabel returns inaccurate answers on these LMIs), solved through
:func:`_solve` (cvxpy's statuses mapped once, in :data:`SOLVER_STATUS`), and checked afterwards
with an eigenvalue computation over all the poses (:func:`_verdict`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._imports import optional
from .._results import Result
from ..errors import OptionError
from ..model import Geometry, RigidBody

__all__ = ["SDPResult", "SOLVER_STATUS", "SOLVERS", "Scales"]

#: cvxpy's statuses mapped once to ours: (status code, message).
SOLVER_STATUS: dict[str, tuple[int, str]] = {
    "optimal": (0, "optimal"),
    "optimal_inaccurate": (1, "the solver reports an inaccurate optimum: check the eigenvalue verification"),
    "infeasible": (2, "infeasible: no design satisfies the constraints"),
    "infeasible_inaccurate": (2, "infeasible (inaccurately): no design appears to satisfy the constraints"),
    "unbounded": (3, "unbounded: the problem needs a bound (a budget)"),
    "unbounded_inaccurate": (3, "unbounded (inaccurately): the problem needs a bound"),
    "solver_error": (4, "the solver failed"),
    "user_limit": (5, "stopped at the time limit before an answer"),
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
class SDPResult(Result):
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
        The same quantity computed by eigenvalues from the solution, over every pose the
        formulation was given (the workspace's feasible samples for the sizing LMIs; the design
        objective's evaluation poses for :func:`sdp_refine`, whose run checks its best design
        over the whole workspace afterwards).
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


def _solve(
    problem: Any, solver: str, clarabel: tuple[dict[str, Any], ...] = ({},), time_limit: float | None = None
) -> tuple[int, str]:
    """Solve ``problem``, mapping cvxpy's status through :data:`SOLVER_STATUS`.

    ``clarabel`` lists Clarabel's option sets to try in turn while it fails (status 4), for
    the degenerate SDPs that need more regularisation than its default; SCS runs once, to a
    tight tolerance. ``time_limit`` (s) stops the solver (status 5, no answer).
    """
    cp = _cvxpy()
    if solver not in SOLVERS:
        raise OptionError(f"solver {solver!r} is unknown: choose one of {', '.join(SOLVERS)}")
    tries = ({"eps": 1e-8, "max_iters": 100_000},) if solver == "SCS" else clarabel
    # always set for Clarabel: a warm-started re-solve keeps the settings it is not given
    if time_limit is not None or solver == "CLARABEL":
        key = "time_limit_secs" if solver == "SCS" else "time_limit"
        limit = float("inf") if time_limit is None else max(float(time_limit), 0.01)
        tries = tuple({**options, key: limit} for options in tries)
    result: tuple[int, str] = (4, "the solver failed")
    for options in tries:
        try:
            with warnings.catch_warnings():
                # (P, 6, 6) PSD constraints canonicalise on the SciPy backend; cvxpy says so each time.
                warnings.filterwarnings("ignore", message="The problem has an expression with dimension greater than 2")
                # inaccuracy is reported as a status, and checked by eigenvalues
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                problem.solve(solver=solver, **options)
        except cp.error.SolverError as exc:
            result = (4, f"the solver failed: {exc}")
            continue
        result = SOLVER_STATUS.get(problem.status, (4, f"unexpected solver status {problem.status!r}"))
        if result[0] != 4:
            break
    return result
