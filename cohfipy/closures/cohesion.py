"""Cohesion closures: success factors, <e_eff> and collision rates (kind ``cohesion``).

Kellogg et al. (2017) via seed Table 1, corrected per docs/closures.md §6. Velocity variances: each
agglomerate carries (3/2) T_s over dof_i quadratic degrees of freedom (dof_1 = 3, dof_2 = 5), so
the per-component translational variance of species i is X_i T_s = 3 T_s/(m_i dof_i), i.e.
theta for singlets and 0.3 theta for doublets (m_2 = 2 m_1), and the relative-velocity variance of
an i-j pair is sigma2_ij = T_s (X_i + X_j): sigma2_11 = 2 theta, sigma2_12 = 1.3 theta [m^2 s^-2].

A cohesion closure has the signature ``cohesion(theta, v_a_crit, v_b_crit, e_int) -> CohesionFactors``.

Complex-step safe (cohfipy.differentiable): ``scipy.special.kve`` takes complex arguments (real
ones go to the faster k0e/k1e), the
non-cohesive z = 0 case is decided on Re(z), and complex input returns the real evaluation as real
part, exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import k0e, k1e, kve

from ..differentiable import exact_real_part, float_dtype, is_complex, real
from ..errors import InputError
from . import closure

DOF_1, DOF_2 = 3, 5
#: relative-velocity variance of a singlet-singlet pair per unit theta (sigma2_11 / theta)
VAR_11 = 2.0 * 3.0 / DOF_1
#: relative-velocity variance of a singlet-doublet pair per unit theta (sigma2_12 / theta)
VAR_12 = 3.0 / DOF_1 + 3.0 / (2.0 * DOF_2)


@dataclass(frozen=True)
class CohesionFactors:
    s_agg: np.ndarray  # success factor of aggregation of 1-1 collisions [-] (seed Eq. 3)
    s_brk: np.ndarray  # success factor of breakage of 1-2 collisions [-] (seed Eq. 4, S_break,1,2)
    e_eff: np.ndarray  # mean effective restitution of non-sticking 1-1 collisions [-] (seed Eq. 9)


@exact_real_part
def s_agg(theta, v_a_crit):
    """S_agg,1,1 = P(v_n < v_a) = 1 - exp(-v_a^2/(2 sigma2_11)) = 1 - exp(-v_a^2/(4 theta)) [-] (seed Eq. 3).

    theta [m^2 s^-2], v_a_crit [m s^-1]; v_n is Rayleigh-distributed (flux-weighted normal impact).
    """
    return -np.expm1(-np.square(v_a_crit) / (2.0 * VAR_11 * theta))


@exact_real_part
def s_brk(theta, v_b_crit):
    """S_break,1,2 = P(v_n > v_b) = exp(-v_b^2/(2 sigma2_12)) = exp(-v_b^2/(2.6 theta)) [-] (seed Eq. 4)."""
    return np.exp(-np.square(v_b_crit) / (2.0 * VAR_12 * theta))


@exact_real_part
def e_eff_mean(theta, v_a_crit, e_int):
    """<e_eff> = e_int z e^z [K1(z) - K0(z)], z = v_a^2/(8 theta) [-] (seed Eqs. 7-9, 15 in closed form).

    Average of e_eff(v) = e_int sqrt(1 - v_a^2/v^2) over the non-sticking (v > v_a) Rayleigh impacts
    (docs/closures.md §6). Limits: z -> 0 gives e_int; z -> inf gives e_int sqrt(pi/(8 z)).
    The scaled Bessel functions are Cephes' k0e/k1e for real z (a quarter of the time of AMOS's kve,
    which complex z needs: a 3-D field sweep called this for 70 000 cells in 36 ms). Above
    z = _LARGE_Z (theta < 7e-12 m^2/s^2 at v_a = 0.34 cm/s) the large-z expansion
    sqrt(pi/(8z)) (1 - 3/(8z) + 45/(128 z^2)) is used, exact to double there (next term
    0.51/z^3 < 7e-17), where K1 - K0 would cancel to ~eps 2z (4e-11); kve has no value at all
    beyond z ~ 1.07e9.
    """
    z = np.square(v_a_crit) / (8.0 * theta)
    x = real(z)
    # non-cohesive z = 0: z K1 -> 1 and z K0 -> 0
    if z.ndim == 0:   # (np.square made z a numpy scalar or array; np.ndim would cost 0.27 us)
        if x == 0.0:   # (+ 0 z: a complex step in theta alone still gives a complex result)
            return e_int * (1.0 + 0.0 * z) if is_complex(z) else e_int * 1.0
        return e_int * (_e_eff_large_z(z) if x > _LARGE_Z else z * _k1e_minus_k0e(z))
    zero = x == 0.0
    large = x > _LARGE_Z
    zs = np.where(zero | large, 1.0, z)
    closed = zs * _k1e_minus_k0e(zs)
    if np.any(large):
        closed = np.where(large, _e_eff_large_z(np.where(large, z, 1.0)), closed)
    return e_int * np.where(zero, 1.0, closed)


_LARGE_Z = 2.0e5   # above: the large-z expansion, exact to double


def _k1e_minus_k0e(z):
    """e^z [K1(z) - K0(z)] [-]: Cephes for real z, AMOS (kve) for complex z (the complex step)."""
    if is_complex(z):
        return kve(1, z) - kve(0, z)
    return k1e(z) - k0e(z)


def _e_eff_large_z(z):
    """z e^z [K1(z) - K0(z)] from the Hankel expansions of e^z K_nu (docs/closures.md §6 limit) [-]."""
    return np.sqrt(np.pi / (8.0 * z)) * (1.0 - 3.0 / (8.0 * z) + 45.0 / (128.0 * z * z))


@closure("cohesion")
@exact_real_part
def kellogg_2017(theta, v_a_crit, v_b_crit, e_int):
    """Kellogg et al. (2017): S_agg, S_break and <e_eff> from the granular temperature (seed Table 1).

    The signature of every ``cohesion`` closure.

    Parameters
    ----------
    theta : array_like
        Granular temperature [m^2 s^-2], > 0.
    v_a_crit, v_b_crit : float
        Critical velocities of agglomeration and breakage [m s^-1] (0: non-cohesive).
    e_int : float
        Restitution coefficient of the material [-].

    Returns
    -------
    CohesionFactors
        ``s_agg`` (of 1-1 collisions), ``s_brk`` (of 1-2 collisions), ``e_eff`` (mean effective
        restitution of the 1-1 collisions that rebound), all [-].

    Examples
    --------
    At theta = 1e-5 m^2/s^2 and v_a,crit = 0.34 cm/s, S_agg = 1 - exp(-v_a^2/(4 theta)) =
    1 - exp(-0.289) = 0.2510, and S_break = exp(-v_b^2/(2.6 theta)) with v_b = 1.502 v_a:

    >>> import math
    >>> from cohfipy.closures.cohesion import kellogg_2017
    >>> f = kellogg_2017(1e-5, 0.34e-2, 1.502 * 0.34e-2, 0.97)
    >>> round(float(f.s_agg), 4), round(float(f.s_brk), 4), round(math.exp(-(1.502 * 0.34e-2)**2 / 2.6e-5), 4)
    (0.251, 0.3668, 0.3668)

    Without cohesion nothing sticks and every collision keeps the material's restitution:

    >>> f = kellogg_2017(1e-5, 0.0, 0.0, 0.97)
    >>> float(f.s_agg), float(f.e_eff)
    (0.0, 0.97)
    """
    # the helpers without their exact_real_part wrappers (this closure has its own)
    return CohesionFactors(s_agg.__wrapped__(theta, v_a_crit), s_brk.__wrapped__(theta, v_b_crit),
                           e_eff_mean.__wrapped__(theta, v_a_crit, e_int))


@closure("cohesion")
@exact_real_part
def non_cohesive(theta, v_a_crit, v_b_crit, e_int):
    """No aggregation or breakage, <e_eff> = e_int: the non-cohesive kinetic theory."""
    zero = np.zeros_like(theta, dtype=float_dtype(theta, v_a_crit, v_b_crit))
    return CohesionFactors(zero, zero, e_int + zero)


@exact_real_part
def mean_relative_speed(var_ij, theta):
    """<g_ij> = sqrt(8 sigma2_ij / pi) [m s^-1], mean relative speed of Maxwellian pairs."""
    return np.sqrt(8.0 * var_ij * theta / np.pi)


COLLISION_RATES = ("events", "seed-literal")


@exact_real_part
def collision_rates(n_1, n_2, d_1, d_12, g0_11, g0_12, theta, *, kind="events"):
    """Collision rates (N_11, N_12) [m^-3 s^-1] of seed Eqs. 5-6.

    ``"events"`` (default): rates of collision events, which the stoichiometry of seed Eqs. 1-2
    requires (docs/closures.md §6): N_11 = (1/2) n_1^2 pi d_1^2 g0 <g_11> = 2 sqrt(pi) n_1^2 d_1^2 g0 sqrt(theta),
    N_12 = n_1 n_2 pi d_12^2 g0 <g_12>.
    ``"seed-literal"``: seed Eqs. 5-6 as printed with the evident sqrt(T_s X/pi) fix, which count
    1-1 events twice and 1-2 events sqrt(2) times.
    n [m^-3], d [m], theta [m^2 s^-2].
    """
    speed = mean_relative_speed.__wrapped__   # inside this function's own exact_real_part wrapper
    n11 = 0.5 * n_1**2 * np.pi * d_1**2 * g0_11 * speed(VAR_11, theta)
    n12 = n_1 * n_2 * np.pi * d_12**2 * g0_12 * speed(VAR_12, theta)
    if kind == "events":
        return n11, n12
    if kind == "seed-literal":
        return 2.0 * n11, np.sqrt(2.0) * n12
    raise InputError("options.collision_rates", kind, f"must be one of {', '.join(COLLISION_RATES)}")
