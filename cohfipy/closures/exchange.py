"""Gas-solid fluctuation-energy exchange J_gas (kind ``exchange``), option ``energy_exchange``.

Signature ``exchange(beta_1, beta_2, theta) -> J_gas`` with beta_i [kg m^-3 s^-1] and theta
[m^2 s^-2]; J_gas [W m^-3] is subtracted in the granular energy balance (MODEL.md s2).
"""
from __future__ import annotations

import numpy as np

from . import closure


@closure("exchange")
def gidaspow(beta_1, beta_2, theta):
    """Viscous damping J_gas = 3 (beta_1 + beta_2) theta (Gidaspow 1994; MFIX, Fluent) [W m^-3]."""
    return 3.0 * (beta_1 + beta_2) * theta


@closure("exchange")
def none(beta_1, beta_2, theta):
    """No interphase fluctuation exchange: J_gas = 0, seed Eq. 25 exactly as printed."""
    return np.zeros_like(np.asarray(beta_1 + beta_2 + theta, dtype=float))
