"""Tests of the Garzo-Dufty (1999) closures (cohfipy/closures/kinetic.py, docs/closures.md §4).

Reference values come from limits and identities (dilute gas, Enskog elastic limit, Jenkins-Richman
and Lun et al. forms at c* = 0, dimensional scaling), never from the code under test.
Tolerances: "round-off" comparisons use rtol 1e-13, i.e. a few hundred ulp, enough for the
different association order of algebraically identical expressions (about 20 flops each).
"""
import inspect

import numpy as np
import pytest

from cohfipy.closures import kinetic
from cohfipy.closures.kinetic import (KineticCoefficients, cooling_rate, garzo_dufty_1999,
                                      garzo_dufty_1999_no_sonine)
from cohfipy.errors import InputError

FIELDS = ("pressure", "mu_s", "mu_b", "lambda_s", "kappa_theta", "mu_n", "zeta0", "zeta_U", "c_star")
ROUND_OFF = 1e-13

D = 64e-6      # singlet diameter [m]
RHO_S = 2500.  # material density [kg m^-3]


def g0_cs(phi):
    """Carnahan-Starling radial distribution (local copy; do not depend on radial.py)."""
    return (1 - phi / 2) / (1 - phi) ** 3


def dg0_cs(phi):
    return (2.5 - phi) / (1 - phi) ** 4


def gd(phi, theta, e, d=D, rho_s=RHO_S, **kw):
    phi = np.asarray(phi, dtype=float)
    return garzo_dufty_1999(phi, theta, d, rho_s, e, g0_cs(phi), dg0_cs(phi), **kw)


def eta0_of(theta, d=D, rho_s=RHO_S):
    return (5 * np.sqrt(np.pi) / 96) * rho_s * d * np.sqrt(theta)


PHIS = np.array([0.001, 0.01, 0.04, 0.1, 0.3, 0.5])
ES = np.array([0.5, 0.8, 0.9, 0.95, 0.99])
THETAS = np.array([1e-4, 1e-2, 1.0])
# full grid of (phi, e, theta), shape (6, 5, 3)
PHI_G, E_G, TH_G = np.meshgrid(PHIS, ES, THETAS, indexing="ij")


# ---------------------------------------------------------------- dilute limits (s1.2)

def test_eta0_two_forms_agree():
    # (5/16) m sqrt(theta/pi)/d^2 with m = rho_s pi d^3/6  ==  (5 sqrt(pi)/96) rho_s d sqrt(theta)
    m = RHO_S * np.pi * D ** 3 / 6
    np.testing.assert_allclose((5 / 16) * m * np.sqrt(THETAS / np.pi) / D ** 2, eta0_of(THETAS),
                               rtol=ROUND_OFF)


@pytest.mark.parametrize("sonine", [True, False])
def test_dilute_elastic_limit_gives_eta0_and_kappa0(sonine):
    # e = 1 (c* = 0 either way), phi -> 0: mu_s -> eta0, kappa_theta -> (15/4) eta0, P -> rho phi theta.
    # Corrections are O(phi chi) with O(1..10) coefficients, so rel. error < 20 phi.
    for phi in (1e-4, 1e-6, 1e-9):
        k = gd(phi, THETAS, 1.0, sonine=sonine)
        eta0 = eta0_of(THETAS)
        assert np.all(np.abs(k.mu_s / eta0 - 1) < 20 * phi)
        assert np.all(np.abs(k.kappa_theta / (3.75 * eta0) - 1) < 20 * phi)
        assert np.all(np.abs(k.pressure / (RHO_S * phi * THETAS) - 1) < 20 * phi)
        assert np.all(k.mu_b / eta0 < 20 * phi ** 2)  # collisional O(phi^2): gamma* = 256/(5 pi) phi^2 at e=1


def test_dilute_inelastic_limit_c0():
    # phi -> 0, c* = 0: eta* -> 1/(nu_eta* - zeta0*/2) = 1/(1 - (1-e)^2/4 - (5/24)(1-e^2)),
    # kappa* -> (2/3)/(nu_kappa* - 2 zeta0*) = 1/((1+e)/2 (1 + 33(1-e)/16) - (5/4)(1-e^2))
    phi = 1e-9
    k = gd(phi, 1.0, ES, sonine=False)
    eta0 = eta0_of(1.0)
    eta_dilute = 1 / (1 - (1 - ES) ** 2 / 4 - (5 / 24) * (1 - ES ** 2))
    kappa_dilute = 1 / ((1 + ES) / 2 * (1 + 33 * (1 - ES) / 16) - (5 / 4) * (1 - ES ** 2))
    np.testing.assert_allclose(k.mu_s / eta0, eta_dilute, rtol=1e-7)  # O(phi) corrections
    np.testing.assert_allclose(k.kappa_theta / (3.75 * eta0), kappa_dilute, rtol=1e-7)


