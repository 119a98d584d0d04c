"""The CLI's JSON documents match the stored ones: every name and type exactly, every number to
the precision the quantity has on any CPU.

Another CPU (other BLAS kernels, vector widths, fused multiply-adds) moves the last digits of
every number, and then a refinement or an optimisation may take another path. So numbers are
compared at ``RTOL`` with entries near zero judged against their array's scale; the counts a
path decides, and the poses an argmin picks (symmetric layouts tie), are checked as ranges or
by type; per-mode results of a repeated frequency are compared as the group's span or sums,
since any basis of its eigenspace is right.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np
import pytest
from golden import GOLDEN, commands, run
from scipy.linalg import subspace_angles

#: Relative tolerance on every number (objective values, frequencies, margins, matrices).
RTOL = 1e-6
#: Absolute tolerance on scalars that are zero in exact arithmetic (a pitch of 1e-15 m/rad).
ATOL = 1e-9
#: Counts that follow a refinement's path: a whole number within a factor of two.
PATH_COUNTS = {"refinement_evaluations", "refinement_converged_starts"}
#: Trial numbers of a best: which of tied or nearly tied trials wins follows the path.
TRIAL_NUMBERS = {"best_trial", "knee_trial", "trial"}
#: Poses an argmin picked: symmetric layouts have tied worst poses, a refinement's end moves
#: along a flat minimum. Their value is checked (the margin, frequency or s* beside them).
ARGMIN_POSES = {"worst_pose", "decisive_pose", "sampled_worst_pose"}
#: Per-mode rows of the modal participation: basis-dependent inside a repeated frequency,
#: their sums over it are not.
PER_MODE_ROWS = {"effective_mass", "effective_mass_fraction", "leg_energy_share", "load_energy_share"}
#: Frequencies closer than this (relative) form one repeated group.
REPEATED = 1e-6


def _numbers(value: object) -> bool:
    if isinstance(value, list):
        return all(_numbers(v) for v in value)
    return isinstance(value, int | float) and not isinstance(value, bool)


def _scale(value: object) -> float:
    return float(np.max(np.abs(np.asarray(value, dtype=float)), initial=0.0))


def assert_same(actual: object, expected: object, where: str = "", scale: float | None = None) -> None:
    """Every stored key with a value equal to the quantity's precision on any CPU. New keys may
    be added, none renamed or dropped, no type changed: users' scripts read these."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict), f"{where}: {type(actual).__name__} where a dict was stored"
        assert set(expected) <= set(actual), f"{where}: keys {sorted(set(expected) - set(actual))} are gone"
        groups = _repeated_groups(expected)
        for key in expected:
            here = f"{where}.{key}"
            if key in ARGMIN_POSES:
                assert_same_shape(actual[key], expected[key], here)
            elif key in PATH_COUNTS:
                _assert_path_count(actual[key], expected[key], here)
            elif key in TRIAL_NUMBERS:
                assert_same_shape(actual[key], expected[key], here)
                assert actual[key] is None or actual[key] >= 0, here
            elif key == "harmonic_screws" and groups is not None:
                _assert_same_screws(actual[key], expected[key], groups, here)
            elif key == "modal_participation" and groups is not None and isinstance(expected[key], dict):
                _assert_same_participation(actual[key], expected[key], groups, here)
            else:
                assert_same(actual[key], expected[key], here)
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), f"{where}: {actual!r} != {expected!r}"
        if scale is None and expected and _numbers(expected):
            # entries near zero are judged against their vector's or matrix's scale
            scale = max(_scale(expected), _scale(actual))
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_same(a, e, f"{where}[{i}]", scale)
    elif isinstance(expected, float):
        assert isinstance(actual, int | float) and not isinstance(actual, bool), f"{where}: {actual!r} is not a number"
        atol = ATOL if scale is None else RTOL * scale
        assert math.isclose(actual, expected, rel_tol=RTOL, abs_tol=atol) or (
            math.isnan(actual) and math.isnan(expected)
        ), f"{where}: {actual} != {expected}"
    else:
        assert type(actual) is type(expected), (
            f"{where}: {actual!r} is a {type(actual).__name__}, not a {type(expected).__name__}"
        )
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"


