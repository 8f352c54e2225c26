"""Fields in structured flow: vanishing phases, the time-step controller, stalled sweeps.

A solid phase can all but vanish from a cell (doublets in the dilute cells between plugs).
numerics.vanishing treats its momentum there; these tests check that the treatment keeps the
velocities physical where the phase is five decades below its mean, that it conserves what the
balances conserve, and that it changes nothing while no cell is below numerics.residual_fraction.
The step controller is checked on what it must do: a massless fast phase does not set dt, a step
that converges cheaply lets dt grow, a stalled step is given up early, and the run says what set
its steps.
"""
import math

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import cli
from cohfipy.fields import context, coupling
from cohfipy.fields import run as field_run
from cohfipy.fields.grid import Grid
from cohfipy.fields.state import FieldState
from cohfipy.params import G_ACCEL
from cohfipy.physics import Physics
from cohfipy.stability import Linearization

CELLS = 32


def column_scene(**sets):
    return cf.apply_settings(cf.Scene(), {"box.cells": f"1,{CELLS},1", "numerics.frames": 1, "end_time": 0.01,
                                          **sets})


def vanishing_column(scene):
    """A 1-D column of mean solid fraction 0.01 (the scene's: G carries exactly its weight) whose
    doublets fall from phi_2 = 1e-3 to 1e-8 over four cells and rise back over four more (five
    decades, below numerics.residual_fraction = 1e-6 between), everything at rest: the start of a
    manufactured structured state."""
    grid = Grid.of(scene.box, "1d")
    phys = Physics(scene)
    y = np.arange(CELLS)
    ramp = np.clip((y - 8) / 4.0, 0, 1) * np.clip((28 - y) / 4.0, 0, 1)     # 0 ... 1 ... 0
    phi_2 = 1e-3 * 10.0 ** (-5.0 * ramp)
    st = FieldState.uniform(grid, n_1=(0.01 - np.mean(phi_2)) / phys.v_1, theta=1e-5, dt=scene.numerics.dt_initial)
    st.n_2 = phi_2 / (2.0 * phys.v_1)
    return st, phys


def stokes_terminal_slip(d, scene):
    """(rho_s - rho_g) g d^2 / (18 mu_g) [m s^-1]: every drag law here is at least Stokes drag, so
    no particle of diameter d falls faster than this relative to the gas under its buoyant weight."""
    p, g = scene.particles, scene.gas
    return (p.rho - g.rho) * G_ACCEL * d**2 / (18.0 * g.mu)


@pytest.mark.parametrize("vanishing", ["drag", "neighbour", "none"])
def test_a_phase_five_decades_down_keeps_physical_velocities(vanishing):
    """Wherever the doublets all but vanish, their slip stays below a doublet's terminal slip plus
    the largest gas speed (the bound the physics sets), particles are conserved to round-off, and
    with the drag treatment (an exchange pair) the mixture momentum too."""
    # non-cohesive: nothing aggregates, so the doublets stay as scarce as they start (cohesive
    # singlets would refill the gap with doublets within milliseconds)
    # 35 ms: past t ~ 0.03 s, when a face-averaged share of the solids stress (before
    # momentum.solids_face_shares) drove a doublet at 1e-8 to 2.3 m/s against the gas here
    scene = column_scene(**{"numerics.vanishing": vanishing, "closures.cohesion": "non_cohesive", "end_time": 0.035})
    start, phys = vanishing_column(scene)
    bound = stokes_terminal_slip(phys.d_2, scene)
    worst = []

    def watch(st, _):
        gas = np.max(np.abs(st.u[2][0]))
        worst.append((np.max(np.abs(st.u[1][0] - st.u[2][0])) - gas, np.max(np.abs(st.u[0][0] - st.u[2][0])) - gas))

    res = field_run.run(scene, "1d", initial=start, on_step=watch)
    assert max(w[0] for w in worst) < bound
    assert max(w[1] for w in worst) < stokes_terminal_slip(phys.d_1, scene)
    volume = res.series["particle_volume"]
    assert np.max(np.abs(volume - volume[0])) < 1e-12 * volume[0]
    scale = phys.rho_s * 0.01 * np.max(np.abs(res.series["slip_singlet"]))
    drift = np.max(np.abs(res.series["mixture_momentum"])) / scale
    if vanishing == "drag":
        assert drift < 1e-8
    assert np.min(res.state.n_2) * 2 * phys.v_1 < 1e-7        # the doublets did stay nearly absent