def test_mu_n_zero_at_phi_zero_like_mfix():
    # MFIX sets Kphi_s = 0 for phi < SMALL_NUMBER (calc_mu_s.f:1035); must not warn or give inf/nan.
    with np.errstate(all="raise"):
        k = gd(np.array([0.0, 1e-3]), 1.0, 0.9)
    assert k.mu_n[0] == 0.0 and np.isfinite(k.mu_n[1]) and k.mu_n[1] != 0.0
    assert np.all(np.isfinite([getattr(k, f) for f in FIELDS]))


# ---------------------------------------------------------------- classical forms at c* = 0

def test_jenkins_richman_dissipation():
    k = gd(PHI_G, TH_G, E_G, sonine=False)
    lhs = 1.5 * RHO_S * PHI_G * TH_G * k.zeta0
    rhs = 12 * (1 - E_G ** 2) * RHO_S * PHI_G ** 2 * g0_cs(PHI_G) * TH_G ** 1.5 / (D * np.sqrt(np.pi))
    np.testing.assert_allclose(lhs, rhs, rtol=ROUND_OFF)


def test_bulk_viscosity_is_lun_at_c0():
    lun = (4 / 3) * RHO_S * D * PHI_G ** 2 * g0_cs(PHI_G) * (1 + E_G) * np.sqrt(TH_G / np.pi)
    k = gd(PHI_G, TH_G, E_G, sonine=False)
    np.testing.assert_allclose(k.mu_b, lun, rtol=ROUND_OFF)
    np.testing.assert_allclose(k.lambda_s, k.mu_b - (2 / 3) * k.mu_s, rtol=ROUND_OFF, atol=0)
    # with the Sonine correction mu_b carries the factor (1 - c*/32) (s1.2 table)
    ks = gd(PHI_G, TH_G, E_G)
    np.testing.assert_allclose(ks.mu_b, lun * (1 - ks.c_star / 32), rtol=ROUND_OFF)


def test_pressure_is_lun():
    k = gd(PHI_G, TH_G, E_G)
    p = RHO_S * PHI_G * TH_G * (1 + 2 * (1 + E_G) * PHI_G * g0_cs(PHI_G))
    np.testing.assert_allclose(k.pressure, p, rtol=ROUND_OFF)


def test_zeta10_gives_lun_div_u_dissipation():
    # zeta10 = -(1-e)(p*-1) = -2(1-e^2) phi g0, so (3/2) rho phi theta zeta10 div(u) is Lun et al.'s
    # -3(1-e^2) rho phi^2 g0 theta div(u) (s1.3). zeta10 is not a separate output: use the helper.
    g0 = g0_cs(PHI_G)
    p_star = 1 + 2 * (1 + E_G) * PHI_G * g0
    zeta10, _ = kinetic._zeta_u_parts(PHI_G, g0, E_G, np.zeros_like(E_G), p_star,
                                      (5 / 12) * g0 * (1 - E_G ** 2))
    np.testing.assert_allclose(zeta10, -(1 - E_G) * (p_star - 1), rtol=ROUND_OFF)
    np.testing.assert_allclose(zeta10, -2 * (1 - E_G ** 2) * PHI_G * g0, rtol=ROUND_OFF)
    np.testing.assert_allclose(1.5 * RHO_S * PHI_G * TH_G * zeta10,
                               -3 * (1 - E_G ** 2) * RHO_S * PHI_G ** 2 * g0 * TH_G, rtol=ROUND_OFF)


