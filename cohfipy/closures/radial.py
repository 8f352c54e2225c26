"""Radial distribution functions at contact (kind ``radial``).

Every radial closure has the signature ``radial(phi_1, phi_2, d_1, d_2) -> (g0_11, g0_12)``:
the pair radial distribution functions [-] of singlet-singlet and singlet-doublet contacts, given
the species volume fractions [-] and diameters [m] (d_2: the doublets' volume-equivalent
diameter). The monodisperse Garzo-Dufty closures use :func:`carnahan_starling_g0` and
:func:`carnahan_starling_derivative` at total phi (docs/closures.md §3).

All are rational in their arguments, hence complex-step safe; complex input returns the real
evaluation as real part, exactly (cohfipy.differentiable.exact_real_part).
"""
from __future__ import annotations

from ..differentiable import exact_real_part, is_complex
from . import closure


@exact_real_part
def carnahan_starling_g0(phi):
    """Carnahan-Starling g0 = (1 - phi/2)/(1 - phi)^3 [-] at total solid fraction phi (seed Eq. 14)."""
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


@exact_real_part
def carnahan_starling_derivative(phi):
    """d g0 / d phi = (2.5 - phi)/(1 - phi)^4 [-] of the Carnahan-Starling g0 (MFIX rdf_mod.f:475)."""
    return (2.5 - phi) / (1.0 - phi) ** 4


@closure("radial")
@exact_real_part
def carnahan_starling(phi_1, phi_2, d_1, d_2):
    """Carnahan-Starling at total phi for every pair (seed default, seed Eq. 14).

    The signature of every ``radial`` closure.

    Parameters
    ----------
    phi_1, phi_2 : array_like
        Solid fractions of singlets and doublets [-].
    d_1, d_2 : array_like
        Their diameters [m].

    Returns
    -------
    (ndarray, ndarray)
        g0_11 and g0_12, the pair distributions at contact [-] (>= 1).

    Examples
    --------
    g0 = (1 - phi/2)/(1 - phi)^3 at the total phi = 0.1, for both pairs: 0.95/0.729.

    >>> from cohfipy.closures.radial import carnahan_starling
    >>> g11, g12 = carnahan_starling(0.06, 0.04, 64e-6, 81e-6)
    >>> round(float(g11), 6), float(g11) == float(g12), round(0.95 / 0.729, 6)
    (1.303155, True, 1.303155)
    """
    g0 = carnahan_starling_g0.__wrapped__(phi_1 + phi_2)   # (this closure has its own exact_real_part)
    if is_complex(d_1, d_2):   # independent of the diameters: a complex step in them gives 0 + 0i
        g0 = g0 + 0j
    return g0, g0


def _mansoori_pair(phi, xi, di, dj):
    """Mansoori et al. (1971)/BMCSL g0_ij with xi = sum phi_k/d_k [m^-1] (MFIX rdf_mod.f:376-401)."""
    h = di * dj / (di + dj)
    eps = 1.0 - phi
    return 1.0 / eps + 3.0 * h * xi / eps**2 + 2.0 * (h * xi) ** 2 / eps**3


@closure("radial")
@exact_real_part
def mansoori(phi_1, phi_2, d_1, d_2):
    """Mansoori et al. (1971) / BMCSL polydisperse pair g0; equals Carnahan-Starling for one size."""
    phi = phi_1 + phi_2
    xi = phi_1 / d_1 + phi_2 / d_2
    return _mansoori_pair(phi, xi, d_1, d_1), _mansoori_pair(phi, xi, d_1, d_2)


@closure("radial")
@exact_real_part
def lebowitz(phi_1, phi_2, d_1, d_2):
    """Lebowitz (1964) pair g0 = 1/eps_g + 3 xi d_i d_j / (eps_g^2 (d_i + d_j)) (MFIX rdf_mod.f:338)."""
    eps = 1.0 - (phi_1 + phi_2)
    xi = phi_1 / d_1 + phi_2 / d_2

    def pair(di, dj):
        return 1.0 / eps + 3.0 * xi * di * dj / (eps**2 * (di + dj))

    return pair(d_1, d_1), pair(d_1, d_2)
