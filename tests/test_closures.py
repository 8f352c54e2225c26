"""Verification of the closure library (cohfipy/closures, docs/closures.md §2-§6).

Reference values come from limits, identities, independent transcriptions of the formulas in
docs/closures.md / MFIX, numerical quadrature and Monte Carlo sampling, never from the code under test.
The Garzo-Dufty kinetic closures are verified in tests/test_kinetic.py; here they only enter the
registry-wide unit-scaling and vectorisation checks.

Tolerances are relative (``rtol`` with ``atol=0``) unless a printed value is compared to its last
printed digit. "Round-off" comparisons of algebraically identical expressions use ROUND_OFF = 1e-13:
a few hundred ulp, enough for ~10-50 flops (including pow/exp/erf, each good to ~1 ulp) in a
different association order.
"""
import dataclasses
import math

import numpy as np
import pytest
from scipy import integrate

from cohfipy import closures as registry
from cohfipy.closures import cohesion, drag, exchange, radial, solids_drag
from cohfipy.errors import InputError

ROUND_OFF = 1e-13

D1 = 64e-6                 # singlet diameter [m] (seed Table 3)
D2 = 2 ** (1 / 3) * D1     # volume-equivalent doublet diameter [m]
D12 = 1.2155 * D1          # singlet-doublet collision diameter [m] (seed Table 2)
RHO_S = 2500.0             # particle density [kg m^-3]
RHO_G = 0.97               # gas density [kg m^-3]
MU_G = 1.8335e-5           # gas viscosity [Pa s]
M1 = RHO_S * math.pi * D1**3 / 6   # singlet mass [kg]
M2 = 2 * M1


def assert_rel(actual, desired, rtol):
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=0)


