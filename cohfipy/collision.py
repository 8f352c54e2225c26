"""Head-on collision of two identical cohesive spheres: v_a,crit from material properties.

Seed Section 2.2 (Eqs. 29-35, Table 3), corrected per docs/model.md §8. Two identical spheres of
diameter d meet head on; their relative motion is that of one body of reduced mass
m_eff = m/2 (Eq. 33) against a wall of curvature radius R_eff = R/2 (Eq. 31). The forces along the
line of centres, with overlap delta = -D [m] (D is the gap between the highest asperities):

- Hertz contact (Eq. 29), delta > 0:        F_el = (4/3) E_eff sqrt(R_eff) delta^(3/2)
- viscous damping (Eq. 32, corrected):        F_d = eta(delta) d(delta)/dt,
      eta = alpha sqrt(m_eff k) delta^(1/4),  k = (4/3) E_eff sqrt(R_eff),
      alpha = sqrt(5) (-ln e_int)/sqrt(pi^2 + ln^2 e_int)
- van der Waals attraction (Eqs. 34-35, corrected), capped at F(D_min) for D <= D_min, also
  during contact.

Outside contact the only force is the conservative vdW attraction, so the speed at first contact
and the escape condition follow from its work W from contact to infinity (closed form); only the
contact phase is integrated (scipy ``solve_ivp``), in units in which it is parameter-free apart from
alpha and the scaled cap force. The energy dissipated in contact, D_diss, is integrated alongside,
so the pair escapes if and only if (1/2) m_eff v_impact^2 > D_diss: an energy balance without
cancellation, continuous across the stick/rebound boundary, on which v_a,crit is found by brentq.

All quantities SI: m, kg, s, Pa, J, N.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .errors import InputError, RunError
from .params import D_MIN_DEFAULT, Cohesion, Particles, Roughness, check_rtol

#: geometric constant of the Rabinovich roughness model [-] (seed, after Eq. 34)
K1 = 1.817

# Scaled contact phase: in units of a length L and a speed V with m_eff V^2 = k L^(5/2), a pure
# Hertz collision lasts about 3.2 time units; the turning-point events end every integration far
# sooner than this bound, which only guards against a runaway.
_T_MAX_SCALED = 1.0e3
_ODE_RTOL_FLOOR = 1e-13  # DOP853 refuses rtol < 100 eps


def _require_positive(name, value, unit):
    if not (isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0):
        raise InputError(name, value, f"must be a finite number > 0 {unit}".rstrip())


def _require_rtol(name, value):
    check_rtol(name, value)   # the range of every relative tolerance (cohfipy.params.RTOL_RANGE)


@dataclass(frozen=True)
class Material:
    """Particle properties (seed Table 3): d [m], rho [kg m^-3], E [Pa], nu [-], e_int [-], and the
    surface roughness. Validated by :class:`cohfipy.params.Particles` (one home for the ranges)."""

    d: float = 64e-6
    rho: float = 2500.0
    E: float = 10e6
    nu: float = 0.3
    e_int: float = 0.97
    roughness: Roughness = field(default_factory=Roughness)

    def __post_init__(self):
        Particles(d=self.d, rho=self.rho, e_int=self.e_int, E=self.E, nu=self.nu)
        if not isinstance(self.roughness, Roughness):
            raise InputError("cohesion.roughness", self.roughness, "must be a cohfipy.Roughness(...)")

    @classmethod
    def of(cls, particles: Particles, roughness: Roughness = Roughness()) -> "Material":
        """The collision model's material for a scene's particles and roughness."""
        return cls(d=particles.d, rho=particles.rho, E=particles.E, nu=particles.nu,
                   e_int=particles.e_int, roughness=roughness)


@dataclass(frozen=True)
class CollisionResult:
    """Outcome of one head-on collision (all speeds relative, along the line of centres).

    restitution:   rebound speed at infinity / impact speed at infinity [-], 0 if stuck
    stuck:         True if the pair does not separate
    contact_time:  duration of the first contact (delta > 0) [s], inf if it never ends
    max_overlap:   largest overlap delta during the first contact [m]
    contact_speed: speed at first contact, sqrt(v^2 + 2 W/m_eff) [m s^-1]
    exit_speed:    speed when the first contact ends [m s^-1], 0 if it never ends
    dissipated:    energy dissipated by damping during the first contact [J]
    """

    restitution: float
    stuck: bool
    contact_time: float
    max_overlap: float
    contact_speed: float
    exit_speed: float
    dissipated: float


# --- material functions (seed Eqs. 30-33) -------------------------------------------------------

def effective_mass(material):
    """m_eff = m/2, m = rho pi d^3/6 [kg] (seed Eq. 33, identical spheres)."""
    return material.rho * math.pi * material.d**3 / 12.0


def effective_radius(material):
    """R_eff = R/2 = d/4 [m] (seed Eq. 31, identical spheres)."""
    return material.d / 4.0


def effective_modulus(material):
    """E_eff = E_i E_j/(E_i(1 - nu_j^2) + E_j(1 - nu_i^2)) = E/(2(1 - nu^2)) [Pa].

    Seed Eq. 30, corrected per docs/model.md §8 (the seed prints 1 + nu^2).
    """
    return material.E / (2.0 * (1.0 - material.nu**2))


def hertz_stiffness(material):
    """k = (4/3) E_eff sqrt(R_eff) [N m^-3/2]: F_el = k delta^(3/2) (seed Eq. 29)."""
    return 4.0 / 3.0 * effective_modulus(material) * math.sqrt(effective_radius(material))


def damping_prefactor(e_int):
    """Damping prefactor alpha = sqrt(5) (-ln e)/sqrt(pi^2 + ln^2 e) [-], e = e_int.

    The damping coefficient is eta = alpha sqrt(m_eff k) delta^(1/4) [kg s^-1].

    This is seed Eq. 32 with sqrt(R_eff) under the root (docs/model.md §8):
    (2/3) sqrt(15 m_eff E_eff sqrt(R_eff)) = sqrt(5) sqrt(m_eff k). For Hertz contact it gives a dry
    restitution equal to e_int at every impact speed (measured: |e - e_int| < 1e-11 for
    e_int in [0.05, 0.999]; see tests/test_collision.py).
    """
    log_e = math.log(e_int)
    return -math.sqrt(5.0) * log_e / math.sqrt(math.pi**2 + log_e**2)


# --- van der Waals attraction (seed Eqs. 34-35, corrected) --------------------------------------

def asperity_levels(material):
    """The three levels of one surface as (radius [m], offset below the highest asperity [m]).

    Body (R, y_L + y_S), large asperity (r_L, y_S), small asperity (r_S, 0), with
    r = lambda^2/(32 k1 rms) and y = k1 rms (seed, after Eq. 34).
    """
    rough = material.roughness
    r_large = rough.lambda_large**2 / (32.0 * K1 * rough.rms_large)
    r_small = rough.lambda_small**2 / (32.0 * K1 * rough.rms_small)
    y_large, y_small = K1 * rough.rms_large, K1 * rough.rms_small
    return ((material.d / 2.0, y_large + y_small), (r_large, y_small), (r_small, 0.0))


@lru_cache(maxsize=256)
def _pair_terms(material):
    """(r_a r_b/(r_a + r_b), h_a + h_b) for the 9 level pairs of two alike surfaces [m], [m]."""
    levels = asperity_levels(material)
    radii = np.array([r_a * r_b / (r_a + r_b) for r_a, _ in levels for r_b, _ in levels])
    offsets = np.array([h_a + h_b for _, h_a in levels for _, h_b in levels])
    return radii, offsets


def vdw_force(separation, *, hamaker, material=Material(), d_min=D_MIN_DEFAULT):
    """Attractive vdW force F_coh(D) [N] at gap D [m] (array or scalar; D <= 0 is contact).

    F = (A/6) sum_ab r_a r_b/(r_a + r_b)/(max(D, D_min) + h_a + h_b)^2 over the three levels of each
    surface (seed Eq. 34, corrected per docs/model.md §8), capped at F(D_min) for D <= D_min (Eq. 35).
    """
    radii, offsets = _pair_terms(material)
    gap = np.maximum(np.asarray(separation, dtype=float), d_min)[..., None]
    force = hamaker / 6.0 * np.sum(radii / (gap + offsets) ** 2, axis=-1)
    return force if force.ndim else float(force)


def vdw_work(*, hamaker, material=Material(), d_min=D_MIN_DEFAULT):
    """W = integral of F_coh from contact (D = 0) to infinity [J] (seed Eqs. 34-35), in closed form.

    Each term (A/6) r/(D + h)^2 integrates to (A/6) r/(D_min + h) from D_min on; the cap adds the
    constant-force piece F(D_min) D_min on [0, D_min].
    """
    radii, offsets = _pair_terms(material)
    tail = hamaker / 6.0 * float(np.sum(radii / (d_min + offsets)))
    return vdw_force(d_min, hamaker=hamaker, material=material, d_min=d_min) * d_min + tail


def well_depth(*, hamaker, material=Material(), d_min=D_MIN_DEFAULT):
    """Depth of the contact well U_w = (3/5) F_cap^(5/3) k^(-2/3) [J].

    Minimum over delta >= 0 of the contact potential (2/5) k delta^(5/2) - F_cap delta, reached at
    delta_eq = (F_cap/k)^(2/3); F_cap = F_coh(D_min) acts throughout contact (Eq. 35).
    """
    cap = vdw_force(d_min, hamaker=hamaker, material=material, d_min=d_min)
    return 0.6 * cap ** (5.0 / 3.0) * hertz_stiffness(material) ** (-2.0 / 3.0)


# --- contact phase ------------------------------------------------------------------------------

@dataclass(frozen=True)
class _ScaledContact:
    """Contact phase in units L, T = L/V, energy m_eff V^2 (see ``_integrate_contact``)."""

    left_contact: bool   # ended by delta = 0 on rebound (else by a turning point inside contact)
    time: float          # duration until that event [T]
    exit_speed: float    # |d delta/dt| at that event [V]
    max_overlap: float   # [L]
    dissipated: float    # [m_eff V^2]


def _event(index, *, direction, terminal):
    """A solve_ivp event: component ``index`` of the state crosses 0 in ``direction``."""

    def event(_t, y):
        return y[index]

    event.direction, event.terminal = direction, terminal
    return event


def _integrate_contact(alpha, u0, phi, *, rtol, method="DOP853"):
    """Integrate x'' = -x^(3/2) - alpha x^(1/4) x' + phi, x(0) = 0, x'(0) = u0 (scaled Eq. 29).

    x = delta/L, time in T; the scaled dissipation obeys q' = alpha x^(1/4) x'^2. Ends at x = 0 on
    rebound or at the first minimum of x inside contact (the pair can then never leave contact:
    its contact energy (1/2) x'^2 + (2/5) x^(5/2) - phi x is below its value at x = 0, x' = 0).
    """

    def rhs(_t, y):
        x = y[0] if y[0] > 0.0 else 0.0  # the step may overshoot the terminal event at x = 0
        damping = alpha * math.sqrt(math.sqrt(x)) * y[1]
        return [y[1], phi - x * math.sqrt(x) - damping, damping * y[1]]

    rebound = _event(0, direction=-1.0, terminal=True)   # delta back to 0: contact ends
    minimum = _event(1, direction=+1.0, terminal=True)   # x' from - to +: stuck inside contact
    maximum = _event(1, direction=-1.0, terminal=False)  # x' from + to -: maximum overlap
    sol = solve_ivp(rhs, (0.0, _T_MAX_SCALED), [0.0, u0, 0.0], method=method, rtol=rtol,
                    atol=rtol * 1e-3, events=(rebound, minimum, maximum))
    if sol.status != 1:
        raise RunError(f"collision model (v_a,crit from the Hamaker constant): the contact of the two particles "
                       f"did not end ({sol.message}); the material is outside what the model resolves")
    left = sol.t_events[0].size > 0
    end = sol.y_events[0][0] if left else sol.y_events[1][0]
    t_end = sol.t_events[0][0] if left else sol.t_events[1][0]
    x_max = sol.y_events[2][0][0] if sol.t_events[2].size else float(np.max(sol.y[0]))
    return _ScaledContact(left, float(t_end), float(-end[1]) if left else 0.0, float(x_max),
                          float(end[2]))


def hertz_restitution(alpha, *, rtol=1e-10, method="DOP853"):
    """Restitution [-] of a dry Hertz collision with damping eta = alpha sqrt(m_eff k) delta^(1/4).

    Independent of impact speed, mass and stiffness (they scale out of Eq. 29 with this damping),
    so one scaled integration decides it; ``damping_prefactor(e)`` should return the alpha for
    which this equals e (checked in the tests).
    """
    if not (math.isfinite(alpha) and alpha >= 0.0):
        raise InputError("alpha", alpha, "must be a finite number >= 0")
    _require_rtol("rtol", rtol)
    return _integrate_contact(alpha, 1.0, 0.0, rtol=rtol, method=method).exit_speed


@dataclass(frozen=True)
class _Setup:
    m_eff: float
    k: float
    alpha: float
    work: float   # W [J]
    cap: float    # F_coh(D_min) [N], acts throughout contact
    depth: float  # U_w [J]


def _setup(hamaker, material, d_min, cohesion):
    _require_positive("hamaker", hamaker, "J")
    _require_positive("d_min", d_min, "m")
    if not isinstance(material, Material):
        raise InputError("material", material, "must be a cohfipy.collision.Material")
    on = bool(cohesion)
    return _Setup(
        m_eff=effective_mass(material), k=hertz_stiffness(material),
        alpha=damping_prefactor(material.e_int),
        work=vdw_work(hamaker=hamaker, material=material, d_min=d_min) if on else 0.0,
        cap=vdw_force(d_min, hamaker=hamaker, material=material, d_min=d_min) if on else 0.0,
        depth=well_depth(hamaker=hamaker, material=material, d_min=d_min) if on else 0.0,
    )


def _contact(v_impact, setup, *, rtol, method="DOP853"):
    """Scales, then integrates the contact phase; returns (contact_speed, V, L, _ScaledContact)."""
    contact_speed = math.sqrt(v_impact**2 + 2.0 * setup.work / setup.m_eff)
    # The speed scale covers both the arrival energy and the well, so that the scaled state is O(1)
    # whether the impact or the cap force dominates the contact.
    speed = math.sqrt(contact_speed**2 + 2.0 * setup.depth / setup.m_eff)
    length = (setup.m_eff * speed**2 / setup.k) ** 0.4
    phi = setup.cap / (setup.k * length**1.5)
    scaled = _integrate_contact(setup.alpha, contact_speed / speed, phi, rtol=rtol, method=method)
    return contact_speed, speed, length, scaled


def _dissipated(v_impact, setup, *, rtol):
    """Energy D_diss [J] dissipated in the first contact after an impact at v_impact >= 0 [m s^-1].

    Where the first contact no longer ends, D_diss is taken at the first minimum of delta, where
    the contact energy has already fallen below its value at delta = 0 with zero speed: the escape
    margin built on it is then continuous in v (see ``_escape_margin``).
    """
    _, speed, _, scaled = _contact(v_impact, setup, rtol=rtol)
    return scaled.dissipated * setup.m_eff * speed**2


def _escape_margin(v_impact, setup, *, rtol):
    """1 - D_diss/((1/2) m_eff v^2) [-]: > 0 iff the pair separates (energy balance, module doc)."""
    kinetic = 0.5 * setup.m_eff * v_impact**2
    return 1.0 - _dissipated(v_impact, setup, rtol=rtol) / kinetic


def collide(v_impact, *, hamaker, material=Material(), d_min=D_MIN_DEFAULT, rtol=1e-10,
            cohesion=True, method="DOP853"):
    """Head-on collision of two identical spheres at relative speed v_impact [m s^-1] (at infinity).

    hamaker: A [J]; d_min: D_min [m]; rtol: relative tolerance of the contact integration;
    cohesion=False switches the vdW force off (dry Hertz collision); method: a ``solve_ivp`` method
    (the scaled contact problem is not stiff; DOP853 agrees with Radau, see the tests).
    Seed Eqs. 29-35, corrected per docs/model.md §8. Returns a ``CollisionResult``.
    """
    _require_positive("v_impact", v_impact, "m s^-1")
    _require_rtol("rtol", rtol)
    setup = _setup(hamaker, material, d_min, cohesion)
    contact_speed, speed, length, scaled = _contact(v_impact, setup, rtol=rtol, method=method)
    dissipated = scaled.dissipated * setup.m_eff * speed**2
    stuck = not scaled.left_contact or dissipated >= 0.5 * setup.m_eff * v_impact**2
    exit_speed = scaled.exit_speed * speed
    if stuck:
        restitution = 0.0
    else:
        restitution = math.sqrt(max(exit_speed**2 - 2.0 * setup.work / setup.m_eff, 0.0)) / v_impact
    return CollisionResult(
        restitution=restitution, stuck=stuck,
        contact_time=scaled.time * length / speed if scaled.left_contact else math.inf,
        max_overlap=scaled.max_overlap * length, contact_speed=contact_speed,
        exit_speed=exit_speed, dissipated=dissipated,
    )


# --- critical velocity and its inverse ----------------------------------------------------------

def _ode_rtol(rtol):
    return max(rtol * 1e-2, _ODE_RTOL_FLOOR)


def _bracket_log(fun, x0, factor):
    """Multiply x0 by factor**(+-n) until fun changes sign: (lo, hi) with fun(lo) <= 0 < fun(hi)."""
    f0 = fun(x0)
    lo, hi = (x0, None) if f0 <= 0 else (None, x0)
    x = x0
    for _ in range(200):
        if hi is None:
            x *= factor
            if fun(x) > 0:
                hi = x
            else:
                lo = x
        elif lo is None:
            x /= factor
            if fun(x) <= 0:
                lo = x
            else:
                hi = x
        else:
            return lo, hi
    raise RunError(f"collision model: no Hamaker constant within a factor {factor:g}^200 of {x0:g} J gives "
                   "this critical velocity")


def _critical_velocity(setup, rtol):
    ode_rtol = _ode_rtol(rtol)
    if setup.alpha == 0.0:
        return 0.0  # e_int = 1: nothing is dissipated, every pair separates

    def margin(v):
        return _escape_margin(v, setup, rtol=ode_rtol)

    def lower(v):
        return math.sqrt(2.0 * _dissipated(v, setup, rtol=ode_rtol) / setup.m_eff)

    # D_diss grows with the impact speed, so v -> sqrt(2 D_diss(v)/m_eff) maps lower bounds of the
    # root to lower bounds, contracting by about 1 - e_int^2: two steps from v = 0 land close to it.
    v_0 = lower(0.0)
    lo = lower(v_0)
    if margin(lo) > 0.0:   # e_int -> 1: v_0 and lo agree to round-off, and the root lies between them
        return lo if margin(v_0) > 0.0 else brentq(margin, v_0, lo, xtol=1e-300, rtol=max(rtol, 1e-15))
    step = 4.0 * (lo - v_0) + 1e-3 * lo
    hi = lo + step
    while margin(hi) <= 0.0:
        if hi > 1e6 * v_0:
            raise RunError(f"collision model: no critical velocity of agglomeration below {hi:.6g} m s^-1 "
                           "for this material (every slower pair sticks)")
        lo, step = hi, 2.0 * step
        hi = lo + step
    return brentq(margin, lo, hi, xtol=1e-300, rtol=max(rtol, 1e-15))


def critical_velocity(*, hamaker, material=Material(), d_min=D_MIN_DEFAULT, rtol=1e-8):
    """v_a,crit [m s^-1]: the largest head-on impact speed at infinity for which the pair sticks.

    hamaker: A [J]; d_min: D_min [m]; rtol: relative tolerance of v_a,crit (the contact phase is
    integrated 100 times tighter). Seed Section 2.2, Eqs. 29-35 corrected per docs/model.md §8.
    Returns 0 for e_int = 1 (nothing is dissipated, so every pair separates).
    """
    _require_rtol("rtol", rtol)
    setup = _setup(hamaker, material, d_min, True)
    return _critical_velocity(setup, rtol)


def hamaker_for_critical_velocity(v_a_crit, *, material=Material(), d_min=D_MIN_DEFAULT, rtol=1e-8):
    """The Hamaker constant A [J] for which ``critical_velocity`` equals v_a_crit [m s^-1].

    Solved directly on the stick/escape boundary at the given speed: the escape margin at v_a_crit
    falls as A grows (deeper well, more dissipation), so brentq in log A finds where it vanishes;
    rtol is the relative tolerance of A.
    """
    _require_positive("v_a_crit", v_a_crit, "m s^-1")
    _require_positive("d_min", d_min, "m")
    _require_rtol("rtol", rtol)
    if not isinstance(material, Material):
        raise InputError("material", material, "must be a cohfipy.collision.Material")
    if material.e_int == 1.0:
        raise InputError("e_int", 1.0, "must be < 1: without dissipation no pair sticks")
    ode_rtol = _ode_rtol(rtol)

    def stick_margin(log_a):  # > 0 iff v_a_crit sticks at A = exp(log_a)
        setup = _setup(math.exp(log_a), material, d_min, True)
        return -_escape_margin(v_a_crit, setup, rtol=ode_rtol)

    lo, hi = _bracket_log(lambda a: stick_margin(math.log(a)), 1e-19, 4.0)
    log_a = brentq(stick_margin, math.log(lo), math.log(hi), xtol=rtol * 0.5, rtol=1e-15)
    return math.exp(log_a)


def resolve_cohesion(cohesion: Cohesion, particles: Particles) -> Cohesion:
    """``cohesion`` with v_a,crit computed from its Hamaker constant when one is given (the record
    keeps the constant it came from), else ``cohesion`` itself: the one place a Scene's cohesion
    becomes numbers (cohfipy.physics.Physics). Cached: sweeps and repeated Physics() of one
    material solve the two-particle collision once."""
    if cohesion.hamaker is None:
        return cohesion
    v = _critical_velocity_of(cohesion.hamaker, particles, cohesion.roughness, cohesion.d_min)
    out = dataclasses.replace(cohesion, hamaker=None, v_a_crit=v)
    object.__setattr__(out, "hamaker", cohesion.hamaker)   # keep A on the record it came from
    return out


@lru_cache(maxsize=256)
def _critical_velocity_of(hamaker, particles, roughness, d_min) -> float:
    return float(critical_velocity(hamaker=hamaker, material=Material.of(particles, roughness), d_min=d_min))
