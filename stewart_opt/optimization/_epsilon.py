"""Epsilon-constraint Pareto fronts: a two-objective front as single-objective runs of the first
objective at levels of the second, each level with its certified bound where one applies.

A front point at level ``l`` is the best design of the first objective among the designs whose
second objective is no worse than ``l``: a single-objective problem, which the optimiser's
default method solves (bound, search, polish, branch and bound), and whose certified bound
bounds the front at that level. The levels are both ends of the front, a few evenly spaced
ones, then the midpoints of the stretches where the found front bends most. Every design any
level evaluates is a trial of the front's own two-objective study too (user attribute
``level``), so the study holds the whole front; whatever budget the levels leave, NSGA-II
spends on that study.

Where the second objective is ``footprint`` and the design space has it as a coordinate
(``base_radius`` of family ``semi_regular``; the annulus radius of a 3-fold symmetric layout,
whose joints' centroid is the axis), a level cuts the design space down to the designs within
it, so the level's bound is the bound at that level. Elsewhere the level is a constraint that
the bound does not see: the bound is still valid (it holds over more designs) but looser, and
``front_levels`` says so.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ..problem import DesignObjective, Problem, parse_problem
from ..problem import measure as catalogue_measure
from ._trials import is_feasible

__all__ = [
    "LEVELS",
    "budget",
    "epsilon_applies",
    "explore_problem",
    "footprint_range",
    "front_levels",
    "level_problem",
    "schedule",
]

#: Points of the front the levels solve at most: the first objective's own optimum (the end at
#: the loosest level), the tightest level, and the levels between.
LEVELS = 12
#: Evenly spaced levels between the two ends, before the levels placed where the front bends.
FIRST_LEVELS = 3
#: Trials a solve is given at least, where the budget allows: with fewer, the front has fewer levels.
MIN_LEVEL_TRIALS = 10
#: Share of the trials NSGA-II spends on the front's study before the levels (a rough front that
#: shows where its ends are: a level search alone finds the edge of the feasible designs late),
#: and what it spends after them (what the levels left: at least as much, budgets of 100 trials up).
EXPLORE_SHARE = 0.1
FILL_SHARE = 0.1
#: A level at a coordinate's lower end cuts the space to a sliver this wide (relative) above it.
CUT_SLIVER = 1e-6
#: A level holds designs up to this relative distance beyond it: the measure of a design on
#: the level's edge (a base radius equal to the level) is the level to rounding.
SLACK = 1e-9


def epsilon_applies(problem: Problem, sampler: str | None = None) -> str | None:
    """None when an epsilon-constraint front applies to ``problem``, else why not.

    Parameters
    ----------
    problem : Problem
        With ``[design]`` and two ``[optimize] objectives``.
    sampler : str, optional
        The run's sampler; ``auto`` (or None: the problem's) is the front's own search.
    """
    settings = problem.optimize
    if problem.design is None or settings is None or not settings.multi:
        return "an epsilon-constraint front needs a [design] and two [optimize] objectives"
    if len(settings.names) != 2:
        return f"{len(settings.names)} objectives: the levels of one objective make a front of two (NSGA-II makes it)"
    chosen = settings.sampler if sampler is None else sampler
    if chosen != "auto":
        return f"sampler {chosen!r} asks for that sampler's own front"
    return None


def _slackened(level: float, sense: str) -> float:
    """The level with its slack on the side a design may be: above a minimised measure's level."""
    step = SLACK * max(abs(level), 1e-12)
    return level + step if sense == "min" else level - step