def assert_printed(value, printed):
    """``value`` rounds to the decimal string ``printed`` (tolerance: half a unit of its last digit)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    assert abs(value - float(printed)) <= 0.5 * 10.0 ** (-decimals) * (1 + 1e-9), (value, printed)


# ------------------------------------------------------------------ drag laws under test

from conftest import BEETSTRA_FILE  # noqa: E402,F401
from conftest import closure_outputs  # noqa: E402
from conftest import example_beetstra as _example_beetstra  # noqa: E402


# every registered drag law (a newly registered one is picked up automatically) plus the example
# plugin, unless it is installed and therefore registered already
DRAG_LAWS = {name: registry.get("drag", name) for name in registry.available("drag")}
DRAG_LAWS.setdefault("beetstra", _example_beetstra())


def khb(phi, phi_i, slip, d_i=D1, rho_g=RHO_G, mu_g=MU_G):
    return drag.koch_hill_benyahia(phi, phi_i, slip, d_i, rho_g, mu_g)


def khb_F(phi, re, d_i=D1):
    """F of Koch-Hill-Benyahia from the public beta at radius-based Re = rho eps |slip| d/(2 mu)."""
    eps = 1 - phi
    slip = re * 2 * MU_G / (RHO_G * eps * d_i)
    return khb(phi, phi, slip, d_i) * d_i**2 / (18 * MU_G * eps**2 * phi)


def khb_coefficients(phi):
    """F0, F1, F2, F3, Re_t1, Re_t2 transcribed from docs/closures.md §2 (scalar, math module)."""
    dense = 10 * phi / (1 - phi) ** 3
    if phi >= 0.4:
        f0 = f2 = dense
    else:
        w = math.exp(-10 * (0.4 - phi) / phi)
        common = 1 + 3 * math.sqrt(phi / 2) + (135 / 64) * phi * math.log(phi)
        f0 = (1 - w) * (common + 17.14 * phi) / (1 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3) + w * dense
        f2 = (1 - w) * (common + 17.89 * phi) / (1 + 0.681 * phi - 11.03 * phi**2 + 15.41 * phi**3) + w * dense
    f1 = math.sqrt(2 / phi) / 40 if phi <= 0.1 else 0.11 + 5.1e-4 * math.exp(11.6 * phi)
    f3 = 0.9351 * phi + 0.03667 if phi < 0.0953 else 0.0673 + 0.212 * phi + 0.0232 / (1 - phi) ** 5
    re_t1 = (f2 - 1) / (3 / 8 - f3)
    re_t2 = (f3 + math.sqrt(f3**2 - 4 * f1 * (f0 - f2))) / (2 * f1)
    return f0, f1, f2, f3, re_t1, re_t2


def khb_F_reference(phi, re):
    f0, f1, f2, f3, re_t1, re_t2 = khb_coefficients(phi)
    if phi <= 0.01:
        return 1 + 3 * re / 8 if re <= re_t1 else f2 + f3 * re
    return f0 + f1 * re**2 if re <= re_t2 else f2 + f3 * re


# ------------------------------------------------------------------ s3: every drag law

@pytest.mark.parametrize("d_i", [D1, D2], ids=["d1", "d2"])
@pytest.mark.parametrize("share", [1.0, 0.3], ids=["phi_i=phi", "phi_i=0.3phi"])
@pytest.mark.parametrize("name", sorted(DRAG_LAWS))
def test_drag_stokes_limit(name, share, d_i):
    # phi -> 0, Re -> 0: force per particle beta_i V_p/phi_i -> 3 pi mu_g d_i (Stokes).
    # phi = 1e-14 and slip = 1e-10 m/s (Re ~ 4e-10): the slowest corrections of the laws are
    # O(sqrt(phi)) (Beetstra: 1.5 sqrt(phi) = 1.5e-7) and O(Re^0.687) (Wen-Yu: 5e-8), so 1e-6 is safe;
    # a law that misses the limit (a wrong prefactor, eps_g power or d) fails by O(1).
    law = DRAG_LAWS[name]
    phi, slip = 1e-14, 1e-10
    beta = law(phi, share * phi, slip, d_i, RHO_G, MU_G)
    per_particle = beta * (math.pi * d_i**3 / 6) / (share * phi)
    assert_rel(per_particle, 3 * math.pi * MU_G * d_i, 1e-6)


@pytest.mark.parametrize("name", sorted(DRAG_LAWS))
def test_drag_is_linear_in_phi_i_and_even_in_slip(name):
    # beta_i is per-species: proportional to phi_i at fixed total phi, and depends on |slip| only
    law = DRAG_LAWS[name]
    phi = np.array([0.005, 0.02, 0.1, 0.3])
    b1 = law(phi, 0.9 * phi, 0.3, D1, RHO_G, MU_G)
    b2 = law(phi, 0.1 * phi, 0.3, D1, RHO_G, MU_G)
    assert_rel(b1 / b2, 9.0, ROUND_OFF)
    assert_rel(law(phi, phi, -0.3, D1, RHO_G, MU_G), law(phi, phi, 0.3, D1, RHO_G, MU_G), ROUND_OFF)


def test_khb_matches_transcription_of_closures_md():
    # independent scalar transcription of docs/closures.md §2 over all branches (phi <= 0.01, moderate,
    # phi > 0.1 for F1, phi >= 0.0953 for F3, dense phi >= 0.4) and Re on both sides of Re_t.
    for phi in (0.001, 0.005, 0.01, 0.0101, 0.03, 0.0953, 0.1, 0.15, 0.3, 0.39, 0.4, 0.5):
        re_t = khb_coefficients(phi)[4 if phi <= 0.01 else 5]
        for re in (1e-3, 0.3 * re_t, 0.9 * re_t, 1.1 * re_t, 3 * re_t, 50.0, 400.0):
            assert_rel(khb_F(phi, re), khb_F_reference(phi, re), ROUND_OFF)


@pytest.mark.parametrize("phi", [0.001, 0.005, 0.01])
def test_khb_continuous_at_re_t1(phi):
    # phi <= 0.01: F = 1 + 3Re/8 below Re_t1 and F2 + F3 Re above; Re_t1 solves their equality.
    # At Re_t1 (1 -+ 1e-9) the smooth change of F is ~ 1e-9 F; a jump would be O(F2 - 1) >= 1e-2.
    re_t1 = khb_coefficients(phi)[4]
    f0, f1, f2, f3 = khb_coefficients(phi)[:4]
    below, above = khb_F(phi, re_t1 * (1 - 1e-9)), khb_F(phi, re_t1 * (1 + 1e-9))
    assert_rel(below, 1 + 3 * re_t1 * (1 - 1e-9) / 8, ROUND_OFF)   # low-Re branch below
    assert_rel(above, f2 + f3 * re_t1 * (1 + 1e-9), ROUND_OFF)     # linear branch above
    assert_rel(above, below, 1e-8)


@pytest.mark.parametrize("phi", [0.0101, 0.02, 0.05, 0.1, 0.2, 0.3, 0.45])
def test_khb_continuous_at_re_t2(phi):
    # phi > 0.01: F = F0 + F1 Re^2 below Re_t2, F2 + F3 Re above; same 1e-9 offsets as above
    f0, f1, f2, f3, _, re_t2 = khb_coefficients(phi)
    below, above = khb_F(phi, re_t2 * (1 - 1e-9)), khb_F(phi, re_t2 * (1 + 1e-9))
    assert_rel(below, f0 + f1 * (re_t2 * (1 - 1e-9)) ** 2, ROUND_OFF)
    assert_rel(above, f2 + f3 * re_t2 * (1 + 1e-9), ROUND_OFF)
    assert_rel(above, below, 1e-8)


def test_khb_documented_jump_at_phi_001():
    # docs/closures.md §2: singlet at 0.3 m/s slip (Re ~ 0.50): F goes 1.1886 -> 1.3117 (+10 %) between
    # phi = 0.0100 and 0.0101. Compared to the printed digits.
    re = RHO_G * (1 - 0.01) * 0.3 * D1 / (2 * MU_G)
    assert_printed(re, "0.50")
    f_at, f_after = [khb(phi, phi, 0.3) * D1**2 / (18 * MU_G * (1 - phi) ** 2 * phi) for phi in (0.01, 0.0101)]
    assert_printed(f_at, "1.1886")
    assert_printed(f_after, "1.3117")
    assert 0.09 < f_after / f_at - 1 < 0.11   # "~ +10 %"


@pytest.mark.parametrize("phi", [0.4, 0.45, 0.55])
def test_khb_dense_branch(phi):
    # phi >= 0.4: F0 = F2 = 10 phi/(1-phi)^3, so Re_t2 = F3/F1 and F = dense + F1 Re^2 (Re <= Re_t2),
    # dense + F3 Re above (both written out here independently of khb_coefficients).
    dense = 10 * phi / (1 - phi) ** 3
    f1 = 0.11 + 5.1e-4 * math.exp(11.6 * phi)
    f3 = 0.0673 + 0.212 * phi + 0.0232 / (1 - phi) ** 5
    re_t2 = f3 / f1
    assert_rel(khb_F(phi, 0.5 * re_t2), dense + f1 * (0.5 * re_t2) ** 2, ROUND_OFF)
    assert_rel(khb_F(phi, 2.0 * re_t2), dense + f3 * 2.0 * re_t2, ROUND_OFF)
    assert_rel(khb_F(phi, 1e-6), dense, 1e-10)   # F1 Re^2 ~ 1e-13 of dense


@pytest.mark.parametrize("re", [0.1, 1.0, 10.0])
def test_khb_continuous_in_phi_at_04(re):
    # the blending weight w = exp(-10(0.4-phi)/phi) is 1 at phi = 0.4, so F is continuous there;
    # dF/dphi ~ 1e2..1e3 at phi = 0.4, so a 1e-10 step changes F by < 1e-7 relative
    assert_rel(khb_F(0.4 * (1 - 1e-10), re), khb_F(0.4, re), 1e-7)


@pytest.mark.parametrize("name", ["wen_yu", "gidaspow"])
def test_wen_yu_hand_computation(name):
    # One state by hand (Gidaspow uses Wen-Yu for eps_g >= 0.8): phi = phi_i = 0.1, slip 0.3 m/s,
    # d = 64 um, rho_g = 0.97 kg/m^3, mu_g = 1.8335e-5 Pa s.
    #   eps_g = 0.9;  Re = eps_g rho_g |slip| d / mu_g = 0.9*0.97*0.3*64e-6/1.8335e-5 = 0.9141859831
    #   Schiller-Naumann: Re^0.687 = 0.9402227199, C_d = (24/Re)(1 + 0.15 Re^0.687) = 29.95539452
    #   force per particle: drag on a sphere C_d (pi d^2/4)(rho_g eps_g/2) slip^2 (gas density per
    #   mixture volume, MFIX's ROP_g) times Wen & Yu's eps_g^-2.65 = 1.322078827:
    #   F_p = 29.95539452 * 3.216990877e-9 m^2 * 0.4365 kg/m^3 * 0.09 m^2/s^2 * 1.322078827 = 5.005056456e-9 N
    #   beta = F_p phi_i / (V_p |slip|), V_p = pi d^3/6 = 1.372582774e-13 m^3:  beta = 12154.83819 kg m^-3 s^-1
    phi, slip, eps = 0.1, 0.3, 0.9
    re = eps * RHO_G * slip * D1 / MU_G
    assert_printed(re, "0.9141859831")
    assert_printed(re**0.687, "0.9402227199")
    c_d = 24 / re * (1 + 0.15 * re**0.687)
    assert_printed(c_d, "29.95539452")
    area, v_p = math.pi * D1**2 / 4, math.pi * D1**3 / 6
    assert_rel(area, 3.216990877e-9, 1e-9)
    assert_rel(v_p, 1.372582774e-13, 1e-9)
    assert_printed(eps**-2.65, "1.322078827")
    f_p = c_d * area * (RHO_G * eps / 2) * slip**2 * eps**-2.65
    assert_rel(f_p, 5.005056456e-9, 1e-9)
    assert_rel(f_p * phi / (v_p * slip), 12154.83819, 1e-9)
    beta = DRAG_LAWS[name](phi, phi, slip, D1, RHO_G, MU_G)
    assert_rel(beta, 12154.83819, 1e-9)   # the closure against the hand value (10 digits)


@pytest.mark.parametrize("name", ["wen_yu", "gidaspow"])
def test_wen_yu_newton_and_stokes_limits(name):
    law = DRAG_LAWS[name]
    phi, eps, d = 0.1, 0.9, 1e-3
    # Newton regime: Re = 0.9*0.97*30*1e-3/1.8335e-5 = 1428 > 1000, C_d = 0.44 (Wen & Yu 1966):
    # C_d recovered from beta = (3/4) C_d rho_g eps_g phi_i |slip| eps_g^-2.65 / d, and the force
    # is quadratic in slip (beta proportional to |slip|)
    slip = 30.0
    assert eps * RHO_G * slip * d / MU_G > 1000
    beta = law(phi, phi, slip, d, RHO_G, MU_G)
    assert_rel(beta * d / (0.75 * RHO_G * eps * phi * slip * eps**-2.65), 0.44, ROUND_OFF)
    assert_rel(law(phi, phi, 2 * slip, d, RHO_G, MU_G) / beta, 2.0, ROUND_OFF)
    # at Re = 1000 Schiller-Naumann gives 0.4383, 0.4 % below the plateau (the switch's small jump)
    slip_1000 = 1000 * MU_G / (eps * RHO_G * d)
    jump = law(phi, phi, slip_1000 * (1 + 1e-9), d, RHO_G, MU_G) / law(phi, phi, slip_1000 * (1 - 1e-9), d, RHO_G, MU_G)
    assert_rel(jump, 0.44 / (0.024 * (1 + 0.15 * 1000**0.687)), 1e-8)
    assert 1.0 < jump < 1.005
    # Stokes regime: Re = 3e-9, C_d = 24/Re: beta -> 18 mu_g phi_i eps_g^-2.65 / d^2 (force per particle
    # 3 pi mu_g d |slip| eps_g^-1.65); the correction 0.15 Re^0.687 ~ 2e-7
    slip = 1e-9
    assert_rel(law(phi, phi, slip, D1, RHO_G, MU_G), 18 * MU_G * phi * eps**-2.65 / D1**2, 1e-6)


def test_gidaspow_ergun_branch():
    # eps_g < 0.8: Ergun per species, 150 phi phi_i mu/(eps d^2) + 1.75 rho phi_i |slip|/d (MFIX DRAG_GIDASPOW)
    phi, phi_i, slip = 0.3, 0.2, 0.4
    ergun = 150 * phi * phi_i * MU_G / ((1 - phi) * D1**2) + 1.75 * RHO_G * phi_i * slip / D1
    assert_rel(drag.gidaspow(phi, phi_i, slip, D1, RHO_G, MU_G), ergun, ROUND_OFF)


def test_beetstra_example_matches_published_form():
    # Beetstra et al. (2007) written out directly (with Re^-0.343 and Re^-(1+4phi)/2, fine at Re > 0);
    # the plugin rearranges the inertial term, so this is a round-off comparison
    beetstra = DRAG_LAWS["beetstra"]
    for phi in (0.001, 0.01, 0.1, 0.3, 0.5):
        for slip in (1e-3, 0.3, 3.0):
            eps = 1 - phi
            re = RHO_G * eps * slip * D1 / MU_G
            f = (10 * phi / eps**2 + eps**2 * (1 + 1.5 * math.sqrt(phi))
                 + 0.413 * re / (24 * eps**2) * (1 / eps + 3 * phi * eps + 8.4 * re**-0.343)
                 / (1 + 10 ** (3 * phi) * re ** (-(1 + 4 * phi) / 2)))
            assert_rel(beetstra(phi, phi, slip, D1, RHO_G, MU_G), 18 * MU_G * eps**2 * phi * f / D1**2,
                       ROUND_OFF)
    assert beetstra(0.01, 0.01, 0.0, D1, RHO_G, MU_G) > 0   # finite, positive at zero slip


# ------------------------------------------------------------------ s4: radial distribution

PHIS = np.array([1e-4, 0.01, 0.1, 0.3, 0.5])


def test_carnahan_starling_derivative_by_finite_differences():
    # central differences, h = 1e-6: truncation h^2 g'''/6 <= 1e-12 * 2e3 / 6 and round-off
    # eps g/h ~ 2e-16*8/1e-6 ~ 2e-9 relative to g' >= 2.5: 1e-7 is a safe bound
    h = 1e-6
    fd = (radial.carnahan_starling_g0(PHIS + h) - radial.carnahan_starling_g0(PHIS - h)) / (2 * h)
    assert_rel(radial.carnahan_starling_derivative(PHIS), fd, 1e-7)
    assert_rel(radial.carnahan_starling_g0(PHIS), (1 - PHIS / 2) / (1 - PHIS) ** 3, ROUND_OFF)


def test_carnahan_starling_closure_gives_one_g0_at_total_phi():
    g11, g12 = radial.carnahan_starling(0.7 * PHIS, 0.3 * PHIS, D1, D2)
    cs = (1 - PHIS / 2) / (1 - PHIS) ** 3
    assert_rel(g11, cs, ROUND_OFF)
    assert_rel(g12, cs, ROUND_OFF)


def test_mansoori_reduces_to_carnahan_starling_for_one_size():
    cs = (1 - PHIS / 2) / (1 - PHIS) ** 3
    g11, _ = radial.mansoori(PHIS, 0.0 * PHIS, D1, D2)          # no doublets: singlet pair = CS(phi_1)
    assert_rel(g11, cs, ROUND_OFF)
    g11, g12 = radial.mansoori(0.6 * PHIS, 0.4 * PHIS, D1, D1)  # equal sizes: every pair = CS(phi)
    assert_rel(g11, cs, ROUND_OFF)
    assert_rel(g12, cs, ROUND_OFF)


def test_mansoori_unequal_pair_is_above_like_pair():
    # a larger partner sees a more crowded contact shell: g0_12 > g0_11 for d_2 > d_1 (h_12 > h_11)
    g11, g12 = radial.mansoori(0.9 * PHIS, 0.1 * PHIS, D1, D2)
    assert np.all(g12 > g11)


def test_lebowitz_reduces_to_its_one_size_form():
    # one size: 1/eps + 3 (phi/d) d^2/(2d eps^2) = (1 + phi/2)/(1 - phi)^2 (Percus-Yevick contact value)
    one_size = (1 + PHIS / 2) / (1 - PHIS) ** 2
    g11, _ = radial.lebowitz(PHIS, 0.0 * PHIS, D1, D2)
    assert_rel(g11, one_size, ROUND_OFF)
    g11, g12 = radial.lebowitz(0.6 * PHIS, 0.4 * PHIS, D1, D1)
    assert_rel(g11, one_size, ROUND_OFF)
    assert_rel(g12, one_size, ROUND_OFF)


# ------------------------------------------------------------------ s5: cohesion

def e_eff_literal(z, e_int=0.97, theta=1e-4):
    """<e_eff> by quadrature of seed Eqs. 7-9 and 15 as printed (e_s -> e_int, docs/closures.md §6).

    Eq. 7:  e_eff(v) = H(v - v_a) (e_int^2 + (e_int^2 - 1) D_well/(4 m_1 v^2))^(1/2)
    Eq. 15: D_well = 4 m_1 v_a^2 e_int^2/(1 - e_int^2)
    Eq. 8:  f(v) = v/(T_s 6/(m_1 dof_1)) exp(-v^2/(2 T_s 6/(m_1 dof_1))), T_s = m_1 theta, dof_1 = 3
    Eq. 9:  <e_eff> = int_{v_a}^inf e_eff f dv / int_{v_a}^inf f dv
    with v_a = sqrt(8 theta z). f is multiplied by the constant exp(v_a^2/(2 var)) in both integrals
    (it cancels in Eq. 9), which keeps them representable for v_a^2/(2 var) = 4z up to 4e3.
    """
    v_a = math.sqrt(8 * theta * z)
    t_s, dof_1 = M1 * theta, 3
    var = t_s * 6 / (M1 * dof_1)
    d_well = 4 * M1 * v_a**2 * e_int**2 / (1 - e_int**2)

    def e_eff(v):
        if v <= v_a:
            return 0.0
        return math.sqrt(max(e_int**2 + (e_int**2 - 1) * d_well / (4 * M1 * v**2), 0.0))  # max: round-off at v_a

    def f(v):
        return v / var * math.exp(-(v * v - v_a * v_a) / (2 * var))

    v_max = math.sqrt(v_a**2 + 160 * var)   # tail beyond: exp(-80) ~ 1e-35 of the integrals
    opts = dict(epsabs=0, epsrel=1e-13, limit=500)
    num = integrate.quad(lambda v: e_eff(v) * f(v), v_a, v_max, **opts)[0]
    den = integrate.quad(f, v_a, v_max, **opts)[0]
    return num / den


@pytest.mark.parametrize("z", np.logspace(-4, 3, 15))
def test_e_eff_mean_closed_form_against_literal_quadrature(z):
    # quad reaches ~1e-15 here (checked: errors < 4e-13 even at z = 1e3, where Eq. 7 cancels to
    # ~1e-3 of e_int^2 near v_a); 1e-10 leaves room for that and for kve's ~1e-15
    theta = 1e-4
    v_a = math.sqrt(8 * theta * z)
    assert_rel(cohesion.e_eff_mean(theta, v_a, 0.97), e_eff_literal(z, 0.97, theta), 1e-10)


def test_e_eff_mean_small_z_limit():
    # z -> 0: <e_eff> -> e_int; the leading correction is z (ln(z/2) + gamma + 1) (from the series of
    # z K1 and z K0), so the deviation must be below 2 z |ln z| and exact at v_a = 0
    assert cohesion.e_eff_mean(1e-4, 0.0, 0.97) == 0.97
    for z in (1e-6, 1e-8, 1e-10):
        dev = abs(cohesion.e_eff_mean(1.0, math.sqrt(8 * z), 1.0) - 1)
        assert 0 < dev < 2 * z * abs(math.log(z))


def test_e_eff_mean_below_small_z_switch():
    # z = 5e-13 < 1e-12: reference 1 + z (ln(z/2) + gamma + 1) (next term O(z^2 ln z) ~ 1e-23);
    # 1e-13 relative is 100x the round-off of kve at this z
    z = 5e-13
    reference = 1 + z * (math.log(z / 2) + np.euler_gamma + 1)
    assert_rel(cohesion.e_eff_mean(1.0, math.sqrt(8 * z), 1.0), reference, 1e-13)


@pytest.mark.parametrize("z", [1e2, 1e3, 1e4])
def test_e_eff_mean_large_z_limit(z):
    # z -> inf: <e_eff> -> e_int sqrt(pi/(8z)) (1 - 3/(8z) + c/z^2), c ~ 0.35 (Hankel expansions of
    # e^z K_nu); the closed form's cancellation K1 - K0 costs ~ eps 2z <= 4e-12, far below 0.5/z^2
    ratio = cohesion.e_eff_mean(1.0, math.sqrt(8 * z), 0.9) / (0.9 * math.sqrt(math.pi / (8 * z)))
    assert abs(ratio - (1 - 3 / (8 * z))) < 0.5 / z**2


def test_e_eff_mean_beyond_kve_range():
    # scipy's kve returns NaN for z > ~1.07e9 (theta ~ 1e-15 at v_a = 0.34 cm/s, reached by a dilute
    # homogeneous run): <e_eff> must stay finite and follow e_int sqrt(pi/(8z)) (1 - 3/(8z)), whose
    # next term 45/(128 z^2) < 4e-19 here; the closed form just below the limit agrees to its own
    # cancellation error eps 2z ~ 5e-7
    for z in (2e9, 1e12, 1e20):
        v_a = math.sqrt(8 * 1e-15 * z)
        assert_rel(cohesion.e_eff_mean(1e-15, v_a, 0.97), 0.97 * math.sqrt(math.pi / (8 * z)) * (1 - 3 / (8 * z)),
                   1e-15)
    z = np.array([1.0e9, 1.05e9, 1.1e9, 5e9])
    e = cohesion.e_eff_mean(1e-15, np.sqrt(8e-15 * z), 0.97)
    assert np.all(np.isfinite(e))
    assert_rel(e, 0.97 * np.sqrt(np.pi / (8 * z)), 1e-6)


def test_e_eff_mean_is_continuous_where_it_switches_to_the_expansion():
    """Either side of the switch to the large-z expansion (z = 2e5) the two forms agree to the
    closed form's cancellation error (eps 2z ~ 1e-10), and the real path's Bessel functions (Cephes
    k0e/k1e) equal the complex path's (AMOS kve) to round-off and that cancellation."""
    switch = cohesion._LARGE_Z
    below = cohesion.e_eff_mean(1.0, math.sqrt(8 * switch * (1 - 1e-12)), 1.0)
    above = cohesion.e_eff_mean(1.0, math.sqrt(8 * switch * (1 + 1e-12)), 1.0)
    assert_rel(below, above, 1e-9)
    for z in (1e-3, 0.7, 30.0, 5e3, 1e5):
        cephes, amos = cohesion._k1e_minus_k0e(np.float64(z)), cohesion._k1e_minus_k0e(np.complex128(z))
        assert_rel(amos.real, cephes, 1e-13 * max(1.0, 2 * z))   # both cancel to ~eps 2z at large z


