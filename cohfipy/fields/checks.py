"""What a field scene is checked for before any work: what it cannot run (InputError, exit 2)
and where its numerics leave the region the numerical stability map measured safe (a warning).

Kept apart from the time loop so that ``--scene auto`` can check every field scene it may choose
without importing the solvers (pyamg, FiPy) for a run that ends homogeneous.
"""
from __future__ import annotations

import os
import warnings

from ..errors import InputError
from ..params import SAFE_DT
from .grid import Grid

#: The safe region of the field solver, measured by the numerical stability map
#: (benchmarks/numerical_stability.py, docs/fields.md "Where the field solver fails"): upwind
#: convection (central follows the analysis while the waves are small and diverges once they turn
#: into plugs) and steps up to params.SAFE_DT (its one home, with why).
SAFE_CONVECTION = "upwind"


def check(scene, kind: str, *, warn=True, memory=True) -> Grid:
    """Everything a field scene needs, checked before any work (InputError, exit 2); with ``warn``
    also a warning for each way its numerics leave the safe region (the field run warns as it
    starts; cohfipy.scenes checks quietly before it, so a warning comes once, and only from a
    field scene that runs). ``memory``: refuse a grid whose run would need more memory than this
    machine has available (auto's checks of the scenes it may choose leave that to the one it runs)."""
    if scene.gas is None:
        raise InputError("gas", None, "field scenes need a gas phase; a gas-free scene runs homogeneous only")
    grid = Grid.of(scene.box, kind)
    need, have = memory_needed(grid.n), memory_available()
    if memory and have is not None and need > have:
        most = int(max(have - BASE_BYTES, 0) / BYTES_PER_CELL)
        raise InputError("box.cells", ",".join(map(str, scene.box.cells)),
                         f"makes {grid.n:,} cells of {kind}, which need about {_bytes(need)}; this machine has "
                         f"{_bytes(have)} available, enough for about {most:,} cells")
    num = scene.numerics
    if num.dt_initial > scene.end_time:
        raise InputError("numerics.dt_initial", num.dt_initial, f"must not exceed end_time = {scene.end_time:g} s")
    finest = min(grid.spacing)
    if finest < scene.particles.d:
        warnings.warn(f"box.cells: cells of {finest:.3g} m are finer than a particle diameter "
                      f"({scene.particles.d:.3g} m); the continuum model is not meant for that", stacklevel=2)
    for warning in outside_safe_region(num) if warn else ():
        warnings.warn(warning, stacklevel=2)
    return grid


#: memory of a field run [bytes]: BASE_BYTES (Python, numpy, scipy, FiPy, the closures) plus
#: BYTES_PER_CELL a cell (the state, its copies for the sweep and the old level, the closures'
#: arrays, the sparse systems). Peak memory measured by benchmarks/structured.py and fields.py:
#: ~150 MB for a 112-cell column and 393 MB for the 25 x 112 x 25 box (~4.2 kB a cell); the
#: per-cell figure carries a margin of 1.5
BASE_BYTES = 150e6
BYTES_PER_CELL = 6.5e3


def memory_needed(cells: int) -> float:
    """About how many bytes a field run on ``cells`` cells needs."""
    return BASE_BYTES + BYTES_PER_CELL * float(cells)


def memory_available():
    """Bytes this machine can give a run now (Linux's MemAvailable), None where it cannot tell."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _bytes(value: float) -> str:
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9)):
        if value >= scale:
            return f"{value / scale:.3g} {unit}"
    return f"{value / 1e6:.0f} MB"


#: per-step wall time [s] on this kind of machine (2 cores, another run beside), per scene kind:
#: (cells, seconds a step), scaled to other grids as cells^1.15 (benchmarks/fields.py). Measured
#: by benchmarks/structured.py: the seeded 1-D column at phi = 0.04, 8 953 steps in 259 s; the 2-D
#: plane at phi = 0.01, 0.13-0.18 s a step; the 3-D box, 20 steps of 2-3 sweeps in 74 s with a
#: third run beside it. A structured run's steps shrink (the 2-D plane's to ~5e-5 s), so a field
#: run that turns structured takes longer than the estimate says.
STEP_COST = {"1d": (112, 0.03), "2d": (2800, 0.15), "3d": (70000, 2.5)}
#: a typical gas speed in the solved (zero-momentum) frame [m s^-1]: the riser's 0.2-0.35 m/s sets
#: the CFL step of the structured runs
TYPICAL_SPEED = 0.3


def estimate(scene, kind: str) -> tuple:
    """(seconds, steps) a field run of ``scene`` on ``kind`` will take here, roughly: the steps from
    the smaller of numerics.dt_max and the CFL step at TYPICAL_SPEED, the cost of a step from
    STEP_COST. An estimate for a user deciding whether to wait, within a factor of ~2."""
    grid = Grid.of(scene.box, kind)
    num = scene.numerics
    dt = min(num.dt_max, num.cfl * min(grid.spacing) / TYPICAL_SPEED)
    steps = scene.end_time / dt
    cells, seconds = STEP_COST[kind]
    return steps * seconds * (grid.n / cells) ** 1.15, int(steps)


def duration(seconds: float) -> str:
    """'40 s', '12 min', '3.5 h'."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def outside_safe_region(num) -> list[str]:
    """One line for each way the numerics ``num`` leave the measured safe region (empty inside)."""
    out = []
    if num.convection != SAFE_CONVECTION:
        out.append(f"numerics.convection = {num.convection}: outside the field solver's measured safe region "
                   f"({SAFE_CONVECTION}); with central convection every run on 112 and 224 cells stopped at the "
                   "sweep limit once an unstable case's waves turned into plugs (docs/fields.md, 'Where the field "
                   "solver fails')")
    if num.dt_max > SAFE_DT:
        out.append(f"numerics.dt_max = {num.dt_max:g} s: above {SAFE_DT:g} s, the largest step found safe; "
                   "longer steps damp slow waves by ~0.5 s^-1 per ms of step more than the linear analysis "
                   "(docs/fields.md, 'Where the field solver fails')")
    return out


__all__ = ["BASE_BYTES", "BYTES_PER_CELL", "memory_available", "memory_needed", "SAFE_CONVECTION", "SAFE_DT",
           "STEP_COST", "check", "duration", "estimate", "outside_safe_region"]
