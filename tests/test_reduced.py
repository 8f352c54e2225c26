"""The reduced models (docs/reduced.md): the algebraic granular energy of the field scenes.

It replaces the granular energy balance by its local equilibrium, heating = cooling in each cell.
The checks:
- at a uniform state, its theta is the root of the homogeneous sources, found by a second method
  (scipy's brentq on Physics.sources);
- it reproduces the full balance where the dropped terms are small: it drops the transient,
  convection, conduction and density-gradient flux, N, and linearising heating - cooling about
  the equilibrium gives |d ln theta| = (N / cooling) / |s|, with s = d ln(heating / cooling) /
  d ln theta. s is -1 where collisional dissipation (theta^(3/2)) balances heating (theta^(1/2)),
  and -1/2 where J_gas (theta) does, so |d ln theta| <= 2 x the dropped share;
- it is flagged where the dropped terms are not small.
"""
import dataclasses
import os

import numpy as np
import pytest
from scipy.optimize import brentq

import cohfipy as cf
from cohfipy.fields import context, energy, population
from cohfipy.fields import run as field_run
from cohfipy.fields.grid import Grid
from cohfipy.fields.state import FieldState
from cohfipy.physics import Physics
from cohfipy.stability.linear import base_state


RISER = cf.load_model(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models",
                                   "riser.py")).scene


def scene(phi, end_time, cells, model="algebraic"):
    """The paper's riser (models/riser.py) as a seeded column of ``cells``."""
    return cf.apply_settings(RISER, {"solids_fraction": phi, "perturbation": 0.0,
        "options.granular_energy": model, "end_time": end_time, "box.cells": f"1,{cells},1",
        "numerics.frames": 1})


def test_at_a_uniform_state_its_theta_is_the_root_of_the_local_sources():
    sc = scene(0.04, 0.01, 2)
    res = field_run.run(sc, "1d")
    st = res.state
    theta = float(st.theta[0])
    assert np.ptp(st.theta) <= 1e-12 * theta      # uniform, no perturbation
    ph = Physics(sc)
    G = ph.mean_pressure_gradient(sc.solids_fraction)
    u = [tuple(st.u[k][c][:1] for c in range(len(st.u[k]))) for k in range(3)]

    def balance(th):      # gain - loss of the homogeneous sources, the same state, another theta
        src = ph.sources(st.n_1[:1], st.n_2[:1], u[0], u[1], u[2], np.array([th]), G,
                         phi=np.array([sc.solids_fraction]), transport=True)
        return float(src.energy[0])

    root = brentq(balance, theta / 10, theta * 10, xtol=1e-16, rtol=1e-13)
    # each step ends when its last Newton update changes theta by less than the sweep tolerance;
    # the update converges faster than linearly, so what is left is below that update
    assert abs(theta / root - 1) < sc.numerics.sweep_tolerance
    # and it is the homogeneous scene's steady state (which integrates the full balance to it),
    # to that scene's integrator tolerance
    hom = base_state(dataclasses.replace(sc, end_time=field_run.WARM_START_TIME,
                                         options=dataclasses.replace(sc.options, granular_energy="transport")))
    assert abs(theta / hom.theta - 1) < 1e-4
    assert any("within its limit" in n for n in res.report["notes"])


#: the seeded column at phi = 0.04 from its uniform steady state: its wave grows, and with it the
#: terms the reduced models drop (0.1 % at first, above 10 % once the column is structured, by 0.3 s)
COMPARED_AT, FLAGGED_BY = 0.15, 0.3


@pytest.fixture(scope="module")
def column():
    """(the seeded start, the full model's state at COMPARED_AT)."""
    full = scene(0.04, COMPARED_AT, 112, model="transport")
    start = FieldState.steady(Grid.of(full.box, "1d"), base_state(dataclasses.replace(full, end_time=2.0)),
                              dt=full.numerics.dt_initial, perturbation=1e-4)
    return full, start, field_run.run(full, "1d", initial=start.copy()).state


def run_reduced(column, setting):
    """The reduced run to FLAGGED_BY from the column's start: (its result, its state at COMPARED_AT,
    its dropped share up to COMPARED_AT after the first step, which carries the start's own
    departure from the grid's equilibrium)."""
    full, start, _ = column
    sc = cf.apply_settings(full, {**setting, "end_time": FLAGGED_BY})
    kept = {}

    def keep(st, stats):
        if "state" not in kept and st.t >= COMPARED_AT * (1 - 1e-12):
            kept["state"] = st.copy()

    res = field_run.run(sc, "1d", initial=start.copy(), on_step=keep)
    return res, kept["state"]


