"""Hostile input and failing runs, as a user meets them: one line, a documented exit status.

Bad input: exit 2, one line naming the parameter, before any work, nothing written. A run that
fails (a misbehaving plugin, non-finite values): exit 3, one line saying what, where and what was
kept. Ctrl-C: exit 130, one line. A reader that goes away: exit 141, no traceback. Most cases run
in-process through cohfipy.cli.main (fast); the signal and pipe cases need a real process.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import cohfipy as cf
from cohfipy.cli import main
from cohfipy.physics import Physics

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RISER = os.path.join(ROOT, "models", "riser.py")
CASE1 = os.path.join(ROOT, "models", "case1.py")
CASE2 = os.path.join(ROOT, "models", "case2.py")


def one_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


BAD_SETS = [   # (--set ..., what the one line must name)
    ("particles=5", "particles"), ("particles.d=1e308", "particles.d"), ("particles.d=nan", "particles.d"),
    ("particles.d=-1e-5", "particles.d"), ("particles.rho=0", "particles.rho"), ("particles.e_int=1.01", "e_int"),
    ("particles.nu=0.5", "particles.nu"), ("gas.rho=1e-300", "gas.rho"), ("gas.mu=0", "gas.mu"),
    ("gas.velocity=inf", "gas.velocity"), ("gas=none", "gas"), ("solids_fraction=1e-9", "solids_fraction"),
    ("solids_fraction=0.7", "solids_fraction"), ("solids_fraction=abc", "solids_fraction"),
    ("theta0=-1", "theta0"), ("theta0=1e300", "theta0"), ("end_time=0", "end_time"), ("end_time=nan", "end_time"),
    ("end_time=1e300", "end_time"), ("cohesion.v_a_crit=-0.001", "v_a_crit"), ("cohesion.v_a_crit=1e9", "v_a_crit"),
    ("cohesion.hamaker=-1e-19", "hamaker"), ("cohesion.v_b_ratio=0", "v_b_ratio"), ("cohesion.d_min=1", "d_min"),
    ("cohesion.roughness=3", "cohesion.roughness"), ("cohesion.roughness.rms_small=0", "rms_small"),
    ("box.cells=1,2,3,4", "box.cells"), ("box.cells=0,1,1", "box.cells"), ("box.size=1,1,-1", "box.size"),
    ("box.cells=a,b,c", "box.cells"), ("options.energy_exchange=lots", "options.energy_exchange"),
    ("options.collision_rates=twice", "collision_rates"), ("options.transfer_heating=some", "transfer_heating"),
    ("options.mfix_gas_terms=maybe", "mfix_gas_terms"), ("options.steady_tolerance=2", "steady_tolerance"),
    ("options.averaging_window=0", "averaging_window"), ("numerics.rtol=0.5", "numerics.rtol"),
    ("numerics.method=RK45", "numerics.method"), ("numerics.samples=2", "numerics.samples"),
    ("numerics.theta_floor=1", "theta_floor"), ("closures.drag=nosuch", "closures.drag"),
    ("closures.viscosity=x", "closures.viscosity"), ("closures.drag=/no/such.py:f", "does not exist"),
    ("name=../../x", "name"), ("name=", "name"), ("name=a/b", "name"), ("noequals", "KEY=VALUE"),
    ("=3", "KEY=VALUE"), ("particles.colour=red", "particles.colour"), ("nosuch.key=1", "nosuch.key"),
    # physical lower bounds (below them: underflow, division by zero, a collision that never ends, a hang)
    ("particles.d=1e-300", "particles.d = 1e-300: must be in [1e-07, 0.1] m"),
    ("particles.rho=1e-100", "particles.rho = 1e-100: must be in [1, 100000] kg m^-3"),
    ("particles.E=1e-300", "particles.E = 1e-300: must be in [10000, 1e+13] Pa"),
    ("particles.e_int=1e-300", "particles.e_int = 1e-300: must be in [0.05, 1]"),
    ("cohesion.roughness.lambda_small=1e-300", "cohesion.roughness.lambda_small = 1e-300: must be in [1e-12, 0.1] m"),
    ("cohesion.d_min=1e-300", "cohesion.d_min = 1e-300: must be in [1e-12, 1e-06] m"),
    ("numerics.theta_floor=0", "numerics.theta_floor = 0.0: must be in (0, 1e-08] m^2 s^-2"),
    ("numerics.max_rhs_evaluations=10", "numerics.max_rhs_evaluations = 10: must be an integer in [1000, 1000000000]"),
    # every message gives the range, whatever was wrong with the value
    ("particles.d=nan", "particles.d = nan: must be a finite number in [1e-07, 0.1] m"),
    ("end_time=inf", "end_time = inf: must be a finite number in (0, 1e+06] s"),
    ("solids_fraction=abc", "solids_fraction = 'abc': must be a number in [1e-07, 0.6)"),
    ("theta0=", "theta0 = '': must be a number in (0, 10000] m^2 s^-2"),
    ("numerics.samples=many", "numerics.samples = 'many': must be an integer in [3, 1000000]"),
    ("cohesion.roughness.rms_large=0", "cohesion.roughness.rms_large = 0.0: must be in [1e-12, 0.1] m"),
    ("particles.d.x=5", "particles.d is a single value (6.4e-05), not a group of parameters"),
    # plugin paths that are not Python files
    ("closures.drag=/etc/passwd:f", "'/etc/passwd' is not a Python file (.py)"),
    ("closures.drag=:", "must be 'package.module:function' or 'path/to/file.py:function'"),
    ("closures.drag=/tmp:f", "'/tmp' is a folder, not a Python file (.py)"),
]


@pytest.mark.parametrize("setting, names", BAD_SETS)
def test_bad_setting_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, setting, names):
    out = tmp_path / "out"
    assert main(["run", RISER, "--set", setting, "--json", str(tmp_path / "r.json"), "--out", str(out)]) == 2
    line = one_line(capsys)
    assert line.startswith("cohfipy: error: ") and names in line
    assert not out.exists() and os.listdir(tmp_path) == []


@pytest.mark.parametrize("argv, names", [
    (["run", RISER, "--set", "end_time=1", "--set", "end_time=2"], "given twice"),
    (["run", RISER, "--set", "cohesion.hamaker=1e-19", "--set", "cohesion.v_a_crit=0.005"], "give one of the two"),
    (["run", RISER, "--scene", "4d"], "--scene"),
    (["run", RISER, "--bogus"], "--bogus"),
    (["run"], "model"),
    (["run", "/no/such/model.py"], "no such model file"),
    (["sweep", RISER], "defines no 'sweep"),
    (["sweep", CASE1, "--set", "cohesion.v_a_crit=0.001"], "is swept by 'case1'"),
    (["sweep", CASE1, "--jobs", "0"], "--jobs"),
    (["sweep", CASE1, "--jobs", "two"], "--jobs"),
    (["vcrit", "--hamaker", "-1e-19"], "--hamaker = -1e-19"),
    (["vcrit", "--hamaker", "1e-19", "--d", "1e308"], "--d"),
    (["vcrit"], "one of the arguments"),
    (["nosuchcommand"], "invalid choice"),
    # two settings that name one thing
    (["run", RISER, "--set", "closures.exchange=none", "--set", "options.energy_exchange=gidaspow"],
     "closures.exchange = 'none': conflicts with options.energy_exchange = 'gidaspow'"),
    (["sweep", CASE1, "--set", "cohesion.hamaker=1e-19"], "conflicts with the grid key cohesion.v_a_crit"),
    (["sweep", CASE2, "--jobs", "99999999999"], "--jobs = 99999999999: must be an integer in [1, 256]"),
    (["run", RISER, "--json", ""], "--json = ''"),
    (["run", RISER, "--out", ""], "--out = ''"),
    (["sweep", CASE1, "--out", ""], "--out = ''"),
    # cohfipy vcrit: the ranges of --set
    (["vcrit", "--hamaker", "1e-19", "--d-min", "1e-300"], "--d-min = 1e-300: must be in [1e-12, 1e-06] m"),
    (["vcrit", "--hamaker", "1e-19", "--d", "1e-300"], "--d = 1e-300: must be in [1e-07, 0.1] m"),
    (["vcrit", "--hamaker", "1e-10"], "--hamaker = 1e-10: must be in (0, 1e-15] J"),
    (["vcrit", "--v-crit", "1e9"], "--v-crit = 1000000000.0: must be in [0, 1000] m s^-1"),
    (["vcrit", "--hamaker", "1e-19", "--d-min", "1"], "--d-min = 1.0"),
    (["vcrit", "--hamaker", "1e-19", "--rtol", "1e-30"], "--rtol = 1e-30: must be in (1e-13, 0.01)"),
])
def test_bad_command_lines(tmp_path, capsys, monkeypatch, argv, names):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert names in one_line(capsys)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("argv", [["--hamaker", "-1e-19"], ["--hamaker", "abc"], [], ["--v-crit", "0"],
                                  ["--hamaker", "1e-19", "--rtol", "1"]])
def test_vcrit_errors_have_one_prefix(capsys, argv):
    """Its own checks and argparse's say the same 'cohfipy vcrit: error:'."""
    assert main(["vcrit", *argv]) == 2
    assert one_line(capsys).startswith("cohfipy vcrit: error: ")