def test_zeta_U_closed_form_at_c0():
    # At c* = 0, zeta11 does NOT vanish (its lambda_D term is independent of c*). Simplifying
    # s1.2 lines 112-115 by hand with c* = 0 (chi cancels in c_D):
    #   zeta_U = -2(1-e^2) phi g0 [1 - (3/8)(1-e)(5e^2+4e-1)/(138 - 106e + 15e^2 - 15e^3)],
    # i.e. Lun's value up to a relative O(1-e) correction (0.49 % at e=0.5, 0.57 % at e=0.9).
    k = gd(PHI_G, TH_G, E_G, sonine=False)
    e = E_G
    ratio = 1 - (3 / 8) * (1 - e) * (5 * e ** 2 + 4 * e - 1) / (138 - 106 * e + 15 * e ** 2 - 15 * e ** 3)
    np.testing.assert_allclose(k.zeta_U, -2 * (1 - e ** 2) * PHI_G * g0_cs(PHI_G) * ratio, rtol=ROUND_OFF)
    lun = -2 * (1 - e ** 2) * PHI_G * g0_cs(PHI_G)
    assert np.all(np.abs(k.zeta_U / lun - 1) < 0.01)


def test_zeta11_is_small_correction():
    # s1.6(c): with c* != 0, zeta11 is a sub-percent correction to zeta10 for e >= 0.9
    # (computed 0.18-0.44 % at e = 0.97-0.90); bound 1 % leaves margin without being vacuous.
    e = np.array([0.9, 0.95, 0.99])
    phi = np.array([0.01, 0.04, 0.2])[:, None]
    k = gd(phi, 1.0, e)
    zeta10 = -2 * (1 - e ** 2) * phi * g0_cs(phi)
    rel = k.zeta_U / zeta10 - 1
    assert np.all(np.abs(rel) < 0.01) and np.all(rel != 0)


# ---------------------------------------------------------------- elastic limit and Sonine coefficient

def test_elastic_limit():
    k = gd(PHIS, 0.3, 1.0)
    assert np.all(k.c_star == 0) and np.all(k.zeta0 == 0) and np.all(k.zeta_U == 0)
    assert np.all(k.mu_n == 0)  # no density-gradient heat flux in an elastic gas
    assert np.all(cooling_rate(PHIS, 0.3, D, 1.0, g0_cs(PHIS)) == 0)


def test_elastic_limit_is_enskog():
    # e = 1: first-Sonine Enskog dense-gas values (= Lun et al. 1984 at e = 1):
    # mu_s/eta0 = (1 + 8/5 phi chi)^2/chi + 768/(25 pi) phi^2 chi,
    # kappa/kappa0 = (1 + 12/5 phi chi)^2/chi + 512/(25 pi) phi^2 chi.
    chi = g0_cs(PHIS)
    k = gd(PHIS, 0.3, 1.0)
    eta0 = eta0_of(0.3)
    np.testing.assert_allclose(k.mu_s / eta0, (1 + 1.6 * PHIS * chi) ** 2 / chi
                               + 768 / (25 * np.pi) * PHIS ** 2 * chi, rtol=ROUND_OFF)
    np.testing.assert_allclose(k.kappa_theta / (3.75 * eta0), (1 + 2.4 * PHIS * chi) ** 2 / chi
                               + 512 / (25 * np.pi) * PHIS ** 2 * chi, rtol=ROUND_OFF)


def test_c_star_values():
    # hand-evaluated: e = 0 -> 32/81; e = 1/2 -> 8/76.25; zero crossing at e = 1/sqrt(2)
    k = gd(0.1, 1.0, np.array([0.0, 0.5, 1 / np.sqrt(2)]))
    np.testing.assert_allclose(k.c_star[:2], [32 / 81, 8 / 76.25], rtol=ROUND_OFF)
    assert abs(k.c_star[2]) < 1e-15
    assert np.all(gd(0.1, 1.0, np.array([0.75, 0.9, 0.99])).c_star < 0)  # negative for e > 1/sqrt(2)


def test_sonine_switch_irrelevant_where_c_star_vanishes():
    e = 1 / np.sqrt(2)  # c* ~ 1e-17 here, so the c* terms change nothing beyond round-off
    a, b = gd(PHIS, 0.5, e), gd(PHIS, 0.5, e, sonine=False)
    for f in FIELDS[:-1]:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, err_msg=f)


def test_no_sonine_wrapper():
    a = garzo_dufty_1999_no_sonine(PHI_G, TH_G, D, RHO_S, E_G, g0_cs(PHI_G), dg0_cs(PHI_G))
    b = gd(PHI_G, TH_G, E_G, sonine=False)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert np.all(a.c_star == 0)
    c = garzo_dufty_1999_no_sonine(0.04, 1.0, D, RHO_S, 0.9, g0_cs(0.04), dg0_cs(0.04), chi_derivative="log")
    assert c.mu_n == gd(0.04, 1.0, 0.9, sonine=False, chi_derivative="log").mu_n


