"""The vocabulary table of docs/python-api.md says true: each name is an attribute of every
result it lists and a key of every CLI document it lists, and each old name reads the new."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import re

import pytest
from docblocks import DOCS
from golden import GOLDEN

from stewart_opt._results import deprecated_alias

ROOMS = ("stewart_opt", "stewart_opt.analysis", "stewart_opt.convex", "stewart_opt.distributed", "stewart_opt.report")
PAGE = DOCS / "python-api.md"


def _tables() -> list[list[list[str]]]:
    """The tables of the page's Vocabulary section, rows of cells (header and rule left out)."""
    text = PAGE.read_text()
    section = text[text.index("### Vocabulary") :]
    section = section[: section.index("\n## ")]
    tables: list[list[list[str]]] = [[]]
    for line in section.splitlines():
        if not line.startswith("|"):
            if tables[-1]:
                tables.append([])
            continue
        cells = [c.strip() for c in line.strip().split("|")[1:-1]]
        if set("".join(cells)) <= set("- "):
            continue
        tables[-1].append(cells)
    for table in tables:
        assert len({len(row) for row in table}) <= 1, f"a row of {table[0]} has a stray |"
    return [t[1:] for t in tables if t]


def _names(cell: str) -> list[str]:
    return re.findall(r"`([^`]+)`", cell)


def _result_class(name: str) -> type:
    for room in ROOMS:
        module = importlib.import_module(room)
        if name in module.__all__:  # not the top level's deprecated names, which warn
            return getattr(module, name)
    raise AssertionError(f"no result {name} in {', '.join(ROOMS)}")


def _current_attributes(cls: type) -> set[str]:
    """Fields, public properties and constants: what to_dict gives."""
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set(cls._fields)
    members = {
        k
        for c in cls.__mro__
        for k, v in vars(c).items()
        if not k.startswith("_")
        and not isinstance(v, deprecated_alias)
        and (isinstance(v, property) or not callable(v))
    }
    return fields | members


def _documents(name: str) -> list[dict]:
    """Every stored --json document of one kind (``analyze.workspace`` is the analyze documents' workspace)."""
    kind, _, part = name.partition(".")
    docs = [json.loads(p.read_text())["output"] for p in sorted(GOLDEN.glob(f"*.{kind}.json"))]
    assert docs, f"no stored {kind} documents"
    return [d[part] for d in docs if d.get(part)] if part else docs


VOCABULARY, OLD = _tables()


def test_the_tables_are_read():
    assert len(VOCABULARY) >= 30 and len(OLD) >= 5
    assert {"xi_star", "damping_scale", "damping_scales", "exact_evaluations", "trials_completed"} <= {
        _names(row[0])[0] for row in VOCABULARY
    }


@pytest.mark.parametrize("row", VOCABULARY, ids=[row[0].strip("`") for row in VOCABULARY])
def test_each_name_is_where_the_table_says(row):
    [name] = _names(row[0])
    assert row[1] and row[2], f"{name}: give its meaning and unit"
    for result in _names(row[3]):
        assert name in _current_attributes(_result_class(result)), f"{result}.{name}"
    for where in _names(row[4]):
        document, _, key = where.partition(":")
        assert any((key or name) in doc for doc in _documents(document)), f"{key or name} in {document}"


@pytest.mark.parametrize("row", OLD, ids=[f"{r[0].strip('`')}-{r[1]}" for r in OLD])
def test_each_old_name_still_reads_the_new(row):
    [old], places, [new] = _names(row[0]), row[1], _names(row[2])
    if places.startswith("JSON"):
        for document in _names(places):
            docs = [d for d in _documents(document) if new in d]
            assert docs and all(old in d for d in docs), f"{document}: {old} beside {new}"
        return
    for result in _names(places):
        alias = inspect.getattr_static(_result_class(result), old)
        assert isinstance(alias, deprecated_alias) and alias.new == new, f"{result}.{old}"
        assert new in _current_attributes(_result_class(result)), f"{result}.{new}"