def test_nothing_changes_while_no_cell_is_below_the_residual_fraction():
    """From the homogeneous steady state (doublets everywhere, phi_2 ~ 1e-3) with a seeded wave,
    the treatments give the very same run as none: they act only below the threshold."""
    scene0 = cf.Scene(solids_fraction=0.04)
    base = Linearization(scene0).base
    runs = {}
    for vanishing in ("none", "drag", "neighbour"):
        scene = column_scene(solids_fraction=0.04, end_time=0.005, **{"numerics.vanishing": vanishing})
        grid = Grid.of(scene.box, "1d")
        start = FieldState.steady(grid, base, dt=scene.numerics.dt_initial, perturbation=1e-3)
        runs[vanishing] = field_run.run(scene, "1d", initial=start).state
    assert min(np.min(runs["none"].n_2), np.min(runs["none"].n_1)) * Physics(scene0).v_1 > 1e-4
    for vanishing in ("drag", "neighbour"):
        for name in ("n_1", "n_2", "theta", "p"):
            np.testing.assert_array_equal(getattr(runs[vanishing], name), getattr(runs["none"], name))
        np.testing.assert_array_equal(np.array(runs[vanishing].u), np.array(runs["none"].u))


def test_residual_drag_is_the_closure_at_the_residual_fraction():
    """Below the threshold the drag is the closure's at phi_i = residual_fraction (a hand
    evaluation of the closure there), above it the closure's own, cell by cell."""
    scene = column_scene()
    start, phys = vanishing_column(scene)
    start.u[2][0] = np.full(CELLS, 0.2)
    r = 1e-6
    ctx = context.build(phys, start, start, 1e-4, phys.mean_pressure_gradient(0.01), 0.01,
                        vanishing="drag", residual_fraction=r)
    phi_1, phi_2 = start.n_1 * phys.v_1, start.n_2 * 2 * phys.v_1
    below = phi_2 < r
    assert below.any() and not below.all()
    beta_1, beta_2 = ctx.drag
    np.testing.assert_array_equal(beta_1, ctx.loc.beta_1)
    np.testing.assert_array_equal(beta_2[~below], ctx.loc.beta_2[~below])
    i = int(np.flatnonzero(below)[0])
    _, by_hand = phys.drag(phi_1[i] + r, np.array([phi_1[i], r]), np.array([0.2, 0.2]),
                           np.array([phys.d_1, phys.d_2]), phys.rho_g, phys.mu_g)
    assert beta_2[i] == pytest.approx(float(by_hand), rel=1e-12)
    # per particle it is the drag of a doublet, r / phi_2 times the vanishing closure value
    assert beta_2[i] / ctx.loc.beta_2[i] == pytest.approx(r / phi_2[i], rel=0.05)


# ---------------------------------------------------------------------------- the step controller

def stepper(**sets):
    scene = column_scene(**sets)
    grid = Grid.of(scene.box, "1d")
    phys = Physics(scene)
    return coupling.Stepper(phys, grid, scene.numerics, scene.options, phys.mean_pressure_gradient(0.01), 0.01), \
        grid, phys


def test_a_massless_fast_phase_does_not_set_the_time_step():
    step, grid, phys = stepper()
    st = FieldState.uniform(grid, n_1=0.01 / phys.v_1, theta=1e-5, dt=1e-4)
    st.flux[0][0][:] = 0.05
    st.flux[2][0][:] = 0.2
    st.flux[1][0][:] = 5.0                           # doublets at 5 m/s ...
    h = grid.spacing[0]
    assert step.cfl_dt(st) == pytest.approx(0.5 * h / 0.2)        # ... but there are none
    st.n_2[:] = 1e-3 / (2 * phys.v_1)                               # now they carry mass
    assert step.cfl_dt(st) == pytest.approx(0.5 * h / 5.0)
    st.n_2[:] = 0.0
    st.n_2[3] = 1e-3 / (2 * phys.v_1)   # one cell with doublets: its downwind face counts
    assert step.cfl_dt(st) == pytest.approx(0.5 * h / 5.0)


