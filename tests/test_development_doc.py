"""docs/development.md's map of the package cannot go stale: it names every module, and its
table of layers is the one tests/test_layers.py enforces."""

from __future__ import annotations

import re
from pathlib import Path

from test_layers import LEVELS, PACKAGE

PAGE = PACKAGE.parent / "docs" / "development.md"
TOP = "stewart_opt/"


def _room(name: str) -> str:
    """A room as the page writes it (``model/``, ``errors.py``) as test_layers names it."""
    return name.removesuffix("/").removesuffix(".py")


def layer_table(text: str) -> list[set[str]]:
    """The rooms of each level of the page's ``| level | rooms | ... |`` table, in order."""
    lines = text.splitlines()
    head = [i for i, line in enumerate(lines) if re.match(r"\|\s*level\s*\|\s*rooms\s*\|", line)]
    assert len(head) == 1, "docs/development.md needs one table headed | level | rooms | ..."
    levels: list[set[str]] = []
    for line in lines[head[0] + 2 :]:
        if not line.startswith("|"):
            break
        level, rooms = (cell.strip() for cell in line.strip().strip("|").split("|")[:2])
        assert level == str(len(levels)), f"the levels are numbered 0, 1, ... in order, not {level!r}: {line}"
        levels.append({_room(r) for r in re.findall(r"`([^`]+)`", rooms)})
    return levels


def module_map(text: str) -> set[str]:
    """The modules the page's map names, as paths under stewart_opt/: each ``- `_name``` bullet
    under a heading that names its folder (`` ### `model/` ``, `` ### `stewart_opt/` ``)."""
    named, folder = set(), None
    for line in text.splitlines():
        heading = re.match(r"#{2,4} `([\w/]+/)`\s*$", line)
        if heading:
            folder = "" if heading[1] == TOP else heading[1]
            continue
        if line.startswith("#"):
            folder = None
        bullet = re.match(r"- `(\w+)`", line)
        if bullet and folder is not None:
            named.add(f"{folder}{bullet[1]}.py")
    return named


def package_modules() -> set[str]:
    """Every module file of the package but the ``__init__.py`` files (a folder's heading names them)."""
    return {p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py") if p.name != "__init__.py"}


def test_the_layer_table_is_the_one_the_import_test_enforces():
    assert layer_table(PAGE.read_text(encoding="utf-8")) == LEVELS


def test_every_module_is_named_in_the_map():
    named, actual = module_map(PAGE.read_text(encoding="utf-8")), package_modules()
    assert not actual - named, f"add these to the map in docs/development.md: {sorted(actual - named)}"
    assert not named - actual, (
        f"the map in docs/development.md names modules that do not exist: {sorted(named - actual)}"
    )


def test_the_parsers_read_what_they_are_given():
    text = "\n".join(
        [
            "| level | rooms | what |",
            "|---|---|---|",
            "| 0 | `errors.py` | x |",
            "| 1 | `_validate.py`, `model/` | y |",
            "",
            "### `stewart_opt/`",
            "- `errors`: the exceptions",
            "### `convex/relaxation/`",
            "- `_boxes`: boxes",
            "## Style",
            "- `ignored`: not under a folder",
        ]
    )
    assert layer_table(text) == [{"errors"}, {"_validate", "model"}]
    assert module_map(text) == {"errors.py", "convex/relaxation/_boxes.py"}
    assert Path(PAGE).is_file()
