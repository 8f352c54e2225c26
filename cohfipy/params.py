"""Validated scene parameters (SI units throughout).

Every dataclass checks its values when it is made (and again after every :func:`replace_dotted`),
raising :class:`~cohfipy.errors.InputError` with the parameter's dotted name, its value and the
allowed range, so bad input stops a run before any work starts.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import re
from dataclasses import dataclass, field
from typing import Any, Optional

from .errors import InputError

G_ACCEL = 9.81  # |g| [m s^-2]; gravity points along -y (docs/model.md §1)


def _is_number(value) -> bool:
    """A real number (Python or NumPy, finite or not), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _text(value) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def check_range(param, value, low, high, *, unit="", low_open=False, high_open=False, integer=False):
    """``value`` as a float (an int with ``integer``) if it is a finite number in the range, else
    :class:`InputError` naming ``param``, the value and the range (with its SI ``unit``)."""
    allowed = (f"in {'(' if low_open else '['}{_text(low)}, {_text(high)}{')' if high_open else ']'}"
               + (f" {unit}" if unit else ""))
    if integer and not (isinstance(value, numbers.Integral) and not isinstance(value, bool)):
        raise InputError(param, value, f"must be an integer {allowed}")
    if not _is_number(value):
        raise InputError(param, value, f"must be a number {allowed}")
    if not math.isfinite(value):
        raise InputError(param, value, f"must be a finite number {allowed}")
    if not ((value > low if low_open else value >= low) and (value < high if high_open else value <= high)):
        raise InputError(param, value, f"must be {'an integer ' if integer else ''}{allowed}")
    return int(value) if integer else float(value)


def _check(obj, prefix, name, low, high, **kwargs):
    """Check the field ``name`` of ``obj`` with :func:`check_range`; store it as a plain number."""
    object.__setattr__(obj, name, check_range(f"{prefix}{name}", getattr(obj, name), low, high, **kwargs))


# Bounds far beyond any fluidization scene; they keep derived quantities (d^3, masses, collision
# rates, the collision model's contact phase) finite, so an absurd input is refused here instead of
# overflowing, underflowing or crawling in a closure or an integrator.
MAX_DIAMETER = 0.1          # [m]
MIN_DIAMETER = 1e-7         # [m]: a 0.1 um particle; continuum gas drag fails long before
MAX_DENSITY = 1e5           # [kg m^-3]
MIN_DENSITY = 1.0           # [kg m^-3]: lighter than any solid (aerogels ~ 1-100 kg m^-3)
MAX_SPEED = 1e3             # [m s^-1]
MIN_LENGTH = 1e-12          # [m]: roughness lengths and d_min, below atomic sizes
RTOL_RANGE = (1e-13, 1e-2)  # relative tolerances (open): numerics.rtol, cohfipy vcrit --rtol
MAX_JOBS = 256              #: most worker processes of a sweep (--jobs)


def check_jobs(jobs) -> int:
    """--jobs: an integer in [1, MAX_JOBS]."""
    return check_range("--jobs", jobs, 1, MAX_JOBS, integer=True)


def check_rtol(param, value) -> float:
    """A relative tolerance in RTOL_RANGE (open at both ends)."""
    return check_range(param, value, *RTOL_RANGE, low_open=True, high_open=True)


@dataclass(frozen=True)
class Roughness:
    """Two scales of surface roughness, both surfaces alike (seed Table 3) [m].

    lambda_*: wavelength of the asperities; rms_*: their root-mean-square height. Used by the
    two-particle collision model (cohfipy.collision) when v_a,crit comes from a Hamaker constant.
    """

    lambda_large: float = 2671e-9
    lambda_small: float = 369e-9
    rms_large: float = 22.17e-9
    rms_small: float = 2.411e-9

    def __post_init__(self):
        for name in ("lambda_large", "lambda_small", "rms_large", "rms_small"):
            _check(self, "cohesion.roughness.", name, MIN_LENGTH, MAX_DIAMETER, unit="m")


@dataclass(frozen=True)
class Particles:
    """Primary particles (singlets); seed Table 3 defaults (64 um glass beads).

    Parameters: ``d`` diameter [m], ``rho`` material density [kg m^-3], ``e_int`` restitution
    coefficient [-], ``E`` Young's modulus [Pa], ``nu`` Poisson ratio [-]; each checked against
    its range (docs/model.md).

    Examples
    --------
    A singlet's mass is rho pi d^3 / 6; a doublet (two singlets) has twice it:

    >>> import math, cohfipy as cf
    >>> p = cf.Particles(d=64e-6, rho=2500.0)
    >>> round(p.mass / (2500.0 * math.pi * 64e-6**3 / 6), 12)
    1.0
    """

    d: float = 64e-6        #: diameter d_1 [m]
    rho: float = 2500.0     #: material density rho_s [kg m^-3]
    e_int: float = 0.97     #: intrinsic coefficient of restitution [-]
    E: float = 10e6         #: Young's modulus [Pa] (collision model only)
    nu: float = 0.3         #: Poisson ratio [-] (collision model only)

    def __post_init__(self):
        _check(self, "particles.", "d", MIN_DIAMETER, MAX_DIAMETER, unit="m")
        _check(self, "particles.", "rho", MIN_DENSITY, MAX_DENSITY, unit="kg m^-3")
        # E >= 10 kPa (softer than soft gels) and e_int >= 0.05: below, the collision model's
        # contact phase no longer ends (a pair that never separates) for the default roughness
        _check(self, "particles.", "E", 1e4, 1e13, unit="Pa")
        _check(self, "particles.", "e_int", 0.05, 1.0)
        _check(self, "particles.", "nu", 0.0, 0.5, low_open=True, high_open=True)

    @property
    def volume(self) -> float:
        """V_1 = pi d^3 / 6 [m^3]."""
        return math.pi * self.d**3 / 6.0

    @property
    def mass(self) -> float:
        """m_1 = rho_s pi d^3 / 6 [kg] (seed Eq. 11 with the missing pi)."""
        return self.rho * self.volume