def _stats(sweeps, retries=0):
    return coupling.StepStats(sweeps=sweeps, retries=retries)


def test_a_cheaply_converging_step_grows_and_a_costly_one_shrinks():
    """The cost rule: at a constant sweep count the sweeps per simulated second fall as dt grows,
    so dt grows by DT_FACTOR a window; when sweeps rise faster than dt (2 -> 30), it turns round;
    a retry turns it down at once."""
    step, grid, phys = stepper(**{"numerics.dt_max": 1.0})
    st = FieldState.uniform(grid, n_1=0.01 / phys.v_1, theta=1e-5, dt=1e-5)   # at rest: no CFL limit
    dt = 1e-5
    for _ in range(4 * coupling.COST_WINDOW):
        dt, limit = step.next_dt(st, dt, _stats(3))
    assert limit == "sweeps"
    assert dt == pytest.approx(1e-5 * coupling.DT_FACTOR ** 4, rel=1e-12)
    grown = dt
    for sweeps in (6, 12, 24, 36):    # sweeps per step explode: the rate rises, the rule turns round
        for _ in range(coupling.COST_WINDOW):
            dt, _ = step.next_dt(st, dt, _stats(sweeps))
    assert dt < grown * coupling.DT_FACTOR ** 2
    before = dt
    dt, _ = step.next_dt(st, dt, _stats(3, retries=1))
    assert step._cost["direction"] == -1 and dt == before
    step_t, _, _ = stepper(**{"numerics.dt_control": "target", "numerics.dt_max": 1.0})
    assert step_t.next_dt(st, 1e-5, _stats(2))[0] == pytest.approx(1.5e-5)   # (6/2)^0.5 capped at 1.5
    assert step_t.next_dt(st, 1e-5, _stats(24))[0] == pytest.approx(0.5e-5)


def test_dt_max_and_cfl_are_named_when_they_set_the_step():
    step, grid, phys = stepper()
    st = FieldState.uniform(grid, n_1=0.01 / phys.v_1, theta=1e-5, dt=1e-4)
    dt_max = cf.Scene().numerics.dt_max
    assert step.next_dt(st, dt_max, _stats(2)) == (dt_max, "dt_max")
    st.flux[2][0][:] = 5.0                                   # gas at 5 m/s: 0.5 h / 5 = 4.5e-5 s
    dt, limit = step.next_dt(st, dt_max, _stats(2))
    assert limit == "cfl" and dt == pytest.approx(0.5 * grid.spacing[0] / 5.0)


def test_a_stalled_step_is_given_up_early():
    """A residual stuck at 3e-3 (a cell chattering across a closure's jump) is abandoned after
    2 x STALL_WINDOW sweeps; one falling tenfold every 2 sweeps is not; one falling too slowly to
    reach 1e-6 within 40 sweeps is."""
    stuck = [1e-2, 5e-3] + [3e-3] * 20
    n = 2 * coupling.STALL_WINDOW
    assert not coupling._cannot_converge(stuck[:n - 1], 1e-6, 40)
    assert coupling._cannot_converge(stuck[:n], 1e-6, 40)
    fast = [10.0 ** (-0.5 * i) for i in range(12)]
    assert not any(coupling._cannot_converge(fast[:i], 1e-6, 40) for i in range(1, 12))
    slow = [0.9 ** i for i in range(12)]   # 0.9 a sweep from 1: 131 sweeps to 1e-6
    assert coupling._cannot_converge(slow, 1e-6, 40)
    assert not coupling._cannot_converge(slow, 1e-6, 1000)


