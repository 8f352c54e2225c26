"""The shared physics core (cohfipy/physics.py): vector sources, arrays of cells, batches, energy.

References: one state computed by hand (the numbers written out below), conservation of particle
volume, mixture momentum and total energy, symmetry (rotating the horizontal plane, 1-D vs 3-D),
and scalar loops against array evaluation.
"""
import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cohfipy as cf
from cohfipy import homogeneous
from cohfipy.params import G_ACCEL
from cohfipy.physics import Physics


def stokes_drag(phi, phi_i, slip, d_i, rho_g, mu_g):
    """Stokes drag on each particle, beta_i = 18 mu_g phi_i / d_i^2 [kg m^-3 s^-1] (hand-checkable)."""
    return 18.0 * mu_g * phi_i / d_i**2 + 0.0 * slip


HAND = cf.Scene(closures={"drag": stokes_drag})
# the state (2 components: x, y) and the values computed by hand from docs/model.md §5 / docs/closures.md:
#   V1 = pi d^3/6 = 1.37258e-13 m^3, m1 = rho_s V1 = 3.43146e-10 kg
#   phi_1 = n1 V1 = 8.23550e-3, phi_2 = 2 n2 V1 = 5.49033e-4, phi = 8.78453e-3
#   g0 = (1 - phi/2)/(1 - phi)^3 = 1.022313
#   S_agg = 1 - exp(-va^2/(4 theta)) = 0.0918388, S_brk = exp(-vb^2/(2.6 theta)) = 0.715802 (vb = 1.502 va)
#   <e_eff> = e_int z e^z (K1(z) - K0(z)), z = va^2/(8 theta): 0.859050
#   N11 = 2 sqrt(pi) n1^2 d^2 g0 sqrt(theta) = 2.926928e11, N12 = n1 n2 pi d12^2 g0 sqrt(8 (1.3 theta)/pi) = 2.324274e10
#   R_agg = N11 S_agg = 2.688054e10, R_brk = N12 S_brk = 1.663721e10 [m^-3 s^-1]
#   beta_1 = 18 mu phi_1/d^2 = 663.5647, beta_2 = 18 mu phi_2/d_2^2 = 27.86797, d_2 = 2^(1/3) d
#   K21 = sqrt(2 pi)(1 + e) g0 d12^2 n1 n2 sqrt(mu12 m1 theta) = 5.308962 [kg m^-3 s^-1], mu12 = 2 m1/3
#   G = (rho_s phi + rho_g eps_g) g = 224.8727 Pa/m
#   mom_1,x = beta_1 (ugx - u1x) + K21 (u2x - u1x) + 2 m1 (R_brk u2x - R_agg u1x)          = -13.91370
#   mom_1,y = same in y + phi_1 G - rho_s phi_1 g                                         = -24.05678
#   mom_2,x = beta_2 (ugx - u2x) - K21 (u2x - u1x) - 2 m1 (...)                            =   0.921086
#   mom_2,y = same in y + phi_2 G - rho_s phi_2 g                                         =  -0.4921518
#   mom_g,x = -beta_1 (ugx - u1x) - beta_2 (ugx - u2x)                                     =  12.99261
#   mom_g,y = same + eps_g G - eps_g rho_g g                                              =  24.54894
#   n1 source -2 R_agg + 2 R_brk = -2.048667e10, n2 source R_agg - R_brk = 1.024334e10
#   K21 |u1 - u2|^2 = 0.03875542, m1 (R_agg + R_brk)|u1 - u2|^2 = 0.1090104,
#   J_gas = 3 (b1 + b2) theta = 0.06222894 W/m^3
N1, N2, THETA = 6.0e10, 2.0e9, 3e-5
U1, U2, UG = (0.02, 0.25), (-0.01, 0.17), (0.0, 0.52)


def _hand_sources(scene=HAND):
    phys = Physics(scene)
    G = phys.mean_pressure_gradient(N1 * phys.v_1 + N2 * phys.v_2)
    return phys, phys.sources(N1, N2, U1, U2, UG, THETA, G)