@dataclass(frozen=True)
class Gas:
    """Incompressible gas; seed Table 3 defaults (air)."""

    rho: float = 0.97         #: density rho_g [kg m^-3]
    mu: float = 1.8335e-5     #: viscosity mu_g [Pa s]
    velocity: float = 0.515   #: target mean gas velocity in the lab frame [m s^-1] (docs/model.md §4)

    def __post_init__(self):
        # below 1e-3 kg/m^3 (or 1e-7 Pa s) the gas is rarefied: continuum drag laws do not apply
        _check(self, "gas.", "rho", 1e-3, MAX_DENSITY, unit="kg m^-3")
        _check(self, "gas.", "mu", 1e-7, 1e2, unit="Pa s")
        _check(self, "gas.", "velocity", 0.0, MAX_SPEED, unit="m s^-1", low_open=True)


V_A_CRIT_DEFAULT = 0.34e-2   #: v_a,crit when neither it nor a Hamaker constant is given [m s^-1]
D_MIN_DEFAULT = 0.165e-9     #: cut-off separation of the vdW force [m] (docs/model.md §8; not in the seed)


@dataclass(frozen=True)
class Cohesion:
    """Cohesion inputs (seed Table 2): v_a,crit given directly, or computed from a Hamaker constant.

    Give one of ``v_a_crit`` and ``hamaker``, not both; with neither, v_a,crit = 0.34 cm/s. With
    ``hamaker``, v_a,crit comes from the two-particle collision model (cohfipy.collision) and
    cohfipy.collision.resolve_cohesion returns the cohesion with it filled in. ``v_a_crit = 0``: non-cohesive.

    Examples
    --------
    v_b,crit follows v_a,crit by the fixed ratio v_b_ratio (seed Table 2):

    >>> import cohfipy as cf
    >>> c = cf.Cohesion(v_a_crit=0.0059)
    >>> round(c.v_b_crit / c.v_a_crit, 6)
    1.502
    >>> cf.Cohesion(v_a_crit=0.003, hamaker=1e-19)
    Traceback (most recent call last):
    ...
    cohfipy.errors.InputError: cohesion.hamaker = 1e-19: conflicts with cohesion.v_a_crit = 0.003: give one of the two
    """

    v_a_crit: Optional[float] = None  #: critical velocity of agglomeration [m s^-1]
    v_b_ratio: float = 1.502      #: v_b,crit / v_a,crit [-] (seed Table 2)
    d12_ratio: float = 1.2155     #: collision-cylinder diameter d_12 / d_1 [-] (seed Table 2)
    hamaker: Optional[float] = None   #: Hamaker constant A [J]
    d_min: float = D_MIN_DEFAULT  #: cut-off distance of the van der Waals force [m]
    roughness: Roughness = field(default_factory=Roughness)   #: two-scale asperities (seed Table 3)

    def __post_init__(self):
        if self.hamaker is not None and self.v_a_crit is not None:
            raise InputError("cohesion.hamaker", self.hamaker,
                             f"conflicts with cohesion.v_a_crit = {self.v_a_crit!r}: give one of the two")
        if self.hamaker is None and self.v_a_crit is None:
            object.__setattr__(self, "v_a_crit", V_A_CRIT_DEFAULT)
        if self.v_a_crit is not None:
            _check(self, "cohesion.", "v_a_crit", 0.0, MAX_SPEED, unit="m s^-1")
        if self.hamaker is not None:
            _check(self, "cohesion.", "hamaker", 0.0, 1e-15, unit="J", low_open=True)
        _check(self, "cohesion.", "v_b_ratio", 0.0, 1e3, low_open=True)
        _check(self, "cohesion.", "d12_ratio", 0.0, 10.0, low_open=True)
        _check(self, "cohesion.", "d_min", MIN_LENGTH, 1e-6, unit="m")
        if not isinstance(self.roughness, Roughness):
            raise InputError("cohesion.roughness", self.roughness, "must be a cohfipy.Roughness(...)")

    @property
    def v_b_crit(self) -> Optional[float]:
        """Critical velocity of breakage v_b,crit = v_b_ratio v_a,crit [m s^-1] (None until resolved)."""
        return None if self.v_a_crit is None else self.v_b_ratio * self.v_a_crit


