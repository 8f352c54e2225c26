"""The linear stability analysis against the field solver: seeded single modes in 1-D and 2-D.

The field scenes start from the homogeneous steady state plus one eigenmode of the analysis at
1e-4 relative amplitude; the Fourier coefficient of n_1 at that wavevector then grows (or decays)
and rotates at a measured rate, fitted after the seed's small misfit to the discrete mode has
gone. The analysis "on the field grid" (cohfipy.stability.Symbols: central gradients, first-order
upwind convection, two-point Laplacians on the scene's cells) must give that rate and frequency;
for a wave of 14 cells, where the upwind scheme's numerical diffusion matters, the continuum
analysis visibly does not (it is the right answer only as the grid is refined: test_fields_wave).

The analysis on the grid is semi-discrete: the field's first-order time stepping (and the
Rhie-Chow face velocities, whose smoothing grows with dt and which the analysis leaves out) damp a
wave of frequency ~80 rad/s by a further 14-16 % at dt = 2.5e-4 s, converging as dt falls: for the
14-cell wave below, 15.7, 10.8, 8.1, 5.8, 4.7 % at dt = 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5 s, with the
frequency within 1.2 % throughout. The tests run the finest steps that keep them short; the
numerical stability map (benchmarks/numerical_stability.py) shows the same over 28 ... 224 cells.
A horizontal wave of a few cells is damped by the Rhie-Chow smoothing more than the analysis
says (a 6-cell horizontal wave of an oblique mode: measured -10 s^-1 where the analysis says +15).
"""
import numpy as np

import cohfipy as cf
from cohfipy.fields import run as field_run
from cohfipy.fields import state as field_state
from cohfipy.fields.grid import Grid
from cohfipy.stability import Linearization
from cohfipy.stability.modes import spacing

AMPLITUDE = 1e-4


def seeded_run(scene, kind, k, vec, base):
    """Run ``scene`` from base + Re(amp vec exp(i k.x)); the n_1 Fourier coefficient's history."""
    grid = Grid.of(scene.box, kind)
    start = field_state.FieldState.steady(grid, base, dt=scene.numerics.dt_initial)
    start.add_mode(k, AMPLITUDE * base.n_1 / abs(vec[0]) * vec)
    kk = np.array([k[a] for a in grid.axes])
    conj = np.exp(-1j * (kk @ grid.centers))
    history = []
    field_run.run(scene, kind, initial=start, on_step=lambda st, _: history.append(
        (st.t, np.sum((st.n_1 - base.n_1) * conj) * 2 / grid.n)))
    return np.array([h[0] for h in history]), np.array([h[1] for h in history])


def fitted(t, c, end):
    late = t > 0.25 * end
    growth = np.polyfit(t[late], np.log(np.abs(c[late])), 1)[0]
    omega = np.polyfit(t[late], np.unwrap(np.angle(c[late])), 1)[0]
    return growth, omega


def case(phi, cells, size, end):
    scene = cf.apply_settings(cf.Scene(solids_fraction=phi), {"end_time": end, "numerics.frames": 1,
                                                             "box.cells": cells, "box.size": size})
    return scene


def predicted(scene, index, grid=True):
    lin = Linearization(cf.Scene(solids_fraction=scene.solids_fraction))   # the 2-s steady state
    k = 2 * np.pi * np.asarray(index, dtype=float) / np.asarray(scene.box.size)
    s, vec = lin.spectra(k[None], spacing(scene.box) if grid else None, vectors=True)
    return lin, k, s[0, 0], vec[0, :, 0]


def fine(dt):
    """Fixed steps of dt [s], at or below the default dt_max (1e-4 s; the CFL step on 28 of the paper's
    cells is 3.5e-4 s at phi = 0.04)."""
    return {"numerics.dt_max": dt, "numerics.dt_initial": dt}


H = 2 * 64e-6                                                          # the paper's cell, 2d
END = 0.05                                                             # [s]: ~2 e-folds at phi = 0.04


def column(phi, cells, end=END, **extra):
    scene = case(phi, f"1,{cells},1", f"{25 * H},{cells * H},{25 * H}", end)
    return cf.apply_settings(scene, extra) if extra else scene