def test_the_run_says_what_set_its_steps():
    scene = column_scene(solids_fraction=0.04, perturbation=1e-4, end_time=0.02,
                         **{"numerics.frames": 4, "numerics.dt_max": 1e-3})
    res = field_run.run(scene, "1d")
    ts = res.report["time_step"]
    assert sum(ts["limits"].values()) == res.report["steps"] == len(res.series["dt"]) - 1
    assert ts["limits"]["dt_initial"] == 1 and ts["limits"].get("frame", 0) >= 3
    assert ts["dt_min"] <= ts["dt_median"] <= ts["dt_max"] <= 1e-3
    assert ts["dt_max"] > 10 * scene.numerics.dt_initial           # it grew from 1e-5 s
    text = cli.format_report(res.report)
    assert "time step min / median / max" in text and "time step set by" in text
    assert res.stats["time_step"] == ts


def test_direct_pressure_solve_equals_cg():
    """The singular periodic pressure equation by a sparse LU (first equation replaced by x_0 = 0,
    then the mean removed) equals CG + Ruge-Stueben's answer."""
    from cohfipy.fields.operators import Stencil
    from cohfipy.fields.solvers import LinearSolver

    grid = Grid.of(cf.Scene().box, "2d")
    rng = np.random.default_rng(3)
    coeff = [10.0 ** rng.uniform(-3, 0, grid.n) for _ in range(grid.dim)]
    a = Stencil(grid).diffusion(coeff).matrix()
    b = rng.standard_normal(grid.n)
    x_lu, _ = LinearSolver("p", "direct", singular=True).solve(a, b)
    x_cg, _ = LinearSolver("p", "cg-rs", rtol=1e-12, maxiter=500, singular=True).solve(a, b)
    np.testing.assert_allclose(x_lu, x_cg, atol=1e-8 * np.max(np.abs(x_cg)))
    assert abs(np.mean(x_lu)) < 1e-12 * np.max(np.abs(x_lu))
    assert math.isclose(np.linalg.norm(a @ x_lu - (b - b.mean())), 0.0, abs_tol=1e-9 * np.linalg.norm(b))


@pytest.mark.parametrize("key, value", [
    ("numerics.vanishing", "Drag"), ("numerics.vanishing", ""), ("numerics.vanishing", "1"),
    ("numerics.residual_fraction", "0"), ("numerics.residual_fraction", "-1e-6"),
    ("numerics.residual_fraction", "nan"), ("numerics.residual_fraction", "inf"),
    ("numerics.residual_fraction", "0.5"), ("numerics.residual_fraction", "abc"),
    ("numerics.dt_control", "mfix"), ("numerics.dt_control", ""),
    ("numerics.face_coefficients", "geometric"), ("numerics.face_coefficients", "Harmonic"),
    ("numerics.face_coefficients", ""),
])
def test_bad_step_and_vanishing_settings_name_the_parameter(key, value):
    with pytest.raises(cf.InputError) as info:
        cf.apply_settings(cf.Scene(), {key: value})
    assert key in str(info.value)


def test_the_neighbour_rule_is_refused_on_fipy_terms():
    with pytest.raises(cf.InputError, match="numerics.vanishing"):
        cf.apply_settings(cf.Scene(), {"numerics.vanishing": "neighbour", "numerics.assembly": "fipy"})


def test_bad_vanishing_from_the_command_line_is_one_line_and_exit_2():
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", os.path.join(root, "models", "riser.py"),
                           "--scene", "1d", "--set", "numerics.vanishing=maybe"], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "numerics.vanishing" in lines[0] and "drag, neighbour, none" in lines[0]


def test_a_non_finite_value_names_the_variable_the_phase_and_the_cell():
    step, grid, phys = stepper()
    st = FieldState.uniform(grid, n_1=0.01 / phys.v_1, theta=1e-5, dt=1e-4)
    ctx = context.build(phys, st, st, 1e-4, step.G, 0.01)
    st.u[1][0][5] = np.nan
    with pytest.raises(coupling.NotConverged) as info:
        step._check_finite(st, ctx, 3)
    why = info.value.why
    y = 1e3 * (5 + 0.5) * grid.spacing[0]
    assert "u_2 component 1" in why and "cell 5" in why and f"y = {y:.3g} mm" in why and "sweep 3" in why
    ctx.state.theta[7] = -1.0   # the local closures at a cell whose theta is wrong say so
    st.u[1][0][5] = 0.0
    st.theta[7] = np.nan
    with pytest.raises(coupling.NotConverged, match="theta is not finite .* cell 7"):
        step._check_finite(st, ctx, 1)