@dataclass(frozen=True)
class Box:
    """The fully periodic 'unbounded riser' box (seed Table 3); y is vertical.

    Examples
    --------
    The paper's box is 25 x 112 x 25 cells of 128 um; a 1-D column keeps its height:

    >>> import cohfipy as cf
    >>> box = cf.Box()
    >>> box.cells, round(box.size[1] / box.cells[1] * 1e6, 1)
    ((25, 112, 25), 128.3)
    >>> cf.apply_settings(cf.Scene(), {"box.cells": "56"}).box.cells      # NY alone: a 1-D column
    (1, 56, 1)
    """

    size: tuple = (0.3234375e-2, 1.4375e-2, 0.3234375e-2)   #: (W, H, L) [m]
    #: cells along (x, y, z) [-]; one number is NY (a 1-D column: 1, NY, 1), two are NX, NY (a
    #: 2-D plane: NX, NY, 1)
    cells: tuple = (25, 112, 25)

    def __post_init__(self):
        for name in ("size", "cells"):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)):
                raise InputError(f"box.{name}", value, "must be three values, e.g. 25,112,25")
            object.__setattr__(self, name, tuple(value))
        given = self.cells
        if len(given) == 1:
            object.__setattr__(self, "cells", (1, given[0], 1))
        elif len(given) == 2:
            object.__setattr__(self, "cells", (given[0], given[1], 1))
        if len(self.size) != 3 or any(not _is_number(s) or not 0 < s <= 1e3 for s in self.size):
            raise InputError("box.size", self.size, "must be three lengths in (0, 1000] m")
        if len(self.cells) != 3 or any(not isinstance(c, numbers.Integral) or isinstance(c, bool)
                                       or not 1 <= c <= 10**6 for c in self.cells):
            raise InputError("box.cells", given if len(given) < 3 else self.cells,
                             "must be integers in [1, 1000000]: NY (1-D), NX,NY (2-D) "
                                                      "or NX,NY,NZ")
        object.__setattr__(self, "size", tuple(float(s) for s in self.size))
        object.__setattr__(self, "cells", tuple(int(c) for c in self.cells))


GAS_VELOCITY_KIND = ("interstitial", "superficial")   # interpreted by report.lab_frame_shift
TRANSFER_HEATING = ("none", "mixing")                 # interpreted by physics.Physics.sources
STRESS_WORK = ("dissipative", "seed-literal")         # interpreted by fields.energy
GRANULAR_ENERGY = ("transport", "algebraic")          # interpreted by fields.coupling (docs/reduced.md)
POPULATION = ("transport", "equilibrium")             # interpreted by fields.coupling (docs/reduced.md)


@dataclass(frozen=True)
class Options:
    """Open choices of the model (docs/model.md §9), each a named option with its default."""

    energy_exchange: str = "gidaspow"        #: J_gas: an 'exchange' closure ('gidaspow', 'none', a plugin)
    collision_rates: str = "events"          #: 'events' (kinetic theory) or 'seed-literal' (Eqs. 5-6)
    gas_velocity_kind: str = "interstitial"  #: how gas.velocity is measured (docs/model.md §4)
    chi_derivative: str = "mfix"             #: GD99 mu_k* factor (docs/closures.md §4)
    #: MFIX's extra gas-solid GD_99 terms (docs/closures.md §4): drag-reduced viscosity/conductivity and
    #: the Koch-Sangani slip production of granular energy; not in the seed's Eq. 25, so off
    mfix_gas_terms: bool = False
    #: the mean-flow energy that aggregation and breakage move: 'none' (seed Eq. 25) or 'mixing',
    #: + m_1 (R_agg + R_brk) |u_1 - u_2|^2 in the granular energy (energy-conserving; docs/model.md §3.3)
    transfer_heating: str = "none"
    #: the stress work in the granular energy: 'dissipative', -(P_s I - tau_s):grad u_1 (viscous work
    #: heats), or 'seed-literal', -(P_s I + tau_s):grad u_1 (shear would cool; docs/model.md §3.3)
    stress_work: str = "dissipative"
    #: the field scenes' granular energy: 'transport', the full balance, or 'algebraic', its local
    #: equilibrium (production = dissipation in each cell, MFIX's algebraic form; docs/reduced.md)
    granular_energy: str = "transport"
    #: the field scenes' population: 'transport', both balances, or 'equilibrium', R_agg = R_brk in
    #: each cell with the total n_1 + 2 n_2 transported (fast reactions; docs/reduced.md)
    population: str = "transport"
    steady_tolerance: float = 1e-3           #: max relative change over the last quarter for 'steady'
    #: fraction of the run, at its end, over which an unsteady run's means and deviations are taken
    averaging_window: float = 0.5

    def __post_init__(self):
        from .closures.cohesion import COLLISION_RATES
        from .closures.kinetic import CHI_DERIVATIVE

        if not isinstance(self.energy_exchange, str):
            raise InputError("options.energy_exchange", self.energy_exchange, "must be an exchange closure name")
        for name, allowed in (("collision_rates", COLLISION_RATES), ("gas_velocity_kind", GAS_VELOCITY_KIND),
                              ("chi_derivative", CHI_DERIVATIVE), ("transfer_heating", TRANSFER_HEATING),
                              ("stress_work", STRESS_WORK),
                              ("granular_energy", GRANULAR_ENERGY), ("population", POPULATION)):
            if getattr(self, name) not in allowed:
                raise InputError(f"options.{name}", getattr(self, name), f"must be one of {', '.join(allowed)}")
        _check(self, "options.", "steady_tolerance", 0.0, 1.0, low_open=True, high_open=True)
        _check(self, "options.", "averaging_window", 0.0, 1.0, low_open=True)
        if not isinstance(self.mfix_gas_terms, bool):
            raise InputError("options.mfix_gas_terms", self.mfix_gas_terms, "must be true or false")


HOMOGENEOUS_METHODS = ("auto", "BDF", "Radau", "LSODA")
SOLVER_METHODS = ("auto", "banded", "cg-rs", "gmres-sa", "gmres-bj", "direct")   # cohfipy.fields.solvers


#: the numerics.* settings only a field scene reads (the homogeneous scene ignores them)
FIELD_NUMERICS = ("dt_initial", "dt_max", "dt_min", "cfl", "dt_control", "residual_fraction", "vanishing",
                  "face_coefficients", "flip_relaxation", "sweeps", "sweep_tolerance", "stall_tolerance", "linear_rtol",
                  "pressure_solver", "transport_solver", "pressure_relaxation", "convection", "assembly", "frames",
                  "checkpoint_every")