def test_one_state_by_hand():
    phys, src = _hand_sources()
    loc = src.local
    printed = dict(phi_1=8.23550e-3, phi_2=5.49033e-4, g0_11=1.022313, s_agg=0.0918388, s_brk=0.715802,
                   e_eff=0.859050, n_11=2.926928e11, n_12=2.324274e10, r_agg=2.688054e10, r_brk=1.663721e10,
                   beta_1=663.5647, beta_2=27.86797, k_21=5.308962, j_gas=0.06222894)
    for name, value in printed.items():
        assert float(getattr(loc, name)) == pytest.approx(value, rel=2e-6), name
    assert phys.mean_pressure_gradient(loc.phi) == pytest.approx(224.8727, rel=1e-6)
    expected = {"mom_1": (-13.91370, -24.05678), "mom_2": (0.921086, -0.4921518), "mom_g": (12.99261, 24.54894)}
    for name, (x, y) in expected.items():
        got = getattr(src, name)
        assert float(got[0]) == pytest.approx(x, rel=2e-6), name
        assert float(got[1]) == pytest.approx(y, rel=2e-6), name
    assert float(src.n_1) == pytest.approx(-2.048667e10, rel=2e-6)
    assert float(src.n_2) == pytest.approx(1.024334e10, rel=2e-6)
    # energy: gain K21 |u1 - u2|^2 (option transfer_heating = none), loss dissipation + J_gas
    assert float(src.energy_gain) == pytest.approx(0.03875542, rel=2e-6)
    # dissipation (3/2) rho_s phi theta zeta0 with zeta0 = (96/5)(phi/d) sqrt(theta/pi) (5/12) g0 (1 - e^2)(1 + 3c*/32),
    # c* = 32(1 - e)(1 - 2e^2)/(81 - 17e + 30e^2(1 - e)), e = <e_eff> = 0.859050: c* = -0.03087968,
    # zeta0 = 0.9063484 s^-1, (3/2) 2500 * 8.78453e-3 * 3e-5 * 0.9063484 = 8.957075e-4 W/m^3
    # (rel 5e-6: e_eff printed to 6 digits moves 1 - e^2 by up to 3e-6)
    dissipation = float(src.energy_loss - src.local.j_gas)
    assert dissipation == pytest.approx(8.957075e-4, rel=5e-6)
    assert float(src.local.zeta0) == pytest.approx(0.9063484, rel=5e-6)
    mixing = cf.apply_settings(HAND, ["options.transfer_heating=mixing"])
    _, src_m = _hand_sources(mixing)
    assert float(src_m.energy_gain) == pytest.approx(0.03875542 + 0.1090104, rel=2e-6)
    assert float(src_m.energy_loss) == float(src.energy_loss)


def test_signs_of_pressure_gradient_gravity_and_transfer():
    """phi_i G pushes every phase up; gravity pulls the solids down; the aggregation transfer takes
    momentum from singlets to doublets: each checked by switching it on alone."""
    phys = Physics(HAND)
    rest = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    src = phys.sources(N1, N2, *rest, THETA, 0.0)            # at rest, G = 0: only gravity
    assert float(src.mom_1[1]) == pytest.approx(-2500.0 * src.local.phi_1 * 9.81, rel=1e-12)
    assert float(src.mom_g[1]) == pytest.approx(-0.97 * src.local.eps_g * 9.81, rel=1e-12)
    src_g = phys.sources(N1, N2, *rest, THETA, 100.0)        # + G: each phase gets phi_i G upward
    assert float(src_g.mom_1[1] - src.mom_1[1]) == pytest.approx(src.local.phi_1 * 100.0, rel=1e-12)
    assert float(src_g.mom_2[1] - src.mom_2[1]) == pytest.approx(src.local.phi_2 * 100.0, rel=1e-12)
    # singlets moving at +1 m/s along x, doublets and gas at rest: aggregation carries 2 m1 R_agg u1
    # from phase 1 to phase 2 (drag and K21 subtracted using the printed coefficients)
    src_u = phys.sources(N1, N2, (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), THETA, 0.0)
    loc = src_u.local
    transfer = float(src_u.mom_2[0] - loc.k_21 * 1.0)
    assert transfer == pytest.approx(2 * phys.m_1 * float(loc.r_agg), rel=1e-12) and transfer > 0