def test_e_eff_mean_decreases_with_cohesion():
    z = np.logspace(-3, 2, 30)
    e = cohesion.e_eff_mean(1e-4, np.sqrt(8e-4 * z), 0.97)
    assert np.all(np.diff(e) < 0) and np.all(e < 0.97) and np.all(e > 0)


def _monte_carlo_impacts(rng, var_1, var_2, samples):
    """Normal impact speeds of colliding Maxwellian pairs, by rejection sampling.

    Each particle's velocity is N(0, var_i I) per component; the pair approaches along a random
    contact normal k (uniform on the sphere) with normal speed v_n = -(v_1 - v_2).k, and collides at
    a rate proportional to v_n > 0 (flux weighting): accept with probability v_n / v_cap.
    """
    g = (rng.normal(0, math.sqrt(var_1), (samples, 3)) - rng.normal(0, math.sqrt(var_2), (samples, 3)))
    k = rng.normal(size=(samples, 3))
    k /= np.linalg.norm(k, axis=1)[:, None]
    v_n = -np.einsum("ij,ij->i", g, k)
    v_cap = 7 * math.sqrt(var_1 + var_2)
    assert v_n.max() < v_cap       # P(v_n > 7 sigma) ~ 1e-11 per sample: the cap biases nothing
    return v_n[rng.random(samples) < np.clip(v_n, 0, None) / v_cap]