def ignored_by_homogeneous(keys, *, auto: bool) -> list:
    """Of the dotted setting ``keys``, those a homogeneous run ignores: the field numerics and
    ``perturbation``, and ``box.*`` too unless ``auto`` decided (its stability analysis is on the box)."""
    out = []
    for key in keys:
        group, _, name = key.partition(".")
        if key == "perturbation" or (group == "numerics" and name in FIELD_NUMERICS) or (group == "box" and not auto):
            out.append(key)
    return out


#: The largest time step of the field solver's measured safe region [s] (numerics.dt_max's default;
#: fields.checks warns above it). The numerical stability map (benchmarks/numerical_stability.py):
#: with upwind convection and steps up to 2.5e-4 s every run on 28 ... 224 cells grew or decayed as
#: the linear analysis says (within 20 % of max(|s|, 1 s^-1)); longer steps damp the slow waves of
#: a near-neutral case by more (~0.5 s^-1 per ms of step). Run on to 2 s, the seeded 1-D column at
#: phi = 0.04 ran away at t = 0.51 s with 2.5e-4 s steps until the kinetic coefficients went onto
#: the faces as harmonic means (numerics.face_coefficients); since then it runs through 2 s, and
#: the limit is the map's again (docs/fields.md).
SAFE_DT = 2.5e-4