def test_gas_free_scene_feels_neither_gravity_nor_G():
    phys = Physics(dataclasses.replace(HAND, gas=None))
    src = phys.sources(N1, N2, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), THETA, 1e3)
    assert all(float(m) == 0.0 for m in (*src.mom_1, *src.mom_2, *src.mom_g))


def _random_states(cells, components, seed=3):
    rng = np.random.default_rng(seed)
    n_1 = rng.uniform(2e10, 8e10, cells)
    n_2 = rng.uniform(1e8, 5e9, cells)
    theta = 10 ** rng.uniform(-6, -4, cells)
    u = [tuple(rng.normal(0, 0.2, cells) + (0.3 if k == min(1, components - 1) else 0) for k in range(components))
         for _ in range(3)]
    return n_1, n_2, theta, u


@pytest.mark.parametrize("components", [1, 2, 3])
def test_arrays_of_cells_equal_a_scalar_loop(components):
    """What the field solver does (one call on every cell) equals what the 0-D scene does (scalars)."""
    phys = Physics(cf.Scene())
    n_1, n_2, theta, (u_1, u_2, u_g) = _random_states(12, components)
    G = 220.0
    together = phys.sources(n_1, n_2, u_1, u_2, u_g, theta, G, transport=True)
    up = min(1, components - 1)   # the vertical component, as in _random_states
    for i in range(n_1.size):
        v_1, v_2, v_g = [c[i] for c in u_1], [c[i] for c in u_2], [c[i] for c in u_g]
        one = phys.sources(n_1[i], n_2[i], v_1, v_2, v_g, theta[i], G, transport=True)
        loc = one.local
        # Array and scalar paths may differ by a few ulp per term (a numpy build's SIMD pow/exp/sqrt
        # differ from libm by 1-4 ulp), and the sources are sums of terms that cancel up to ~100x at
        # these states (-2 R_agg + 2 R_brk, gain - loss, drag + exchange + transfer + weight). So each
        # source is compared to 1e-13 of the sum of its terms' magnitudes: >10x above that round-off,
        # far below any wrong or missing term (which moves a source by O(its terms)).
        rates = 2 * (abs(float(loc.r_agg)) + abs(float(loc.r_brk)))
        scales = dict(n_1=rates, n_2=rates,
                      energy=abs(float(one.energy_gain)) + abs(float(one.energy_loss)),
                      energy_gain=abs(float(one.energy_gain)), energy_loss=abs(float(one.energy_loss)))
        for name, scale in scales.items():
            assert float(getattr(together, name)[i]) == pytest.approx(float(getattr(one, name)), rel=0,
                                                                      abs=1e-13 * scale), name
        for k in range(components):
            # one scale for the three species in component k: every term of their momentum balances
            scale = (abs(float(loc.beta_1) * (v_g[k] - v_1[k])) + abs(float(loc.beta_2) * (v_g[k] - v_2[k]))
                     + abs(float(loc.k_21) * (v_2[k] - v_1[k]))
                     + 2 * phys.m_1 * (abs(float(loc.r_brk) * v_2[k]) + abs(float(loc.r_agg) * v_1[k])))
            if k == up:
                scale += (float(loc.phi_1) + float(loc.phi_2)) * (G + phys.rho_s * G_ACCEL) \
                    + float(loc.eps_g) * (G + phys.rho_g * G_ACCEL)
            for name in ("mom_1", "mom_2", "mom_g"):
                assert float(getattr(together, name)[k][i]) == pytest.approx(float(getattr(one, name)[k]), rel=0,
                                                                             abs=1e-13 * scale), (name, k)
        assert float(together.local.kinetic.mu_s[i]) == pytest.approx(float(one.local.kinetic.mu_s), rel=1e-13)


