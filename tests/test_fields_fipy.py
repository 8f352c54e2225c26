"""Both back ends of each declared balance agree (cohfipy/fields/terms.py).

Each balance is declared once, as FiPy's terms with coefficient arrays (population.declare,
momentum.declare, energy.declare). At a non-uniform state of a 2-D run, with either convection
scheme, FiPy's equation built from that declaration (fipy_terms), solved by FiPy, gives the same
solution as the fast numpy matrices built from it (terms.assemble) solved by cohfipy's Krylov
solver, to the solvers' tolerance: FiPy's discretisation of the declared terms is the model, the
fast path only builds the same matrices faster.
"""
import numpy as np
import pytest

import cohfipy as cf
from cohfipy.fields import context, energy, fipy_terms, gas, momentum, population, state
from cohfipy.fields.grid import Grid
from cohfipy.fields.solvers import LinearSolver
from cohfipy.physics import Physics

pytestmark = pytest.mark.filterwarnings("ignore")


EXAMPLE_TERMS = __import__("os").path.join(__import__("os").path.dirname(__import__("os").path.dirname(
    __import__("os").path.abspath(__file__))), "examples", "user_terms.py")


@pytest.fixture(scope="module", params=["upwind", "central", "upwind with terms"])
def ctx_and_flux(request):
    """A non-uniform state of a 2-D box (random density, temperature, velocities, fluxes), with
    each convection scheme (numerics.convection: FiPy's UpwindConvectionTerm or
    CentralDifferenceConvectionTerm), and with terms a model script adds (cohfipy.Term: a sink of
    granular energy, a force on the singlets and on the gas, examples/user_terms.py)."""
    terms = () if "terms" not in request.param else (
        cf.Term("granular_energy", "sink", f"{EXAMPLE_TERMS}:damping"),
        cf.Term("momentum.singlets", "force", f"{EXAMPLE_TERMS}:pull_down_singlets"),
        cf.Term("momentum.gas", "force", f"{EXAMPLE_TERMS}:constant_lift"))
    scene = cf.apply_settings(cf.Scene(terms=terms), {"box.cells": "4,6,1", "solids_fraction": 0.02})
    phys = Physics(scene)
    grid = Grid.of(scene.box, "2d")
    rng = np.random.default_rng(5)
    old = state.FieldState.uniform(grid, n_1=0.018 / phys.v_1, theta=2e-5, dt=1e-4)
    old.n_2 = np.full(grid.n, 0.001 / phys.v_1)
    cur = old.copy()
    cur.n_1 = old.n_1 * (1 + 0.05 * rng.standard_normal(grid.n))
    cur.n_2 = old.n_2 * (1 + 0.05 * rng.standard_normal(grid.n))
    cur.theta = old.theta * (1 + 0.1 * rng.standard_normal(grid.n))
    for k, mean in enumerate((-0.2, -0.25, 0.05)):
        for c in range(grid.dim):
            cur.u[k][c] = (mean if c == 1 else 0.0) + 0.02 * rng.standard_normal(grid.n)
            old.u[k][c] = cur.u[k][c] + 0.001 * rng.standard_normal(grid.n)
            cur.flux[k][c] = grid.face_average(cur.u[k][c], c)
    cur.p = 0.01 * rng.standard_normal(grid.n)
    G = phys.mean_pressure_gradient(0.02)
    ctx = context.build(phys, cur, old, 1e-4, G, 0.02, request.param.split()[0])
    return ctx, cur.flux


def test_population_equals_fipy(ctx_and_flux):
    ctx, flux = ctx_and_flux
    dec = fipy_terms.Declarations(ctx.grid)
    f1, f2 = fipy_terms.solve_population(dec, ctx, flux)
    blk = population.assemble(ctx, flux)
    x = np.linalg.solve(blk.matrix().toarray(), blk.rhs()).reshape(-1, 2)
    np.testing.assert_allclose(f1, x[:, 0], rtol=1e-10)
    np.testing.assert_allclose(f2, x[:, 1], rtol=1e-10)


@pytest.mark.parametrize("c", [0, 1])
def test_momentum_equals_fipy(ctx_and_flux, c):
    ctx, flux = ctx_and_flux
    dec = fipy_terms.Declarations(ctx.grid)
    fipy_u = fipy_terms.solve_momentum(dec, ctx, c, flux)
    ours, _, _, _ = momentum.solve(ctx, c, flux, LinearSolver("momentum", "direct"))
    for k in range(3):
        np.testing.assert_allclose(fipy_u[k], ours[k], rtol=1e-9, atol=1e-12)
        assert np.ptp(ours[k]) > 1e-4   # a non-trivial field


def test_energy_equals_fipy(ctx_and_flux):
    ctx, flux = ctx_and_flux
    dec = fipy_terms.Declarations(ctx.grid)
    theta = fipy_terms.solve_energy(dec, ctx, flux)
    st = energy.assemble(ctx, flux)
    ours = np.linalg.solve(st.matrix().toarray(), st.rhs)
    np.testing.assert_allclose(theta, ours, rtol=1e-9)


def test_pressure_correction_equals_fipy(ctx_and_flux):
    ctx, flux = ctx_and_flux
    g = ctx.grid
    d = np.ones((3, g.n)) * 1e-4 * (1 + 0.1 * np.arange(g.n) / g.n)
    coeff = [sum(ctx.face_alpha(k, a, flux) * g.face_average(d[k], a) for k in range(3)) for a in range(g.dim)]
    m = gas.imbalance(ctx, flux)
    dec = fipy_terms.Declarations(g)
    fipy_p = fipy_terms.solve_pressure(dec, gas.declare_correction(ctx, flux, d, m))
    from cohfipy.fields.operators import Stencil

    st = Stencil(g).diffusion(coeff)
    ours, _ = LinearSolver("pressure correction", "cg-rs", rtol=1e-13, singular=True).solve(st.matrix(), -m)
    np.testing.assert_allclose(fipy_p, ours, rtol=1e-6, atol=1e-9 * np.max(np.abs(ours)))


def test_the_fipy_baseline_runs_the_same_model():
    """numerics.assembly = fipy (FiPy's terms rebuilt every sweep, FiPy's LU solver) and the fast
    path give the same run, step for step (fixed dt), to the sweep tolerance. (At its default
    tolerance of 1e-5 FiPy's LU solver returns the previous sweep's iterate unchanged: 0.2 % off
    in n_2 after one step here, which is why the baseline tightens it.)"""
    from cohfipy.fields import run as field_run

    sets = {"box.cells": "1,16,1", "end_time": 0.001, "numerics.dt_initial": 1e-4, "numerics.dt_max": 1e-4,
            "numerics.dt_min": 2.5e-5, "numerics.cfl": 10, "numerics.frames": 1, "numerics.sweep_tolerance": 1e-9}
    fast = field_run.run(cf.apply_settings(cf.Scene(), sets), "1d")
    fipy = field_run.run(cf.apply_settings(cf.Scene(), {**sets, "numerics.assembly": "fipy"}), "1d")
    assert fast.state.step == fipy.state.step == 10
    # the sweeps stop at 1e-9 of the largest of each group (n_2 is 1e-3 of n_1 + 2 n_2 here)
    for name in ("n_1", "n_2", "theta"):
        np.testing.assert_allclose(getattr(fipy.state, name), getattr(fast.state, name), rtol=1e-6)
    np.testing.assert_allclose(fipy.state.u[2][0], fast.state.u[2][0], rtol=1e-6)