@dataclass(frozen=True)
class Numerics:
    """Integrator settings of the homogeneous scene."""

    rtol: float = 1e-4      #: relative tolerance of the stiff integrator [-] (benchmarks/homogeneous.py)
    #: scipy solve_ivp method for the stiff ODEs; "auto": LSODA for one scene, BDF for a batched
    #: sweep (its sparse block Jacobian); the choice comes from benchmarks/homogeneous.py
    method: str = "auto"
    samples: int = 401      #: points of the reported time series [-]
    #: floor of the granular temperature [m^2 s^-2]: the energy sinks are scaled by
    #: (theta - theta_floor)/(theta + theta_floor), so theta cannot underflow where nothing heats the
    #: particles (a uniform non-cohesive riser). Far below the Brownian kT/m ~ 1e-11 m^2/s^2 of a 64 um glass bead.
    theta_floor: float = 1e-20
    #: most right-hand-side evaluations of one homogeneous integration (a sweep's batch counts
    #: each vectorised call once); beyond it the run stops (exit 3) instead of crawling on a
    #: pathologically stiff scene. The riser takes ~400, a Case II sweep batch a few thousand.
    max_rhs_evaluations: int = 200000
    # ---- field scenes (1d/2d/3d); the homogeneous scene ignores these
    dt_initial: float = 1e-5       #: first time step [s]
    #: largest time step [s]: the edge of the measured safe region (SAFE_DT)
    dt_max: float = SAFE_DT
    dt_min: float = 1e-9           #: below this a step that does not converge stops the run [s]
    cfl: float = 0.5               #: largest |U| dt / h of a phase on a face where it carries mass [-]
    #: how the sweep count moves dt: "cost" (fewest sweeps per simulated second, MFIX's ADJUSTDT
    #: rule) or "target" (about 6 sweeps a step); benchmarks/structured.py compares them
    dt_control: str = "cost"
    #: a solid phase whose volume fraction in a cell is below this is vanishing there [-]: it does
    #: not limit the time step, and numerics.vanishing treats its momentum (docs/fields.md)
    residual_fraction: float = 1e-6
    #: what a solid phase below numerics.residual_fraction in a cell does: "drag" (its gas drag
    #: evaluated at the residual fraction, as OpenFOAM's multiphaseEuler), "neighbour" (its
    #: velocity the mean of its non-dilute neighbours', MFIX's DIL_EP_S rule) or "none"
    vanishing: str = "drag"
    #: face values of the solids' kinetic transport coefficients (kappa_theta, mu_n, mu_s):
    #: "harmonic" (MFIX's AVG_H; FiPy's harmonicFaceValue) or "arithmetic". Per particle they jump
    #: by decades between a plug and the void beside it, and the arithmetic mean drove the void's
    #: granular energy away (docs/fields.md)
    face_coefficients: str = "harmonic"
    #: where a sweep's change of a solid phase's face flux reverses the previous sweep's, the next
    #: sweep takes this fraction of it [-] (1: none). A sparse phase's face velocity can flip
    #: between two values every sweep, growing, and stall a step: 0.5 removed every retry of the
    #: structured 2-D plane's 0.02 s window without moving its answer (docs/fields.md)
    flip_relaxation: float = 0.5
    sweeps: int = 40               #: most outer iterations (sweeps) per time step [-]
    #: every relative residual below this (after at least two sweeps) ends a step's sweeps [-];
    #: 1e-4 gave the structured 1-D column at phi = 0.04 the time averages of 1e-6 within their
    #: std in half the wall time, and seeded modes grow as with 1e-6 because the linear solves
    #: still work to 1e-6 (fields.solvers.LINEAR_SCALE; benchmarks/structured.py, docs/fields.md)
    sweep_tolerance: float = 1e-4
    #: a step whose sweeps stall (they would not reach sweep_tolerance at their rate) with every
    #: residual below this is accepted and counted; above it, it is retried with half the step [-].
    #: Stalls that no smaller step cures happen in plugs (a face velocity or a closure branch that
    #: flips between sweeps); docs/fields.md
    stall_tolerance: float = 1e-4
    linear_rtol: float = 1e-10     #: relative tolerance of the Krylov solves [-]
    #: periodic pressure Poisson; "auto": a banded LU where the matrix reorders to a narrow band
    #: (1-D columns), else CG + Ruge-Stueben AMG (fields.solvers)
    pressure_solver: str = "auto"
    #: coupled phases/species/energy; "auto": banded LU as above, else GMRES + block Jacobi
    transport_solver: str = "auto"
    #: p += relaxation p' [-]; the SIMPLEC-type coefficients of the correction need none
    pressure_relaxation: float = 1.0
    #: face values of every convection term: "upwind" (first order, bounded) or "central" (second
    #: order, unbounded: clipping is counted and reported); benchmarks/numerical_stability.py
    convection: str = "upwind"
    #: how the balances become matrices: "fast" (numpy, the same matrices as FiPy's) or "fipy"
    #: (FiPy's terms rebuilt every sweep and solved by FiPy's default solver: the baseline)
    assembly: str = "fast"
    frames: int = 20               #: field frames written over the run with --out [-]
    checkpoint_every: int = 500    #: steps between checkpoints with --out [-]
    # ---- --scene auto (cohfipy.stability): which scene the uniform state's stability needs
    #: "grid": the balances as the field scenes discretise them on the box's grid (what a field
    #: run would show); "continuum": the undiscretised equations
    stability_basis: str = "grid"
    #: a mode counts as growing when growth rate x end_time exceeds this many e-folds [-]; 6.9 =
    #: ln 1000: a disturbance grows a thousandfold over the run (a 1e-4 seed reaches 0.1)
    auto_efolds: float = 6.9
    #: where the drag closure jumps at phi, which branches' growing modes decide: "both" (a seeded
    #: field carries cells across the jump at once; benchmarks/speed_accuracy.py: at phi = 0.01 the
    #: homogeneous answer, which "own" picks, is 20x off the 2-D plane's f_agg) or "own" (the
    #: closure's branch at phi, which infinitesimal disturbances keep: the rule before)
    auto_branches: str = "both"

    def __post_init__(self):
        object.__setattr__(self, "rtol", check_rtol("numerics.rtol", self.rtol))
        _check(self, "numerics.", "dt_initial", 0.0, 1.0, unit="s", low_open=True)
        _check(self, "numerics.", "dt_max", 0.0, 1.0, unit="s", low_open=True)
        _check(self, "numerics.", "dt_min", 0.0, 1.0, unit="s", low_open=True)
        if self.dt_min > self.dt_max:
            raise InputError("numerics.dt_min", self.dt_min, f"must not exceed numerics.dt_max = {self.dt_max:g} s")
        if not self.dt_min <= self.dt_initial <= self.dt_max:
            raise InputError("numerics.dt_initial", self.dt_initial,
                             f"must lie in [numerics.dt_min, numerics.dt_max] = [{self.dt_min:g}, {self.dt_max:g}] s")
        _check(self, "numerics.", "cfl", 0.0, 10.0, low_open=True)
        for name, low, high in (("sweeps", 1, 1000), ("frames", 1, 100000), ("checkpoint_every", 1, 10**9),
                                ("samples", 3, 10**6), ("max_rhs_evaluations", 1000, 10**9)):
            _check(self, "numerics.", name, low, high, integer=True)
        _check(self, "numerics.", "sweep_tolerance", 1e-14, 1e-1, low_open=True)
        _check(self, "numerics.", "stall_tolerance", 0.0, 1e-1)
        _check(self, "numerics.", "linear_rtol", 1e-15, 1e-3, low_open=True)
        _check(self, "numerics.", "pressure_relaxation", 0.0, 1.0, low_open=True)
        _check(self, "numerics.", "flip_relaxation", 0.0, 1.0, low_open=True)
        if self.dt_control not in ("cost", "target"):
            raise InputError("numerics.dt_control", self.dt_control, "must be one of cost, target")
        _check(self, "numerics.", "residual_fraction", 0.0, 1e-2, low_open=True)
        if self.vanishing not in ("drag", "neighbour", "none"):
            raise InputError("numerics.vanishing", self.vanishing, "must be one of drag, neighbour, none")
        if self.face_coefficients not in ("harmonic", "arithmetic"):
            raise InputError("numerics.face_coefficients", self.face_coefficients,
                             "must be one of harmonic, arithmetic")
        if self.vanishing == "neighbour" and self.assembly == "fipy":
            raise InputError("numerics.vanishing", self.vanishing, "replaces matrix rows, which FiPy's terms "
                             "cannot declare: use drag or none with numerics.assembly = fipy")
        if self.convection not in ("upwind", "central"):
            raise InputError("numerics.convection", self.convection, "must be one of upwind, central")
        if self.assembly not in ("fast", "fipy"):
            raise InputError("numerics.assembly", self.assembly, "must be one of fast, fipy")
        for name in ("pressure_solver", "transport_solver"):
            if getattr(self, name) not in SOLVER_METHODS:
                raise InputError(f"numerics.{name}", getattr(self, name), f"must be one of {', '.join(SOLVER_METHODS)}")
        if self.method not in HOMOGENEOUS_METHODS:
            raise InputError("numerics.method", self.method, f"must be one of {', '.join(HOMOGENEOUS_METHODS)} (stiff)")
        _check(self, "numerics.", "theta_floor", 0.0, 1e-8, unit="m^2 s^-2", low_open=True)
        if self.stability_basis not in ("grid", "continuum"):
            raise InputError("numerics.stability_basis", self.stability_basis, "must be one of grid, continuum")
        _check(self, "numerics.", "auto_efolds", 0.0, 100.0)
        if self.auto_branches not in ("both", "own"):
            raise InputError("numerics.auto_branches", self.auto_branches, "must be one of both, own")


def _closure_kinds():
    from .closures import KINDS

    return tuple(KINDS)


_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}$")