def test_vertical_only_equals_three_components_and_horizontal_rotation():
    phys = Physics(cf.Scene())
    n_1, n_2, theta, ((u1y,), (u2y,), (ugy,)) = _random_states(5, 1)
    one = phys.sources(n_1, n_2, (u1y,), (u2y,), (ugy,), theta, 220.0)
    zero = 0.0 * u1y
    three = phys.sources(n_1, n_2, (zero, u1y, zero), (zero, u2y, zero), (zero, ugy, zero), theta, 220.0)
    np.testing.assert_allclose(three.mom_1[1], one.mom_1[0], rtol=1e-15)
    np.testing.assert_allclose(three.energy, one.energy, rtol=1e-15)
    assert np.all(three.mom_1[0] == 0) and np.all(three.mom_g[2] == 0)
    # a horizontal slip along x or along z: the same coefficients, the same sources turned by 90 deg
    h = 0.05 + 0.0 * u1y
    along_x = phys.sources(n_1, n_2, (h, u1y, zero), (zero, u2y, zero), (zero, ugy, zero), theta, 220.0)
    along_z = phys.sources(n_1, n_2, (zero, u1y, h), (zero, u2y, zero), (zero, ugy, zero), theta, 220.0)
    np.testing.assert_allclose(along_x.mom_1[0], along_z.mom_1[2], rtol=1e-14)
    np.testing.assert_allclose(along_x.mom_1[1], along_z.mom_1[1], rtol=1e-14)
    np.testing.assert_allclose(along_x.energy, along_z.energy, rtol=1e-14)
    # and the drag sees the slip magnitude: |(0.05, w)|, not its vertical part alone
    loc = phys.local(n_1, n_2, theta, np.hypot(h, ugy - u1y), np.abs(ugy - u2y), np.hypot(h, u2y - u1y))
    np.testing.assert_allclose(along_x.local.beta_1, loc.beta_1, rtol=1e-14)


@pytest.mark.parametrize("components", [1, 3])
def test_transfer_heating_mixing_conserves_total_energy(components):
    """Without gas, at any state, d/dt (sum_i rho_s phi_i |u_i|^2/2 + (3/2) rho_s phi theta) equals minus
    the collisional dissipation with transfer_heating = mixing, and falls short of it by exactly
    m1 (R_agg + R_brk)|u1 - u2|^2 with 'none' (the seed's Eq. 25)."""
    for option in ("mixing", "none"):
        scene = cf.apply_settings(cf.Scene(gas=None), [f"options.transfer_heating={option}"])
        phys = Physics(scene)
        n_1, n_2, theta, (u_1, u_2, _) = _random_states(20, components, seed=11)
        zero = tuple(0.0 * c for c in u_1)
        src = phys.sources(n_1, n_2, u_1, u_2, zero, theta, 0.0)
        rho_phi_rate = (phys.m_1 * src.n_1, phys.m_2 * src.n_2)   # d(rho_s phi_i)/dt
        kinetic = sum(u_1[k] * src.mom_1[k] + u_2[k] * src.mom_2[k] for k in range(components))
        kinetic -= 0.5 * sum(c * c for c in u_1) * rho_phi_rate[0] + 0.5 * sum(c * c for c in u_2) * rho_phi_rate[1]
        total = kinetic + src.energy
        relative = sum((a - b) ** 2 for a, b in zip(u_1, u_2))
        moved = phys.m_1 * (src.local.r_agg + src.local.r_brk) * relative
        expected = -src.energy_loss - (0.0 if option == "mixing" else moved)
        np.testing.assert_allclose(total, expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(src.energy_loss)))
        assert np.all(moved > 0.1 * np.abs(src.energy_loss))   # the term is not negligible here