@pytest.fixture(scope="module")
def impacts():
    rng = np.random.default_rng(20240611)   # fixed seed: deterministic test
    theta = 1e-4
    # singlet variance theta, doublet (3/10) theta per component (docs/closures.md §6)
    return theta, (_monte_carlo_impacts(rng, theta, theta, 800_000),
                   _monte_carlo_impacts(rng, theta, 0.3 * theta, 800_000))


@pytest.mark.parametrize("x", [0.5, 1.5, 3.0])
def test_success_factors_against_monte_carlo(impacts, x):
    # S_agg = fraction of 1-1 impacts below v_a; S_brk = fraction of 1-2 impacts above v_b = 1.502 v_a.
    # ~46000 accepted impacts each; tolerance 4 binomial standard errors (a miss by chance has
    # probability 6e-5; the seed is fixed). Using sigma2_12 = 2 theta instead of 1.3 theta, or
    # sigma2_11 = theta, would shift the fractions by 10-60 standard errors.
    theta, (v11, v12) = impacts
    v_a = x * math.sqrt(theta)
    v_b = 1.502 * v_a
    for sampled, closed in ((v11 < v_a, cohesion.s_agg(theta, v_a)), (v12 > v_b, cohesion.s_brk(theta, v_b))):
        p = sampled.mean()
        se = math.sqrt(p * (1 - p) / sampled.size)
        assert abs(closed - p) < 4 * se + 1 / sampled.size, (closed, p, se)