def check_name(param: str, name) -> str:
    """A scene, sweep or figure name becomes a file name: letters, digits and _ . + - only."""
    if not isinstance(name, str) or not _NAME.match(name) or ".." in name:
        raise InputError(param, name, "must be 1-100 letters, digits or _ . + - (it names output files), "
                                      "not starting with . or -")
    return name


_GROUPS = {"particles": Particles, "cohesion": Cohesion, "box": Box, "options": Options, "numerics": Numerics}


@dataclass(frozen=True)
class Term:
    """A term a model script adds to a balance, acting in every scene that has it.

    Parameters
    ----------
    balance : str
        ``"granular_energy"``, ``"momentum.singlets"``, ``"momentum.doublets"`` or ``"momentum.gas"``.
    kind : str
        ``"source"`` or ``"sink"`` (granular energy, [W m^-3], >= 0) or ``"force"`` (momentum: a
        vertical body force on the phase [N m^-3], > 0 upwards, along +y).
    function : str
        ``"package.module:function"`` or ``"path/to/file.py:function"``: ``f(phi_1, phi_2,
        theta)`` of the solid fractions [-] and the granular temperature [m^2 s^-2], numpy
        arrays (complex in the stability analysis), returning the term per unit volume.

    The function is imported and checked when the scene is built (:mod:`cohfipy.user_terms`).

    Examples
    --------
    A sink of granular energy proportional to theta, from a plugin file beside the script:

    >>> import cohfipy as cf
    >>> term = cf.Term("granular_energy", "sink", "examples/user_terms.py:damping")
    >>> term.balance, term.kind
    ('granular_energy', 'sink')
    """

    balance: str
    kind: str
    function: str


@dataclass(frozen=True)
class Scene:
    """A scene: materials, box, initial state, run time, closures and options.

    Every value is checked when the scene is built; a scene that exists is one every solver accepts.

    Parameters
    ----------
    particles : Particles
        The singlets: diameter d [m], density rho [kg m^-3], restitution e_int [-], Young's modulus
        E [Pa], Poisson ratio nu [-].
    gas : Gas or None
        The gas (density [kg m^-3], viscosity [Pa s]); None makes a granular (gas-free) scene, such
        as homogeneous cooling.
    cohesion : Cohesion
        v_a,crit [m s^-1] given, or computed from a Hamaker constant [J]; v_b,crit = v_b_ratio v_a,crit.
    box : Box
        The periodic box: size [m] and cells per axis (y vertical).
    solids_fraction : float
        Initial uniform total solid fraction phi [-], in [1e-7, 0.6).
    theta0 : float
        Initial granular temperature [m^2 s^-2], in (0, 1e4].
    perturbation : float
        Field scenes: relative amplitude of the seeded noise in n_1 at t = 0 [-], in [0, 0.1].
    end_time : float
        Run time [s], in (0, 1e6].
    closures : dict
        Kind -> a registered name or a ``"module:function"`` plugin path (:mod:`cohfipy.closures`);
        kinds not given take the built-in default. ``exchange`` follows
        ``options.energy_exchange`` unless named here.
    options : Options
        The model's open choices (docs/model.md).
    numerics : Numerics
        Integrator, time-step and solver settings (docs/model.md).
    name : str
        The name of the run's output files.

    Raises
    ------
    cohfipy.InputError
        A value outside its range or of the wrong kind, naming the parameter, its value and what is
        allowed (the command line prints it as one line and exits with status 2).

    Examples
    --------
    The paper's riser at phi = 0.01 on its 25 x 112 x 25 box, and the same with another drag law
    (``cohfipy.apply_settings`` takes what ``--set`` takes):

    >>> import cohfipy as cf
    >>> scene = cf.Scene(solids_fraction=0.01, cohesion=cf.Cohesion(v_a_crit=0.34e-2))
    >>> scene.box.cells
    (25, 112, 25)
    >>> cf.apply_settings(scene, {"closures.drag": "wen_yu", "box.cells": "1,56,1"}).box.cells
    (1, 56, 1)

    A value outside its range is refused before any work, naming it:

    >>> cf.Scene(solids_fraction=0.7)
    Traceback (most recent call last):
    ...
    cohfipy.errors.InputError: solids_fraction = 0.7: must be in [1e-07, 0.6)
    """

    particles: Particles = field(default_factory=Particles)
    gas: Optional[Gas] = field(default_factory=Gas)
    cohesion: Cohesion = field(default_factory=Cohesion)
    box: Box = field(default_factory=Box)
    solids_fraction: float = 0.01   #: initial uniform total solid fraction phi [-]
    theta0: float = 1e-6            #: initial granular temperature T_s/m_1 [m^2 s^-2]
    #: field scenes: relative amplitude of a zero-mean random perturbation of n_1 at t = 0 [-]
    #: (fixed seed). 0: the paper's exactly uniform start, whose symmetry the solver keeps to
    #: round-off, so an unstable uniform state shows its instability only from a seed.
    perturbation: float = 0.0
    end_time: float = 2.0           #: run time [s]
    closures: dict = field(default_factory=dict)
    #: terms added to the balances (cohfipy.Term), checked when the scene is built
    terms: tuple = ()
    options: Options = field(default_factory=Options)
    numerics: Numerics = field(default_factory=Numerics)
    name: str = "scene"

    def __post_init__(self):
        for group, cls in _GROUPS.items():
            if not isinstance(getattr(self, group), cls):
                raise InputError(group, getattr(self, group), f"must be a cohfipy.{cls.__name__}(...)")
        if self.gas is not None and not isinstance(self.gas, Gas):
            raise InputError("gas", self.gas, "must be a cohfipy.Gas(...) or None (no gas)")
        # 1e-7: below it the uniform riser has < 1 particle per (10 d)^3 and the continuum means nothing
        _check(self, "", "solids_fraction", 1e-7, 0.6, high_open=True)
        _check(self, "", "theta0", 0.0, 1e4, unit="m^2 s^-2", low_open=True)
        _check(self, "", "perturbation", 0.0, 0.1)
        _check(self, "", "end_time", 0.0, 1e6, unit="s", low_open=True)
        check_name("name", self.name)
        if isinstance(self.terms, list):
            object.__setattr__(self, "terms", tuple(self.terms))
        if not isinstance(self.terms, tuple):
            raise InputError("terms", self.terms, "must be a list of cohfipy.Term(balance, kind, function)")
        if self.terms:
            from .user_terms import check_term   # imports the plugins: only when a script adds terms

            from .closures import resolve_path

            resolved = []
            for i, term in enumerate(self.terms):
                if not isinstance(term, Term):
                    raise InputError(f"terms[{i}]", term, "must be a cohfipy.Term(balance, kind, function)")
                if self.gas is None and term.balance == "momentum.gas":
                    raise InputError(f"terms[{i}].balance", term.balance, "this scene has no gas (gas=None)")
                # a path relative to the model script being loaded, made absolute now (a run loads it later)
                term = dataclasses.replace(term, function=resolve_path(term.function))
                check_term(term, i)
                resolved.append(term)
            object.__setattr__(self, "terms", tuple(resolved))
        if not isinstance(self.closures, dict):
            raise InputError("closures", self.closures, "must be a dict {kind: name}")
        from . import closures as registry

        kinds = _closure_kinds()
        chosen = dict(self.closures)
        for kind in chosen:
            if kind not in kinds:
                raise InputError(f"closures.{kind}", chosen[kind], f"unknown kind; kinds: {', '.join(kinds)}")
        if "exchange" in chosen:   # the exchange closure *is* options.energy_exchange
            object.__setattr__(self, "options",
                               dataclasses.replace(self.options, energy_exchange=chosen.pop("exchange")))
        # a relative 'file.py:function' in a model script names a file beside the script
        full = {kind: registry.resolve_path(chosen.get(kind, registry.KINDS[kind])) for kind in kinds
                if kind != "exchange"}
        object.__setattr__(self, "closures", full)
        exchange = registry.resolve_path(self.options.energy_exchange)
        if exchange != self.options.energy_exchange:
            object.__setattr__(self, "options", dataclasses.replace(self.options, energy_exchange=exchange))
        for kind, name in full.items():
            registry.lookup(kind, name)   # unknown names fail here, listing the known ones
        registry.lookup("exchange", self.options.energy_exchange, parameter="options.energy_exchange")

    @property
    def all_closures(self) -> dict:
        """Every kind's chosen closure name (the exchange closure is ``options.energy_exchange``)."""
        return {**self.closures, "exchange": self.options.energy_exchange}

    def to_dict(self) -> dict:
        """Plain-data form (for JSON results)."""
        out = dataclasses.asdict(self)
        out["closures"] = {k: (v if isinstance(v, str) else getattr(v, "__name__", repr(v)))
                           for k, v in self.all_closures.items()}
        return out


