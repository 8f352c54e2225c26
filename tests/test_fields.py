"""The periodic field scenes (cohfipy/fields) against the homogeneous scene, conservation laws,
restart, and their bad input.

A uniform field stays uniform, so on any grid it must follow the homogeneous ODEs: the field
scheme (backward Euler, fully implicit through its sweeps) differs from the tight 0-D solution by
its time-discretisation error alone, which must fall at first order as the step is refined. The
total particle volume is conserved to round-off (the population update is made exact), and the
mixture momentum of the box stays zero (every interphase term cancels in the sum).
"""
import dataclasses

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import homogeneous
from cohfipy.fields import run as field_run
from cohfipy.fields import state as field_state
from cohfipy.physics import Physics

END = 0.02   # s: through the drag transient (solids relax in ~0.03 s, the gas in ~1e-3 s)
KEYS = ("agglomerate_fraction", "theta", "slip_singlet", "slip_doublet", "entrainment_rate")


def fixed_step(dt, **sets):
    """Settings for a run at the constant step dt (no CFL or sweep control, one frame)."""
    return {"numerics.dt_initial": dt, "numerics.dt_max": dt, "numerics.dt_min": dt / 4, "numerics.cfl": 10.0,
            "numerics.frames": 1, "numerics.sweep_tolerance": 1e-10, "end_time": END, **sets}


@pytest.fixture(scope="module")
def reference():
    """The homogeneous answer at END, integrated tightly (the riser: phi = 0.01, v_a,crit = 0.34 cm/s)."""
    res = homogeneous.run(cf.Scene(end_time=END, numerics=cf.Numerics(rtol=1e-10, samples=201)))
    return {k: res.series[k][-1] for k in KEYS}


def field_values(kind, cells, dt, **sets):
    scene = cf.apply_settings(cf.Scene(), {"box.cells": cells, **fixed_step(dt, **sets)})
    res = field_run.run(scene, kind)
    return {k: res.series[k][-1] for k in KEYS}, res


@pytest.mark.parametrize("kind, cells", [("1d", "1,1,1"), ("1d", "1,5,1"), ("2d", "3,2,1"), ("3d", "2,2,2")])
def test_uniform_field_is_the_homogeneous_scene(reference, kind, cells):
    """Any grid, one cell included: the uniform state stays uniform and agrees with the 0-D scene
    to the scheme's time error (here dt = 5e-5 s: ~1e-3 relative)."""
    got, res = field_values(kind, cells, 5e-5)
    for key in KEYS:
        assert got[key] == pytest.approx(reference[key], rel=5e-3), key
    assert res.report["phi_std"] < 1e-12    # still uniform to round-off
    given = [int(c) for c in cells.split(",")][:len(res.grid.cells)]
    assert res.report["scene"] == kind and res.report["cells"] == given or res.report["cells"] == list(res.grid.cells)


def test_time_error_falls_at_first_order(reference):
    """Backward Euler: halving dt halves the difference to the 0-D answer (observed order ~1)."""
    steps = (2e-4, 1e-4, 5e-5)
    errors = {k: [] for k in KEYS}
    for dt in steps:
        got, _ = field_values("1d", "1,2,1", dt)
        for k in KEYS:
            errors[k].append(abs(got[k] - reference[k]) / abs(reference[k]))
    for k in KEYS:   # measured: theta 1.3e-2, 6.6e-3, 3.3e-3; f_agg 7.8e-4, 3.9e-4, 2.0e-4
        order = np.polyfit(np.log(steps), np.log(errors[k]), 1)[0]
        assert 0.9 < order < 1.1, (k, errors[k], order)


def _seeded(amplitude, seed=1):
    """Patch the initial state with a random perturbation of n_1 and theta (a non-uniform run)."""
    original = field_state.FieldState.uniform.__func__

    def uniform(cls, grid, **kw):
        st = original(cls, grid, **kw)
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal((2, grid.n))
        noise -= noise.mean(axis=1, keepdims=True)     # the box's solid fraction stays as given
        st.n_1 = st.n_1 * (1 + amplitude * noise[0])
        st.theta = st.theta * (1 + amplitude * noise[1])
        return st

    return classmethod(uniform)