def test_type_errors_say_what_type_and_numpy_numbers_are_numbers():
    import numpy as np

    from cohfipy.errors import InputError

    with pytest.raises(InputError, match=r"solids_fraction = '0.01': must be a number in \[1e-07, 0.6\)"):
        cf.Scene(solids_fraction="0.01")
    with pytest.raises(InputError, match="must be an integer in"):
        cf.Numerics(samples=3.0)
    scene = cf.Scene(numerics=cf.Numerics(samples=np.int64(5)), solids_fraction=np.float32(0.02),
                     box=cf.Box(cells=(np.int64(2), 3, 4)))
    assert scene.numerics.samples == 5 and type(scene.numerics.samples) is int
    assert type(scene.solids_fraction) is float and scene.box.cells == (2, 3, 4)
    sweep = cf.Sweep(grid={"solids_fraction": np.array([0.01, 0.02])}, x="solids_fraction")
    assert sweep.grid == {"solids_fraction": [0.01, 0.02]}
    assert [p["solids_fraction"] for p in sweep.points()] == [0.01, 0.02]


def test_a_grid_holding_both_of_a_pair_is_refused(tmp_path, capsys):
    model = write(tmp_path, "both.py", """
        import cohfipy as cf
        scene = cf.Scene()
        sweep = cf.Sweep(grid={"cohesion.v_a_crit": [0.003], "cohesion.hamaker": [1e-19]}, x="cohesion.v_a_crit")
        """)
    assert main(["sweep", model, "--out", str(tmp_path / "out")]) == 2
    line = one_line(capsys)
    assert "sweep.grid" in line and "cohesion.hamaker" in line and "cohesion.v_a_crit" in line
    assert not (tmp_path / "out").exists()


