"""Garzo-Dufty (1999) monodisperse kinetic-theory closures, as MFIX implements ``KT_TYPE='GD_99'``.

Everything follows docs/closures.md §4 (conventions in §1): theta is the granular temperature in
velocity^2 units [m^2 s^-2], phi the *total* solid fraction, d the singlet diameter, e = <e_eff>.
Sources transcribed (and checked term by term against the MFIX 21.3.2 source):

* reduced coefficients and stresses: docs/closures.md §4; MFIX calc_mu_s.f:937-1039 (GT_PDE_GD);
* cooling rate zeta0 and its div(u) correction zeta_U: docs/closures.md §4;
  MFIX kintheory_mod.f:529-566 (CALC_GD_99_ENERGY_DISSIPATION_SS).

The gas-phase modifications of s1.4 (drag-reduced mu_star, kappa_star) are not applied here: the
viscosity and conductivity prefactors are the pure kinetic eta0 and kappa0 (MFIX's SWITCH = 0 path).

All functions are pure numpy and broadcast over their array arguments. They are complex-step safe
(cohfipy.differentiable): the phi < 1e-15 cut-off of mu_n is decided on Re(phi), and complex input
returns the real evaluation as real part, exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..differentiable import as_arrays, exact_real_part, float_dtype, real
from ..errors import InputError
from . import closure

# MFIX SMALL_NUMBER (param1_mod.f:24): below this phi MFIX sets Kphi_s = 0 (calc_mu_s.f:1035-1036),
# which also avoids the 1/n singularity of mu_n at phi = 0.
_SMALL_PHI = 1.0e-15

CHI_DERIVATIVE = ("mfix", "log")   # options.chi_derivative (one home: params imports it)


@dataclass(frozen=True)
class KineticCoefficients:
    """Garzo-Dufty transport coefficients (SI), all broadcast to the common input shape."""

    pressure: np.ndarray     # granular pressure P_s = rho_s phi theta p*  [Pa]
    mu_s: np.ndarray         # shear viscosity [Pa s]
    mu_b: np.ndarray         # bulk viscosity [Pa s]
    lambda_s: np.ndarray     # second viscosity mu_b - 2/3 mu_s [Pa s]
    kappa_theta: np.ndarray  # conductivity for grad(theta) [kg m^-1 s^-1]
    mu_n: np.ndarray         # density-gradient coefficient for grad(n) [kg m^4 s^-3]
    zeta0: np.ndarray        # zeroth-order cooling rate [s^-1]
    zeta_U: np.ndarray       # first-order cooling coefficient (zeta = zeta0 + zeta_U div u) [-]
    c_star: np.ndarray       # Sonine coefficient c* [-]


# --------------------------------------------------------------------------------------------
# Shared helpers (each formula is written once; cooling_rate and garzo_dufty_1999 both use them)
# --------------------------------------------------------------------------------------------

def _sonine_c_star(e, sonine):
    """c* = 32(1-e)(1-2e^2)/(81-17e+30e^2(1-e)) [-], or 0 without the Sonine correction.

    docs/closures.md §4; MFIX calc_mu_s.f:943-944, kintheory_mod.f:533-534.
    """
    if not sonine:
        return np.zeros_like(e, dtype=float_dtype(e))
    return 32.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))


def _zeta0_star(chi, e, c_star):
    """Reduced cooling rate zeta0* = (5/12) chi (1-e^2)(1 + 3c*/32) [-] (docs/closures.md §4)."""
    return (5.0 / 12.0) * chi * (1.0 - e * e) * (1.0 + (3.0 / 32.0) * c_star)


def _nu0(phi, theta, d):
    """Collision-frequency scale nu0 = n T/eta0 = (96/5)(phi/d) sqrt(theta/pi) [s^-1].

    docs/closures.md §4; MFIX kintheory_mod.f:529.
    """
    return (96.0 / 5.0) * (phi / d) * np.sqrt(theta / np.pi)


def _zeta0(phi, theta, d, chi, e, c_star):
    """Zeroth-order cooling rate zeta0 = nu0 zeta0* [s^-1] (docs/closures.md §4)."""
    return _nu0(phi, theta, d) * _zeta0_star(chi, e, c_star)


def _zeta_u_parts(phi, chi, e, c_star, p_star, zeta0_star):
    """First-order cooling coefficient zeta_U = zeta10 + zeta11 [-], returned as (zeta10, zeta11).

    zeta10 = -(1-e)(p*-1) = -2(1-e^2) phi chi; zeta11 = (5/32)(1-e^2)(1+3c*/64) chi c_D, where c_D is
    stored without its 1/nu0, which cancels against nu0 in zeta1 = nu0 zeta1*.
    docs/closures.md §4; MFIX kintheory_mod.f:539-558. Note zeta11 != 0 even at c* = 0
    (its lambda_D part does not depend on c*): only zeta10 is Lun et al.'s div(u) dissipation.
    """
    e2, e3 = e * e, e * e * e
    nu_gamma_star = ((1.0 + e) / 48.0) * chi * (
        128.0 - 96.0 * e + 15.0 * e2 - 15.0 * e3
        + (c_star / 64.0) * (15.0 * e3 - 15.0 * e2 + 498.0 * e - 434.0))
    # lambda_D c*-term kept exactly as MFIX writes it ("159e + 3e^2 - 19e - 15e^3"); whether the paper
    # has "-19" instead of "-19e" is UNVERIFIED (docs/closures.md §4). The two differ by 0.7-1.2 % of
    # lambda_D at e = 0.97-0.90 (not the < 0.3 % s1.6(b) states), i.e. < 0.004 % of zeta_U.
    lambda_d = (3.0 / 8.0) * ((1.0 - e) * (5.0 * e2 + 4.0 * e - 1.0)
                              + (c_star / 12.0) * (159.0 * e + 3.0 * e2 - 19.0 * e - 15.0 * e3)) * (1.0 + e)
    c_d = ((4.0 / 15.0) * lambda_d * phi * chi + (p_star - 1.0) * (2.0 / 3.0 - e) * c_star) / (
        0.5 * zeta0_star + nu_gamma_star
        + (5.0 * c_star / 64.0) * (1.0 + 3.0 * c_star / 64.0) * chi * (1.0 - e * e))
    zeta10 = -(1.0 - e) * (p_star - 1.0)
    zeta11 = (5.0 / 32.0) * (1.0 - e * e) * (1.0 + 3.0 * c_star / 64.0) * chi * c_d
    return zeta10, zeta11


def _check_chi_derivative(chi_derivative):
    if chi_derivative not in CHI_DERIVATIVE:
        raise InputError("options.chi_derivative", chi_derivative, "must be 'mfix' or 'log'")


# --------------------------------------------------------------------------------------------
# Public closures
# --------------------------------------------------------------------------------------------

@exact_real_part
def cooling_rate(phi, theta, d, e, g0, *, sonine=True):
    """Zeroth-order collisional cooling rate zeta0 [s^-1] alone (cheap path for homogeneous scenes).

    zeta0 = nu0 zeta0*, nu0 = (96/5)(phi/d) sqrt(theta/pi), zeta0* = (5/12) g0 (1-e^2)(1+3c*/32);
    docs/closures.md §4; MFIX kintheory_mod.f:529-537, 566. Uses the same helper as
    :func:`garzo_dufty_1999`, so ``cooling_rate(...) == garzo_dufty_1999(...).zeta0`` exactly.

    Parameters: phi [-], theta [m^2 s^-2], d [m], e [-], g0 [-]; ``sonine=False`` sets c* = 0.
    The energy sink in the theta equation is (3/2) rho_s phi theta zeta0 [W m^-3] (s1.3).
    """
    # no up-front broadcasting: numpy scalars stay scalars (hundreds of calls per homogeneous run)
    return _zeta0(phi, theta, d, g0, e, _sonine_c_star(e, sonine)) + 0.0 * (phi + theta + d + e + g0)


@closure("kinetic")
@exact_real_part
def garzo_dufty_1999(phi, theta, d, rho_s, e, g0, dg0_dphi, *, chi_derivative="mfix", sonine=True):
    """Garzo-Dufty (1999) monodisperse transport coefficients as in MFIX KT_TYPE='GD_99' (docs/closures.md §4).

    Parameters (SI, numpy-broadcast): phi total solid fraction [-]; theta granular temperature
    [m^2 s^-2]; d particle diameter [m]; rho_s material density [kg m^-3]; e restitution
    coefficient [-] (may vary, e.g. <e_eff>); g0 radial distribution at contact [-]; dg0_dphi its
    derivative d g0/d phi [-].

    Keywords:
      chi_derivative: ``"mfix"`` (default) uses (1 + phi g0') and (1 + (phi/2) g0') in mu_k* exactly
        as MFIX calc_mu_s.f:1024-1030; ``"log"`` replaces g0' by g0'/g0 there (the
        Chapman-Enskog n d/dn form suspected in docs/closures.md §4, UNVERIFIED).
      sonine: ``False`` sets c* = 0 everywhere (no Sonine correction).

    Returns :class:`KineticCoefficients`:
      pressure P = rho_s phi theta p*                       [Pa]          (s1.2; calc_mu_s.f:937-940)
      mu_s = eta0 eta*, mu_b = eta0 gamma*, lambda_s        [Pa s]        (s1.2; calc_mu_s.f:943-982)
      kappa_theta = kappa0 kappa*                           [kg m^-1 s^-1] (s1.2; calc_mu_s.f:987-1020)
      mu_n = (theta kappa0/n) mu*, 0 for phi < 1e-15        [kg m^4 s^-3] (s1.2; calc_mu_s.f:1024-1039)
      zeta0 = nu0 zeta0*                                    [s^-1]        (s1.2; kintheory_mod.f:529-566)
      zeta_U = zeta10 + zeta11                              [-]           (s1.2; kintheory_mod.f:539-558)
      c_star                                                [-]
    with eta0 = (5/16) m sqrt(theta/pi)/d^2, kappa0 = (15/4) eta0, m = rho_s pi d^3/6,
    n = 6 phi/(pi d^3). Heat flux q = -kappa_theta grad(theta) - mu_n grad(n).
    Raises :class:`cohfipy.errors.InputError` for a bad ``chi_derivative``.

    The signature of every ``kinetic`` closure (its keywords come from ``options``).

    Examples
    --------
    Elastic and dilute, the pressure is the ideal gas's, rho_s phi theta, and the shear viscosity
    Chapman's, eta0 = (5/16) m sqrt(theta/pi)/d^2:

    >>> import math
    >>> from cohfipy.closures.kinetic import garzo_dufty_1999
    >>> phi, theta, d, rho_s = 1e-9, 1e-3, 64e-6, 2500.0
    >>> k = garzo_dufty_1999(phi, theta, d, rho_s, 1.0, 1.0, 2.5)
    >>> m = rho_s * math.pi * d**3 / 6
    >>> eta0 = 5 / 16 * m * math.sqrt(theta / math.pi) / d**2
    >>> round(float(k.pressure / (rho_s * phi * theta)), 6), round(float(k.mu_s / eta0), 6)
    (1.0, 1.0)
    """
    _check_chi_derivative(chi_derivative)
    phi, theta, d, rho_s, e, chi, dchi = as_arrays(phi, theta, d, rho_s, e, g0, dg0_dphi)

    c = _sonine_c_star(e, sonine)
    one_e = 1.0 + e
    phichi = phi * chi

    # --- reduced coefficients, docs/closures.md §4 (calc_mu_s.f:937-1033) ---
    p_star = 1.0 + 2.0 * one_e * phichi
    zeta0_star = _zeta0_star(chi, e, c)
    nu_eta_star = chi * (1.0 - 0.25 * (1.0 - e) ** 2) * (1.0 - c / 64.0)
    gamma_star = (128.0 / (5.0 * np.pi)) * phi * phichi * one_e * (1.0 - c / 32.0)
    eta_k_star = (1.0 - 0.4 * one_e * (1.0 - 3.0 * e) * phichi) / (nu_eta_star - 0.5 * zeta0_star)
    eta_star = eta_k_star * (1.0 + 0.8 * phichi * one_e) + 0.6 * gamma_star

    nu_kappa_star = (chi / 3.0) * one_e * (1.0 + (33.0 / 16.0) * (1.0 - e)
                                           + ((19.0 - 3.0 * e) / 1024.0) * c)  # = nu_mu*
    kappa_k_star = (2.0 / 3.0) * (
        1.0 + 0.5 * (1.0 + p_star) * c
        + 0.6 * phichi * one_e ** 2 * (2.0 * e - 1.0 + (0.5 * one_e - 5.0 / (3.0 * one_e)) * c)
    ) / (nu_kappa_star - 2.0 * zeta0_star)
    kappa_star = (kappa_k_star * (1.0 + 1.2 * phichi * one_e)
                  + (256.0 / (25.0 * np.pi)) * phi * phichi * one_e * (1.0 + (7.0 / 32.0) * c))

    # Derivative factor in mu_k*: MFIX uses dchi/dphi; "log" uses dln(chi)/dphi (s1.6(a)).
    dfac = dchi if chi_derivative == "mfix" else dchi / chi
    # The p* term is (1/3) d(phi p*)/dphi, already a true derivative in MFIX; unaffected by the option.
    mu_k_star = 2.0 * (
        (1.0 + phi * dfac) * zeta0_star * kappa_k_star
        + (p_star / 3.0 + (2.0 / 3.0) * phi * one_e * (chi + phi * dchi)) * c
        - 0.8 * phichi * (1.0 + 0.5 * phi * dfac) * one_e
        * (e * (1.0 - e) + 0.25 * (4.0 / 3.0 + e * (1.0 - e)) * c)
    ) / (2.0 * nu_kappa_star - 3.0 * zeta0_star)
    mu_star = mu_k_star * (1.0 + 1.2 * phichi * one_e)

    # --- dimensional closures, docs/closures.md §4 ---
    m = rho_s * np.pi * d ** 3 / 6.0
    eta0 = (5.0 / 16.0) * m * np.sqrt(theta / np.pi) / d ** 2
    kappa0 = 3.75 * eta0
    pressure = rho_s * phi * theta * p_star
    mu_s = eta0 * eta_star
    mu_b = eta0 * gamma_star
    lambda_s = mu_b - (2.0 / 3.0) * mu_s
    kappa_theta = kappa0 * kappa_star
    dilute = real(phi) < _SMALL_PHI
    n = 6.0 * np.where(dilute, 1.0, phi) / (np.pi * d ** 3)
    mu_n = np.where(dilute, 0.0, theta * kappa0 / n * mu_star)

    # --- cooling rate and its div(u) correction, s1.2 lines 101-116 (kintheory_mod.f:529-558) ---
    zeta0 = _zeta0(phi, theta, d, chi, e, c)
    zeta10, zeta11 = _zeta_u_parts(phi, chi, e, c, p_star, zeta0_star)
    zeta_u = zeta10 + zeta11

    return KineticCoefficients(pressure=pressure, mu_s=mu_s, mu_b=mu_b, lambda_s=lambda_s,
                               kappa_theta=kappa_theta, mu_n=mu_n, zeta0=zeta0, zeta_U=zeta_u,
                               c_star=c)


@closure("kinetic")
def garzo_dufty_1999_no_sonine(phi, theta, d, rho_s, e, g0, dg0_dphi, *, chi_derivative="mfix"):
    """Garzo-Dufty (1999) as in MFIX GD_99 with c* = 0 (no Sonine correction); docs/closures.md §4.

    Same parameters, units and return value as :func:`garzo_dufty_1999` with ``sonine=False``.
    At c* = 0 the dissipation is Jenkins-Richman's and the bulk viscosity Lun et al.'s (s1.2-1.3).
    """
    return garzo_dufty_1999(phi, theta, d, rho_s, e, g0, dg0_dphi,
                            chi_derivative=chi_derivative, sonine=False)


# Fast path for scenes that need only the cooling rate (homogeneous ODEs): Physics uses a kinetic
# closure's ``cooling_rate`` attribute when it has one, the full closure otherwise.
garzo_dufty_1999.cooling_rate = cooling_rate
garzo_dufty_1999_no_sonine.cooling_rate = lambda phi, theta, d, e, g0: cooling_rate(phi, theta, d, e, g0, sonine=False)


@exact_real_part
def gas_modified_transport(kin: KineticCoefficients, phi, theta, d, rho_s, g0, beta) -> KineticCoefficients:
    """Drag-reduced viscosity and conductivity that MFIX applies in gas-solid GD_99 runs (SWITCH = 1).

    docs/closures.md §4 (MFIX calc_mu_s.f:963-1017, its non-dilute branch): with eta0 and kappa0 the
    dilute prefactors and beta the total gas-solid drag coefficient [kg m^-3 s^-1],
    mu_star = rho_s phi g0 theta eta0 / (rho_s phi g0 theta + 2 beta eta0/(rho_s phi)) and
    kappa_star = rho_s phi g0 theta kappa0 / (rho_s phi g0 theta + 1.2 beta kappa0/(rho_s phi));
    mu_s and mu_b scale by mu_star/eta0, kappa_theta and mu_n by kappa_star/kappa0. beta -> 0
    returns ``kin`` unchanged. Not in the seed's Eq. 25 (UNVERIFIED for its Fluent runs): off by
    default (option ``mfix_gas_terms``).
    """
    m = rho_s * np.pi * d**3 / 6.0
    eta0 = (5.0 / 16.0) * m * np.sqrt(theta / np.pi) / d**2
    kappa0 = 3.75 * eta0
    dense = rho_s * phi * g0 * theta
    r_mu = dense / (dense + 2.0 * beta * eta0 / (rho_s * phi))
    r_k = dense / (dense + 1.2 * beta * kappa0 / (rho_s * phi))
    mu_s, mu_b = kin.mu_s * r_mu, kin.mu_b * r_mu
    return KineticCoefficients(kin.pressure, mu_s, mu_b, mu_b - (2.0 / 3.0) * mu_s, kin.kappa_theta * r_k,
                               kin.mu_n * r_k, kin.zeta0, kin.zeta_U, kin.c_star)
