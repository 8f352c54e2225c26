"""Gas-solid fluctuation-energy exchange J_gas (kind ``exchange``), option ``energy_exchange``.

Signature ``exchange(beta_1, beta_2, theta) -> J_gas`` with beta_i [kg m^-3 s^-1] and theta
[m^2 s^-2]; J_gas [W m^-3] is subtracted in the granular energy balance (docs/model.md §3.3).
Complex-step safe; complex input returns the real evaluation as real part, exactly.
"""
from __future__ import annotations

import numpy as np

from ..differentiable import exact_real_part, float_dtype
from . import closure


@closure("exchange")
@exact_real_part
def gidaspow(beta_1, beta_2, theta):
    """Viscous damping J_gas = 3 (beta_1 + beta_2) theta (Gidaspow 1994; MFIX, Fluent) [W m^-3].

    The signature of every ``exchange`` closure.

    Parameters
    ----------
    beta_1, beta_2 : array_like
        Gas drag coefficients of singlets and doublets [kg m^-3 s^-1].
    theta : array_like
        Granular temperature [m^2 s^-2].

    Returns
    -------
    ndarray
        J_gas [W m^-3], the fluctuation energy the gas takes from the particles (>= 0).

    Examples
    --------
    >>> from cohfipy.closures.exchange import gidaspow
    >>> round(float(gidaspow(100.0, 20.0, 1e-4)), 12)   # 3 x 120 kg m^-3 s^-1 x 1e-4 m^2 s^-2
    0.036
    """
    return 3.0 * (beta_1 + beta_2) * theta


@closure("exchange")
@exact_real_part
def none(beta_1, beta_2, theta):
    """No interphase fluctuation exchange: J_gas = 0, seed Eq. 25 exactly as printed."""
    total = beta_1 + beta_2 + theta
    return np.zeros_like(total, dtype=float_dtype(total))


@exact_real_part
def koch_sangani_slip_source(phi_i, slip_i, d_i, g0, mu_g, rho_s, theta):
    """Granular-energy production by gas-particle slip, Koch & Sangani (1999), as MFIX GD_99 has it.

    S = K_slip / sqrt(theta) [W m^-3], K_slip = 81 phi_i (mu_g |u_g - u_i|)^2 / (g0 d_i^3 rho_s sqrt(pi))
    [kg s^-4] (docs/closures.md §7, MFIX source_granular_energy.f:785-797; the unit kg s^-4 is what
    makes S a W m^-3).
    phi_i [-], slip_i [m s^-1], d_i [m], g0 [-], mu_g [Pa s], rho_s [kg m^-3], theta [m^2 s^-2].
    For two species cohfipy sums this over singlets and doublets (each with its own phi_i, d_i and
    slip); for one species it is MFIX's term exactly. Off by default (option ``mfix_gas_terms``).
    """
    k_slip = 81.0 * phi_i * (mu_g * slip_i) ** 2 / (g0 * d_i**3 * rho_s * np.sqrt(np.pi))
    return k_slip / np.sqrt(theta)
