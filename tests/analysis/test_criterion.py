"""One criterion object, decided once from the platform: the paper's when D = xi K, Duffin's otherwise."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import Criterion, workspace_damping_scale
from stewart_opt.errors import OptionError
from stewart_opt.model import Platform


@pytest.fixture(scope="module")
def platform(asymmetric):
    geometry, body, legs, poses = asymmetric
    return Platform(geometry, body, so.Legs.proportional(legs.stiffness, 4e-3)), poses


def test_the_paper_decides_only_for_d_equal_xi_k(platform):
    p, _ = platform
    assert Criterion(p).name == "paper" and Criterion(p).paper
    struts = so.StrutInertia(
        cylinder_mass=1.0, cylinder_com=0.1, cylinder_inertia=0.01, rod_mass=0.5, rod_com=0.1, rod_inertia=0.005
    )
    assert Criterion(p.replace(struts=struts)).paper  # strut mass changes N only
    unequal = so.Legs(p.legs.stiffness, p.legs.damping * np.linspace(0.8, 1.2, 6))
    assert Criterion(p.replace(legs=unequal)).name == "Duffin"
    friction = so.ModelExtensions(friction=so.model.JointFriction(2.0, 1.0))
    assert Criterion(p.replace(extensions=friction)).name == "Duffin"
    assert Criterion(p.replace(extensions=so.ModelExtensions())).paper  # empty: the paper's model
    assert "xi^2 K - 4N" in Criterion(p).description and "Duffin" in Criterion(p.replace(legs=unequal)).description


def test_paper_answer_matches_duffins_least_factor(platform):
    # Two independent routes: the lowest frequency (compiled, pruned) and Duffin's least factor.
    p, poses = platform
    result = Criterion(p).evaluate(poses)
    scales = workspace_damping_scale(p, poses)
    assert result.criterion == "paper" and result.poses_evaluated == len(poses)
    assert_allclose(result.damping_scale, scales.max(), rtol=1e-7)
    assert result.worst_index == int(np.argmax(scales))
    assert_allclose(result.margin, float(so.analysis.equivalent_margin(scales.max())), rtol=1e-6, atol=1e-9)
    assert_allclose(result.xi_star, result.damping_scale * p.legs.xi, rtol=1e-12)
    reference = so.workspace_margin(p, poses)
    assert_allclose(result.margin, reference.min_margin, rtol=1e-12)
    assert_allclose(Criterion(p).margins(poses).min(), result.margin, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("xi", [1e-3, 4e-3, 2e-2])
def test_yes_no_agrees_with_the_margin_on_both_criteria(platform, xi):
    p, poses = platform
    paper = p.replace(legs=so.Legs.proportional(p.legs.stiffness, xi))
    duffin = paper.replace(extensions=so.ModelExtensions(friction=so.model.JointFriction(0.5, 0.5)))
    for criterion in (Criterion(paper), Criterion(duffin)):
        result = criterion.evaluate(poses)
        check = criterion.overdamped(poses)
        assert bool(check) == result.overdamped
        if not check:
            assert criterion.damping_scales(poses[check.first_failure : check.first_failure + 1])[0] >= 1 - 1e-12


def test_duffin_result_names_the_pose_that_needs_most_damping(platform):
    p, poses = platform
    loaded = p.replace(extensions=so.ModelExtensions(load=so.model.StaticLoad()))
    result = Criterion(loaded).evaluate(poses)
    scales = Criterion(loaded).damping_scales(poses)
    assert result.criterion == "Duffin" and result.worst_index == int(np.argmax(scales))
    assert_allclose(result.worst_pose.position, poses[result.worst_index].position, rtol=0, atol=0)
    d = result.to_dict()
    assert set(d) >= {
        "criterion",
        "margin",
        "damping_scale",
        "xi_star",
        "worst_pose",
        "exact_evaluations",
        "overdamped",
    }
    with pytest.warns(DeprecationWarning, match="use exact_evaluations"):
        assert result.evaluations == result.exact_evaluations  # the old name, kept until 0.2
    assert "evaluations" not in d


def test_platform_checks_its_parts(platform):
    p, _ = platform
    with pytest.raises(OptionError, match="Platform legs"):
        Platform(p.geometry, p.body, p.legs.stiffness)
    with pytest.raises(OptionError, match="extensions"):
        Platform(p.geometry, p.body, p.legs, extensions="hydraulic")
    assert Platform(p.geometry, p.body, p.legs, extensions=so.ModelExtensions()).extensions is None


def test_problem_gives_its_platform():
    problem = so.load_problem("problems/hydraulic-hexapod-cylinders.toml")
    platform = problem.platform
    assert platform.extensions is problem.extensions and platform.model == tuple(problem.extensions.describe())
    assert Criterion(platform).name == "Duffin"
    assert Criterion(so.load_problem("problems/vibration-isolator.toml").platform).paper


def test_only_the_criterion_chooses_between_the_tests():
    """Callers ask the criterion; none compares its name or rewrites its formulas."""
    import re
    from pathlib import Path

    package = Path(so.__file__).parent
    choice = re.compile(r'\.paper\b|== *"paper"|== *"Duffin"|criterion\.name *==')
    formulas = re.compile(r"xi\s*\*\*\s*2\s*\*\s*mu|2\.0\s*/\s*mu_min|4\.0\s*\*\s*\(\s*1\.0\s*/")
    for path in package.rglob("*.py"):
        if path.name in ("_criterion.py", "_margins.py"):
            continue
        # an old name that reads the criterion's answer is not a choice
        text = "\n".join(line for line in path.read_text().splitlines() if "deprecated_alias(" not in line)
        assert not choice.search(text), f"{path.relative_to(package)} branches on the criterion's name"
        assert not formulas.search(text), f"{path.relative_to(package)} writes a criterion formula out"


def test_the_criterion_of_something_else_is_a_clear_error():
    with pytest.raises(so.errors.OptionError, match="give a stewart_opt.Platform"):
        Criterion("problems/example.toml")
    with pytest.raises(so.errors.OptionError, match="got NoneType"):
        Criterion(None)


def test_a_strategy_made_directly_must_apply():
    from stewart_opt.analysis import DuffinCriterion, PaperCriterion

    p = so.examples.example_problem().platform
    assert isinstance(Criterion(p), PaperCriterion) and PaperCriterion(p).name == "paper"
    with pytest.raises(so.errors.OptionError, match="use Criterion"):
        DuffinCriterion(p)
    unequal = p.replace(legs=so.Legs(p.legs.stiffness, p.legs.damping * [1, 2, 1, 2, 1, 2]))
    with pytest.raises(so.errors.OptionError, match="D is not xi K"):
        PaperCriterion(unequal)
    with pytest.raises(TypeError, match="takes a stewart_opt.Platform"):
        Criterion()