def level_problem(
    problem: Problem, level: float | None, *, objective: str | None = None, trials: int, seed: int, tag: str
) -> tuple[Problem, str]:
    """The single-objective problem of one level of ``problem``'s front.

    Parameters
    ----------
    problem : Problem
        A two-objective problem (see :func:`epsilon_applies`).
    level : float or None
        The level of the second objective, in its unit: designs no worse than it
        (``<=`` a minimised measure, ``>=`` a maximised one); None for no level.
    objective : str, optional
        The measure optimised; the first objective by default.
    trials, seed : int
        The level's ``[optimize] trials`` and ``seed``.
    tag : str
        Appended to the problem's name (the level's run folder is named after it).

    Returns
    -------
    problem : Problem
        A complete problem document of its own: its ``problem.toml`` runs alone.
    how : {"cut", "constraint", "none"}
        ``cut``: the design space is cut down to the level (``footprint`` as a
        coordinate), so the level's bound sees the level; ``constraint``: the level is
        a constraint only; ``none``: no level.
    """
    settings = problem.optimize
    assert settings is not None and problem.design is not None
    first, second = settings.names
    data = json.loads(json.dumps(problem.data or {}))  # a deep copy of plain TOML types
    section = data.setdefault("optimize", {})
    for key in ("objectives", "levels", "sampler", "xi_cost", "trials", "seed"):
        section.pop(key, None)
    section.update({"objective": objective or first, "trials": int(trials), "seed": int(seed)})
    how = "none"
    if level is not None:
        sense = catalogue_measure(second).sense
        limit = {"name": second, ("max" if sense == "min" else "min"): _slackened(level, sense)}
        section["constraints"] = [*section.get("constraints", []), limit]
        how = "cut" if second == "footprint" and _cut_footprint(problem, data["design"], level) else "constraint"
    where = "" if level is None else f": {second} no worse than {level:.9g}"
    return _stage(problem, data, tag, f"{tag} of the epsilon-constraint front of {problem.name}{where}"), how


def explore_problem(problem: Problem, *, trials: int, seed: int) -> Problem:
    """The front's exploring stage: NSGA-II on both objectives, ``trials`` trials (a problem of its own)."""
    data = json.loads(json.dumps(problem.data or {}))
    section = data.setdefault("optimize", {})
    section.pop("levels", None)
    section.update({"sampler": "nsga2", "trials": int(trials), "seed": int(seed)})
    return _stage(problem, data, "explore", f"NSGA-II exploring the epsilon-constraint front of {problem.name}")


def _stage(problem: Problem, data: dict[str, Any], tag: str, description: str) -> Problem:
    """A stage's problem from its document: named after the front's, with its text written out."""
    import tomli_w

    data["name"] = f"{problem.name}-{tag}"
    data["description"] = description
    text = f"# {description}, written by stewart-opt\n" + tomli_w.dumps(data)
    return parse_problem(data, source=data["name"], text=text)


def _cut_footprint(problem: Problem, design: dict[str, Any], level: float) -> bool:
    """Cut the ``[design]`` table down to the designs of footprint at most ``level``, where the
    footprint is a coordinate of the space; whether it could be."""
    space = problem.design
    assert space is not None
    if space.family == "semi_regular" and "base_radius" in space.semi_regular_bounds:
        low, high = space.semi_regular_bounds["base_radius"]  # the joints' centroid is the axis
        design["base_radius"] = [low, _cut(level, low, high)]
        return True
    if space.family == "layout" and space.symmetry == "3-fold" and space.base.kind == "annulus":
        assert space.base.radius is not None
        low, high = space.base.radius  # 3-fold: the centroid is the axis, the footprint the largest radius
        design["base"]["radius"] = [low, _cut(level, low, high)]
        return True
    return False


def _cut(level: float, low: float, high: float) -> float:
    """The upper end of a coordinate cut at ``level`` with its slack: every design within the level
    stays in the cut space (which keeps a sliver above ``low``, a range must not be empty)."""
    return float(np.clip(_slackened(level, "min"), low + CUT_SLIVER * max(abs(low), 1e-12), high))


def footprint_range(problem: Problem) -> tuple[float, float] | None:
    """The range of the footprint where it is a coordinate of the design space (m), else None."""
    space = problem.design
    if space is None:
        return None
    if space.family == "semi_regular" and "base_radius" in space.semi_regular_bounds:
        return space.semi_regular_bounds["base_radius"]
    if space.family == "layout" and space.symmetry == "3-fold" and space.base.kind == "annulus":
        return space.base.radius
    return None


#: One solve of a front: ``(k, batch, kind, level)``.
Solve = tuple[int, int, str, float | None]


