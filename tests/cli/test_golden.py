"""The CLI's JSON documents match the ones stored before the package moved into rooms."""

from __future__ import annotations

import json
import math

import pytest
from golden import GOLDEN, commands, run


def assert_same(actual: object, expected: object, where: str = "") -> None:
    """Every stored key with an equal value (strings exactly, numbers within rtol 1e-9, atol
    1e-12). New keys may be added, none renamed or dropped: users' scripts read these."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict), where
        assert set(expected) <= set(actual), f"{where}: keys {sorted(set(expected) - set(actual))} are gone"
        for key in expected:
            assert_same(actual[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), where
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_same(a, e, f"{where}[{i}]")
    elif isinstance(expected, float) and isinstance(actual, int | float):
        assert math.isclose(actual, expected, rel_tol=1e-9, abs_tol=1e-12), f"{where}: {actual} != {expected}"
    else:
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(commands(GOLDEN)))
def test_cli_output_unchanged(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = commands(tmp_path)[name]
    expected = json.loads((GOLDEN / f"{name}.json").read_text())
    assert_same(run(argv), expected, name)
