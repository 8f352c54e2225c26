"""Singlet-doublet (solid-solid) drag (kind ``solids_drag``).

Every solid-solid drag has the signature
``solids_drag(n_1, n_2, m_1, m_2, sigma_12, g0_12, e, theta, slip) -> K21``:

n_i [m^-3], m_i [kg], sigma_12 contact diameter of a 1-2 pair [m] (the seed uses d_12 = 1.2155 d_1),
g0_12 [-], e restitution (the seed's <e_eff>) [-], theta = T_s/m_1, shared by both species
[m^2 s^-2], slip = |u_1 - u_2| [m s^-1]; returns K21 [kg m^-3 s^-1] of F_drag,2,1 = K21 (u_2 - u_1),
the force per volume on the singlets (seed Eq. 20).

Complex-step safe (cohfipy.differentiable): |u_1 - u_2| keeps the imaginary part, the series
switch of :func:`shifted_maxwellian_h` is decided on Re(a) (``scipy.special.erf`` takes complex
arguments), and complex input returns the real evaluation as real part, exactly.
"""
from __future__ import annotations

import numpy as np
from scipy.special import erf

from ..differentiable import cabs, exact_real_part, float_dtype, real
from . import closure


@exact_real_part
def iddir_arastoopour_general(n_1, n_2, m_1, m_2, sigma_12, g0_12, e, T_1, T_2):
    """Iddir & Arastoopour (2005) K12 for unequal temperatures T_1, T_2 [J] (MFIX drag_ss.f:247-347).

    K12 = (sigma^2/4) mu_12 g0 (1+e) n_1 n_2 (m_1 m_2/(T_1 T_2))^{3/2} sqrt(pi) R2 with IA's A, B, D
    (docs/closures.md §5) [kg m^-3 s^-1].
    """
    m = m_1 + m_2
    mu_12 = m_1 * m_2 / m
    a = (m_1 * T_2 + m_2 * T_1) / (2.0 * T_1 * T_2)
    b = m_1 * m_2 * (T_2 - T_1) / (2.0 * m * T_1 * T_2)
    d = m_1 * m_2 * (m_1 * T_1 + m_2 * T_2) / (2.0 * m**2 * T_1 * T_2)
    r2 = 1.0 / (2.0 * a**1.5 * d**2) + 3.0 * b**2 / (a**2.5 * d**3) + 15.0 * b**4 / (2.0 * a**3.5 * d**4)
    return (sigma_12**2 / 4.0 * mu_12 * g0_12 * (1.0 + e) * n_1 * n_2
            * (m_1 * m_2 / (T_1 * T_2)) ** 1.5 * np.sqrt(np.pi) * r2)


@closure("solids_drag")
@exact_real_part
def iddir_arastoopour(n_1, n_2, m_1, m_2, sigma_12, g0_12, e, theta, slip):
    """Iddir & Arastoopour (2005) at T_1 = T_2 = m_1 theta; seed Eqs. 21-24 corrected (docs/closures.md §5).

    K21 = sqrt(2 pi) (1+e) g0 sigma_12^2 n_1 n_2 sqrt(mu_12 m_1 theta) [kg m^-3 s^-1]; independent of slip.

    The signature of every ``solids_drag`` closure.

    Parameters
    ----------
    n_1, n_2 : array_like
        Number densities of singlets and doublets [m^-3].
    m_1, m_2 : float
        Their masses [kg].
    sigma_12 : float
        Singlet-doublet collision diameter [m].
    g0_12 : array_like
        Their pair distribution at contact [-].
    e : array_like
        Restitution coefficient [-].
    theta : array_like
        Granular temperature [m^2 s^-2].
    slip : array_like
        Doublet minus singlet velocity [m s^-1] (a speed, or vectors along the last axis).

    Returns
    -------
    ndarray
        K21 [kg m^-3 s^-1], the momentum exchanged per unit volume per unit slip; >= 0.

    Examples
    --------
    A collision rate: twice the doublets, twice the exchange; four times theta, twice it.

    >>> from cohfipy.closures.solids_drag import iddir_arastoopour
    >>> m = 1.4e-10
    >>> k = [iddir_arastoopour(1e9, n_2, m, 2 * m, 73e-6, 1.1, 0.97, theta, 0.1)
    ...      for n_2, theta in ((1e8, 1e-4), (2e8, 1e-4), (1e8, 4e-4))]
    >>> round(float(k[1] / k[0]), 12), round(float(k[2] / k[0]), 12)
    (2.0, 2.0)
    """
    mu_12 = m_1 * m_2 / (m_1 + m_2)
    return (np.sqrt(2.0 * np.pi) * (1.0 + e) * g0_12 * sigma_12**2 * n_1 * n_2
            * np.sqrt(mu_12 * m_1 * theta)) + 0.0 * slip


@closure("solids_drag")
@exact_real_part
def syamlal(n_1, n_2, m_1, m_2, sigma_12, g0_12, e, theta, slip, *, c_f=0.0):
    """Syamlal (1987), MFIX default: (1+e)(pi/2 + C_f pi^2/8) mu_12 sigma_12^2 g0 n_1 n_2 |u_1-u_2|.

    [kg m^-3 s^-1] (docs/closures.md §5); with C_f = 0 the zero-temperature (beam) limit of the
    hard-sphere collision integral. ``c_f``: particle friction coefficient [-].
    """
    mu_12 = m_1 * m_2 / (m_1 + m_2)
    return ((1.0 + e) * (np.pi / 2.0 + c_f * np.pi**2 / 8.0) * mu_12 * sigma_12**2 * g0_12
            * n_1 * n_2 * cabs(slip)) + 0.0 * theta


@exact_real_part
def shifted_maxwellian_h(a):
    """H(a) with E[|g| g] = s H(a) w for g ~ N(w, s^2 I), a = |w|/s [-] (docs/closures.md §5).

    Series (8/3) sqrt(2/pi) (1 + a^2/10 - a^4/280) below a = 1e-2 (the closed form cancels there);
    the switch is decided on Re(a).
    """
    a = np.asarray(a, dtype=float_dtype(a))
    small = real(a) < 1e-2
    x = np.where(small, 1.0, a)
    gauss = np.sqrt(2.0 / np.pi) * np.exp(-0.5 * x**2)
    er = erf(x / np.sqrt(2.0))
    closed = gauss + (x + 1.0 / x) * er + (er * (1.0 - 1.0 / x**2) + gauss / x) / x
    series = (8.0 / 3.0) * np.sqrt(2.0 / np.pi) * (1.0 + a**2 / 10.0 - a**4 / 280.0)
    return np.where(small, series, closed)


@closure("solids_drag")
@exact_real_part
def shifted_maxwellian(n_1, n_2, m_1, m_2, sigma_12, g0_12, e, theta, slip):
    """Exact hard-sphere collision integral for shifted Maxwellians at equal T (docs/closures.md §5).

    K = (pi/2)(1+e) mu_12 sigma_12^2 g0 n_1 n_2 s H(|u_1-u_2|/s), s^2 = theta (1 + m_1/m_2)
    [kg m^-3 s^-1]. Tends to 4/3 of Iddir-Arastoopour at small slip and to Syamlal (C_f = 0) at large.
    """
    mu_12 = m_1 * m_2 / (m_1 + m_2)
    s = np.sqrt(theta * (1.0 + m_1 / m_2))
    h = shifted_maxwellian_h.__wrapped__(slip / s)   # (this closure has its own exact_real_part)
    return (np.pi / 2.0) * (1.0 + e) * mu_12 * sigma_12**2 * g0_12 * n_1 * n_2 * s * h