def test_gas_free_run_loses_energy_only_by_dissipation():
    """Integrated: a gas-free homogeneous scene started with singlets and doublets moving apart keeps
    its total energy up to the time integral of the collisional dissipation (mixing), to 1e-6."""
    scene = cf.apply_settings(cf.Scene(gas=None, solids_fraction=0.05, theta0=1e-5),
                              ["options.transfer_heating=mixing"])
    ode = homogeneous.HomogeneousODE(Physics(scene), 0.05)
    z0 = ode.initial(1e-5)
    z0[1] = 0.2                       # n_2 = 0.2 n_ref: 40 % of the particles in doublets
    z0[0] = 1.0 - 2 * 0.2
    z0[2], z0[3] = 0.03 * 0.6, -0.03 * 0.4   # M_i/m_ref: singlets up, doublets down, zero net momentum
    t = np.linspace(0.0, 0.05, 2001)
    sol = solve_ivp(ode, (0, 0.05), z0, method="Radau", t_eval=t, rtol=1e-11, atol=1e-14)
    n_1, n_2, u_1, u_2, _, theta = (np.ravel(q) for q in ode.unpack(sol.y))
    src, _ = ode.sources(sol.y)
    loss = np.ravel(src.energy_loss)
    rho, v1 = 2500.0, Physics(scene).v_1
    energy = 0.5 * rho * (n_1 * v1 * u_1**2 + 2 * n_2 * v1 * u_2**2) + 1.5 * rho * 0.05 * theta
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (loss[1:] + loss[:-1]) * np.diff(t))])
    assert np.max(np.abs(energy - energy[0] + dissipated)) < 1e-6 * energy[0]
    assert energy[-1] < 0.9 * energy[0] and np.max(u_1 - u_2) > 1e-3   # real dynamics, not a flat line


def test_batches_that_differ_in_materials_and_gas_equal_single_runs():
    """Every number that differs between scenes reaches its own scene in a batch (no hand-kept list)."""
    base = cf.Scene(end_time=0.3, numerics=cf.Numerics(rtol=1e-8))
    scenes = [base,
              dataclasses.replace(base, particles=cf.Particles(d=80e-6, rho=2200.0, e_int=0.9)),
              dataclasses.replace(base, gas=cf.Gas(rho=1.2, mu=1.9e-5, velocity=0.6), solids_fraction=0.02),
              dataclasses.replace(base, cohesion=cf.Cohesion(v_a_crit=0.5e-2, v_b_ratio=1.3, d12_ratio=1.1),
                                  theta0=3e-6)]
    together = homogeneous.run_batch(scenes)
    for scene, res in zip(scenes, together):
        alone = homogeneous.run(scene)
        for key in ("agglomerate_fraction", "entrainment_rate", "theta", "slip_doublet"):
            assert res.series[key][-1] == pytest.approx(alone.series[key][-1], rel=1e-5), (scene, key)
    # and they really differ (the batch did not take the first scene's constants)
    assert len({round(r.series["theta"][-1], 12) for r in together}) == len(scenes)


def test_the_chosen_radial_closure_reaches_the_kinetic_closures():
    """With radial = lebowitz, the Garzo-Dufty g0 is the one-size Lebowitz (Percus-Yevick) contact
    value (1 + phi/2)/(1 - phi)^2, and the pressure is Lun's rho phi theta (1 + 2 (1 + e) phi g0)."""
    phys = Physics(cf.Scene(closures={"radial": "lebowitz"}))
    dense = (1.2e12, 4e10, THETA, 0.3, 0.35, 0.08)   # phi = 0.17: the two g0 differ by 2 %
    loc = phys.local(*dense, transport=True)
    phi = float(loc.phi)
    g0 = (1 + phi / 2) / (1 - phi) ** 2
    assert float(loc.g0) == pytest.approx(g0, rel=1e-13)
    e = float(loc.e_eff)
    assert float(loc.kinetic.pressure) == pytest.approx(2500 * phi * THETA * (1 + 2 * (1 + e) * phi * g0), rel=1e-12)
    cs = Physics(cf.Scene()).local(*dense, transport=True)
    assert float(cs.g0) != pytest.approx(float(loc.g0), rel=1e-2)   # not Carnahan-Starling any more
    assert float(cs.g0) == pytest.approx((1 - phi / 2) / (1 - phi) ** 3, rel=1e-13)
    assert math.isfinite(float(loc.kinetic.mu_n))