def test_face_shares_of_the_solids_stress_add_up_and_never_exceed_either_cell():
    """s_1 + s_2 = 1 on every face (the whole stress passes: mixture momentum conserved), and a
    size's face share is at most its larger cell share and, up to the normalisation, its smaller
    one: a face next to a cell holding 1e-8 of the solids as doublets passes ~1e-8 of the stress
    to them, not half the neighbour's 0.1 as a face average would."""
    from cohfipy.fields.momentum import solids_face_shares, solids_shares

    grid = Grid.of(column_scene().box, "1d")
    phi_2 = np.where(np.arange(CELLS) % 2 == 0, 1e-3, 1e-11)   # every face a five-decade jump
    phi_1 = np.full(CELLS, 9e-3)
    share = solids_shares((phi_1, phi_2))
    s_1, s_2 = solids_face_shares(grid, share)[0]
    np.testing.assert_allclose(s_1 + s_2, 1.0, rtol=0, atol=1e-15)
    smaller = np.minimum(share[1], share[1][grid.plus[0]])
    # normalised by the singlets' smaller share, 0.9 here: 1.1 x the doublets' smaller share
    assert np.all(s_2 >= smaller) and np.all(s_2 <= smaller / 0.9 * (1 + 1e-12))
    assert np.max(s_2) < 1e-8 < 0.5 * np.max(share[1])
    empty = solids_shares((np.zeros(CELLS), np.zeros(CELLS)))     # no solids at all: guarded, finite
    assert np.all(np.isfinite(solids_face_shares(grid, empty)[0][0]))


# ---------------------------------------------------------------------------- plug edges

ROOT = __import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.abspath(__file__)))
#: the seeded 1-D column of the paper's riser at phi = 0.04 (models/riser.py, 112 cells, dt_max =
#: 2.5e-4 s) at t = 0.50 s, run with arithmetic face coefficients: plugs up to phi = 0.3 with voids
#: between them. From here the arithmetic run heated the void below a plug to theta = 2.7e6 m^2/s^2
#: and stopped at t = 0.509 s (benchmarks/structured.py, case 1d_phi0.04_dtmax2.5e-4_arithmetic)
PLUG_COLUMN = __import__("os").path.join(ROOT, "tests", "data", "plug_column_phi004_t050.npz")


def test_harmonic_face_mean_by_hand():
    """2 a b / (a + b) on each face of a periodic row, 0 beside a zero, never above twice the
    smaller value, and exact for equal values (so uniform states see no difference)."""
    grid = Grid.of(cf.Box(size=(1.0, 4.0, 1.0), cells=(1, 4, 1)), "1d")
    q = np.array([1.0, 3.0, 0.0, 5.0])
    np.testing.assert_allclose(grid.face_harmonic(q, 0), [1.5, 0.0, 0.0, 2 * 5 * 1 / 6], rtol=1e-15)
    np.testing.assert_array_equal(grid.face_harmonic(np.full(4, 0.7), 0), np.full(4, 0.7))
    rng = np.random.default_rng(3)
    r = 10.0 ** rng.uniform(-20, 2, 4)
    assert np.all(grid.face_harmonic(r, 0) <= 2 * np.minimum(r, r[grid.plus[0]]) * (1 + 1e-15))


def plug_beside_a_void(coefficients):
    """A context on a manufactured plug edge: cells 12-15 a plug at phi = 0.3 holding no granular
    energy (theta at the floor), the rest a void at phi = 0.002 with theta = 1e-3 m^2/s^2."""
    scene = column_scene(solids_fraction=0.04)
    grid = Grid.of(scene.box, "1d")
    phys = Physics(scene)
    phi = np.full(CELLS, 0.002)
    phi[12:16] = 0.3
    phi *= 0.04 / np.mean(phi)
    st = FieldState.uniform(grid, n_1=0.04 / phys.v_1, theta=1e-3, dt=1e-4)
    st.n_1 = phi / phys.v_1
    st.theta[12:16] = phys.theta_floor
    ctx = context.build(phys, st, st, 1e-4, phys.mean_pressure_gradient(0.04), 0.04, coefficients=coefficients)
    return ctx, phi, phys, grid


