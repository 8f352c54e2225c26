"""A seeded small vertical density wave in the 1-D column grows and travels as linear theory says.

The uniform steady state of the riser at phi = 0.04 is linearly unstable to long vertical waves
(cohfipy.stability: every balance linearised, closures differentiated by the complex step). The
1-D field solver, started from that state plus its most unstable eigenmode of the box's longest
wave at 1e-4 relative amplitude, must give the same growth rate and frequency of the mode within
5 %, on a grid fine enough to say so, and its growth-rate error must fall as the grid is refined
(upwind convection: first order). Measured (0.3 s): 56 cells 5.4 %, 112 cells 2.8 % off in the growth
rate, since the pressure work of the granular energy has its sign (-P_s div u_1; before 2026-12-18 it
had the opposite one, and the errors were -5.9 % and -1.6 %, a cancellation against the time error).
At the fixed dt_max the time error does not fall with the grid, so halving the cells takes the error
to about half, not below: 0.52 of it here.
"""

import numpy as np
import pytest

import cohfipy as cf
from cohfipy.fields import run as field_run
from cohfipy.fields import state as field_state
from cohfipy.fields.grid import Grid
from cohfipy.stability import Linearization

PHI, END = 0.04, 0.3


@pytest.fixture(scope="module")
def mode():
    lin = Linearization(cf.Scene(solids_fraction=PHI))            # the steady state (2 s) linearised
    k = 2 * np.pi / cf.Scene().box.size[1]
    s, vec = lin.eigen((0.0, k, 0.0))
    return lin.base, k, s[0], vec[:, 0]


def measured(mode, cells, monkeypatch):
    base, k, s0, v0 = mode
    scene = cf.apply_settings(cf.Scene(solids_fraction=PHI), {"box.cells": f"1,{cells},1", "end_time": END,
                                                             "numerics.frames": 1})
    grid = Grid.of(scene.box, "1d")
    y = grid.centers[0]
    yf = y + 0.5 * grid.spacing[0]
    amp = 1e-4 * base.n_1 / abs(v0[0])
    wave = lambda i, at: np.real(amp * v0[i] * np.exp(1j * k * at))   # noqa: E731
    original = field_state.FieldState.uniform.__func__

    def seeded(cls, g, **kw):
        st = original(cls, g, **kw)
        st.n_1, st.n_2 = base.n_1 + wave(0, y), base.n_2 + wave(1, y)
        for phase, i in enumerate((3, 6, 9)):
            st.u[phase][0] = base.u[phase] + wave(i, y)
            st.flux[phase][0] = base.u[phase] + wave(i, yf)
        st.theta, st.p = base.theta + wave(11, y), wave(12, y)
        return st

    monkeypatch.setattr(field_state.FieldState, "uniform", classmethod(seeded))
    history = []
    field_run.run(scene, "1d", on_step=lambda st, _: history.append(
        (st.t, np.sum((st.n_1 - base.n_1) * np.exp(-1j * k * y)) * 2 / cells)))
    t = np.array([h[0] for h in history])
    c = np.array([h[1] for h in history])
    late = t > 0.2 * END          # after the seed's small misfit to the discrete mode has decayed
    growth = np.polyfit(t[late], np.log(np.abs(c[late])), 1)[0]
    omega = np.polyfit(t[late], np.unwrap(np.angle(c[late])), 1)[0]
    return growth, omega


def test_seeded_wave_grows_and_travels_as_linear_theory_says(mode, monkeypatch):
    _, _, s0, _ = mode
    assert s0.real > 1.0                                  # really unstable (6.5 s^-1)
    coarse = measured(mode, 56, monkeypatch)
    fine = measured(mode, 112, monkeypatch)
    err_coarse = abs(coarse[0] - s0.real) / s0.real
    err_fine = abs(fine[0] - s0.real) / s0.real
    assert err_fine < 0.05 and abs(fine[1] - s0.imag) / abs(s0.imag) < 0.05
    # first order in the grid at a fixed step: the error falls to about half (0.52 measured); 0.7 leaves
    # room for the step's own error, which does not fall with the grid
    assert err_fine < 0.7 * err_coarse