def test_a_hamaker_given_cohesion_is_solved_once(monkeypatch):
    """Repeated Physics() of one material (sweeps, restarts) solve the two-particle collision once."""
    from cohfipy import collision

    collision._critical_velocity_of.cache_clear()
    calls = []
    real = collision.critical_velocity
    monkeypatch.setattr(collision, "critical_velocity", lambda **kw: calls.append(kw) or real(**kw))
    scene = cf.Scene(cohesion=cf.Cohesion(hamaker=1.0103e-19))
    first = Physics(scene)
    again = Physics(dataclasses.replace(scene, solids_fraction=0.02))
    assert len(calls) == 1 and first.v_a_crit == again.v_a_crit == pytest.approx(0.34e-2, rel=1e-3)
    Physics(dataclasses.replace(scene, particles=cf.Particles(E=20e6)))   # another material: solved anew
    assert len(calls) == 2


def test_sources_are_differentiable_by_complex_step():
    """The stability analysis differentiates Physics.sources by the complex step: every source's
    derivative with respect to every unknown (n_1, n_2, each velocity component, theta) equals a
    central difference, at a riser state with slips in every direction (away from zero slip)."""
    phys = Physics(cf.apply_settings(cf.Scene(), ["options.transfer_heating=mixing"]))
    base = dict(n_1=6.0e10, n_2=2.0e9, theta=3e-5)
    vel = dict(u_1=[0.02, 0.25, -0.01], u_2=[-0.01, 0.17, 0.015], u_g=[0.005, 0.52, 0.0])
    G = 224.87

    def outputs(s):
        return np.array([s.n_1, s.n_2, s.energy, *s.mom_1, *s.mom_2, *s.mom_g], dtype=complex)

    def evaluate(scalars, vectors):
        return outputs(phys.sources(scalars["n_1"], scalars["n_2"], vectors["u_1"], vectors["u_2"],
                                    vectors["u_g"], scalars["theta"], G, transport=True))

    reference = evaluate(base, vel)
    assert np.all(np.isreal(reference))
    unknowns = [("scalar", k, None) for k in base] + [("vector", k, i) for k in vel for i in range(3)]
    for kind, key, i in unknowns:
        value = base[key] if kind == "scalar" else vel[key][i]
        step = 1e-30 * max(abs(value), 1e-3)
        h = 1e-6 * max(abs(value), 1e-3)

        def at(delta):
            s, v = dict(base), {k: list(c) for k, c in vel.items()}
            if kind == "scalar":
                s[key] = s[key] + delta
            else:
                v[key][i] = v[key][i] + delta
            return evaluate(s, v)

        cs = np.imag(at(1j * step)) / step
        fd = np.real(at(h) - at(-h)) / (2 * h)
        scale = np.max(np.abs(fd)) + 1e-300
        # central differences carry h^2 truncation (~1e-12 relative) and ~eps/h round-off (~1e-10
        # of each output's size): 1e-6 of the largest derivative separates a lost imaginary part
        # (an O(1) error) from noise
        np.testing.assert_allclose(cs, fd, rtol=1e-5, atol=1e-6 * scale, err_msg=f"d/d {key}[{i}]")
        # the real part of a complex evaluation goes through complex pow/exp/sqrt, which need not
        # round like the real ones (SIMD real paths differ from libm by a few ulp), amplified by the
        # sources' cancellation (up to ~100x): 1e-13 (equal to the bit here), still far below what
        # a complex code path that computes something else (another branch or formula taken for
        # complex input) does to the real part
        assert np.real(at(1j * step)) == pytest.approx(np.real(reference), rel=1e-13, abs=0)


def test_rate_constants_give_the_reaction_rates():
    phys = Physics(cf.Scene())
    n_1, n_2, theta = np.array([6e10, 3e10, 0.0]), np.array([2e9, 0.0, 1e9]), np.array([3e-5, 1e-5, 2e-5])
    slip = np.full(3, 0.3)
    loc = phys.local(n_1, n_2, theta, slip, slip, 0.1 * slip)
    k_agg, k_brk = phys.rate_constants(loc, n_1, theta)
    np.testing.assert_allclose(k_agg * n_1, loc.r_agg, rtol=1e-14, atol=0)
    np.testing.assert_allclose(k_brk * n_2, loc.r_brk, rtol=1e-14, atol=0)
    assert k_brk[1] > 0 and k_agg[2] == 0.0   # finite where n_2 = 0; zero where there are no singlets