def test_a_14_cell_wave_grows_and_travels_as_the_grid_analysis_says():
    # the box's second mode on 28 cells: k dy = 2 pi / 14, the same mode as j = 8 of the paper's 112
    lin, k, s_grid, vec = predicted(column(0.04, 28), (0, 2, 0))
    _, _, s_cont, _ = predicted(column(0.04, 28), (0, 2, 0), grid=False)
    # the coarse run at 2.5e-4 s steps (the default was that until dt_max went to 1e-4 s)
    g_cfl, _ = fitted(*seeded_run(column(0.04, 28, **fine(2.5e-4)), "1d", k, vec, lin.base), END)
    g_fine, w_fine = fitted(*seeded_run(column(0.04, 28, **fine(1e-5)), "1d", k, vec, lin.base), END)
    assert s_grid.real > 20.0
    # measured: dt 1e-5 36.89 (1.4 %; 35.55, 5.0 %, while the field's pressure work had the wrong sign);
    # grid analysis 37.41; continuum 42.7 s^-1
    assert abs(g_fine - s_grid.real) < 0.05 * s_grid.real, (g_fine, s_grid)
    assert abs(g_fine - s_grid.real) < 0.4 * abs(g_cfl - s_grid.real)      # the time error falls with dt
    assert abs(g_fine - s_grid.real) < 0.4 * abs(g_fine - s_cont.real)     # the grid, not the continuum
    # the phase speed omega/k within 5 % (measured 1.2 %)
    assert abs(w_fine - s_grid.imag) < 0.05 * abs(s_grid.imag), (w_fine, s_grid)


def test_a_wave_the_continuum_grows_decays_on_the_grid_as_the_analysis_says():
    lin, k, s_grid, vec = predicted(column(0.00225, 28), (0, 2, 0))
    _, _, s_cont, _ = predicted(column(0.00225, 28), (0, 2, 0), grid=False)
    growth, omega = fitted(*seeded_run(column(0.00225, 28, **fine(2.5e-5)), "1d", k, vec, lin.base), END)
    assert s_cont.real > 1.0 and s_grid.real < -10.0     # the continuum grows, the grid damps
    assert abs(growth - s_grid.real) < 0.05 * abs(s_grid.real), (growth, s_grid)
    assert abs(omega - s_grid.imag) < 0.05 * abs(s_grid.imag), (omega, s_grid)


def test_oblique_and_horizontal_modes_in_2d_follow_the_grid_analysis():
    # oblique (1, 2) of a 24 x 28 box: measured 30.8 at the default step, 34.42 at dt 2.5e-5 (4.0 %)
    # against 35.86 (grid) and 41.1 (continuum); the frequency within 1 %
    scene = case(0.04, "24,28,1", f"{24 * H},{28 * H},{H}", END)
    lin, k, s_grid, vec = predicted(scene, (1, 2, 0))
    _, _, s_cont, _ = predicted(scene, (1, 2, 0), grid=False)
    growth, omega = fitted(*seeded_run(cf.apply_settings(scene, fine(2.5e-5)), "2d", k, vec, lin.base), END)
    assert s_grid.real > 20.0
    assert abs(growth - s_grid.real) < 0.05 * s_grid.real, (growth, s_grid)
    assert abs(growth - s_grid.real) < 0.4 * abs(growth - s_cont.real)
    assert abs(omega - s_grid.imag) < 0.05 * abs(s_grid.imag), (omega, s_grid)
    # the horizontal (1, 0) mode of a 6 x 28 box decays: measured -6.39 against -6.23 (grid), -8.81 (continuum)
    scene = case(0.04, "6,28,1", f"{6 * H},{28 * H},{H}", END)
    lin, k, s_grid, vec = predicted(scene, (1, 0, 0))
    growth, _ = fitted(*seeded_run(scene, "2d", k, vec, lin.base), END)
    assert s_grid.real < -1.0
    assert abs(growth - s_grid.real) < 0.05 * abs(s_grid.real), (growth, s_grid)