SWEEP_MODEL = """
    import cohfipy as cf
    scene = cf.Scene(name="s", end_time=0.1, gas={gas}, cohesion=cf.Cohesion(v_a_crit=0.003))
    sweep = cf.Sweep(name="sw", grid={{"solids_fraction": [0.01, 0.02]}}, x="solids_fraction",
                     figures=[cf.Figure("ok", y="theta"), cf.Figure("bad", y={y!r})])
    """


@pytest.mark.parametrize("y, gas", [("k_21", "cf.Gas()"), ("beta_1", "cf.Gas()"), ("n_2", "cf.Gas()"),
                                    ("time", "cf.Gas()"), ("hamaker", "cf.Gas()"), ("entrainment_rate", "None"),
                                    ("slip_singlet", "None")])
def test_a_figure_of_a_quantity_the_rows_lack_is_refused_before_any_work(tmp_path, capsys, y, gas):
    model = write(tmp_path, "sweep.py", SWEEP_MODEL.format(y=y, gas=gas))
    out = tmp_path / "out"
    assert main(["sweep", model, "--out", str(out), "--no-progress"]) == 2
    line = one_line(capsys)
    assert line.startswith(f"cohfipy: error: figure bad.y = '{y}': is not a result of this sweep's runs")
    assert not out.exists()


def test_string_valued_grid_keys_are_drawn_as_categories(tmp_path, capsys):
    model = write(tmp_path, "sweep.py", """
        import cohfipy as cf
        scene = cf.Scene(name="s", end_time=0.1)
        sweep = cf.Sweep(name="sw", grid={"options.transfer_heating": ["none", "mixing"],
                                          "closures.drag": ["koch_hill_benyahia", "wen_yu"]},
                         x="options.transfer_heating", figures=[cf.Figure("f", y="theta")])
        """)
    out = tmp_path / "out"
    assert main(["sweep", model, "--out", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "sw.json").read_text())
    assert doc["figures_complete"] and (out / "f.png").exists()
    from cohfipy import plots
    from cohfipy.model import load_model

    sweep = load_model(model).sweep
    drawn = plots.sweep_figure(doc["rows"], sweep.figures[0], sweep.x, str(tmp_path / "again.png"),
                               series_key="closures.drag")
    ax = drawn["axes"][0]
    assert ax["xlabel"] == "options.transfer_heating" and ax["xticklabels"] == ["none", "mixing"]
    assert [ln["label"] for ln in ax["lines"] if not ln["label"].startswith("not steady")] == [
        "closures.drag = koch_hill_benyahia", "closures.drag = wen_yu"]
    theta = {(r["options.transfer_heating"], r["closures.drag"]): r["theta"] for r in doc["rows"]}
    assert ax["lines"][0]["x"] == [0.0, 1.0]
    assert ax["lines"][0]["y"] == [theta[("none", "koch_hill_benyahia")], theta[("mixing", "koch_hill_benyahia")]]


