"""Gas-solid drag laws (kind ``drag``).

Every drag law has the signature ``drag(phi, phi_i, slip, d_i, rho_g, mu_g) -> beta_i``:

phi     total solid volume fraction [-] (phi_1 + phi_2; the laws are evaluated at total phi)
phi_i   volume fraction of the species the drag acts on [-]
slip    magnitude of the slip velocity |u_g - u_i| [m s^-1]
d_i     diameter of the species (volume-equivalent for agglomerates) [m]
rho_g   gas density [kg m^-3];   mu_g  gas viscosity [Pa s]

and returns beta_i [kg m^-3 s^-1], the coefficient of F_drag,g,i = beta_i (u_g - u_i) (seed Eq. 19).
As phi -> 0 and Re -> 0 every law gives Stokes drag 3 pi mu_g d_i (u_g - u_i) per particle.

Complex-step safe (cohfipy.differentiable): |slip| keeps the imaginary part, branch decisions
(Koch-Hill regime and Re_t, Wen-Yu Re < 1000, Gidaspow eps_g < 0.8) are taken on real parts, and
complex input returns the real evaluation as real part, exactly.
"""
from __future__ import annotations

import functools

import numpy as np
from scipy.special import xlogy

from ..differentiable import cabs, exact_real_part, float_dtype, is_complex, maximum, real
from . import closure


def _koch_hill_coefficients(phi):
    """phi-only part of Koch-Hill-Benyahia: (F0, F1, F2, F3, Re_t1, Re_t2) [-] (docs/closures.md §2).

    Coefficients corrected from seed App. A: (135/64) phi ln phi, sqrt(2/phi)/40, 17.89 in F2,
    and F3 for the second "F1" (MFIX drag_gs.f:1201-1318). Complex-step safe: the branches on phi
    are decided on its real part.
    """
    safe = maximum(phi, 1e-300)      # phi = 0: w underflows to 0 and F -> 1 + 3 Re/8
    dense = 10.0 * phi / (1.0 - phi) ** 3
    w = np.exp(-10.0 * (0.4 - phi) / safe)
    root = 1.0 + 3.0 * np.sqrt(0.5 * phi) + (135.0 / 64.0) * xlogy(phi, phi)
    f0 = (1 - w) * (root + 17.14 * phi) / (1 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3) + w * dense
    f2 = (1 - w) * (root + 17.89 * phi) / (1 + 0.681 * phi - 11.03 * phi**2 + 15.41 * phi**3) + w * dense
    x = real(phi)
    packed = x >= 0.4
    f0 = np.where(packed, dense, f0)
    f2 = np.where(packed, dense, f2)
    f1 = np.where(x <= 0.1, np.sqrt(2.0 / safe) / 40.0, 0.11 + 5.1e-4 * np.exp(11.6 * phi))
    f3 = np.where(x < 0.0953, 0.9351 * phi + 0.03667, 0.0673 + 0.212 * phi + 0.0232 / (1 - phi) ** 5)
    re_t1 = (f2 - 1.0) / (3.0 / 8.0 - f3)
    re_t2 = (f3 + np.sqrt(f3**2 - 4.0 * f1 * (f0 - f2))) / (2.0 * f1)
    return f0, f1, f2, f3, re_t1, re_t2


# A homogeneous scene calls the drag law hundreds of times at one phi: remember scalar phi's
# (real ones only: the key float(phi) would drop the imaginary part of a complex step).
_koch_hill_coefficients_scalar = functools.lru_cache(maxsize=256)(_koch_hill_coefficients)
_REAL_SCALARS = frozenset({float, np.float64})


def _koch_hill_F(phi, re):
    """Normalised drag F(phi, Re) of Koch-Hill-Ladd extended by Benyahia et al. (2006).

    ``re`` is the radius-based Reynolds number rho_g eps_g |slip| d / (2 mu_g) (docs/closures.md §2).
    The regime (phi <= 0.01, Re <= Re_t) is decided on the real parts of phi and Re.
    """
    if type(phi) in _REAL_SCALARS:   # the homogeneous scene's call (np.ndim of a float costs 0.7 us)
        scalar = cached = True
    else:
        scalar = np.ndim(phi) == 0
        cached = scalar and not is_complex(phi)
    if cached:   # a real scalar phi: its real coefficients from the cache
        f0, f1, f2, f3, re_t1, re_t2 = _koch_hill_coefficients_scalar(float(phi))
        x_phi = phi
    else:   # arrays, and a complex-step phi (past the cache, whose key float(phi) would drop Im)
        f0, f1, f2, f3, re_t1, re_t2 = _koch_hill_coefficients(np.asarray(phi, dtype=float_dtype(phi)))
        x_phi, re_t1, re_t2 = real(phi), real(re_t1), real(re_t2)
    linear = f2 + f3 * re
    x = real(re)
    if scalar:   # one phi: only its own branch is needed
        if x_phi <= 0.01:
            return np.where(x <= re_t1, 1.0 + 3.0 / 8.0 * re, linear)
        return np.where(x <= re_t2, f0 + f1 * re**2, linear)
    dilute = np.where(x <= re_t1, 1.0 + 3.0 / 8.0 * re, linear)
    moderate = np.where(x <= re_t2, f0 + f1 * re**2, linear)
    return np.where(x_phi <= 0.01, dilute, moderate)


