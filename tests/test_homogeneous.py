"""Verification of the homogeneous (0-D) scene: analytic limits, invariants, steady balances."""
import dataclasses

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import homogeneous
from cohfipy import report as reporting
from cohfipy.closures.kinetic import cooling_rate
from cohfipy.closures.radial import carnahan_starling_g0
from cohfipy.params import G_ACCEL
from cohfipy.physics import Physics

TIGHT = cf.Numerics(rtol=1e-9, samples=201)


@pytest.fixture(scope="module")
def riser():
    """The paper's riser at phi = 0.01, v_a,crit = 0.34 cm/s, integrated tightly."""
    return homogeneous.run(cf.Scene(numerics=TIGHT))


@pytest.mark.parametrize("e_int", [0.97, 0.8])
def test_haff_law(e_int):
    """Non-cohesive granular gas: theta = theta0 / (1 + zeta0(theta0) t / 2)^2 (Haff 1983)."""
    phi, theta0, d = 0.1, 1e-3, 64e-6
    scene = cf.Scene(gas=None, particles=cf.Particles(e_int=e_int), cohesion=cf.Cohesion(v_a_crit=0.0),
                     solids_fraction=phi, theta0=theta0, end_time=1.0, numerics=TIGHT)
    res = homogeneous.run(scene)
    zeta0 = cooling_rate(phi, theta0, d, e_int, carnahan_starling_g0(phi))
    exact = theta0 / (1.0 + 0.5 * zeta0 * res.time) ** 2
    # rtol = 1e-9 per step accumulates to well below 1e-6 over the run
    np.testing.assert_allclose(res.series["theta"], exact, rtol=1e-6, atol=0)
    assert exact[-1] < 0.05 * theta0   # theta falls ~100-fold: real cooling, not a flat line
    assert np.all(res.series["agglomerate_fraction"] == 0.0)


def test_particle_volume_and_momentum_conserved(riser):
    # n1 + 2 n2 and the mixture momentum are linear invariants of the integrator: round-off only
    assert np.max(np.abs(riser.series["particle_volume"] - 1.0)) < 1e-12
    scale = 2500.0 * 0.01 * 1.0   # rho_s phi x 1 m/s [kg m^-2 s^-1]
    assert np.max(np.abs(riser.series["mixture_momentum"])) < 1e-12 * scale
    assert riser.series["agglomerate_fraction"][-1] > 0.05   # while real exchange happened


def test_steady_force_balance(riser):
    """At steady state the drag on the solids carries their buoyant weight:
    beta_1 slip_1 + beta_2 slip_2 = phi eps_g (rho_s - rho_g) g."""
    assert riser.report["steady"]
    s = riser.series
    drag = s["beta_1"][-1] * s["slip_singlet"][-1] + s["beta_2"][-1] * s["slip_doublet"][-1]
    weight = 0.01 * 0.99 * (2500.0 - 0.97) * G_ACCEL
    assert drag == pytest.approx(weight, rel=1e-6, abs=0)   # steady to ~1e-8 (report)


def test_steady_state_has_no_net_aggregation_and_no_heating(riser):
    """At the steady end state n_2 and theta no longer change: over the last 10 % of the run they
    drift by less than 1e-5 of the amount that aggregation and heating would change them in that
    time (R_agg t and energy_gain t / (1.5 rho phi)) if nothing balanced them."""
    s, t = riser.series, riser.time
    last = t >= 0.9 * t[-1]
    span = t[-1] - t[last][0]
    phys = Physics(riser.scene)
    # each term alone would move n_2 by R_agg span and theta by gain span/(1.5 rho phi)
    theta_gross = s["energy_gain"][-1] * span / (1.5 * 2500.0 * 0.01)
    assert np.ptp(s["theta"][last]) < 1e-5 * theta_gross
    n_2 = s["n_2"][last]
    loc = phys.local(s["n_1"][-1], s["n_2"][-1], s["theta"][-1], s["slip_singlet"][-1], s["slip_doublet"][-1],
                     abs(s["u_1"][-1] - s["u_2"][-1]))
    assert np.ptp(n_2) < 1e-5 * loc.r_agg * span
    assert s["energy_loss"][-1] == pytest.approx(s["energy_gain"][-1], rel=1e-5)


