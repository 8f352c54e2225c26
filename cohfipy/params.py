"""Validated scene parameters (SI units throughout).

Every dataclass checks its values when it is made (and again after every :func:`replace_dotted`),
raising :class:`~cohfipy.errors.InputError` with the parameter's dotted name, its value and the
allowed range, so bad input stops a run before any work starts.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Optional

from .collision import Roughness
from .errors import InputError

G_ACCEL = 9.81  # |g| [m s^-2]; gravity points along -y (MODEL.md s1)


def _positive(prefix, obj, *names, unit=""):
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
            raise InputError(f"{prefix}.{name}", value, f"must be a finite number > 0{' ' + unit if unit else ''}")


def _within(param, value, low, high, *, low_open=True, high_open=True):
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
    if not ok:
        lo, hi = ("(" if low_open else "["), (")" if high_open else "]")
        raise InputError(param, value, f"must be in {lo}{low}, {high}{hi}")


@dataclass(frozen=True)
class Particles:
    """Primary particles (singlets); seed Table 3 defaults (64 um glass beads)."""

    d: float = 64e-6        #: diameter d_1 [m]
    rho: float = 2500.0     #: material density rho_s [kg m^-3]
    e_int: float = 0.97     #: intrinsic coefficient of restitution [-]
    E: float = 10e6         #: Young's modulus [Pa] (collision model only)
    nu: float = 0.3         #: Poisson ratio [-] (collision model only)

    def __post_init__(self):
        _positive("particles", self, "d", unit="m")
        _positive("particles", self, "rho", unit="kg/m^3")
        _positive("particles", self, "E", unit="Pa")
        _within("particles.e_int", self.e_int, 0.0, 1.0, high_open=False)
        _within("particles.nu", self.nu, 0.0, 0.5)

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
    velocity: float = 0.515   #: target mean gas velocity in the lab frame [m s^-1] (MODEL.md s3)

    def __post_init__(self):
        _positive("gas", self, "rho", unit="kg/m^3")
        _positive("gas", self, "mu", unit="Pa s")
        _positive("gas", self, "velocity", unit="m/s")


@dataclass(frozen=True)
class Cohesion:
    """Cohesion inputs (seed Table 2): v_a,crit given directly, or computed from a Hamaker constant.

    With ``hamaker`` set, v_a,crit comes from the two-particle collision model (cohfipy.collision)
    and ``v_a_crit`` is ignored; :meth:`resolved` returns the cohesion with v_a,crit filled in.
    """

    v_a_crit: float = 0.34e-2     #: critical velocity of agglomeration [m s^-1] (0: non-cohesive)
    v_b_ratio: float = 1.502      #: v_b,crit / v_a,crit [-]
    d12_ratio: float = 1.2155     #: collision-cylinder diameter d_12 / d_1 [-]
    hamaker: Optional[float] = None   #: Hamaker constant A [J]
    d_min: float = 0.165e-9       #: cut-off distance of the van der Waals force [m]
    roughness: Roughness = field(default_factory=Roughness)   #: two-scale asperities (seed Table 3)

    def __post_init__(self):
        _within("cohesion.v_a_crit", self.v_a_crit, 0.0, math.inf, low_open=False)
        _positive("cohesion", self, "v_b_ratio", "d12_ratio")
        _positive("cohesion", self, "d_min", unit="m")
        if self.hamaker is not None:
            _positive("cohesion", self, "hamaker", unit="J")
        if not isinstance(self.roughness, Roughness):
            raise InputError("cohesion.roughness", self.roughness, "must be a cohfipy.collision.Roughness")

    @property
    def v_b_crit(self) -> float:
        """Critical velocity of breakage v_b,crit = 1.502 v_a,crit [m s^-1]."""
        return self.v_b_ratio * self.v_a_crit

    def resolved(self, particles: Particles) -> "Cohesion":
        """This cohesion with v_a,crit computed from the Hamaker constant, when one is given."""
        if self.hamaker is None:
            return self
        from . import collision

        material = collision.Material(d=particles.d, rho=particles.rho, E=particles.E,
                                      nu=particles.nu, e_int=particles.e_int, roughness=self.roughness)
        v = collision.critical_velocity(hamaker=self.hamaker, material=material, d_min=self.d_min)
        return dataclasses.replace(self, v_a_crit=float(v), hamaker=self.hamaker)


@dataclass(frozen=True)
class Box:
    """The fully periodic 'unbounded riser' box (seed Table 3); y is vertical."""

    size: tuple = (0.3234375e-2, 1.4375e-2, 0.3234375e-2)   #: (W, H, L) [m]
    cells: tuple = (25, 112, 25)                            #: cells along (x, y, z) [-]

    def __post_init__(self):
        object.__setattr__(self, "size", tuple(self.size))
        object.__setattr__(self, "cells", tuple(self.cells))
        if len(self.size) != 3 or any(not isinstance(s, (int, float)) or not s > 0 for s in self.size):
            raise InputError("box.size", self.size, "must be three lengths > 0 m")
        if len(self.cells) != 3 or any(not isinstance(c, int) or c < 1 for c in self.cells):
            raise InputError("box.cells", self.cells, "must be three integers >= 1")


ENERGY_EXCHANGE = ("gidaspow", "none")
COLLISION_RATES = ("events", "seed-literal")
GAS_VELOCITY_KIND = ("interstitial", "superficial")
CHI_DERIVATIVE = ("mfix", "log")


@dataclass(frozen=True)
class Options:
    """Open choices of MODEL.md, each a named option with its default."""

    energy_exchange: str = "gidaspow"        #: J_gas: 'gidaspow' = 3(beta_1+beta_2) theta, 'none'
    collision_rates: str = "events"          #: 'events' (kinetic theory) or 'seed-literal' (Eqs. 5-6)
    gas_velocity_kind: str = "interstitial"  #: how gas.velocity is measured (MODEL.md s3)
    chi_derivative: str = "mfix"             #: GD99 mu_k* factor (CLOSURES.md 1.6a)
    #: MFIX's extra gas-solid GD_99 terms (CLOSURES.md s1.4): drag-reduced viscosity/conductivity and
    #: the Koch-Sangani slip production of granular energy; not in the seed's Eq. 25, so off
    mfix_gas_terms: bool = False
    steady_tolerance: float = 1e-3           #: max relative change over the last quarter for 'steady'

    def __post_init__(self):
        # energy_exchange names an 'exchange' closure: checked against the registry by Scene
        for name, allowed in (("collision_rates", COLLISION_RATES),
                              ("gas_velocity_kind", GAS_VELOCITY_KIND), ("chi_derivative", CHI_DERIVATIVE)):
            if getattr(self, name) not in allowed:
                raise InputError(f"options.{name}", getattr(self, name), f"must be one of {', '.join(allowed)}")
        _within("options.steady_tolerance", self.steady_tolerance, 0.0, 1.0)
        if not isinstance(self.mfix_gas_terms, bool):
            raise InputError("options.mfix_gas_terms", self.mfix_gas_terms, "must be true or false")


@dataclass(frozen=True)
class Numerics:
    """Integrator settings of the homogeneous scene."""

    rtol: float = 1e-4      #: relative tolerance of the stiff integrator [-] (benchmarks/homogeneous.py)
    #: scipy solve_ivp method for the stiff ODEs; "auto": LSODA for one scene, BDF for a batched
    #: sweep (its sparse block Jacobian); the choice comes from benchmarks/homogeneous.py
    method: str = "auto"
    samples: int = 401      #: points of the reported time series [-]

    def __post_init__(self):
        _within("numerics.rtol", self.rtol, 0.0, 1e-2)
        if self.method not in ("auto", "BDF", "Radau", "LSODA"):
            raise InputError("numerics.method", self.method, "must be one of auto, BDF, Radau, LSODA (stiff)")
        if not isinstance(self.samples, int) or self.samples < 3:
            raise InputError("numerics.samples", self.samples, "must be an integer >= 3")


CLOSURE_KINDS = ("drag", "radial", "kinetic", "solids_drag", "cohesion", "exchange")


def _default_closures():
    from .closures import KINDS

    return dict(KINDS)


@dataclass(frozen=True)
class Scene:
    """A scene: materials, box, initial state, run time, closures and options.

    ``gas=None`` makes a granular (gas-free) scene, e.g. homogeneous cooling. ``closures`` maps a kind
    to a registered name or a ``"module:function"`` plugin path; kinds not given take the built-in
    default. The ``exchange`` closure follows ``options.energy_exchange`` unless named here.
    """

    particles: Particles = field(default_factory=Particles)
    gas: Optional[Gas] = field(default_factory=Gas)
    cohesion: Cohesion = field(default_factory=Cohesion)
    box: Box = field(default_factory=Box)
    solids_fraction: float = 0.01   #: initial uniform total solid fraction phi [-]
    theta0: float = 1e-6            #: initial granular temperature T_s/m_1 [m^2 s^-2]
    end_time: float = 2.0           #: run time [s]
    closures: dict = field(default_factory=dict)
    options: Options = field(default_factory=Options)
    numerics: Numerics = field(default_factory=Numerics)
    name: str = "scene"

    def __post_init__(self):
        _within("solids_fraction", self.solids_fraction, 0.0, 0.6)
        _positive("scene", self, "theta0", unit="m^2/s^2")
        _positive("scene", self, "end_time", unit="s")
        from . import closures as registry

        chosen = dict(self.closures)
        for kind in chosen:
            if kind not in CLOSURE_KINDS:
                raise InputError(f"closures.{kind}", chosen[kind], f"unknown kind; kinds: {', '.join(CLOSURE_KINDS)}")
        if "exchange" in chosen:   # the exchange closure *is* options.energy_exchange
            object.__setattr__(self, "options",
                               dataclasses.replace(self.options, energy_exchange=chosen.pop("exchange")))
        full = {kind: chosen.get(kind, registry.KINDS[kind]) for kind in CLOSURE_KINDS if kind != "exchange"}
        object.__setattr__(self, "closures", full)
        for kind, name in self.all_closures.items():
            registry.lookup(kind, name)   # unknown names fail here, listing the known ones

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

def _coerce(param: str, raw: Any, current: Any):
    """Turn a ``--set`` string into the type of the current value."""
    if not isinstance(raw, str):
        return raw
    if isinstance(current, bool):
        if raw.lower() in ("true", "1", "yes"):
            return True
        if raw.lower() in ("false", "0", "no"):
            return False
        raise InputError(param, raw, "must be true or false")
    if isinstance(current, int) and not isinstance(current, bool):
        try:
            return int(raw)
        except ValueError:
            raise InputError(param, raw, "must be an integer") from None
    if isinstance(current, float) or current is None and param.endswith("hamaker"):
        try:
            return float(raw)
        except ValueError:
            raise InputError(param, raw, "must be a number") from None
    if isinstance(current, tuple):
        try:
            parts = [type(current[0])(p) for p in raw.strip("()").split(",")]
        except ValueError:
            raise InputError(param, raw, "must be comma-separated numbers") from None
        return tuple(parts)
    return raw


def replace_dotted(scene: Scene, key: str, raw: Any) -> Scene:
    """A copy of ``scene`` with the dotted ``key`` (e.g. ``"cohesion.v_a_crit"``) set to ``raw``."""
    parts = key.split(".")
    if parts[0] == "closures" and len(parts) == 2:
        if parts[1] not in CLOSURE_KINDS:
            raise InputError(key, raw, f"unknown closure kind; kinds: {', '.join(CLOSURE_KINDS)}")
        return dataclasses.replace(scene, closures={**scene.closures, parts[1]: raw})

    def setter(obj, path):
        name = path[0]
        if not dataclasses.is_dataclass(obj) or name not in {f.name for f in dataclasses.fields(obj)}:
            known = [f.name for f in dataclasses.fields(obj)] if dataclasses.is_dataclass(obj) else []
            raise InputError(key, raw, f"unknown parameter; known here: {', '.join(known)}")
        current = getattr(obj, name)
        if len(path) == 1:
            return dataclasses.replace(obj, **{name: _coerce(key, raw, current)})
        if current is None:
            raise InputError(key, raw, f"'{name}' is not set in this scene")
        return dataclasses.replace(obj, **{name: setter(current, path[1:])})

    return setter(scene, parts)


def apply_settings(scene: Scene, settings) -> Scene:
    """Apply ``["key=value", ...]`` (CLI ``--set``) or a ``{key: value}`` mapping."""
    items = settings.items() if isinstance(settings, dict) else settings
    for item in items:
        if isinstance(item, str):
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise InputError("--set", item, "must be KEY=VALUE, e.g. cohesion.v_a_crit=0.0059")
            item = (key.strip(), value.strip())
        scene = replace_dotted(scene, *item)
    return scene