def test_success_factors_closed_forms_and_limits():
    theta, v_a = 2e-5, 0.34e-2
    assert_rel(cohesion.s_agg(theta, v_a), 1 - math.exp(-v_a**2 / (4 * theta)), ROUND_OFF)
    assert_rel(cohesion.s_brk(theta, 1.502 * v_a), math.exp(-(1.502 * v_a) ** 2 / (2.6 * theta)), ROUND_OFF)
    assert cohesion.s_agg(theta, 0.0) == 0 and cohesion.s_brk(theta, 0.0) == 1
    # tiny v_a: expm1 keeps S_agg = v_a^2/(4 theta) accurate where 1 - exp() would be 0
    assert_rel(cohesion.s_agg(1.0, 1e-9), 1e-18 / 4, 1e-9)


def test_kellogg_bundles_the_factors_and_non_cohesive_is_neutral():
    theta = np.array([1e-6, 1e-5, 1e-4])
    f = cohesion.kellogg_2017(theta, 0.34e-2, 1.502 * 0.34e-2, 0.97)
    assert_rel(f.s_agg, cohesion.s_agg(theta, 0.34e-2), ROUND_OFF)
    assert_rel(f.s_brk, cohesion.s_brk(theta, 1.502 * 0.34e-2), ROUND_OFF)
    assert_rel(f.e_eff, cohesion.e_eff_mean(theta, 0.34e-2, 0.97), ROUND_OFF)
    n = cohesion.non_cohesive(theta, 0.34e-2, 1.502 * 0.34e-2, 0.97)
    assert n.s_agg.shape == n.s_brk.shape == n.e_eff.shape == theta.shape
    assert np.all(n.s_agg == 0) and np.all(n.s_brk == 0) and np.all(n.e_eff == 0.97)


# ------------------------------------------------------------------ s5: collision rates

RATE_ARGS = dict(n_1=5.0e10, n_2=3.0e9, d_1=D1, d_12=D12, g0_11=1.0254571, g0_12=1.03, theta=2.5e-5)


def test_collision_rates_events_by_hand():
    # Event rates (docs/closures.md §6): a 1-1 pair is one event, so N_11 = (1/2) n_1^2 pi d_1^2 g0_11 <g_11>;
    # N_12 = n_1 n_2 pi d_12^2 g0_12 <g_12>; Maxwell speed of the relative velocity
    # <g_ij> = sqrt(8 sigma2_ij/pi) with sigma2_11 = 2 theta, sigma2_12 = (1 + 0.3) theta.
    # At RATE_ARGS (theta = 2.5e-5 m^2/s^2):
    #   <g_11> = sqrt(16 * 2.5e-5/pi)  = 0.01128379167 m/s
    #   <g_12> = sqrt(10.4 * 2.5e-5/pi) = 0.009097283683 m/s
    #   (1/2) n_1^2 = 1.25e21 m^-6;  pi d_1^2 = 1.286796351e-8 m^2;  d_12 = 7.7792e-5 m, pi d_12^2 = 1.901164722e-8 m^2
    #   N_11 = 1.25e21 * 1.286796351e-8 * 1.0254571 * 0.01128379167 = 1.861197195e11 m^-3 s^-1
    #   N_12 = 5e10 * 3e9 * 1.901164722e-8 * 1.03 * 0.009097283683 = 2.672144678e10 m^-3 s^-1
    a = RATE_ARGS
    assert_printed(math.sqrt(16 * a["theta"] / math.pi), "0.01128379167")
    assert_printed(math.sqrt(10.4 * a["theta"] / math.pi), "0.009097283683")
    assert_rel(math.pi * a["d_1"] ** 2, 1.286796351e-8, 1e-9)
    assert_rel(math.pi * a["d_12"] ** 2, 1.901164722e-8, 1e-9)
    assert_rel(1.25e21 * 1.286796351e-8 * 1.0254571 * 0.01128379167, 1.861197195e11, 1e-9)
    assert_rel(5e10 * 3e9 * 1.901164722e-8 * 1.03 * 0.009097283683, 2.672144678e10, 1e-9)
    n11, n12 = cohesion.collision_rates(**a)
    assert_rel(n11, 1.861197195e11, 1e-9)
    assert_rel(n12, 2.672144678e10, 1e-9)
    assert_printed(cohesion.mean_relative_speed(2.0, a["theta"]), "0.01128379167")
    assert_printed(cohesion.mean_relative_speed(1.3, a["theta"]), "0.009097283683")


@pytest.fixture(scope="module")
def relative_speeds():
    """|v_1 - v_1'| and |v_1 - v_2| of independent Maxwellian particles, 400000 samples each:
    per-component variance theta for singlets and 0.3 theta for doublets (cohesion.py docstring)."""
    rng = np.random.default_rng(20240612)   # fixed seed: deterministic test
    theta, n = 1e-4, 400_000

    def sample(var):
        return rng.normal(0.0, math.sqrt(var), (n, 3))

    g11 = np.linalg.norm(sample(theta) - sample(theta), axis=1)
    g12 = np.linalg.norm(sample(theta) - sample(0.3 * theta), axis=1)
    return theta, g11, g12


def test_mean_relative_speed_and_event_rates_against_monte_carlo(relative_speeds):
    # The sample mean of |g| has a standard error std/sqrt(n) ~ 0.42 <g>/sqrt(4e5) = 7e-4 <g>; 4 standard
    # errors (a miss by chance has probability 6e-5, the seed is fixed). A wrong relative variance
    # (sigma2_12 = 2 theta, or theta for the 1-1 pair) shifts <g> by 24-41 %, i.e. > 300 standard errors;
    # the seed-literal rates (2x and sqrt(2)x the events) are far outside too.
    theta, g11, g12 = relative_speeds
    n_1, n_2, g0 = 5.0e10, 3.0e9, 1.02
    n11, n12 = cohesion.collision_rates(n_1, n_2, D1, D12, g0, g0, theta)
    for sample, var, rate, prefactor in ((g11, 2.0, n11, 0.5 * n_1**2 * math.pi * D1**2 * g0),
                                         (g12, 1.3, n12, n_1 * n_2 * math.pi * D12**2 * g0)):
        mean, se = sample.mean(), sample.std() / math.sqrt(sample.size)
        assert abs(cohesion.mean_relative_speed(var, theta) - mean) < 4 * se
        # event rate = (number of pairs per volume) x (cross-section) x g0 x <g>, with <g> sampled
        assert abs(rate / prefactor - mean) < 4 * se