@pytest.mark.parametrize("tolerance", [1e-9, None])
def test_particle_volume_and_mixture_momentum_are_conserved(monkeypatch, tolerance):
    """A non-uniform 2-D run (3 % random density and temperature): the total particle volume
    changes only by round-off whatever the sweeps' tolerance; the mixture momentum stays zero,
    relative to rho_s phi |u|, to round-off once the sweeps converge (1e-9), and to the sweep
    tolerance with the default (1e-4: the Krylov solves and the last pressure correction leave
    that much; measured 1e-5 of the scale over these 10 ms)."""
    monkeypatch.setattr(field_state.FieldState, "uniform", _seeded(0.03))
    sets = {"box.cells": "6,10,1", "solids_fraction": 0.02, "end_time": 0.01}
    if tolerance is not None:
        sets["numerics.sweep_tolerance"] = tolerance
    scene = cf.apply_settings(cf.Scene(), sets)
    res = field_run.run(scene, "2d")
    volume = res.series["particle_volume"]
    assert np.max(np.abs(volume - volume[0])) < 1e-12 * volume[0]
    assert res.series["phi_std"][-1] > 1e-3                  # the run really is non-uniform
    scale = 2500.0 * 0.02 * np.max(np.abs(res.series["slip_singlet"]))
    bound = 1e-8 if tolerance is not None else 1.0 * scene.numerics.sweep_tolerance
    assert np.max(np.abs(res.series["mixture_momentum"])) < bound * scale


def test_restart_reproduces_the_uninterrupted_run(tmp_path):
    base = {"box.cells": "1,8,1", "numerics.frames": 4, "numerics.checkpoint_every": 10**6}
    first = cf.apply_settings(cf.Scene(), {**base, "end_time": 0.02})
    field_run.run(first, "1d", out=str(tmp_path))
    longer = cf.apply_settings(cf.Scene(), {**base, "end_time": 0.04, "numerics.frames": 8})
    resumed = field_run.run(longer, "1d", restart=str(tmp_path / "scene_checkpoint.npz"))
    straight = field_run.run(longer, "1d")
    assert resumed.state.step == straight.state.step
    for name in ("n_1", "n_2", "theta"):
        np.testing.assert_allclose(getattr(resumed.state, name), getattr(straight.state, name), rtol=1e-12, atol=0)
    # p is physically zero in a uniform column (its values, ~5e-16 Pa, are round-off that any
    # CPU/BLAS build may move), so it is compared absolutely, on the scale of the pressure
    # difference across the box, G H (~3.7 Pa): 1e-12 G H is ~1e4 x that round-off, and a p that
    # drifts off zero after a restart (any real pressure error) still fails.
    G = Physics(longer).mean_pressure_gradient(longer.solids_fraction)
    np.testing.assert_allclose(resumed.state.p, straight.state.p, rtol=1e-12, atol=1e-12 * G * longer.box.size[1])
    np.testing.assert_allclose(resumed.series["agglomerate_fraction"], straight.series["agglomerate_fraction"],
                               rtol=1e-12)


def test_a_restart_from_another_scene_is_refused(tmp_path):
    scene = cf.apply_settings(cf.Scene(), {"box.cells": "1,4,1", "end_time": 0.002})
    field_run.run(scene, "1d", out=str(tmp_path))
    other = dataclasses.replace(scene, solids_fraction=0.02, end_time=0.004)
    with pytest.raises(cf.InputError) as info:
        field_run.run(other, "1d", restart=str(tmp_path / "scene_checkpoint.npz"))
    assert info.value.parameter == "--restart"
    assert "settings solids_fraction = 0.01 (this run: 0.02)" in str(info.value)     # which setting differs
    with pytest.raises(cf.InputError, match="2d"):
        field_run.run(dataclasses.replace(scene, end_time=0.004), "2d",
                      restart=str(tmp_path / "scene_checkpoint.npz"))