# ----------------------------------------------------------------------------------------------
# dotted-key settings: "cohesion.v_a_crit=0.0059"

def _coerce(param: str, raw: Any, current: Any, annotation: str = ""):
    """Turn a ``--set`` string into the type of the current value."""
    if not isinstance(raw, str):
        return raw
    if dataclasses.is_dataclass(current) or (current is None and param == "gas"):
        raise InputError(param, raw, f"is a group of parameters: set its fields, e.g. {param}.<field>=VALUE")
    if isinstance(current, bool):
        if raw.lower() in ("true", "1", "yes"):
            return True
        if raw.lower() in ("false", "0", "no"):
            return False
        raise InputError(param, raw, "must be true or false")
    # numbers: text that does not parse stays text, nan and inf stay themselves: the parameter's
    # own check then refuses them naming its range
    if isinstance(current, int) and not isinstance(current, bool):
        try:
            return int(raw)
        except ValueError:
            return raw
    if isinstance(current, float) or (current is None and "float" in annotation):
        if current is None and raw.lower() == "none":
            return None
        try:
            return float(raw)
        except ValueError:
            return raw
    if isinstance(current, tuple):
        parts = []
        for part in raw.strip("()").split(","):
            try:
                value = float(part)
            except ValueError:
                raise InputError(param, raw, f"must be comma-separated numbers ({part.strip()!r} is not "
                                             "a number)") from None
            # a whole number for an integer tuple (1e3 is 1000); anything else is left for the
            # parameter's own check, which names its range
            if isinstance(current[0], int) and value.is_integer() and abs(value) < 2**62:
                value = int(value)
            parts.append(value)
        return tuple(parts)
    return raw


# pairs of settings that name one thing: one set of settings (or a sweep's grid) gives one of each
CONFLICTS = (("cohesion.hamaker", "cohesion.v_a_crit"), ("closures.exchange", "options.energy_exchange"))
# of these, the pair of which setting one clears the other (one of them drives the cohesion)
_EXCLUSIVE = {("cohesion", "hamaker"): "v_a_crit", ("cohesion", "v_a_crit"): "hamaker"}


def conflicting(keys, others=None):
    """The first pair of CONFLICTS with one member in ``keys`` and the other in ``others``
    (default: ``keys`` too), or None."""
    keys = set(keys)
    others = keys if others is None else set(others)
    for a, b in CONFLICTS:
        for one, two in ((a, b), (b, a)):
            if one in keys and two in others:
                return one, two
    return None