def test_a_cell_without_granular_energy_exports_none():
    """The density-gradient heat flux mu_n grad n runs from the dense side to the dilute one and
    takes its energy from the dense cell. A plug cell at the theta floor has none to give: with
    harmonic face coefficients its faces carry nothing; with arithmetic ones (the void's mu_n,
    ~theta^(3/2)/n, halved) one step of 1e-4 s would take out many times all the granular energy
    the plug cell holds, energy created from nothing (it is what heated the void in the runaway)."""
    from cohfipy.fields import energy

    flux = {}
    for rule in ("harmonic", "arithmetic"):
        ctx, phi, phys, grid = plug_beside_a_void(rule)
        flux[rule] = energy.density_gradient_flux(ctx)[0]
    edges = [11, 15]                     # the faces between the void and the plug (face i: cells i, i+1)
    dt, h = 1e-4, grid.spacing[0]
    held = 1.5 * phys.rho_s * 0.3 * phys.theta_floor * h          # [J m^-2] in one plug cell
    held_void = 1.5 * phys.rho_s * phi[0] * 1e-3 * h
    for f in edges:
        assert abs(flux["harmonic"][f]) * dt <= held
        assert abs(flux["arithmetic"][f]) * dt > 1e-3 * held_void    # the void's scale, not the plug's
    # away from the edges (void-void, plug-plug faces: equal cells) the two rules agree
    inner = [f for f in range(CELLS) if f not in edges]
    np.testing.assert_allclose(flux["harmonic"][inner], flux["arithmetic"][inner], rtol=1e-12, atol=0)


def test_the_plug_column_that_ran_away_keeps_going():
    """From the plug column at t = 0.50 s (PLUG_COLUMN) the default (harmonic) face coefficients
    run through the window in which the arithmetic ones ran away, with dt_max = 2.5e-4 s, and keep
    theta below the square of a doublet's terminal slip and every solid velocity below that slip
    plus the largest gas speed (the scales the gas can drive; the arithmetic run reached theta =
    2.7e6 m^2/s^2 and 17 m/s)."""
    model = cf.load_model(__import__("os").path.join(ROOT, "models", "riser.py"))
    scene = cf.apply_settings(model.scene, {"solids_fraction": 0.04, "numerics.dt_max": 2.5e-4,
                                            "end_time": 0.512, "numerics.frames": 1})
    grid = Grid.of(scene.box, "1d")
    start = FieldState.from_arrays(grid, dict(np.load(PLUG_COLUMN)))
    assert start.t == pytest.approx(0.50) and np.max(start.fractions(Physics(scene).v_1)[0]) > 0.2
    end = field_run.run(scene, "1d", initial=start).state
    assert end.t == pytest.approx(0.512)
    slip = stokes_terminal_slip(Physics(scene).d_2, scene)
    assert np.max(end.theta) < slip**2
    gas = np.max(np.abs(end.u[2]))
    assert np.max(np.abs(end.u[0])) < slip + gas and np.max(np.abs(end.u[1])) < slip + gas


def test_dt_min_above_dt_max_blames_dt_min():
    """dt_min > dt_max is the two caps' own conflict, not dt_initial's (the message used to blame it)."""
    with pytest.raises(cf.InputError) as info:
        cf.apply_settings(cf.Scene(), {"numerics.dt_min": 1e-3, "numerics.dt_max": 1e-4})
    assert info.value.parameter == "numerics.dt_min" and "numerics.dt_max = 0.0001 s" in str(info.value)