def test_bare_command_prints_usage_and_version(capsys):
    assert main([]) == 2
    assert one_line(capsys).startswith("usage: cohfipy")
    assert main(["--version"]) == 0
    from cohfipy import __version__

    assert capsys.readouterr().out.strip() == f"cohfipy {__version__}"


@pytest.mark.parametrize("source, says", [
    ("import cohfipy as cf\nscene = cf.Scene(\n", "SyntaxError at"),
    ("import cohfipy as cf\n\nx = 1 / 0\n", "ZeroDivisionError at"),
    ("import cohfipy as cf\nscene = cf.Scene(particles=dict(d=1e-4))\n", "must be a cohfipy.Particles"),
    ("import cohfipy as cf\nscene = cf.Scene(solids_fraction=2)\n", "solids_fraction"),
    ("scene = 3\n", "must define 'scene"),
    ("import sys\nsys.exit(4)\n", "exit(4)"),
    ("raise GeneratorExit('x')\n", "GeneratorExit at"),
    ("import cohfipy as cf\nscene = cf.Scene(cohesion=cf.Cohesion(v_a_crit=0.003, hamaker=1e-19))\n",
     "give one of the two"),
])
def test_broken_model_scripts(tmp_path, capsys, source, says):
    path = write(tmp_path, "model.py", source)
    assert main(["run", path]) == 2
    line = one_line(capsys)
    assert line.startswith("cohfipy: error: ") and says in line and path in line   # what, and in which model
    if "cf.Scene(" in source or " at" in says:
        assert f"{path}:" in line   # and its line


def test_output_paths_checked_before_any_work(tmp_path, capsys, monkeypatch):
    import cohfipy.homogeneous as hom

    monkeypatch.setattr(hom, "run_batch", lambda *a, **k: pytest.fail("work started"))
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for argv, says in ((["--out", str(a_file)], "is a file"), (["--json", str(tmp_path)], "is a folder"),
                       (["--json", str(a_file / "r.json")], "is a file, not a folder")):
        assert main(["run", RISER, *argv]) == 2
        assert says in one_line(capsys)
    assert sorted(os.listdir(tmp_path)) == ["file"]


PLUGINS = '''
import time
import numpy as np
from cohfipy.closures.drag import koch_hill_benyahia as khb

def nan(*a, **k): return np.nan * khb(*a, **k)
def negative(*a, **k): return -khb(*a, **k)
def zero(*a, **k): return 0.0 * khb(*a, **k)
def infinite(*a, **k): return np.inf + khb(*a, **k)
def raises(*a, **k): raise ValueError("plugin exploded")
def string(*a, **k): return "fast"
def wrong_shape(*a, **k): return np.ones(7)
def late_nan(phi, phi_i, slip, d_i, rho_g, mu_g):
    return np.where(np.abs(slip) > 0.2, np.nan, khb(phi, phi_i, slip, d_i, rho_g, mu_g))
def doubled(*args, **kwargs): return 2 * khb(*args, **kwargs)
def _doublets(factor, *a):
    beta = np.array(khb(*a), dtype=float)   # species along the first axis: [singlets, doublets]
    beta[1] *= factor
    return beta
def negative_for_doublets(*a): return _doublets(-1.0, *a)     # no doublets at the first call
def zero_for_doublets(*a): return _doublets(0.0, *a)
def scalar(*a): return 100.0
def complex_valued(*a): return khb(*a) + 0.5j
def exits(*a): import sys; sys.exit(0)
def generator_exit(*a): raise GeneratorExit("stop")
'''


@pytest.mark.parametrize("name, says", [
    ("nan", "non-finite"), ("negative", "<= 0"), ("zero", "<= 0"), ("infinite", "non-finite"),
    ("raises", "raised ValueError: plugin exploded"), ("string", "str, not numbers"), ("wrong_shape", "shape (7,)"),
    ("late_nan", "t = "), ("negative_for_doublets", "where the species is present"),
    ("zero_for_doublets", "<= 0"), ("scalar", "one coefficient per species"),
    ("complex_valued", "complex values for real inputs"), ("exits", "raised SystemExit"),
    ("generator_exit", "raised GeneratorExit: stop"),
])
def test_misbehaving_plugin_stops_the_run_naming_it(tmp_path, capsys, name, says):
    plugin = write(tmp_path, "plugins.py", PLUGINS)
    out = tmp_path / "out"
    code = main(["run", RISER, "--set", f"closures.drag={plugin}:{name}", "--out", str(out)])
    assert code == 3
    line = one_line(capsys)
    assert line.startswith("cohfipy: run failed:") and f"closure drag '{plugin}:{name}'" in line
    assert says in line and "nothing written" in line
    assert os.listdir(out) == []