def schedule(
    rows: dict[int, dict[str, Any]], sense: str, count: int, wanted: tuple[float, ...] = ()
) -> tuple[list[Solve], bool]:
    """The solves of a front that the solves done so far determine, and whether that is all of them.

    A solve depends only on the solves of earlier batches, so any number of processes that
    share the rows place the same levels, whichever solved what first.

    Parameters
    ----------
    rows : dict
        ``k -> row`` of the solves done: ``kind``, ``level`` and, where a design was found,
        ``first`` and ``second`` (its objectives).
    sense : {"min", "max"}
        The second objective's.
    count : int
        Points of the front: the loose end (the first objective's own optimum) and
        ``count - 1`` levels.
    wanted : tuple of float
        Levels asked for (``[optimize] levels``), beside those placed; those outside the
        front's two ends are left out (see :func:`front_levels`).

    Returns
    -------
    solves : list of (k, batch, kind, level)
        Batch 0: NSGA-II exploring the front (``explore``) and the first objective alone
        (``first``); batch 1: the second objective alone (``second``, started from the
        explored designs); batch 2: the tightest level (the second objective's optimum),
        the wanted levels, and :data:`FIRST_LEVELS` evenly spaced ones; batch 3: the
        midpoints of the stretches of the batch-2 front whose chord, in the objectives
        scaled to ``[0, 1]``, is longest once weighted by how much the front turns at its
        ends (``chord * (1 + turn / pi)``), a stretch's score halved each time it is split.
    complete : bool
        No later batch can follow (the front has no trade-off, or batch 3 is placed).
    """
    solves: list[Solve] = [(0, 0, "explore", None), (1, 0, "first", None)]
    if not {0, 1} <= rows.keys():
        return solves, False
    solves.append((2, 1, "second", None))
    if 2 not in rows:
        return solves, False
    loose, tight = rows[1].get("second"), rows[2].get("second")
    sign = 1.0 if sense == "min" else -1.0
    if loose is None or tight is None or sign * (loose - tight) <= SLACK * max(abs(loose), 1e-12):
        return solves, True  # no feasible design at one end, or no trade-off: one design is best in both
    evenly = max(0, min(FIRST_LEVELS, count - 2))
    placed = [float(tight)] + [float(tight + j / (evenly + 1) * (loose - tight)) for j in range(1, evenly + 1)]
    inside = [float(w) for w in wanted if sign * (w - tight) > 0 and sign * (loose - w) > 0]
    levels: list[float] = []
    for level in placed[:1] + inside + placed[1:]:
        if all(abs(level - x) > SLACK * max(abs(level), 1e-12) for x in levels):
            levels.append(level)
    solves += [(3 + i, 2, "level", level) for i, level in enumerate(levels)]
    if not all(k in rows for k, *_ in solves):
        return solves, False
    remaining = count - 1 - len(placed)
    points = [
        (float(rows[k]["level"]), float(rows[k]["first"]))
        for k, b, *_ in solves
        if b == 2 and rows[k].get("first") is not None
    ]
    if rows[1].get("first") is not None:
        points.append((float(loose), float(rows[1]["first"])))
    points.sort()
    k = 3 + len(levels)
    for level in _splits(points, remaining, abs(float(loose - tight))):
        solves.append((k, 3, "level", level))
        k += 1
    return solves, True


def _splits(points: list[tuple[float, float]], count: int, span: float) -> list[float]:
    """``count`` midpoints of the stretches between ``points`` (``(level, first)``, by level) where
    the front bends most (see :func:`schedule`)."""
    if len(points) < 2 or count <= 0:
        return []
    x, y = np.array(points, dtype=float).T
    u, v = (x - x[0]) / span, (y - y.min()) / (float(np.ptp(y)) or 1.0)
    du, dv = np.diff(u), np.diff(v)
    chord, angle = np.hypot(du, dv), np.arctan2(dv, du)
    turn = np.zeros(len(chord) + 1)
    turn[1:-1] = np.abs(np.diff(angle))
    score = chord * (1.0 + (turn[:-1] + turn[1:]) / np.pi)
    stretches = [[float(a), float(b), float(c)] for a, b, c in zip(x[:-1], x[1:], score, strict=True)]
    out: list[float] = []
    for _ in range(count):
        open_ = [s for s in stretches if (s[1] - s[0]) / span >= 2e-3]  # a thousandth of the range at least
        if not open_:
            break
        lo, hi, sc = max(open_, key=lambda s: (s[2], -s[0]))
        i = stretches.index([lo, hi, sc])
        mid = 0.5 * (lo + hi)
        out.append(mid)
        stretches[i : i + 1] = [[lo, mid, sc / 2], [mid, hi, sc / 2]]
    return out