def test_collision_rates_seed_literal_against_seed_eqs_5_6():
    # Seed Eqs. 5-6 (Table 1) as printed, with the evident fix sqrt(T_s X/pi) (docs/closures.md §6):
    #   N_11 = n_1 n_1 pi d_1^3 g0 [ (4/d_1) (T_s X_1/pi)^(1/2) ],           X_1 = 3/(m_1 dof_1)
    #   N_12 = n_1 n_2 pi d_12^3 g0 [ (4/d_12) (T_s (X_1 + X_2)/pi)^(1/2) ],  X_2 = 3/(m_2 dof_2)
    # with m_1 = rho pi d_1^3/6 (Eq. 11 with its pi), m_2 = 2 m_1 (Eq. 10), dof_1 = 3, dof_2 = 5
    # (Eqs. 12-13) and T_s = m_1 theta. At RATE_ARGS (theta = 2.5e-5 m^2/s^2, rho = 2500 kg/m^3):
    #   m_1 = 3.431456936e-10 kg;  T_s = 8.578642339e-15 J
    #   X_1 = 2.914214046e9 /kg, X_2 = 8.742642138e8 /kg;  T_s X_1 = 2.5e-5, T_s (X_1 + X_2) = 3.25e-5 m^2/s^2
    #   bracket_11 = (4/64e-6 m) sqrt(2.5e-5/pi) = 176.3092449 /(m s)
    #   bracket_12 = (4/7.7792e-5 m) sqrt(3.25e-5/pi) = 165.3833552 /(m s)
    #   N_11 = 2.5e21 * pi * (64e-6)^3 * 1.0254571 * 176.3092449 = 3.722394390e11 m^-3 s^-1
    #   N_12 = 1.5e20 * pi * (7.7792e-5)^3 * 1.03 * 165.3833552 = 3.778983244e10 m^-3 s^-1
    # (2 and sqrt(2) times the event rates 1.861197195e11 and 2.672144678e10 of the test above).
    a = RATE_ARGS
    m_1 = RHO_S * math.pi * a["d_1"] ** 3 / 6
    t_s = m_1 * a["theta"]
    x_1, x_2 = 3 / (m_1 * 3), 3 / (2 * m_1 * 5)
    assert_rel(m_1, 3.431456936e-10, 1e-9)
    assert_rel(t_s, 8.578642339e-15, 1e-9)
    assert_rel(x_1, 2.914214046e9, 1e-9)
    assert_rel(x_2, 8.742642138e8, 1e-9)
    assert_rel(t_s * x_1, 2.5e-5, ROUND_OFF)
    assert_rel(t_s * (x_1 + x_2), 3.25e-5, ROUND_OFF)
    bracket_11 = 4 / a["d_1"] * math.sqrt(t_s * x_1 / math.pi)
    bracket_12 = 4 / a["d_12"] * math.sqrt(t_s * (x_1 + x_2) / math.pi)
    assert_printed(bracket_11, "176.3092449")
    assert_printed(bracket_12, "165.3833552")
    assert_rel(a["n_1"] * a["n_1"] * math.pi * a["d_1"] ** 3 * a["g0_11"] * bracket_11, 3.722394390e11, 1e-9)
    assert_rel(a["n_1"] * a["n_2"] * math.pi * a["d_12"] ** 3 * a["g0_12"] * bracket_12, 3.778983244e10, 1e-9)
    literal = cohesion.collision_rates(**a, kind="seed-literal")
    assert_rel(literal[0], 3.722394390e11, 1e-9)
    assert_rel(literal[1], 3.778983244e10, 1e-9)
    # the default is "events" (docs/model.md §8): identical numbers
    assert cohesion.collision_rates(**a, kind="events") == cohesion.collision_rates(**a)


def test_collision_rates_unknown_kind():
    with pytest.raises(InputError, match="options.collision_rates"):
        cohesion.collision_rates(**RATE_ARGS, kind="double")


@pytest.mark.parametrize("kind", cohesion.COLLISION_RATES)
def test_collision_rates_units_by_scaling(kind):
    # n [L^-3], d [L], theta [L^2 T^-2] -> N [L^-3 T^-1]
    L, T = 3.7, 0.29
    a = RATE_ARGS
    scaled = dict(a, n_1=a["n_1"] / L**3, n_2=a["n_2"] / L**3, d_1=a["d_1"] * L, d_12=a["d_12"] * L,
                  theta=a["theta"] * L**2 / T**2)
    base, new = cohesion.collision_rates(**a, kind=kind), cohesion.collision_rates(**scaled, kind=kind)
    for b, s in zip(base, new):
        assert_rel(s, b / (L**3 * T), ROUND_OFF)


# ------------------------------------------------------------------ s2: solid-solid drag

PHI_1, PHI_2 = 0.009, 0.001
N1, N2 = RHO_S * PHI_1 / M1, RHO_S * PHI_2 / M2
G0 = 1.0254571
E = 0.92171389


def sd_args(theta, slip, sigma=D12):
    return (N1, N2, M1, M2, sigma, G0, E, theta, slip)


def mfix_drag_ss_ia(n_m, n_l, m_m, m_l, sigma, g0, e, theta_m, theta_l):
    """MFIX 21.3.2 DRAG_SS_IA (model/drag_ss.f) transcribed, energy-unit temperatures (IA_NONEP).

    F_SS = ldss rop_m rop_l with rop = n m; MFIX's DPSUMo2 is replaced by the given sigma.
    """
    mpsum = m_m + m_l
    ap = (m_m * theta_l + m_l * theta_m) / 2
    bp = m_m * m_l * (theta_l - theta_m) / (2 * mpsum)
    dp = m_l * m_m * (m_m * theta_m + m_l * theta_l) / (2 * mpsum * mpsum)
    r2p = 1 / (2 * ap**1.5 * dp * dp) + 3 * bp * bp / (ap**2.5 * dp**3) + 15 * bp**4 / (2 * ap**3.5 * dp**4)
    common = (sigma * sigma / 4) * (m_m * m_l / mpsum) * g0 * (1 + e) * (m_m * m_l) ** 1.5
    ldss = common / (m_m * m_l) * math.sqrt(math.pi) * r2p * (theta_m * theta_l) ** 2
    return ldss * (n_m * m_m) * (n_l * m_l)


@pytest.mark.parametrize("theta", [1e-6, 1e-4, 1e-2])
@pytest.mark.parametrize("mass_ratio", [2.0, 1.0, 7.5])
def test_iddir_arastoopour_general_equal_temperatures(theta, mass_ratio):
    # T_1 = T_2 = m_1 theta: B = 0 and the general form must equal the equal-T closed form
    m2 = mass_ratio * M1
    t = M1 * theta
    general = solids_drag.iddir_arastoopour_general(N1, N2, M1, m2, D12, G0, E, t, t)
    assert_rel(general, solids_drag.iddir_arastoopour(N1, N2, M1, m2, D12, G0, E, theta, 0.1), 1e-12)


@pytest.mark.parametrize("t_ratio", [0.3, 1.0, 2.0, 10.0])
def test_iddir_arastoopour_general_against_mfix_and_symmetric(t_ratio):
    # unequal temperatures: equals MFIX's energy-unit routine and is symmetric under 1 <-> 2
    t1 = M1 * 1e-4
    t2 = t_ratio * t1
    k = solids_drag.iddir_arastoopour_general(N1, N2, M1, M2, D12, G0, E, t1, t2)
    assert_rel(k, mfix_drag_ss_ia(N1, N2, M1, M2, D12, G0, E, t1, t2), ROUND_OFF)
    assert_rel(solids_drag.iddir_arastoopour_general(N2, N1, M2, M1, D12, G0, E, t2, t1), k, ROUND_OFF)


def test_iddir_arastoopour_equal_t_closed_form_and_slip_independence():
    theta = 3e-5
    mu12 = M1 * M2 / (M1 + M2)
    closed = math.sqrt(2 * math.pi) * (1 + E) * G0 * D12**2 * N1 * N2 * math.sqrt(mu12 * M1 * theta)
    slips = np.array([0.0, 0.1, 1.0])
    assert_rel(solids_drag.iddir_arastoopour(*sd_args(theta, slips)), np.full(3, closed), ROUND_OFF)


