"""The README's commands and examples run: the front door cannot drift."""

from __future__ import annotations

import re

import pytest
from docblocks import README, blocks, run_python, run_shell


def test_readme_has_the_two_start_commands():
    text = README.read_text()
    head = text[: text.index("## What is computed")]
    assert "pip install -e . && stewart-opt example" in head
    assert 'pip install -e ".[test]" && python -m pytest' in head


def test_readme_is_a_front_door():
    assert len(README.read_bytes()) <= 12_500


def test_readme_python_quick_start_runs(capsys):
    assert len(blocks(README, "python")) >= 1
    namespace = run_python(README)
    assert namespace["need"].xi_star > 0
    assert "False" in capsys.readouterr().out  # the isolator rings at its given damping


@pytest.mark.slow
def test_readme_tour_of_the_commands_runs(tmp_path):
    (done,) = run_shell(README, tmp_path)
    assert "certified bound" in done.stdout
    assert (tmp_path / "results" / "hydraulic-machine-tool" / "hybrid-auto-seed0" / "report.html").is_file()
    assert (tmp_path / "my-hexapod.toml").read_text().startswith("#")


def test_ci_runs_the_readme_test_command():
    ci = (README.parent / ".ci" / "run").read_text()
    command = re.search(r"```bash\n(python3 -m venv .*pytest)\n```", README.read_text()).group(1)
    assert command in ci