@pytest.mark.parametrize("sets, names", [
    ({"box.cells": "0,4,1"}, "box.cells"),
    ({"box.size": "0,1,1"}, "box.size"),
    ({"numerics.dt_initial": 10.0}, "numerics.dt_initial"),
    ({"numerics.cfl": 0}, "numerics.cfl"),
])
def test_bad_field_input(sets, names):
    with pytest.raises(cf.InputError) as info:
        scene = cf.apply_settings(cf.Scene(), sets)
        field_run.check(scene, "2d")
    assert names in str(info.value)


def test_gas_free_field_scene_is_refused():
    with pytest.raises(cf.InputError, match="gas"):
        field_run.check(cf.Scene(gas=None), "1d")


def test_cells_finer_than_a_particle_warn():
    with pytest.warns(UserWarning, match="finer than a particle"):
        field_run.check(cf.apply_settings(cf.Scene(), {"box.cells": "100,112,1"}), "2d")


def test_the_defaults_sit_inside_the_measured_safe_region_and_leaving_it_warns():
    """The safe region is measured by benchmarks/numerical_stability.py (benchmarks/results/
    numerical_stability.json: every upwind run at dt <= SAFE_DT followed the analysis, central
    stopped in the plugs); the defaults must lie inside it, and a scene outside says so. The
    limits are checked against the committed map (a consistency check: the map itself is a
    benchmark, re-run when the solver changes)."""
    import json
    import os
    import warnings

    from cohfipy.fields import checks

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        field_run.check(cf.Scene(), "1d")                      # the defaults: not a word
    assert checks.outside_safe_region(cf.Scene().numerics) == []
    with pytest.warns(UserWarning, match=r"numerics\.convection = central"):
        field_run.check(cf.apply_settings(cf.Scene(), {"numerics.convection": "central"}), "1d")
    with pytest.warns(UserWarning, match=r"numerics\.dt_max = 0\.001 s"):
        field_run.check(cf.apply_settings(cf.Scene(), {"numerics.dt_max": 1e-3}), "1d")
    # --scene auto checks its candidate field scenes quietly: it warns only if it runs one
    from cohfipy.scenes import check_scene

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_scene(cf.apply_settings(cf.Scene(), {"numerics.convection": "central"}), "auto")
    # the limits are the map's: every upwind run at dt <= SAFE_DT followed the analysis
    path = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "results", "numerical_stability.json")
    with open(path) as fh:
        runs = json.load(fh)["runs"]
    inside = [r for r in runs if r["scheme"] == checks.SAFE_CONVECTION and r["dt"] <= checks.SAFE_DT]
    assert inside and all(r["class"] == "linear" for r in inside)
    assert any(r["dt"] == checks.SAFE_DT for r in inside)       # the limit itself was run
    assert any(r["class"] != "linear" for r in runs if r["dt"] > checks.SAFE_DT)
    assert any(r["class"] in ("diverged", "sweep limit") for r in runs if r["scheme"] == "central")


def test_horizontal_round_off_stays_round_off_in_2d():
    """The uniform riser in 2-D: nothing drives horizontal motion, and the sweeps must not amplify
    its round-off. With plain SIMPLE coefficients in the pressure correction (the neighbours'
    transport left in the diagonal) it grew ~4 decades in 36 steps here (9.6e-10 m/s at 0.01 s)
    and later blew up; with the SIMPLEC-type coefficients it stays at round-off (1e-13 m/s when
    this test was written, 5e-17 m/s on another machine: the level depends on the CPU/BLAS/numpy
    build, so it is not asserted).

    Asserted instead: it does not grow (max |u_x| over the second half of the run at most 10x its
    max over t in [T/4, T/2], where round-off has built up from the exact zero at t = 0; measured
    ratio ~1, SIMPLE's growth is 1e4), and an absolute bound of 1e-10 m/s, below SIMPLE's 9.6e-10."""
    end = 0.01
    scene = cf.apply_settings(cf.Scene(), {"box.cells": "25,56,1", "solids_fraction": 0.00225, "end_time": end})
    history = []   # (t, max |u_x| over the three phases); x, component 0, is horizontal in 2-D

    def record(state, stats):
        history.append((state.t, max(float(np.max(np.abs(state.u[k][0]))) for k in range(3))))

    res = field_run.run(scene, "2d", on_step=record)
    t, horizontal = np.array(history).T
    earlier = horizontal[(t >= end / 4) & (t <= end / 2)]
    later = horizontal[t > end / 2]
    assert earlier.size and later.size and t[-1] == pytest.approx(end)
    # the 1e-15 m/s floor only matters if a build keeps u_x exactly zero until T/2
    assert later.max() <= 10 * max(earlier.max(), 1e-15), (earlier.max(), later.max())
    assert horizontal.max() < 1e-10
    assert max(np.max(np.abs(res.state.u[k][0])) for k in range(3)) == horizontal[-1]


