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