def test_registered_as_kinetic_closures():
    from cohfipy.closures import _registry
    for f in (garzo_dufty_1999, garzo_dufty_1999_no_sonine):
        assert f.cohfipy_kind == "kinetic"
        rec = _registry[("kinetic", f.__name__)]
        assert rec.function is f and rec.origin == "built-in" and rec.description


# ---------------------------------------------------------------- dimensions

def test_units_by_scaling():
    rng = np.random.default_rng(1)
    phi = rng.uniform(0.001, 0.5, 20)
    theta = rng.uniform(1e-4, 1.0, 20)
    e = rng.uniform(0.5, 1.0, 20)
    d = rng.uniform(1e-5, 1e-3, 20)
    rho = rng.uniform(500, 5000, 20)
    L, T, M = 3.7, 0.21, 11.3
    base = garzo_dufty_1999(phi, theta, d, rho, e, g0_cs(phi), dg0_cs(phi))
    scaled = garzo_dufty_1999(phi, theta * (L / T) ** 2, d * L, rho * M / L ** 3, e, g0_cs(phi), dg0_cs(phi))
    dims = {  # (M, L, T) exponents of each output's SI unit
        "pressure": (1, -1, -2), "mu_s": (1, -1, -1), "mu_b": (1, -1, -1), "lambda_s": (1, -1, -1),
        "kappa_theta": (1, -1, -1), "mu_n": (1, 4, -3), "zeta0": (0, 0, -1), "zeta_U": (0, 0, 0),
        "c_star": (0, 0, 0),
    }
    assert set(dims) == set(FIELDS)
    for f, (a, b, c) in dims.items():
        np.testing.assert_allclose(getattr(scaled, f), getattr(base, f) * M ** a * L ** b * T ** c,
                                   rtol=1e-12, err_msg=f)


def test_theta_scaling():
    s = 7.0
    a, b = gd(PHI_G, TH_G, E_G), gd(PHI_G, s * TH_G, E_G)
    for f, p in (("mu_s", 0.5), ("mu_b", 0.5), ("kappa_theta", 0.5), ("zeta0", 0.5), ("pressure", 1.0),
                 ("mu_n", 1.5), ("zeta_U", 0.0), ("c_star", 0.0)):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f) * s ** p, rtol=ROUND_OFF, err_msg=f)


# ---------------------------------------------------------------- cooling_rate

@pytest.mark.parametrize("sonine", [True, False])
def test_cooling_rate_equals_full_closure_exactly(sonine):
    full = gd(PHI_G, TH_G, E_G, sonine=sonine)
    z = cooling_rate(PHI_G, TH_G, D, E_G, g0_cs(PHI_G), sonine=sonine)
    np.testing.assert_array_equal(z, full.zeta0)
    # and with broadcasting arguments of different shapes
    z2 = cooling_rate(PHIS[:, None], 0.2, D, ES[None, :], g0_cs(PHIS)[:, None], sonine=sonine)
    full2 = gd(PHIS[:, None], 0.2, ES[None, :], sonine=sonine)
    np.testing.assert_array_equal(z2, full2.zeta0)


def test_cooling_rate_shares_code():
    # the formula lives in one helper, used by both public functions (inside their
    # exact_real_part wrappers, hence inspect.unwrap)
    assert "_zeta0" in inspect.unwrap(kinetic.cooling_rate).__code__.co_names
    assert "_zeta0" in inspect.unwrap(kinetic.garzo_dufty_1999).__code__.co_names


# ---------------------------------------------------------------- chi_derivative option (s1.6(a))

@pytest.mark.parametrize("e", [0.9, 0.95, 0.97])
def test_chi_derivative_log_vs_mfix(e):
    # s1.6(a) quotes 0.005 %, 0.08 %, 1.3 % in mu* at phi = 0.0025, 0.01, 0.04. Computed here
    # (e = 0.90-0.97): 0.0044-0.0047 %, 0.072-0.077 %, 1.20-1.31 %, "log" being smaller.
    # Bands are the spec's figures with room for the e dependence.
    bands = {0.0025: (3e-5, 7e-5), 0.01: (5e-4, 1e-3), 0.04: (1.0e-2, 1.5e-2)}
    for phi, (lo, hi) in bands.items():
        a, b = gd(phi, 1.0, e), gd(phi, 1.0, e, chi_derivative="log")
        rel = 1 - b.mu_n / a.mu_n
        assert lo < rel < hi, (phi, rel)
        for f in FIELDS:  # the option touches mu_k* only
            if f != "mu_n":
                assert getattr(a, f) == getattr(b, f), f