def test_syamlal_form_and_friction():
    mu12 = M1 * M2 / (M1 + M2)
    beam = (math.pi / 2) * mu12 * (1 + E) * D12**2 * G0 * N1 * N2 * 0.11
    assert_rel(solids_drag.syamlal(*sd_args(np.array([1e-5, 1e-3]), 0.11)), np.full(2, beam), ROUND_OFF)
    with_cf = solids_drag.syamlal(*sd_args(1e-4, 0.11), c_f=0.1)
    assert_rel(with_cf / beam, (math.pi / 2 + 0.1 * math.pi**2 / 8) / (math.pi / 2), ROUND_OFF)


def test_shifted_maxwellian_small_slip_is_four_thirds_of_ia():
    theta = 1e-4
    s = math.sqrt(1.5 * theta)
    ia = solids_drag.iddir_arastoopour(*sd_args(theta, 0.0))
    assert_rel(solids_drag.shifted_maxwellian(*sd_args(theta, 0.0)) / ia, 4 / 3, ROUND_OFF)
    # a = 1e-4: H = H(0)(1 + a^2/10), so the ratio is 4/3 to 1e-9
    assert_rel(solids_drag.shifted_maxwellian(*sd_args(theta, 1e-4 * s)) / ia, 4 / 3, 1e-8)


@pytest.mark.parametrize("a", [10.0, 100.0, 1e4])
def test_shifted_maxwellian_large_slip_is_syamlal(a):
    # a >= 10: exp(-a^2/2) <= 2e-22 and erf(a/sqrt 2) = 1 in double, so H(a) = a + 2/a - 1/a^3 and
    # K_exact/K_Syamlal(c_f=0) = H(a)/a = 1 + 2/a^2 - 1/a^4 to round-off
    theta = 1e-4
    slip = a * math.sqrt(1.5 * theta)
    ratio = solids_drag.shifted_maxwellian(*sd_args(theta, slip)) / solids_drag.syamlal(*sd_args(theta, slip))
    assert_rel(ratio, 1 + 2 / a**2 - 1 / a**4, ROUND_OFF)


def h_by_quadrature(a):
    """H(a) = E[|g| g.w_hat]/(s^2 a) for g ~ N(w, s^2 I), s = 1, |w| = a, by 2-D quadrature.

    Cylindrical coordinates about w: x = g.w_hat ~ N(a, 1), rho = |g_perp| with density rho e^{-rho^2/2}.
    Folding x -> -x: E[|g| x] = int_0^inf x [N(x-a) - N(x+a)] int_0^inf rho e^{-rho^2/2} |g| drho dx,
    with N(x-a) - N(x+a) = N(x-a)(1 - e^{-2ax}) (no cancellation at small a, no overflow at large a).
    """
    def inner(x):
        return integrate.quad(lambda r: r * math.exp(-r * r / 2) * math.hypot(x, r), 0, np.inf,
                              epsabs=0, epsrel=1e-13, limit=200)[0]

    def outer(x):
        return x * math.exp(-(x - a) ** 2 / 2) / math.sqrt(2 * math.pi) * -math.expm1(-2 * a * x) * inner(x)

    val = integrate.quad(outer, 0, a + 40, epsabs=0, epsrel=1e-13, limit=200, points=[a])[0]
    return val / a


@pytest.mark.parametrize("a", [1e-3, 1e-2 * (1 - 1e-9), 1e-2, 0.1, 0.5, 1.0, 2.84, 8.98, 28.4])
def test_shifted_maxwellian_h_against_quadrature(a):
    # quad converges to ~1e-15; the series' dropped a^6 term is ~1e-13 just below the switch at
    # a = 1e-2: 1e-11 there would catch any wrong coefficient (the a^4 term alone is 4e-11 at 1e-2).
    # At a = 1e-2 itself the closed form cancels ~4000x (error ~4000 eps ~ 8e-13, as observed), and
    # erf/exp that differ from libm by up to 4 ulp (SIMD numpy builds) make that ~3e-12: 1e-10 there
    # (>30x margin), still far below the effect of any wrong term in the closed form.
    rtol = 1e-10 if a == 1e-2 else 1e-11
    assert_rel(solids_drag.shifted_maxwellian_h(a), h_by_quadrature(a), rtol)


def test_shifted_maxwellian_h_continuous_at_series_switch():
    below, above = solids_drag.shifted_maxwellian_h(np.array([1e-2 * (1 - 1e-12), 1e-2]))
    # same bound as the closed form's cancellation error at a = 1e-2 (see the test above); the
    # series coefficients themselves are checked at 1e-11 just below the switch there
    assert_rel(below, above, 1e-10)
    assert_rel(solids_drag.shifted_maxwellian_h(0.0), (8 / 3) * math.sqrt(2 / math.pi), ROUND_OFF)


@pytest.mark.parametrize("theta, a, k_ia, k_syamlal, k_exact, ratio", [
    (1e-5, "28.4", "6.326", "112.59", "112.87", "17.8"),
    (1e-4, "8.98", "20.005", "112.59", "115.37", "5.8"),
    (1e-3, "2.84", "63.261", "112.59", "138.78", "2.2"),
])
def test_closures_md_solids_drag_table(theta, a, k_ia, k_syamlal, k_exact, ratio):
    # docs/closures.md §5 example: |du| = 0.11 m/s, sigma = d_12, phi_1 = 0.009, phi_2 = 0.001, g0, e as
    # printed, m_2 = 2 m_1; each value must round to its printed digits (>= 4 significant figures for K)
    slip = 0.11
    k = [f(*sd_args(theta, slip)) for f in (solids_drag.iddir_arastoopour, solids_drag.syamlal,
                                              solids_drag.shifted_maxwellian)]
    assert_printed(slip / math.sqrt(theta * (1 + M1 / M2)), a)
    for value, printed in zip(k, (k_ia, k_syamlal, k_exact)):
        assert_printed(value, printed)
    assert_printed(k[2] / k[0], ratio)


# ------------------------------------------------------------------ exchange

def test_exchange_gidaspow_and_none():
    b1 = np.array([[1.0], [20.0], [300.0]])
    b2 = np.array([0.5, 5.0, 50.0, 500.0])
    theta = 3e-5
    assert_rel(exchange.gidaspow(b1, b2, theta), 3 * (b1 + b2) * theta, ROUND_OFF)
    none = exchange.none(b1, b2, theta)
    assert none.shape == (3, 4) and none.dtype == float and np.all(none == 0)
    assert np.ndim(exchange.none(1.0, 2.0, 1e-4)) == 0


# ------------------------------------------------------------------ units by scaling, every closure

L, T, M = 3.7, 0.29, 11.3   # length, time and mass scale factors (not powers of 2: round-off shows)

DRAG_STATES = [(phi, frac * phi, slip) for phi in (0.003, 0.02, 0.15, 0.45) for frac in (1.0, 0.2)
               for slip in (0.01, 0.3, 3.0)]


@pytest.mark.parametrize("name", sorted(DRAG_LAWS))
def test_drag_units_by_scaling(name):
    # slip [L/T], d [L], rho_g [M/L^3], mu_g [M/(L T)] -> beta [M L^-3 T^-1]; Re and phi are invariant
    law = DRAG_LAWS[name]
    for phi, phi_i, slip in DRAG_STATES:
        for d in (D1, D2):
            base = law(phi, phi_i, slip, d, RHO_G, MU_G)
            scaled = law(phi, phi_i, slip * L / T, d * L, RHO_G * M / L**3, MU_G * M / (L * T))
            assert_rel(scaled, base * M / (L**3 * T), ROUND_OFF)