@closure("drag")
@exact_real_part
def koch_hill_benyahia(phi, phi_i, slip, d_i, rho_g, mu_g):
    """Koch-Hill-Ladd drag extended by Benyahia, Syamlal & O'Brien (2006); seed default.

    beta_i = 18 mu_g eps_g^2 phi_i F / d_i^2 [kg m^-3 s^-1] (docs/closures.md §2; seed App. A corrected).
    F is discontinuous in phi at phi = 0.01 (as in MFIX): kept for fidelity. The branch phi <= 0.01
    is decided on Re(phi), so at phi = 0.01 exactly a complex step phi + i h stays on the dilute
    branch and gives its derivative, the one-sided (phi - h) derivative; the jump itself has none.

    This is the signature of every ``drag`` closure (a plugin takes these, in this order).

    Parameters
    ----------
    phi : array_like
        Total solid fraction [-].
    phi_i : array_like
        Fraction of the size the drag acts on [-].
    slip : array_like
        Gas minus particle velocity [m s^-1]: a speed, or velocity vectors along the last axis.
    d_i : array_like
        Diameter of that size [m].
    rho_g, mu_g : float
        Gas density [kg m^-3] and viscosity [Pa s].

    Returns
    -------
    ndarray
        beta_i [kg m^-3 s^-1], the force per unit volume per unit slip; > 0 where phi_i > 0.

    Examples
    --------
    A dilute suspension at a vanishing Reynolds number feels Stokes' drag, 3 pi mu d per particle,
    i.e. 18 mu phi_i / d^2 per unit volume (the dilute branch, phi <= 0.01, has F = 1 + (3/8) Re):

    >>> from cohfipy.closures.drag import koch_hill_benyahia
    >>> mu, d = 1.8e-5, 64e-6
    >>> beta = koch_hill_benyahia(1e-6, 1e-6, 1e-9, d, 1.2, mu)
    >>> round(float(beta / (18 * mu * 1e-6 / d**2)), 4)   # eps_g^2 = 1 - 2e-6
    1.0
    """
    eps_g = 1.0 - phi
    re = rho_g * eps_g * cabs(slip) * d_i / (2.0 * mu_g)
    return 18.0 * mu_g * eps_g**2 * phi_i * _koch_hill_F(phi, re) / d_i**2


#: solid fractions where the law jumps (the dilute branch, phi <= 0.01, ends at a ~10 % step of
#: F): the field scenes keep each cell on the branch it started a time step on (fields.context)
koch_hill_benyahia.phi_jumps = (0.01,)


def _wen_yu(phi, phi_i, slip, d_i, rho_g, mu_g):
    eps_g = 1.0 - phi
    re = eps_g * rho_g * cabs(slip) * d_i / mu_g
    # (3/4) C_d Re = 18 (1 + 0.15 Re^0.687) for Re < 1000, 0.33 Re above
    cd_re = np.where(real(re) < 1000.0, 18.0 * (1.0 + 0.15 * re**0.687), 0.75 * 0.44 * re)
    # (3/4) C_d rho_g eps_g phi_i |slip| / d_i = (3/4) C_d Re mu_g phi_i / d_i^2 (Re carries eps_g)
    return cd_re * mu_g * phi_i * eps_g**-2.65 / d_i**2


@closure("drag")
@exact_real_part
def wen_yu(phi, phi_i, slip, d_i, rho_g, mu_g):
    """Wen & Yu (1966): beta_i = (3/4) C_d rho_g eps_g phi_i |slip| eps_g^-2.65 / d_i [kg m^-3 s^-1].

    Re = eps_g rho_g |slip| d_i / mu_g; C_d from Schiller-Naumann. Written with 24/Re expanded so
    that slip -> 0 stays finite (beta -> 18 mu_g phi_i eps_g^-2.65 / d_i^2). The Re < 1000 switch is
    decided on Re's real part.
    """
    return _wen_yu(phi, phi_i, slip, d_i, rho_g, mu_g)


@closure("drag")
@exact_real_part
def gidaspow(phi, phi_i, slip, d_i, rho_g, mu_g):
    """Gidaspow (1994): Ergun for eps_g < 0.8, Wen-Yu above [kg m^-3 s^-1].

    Ergun per species: 150 phi phi_i mu_g / (eps_g d_i^2) + 1.75 rho_g phi_i |slip| / d_i.
    Note: the Ergun branch does not reduce to Stokes drag; it only applies for phi > 0.2. The switch
    eps_g < 0.8 is decided on eps_g's real part.
    """
    eps_g = 1.0 - phi
    ergun = 150.0 * phi * phi_i * mu_g / (eps_g * d_i**2) + 1.75 * rho_g * phi_i * cabs(slip) / d_i
    return np.where(real(eps_g) < 0.8, ergun, _wen_yu(phi, phi_i, slip, d_i, rho_g, mu_g))
