"""What a field scene is checked for before any work: what it cannot run (InputError, exit 2)
and where its numerics leave the region the numerical stability map measured safe (a warning).

Kept apart from the time loop so that ``--scene auto`` can check every field scene it may choose
without importing the solvers (pyamg, FiPy) for a run that ends homogeneous.
"""
from __future__ import annotations

import warnings

from ..errors import InputError
from .grid import Grid


def check(scene, kind: str) -> Grid:
    """Everything a field scene needs, checked before any work (InputError, exit 2)."""
    if scene.gas is None:
        raise InputError("gas", None, "field scenes need a gas phase; a gas-free scene runs homogeneous only")
    grid = Grid.of(scene.box, kind)
    num = scene.numerics
    if num.dt_initial > scene.end_time:
        raise InputError("numerics.dt_initial", num.dt_initial, f"must not exceed end_time = {scene.end_time:g} s")
    finest = min(grid.spacing)
    if finest < scene.particles.d:
        warnings.warn(f"box.cells: cells of {finest:.3g} m are finer than a particle diameter "
                      f"({scene.particles.d:.3g} m); the continuum model is not meant for that", stacklevel=2)
    return grid


__all__ = ["check"]