def test_lab_frame(riser):
    assert riser.series["u_g"][-1] == pytest.approx(0.515, rel=1e-12)
    sup = homogeneous.run(cf.apply_settings(cf.Scene(), ["options.gas_velocity_kind=superficial"]))
    assert 0.99 * sup.report["u_g"] == pytest.approx(0.515, rel=1e-12)
    # a frame shift moves every phase alike: slips are frame independent
    assert sup.report["slip_singlet"] == pytest.approx(riser.report["slip_singlet"], rel=1e-5)
    # J_s = rho_s (phi1 u1 + phi2 u2) in the lab frame
    s = riser.series
    v1 = s["n_1"][-1] * np.pi * 64e-6**3 / 6
    v2 = 2 * s["n_2"][-1] * np.pi * 64e-6**3 / 6
    assert riser.report["entrainment_rate"] == pytest.approx(2500 * (v1 * s["u_1"][-1] + v2 * s["u_2"][-1]), rel=1e-12)


def test_non_cohesive_riser_makes_no_doublets():
    res = homogeneous.run(cf.Scene(cohesion=cf.Cohesion(v_a_crit=0.0), end_time=0.5))
    # no source of doublets at all: only Newton-iteration round-off (~1e-18 of n_ref, far below the
    # integrator's atol of 1e-7) remains, never negative in the report
    f = res.series["agglomerate_fraction"]
    assert np.max(f) < 1e-15 and np.min(f) >= 0.0
    assert res.report["e_eff"] == pytest.approx(0.97, rel=1e-12)


def test_uniform_non_cohesive_riser_cools_to_the_floor():
    """Without doublets nothing heats a uniform monodisperse riser: theta decays (the gas damps it
    at 2 beta/(rho_s phi) ~ 75 s^-1) to numerics.theta_floor and stays there, finite, and says so."""
    res = homogeneous.run(cf.Scene(cohesion=cf.Cohesion(v_a_crit=0.0)))
    theta = res.series["theta"]
    floor = res.scene.numerics.theta_floor
    assert np.all(np.isfinite(theta)) and np.min(theta) >= floor * (1 - 1e-2)   # rtol 1e-4 undershoot
    assert res.report["theta"] == pytest.approx(floor, rel=1e-6)
    assert res.report["steady"] and any("theta_floor" in note for note in res.report["notes"])


def test_converged_in_rtol(riser):
    """The default tolerance reproduces the tight run (the default is what users get)."""
    default = homogeneous.run(cf.Scene())
    for key in ("agglomerate_fraction", "entrainment_rate", "theta"):
        assert default.report[key] == pytest.approx(riser.report[key], rel=1e-4)


def test_vectorised_rhs_matches_columns():
    ode = homogeneous.HomogeneousODE(Physics(cf.Scene()), 0.01)
    rng = np.random.default_rng(1)
    z = np.array([[0.9, 0.05, 0.02, 0.001, -0.01, np.log(3e-5)]]).T * (1 + 0.1 * rng.random((6, 4)))
    together = ode(0.0, z)
    # Same formulas on a column vs the 6x4 block: only round-off may differ, and a numpy build's SIMD
    # transcendentals can move array results by a few ulp. The n rows are differences
    # -2 R_agg + 2 R_brk that cancel up to ~5x, so rtol 1e-12 keeps a >100x margin; mixing up
    # columns (the bug this guards against) gives O(1) relative errors.
    for j in range(4):
        np.testing.assert_allclose(ode(0.0, z[:, j]), together[:, j], rtol=1e-12, atol=0)


def _run(**sets):
    return homogeneous.run(cf.apply_settings(cf.Scene(), sets)).report


def test_options_move_results_in_documented_directions(riser):
    base = riser.report
    # seed-literal counts 1-1 collisions twice and 1-2 sqrt(2) times: more aggregation
    assert _run(**{"options.collision_rates": "seed-literal"})["agglomerate_fraction"] > base["agglomerate_fraction"]
    # without gas damping the granular temperature is higher, so fewer collisions stick
    no_j = _run(**{"options.energy_exchange": "none"})
    assert no_j["theta"] > base["theta"] and no_j["agglomerate_fraction"] < base["agglomerate_fraction"]
    # the exact collision integral exchanges more singlet-doublet momentum than IA: hotter
    assert _run(**{"closures.solids_drag": "shifted_maxwellian"})["theta"] > base["theta"]
    # more cohesion, more agglomerates, less entrainment (seed Fig. 2)
    more = _run(**{"cohesion.v_a_crit": 0.59e-2})
    assert more["agglomerate_fraction"] > base["agglomerate_fraction"]
    assert more["entrainment_rate"] < base["entrainment_rate"]


