"""The bundled example problem (``stewart_opt/data/example-hexapod.toml``)."""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from .model import Geometry, Legs, Poses, RigidBody, Workspace
from .problem import Problem, load_problem

__all__ = ["ExamplePlatform", "example_path", "example_problem", "example_platform"]


def example_path() -> Path:
    """Path of the bundled example problem file."""
    return Path(str(files("stewart_opt") / "data" / "example-hexapod.toml"))


def example_problem() -> Problem:
    """The bundled example, loaded like any problem file."""
    return load_problem(example_path())


@dataclass(frozen=True, eq=False)
class ExamplePlatform:
    """The example's design with its workspace sampled: what tests and benchmarks need."""

    name: str
    geometry: Geometry
    body: RigidBody
    legs: Legs
    workspace: Poses


def example_platform(samples: int = 20_000, seed: int = 0) -> ExamplePlatform:
    """The bundled example with ``samples`` workspace poses (Sobol, ``seed``)."""
    problem = example_problem()
    ws = problem.require_workspace()
    poses = Workspace(ws.bounds, ws.sampler, samples, seed).sample(problem.geometry.home)
    return ExamplePlatform(problem.name, problem.geometry, problem.body, problem.legs, poses)