@pytest.mark.parametrize("name", registry.available("radial"))
def test_radial_units_by_scaling(name):
    # g0 is dimensionless: invariant when both diameters are scaled by L
    f = registry.get("radial", name)
    base = f(0.7 * PHIS, 0.3 * PHIS, D1, D2)
    scaled = f(0.7 * PHIS, 0.3 * PHIS, D1 * L, D2 * L)
    for b, s in zip(base, scaled):
        assert_rel(s, b, ROUND_OFF)


KINETIC_DIMENSIONS = {   # (mass, length, time) exponents of each KineticCoefficients field
    "pressure": (1, -1, -2), "mu_s": (1, -1, -1), "mu_b": (1, -1, -1), "lambda_s": (1, -1, -1),
    "kappa_theta": (1, -1, -1), "mu_n": (1, 4, -3), "zeta0": (0, 0, -1), "zeta_U": (0, 0, 0),
    "c_star": (0, 0, 0),
}


@pytest.mark.parametrize("name", registry.available("kinetic"))
def test_kinetic_units_by_scaling(name):
    # theta [L^2/T^2], d [L], rho_s [M/L^3]; phi, e, g0, g0' dimensionless
    f = registry.get("kinetic", name)
    phi = np.array([0.0025, 0.01, 0.04, 0.3])
    g0, dg0 = radial.carnahan_starling_g0(phi), radial.carnahan_starling_derivative(phi)
    base = f(phi, 2e-5, D1, RHO_S, 0.9, g0, dg0)
    scaled = f(phi, 2e-5 * L**2 / T**2, D1 * L, RHO_S * M / L**3, 0.9, g0, dg0)
    names = {fl.name for fl in dataclasses.fields(base)}
    assert names == set(KINETIC_DIMENSIONS)
    for field, (em, el, et) in KINETIC_DIMENSIONS.items():
        assert_rel(getattr(scaled, field), getattr(base, field) * M**em * L**el * T**et, ROUND_OFF)


@pytest.mark.parametrize("name", registry.available("solids_drag"))
def test_solids_drag_units_by_scaling(name):
    # n [L^-3], m [M], sigma [L], theta [L^2/T^2], slip [L/T] -> K21 [M L^-3 T^-1]
    f = registry.get("solids_drag", name)
    theta = np.array([1e-6, 1e-5, 1e-4, 1e-3])
    for slip in (0.0, 1e-3, 0.11):
        base = f(N1, N2, M1, M2, D12, G0, E, theta, slip)
        scaled = f(N1 / L**3, N2 / L**3, M1 * M, M2 * M, D12 * L, G0, E, theta * L**2 / T**2, slip * L / T)
        assert_rel(scaled, base * M / (L**3 * T), ROUND_OFF)


@pytest.mark.parametrize("name", registry.available("cohesion"))
def test_cohesion_units_by_scaling(name):
    # theta [L^2/T^2], velocities [L/T] -> dimensionless success factors and <e_eff>
    f = registry.get("cohesion", name)
    theta = np.array([1e-6, 1e-5, 1e-4])
    base = f(theta, 0.34e-2, 0.51e-2, 0.97)
    scaled = f(theta * L**2 / T**2, 0.34e-2 * L / T, 0.51e-2 * L / T, 0.97)
    for field in dataclasses.fields(base):
        assert_rel(getattr(scaled, field.name), getattr(base, field.name), ROUND_OFF)


@pytest.mark.parametrize("name", registry.available("exchange"))
def test_exchange_units_by_scaling(name):
    # beta [M L^-3 T^-1], theta [L^2/T^2] -> J_gas [W m^-3] = [M L^-1 T^-3]
    f = registry.get("exchange", name)
    b1, b2, theta = np.array([10.0, 200.0]), np.array([1.0, 30.0]), 2e-5
    base = f(b1, b2, theta)
    scaled = f(b1 * M / (L**3 * T), b2 * M / (L**3 * T), theta * L**2 / T**2)
    assert_rel(scaled, base * M / (L * T**3), ROUND_OFF)


# ------------------------------------------------------------------ vectorisation, every closure

def _kinetic_args(phi, theta, e):
    return (phi, theta, D1, RHO_S, e, radial.carnahan_starling_g0(phi), radial.carnahan_starling_derivative(phi))


VECTOR_CASES = {   # per kind: (list of argument columns, builder of the full argument tuple)
    "drag": ([np.array([0.001, 0.008, 0.0101, 0.05, 0.2, 0.45]), np.array([0.02, 0.3, 1.0, 3.0, 0.1, 0.5])],
             lambda phi, slip: (phi, 0.8 * phi, slip, D1, RHO_G, MU_G)),
    "radial": ([np.array([1e-3, 0.01, 0.1, 0.4]), np.array([0.0, 1e-3, 0.05, 0.1])],
               lambda p1, p2: (p1, p2, D1, D2)),
    "kinetic": ([np.array([0.0025, 0.01, 0.04, 0.3]), np.array([1e-6, 1e-5, 1e-4, 1e-2]),
                 np.array([0.97, 0.9, 0.8, 0.6])], _kinetic_args),
    "solids_drag": ([np.array([1e-6, 1e-5, 1e-4, 1e-3, 1e-2]), np.array([0.0, 1e-4, 1e-3, 0.11, 1.0])],
                    lambda theta, slip: (N1, N2, M1, M2, D12, G0, E, theta, slip)),
    "cohesion": ([np.array([1e-7, 1e-6, 1e-5, 1e-4, 1e-2]), np.array([0.0, 0.22e-2, 0.34e-2, 0.45e-2, 0.59e-2])],
                 lambda theta, v_a: (theta, v_a, 1.502 * v_a, 0.97)),
    "exchange": ([np.array([1.0, 20.0, 300.0]), np.array([0.5, 5.0, 0.0]), np.array([1e-6, 1e-4, 1e-2])],
                 lambda b1, b2, theta: (b1, b2, theta)),
}


@pytest.mark.parametrize("kind, name", [(k, n) for k in registry.KINDS
                                        for n in (sorted(DRAG_LAWS) if k == "drag" else registry.available(k))])
def test_vectorised_equals_scalar_loop(kind, name):
    # numpy's vectorised exp/log/pow may differ from the scalar path by a few ulp (up to ~4 with
    # SIMD builds): ROUND_OFF. Two kinetic outputs amplify that: lambda_s = mu_b - 2/3 mu_s cancels
    # (up to ~6x here), so it gets an absolute 1e-13 mu_s; zeta_U = -(1-e)(p*-1) + ... takes p* - 1
    # with p* ~ 1 (4-ulp noise on g0 moved it by 2.25e-14 relative, 9e-16 absolute), so it gets an
    # absolute 1e-12 (dimensionless; >1000x that noise, while a wrong element is off by O(zeta_U)).
    f = DRAG_LAWS[name] if kind == "drag" else registry.get(kind, name)
    columns, build = VECTOR_CASES[kind]
    result = f(*build(*columns))
    vector = closure_outputs(result)
    names = [fl.name for fl in dataclasses.fields(result)] if dataclasses.is_dataclass(result) else [None] * len(vector)
    for i in range(columns[0].size):
        one = f(*build(*(float(c[i]) for c in columns)))
        scalar = closure_outputs(one)
        assert len(scalar) == len(vector)
        for field, v, s in zip(names, vector, scalar):
            assert np.ndim(s) == 0
            atol = 0.0
            if kind == "kinetic" and field == "lambda_s":
                atol = ROUND_OFF * abs(float(one.mu_s))
            elif kind == "kinetic" and field == "zeta_U":
                atol = 1e-12
            np.testing.assert_allclose(np.broadcast_to(v, columns[0].shape)[i], s, rtol=ROUND_OFF, atol=atol,
                                       err_msg=str(field))
