"""The linear stability analysis (cohfipy/stability.py) against independent references.

* k -> 0 (horizontal): the eigenvalues contain those of the homogeneous scene's Jacobian at its
  steady state (a second method: the 0-D right-hand side differentiated in its own variables).
* Long vertical waves, theta frozen, monodisperse, non-cohesive: the slow root is the kinematic
  wave, s = -i k c_k with c_k = phi w + phi (1 - phi)(dF/dphi - (1 - 2 phi)(rho_s - rho_g) g)/(dF/dw)
  in the solids' frame (F = beta w the drag per volume, w the slip), from the drag closure alone.
* The whole dispersion relation of that case equals the two-fluid quadratic in s, derived here
  by eliminating the pressure by hand (written out below).
"""

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import homogeneous
from cohfipy.physics import Physics
from cohfipy.stability import Linearization

G_ACC = 9.81


def test_long_horizontal_waves_have_the_homogeneous_eigenvalues():
    scene = cf.Scene(solids_fraction=0.02)
    lin = Linearization(scene)
    s, _ = lin.eigen((1e-6, 0.0, 0.0))
    phys = Physics(scene)
    ode = homogeneous.HomogeneousODE(phys, 0.02)
    b = lin.base
    z = np.array([b.n_1 / ode.n_ref, b.n_2 / ode.n_ref, phys.rho_s * b.n_1 * phys.v_1 * b.u[0] / ode.m_ref,
                  phys.rho_s * 2 * b.n_2 * phys.v_1 * b.u[1] / ode.m_ref,
                  phys.rho_g * (1 - 0.02) * b.u[2] / ode.m_ref, np.log(b.theta)])
    jac = np.zeros((6, 6))
    for j in range(6):
        zz = z.astype(complex)
        zz[j] += 1e-30j
        jac[:, j] = np.ravel(np.imag(ode(0.0, zz))) / 1e-30
    for value in np.linalg.eigvals(jac):
        if abs(value) < 1e-3:          # the two conserved quantities (particle volume, momentum)
            continue
        assert np.min(np.abs(s - value)) < 1e-6 * abs(value), value


@pytest.fixture(scope="module")
def two_fluid():
    """A non-cohesive riser (no doublets) with theta frozen, in a tall box (long waves)."""
    scene = cf.apply_settings(cf.Scene(solids_fraction=0.05), {"cohesion.v_a_crit": 0.0})
    lin = Linearization(scene, freeze_theta=True)
    phys = Physics(scene)
    phi, (u0, _, v0) = scene.solids_fraction, lin.base.u
    w0 = v0 - u0

    def force(p, w):   # F = beta(phi, w) w, monodisperse: phi_i = phi
        return phys.drag(p, p, w, phys.d_1, phys.rho_g, phys.mu_g) * w

    h = 1e-30
    f_phi = np.imag(force(phi + 1j * h * phi, w0)) / (h * phi)
    f_w = np.imag(force(phi, w0 + 1j * h * w0)) / (h * w0)
    return lin, phys, phi, u0, v0, w0, f_phi, f_w


def test_steady_drag_carries_the_buoyant_weight(two_fluid):
    lin, phys, phi, u0, v0, w0, f_phi, f_w = two_fluid
    weight = phi * (1 - phi) * (phys.rho_s - phys.rho_g) * G_ACC
    assert phys.drag(phi, phi, w0, phys.d_1, phys.rho_g, phys.mu_g) * w0 == pytest.approx(weight, rel=1e-6)


def test_long_waves_are_kinematic_waves(two_fluid):
    lin, phys, phi, u0, v0, w0, f_phi, f_w = two_fluid
    dr = phys.rho_s - phys.rho_g
    c_k = phi * w0 + phi * (1 - phi) * (f_phi - (1 - 2 * phi) * dr * G_ACC) / f_w   # solids frame
    for length in (10.0, 30.0):
        k = 2 * np.pi / length
        s, vec = lin.eigen((0.0, k, 0.0))
        density = np.abs(vec[0]) / np.linalg.norm(vec / lin.scales()[:, None], axis=0)
        slow = s[np.argmax(density)]          # the kinematic root: the one that moves phi
        assert abs(slow) < 0.5 and density.max() > 0.1
        speed = -slow.imag / k - u0                          # back to the solids' frame
        assert speed == pytest.approx(c_k, rel=2e-3), (length, speed, c_k)
        assert abs(slow.real) < 0.05 * abs(slow.imag)        # nearly neutral at long waves