def budget(trials: int, wanted: int = 0) -> tuple[int, int]:
    """``(points, trials per solve)`` for a front of ``trials`` with ``wanted`` levels asked for.

    The solves (the points, the second objective alone and the wanted levels) share what
    the exploring and filling NSGA-II leave; as many points as give each solve
    :data:`MIN_LEVEL_TRIALS`, from 2 to :data:`LEVELS`.
    """
    spend = (1.0 - FILL_SHARE - EXPLORE_SHARE) * trials
    points = int(np.clip(spend // MIN_LEVEL_TRIALS - 1 - wanted, 2, LEVELS))
    return points, max(1, int(spend / (points + 1 + wanted)))


def front_levels(
    problem: Problem, rows: list[dict[str, Any]], trials: list[Any], objective: DesignObjective
) -> list[dict[str, Any]]:
    """Each level of a front with its best design among all the front's trials, its bound and the gap.

    Parameters
    ----------
    problem : Problem
        The two-objective problem.
    rows : list of dict
        The solves in their order (see :func:`schedule`).
    trials : list of optuna.trial.FrozenTrial
        The front's study's trials.
    objective : DesignObjective
        The front's (two objectives).

    Returns
    -------
    list of dict
        In order of the level, loosest last: ``level`` (the second objective's, in its
        unit; the first objective's own optimum's value at the loose end), ``objective``,
        ``best`` (the best first objective among the feasible trials within the level, any
        stage), ``bound`` (certified: no design within the level beats it; None where no
        bound applies, and ``bound_reason`` says why), ``gap`` (on ``mu_min^2``, as for a
        single objective), ``trial`` (of ``best``), ``how`` (``cut``: the bound sees the
        level; ``constraint``: the bound is over the whole space, valid but looser).
    """
    from ._methods import _gap_on_mu2

    first, second = objective.settings.names
    s1, s2 = objective.signs
    feasible = [t for t in trials if is_feasible(t)]
    out: list[dict[str, Any]] = []
    for k, row in enumerate(rows):
        if row["kind"] in ("explore", "second"):
            continue
        level = row["level"] if row["kind"] == "level" else row.get("second")
        if level is None:
            continue
        within = [t for t in feasible if s2 * (t.values[1] - _slackened(level, objective.measures[1].sense)) >= 0]
        best = max(within, key=lambda t: (s1 * t.values[0], -t.number)) if within else None
        bound, gap = row.get("bound"), None
        if bound is not None and best is not None:
            sub, _ = level_problem(problem, row["level"], trials=1, seed=0, tag=f"level-{k:02d}")
            try:
                gap = float(_gap_on_mu2(sub, first, float(bound), float(best.values[0])))
            except (ValueError, ZeroDivisionError, ArithmeticError):
                gap = None
        reason = row.get("bound_reason")
        if bound is None and reason is None:
            reason = "the level's run found no bound (its solver failed)"
        elif bound is not None and row["how"] == "constraint":
            reason = (
                f"the bound holds over the whole design space: the level on {second} is a constraint it does not see"
            )
        out.append(
            {
                "level": float(level),
                "objective": first,
                "best": None if best is None else float(best.values[0]),
                "bound": None if bound is None else float(bound),
                "gap": gap,
                "trial": None if best is None else best.number,
                "second": None if best is None else float(best.values[1]),
                "how": row["how"] if row["kind"] == "level" else "none",
                "bound_reason": reason,
                "run_dir": row.get("run_dir"),
            }
        )
    ends = [next((r.get("second") for r in rows if r["kind"] == kind), None) for kind in ("first", "second")]
    for level in objective.settings.levels:
        if any(abs(float(r["level"]) - level) <= SLACK * max(abs(level), 1e-12) for r in out):
            continue
        where = "no design was found" if None in ends else f"the front found runs from {ends[1]:.6g} to {ends[0]:.6g}"
        out.append(
            {
                "level": float(level),
                "objective": first,
                "best": None,
                "bound": None,
                "gap": None,
                "trial": None,
                "second": None,
                "how": "none",
                "bound_reason": f"not solved: the level lies outside the front ({where}); a looser level has the "
                "first objective's own optimum, a tighter one no design found (levels are in "
                f"{second}'s unit, {catalogue_measure(second).unit})",
                "run_dir": None,
            }
        )
    out.sort(key=lambda r: -s2 * float(r["level"]))
    return out