def test_chi_derivative_same_when_dchi_zero():
    phi = np.array([0.01, 0.2])
    a = garzo_dufty_1999(phi, 1.0, D, RHO_S, 0.9, g0_cs(phi), 0.0)
    b = garzo_dufty_1999(phi, 1.0, D, RHO_S, 0.9, g0_cs(phi), 0.0, chi_derivative="log")
    np.testing.assert_array_equal(a.mu_n, b.mu_n)


@pytest.mark.parametrize("bad", ["MFIX", "ln", None, 1])
def test_bad_chi_derivative_raises(bad):
    with pytest.raises(InputError) as info:
        gd(0.01, 1.0, 0.9, chi_derivative=bad)
    assert info.value.parameter == "options.chi_derivative"
    assert info.value.value == bad
    assert info.value.allowed == "must be 'mfix' or 'log'"


# ---------------------------------------------------------------- vectorisation

def test_array_inputs_match_scalar_loop():
    # elementwise numpy ufuncs on arrays vs 0-d arrays: equal up to a few ulp of libm, but a numpy
    # build may use SIMD (e.g. AVX-512) pow/exp/sqrt for arrays that differ from the scalar path by
    # 1-4 ulp, amplified by ~20 flops: ROUND_OFF (rtol 1e-13) keeps a >100x margin over that and is
    # still far below any formula error. lambda_s = mu_b - 2/3 mu_s cancels up to ~85x at these
    # states, so it gets an absolute tolerance of 1e-13 * mu_s (as test_matches_second_transcription).
    rng = np.random.default_rng(7)
    n = 12
    phi = rng.uniform(0.0, 0.5, n)
    theta = rng.uniform(1e-4, 1.0, n)
    e = rng.uniform(0.5, 1.0, n)
    d = rng.uniform(1e-5, 1e-3, n)
    rho = rng.uniform(500, 5000, n)
    for opt in ("mfix", "log"):
        vec = garzo_dufty_1999(phi, theta, d, rho, e, g0_cs(phi), dg0_cs(phi), chi_derivative=opt)
        for i in range(n):
            one = garzo_dufty_1999(phi[i], theta[i], d[i], rho[i], e[i], g0_cs(phi[i]), dg0_cs(phi[i]),
                                   chi_derivative=opt)
            for f in FIELDS:
                assert np.shape(getattr(one, f)) == ()
                atol = ROUND_OFF * float(one.mu_s) if f == "lambda_s" else 0.0
                np.testing.assert_allclose(getattr(vec, f)[i], getattr(one, f), rtol=ROUND_OFF, atol=atol,
                                           err_msg=f)
        z = cooling_rate(phi, theta, d, e, g0_cs(phi))
        for i in range(n):
            np.testing.assert_allclose(z[i], cooling_rate(phi[i], theta[i], d[i], e[i], g0_cs(phi[i])),
                                       rtol=ROUND_OFF, atol=0)


def test_broadcasting_e_array():
    e = np.array([0.6, 0.8, 0.9, 0.95, 1.0])
    k = gd(0.05, 0.1, e)  # scalar phi, theta; array e
    assert isinstance(k, KineticCoefficients)
    for f in FIELDS:
        assert getattr(k, f).shape == e.shape, f
    for i, ei in enumerate(e):
        ki = gd(0.05, 0.1, ei)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(k, f)[i], getattr(ki, f), rtol=1e-14, atol=0, err_msg=f)
    # 2-D outer broadcasting: every field, c_star included, gets the common shape
    k2 = gd(PHIS[:, None], 0.1, ES[None, :])
    for f in FIELDS:
        assert getattr(k2, f).shape == (PHIS.size, ES.size), f
    np.testing.assert_array_equal(k2.c_star[0], k2.c_star[-1])


def test_physical_signs():
    k = gd(PHI_G, TH_G, E_G)
    for f in ("pressure", "mu_s", "mu_b", "kappa_theta", "zeta0"):
        assert np.all(getattr(k, f) > 0), f
    assert np.all(k.zeta_U < 0)  # compression (div u < 0) raises the cooling rate
    assert np.all(k.mu_n > 0)


# ---------------------------------------------------------------- second transcription of s1.1-1.2