def test_dispersion_relation_is_the_two_fluid_quadratic(two_fluid):
    """Monodisperse, theta frozen (no solids stress), 1-D vertical waves exp(i k y + s t):
        (s + i k u0) phi' = -i k phi u',   phi u' + eps v' - w0 phi' = 0  (volume constraint)
        rho_s phi (s + i k u0) u' = -i k phi p' + (G - rho_s g) phi' + dF
        rho_g eps (s + i k v0) v' = -i k eps p' - (G - rho_g g) phi' - (4/3) k^2 eps mu_g v' - dF
    with dF = F_phi phi' + F_w (v' - u'). Dividing the momenta by phi and eps and subtracting
    removes p'; with phi' = a u', v' = b u' it is one equation D(s) u' = 0, and (s + i k u0) D(s)
    is a quadratic in s, whose two roots must be eigenvalues of the full analysis."""
    lin, phys, phi, u0, v0, w0, f_phi, f_w = two_fluid
    eps, rs, rg, mu = 1 - phi, phys.rho_s, phys.rho_g, phys.mu_g
    G = lin.base.G
    for length in (0.0144, 0.05):
        k = 2 * np.pi / length

        def quadratic(s):
            a = -1j * k * phi / (s + 1j * k * u0)
            b = (-phi + w0 * a) / eps
            df = f_phi * a + f_w * (b - 1)
            left = rs * (s + 1j * k * u0) - rg * (s + 1j * k * v0) * b
            right = ((G - rs * G_ACC) * a + df) / phi + ((G - rg * G_ACC) * a + 4 / 3 * k * k * eps * mu * b + df) / eps
            return (s + 1j * k * u0) * (left - right)

        nodes = np.array([0.0, 1.0, -1.0j]) * 10.0
        vandermonde = np.array([[x * x, x, 1.0] for x in nodes])     # exact: a polynomial of degree 2
        coeffs = np.linalg.solve(vandermonde, [quadratic(x) for x in nodes])
        assert abs(quadratic(37.0 + 11j) - np.polyval(coeffs, 37.0 + 11j)) < 1e-9 * abs(quadratic(37.0 + 11j))
        roots = np.roots(coeffs)
        s, _ = lin.eigen((0.0, k, 0.0))
        for root in roots:
            assert np.min(np.abs(s - root)) < 1e-6 * max(abs(root), 1.0), (length, root, s)


def _shear_critical_length(e_int, phi):
    """The box length [m] at which the shear (vortex) mode of the homogeneous cooling state turns
    unstable, from the linear analysis: its transverse eigenvalue s(k) (velocities along x, k along
    y) plus zeta/2 (velocities scaled by the thermal speed, which the cooling drains at zeta/2)."""
    from scipy.optimize import brentq

    from cohfipy.stability.linear import U1, BaseState

    scene = cf.apply_settings(cf.Scene(gas=None, solids_fraction=phi),
                              {"cohesion.v_a_crit": 0.0, "particles.e_int": e_int})
    phys = Physics(scene)
    theta = 1e-3
    lin = Linearization(scene, BaseState(phi / phys.v_1, 0.0, (0.0, 0.0, 0.0), theta, 0.0, phi))
    zeta = -lin.local[11] / (1.5 * phys.rho_s * phi * theta)      # Haff: d theta/dt = -zeta theta

    def scaled_shear_rate(k):
        s, vec = lin.spectra(np.array([[0.0, k, 0.0]]), vectors=True)
        shear = np.argmax(np.abs(vec[0, U1]) / np.linalg.norm(vec[0], axis=0))   # the u_1x mode
        return s[0, shear].real + zeta / 2

    k_c = brentq(scaled_shear_rate, 1e-3, 1e7, xtol=1e-12, rtol=1e-12)
    return 2 * np.pi / k_c, lin.kinetic.mu_s / (phys.rho_s * phi), zeta, phys, theta


def test_homogeneous_cooling_shear_mode_turns_unstable_at_the_kinetic_theory_length():
    """Granular gas, no gas, no cohesion: the vortex mode of the HCS is unstable in boxes longer
    than L_c = 2 pi sqrt(nu*/(zeta*/2)) in reduced units (time 1/nu_0, nu_0 = n T/eta_0 with
    eta_0 = 5 sqrt(m T/pi)/(16 d^2) the dilute viscosity; length v_0/nu_0, v_0 = sqrt(2T/m));
    nu* and zeta* from the Garzo-Dufty closure. Independently of the closure's details: in the
    nearly elastic dilute gas zeta ~ (1 - e^2) and nu does not depend on e, so L_c scales as
    (1 - e^2)^(-1/2)."""
    for phi in (1e-3, 0.1, 0.3):
        length, nu, zeta, phys, theta = _shear_critical_length(0.9, phi)
        n, m, d = phi / phys.v_1, phys.m_1, phys.d_1
        temperature = m * theta
        eta_0 = 5 * np.sqrt(m * temperature / np.pi) / (16 * d**2)
        nu_0 = n * temperature / eta_0
        v_0 = np.sqrt(2 * temperature / m)
        nu_star, zeta_star = nu * nu_0 / v_0**2, zeta / nu_0
        assert length * nu_0 / v_0 == pytest.approx(2 * np.pi * np.sqrt(nu_star / (zeta_star / 2)), rel=1e-6)
    l_99, _, _, _, _ = _shear_critical_length(0.99, 1e-3)
    l_96, _, _, _, _ = _shear_critical_length(0.96, 1e-3)
    assert l_96 / l_99 == pytest.approx(np.sqrt((1 - 0.99**2) / (1 - 0.96**2)), rel=0.05)