def replace_dotted(scene: Scene, key: str, raw: Any) -> Scene:
    """A copy of ``scene`` with the dotted ``key`` (e.g. ``"cohesion.v_a_crit"``) set to ``raw``.

    Setting ``cohesion.hamaker`` clears ``cohesion.v_a_crit`` and the reverse (one of them drives
    the cohesion); :func:`apply_settings` refuses both in one set of settings.
    """
    if not isinstance(key, str) or not key:
        raise InputError("--set", key, "must be KEY=VALUE, e.g. cohesion.v_a_crit=0.0059")
    parts = key.split(".")
    if parts[0] == "terms":
        raise InputError(key, raw, "terms are added in a model script (cohfipy.Term), not with --set")
    if parts[0] == "closures" and len(parts) == 2:
        kinds = _closure_kinds()
        if parts[1] not in kinds:
            raise InputError(key, raw, f"unknown closure kind; kinds: {', '.join(kinds)}")
        return dataclasses.replace(scene, closures={**scene.closures, parts[1]: raw})

    return _replace_leaves(scene, parts[:-1], [(key, parts[-1], raw)])


def _replace_leaves(scene: Scene, parent: list, leaves: list) -> Scene:
    """A copy of ``scene`` with the fields ``leaves`` [(key, name, raw)] of the group at the dotted
    path ``parent`` set together (one validation of the group: its cross-field checks, such as
    dt_min <= dt_initial <= dt_max, see all the new values at once)."""
    key0, _, raw0 = leaves[0]

    def setter(obj, path):
        if not dataclasses.is_dataclass(obj):
            where = ".".join(parent[:len(parent) - len(path)])
            raise InputError(key0, raw0, f"{where} is a single value ({obj!r}), not a group of parameters; "
                                         f"set it as {where}=VALUE")
        known = [f.name for f in dataclasses.fields(obj)]
        if not path:
            changes = {}
            for key, name, raw in leaves:
                if name not in known:
                    raise InputError(key, raw, f"unknown parameter; known here: {', '.join(known)}")
                annotation = str(next(f.type for f in dataclasses.fields(obj) if f.name == name))
                value = _coerce(key, raw, getattr(obj, name), annotation)
                changes[name] = value
                other = _EXCLUSIVE.get((type(obj).__name__.lower(), name))
                if other is not None and value is not None:
                    changes[other] = None
            return dataclasses.replace(obj, **changes)
        name = path[0]
        if name not in known:
            raise InputError(key0, raw0, f"unknown parameter; known here: {', '.join(known)}")
        current = getattr(obj, name)
        if current is None:
            raise InputError(key0, raw0, f"'{name}' is not set in this scene")
        return dataclasses.replace(obj, **{name: setter(current, path[1:])})

    try:
        return setter(scene, list(parent))
    except TypeError as exc:   # a field given a value of the wrong type, e.g. particles=5
        raise InputError(key0, raw0, f"wrong type ({exc})") from None


def parse_settings(settings) -> list:
    """``["key=value", ...]`` (CLI ``--set``) or a ``{key: value}`` mapping -> [(key, value)], each
    key once, and not both members of an exclusive pair (cohesion.v_a_crit / cohesion.hamaker)."""
    items = settings.items() if isinstance(settings, dict) else settings
    out, seen = [], {}
    for item in items:
        if isinstance(item, str):
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise InputError("--set", item, "must be KEY=VALUE, e.g. cohesion.v_a_crit=0.0059")
            item = (key.strip(), value.strip())
        key, value = item
        if key in seen:
            raise InputError("--set", key, f"given twice ({seen[key]!r} and {value!r}): give it once")
        seen[key] = value
        out.append((key, value))
    pair = conflicting(seen)
    if pair:
        one, two = sorted(pair)
        raise InputError(one, seen[one], f"conflicts with {two} = {seen[two]!r}: give one of the two")
    return out


def apply_settings(scene: Scene, settings) -> Scene:
    """A copy of ``scene`` with dotted settings applied, as ``cohfipy run --set KEY=VALUE`` does.

    Parameters
    ----------
    scene : Scene
    settings : list of str or dict
        ``["key=value", ...]`` or ``{key: value}``; keys are dotted paths (``numerics.dt_max``,
        ``cohesion.v_a_crit``, ``closures.drag``), values numbers, strings or comma-separated
        tuples. The fields of one group (``numerics.dt_min`` and ``numerics.dt_max``, say) are set
        together, so their order does not matter.

    Returns
    -------
    Scene
        A new, checked scene; ``scene`` itself is not changed.

    Raises
    ------
    cohfipy.InputError
        An unknown key or a value out of range, named.

    Examples
    --------
    >>> import cohfipy as cf
    >>> a = cf.Scene()
    >>> b = cf.apply_settings(a, ["numerics.dt_min=1e-6", "numerics.dt_max=1e-5"])
    >>> b.numerics.dt_max, a.numerics.dt_max
    (1e-05, 0.00025)
    >>> cf.apply_settings(a, {"cohesion.v_a_crit": 0.0059}).cohesion.v_b_crit == 1.502 * 0.0059
    True
    """
    groups: dict = {}
    for key, value in parse_settings(settings):
        parts = key.split(".") if isinstance(key, str) else [key]
        if len(parts) < 2 or parts[0] == "closures":
            groups[(key,)] = [(key, value)]
        else:
            groups.setdefault(tuple(parts[:-1]), []).append((key, value))
    for parent, items in groups.items():
        if len(items) == 1:
            scene = replace_dotted(scene, *items[0])
        else:
            scene = _replace_leaves(scene, list(parent), [(k, k.split(".")[-1], v) for k, v in items])
    return scene