def assert_same_shape(actual: object, expected: object, where: str) -> None:
    """The same keys, lengths and types all the way down; numbers only finite where they were."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and set(expected) <= set(actual), where
        for key in expected:
            assert_same_shape(actual[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), where
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_same_shape(a, e, f"{where}[{i}]")
    elif isinstance(expected, float):
        assert isinstance(actual, int | float) and not isinstance(actual, bool), where
        assert math.isfinite(actual) == math.isfinite(expected), where
    else:
        assert type(actual) is type(expected), f"{where}: {actual!r} is not a {type(expected).__name__}"


def _assert_path_count(actual: object, expected: object, where: str) -> None:
    assert isinstance(actual, int) and isinstance(expected, int), where
    assert (actual == 0) == (expected == 0) and expected / 2 <= actual <= 2 * expected, (
        f"{where}: {actual} vs {expected}"
    )


def _repeated_groups(doc: dict) -> list[list[int]] | None:
    """The modes of a document with frequencies, grouped where a frequency repeats."""
    mu = doc.get("natural_frequencies_rad_s")
    if not isinstance(mu, list) or not _numbers(mu):
        return None
    groups: list[list[int]] = []
    for j, m in enumerate(mu):
        if groups and abs(m - mu[groups[-1][-1]]) <= REPEATED * max(abs(m), 1e-300):
            groups[-1].append(j)
        else:
            groups.append([j])
    return groups


def _screw(axis: dict) -> np.ndarray:
    """The unit screw ``(omega; v)`` of an axis: ``v = point x omega + pitch omega``."""
    d, point = np.asarray(axis["direction"]), np.asarray(axis["point"])
    if axis["pitch"] is None:  # a pure translation
        return np.concatenate([np.zeros(3), d])
    s = np.concatenate([d, np.cross(point, d) + axis["pitch"] * d])
    return s / np.linalg.norm(s)


def _assert_same_screws(actual: Sequence[dict], expected: Sequence[dict], groups: list[list[int]], where: str) -> None:
    assert len(actual) == len(expected), where
    for g in groups:
        for j in g:
            assert_same_shape(actual[j], expected[j], f"{where}[{j}]")
            assert (actual[j]["pitch"] is None) == (expected[j]["pitch"] is None) or len(g) > 1, f"{where}[{j}].pitch"
        # a screw's sign, and a repeated group's basis, are arbitrary: compare the spans
        A = np.column_stack([_screw(actual[j]) for j in g])
        E = np.column_stack([_screw(expected[j]) for j in g])
        angle = float(np.max(subspace_angles(A, E)))
        assert angle < 1e-5, f"{where}{g}: the screws span another space (angle {angle:.3g} rad)"


def _assert_same_participation(actual: dict, expected: dict, groups: list[list[int]], where: str) -> None:
    assert set(expected) <= set(actual), where
    for key in expected:
        here = f"{where}.{key}"
        if key in PER_MODE_ROWS and isinstance(expected[key], list):
            assert_same_shape(actual[key], expected[key], here)
            summed = [
                [np.sum([rows[j] for j in g], axis=0).tolist() for g in groups] for rows in (actual[key], expected[key])
            ]
            assert_same(summed[0], summed[1], f"{here} (summed over repeated modes)")
        else:
            assert_same(actual[key], expected[key], here)


def _analysis(mu: list[float], screws: list[dict]) -> dict:
    return {"natural_frequencies_rad_s": mu, "harmonic_screws": screws, "pitch": 0.0, "refinement_evaluations": 100}


def _axis(direction, point=(0.0, 0.0, 1.0), pitch=0.01) -> dict:
    return {"direction": [float(x) for x in direction], "point": list(point), "pitch": pitch}


def test_the_comparison_allows_what_another_cpu_may_change():
    c, s = np.cos(0.3), np.sin(0.3)
    stored = _analysis([1.0, 1.0, 2.0], [_axis([1, 0, 0]), _axis([0, 1, 0]), _axis([0, 0, 1], pitch=None)])
    # the repeated pair in another basis, the single screw with its sign flipped, the last digits
    # of a frequency, a zero's rounding and a refinement's count moved
    other = _analysis(
        [1.0 + 1e-9, 1.0, 2.0],
        [_axis([c, s, 0]), _axis([-s, c, 0]), _axis([0, 0, -1], pitch=None)],
    )
    other["pitch"], other["refinement_evaluations"] = 1e-15, 130
    assert_same(other, stored)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.pop("pitch"), "are gone"),
        (lambda d: d.update(pitch="0"), "not a number"),
        (lambda d: d.update(refinement_evaluations=1000), "refinement_evaluations"),
        (lambda d: d["natural_frequencies_rad_s"].__setitem__(2, 2.0001), "natural_frequencies_rad_s"),
        (lambda d: d["harmonic_screws"][0].update(direction=[0.0, 0.0, 1.0]), "another space"),
        (lambda d: d["harmonic_screws"][2].update(point=[0.0, 0.1, 1.0]), "another space"),
    ],
)
def test_the_comparison_catches_a_real_change(edit, match):
    stored = _analysis([1.0, 1.0, 2.0], [_axis([1, 0, 0]), _axis([0, 1, 0]), _axis([0, 0, 1])])
    changed = json.loads(json.dumps(stored))
    edit(changed)
    with pytest.raises(AssertionError, match=match):
        assert_same(changed, stored)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(commands(GOLDEN)))
def test_cli_output_unchanged(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = commands(tmp_path)[name]
    expected = json.loads((GOLDEN / f"{name}.json").read_text())
    assert_same(run(argv), expected, name)
    if name.endswith(".optimize"):  # every bundled problem's run reopens, in Python and in `runs`
        _reopens(tmp_path / name.removesuffix(".optimize"), capsys)


def _reopens(problem_results, capsys) -> None:
    import stewart_opt as so
    from stewart_opt.cli import main

    (folder,) = [p for p in problem_results.iterdir() if (p / "summary.json").is_file()]
    run = so.load_run(folder)
    assert run.trials and run.problem.name == folder.parent.name
    assert "<table" in run._repr_html_() and len(repr(run)) < 1000
    capsys.readouterr()
    for argv in (
        ["runs", "--results", str(problem_results.parent)],
        ["runs", "--storage", str(folder / "study.journal")],
    ):
        assert main(argv) == 0, capsys.readouterr().err
        out, err = capsys.readouterr()
        assert folder.parent.name in out, out  # the problem, with its best or front
        assert "Traceback" not in err
