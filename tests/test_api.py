"""The public surface: a curated top level, every other name in its room, old names deprecated."""

from __future__ import annotations

import importlib
import inspect
import typing
import warnings

import pytest

import stewart_opt as so

ROOMS = ["model", "analysis", "problem", "convex", "optimization", "distributed", "report"]


def room_names() -> dict[str, str]:
    """Public name -> the room that exports it."""
    out: dict[str, str] = {}
    for room in ROOMS:
        for name in importlib.import_module(f"stewart_opt.{room}").__all__:
            out.setdefault(name, room)
    return out


def test_top_level_is_curated():
    assert len(so.__all__) <= 60
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in so.__all__:
            assert getattr(so, name) is not None
    assert set(ROOMS) <= set(so.__all__)


def test_every_room_exports_what_it_lists():
    for room in ROOMS:
        module = importlib.import_module(f"stewart_opt.{room}")
        assert len(set(module.__all__)) == len(module.__all__), room
        for name in module.__all__:
            assert hasattr(module, name), f"stewart_opt.{room}.{name}"


def test_old_top_level_names_warn_and_still_work():
    moved = so._MOVED
    assert len(moved) > 50
    for name, room in moved.items():
        with pytest.warns(DeprecationWarning, match=f"use stewart_opt.{room}.{name}"):
            old = getattr(so, name)
        assert old is getattr(importlib.import_module(f"stewart_opt.{room}"), name)
    with pytest.warns(DeprecationWarning, match="MU_MIN_MEASURES"):
        assert so.BOUNDED_MEASURES == so.problem.MU_MIN_MEASURES
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        so.nonsense  # noqa: B018


def stewart_classes(annotation: object) -> set[type]:
    """The stewart-opt classes an annotation mentions (through unions, generics, tuples)."""
    out: set[type] = set()
    if isinstance(annotation, type) and annotation.__module__.startswith("stewart_opt"):
        out.add(annotation)
    for arg in typing.get_args(annotation):
        out |= stewart_classes(arg)
    return out


def test_no_public_function_takes_or_returns_a_private_type():
    public = set(room_names()) | set(so.__all__)
    for name, room in room_names().items():
        obj = getattr(importlib.import_module(f"stewart_opt.{room}"), name)
        targets = [obj] if inspect.isfunction(obj) else []
        if inspect.isclass(obj):
            targets = [m for m in vars(obj).values() if inspect.isfunction(m) and not m.__name__.startswith("_")]
        for fn in targets:
            hints = typing.get_type_hints(fn)
            for cls in set().union(*(stewart_classes(h) for h in hints.values())) if hints else set():
                assert cls.__name__ in public or issubclass(cls, Exception), f"{room}.{name} uses {cls.__qualname__}"


def test_the_loose_0_1_form_warns_and_gives_the_same_numbers():
    """The one call of the 0.1 form kept on purpose: ``f(geometry, body, legs, ...)`` until 0.2."""
    from numpy.testing import assert_array_equal

    from stewart_opt.examples import example_problem

    p = example_problem()
    g, body, legs = p.geometry, p.body, p.legs
    struts = so.StrutInertia(1.5, 0.12, 0.01, 0.8, 0.15, 0.005)
    platform = so.Platform(g, body, legs, struts)
    box = so.Workspace(p.workspace.bounds, "sobol", 64, 1)
    poses = box.sample(g.home)

    def old(call):
        with pytest.warns(DeprecationWarning, match="Platform") as record:
            result = call()
        assert [w.filename for w in record] == [__file__]  # the warning points at the caller
        return result

    pose = old(lambda: so.analyze_pose(g, body, legs, p.pose, struts))
    assert_array_equal(pose.mu, so.analyze_pose(platform, p.pose).mu)
    assert pose.margin == so.analyze_pose(platform, p.pose).margin
    rubbing = so.ModelExtensions(friction=so.model.JointFriction(2.0, 1.0))
    pose = old(lambda: so.analyze_pose(g, body, legs, p.pose, extensions=rubbing))
    assert pose.criterion == "Duffin"
    assert pose.damping_scale == so.analyze_pose(so.Platform(g, body, legs, extensions=rubbing), p.pose).damping_scale

    ws = old(lambda: so.analyze_workspace(g, body, legs, box, p.limits, struts))
    new = so.analyze_workspace(platform, box, p.limits)
    assert_array_equal(ws.mu, new.mu)
    assert (ws.min_margin, ws.worst_index) == (new.min_margin, new.worst_index)

    sized = old(lambda: so.size_damping(g, body, legs.stiffness, box, limits=p.limits, struts=struts, refine=False))
    new = so.size_damping(platform, box, limits=p.limits, refine=False)
    assert sized.xi_star == new.xi_star
    assert_array_equal(sized.damping, new.damping)

    margin = old(lambda: so.workspace_margin(g, body, legs, poses, struts=struts))
    new = so.workspace_margin(platform, poses)
    assert (margin.min_margin, margin.worst_index) == (new.min_margin, new.worst_index)


def test_a_platform_function_given_something_else_says_so():
    from stewart_opt.errors import OptionError

    problem = so.load_problem("problems/vibration-isolator.toml")
    for wrong in (problem.legs, problem, None, "platform"):
        with pytest.raises(OptionError, match="give a stewart_opt.Platform"):
            so.analyze_pose(wrong, problem.pose)
    with pytest.raises(OptionError, match="give a stewart_opt.Platform"):
        so.size_damping(problem.body, problem.require_workspace())
