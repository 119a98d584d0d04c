"""A run's result, and the runs a results folder holds."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._imports import dataframe
from .._results import Result, Summary, deprecated_alias
from ..errors import OptionError, RunFolderError, StewartOptWarning
from ..model import Poses
from ..problem import Design

__all__ = ["OptimizeResult", "list_runs", "front_columns"]


@dataclass(frozen=True, eq=False, repr=False)
class OptimizeResult(Result):
    """The outcome of :func:`optimize`, in the manner of ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    x : dict
        Parameter values of the best feasible design (empty when none was found); of
        the knee of the front with several objectives.
    fun : float or None
        Its objective (with the xi cost); None with several objectives.
    success : bool
        A feasible design was found and the run finished its trials.
    status : int
        0 finished, 1 stopped early (interrupt or timeout), 2 no feasible design.
    message : str
    nfev : int
        Design evaluations in the study (complete trials, all sessions).
    nit : int
        Evaluations in this call.
    design : Design or None
    margin, xi_star : float or None
        Of the best design over the full ``[workspace]`` with the decisive pose refined.
    worst_pose : Poses or None
    bound, gap : float or None
        The certified bound on the objective over the design space and the gap to the
        best design, from the ``sdp`` and ``hybrid`` methods; None for black-box runs.
    run_dir : Path
    summary : dict
        What ``summary.json`` holds.
    front : list of dict
        With several objectives, the feasible non-dominated designs (``trial``,
        ``values``, ``params``, ``measures``), best first in the first objective.
    """

    x: dict[str, float]
    fun: float | None
    success: bool
    status: int
    message: str
    nfev: int
    nit: int
    design: Design | None
    margin: float | None
    xi_star: float | None
    worst_pose: Poses | None
    run_dir: Path
    summary: dict[str, Any] = field(default_factory=dict)
    bound: float | None = None
    gap: float | None = None
    front: list[dict[str, Any]] = field(default_factory=list)

    @property
    def trials_completed(self) -> int:
        """Design evaluations in all (SciPy's ``nfev``): the study's complete trials and those
        failed as not evaluable (``summary.json``'s ``trials_completed`` and ``trials_failed``),
        beside its ``trials_requested`` (``evaluations`` is the deprecated old name)."""
        return self.nfev

    evaluations = deprecated_alias("trials_completed")

    def _summary(self) -> Summary:
        s = self.summary
        names = s.get("objectives") or [s.get("objective")]
        units = s.get("units") or [s.get("unit")]
        rows: list[tuple[str, Any, str]] = [("status", f"{self.status}: {self.message}", "")]
        if self.fun is not None:
            rows.append((f"best {names[0]}", self.fun, units[0] or ""))
        if self.front:
            rows.append(("designs on the front", len(self.front), ""))
            rows.append(("knee trial", s.get("knee_trial"), ""))
        rows += [
            ("margin", self.margin, "1"),
            ("xi* (least delta/k)", self.xi_star, "s"),
            ("certified bound", self.bound, units[0] or ""),
            ("gap", None if self.gap is None else 100 * self.gap, "%"),
            ("trials completed", self.nfev, ""),
            ("trials this call", self.nit, ""),
            *[(f"x: {k}", v, "") for k, v in self.x.items()],
            ("run folder", str(self.run_dir), ""),
        ]
        problem = s.get("problem") or ""
        head = f"{problem}: {'success' if self.success else 'no success'}, {', '.join(str(n) for n in names)}"
        return Summary("OptimizeResult", head, rows)

    def to_dataframe(self, what: str = "trials") -> Any:
        """The run as a table (pandas, optional).

        Parameters
        ----------
        what : {"trials", "front"}
            Every trial as ``trials.csv`` lists it (number, state, values, feasible, reason,
            parameters, measures), or the front's designs (several objectives; the best design
            for one): trial, objective values and parameters.
        """
        if what == "front":
            names = self.summary.get("objectives") or [self.summary.get("objective") or "fun"]
            best = {"trial": self.summary.get("best_trial"), "values": [self.fun], "params": self.x}
            rows = self.front or ([best] if self.x else [])
            return dataframe(front_columns(rows, names))
        if what != "trials":
            raise OptionError(f"what = {what!r}: give 'trials' or 'front'")
        import csv

        path = Path(self.run_dir) / "trials.csv"
        try:
            with path.open(newline="", encoding="utf-8") as f:
                table = list(csv.DictReader(f))
        except OSError as exc:
            raise RunFolderError(
                f"{path}: cannot be read ({exc.strerror}): run the optimiser again (it rewrites the file)"
            ) from None
        return dataframe({k: [_cell(r.get(k)) for r in table] for k in (table[0] if table else [])})


def _cell(text: str | None) -> Any:
    """A trials.csv cell as a value: numbers as floats, True/False as bools, empty as None."""
    if text in (None, ""):
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return float(text)  # type: ignore[arg-type]
    except ValueError:
        return text


def front_columns(rows: list[dict[str, Any]], names: list[str]) -> dict[str, list[Any]]:
    """A front's designs (``trial``, ``values`` in the order of ``names``, ``params``) as columns:
    ``trial``, each objective under its name, each parameter under its own."""
    params = list(dict.fromkeys(k for r in rows for k in (r.get("params") or {})))
    out: dict[str, list[Any]] = {"trial": [r.get("trial") for r in rows]}
    for k, name in enumerate(names):
        out[str(name)] = [list(r.get("values") or [None] * len(names))[k] for r in rows]
    for name in params:
        out.setdefault(name, [(r.get("params") or {}).get(name) for r in rows])
    return out


def list_runs(results_dir: str | Path = "results") -> list[dict[str, Any]]:
    """Every run under ``results_dir`` that has a ``summary.json``, newest first.

    A ``summary.json`` that cannot be read, is not JSON or lacks what a run's summary has
    is skipped with a :class:`~stewart_opt.errors.StewartOptWarning` naming it. A folder
    that is not there holds no runs yet; a path that is there but is no folder is an
    :class:`~stewart_opt.errors.OptionError` (``glob`` would find nothing in it, silently).
    """
    folder = Path(results_dir)
    if folder.exists() and not folder.is_dir():
        raise OptionError(
            f"results folder {folder} is a file, not a folder of runs: give (--results) the folder that holds "
            "the <problem>/<run-id>/ folders (default results)"
        )
    out = []
    for path in folder.glob("*/*/summary.json"):
        try:
            summary = json.loads(path.read_text(encoding="utf-8"))
            problem = _summary_problem(summary)
        except (OSError, ValueError, RecursionError) as exc:
            why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc).split(":")[0]
            warnings.warn(f"{path} skipped: not a run's summary ({why})", StewartOptWarning, stacklevel=2)
            continue
        summary["problem"] = problem
        summary["_path"] = str(path.parent)
        summary["_mtime"] = path.stat().st_mtime
        out.append(summary)
    return sorted(out, key=lambda s: s["_mtime"], reverse=True)


def _summary_problem(summary: Any) -> str:
    """The problem name of a run's summary, once the keys ``runs`` prints have their types."""
    if not isinstance(summary, dict) or not isinstance(summary.get("problem"), str):
        raise ValueError("no problem name")
    kinds: dict[str, tuple[type, ...]] = {
        "best": (int, float, type(None)),
        "evaluations": (int,),
        "trials_requested": (int, type(None)),
        "objective": (str, type(None)),
        "objectives": (list, type(None)),
        "front": (list, type(None)),
    }
    for key, kind in kinds.items():
        if key in summary and (isinstance(summary[key], bool) or not isinstance(summary[key], kind)):
            raise ValueError(f"{key} is {type(summary[key]).__name__}")
    if not all(isinstance(o, str) for o in summary.get("objectives") or []):
        raise ValueError("objectives are not names")
    return str(summary["problem"])