OTHER_PLUGINS = '''
import dataclasses
import numpy as np
from cohfipy.closures.cohesion import kellogg_2017
from cohfipy.closures.kinetic import garzo_dufty_1999

def s_agg_above_one_later(theta, v_a, v_b, e):   # fine at theta0 = 1e-6, wrong once the riser heats
    f = kellogg_2017(theta, v_a, v_b, e)
    return dataclasses.replace(f, s_agg=np.where(theta > 2e-6, 1.5, f.s_agg))

def kinetic(*a, **k): return garzo_dufty_1999(*a, **k)
def negative_cooling(*a, **k): return garzo_dufty_1999(*a, **k)
negative_cooling.cooling_rate = lambda phi, theta, d, e, g0: -garzo_dufty_1999.cooling_rate(phi, theta, d, e, g0)
def text_cooling(*a, **k): return garzo_dufty_1999(*a, **k)
text_cooling.cooling_rate = lambda phi, theta, d, e, g0: "fast"
def nan_cooling_later(*a, **k): return garzo_dufty_1999(*a, **k)
nan_cooling_later.cooling_rate = lambda phi, theta, d, e, g0: np.where(
    theta > 2e-6, np.nan, garzo_dufty_1999.cooling_rate(phi, theta, d, e, g0))
'''


@pytest.mark.parametrize("kind, name, says", [
    ("cohesion", "s_agg_above_one_later", "closure cohesion '{}' returned s_agg outside [0, 1] (1.5) at t = "),
    ("kinetic", "negative_cooling", "closure kinetic.cooling_rate '{}' returned a negative value"),
    ("kinetic", "text_cooling", "closure kinetic.cooling_rate '{}' returned a str, not numbers"),
    ("kinetic", "nan_cooling_later", "closure kinetic.cooling_rate '{}' returned a non-finite value"),
])
def test_every_call_of_a_plugin_is_checked(tmp_path, capsys, kind, name, says):
    """Not only the first call (no doublets, theta0): a result that goes wrong later, and the
    kinetic closure's cooling_rate fast path, are refused naming the closure and the path."""
    spec = f"{write(tmp_path, 'others.py', OTHER_PLUGINS)}:{name}"
    assert main(["run", RISER, "--set", f"closures.{kind}={spec}"]) == 3
    line = one_line(capsys)
    assert says.format(spec) in line, line


def test_the_diagnosis_names_the_cooling_rate_that_failed(tmp_path):
    """The homogeneous run takes the cooling_rate path (transport=False): so does its diagnosis."""
    import numpy as np

    from cohfipy import homogeneous

    spec = f"{write(tmp_path, 'others.py', OTHER_PLUGINS)}:nan_cooling_later"
    ode = homogeneous.HomogeneousODE(Physics(cf.Scene(closures={"kinetic": spec})), 0.01)
    z = ode.initial(1e-5)
    assert "closure kinetic.cooling_rate" in ode.diagnosis(0.5, z)
    assert ode.diagnosis(0.5, ode.initial(1e-6)).endswith("t = 0.5 s")   # fine there: nothing named
    assert np.isfinite(ode(0.0, ode.initial(1e-6))).all()


@pytest.mark.parametrize("source, says", [
    ("import sys\nsys.exit(0)\n", "SystemExit"), ("raise GeneratorExit('x')\n", "GeneratorExit"),
    ("raise BaseException('x')\n", "BaseException"),
])
def test_a_plugin_module_that_exits_at_import_is_bad_input(tmp_path, capsys, source, says):
    plugin = write(tmp_path, "exits.py", source + "def drag(*a): return 1.0\n")
    assert main(["run", RISER, "--set", f"closures.drag={plugin}:drag"]) == 2
    line = one_line(capsys)
    assert line.startswith("cohfipy: error: closures.drag") and says in line


