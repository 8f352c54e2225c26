"""MFIX's extra gas-solid GD_99 terms (docs/closures.md §4, §7), behind options.mfix_gas_terms (off)."""
import numpy as np
import pytest

import cohfipy as cf
from cohfipy.closures.exchange import koch_sangani_slip_source
from cohfipy.closures.kinetic import garzo_dufty_1999, gas_modified_transport
from cohfipy.closures.radial import carnahan_starling_derivative, carnahan_starling_g0
from cohfipy.physics import Physics

PHI, THETA, D, RHO = np.array([0.005, 0.01, 0.04]), 3e-5, 64e-6, 2500.0
G0 = carnahan_starling_g0(PHI)


def _kin(phi=PHI, theta=THETA, d=D, rho=RHO, e=0.9):
    return garzo_dufty_1999(phi, theta, d, rho, e, carnahan_starling_g0(phi), carnahan_starling_derivative(phi))


def test_no_drag_no_change():
    kin = _kin()
    mod = gas_modified_transport(kin, PHI, THETA, D, RHO, G0, 0.0)
    for name in ("mu_s", "mu_b", "lambda_s", "kappa_theta", "mu_n", "pressure", "zeta0"):
        np.testing.assert_allclose(getattr(mod, name), getattr(kin, name), rtol=1e-15, atol=0)


def test_drag_reduction_factors():
    """mu_s/mu_s0 = rho phi g0 theta / (rho phi g0 theta + 2 beta eta0/(rho phi)); 1.2 kappa0 for kappa."""
    beta = np.array([400.0, 800.0, 4000.0])
    kin, mod = _kin(), gas_modified_transport(_kin(), PHI, THETA, D, RHO, G0, beta)
    eta0 = 5 * np.sqrt(np.pi) / 96 * RHO * D * np.sqrt(THETA)      # the dilute viscosity, second form
    dense = RHO * PHI * G0 * THETA
    np.testing.assert_allclose(mod.mu_s / kin.mu_s, dense / (dense + 2 * beta * eta0 / (RHO * PHI)), rtol=1e-13)
    np.testing.assert_allclose(mod.mu_n / kin.mu_n, dense / (dense + 1.2 * beta * 3.75 * eta0 / (RHO * PHI)),
                               rtol=1e-13)
    np.testing.assert_allclose(mod.lambda_s, mod.mu_b - 2 / 3 * mod.mu_s, rtol=1e-13)
    assert np.all(mod.mu_s < 0.5 * kin.mu_s)   # at riser drag the reduction is strong, not cosmetic


def test_koch_sangani_units_and_hand_computation():
    # scaling L, T, M: S must scale as W m^-3 = M L^-1 T^-3
    L, T, M = 3.0, 0.5, 7.0
    args = (0.01, 0.27, D, 1.02, 1.8335e-5, RHO, THETA)
    scaled = (0.01, 0.27 * L / T, D * L, 1.02, 1.8335e-5 * M / (L * T), RHO * M / L**3, THETA * (L / T) ** 2)
    assert koch_sangani_slip_source(*scaled) == pytest.approx(koch_sangani_slip_source(*args) * M / (L * T**3),
                                                              rel=1e-13, abs=0)
    # By hand, S = K_slip/sqrt(theta), K_slip = 81 phi_i (mu_g |slip|)^2 / (g0 d^3 rho_s sqrt(pi)) (MFIX
    # source_granular_energy.f:785-797), at phi_i = 0.01, slip = 0.27 m/s, d = 64 um, g0 = 1.02,
    # mu_g = 1.8335e-5 Pa s, rho_s = 2500 kg/m^3, theta = 3e-5 m^2/s^2:
    #   mu_g slip = 4.95045e-6 Pa m;  squared 2.45069552e-11;  x 81 x 0.01 = 1.985063371e-11
    #   g0 d^3 rho_s sqrt(pi) = 1.02 * 2.62144e-13 * 2500 * 1.772453851 = 1.184827263e-9
    #   K_slip = 1.985063371e-11 / 1.184827263e-9 = 0.01675403186 kg s^-4
    #   sqrt(theta) = 0.005477225575 m/s;  S = 3.058853727 W m^-3
    assert 1.8335e-5 * 0.27 == pytest.approx(4.95045e-6, rel=1e-15)
    assert 81 * 0.01 * 4.95045e-6**2 == pytest.approx(1.985063371e-11, rel=1e-9)
    assert 1.02 * D**3 * RHO * np.sqrt(np.pi) == pytest.approx(1.184827263e-9, rel=1e-9)
    assert 1.985063371e-11 / 1.184827263e-9 == pytest.approx(0.01675403186, rel=1e-9)
    assert 0.01675403186 / np.sqrt(THETA) == pytest.approx(3.058853727, rel=1e-9)
    assert koch_sangani_slip_source(*args) == pytest.approx(3.058853727, rel=1e-9, abs=0)


def test_option_off_by_default_and_its_effect():
    assert cf.Options().mfix_gas_terms is False
    base = cf.run(cf.Scene(), "homogeneous").report
    on = cf.run(cf.apply_settings(cf.Scene(), ["options.mfix_gas_terms=true"]), "homogeneous").report
    # the slip production heats the particles (theta up ~10x here), so far fewer collisions stick
    assert on["theta"] > 3 * base["theta"]
    assert on["agglomerate_fraction"] < 0.5 * base["agglomerate_fraction"]


def test_transport_path_uses_modified_coefficients():
    scene = cf.apply_settings(cf.Scene(), ["options.mfix_gas_terms=true"])
    args = (7.0e10, 1.0e9, 3e-5, 0.27, 0.35, 0.08)
    on = Physics(scene).local(*args, transport=True).kinetic
    off = Physics(cf.Scene()).local(*args, transport=True).kinetic
    assert on.mu_s < off.mu_s and on.kappa_theta < off.kappa_theta and on.pressure == off.pressure