def test_hamaker_drives_v_a_crit():
    scene = cf.Scene(cohesion=cf.Cohesion(hamaker=1.0103e-19), end_time=0.2)
    rep = homogeneous.run(scene).report
    assert rep["v_a_crit"] == pytest.approx(0.34e-2, rel=1e-3)   # pinned in test_collision
    assert rep["v_b_crit"] == pytest.approx(1.502 * rep["v_a_crit"], rel=1e-12)
    assert rep["hamaker"] == 1.0103e-19


def test_unsteady_run_is_flagged_and_reports_window_means():
    res = homogeneous.run(cf.Scene(end_time=0.05))   # still in the transient
    rep, s, t = res.report, res.series, res.time
    assert rep["steady"] is False
    assert max(rep["relative_change"].values()) > 1e-3
    # the reported value is the mean over the last half of the run (options.averaging_window)
    window = t >= 0.025
    assert rep["average_window"] == [pytest.approx(0.025), 0.05]
    assert rep["agglomerate_fraction"] == pytest.approx(np.mean(s["agglomerate_fraction"][window]), rel=1e-12)
    assert rep["std"]["theta"] == pytest.approx(np.std(s["theta"][window]), rel=1e-12)
    assert rep["agglomerate_fraction"] < s["agglomerate_fraction"][-1]   # still rising: mean < final
    assert "not steady" in rep["reported_as"] and rep["notes"]


def test_batched_sweep_matches_individual_runs(models_dir):
    """One vectorised integration of many scenes = each scene alone, to the integrator tolerance."""
    import os

    m = cf.load_model(os.path.join(models_dir, "case2.py"))
    # tight tolerance: phi = 0.00225 is still drifting at t = 2 s, so its end state carries the
    # integration error itself (2e-5 at the default rtol 1e-4)
    scenes = [dataclasses.replace(s, numerics=cf.Numerics(rtol=1e-7)) for _, s in m.sweep.scenes(m.scene)][::3]
    together = homogeneous.run_batch(scenes)
    for scene, res in zip(scenes, together):
        alone = homogeneous.run(scene)
        for key in ("agglomerate_fraction", "entrainment_rate", "theta", "slip_doublet"):
            # rtol 1e-7 per step; the steady end state is an attractor, so both land within ~1e-6
            assert res.report[key] == pytest.approx(alone.report[key], rel=1e-5)
    assert together[0].stats["batch_size"] == len(scenes)


def test_batch_refuses_mixed_closures():
    with pytest.raises(ValueError):
        homogeneous.run_batch([cf.Scene(), cf.Scene(closures={"drag": "wen_yu"})])


def _summary(**series):
    t = np.linspace(0.0, 2.0, 401)
    full = {key: np.broadcast_to(np.asarray(value, dtype=float), t.shape) for key, value in series.items()}
    return reporting.summarise(t, full, steady_tolerance=1e-3, averaging_window=0.5, floors={"theta": 1e-20})


def test_the_steady_verdict_judges_only_what_exists():
    """A drifting doublet slip decides nothing when there are no doublets, and decides the verdict as
    soon as doublets hold a measurable share; theta within 10x its floor is the floor, not the flow."""
    drift = np.linspace(0.2636, 0.2596, 401)           # 1.5e-2 relative over the run, 3.9e-3 over the last quarter
    flat = dict(entrainment_rate=5.0, slip_singlet=0.27, theta=1e-20)
    empty = _summary(agglomerate_fraction=0.0, slip_doublet=drift, **flat)
    assert empty["steady"] and "slip_doublet" in empty["not_judged"] and "theta" in empty["not_judged"]
    present = _summary(agglomerate_fraction=0.1, slip_doublet=drift, **flat)
    assert not present["steady"] and present["relative_change"]["slip_doublet"] > 1e-3
    # theta on its floor with the integrator's 1e-2 noise: not judged; the same relative noise at a
    # theta of the flow (1e-5 m^2/s^2) is judged and is unsteady
    noisy = 1.0 + 1e-2 * np.sin(np.linspace(0.0, 40.0, 401))
    assert _summary(agglomerate_fraction=0.1, slip_doublet=0.35, **{**flat, "theta": 1e-20 * noisy})["steady"]
    warm = _summary(agglomerate_fraction=0.1, slip_doublet=0.35, **{**flat, "theta": 1e-5 * noisy})
    assert not warm["steady"] and "theta" not in warm["not_judged"]