def test_plugin_written_the_natural_way_runs(tmp_path, capsys):
    plugin = write(tmp_path, "plugins.py", PLUGINS)
    assert main(["run", RISER, "--set", f"closures.drag={plugin}:doubled", "--set", "end_time=0.2",
                 "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["closures"]["drag"] == f"{plugin}:doubled"


def test_a_failing_point_in_a_batched_sweep_costs_only_that_point(tmp_path, capsys, monkeypatch):
    """A batch that fails (here: a singular Newton matrix, as a real integrator failure would
    raise) is rerun point by point; only the bad point is lost, and the one line says so."""
    import numpy as np

    import cohfipy.homogeneous as hom

    real = hom.solve_ivp

    def flaky(fun, *args, **kwargs):
        if kwargs.get("vectorized"):          # the batched integration
            raise np.linalg.LinAlgError("Factor is exactly singular")
        if abs(fun.physics.v_a_crit - 0.45e-2) < 1e-12:
            raise ZeroDivisionError("float division by zero")
        return real(fun, *args, **kwargs)

    monkeypatch.setattr(hom, "solve_ivp", flaky)
    out = tmp_path / "sweep"
    assert main(["sweep", CASE1, "--out", str(out), "--no-progress", "--set", "end_time=0.2"]) == 3
    line = one_line(capsys)
    assert "1 of 4 sweep points failed" in line and "0.0045" in line and "kept:" in line
    doc = json.loads((out / "case1.json").read_text())
    assert doc["finished"] == 3 and doc["complete"] is False
    assert doc["figures_complete"] and doc["figures"] == ["fig2a", "fig2b", "case1_theta"]
    assert [r["cohesion.v_a_crit"] for r in doc["rows"]] == [0.22e-2, 0.34e-2, 0.59e-2]


def test_in_range_inputs_give_finite_answers(capsys):
    """Inputs inside the documented ranges run to a finite, non-negative answer, with a note
    where the answer needs one (a uniform non-cohesive riser cools to the theta floor)."""
    cases = [["cohesion.v_a_crit=0"], ["solids_fraction=1e-6"], ["cohesion.v_a_crit=10"],
             ["end_time=1e5"], ["closures.cohesion=non_cohesive"], ["solids_fraction=0.59"],
             ["theta0=1e3"], ["particles.e_int=1"], ["theta0=1e-300"], ["particles.d=1e-7"], ["particles.rho=1"],
             ["cohesion.hamaker=1e-19", "particles.E=1e4"], ["cohesion.hamaker=1e-19", "particles.e_int=0.05"],
             ["cohesion.hamaker=1e-19", "particles.e_int=0.999999999"],
             ["cohesion.hamaker=1e-19", "cohesion.roughness.lambda_small=1e-12"],
             ["cohesion.hamaker=1e-19", "cohesion.d_min=1e-12"], ["numerics.theta_floor=1e-300"],
             # a species that never forms ends within the integrator's atol of zero, not an error
             ["theta0=943", "particles.rho=829", "particles.e_int=0.959", "particles.d=0.00303",
              "options.energy_exchange=none"]]
    for sets in cases:
        argv = ["run", RISER, "--json", "-", "--scene", "homogeneous"]
        for s in sets:
            argv += ["--set", s]
        assert main(argv) == 0, (sets, capsys.readouterr().err)
        captured = capsys.readouterr()
        assert captured.err == "", (sets, captured.err)   # not even a NumPy warning
        rep = json.loads(captured.out)
        for key in ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet"):
            assert rep[key] is not None and rep[key] == rep[key], (sets, key)   # finite (JSON null otherwise)
        assert rep["agglomerate_fraction"] >= 0 and rep["theta"] > 0, sets


def test_auto_decides_every_in_range_input_without_a_word():
    """--scene auto's stability decision on the same in-range inputs: a scene kind, a finite
    growth rate (or none), and not even a NumPy warning (they are errors here)."""
    import warnings

    from cohfipy import homogeneous
    from cohfipy.model import load_model
    from cohfipy.params import apply_settings
    from cohfipy.stability.analysis import decide

    base = load_model(RISER).scene
    for sets in (["cohesion.v_a_crit=0"], ["solids_fraction=1e-6"], ["cohesion.v_a_crit=10"],
                 ["closures.cohesion=non_cohesive"], ["solids_fraction=0.59"], ["particles.e_int=1"],
                 ["particles.d=1e-7"], ["particles.rho=1"], ["cohesion.hamaker=1e-19", "particles.e_int=0.05"],
                 ["theta0=943", "particles.rho=829", "particles.e_int=0.959", "particles.d=0.00303",
                  "options.energy_exchange=none"], ["closures.drag=wen_yu"], ["closures.solids_drag=syamlal"]):
        scene = apply_settings(base, sets)
        result = homogeneous.run(scene)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            decision = decide(scene, result)
        assert decision.kind in ("homogeneous", "1d", "2d"), sets
        assert decision.growth_rate is None or np.isfinite(decision.growth_rate), sets
        assert decision.reason, sets


def test_a_crawling_integration_stops_at_the_evaluation_cap(tmp_path, capsys):
    plugin = write(tmp_path, "stiff.py", """
        from cohfipy.closures.drag import koch_hill_benyahia as khb
        def drag(*a, **k): return 1e300 * khb(*a, **k)
        """)
    start = time.monotonic()
    assert main(["run", RISER, "--set", f"closures.drag={plugin}:drag",
                 "--set", "numerics.max_rhs_evaluations=2000"]) == 3
    line = one_line(capsys)
    assert "2000 right-hand-side evaluations (numerics.max_rhs_evaluations)" in line and "nothing written" in line
    assert time.monotonic() - start < 10


def test_ctrl_c_while_drawing_figures_marks_the_record_interrupted(tmp_path, capsys, monkeypatch):
    from cohfipy import plots

    real, drawn = plots.sweep_figure, []

    def interrupted_on_the_second(rows, figure, *args, **kwargs):
        if drawn:
            raise KeyboardInterrupt
        drawn.append(figure.name)
        return real(rows, figure, *args, **kwargs)

    monkeypatch.setattr(plots, "sweep_figure", interrupted_on_the_second)
    out = tmp_path / "out"
    assert main(["sweep", CASE1, "--out", str(out), "--no-progress", "--set", "end_time=0.2"]) == 130
    assert one_line(capsys).startswith("cohfipy: interrupted; kept:")
    doc = json.loads((out / "case1.json").read_text())
    assert doc["interrupted"] is True and doc["complete"] is False and doc["finished"] == 4
    assert doc["figures"] == ["fig2a"] and doc["figures_complete"] is False


def test_output_files_follow_the_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert main(["run", RISER, "--set", "end_time=0.2", "--out", str(tmp_path / "out"),
                     "--json", str(tmp_path / "r.json")]) == 0
        assert main(["sweep", CASE1, "--set", "end_time=0.2", "--out", str(tmp_path / "sweep"), "--no-progress"]) == 0
        os.umask(0o027)
        assert main(["run", RISER, "--set", "end_time=0.2", "--json", str(tmp_path / "group.json")]) == 0
    finally:
        os.umask(old)
    files = [tmp_path / "r.json", *(tmp_path / "out").iterdir(), *(tmp_path / "sweep").iterdir()]
    assert {f.suffix for f in files} == {".json", ".csv", ".png"}
    assert {oct(f.stat().st_mode & 0o777) for f in files} == {"0o644"}
    assert oct((tmp_path / "group.json").stat().st_mode & 0o777) == "0o640"


def test_a_figure_that_cannot_be_written_is_a_run_error(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    def disk_full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", disk_full)
    out = tmp_path / "out"
    assert main(["run", RISER, "--set", "end_time=0.2", "--out", str(out)]) == 3
    line = one_line(capsys)
    assert "cannot write" in line and "riser_series.png (No space left on device)" in line
    assert "kept:" in line and "riser.json" in line
    assert sorted(os.listdir(out)) == ["riser.json", "riser_series.csv"]   # no temporary left


def test_sweep_answer_does_not_depend_on_jobs(tmp_path, capsys):
    rows = []
    for jobs in ("1", "2"):
        assert main(["sweep", CASE1, "--out", str(tmp_path / jobs), "--no-progress", "--jobs", jobs,
                     "--set", "end_time=0.3"]) == 0
        rows.append(json.loads((tmp_path / jobs / "case1.json").read_text())["rows"])
    for a, b in zip(*rows):
        assert a["agglomerate_fraction"] == pytest.approx(b["agglomerate_fraction"], rel=1e-4)


# ------------------------------------------------------------------ real processes: signals, pipes

def _default_signals():
    """In the child: SIGINT and SIGTERM at their defaults, whatever this process inherited (a shell
    runs a background job with SIGINT ignored, and Python then never raises KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _cohfipy(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "cohfipy.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals, **kwargs)


def _wait_for(path, timeout=30.0):
    start = time.monotonic()
    while not os.path.exists(path):
        if time.monotonic() - start > timeout:
            pytest.fail(f"{path} never appeared")
        time.sleep(0.01)


@pytest.mark.parametrize("where", ["model", "closure"])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, where):
    """Ctrl-C while the model loads, or in the middle of the integration (a slow closure)."""
    marker = tmp_path / "started"
    if where == "model":
        model = write(tmp_path, "slow_model.py", f"""
            import pathlib, time
            import cohfipy as cf
            pathlib.Path({str(marker)!r}).write_text("x")
            time.sleep(30)
            scene = cf.Scene()
            """)
        args = ["run", model]
    else:
        plugin = write(tmp_path, "slow.py", f"""
            import pathlib, time
            from cohfipy.closures.drag import koch_hill_benyahia as khb
            def slow(*a, **k):
                pathlib.Path({str(marker)!r}).write_text("x")
                time.sleep(0.01)
                return khb(*a, **k)
            """)
        args = ["run", RISER, "--set", f"closures.drag={plugin}:slow"]
    proc = _cohfipy(*args)
    _wait_for(marker)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["cohfipy: interrupted; nothing written"]


def test_ctrl_c_during_a_sweep_writes_an_incomplete_record(tmp_path):
    marker = tmp_path / "started"
    plugin = write(tmp_path, "slow.py", f"""
        import pathlib, time
        from cohfipy.closures.drag import koch_hill_benyahia as khb
        calls = [0]
        def slow(*a, **k):
            calls[0] += 1
            if calls[0] > 50:      # well into the (batched) integration, it crawls
                pathlib.Path({str(marker)!r}).write_text("x")
                time.sleep(0.01)
            return khb(*a, **k)
        """)
    out = tmp_path / "sweep"
    proc = _cohfipy("sweep", CASE1, "--out", str(out), "--no-progress", "--set", f"closures.drag={plugin}:slow")
    _wait_for(marker)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cohfipy: interrupted; kept:") and "case1.json" in lines[0]
    doc = json.loads((out / "case1.json").read_text())
    assert doc["interrupted"] is True and doc["complete"] is False
    assert [f for f in os.listdir(out) if f.endswith(".part")] == []


@pytest.mark.parametrize("signame, status, says", [("SIGINT", 130, "interrupted"),
                                                  ("SIGTERM", 143, "terminated by SIGTERM")])
def test_ctrl_c_with_jobs_returns_promptly_and_keeps_the_finished_points(tmp_path, signame, status, says):
    """With --jobs 2, Ctrl-C or SIGTERM (a batch scheduler's time limit) terminates the workers at
    once (a chunk that crawls is not waited for) and writes the finished points."""
    marker = tmp_path / "started"
    plugin = write(tmp_path, "slow.py", f"""
        import pathlib, time
        from cohfipy.closures.drag import koch_hill_benyahia as khb
        def slow(phi, phi_i, slip, d_i, rho_g, mu_g):
            if mu_g > 1.85e-5:      # the second point crawls: minutes for its few hundred calls
                pathlib.Path({str(marker)!r}).write_text("x")
                time.sleep(1.0)
            return khb(phi, phi_i, slip, d_i, rho_g, mu_g)
        """)
    model = write(tmp_path, "sweep.py", f"""
        import cohfipy as cf
        scene = cf.Scene(name="s", end_time=0.2, closures={{"drag": {plugin + ':slow'!r}}})
        sweep = cf.Sweep(name="sw", grid={{"gas.mu": [1.8e-5, 1.9e-5]}}, x="gas.mu")
        """)
    out = tmp_path / "out"
    proc = _cohfipy("sweep", model, "--out", str(out), "--no-progress", "--jobs", "2")
    _wait_for(marker)
    _wait_for(out / "sw.csv")   # the fast point is done and written
    start = time.monotonic()
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - start < 10
    assert proc.returncode == status
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cohfipy: {says}; kept:") and "sw.json" in lines[0]
    doc = json.loads((out / "sw.json").read_text())
    assert doc["interrupted"] is True and doc["finished"] == 1 and [r["gas.mu"] for r in doc["rows"]] == [1.8e-5]


def test_reader_going_away_is_quiet(tmp_path):
    """Far more output than a pipe holds (MBs of series): the writer meets the closed pipe."""
    proc = _cohfipy("run", RISER, "--json", "-", "--series", "--set", "numerics.samples=20000", "--set", "end_time=0.2")
    proc.stdout.read(10)
    proc.stdout.close()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141 and err == ""


QUICK = ["--scene", "homogeneous", "--set", "end_time=0.05"]


def test_json_to_a_symlink_writes_its_target_and_keeps_the_link(tmp_path):
    """--json LINK: the link stays a link and its target gets the JSON (it was replaced by a
    regular file)."""
    target, link = tmp_path / "target.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    assert main(["run", RISER, *QUICK, "--json", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text())["scene"] == "homogeneous"


def test_json_to_a_fifo_is_written_through(tmp_path):
    """--json FIFO: a reader on the FIFO gets the JSON, and the FIFO stays a FIFO."""
    import stat
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = {}

    def reader():
        with open(fifo) as fh:
            got["text"] = fh.read()

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    assert main(["run", RISER, *QUICK, "--json", str(fifo)]) == 0
    thread.join(timeout=30)
    assert json.loads(got["text"])["scene"] == "homogeneous"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and os.listdir(tmp_path) == ["pipe"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
def test_json_to_a_full_device_is_one_line_and_exit_3_and_the_device_stays(capsys):
    before = os.stat("/dev/full")
    assert main(["run", RISER, *QUICK, "--json", "/dev/full"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["cohfipy: run failed: cannot write /dev/full (No space left on device); nothing written"]
    after = os.stat("/dev/full")
    assert (after.st_mode, after.st_rdev) == (before.st_mode, before.st_rdev)