@pytest.mark.parametrize("signame, status, says", [("SIGINT", 130, "interrupted"),
                                                  ("SIGTERM", 143, "terminated by SIGTERM")])
def test_ctrl_c_keeps_a_checkpoint_that_restarts(tmp_path, signame, status, says):
    """Ctrl-C (SIGINT) or a batch scheduler's SIGTERM in a field run: exit 130 / 143, one line
    naming the signal and what was kept, among it a checkpoint of the last good state, from which
    --restart continues."""
    import json
    import os
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    marker, fast = tmp_path / "started", tmp_path / "fast"
    plugin = tmp_path / "slow.py"
    plugin.write_text(textwrap.dedent(f"""
        import pathlib, time
        from cohfipy.closures.drag import koch_hill_benyahia as khb
        calls = [0]
        def slow(*a, **k):
            calls[0] += 1
            # some steps in: then it crawls (not in the resumed run, which the test lets run fast)
            if calls[0] > 200 and not pathlib.Path({str(fast)!r}).exists():
                pathlib.Path({str(marker)!r}).write_text("x")
                time.sleep(0.02)
            return khb(*a, **k)
        """))
    out = tmp_path / "out"
    riser = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models", "riser.py")
    args = ["run", riser, "--scene", "1d", "--set", "box.cells=1,8,1", "--set", "end_time=0.05",
            "--set", f"closures.drag={plugin}:slow", "--out", str(out), "--no-progress"]
    def default_signals():   # a background job's inherited SIG_IGN would make Ctrl-C a no-op
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    proc = subprocess.Popen([sys.executable, "-m", "cohfipy.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)
    start = time.monotonic()
    while not marker.exists():
        assert time.monotonic() - start < 60 and proc.poll() is None
        time.sleep(0.01)
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    lines = err.strip().splitlines()
    assert lines[0].startswith("cohfipy: the 1d scene: about ")   # said before the run starts
    assert len(lines) == 2 and lines[1].startswith(f"cohfipy: {says}; kept:") and "checkpoint.npz" in lines[1]
    checkpoint = out / "riser_checkpoint.npz"
    fast.write_text("x")
    resumed = subprocess.run([sys.executable, "-m", "cohfipy.cli", *args[:-3], "--restart", str(checkpoint),
                              "--json", "-", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["end_time"] == 0.05


def test_a_grid_finer_than_a_particle_is_one_warning_line(capsys):
    from cohfipy.cli import main

    import os
    riser = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models", "riser.py")
    assert main(["run", riser, "--scene", "2d", "--set", "box.cells=60,4,1", "--set", "end_time=2e-5",
                 "--no-progress"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    warnings = [line for line in err if "warning" in line]
    assert warnings == ["cohfipy: warning: box.cells: cells of 5.39e-05 m are finer than a particle diameter "
                        "(6.4e-05 m); the continuum model is not meant for that"]
    others = [line for line in err if line not in warnings]
    assert len(others) == 1 and others[0].startswith("cohfipy: the 2d scene: about ")


def test_a_seeded_start_keeps_the_box_solid_fraction():
    from cohfipy.fields.grid import Grid

    grid = Grid.of(cf.Scene().box, "2d")
    st = field_state.FieldState.uniform(grid, n_1=1e11, theta=1e-6, dt=1e-5, perturbation=1e-3)
    assert np.mean(st.n_1) == pytest.approx(1e11, rel=1e-14) and 5e-4 < np.std(st.n_1) / 1e11 < 2e-3
    with pytest.raises(cf.InputError, match="perturbation"):
        cf.Scene(perturbation=0.5)