def _spec_reference(phi, theta, d, rho, e, chi, dchi):
    """docs/closures.md §4 retyped line by line in scalar Python (math), as a typo check of the module."""
    from math import pi, sqrt
    c = 32 * (1 - e) * (1 - 2 * e ** 2) / (81 - 17 * e + 30 * e ** 2 * (1 - e))
    p = 1 + 2 * (1 + e) * phi * chi
    z0 = (5 / 12) * chi * (1 - e ** 2) * (1 + 3 * c / 32)
    nu_eta = chi * (1 - (1 / 4) * (1 - e) ** 2) * (1 - c / 64)
    gam = (128 / (5 * pi)) * phi ** 2 * chi * (1 + e) * (1 - c / 32)
    eta_k = (1 - (2 / 5) * (1 + e) * (1 - 3 * e) * phi * chi) / (nu_eta - z0 / 2)
    eta = eta_k * (1 + (4 / 5) * phi * chi * (1 + e)) + (3 / 5) * gam
    nu_k = (chi / 3) * (1 + e) * (1 + (33 / 16) * (1 - e) + ((19 - 3 * e) / 1024) * c)
    kap_k = (2 / 3) * (1 + (1 / 2) * (1 + p) * c + (3 / 5) * phi * chi * (1 + e) ** 2
                       * (2 * e - 1 + ((1 / 2) * (1 + e) - 5 / (3 * (1 + e))) * c)) / (nu_k - 2 * z0)
    kap = (kap_k * (1 + (6 / 5) * phi * chi * (1 + e))
           + (256 / (25 * pi)) * phi ** 2 * chi * (1 + e) * (1 + 7 * c / 32))
    mu_k = 2 * ((1 + phi * dchi) * z0 * kap_k + (p / 3 + (2 / 3) * phi * (1 + e) * (chi + phi * dchi)) * c
                - (4 / 5) * phi * chi * (1 + (phi / 2) * dchi) * (1 + e)
                * (e * (1 - e) + (1 / 4) * (4 / 3 + e * (1 - e)) * c)) / (2 * nu_k - 3 * z0)
    mu = mu_k * (1 + (6 / 5) * phi * chi * (1 + e))
    m = rho * pi * d ** 3 / 6
    n = rho * phi / m
    eta0 = (5 / 16) * m * sqrt(theta / pi) / d ** 2
    kappa0 = (15 / 4) * eta0
    nu0 = (96 / 5) * (phi / d) * sqrt(theta / pi)
    nu_g = ((1 + e) / 48) * chi * (128 - 96 * e + 15 * e ** 2 - 15 * e ** 3
                                   + (c / 64) * (15 * e ** 3 - 15 * e ** 2 + 498 * e - 434))
    lam = (3 / 8) * ((1 - e) * (5 * e ** 2 + 4 * e - 1)
                     + (c / 12) * (159 * e + 3 * e ** 2 - 19 * e - 15 * e ** 3)) * (1 + e)
    c_d = ((4 / 15) * lam * phi * chi + (p - 1) * (2 / 3 - e) * c) / (
        z0 / 2 + nu_g + (5 * c / 64) * (1 + 3 * c / 64) * chi * (1 - e ** 2))
    zeta_u = -(1 - e) * (p - 1) + (5 / 32) * (1 - e ** 2) * (1 + 3 * c / 64) * chi * c_d
    return dict(pressure=rho * phi * theta * p, mu_s=eta0 * eta, mu_b=eta0 * gam,
                lambda_s=eta0 * gam - (2 / 3) * eta0 * eta, kappa_theta=kappa0 * kap,
                mu_n=theta * kappa0 / n * mu, zeta0=nu0 * z0, zeta_U=zeta_u, c_star=c)


@pytest.mark.parametrize("phi,theta,e", [(0.003, 0.05, 0.93), (0.04, 1.0, 0.6), (0.35, 2e-3, 0.85),
                                          (0.2, 0.3, 0.3)])
def test_matches_second_transcription_of_spec(phi, theta, e):
    # Same formulas, independently typed and evaluated in a different order: agreement to round-off.
    # lambda_s is a difference of close numbers when mu_b ~ 2/3 mu_s, hence the atol relative to mu_s.
    ref = _spec_reference(phi, theta, D, RHO_S, e, g0_cs(phi), dg0_cs(phi))
    k = gd(phi, theta, e)
    for f in FIELDS:
        atol = 1e-13 * ref["mu_s"] if f == "lambda_s" else 0.0
        np.testing.assert_allclose(getattr(k, f), ref[f], rtol=1e-12, atol=atol, err_msg=f)