def test_a_massless_phase_chattering_between_sweeps_does_not_hold_a_step():
    """The sweep's velocity change counts a phase only where it carries mass, like the CFL limit:
    a doublet velocity that jumps by 1 m/s where phi_2 = 1e-9 does not count, the same jump where
    phi_2 = 1e-3 does, and so does any change of the gas."""
    n = 6
    alpha = (np.full(n, 0.01), np.array([1e-3, 1e-3, 1e-9, 1e-9, 1e-3, 1e-3]), np.full(n, 0.99))
    old = [[np.full(n, 0.1)], [np.full(n, 0.1)], [np.full(n, 0.3)]]
    new = [[c.copy() for c in uk] for uk in old]
    new[1][0][2] += 1.0                                   # where the doublets are (next to) absent
    assert coupling.velocity_change(new, old, alpha, 1e-6) == 0.0
    new[1][0][4] += 0.03                                  # where they carry mass: relative to 0.3 m/s
    assert coupling.velocity_change(new, old, alpha, 1e-6) == pytest.approx(0.1, rel=1e-12)
    gas = [[c.copy() for c in uk] for uk in old]
    gas[2][0][2] += 0.003
    assert coupling.velocity_change(gas, old, alpha, 1e-6) == pytest.approx(0.003 / 0.303, rel=1e-12)  # of the new max


def test_a_sparse_phase_counts_by_the_volume_flux_its_change_moves():
    """A solid phase's velocity change counts in proportion to its share of its own mean volume
    fraction, up to 1: where phi_2 is a tenth of its mean a jump counts a tenth, where it is at or
    above its mean it counts whole (the measure of the flux an unconverged velocity moves)."""
    n = 4
    alpha = (np.full(n, 0.01), np.array([1e-4, 1e-4, 1e-5, 1.9e-4]), np.full(n, 0.99))   # <phi_2> = 1e-4
    old = [[np.full(n, 0.1)], [np.full(n, 0.1)], [np.full(n, 1.0)]]
    new = [[c.copy() for c in uk] for uk in old]
    new[1][0][2] += 0.01                     # a tenth of the mean: (1e-5 / 1e-4) x 0.01 / 1 m/s
    assert coupling.velocity_change(new, old, alpha, 1e-6) == pytest.approx(1e-3, rel=1e-12)
    new[1][0][3] += 0.002                    # above the mean: the whole 0.002 / 1 m/s
    assert coupling.velocity_change(new, old, alpha, 1e-6) == pytest.approx(2e-3, rel=1e-12)


PLANE = __import__("os").path.join(ROOT, "tests", "data", "plane_phi001_t0341.npz")


def plane_stepper(**sets):
    """A Stepper of the seeded 25 x 112 plane at phi = 0.01, v_a,crit = 0.34 cm/s, and its state
    at t = 0.341 s (PLANE: structured, doublets down to phi_2 ~ 1e-6 in the dilute cells; the
    step of ``PLANE_DT`` from it is one the run retried, see test_a_flipping_face_flux_is_relaxed)."""
    model = cf.load_model(__import__("os").path.join(ROOT, "models", "riser.py"))
    scene = cf.apply_settings(model.scene, {"solids_fraction": 0.01, "cohesion.v_a_crit": 0.0034, **sets})
    grid = Grid.of(scene.box, "2d")
    phys = Physics(scene)
    start = FieldState.from_arrays(grid, dict(np.load(PLANE)))
    return coupling.Stepper(phys, grid, scene.numerics, scene.options, phys.mean_pressure_gradient(0.01), 0.01), start


PLANE_DT = float(np.load(PLANE)["dt"])


def _plane_steps(monkeypatch, contraction, steps=4, dt=5e-5):
    """``steps`` steps of ``dt`` from PLANE with solvers.CONTRACTION set to ``contraction``;
    returns the end state and the Krylov iterations of each equation."""
    from cohfipy.fields import solvers

    monkeypatch.setattr(solvers, "CONTRACTION", contraction)
    stepper, st = plane_stepper()
    for _ in range(steps):
        st, _ = stepper.step(st, dt)
    return st, {k: s.total_iterations for k, s in stepper.solvers.items()}, None