def reference_context(full, reference):
    """The closures of the full model's state at COMPARED_AT (the weights of the shares' sums)."""
    ph = Physics(full)
    return context.build(ph, reference, reference, 1.0, ph.mean_pressure_gradient(0.04), 0.04)


def weighted_mean(weight, x) -> float:
    return float(np.sum(weight * x) / np.sum(weight))


def dropped_early(res, key):
    t, share = res.time, np.asarray(res.series[key])
    return share[(t > t[1]) & (t <= COMPARED_AT * (1 + 1e-12))]


def test_the_algebraic_energy_follows_the_full_balance_within_twice_the_share_it_drops_and_is_flagged_beyond(column):
    full, _, reference = column
    reduced, at = run_reduced(column, {"options.granular_energy": "algebraic"})
    early = dropped_early(reduced, "energy_dropped_share")
    assert 1e-4 < early.max() < energy.DROPPED_LIMIT
    difference = np.abs(np.log(at.theta / reference.theta))
    # the share is a box measure, sum |N| / sum(cooling): weigh each cell's difference alike
    ctx = reference_context(full, reference)
    weighted = weighted_mean(energy.local_balance(ctx, ctx.src, reference.theta)[1], difference)
    assert weighted <= 2 * early.max()
    # but the two do differ: the algebraic form is not the full one in disguise
    assert weighted > 1e-2 * early.max()
    assert reduced.series["energy_dropped_share"][-1] > energy.DROPPED_LIMIT
    assert any(n.startswith("algebraic granular energy does not hold here") for n in reduced.report["notes"]), \
        reduced.report["notes"]


def test_the_population_at_equilibrium_follows_the_full_one_within_the_share_it_drops_and_is_flagged_beyond(column):
    """At fixed q = n_1 + 2 n_2 the reaction R = R_agg - R_brk relaxes n_2 at the rate
    lambda = -dR/dn_2 = 4 k_agg + k_brk (R_agg = k_agg n_1 with k_agg ~ n_1, dn_1/dn_2 = -2);
    the dropped transport N_2 moves n_2 off the split by N_2 / lambda, and at the split
    lambda n_2 = 4 k_agg n_2 + R_agg >= R_agg: |d ln n_2| <= N_2 / R_agg, the share it drops
    (weighted by R_agg, as the share is)."""
    full, _, reference = column
    reduced, at = run_reduced(column, {"options.population": "equilibrium"})
    early = dropped_early(reduced, "population_dropped_share")
    assert 1e-4 < early.max() < population.DROPPED_LIMIT
    difference = np.abs(np.log(at.n_2 / reference.n_2))
    ctx = reference_context(full, reference)
    weighted = weighted_mean(ctx.k_agg * reference.n_1, difference)   # weighted by R_agg
    assert weighted <= early.max()
    assert weighted > 1e-2 * early.max()
    # the total is the full model's: what the split moves is the doublets' share, not the particles
    q = lambda st: st.n_1 + 2 * st.n_2   # noqa: E731
    assert np.sum(q(at)) == pytest.approx(np.sum(q(reference)), rel=1e-12)
    assert reduced.series["population_dropped_share"][-1] > population.DROPPED_LIMIT
    assert any(n.startswith("population at equilibrium does not hold here") for n in reduced.report["notes"]), \
        reduced.report["notes"]


def test_the_homogeneous_scene_says_it_integrates_the_full_balance():
    sc = cf.apply_settings(RISER, {"solids_fraction": 0.04, "options.granular_energy": "algebraic"})
    from cohfipy import homogeneous

    res = homogeneous.run(sc)
    assert any("field-scene reduction" in n for n in res.report["notes"])
    assert res.report["steady"]


def test_a_failed_algebraic_step_names_a_runaway_theta_as_its_cause():
    """The seeded column at phi = 0.04 with the algebraic form stops at 0.365 s (benchmarks/
    structured.py, 1d_phi0.04_algebraic): a void cell at phi = 0.002 took theta to 2.8e6 m^2/s^2.
    The failure says so; a failure at an ordinary theta does not blame the reduced model."""
    from cohfipy.fields.coupling import HOT_THETA, StepStats, Stepper

    stepper = Stepper.__new__(Stepper)   # only its record of the failed attempt is read
    stepper._attempt = StepStats(hottest=(5.8e5, 100, 1.2e-6))
    hint = stepper._algebraic_hint()
    assert "theta = 5.8e+05 m^2/s^2 in cell 100 (phi = 1.2e-06)" in hint
    assert "options.granular_energy=transport" in hint
    stepper._attempt = StepStats(hottest=(0.1 * HOT_THETA, 3, 0.04))
    assert stepper._algebraic_hint() == ""
    stepper._attempt = StepStats()   # the full balance records no hottest cell
    assert stepper._algebraic_hint() == ""


def test_the_mass_the_population_split_moves_carries_its_momentum():
    """A uniform box whose doublets are half their equilibrium share, all solids moving with the
    singlets' velocity: one step of 1 us makes the split move the other half, from singlets to
    doublets. The mass it moves comes with the singlets' velocity, so the doublets keep it (drag
    changes it by ~ dt beta / (rho_s phi_2) ~ 1e-2 here); without the split's momentum the new
    doublets would come in at rest and halve the doublets' velocity."""
    sc = cf.apply_settings(RISER, {"solids_fraction": 0.04, "options.population": "equilibrium",
                                   "box.cells": "1,4,1", "end_time": 1e-6, "numerics.dt_initial": 1e-6,
                                   "numerics.frames": 1})
    full = dataclasses.replace(sc, end_time=2.0, options=dataclasses.replace(sc.options, population="transport"))
    base = base_state(full)
    start = FieldState.steady(Grid.of(sc.box, "1d"), base, dt=1e-6)
    start.n_2 = 0.5 * start.n_2
    start.n_1 = (base.n_1 + 2 * base.n_2) - 2 * start.n_2          # the same particles
    v = start.grid.vertical
    start.u[1][v] = start.u[0][v].copy()
    start.flux[1][v] = start.flux[0][v].copy()
    end = field_run.run(sc, "1d", initial=start).state
    assert np.allclose(end.n_2, base.n_2, rtol=0.05)               # the split moved the other half
    u_1, u_2 = float(np.mean(end.u[0][v])), float(np.mean(end.u[1][v]))
    assert abs(u_2 / u_1 - 1) < 0.05, (u_1, u_2)


def test_the_population_at_equilibrium_conserves_the_particles_and_the_mixture_momentum():
    """The split moves mass between the sizes: the total particle volume stays to round-off, and
    the mixture momentum zero to round-off once the sweeps converge, as the full model's do
    (tests/test_fields.py)."""
    sc = cf.apply_settings(RISER, {"solids_fraction": 0.04, "options.population": "equilibrium",
                                   "box.cells": "1,56,1", "end_time": 0.02, "numerics.sweep_tolerance": 1e-9,
                                   "numerics.frames": 1})
    full = dataclasses.replace(sc, end_time=2.0, options=dataclasses.replace(sc.options, population="transport"))
    start = FieldState.steady(Grid.of(sc.box, "1d"), base_state(full), dt=sc.numerics.dt_initial,
                              perturbation=0.03)   # 3 %: the split moves mass from the first step on
    res = field_run.run(sc, "1d", initial=start)
    volume = res.series["particle_volume"]
    assert np.max(np.abs(volume - volume[0])) < 1e-12 * volume[0]
    scale = 2500.0 * 0.04 * np.max(np.abs(res.series["slip_doublet"]))
    assert np.max(np.abs(res.series["mixture_momentum"])) < 1e-8 * scale


@pytest.mark.parametrize("setting", ["options.granular_energy=ALGEBRAIC", "options.granular_energy=1",
                                     "options.population=eq", "options.population=",
                                     "options.population=equilibrium,algebraic"])
def test_a_bad_reduced_model_option_is_one_line_and_exit_2(setting, capsys):
    from cohfipy.cli import main

    assert main(["run", os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models",
                                     "riser.py"), "--scene", "homogeneous", "--set", setting]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    key = setting.split("=")[0]
    assert len(err) == 1 and f"{key} = " in err[0] and "must be one of transport" in err[0], err