def test_inexact_early_solves_give_the_converged_step_of_exact_ones(monkeypatch):
    """Solves that cut the current residual a hundredfold (solvers.CONTRACTION = 0.01) instead of
    to 1e-8 of the equation end each step of the structured 2-D plane where the exact ones do, to
    within the sweep tolerance (1e-4 of the largest speed, of n_1 + 2 n_2, of theta) over four
    steps (measured: 8e-6 of the speed), and spend fewer Krylov iterations on momentum and granular
    energy (measured: 0.57 and 0.56 of the exact solves')."""
    exact, its_exact, _ = _plane_steps(monkeypatch, 0.0)
    inexact, its, _ = _plane_steps(monkeypatch, 0.01)
    speed = max(float(np.max(np.abs(c))) for uk in exact.u for c in uk)
    for k in range(3):
        for c in range(2):
            assert np.max(np.abs(inexact.u[k][c] - exact.u[k][c])) < 1e-4 * speed
    q, q_exact = inexact.n_1 + 2 * inexact.n_2, exact.n_1 + 2 * exact.n_2
    assert np.max(np.abs(q - q_exact)) < 1e-4 * np.max(q_exact)
    assert np.max(np.abs(inexact.theta - exact.theta)) < 1e-4 * np.max(exact.theta)
    # particles are conserved by either to round-off: the volume is the start's
    start = plane_stepper()[1]
    assert np.sum(q) == pytest.approx(np.sum(start.n_1 + 2 * start.n_2), rel=1e-12)
    for name in ("momentum", "energy"):
        assert its[name] < 0.8 * its_exact[name], (name, its, its_exact)


def test_relax_flips_by_hand():
    """Half of a solid face flux's change where it reverses the last sweep's, the whole change
    elsewhere, the gas's always whole, and nothing on a step's first sweep."""
    n = 3
    old = [[np.zeros(n)], [np.zeros(n)], [np.zeros(n)]]
    face = [[np.array([1.0, -1.0, 2.0])], [np.array([0.5, 0.5, 0.0])], [np.array([1.0, -1.0, 1.0])]]
    previous = [[np.array([-1.0, -1.0, 0.0])], [np.array([1.0, -2.0, 1.0])], [np.array([-1.0, 1.0, -1.0])]]
    out, change = coupling.relax_flips(face, old, previous, 0.5)
    np.testing.assert_array_equal(out[0][0], [0.5, -1.0, 2.0])     # flipped, kept, no previous change
    np.testing.assert_array_equal(out[1][0], [0.5, 0.25, 0.0])
    np.testing.assert_array_equal(out[2][0], face[2][0])            # the gas: whole
    np.testing.assert_array_equal(change[0][0], out[0][0] - old[0][0])
    first, _ = coupling.relax_flips(face, old, None, 0.5)
    assert first is face


def test_a_flipping_face_flux_is_relaxed_and_the_step_converges_to_the_same_answer():
    """The step of PLANE_DT from PLANE is one the 2-D run retried: a doublet face flux beside a
    cell holding phi_2 = 3e-6 flips between two values every sweep, growing, and the step stalls.
    Relaxing flips (numerics.flip_relaxation = 0.5) converges it in a few sweeps; the answer is
    the fixed point of the sweeps, not of the relaxation: with 0.5 and 0.75, each swept until its
    changes are below 1e-6, the two states agree to 3e-5 of the largest speed, of n_1 + 2 n_2 and
    of theta (a change of 1e-6 per sweep leaves up to 1e-6 / (1 - rho) of error at a contraction
    rho per sweep; 0.75 converges at rho up to ~0.9 on this step. Measured: 3.9e-6)."""
    stepper, start = plane_stepper(**{"numerics.flip_relaxation": 1.0})
    with pytest.raises(coupling.NotConverged, match="stalled"):
        stepper.step(start, PLANE_DT)
    stepper, _ = plane_stepper()
    _, stats = stepper.step(start, PLANE_DT)
    assert stats.sweeps <= 8
    ends = []
    for relaxation in (0.5, 0.75):
        stepper, _ = plane_stepper(**{"numerics.flip_relaxation": relaxation, "numerics.sweep_tolerance": 1e-6})
        ends.append(stepper.step(start, PLANE_DT)[0])
    a, b = ends
    speed = max(float(np.max(np.abs(c))) for uk in a.u for c in uk)
    assert max(float(np.max(np.abs(a.u[k][c] - b.u[k][c]))) for k in range(3) for c in range(2)) < 3e-5 * speed
    q_a, q_b = a.n_1 + 2 * a.n_2, b.n_1 + 2 * b.n_2
    assert np.max(np.abs(q_a - q_b)) < 3e-5 * np.max(q_a)
    assert np.max(np.abs(a.theta - b.theta)) < 3e-5 * np.max(a.theta)
