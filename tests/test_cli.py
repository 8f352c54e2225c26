"""The command line as a user meets it: results, --set, sweeps, and one-line errors with status 2."""
import json
import os
import subprocess
import sys

import pytest

import cohfipy as cf

from cohfipy.cli import main

RESULT_KEYS = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet",
               "e_eff", "steady", "scene", "definition", "closures", "options", "units")


def test_run_json_to_stdout(models_dir, capsys):
    assert main(["run", os.path.join(models_dir, "riser.py"), "--set", "end_time=0.5", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in RESULT_KEYS:
        assert key in data
    assert data["closures"]["drag"] == "koch_hill_benyahia"
    assert data["closures"]["solids_drag"] == "iddir_arastoopour"
    assert data["definition"]["end_time"] == 0.5 and data["scene"] == "homogeneous"


def test_set_changes_the_scene(models_dir, capsys):
    sets = ["solids_fraction=0.02", "cohesion.v_a_crit=0.0059", "particles.d=7e-5", "particles.rho=2400",
            "particles.e_int=0.9", "gas.rho=1.1", "gas.mu=1.9e-5", "gas.velocity=0.6",
            "options.energy_exchange=none", "options.collision_rates=seed-literal",
            "closures.solids_drag=syamlal", "closures.drag=wen_yu", "end_time=0.2"]
    args = ["run", os.path.join(models_dir, "riser.py"), "--json", "-"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    sc = data["definition"]
    assert sc["solids_fraction"] == 0.02 and sc["cohesion"]["v_a_crit"] == 0.0059
    assert sc["particles"] == dict(sc["particles"], d=7e-5, rho=2400.0, e_int=0.9)
    assert sc["gas"] == {"rho": 1.1, "mu": 1.9e-5, "velocity": 0.6}
    assert data["options"]["energy_exchange"] == "none" and data["options"]["collision_rates"] == "seed-literal"
    assert data["closures"]["solids_drag"] == "syamlal" and data["closures"]["drag"] == "wen_yu"
    assert data["closures"]["exchange"] == "none"


@pytest.mark.parametrize("args, names", [   # as a real process; the full list runs in-process in test_failures.py
    (["--set", "particles.d=-1"], "particles.d"),
    (["--set", "closures.drag=nosuchdrag"], "koch_hill_benyahia"),   # lists the known names
    (["--set", "noequals"], "KEY=VALUE"),
])
def test_bad_input_one_line_exit_2_nothing_written(models_dir, tmp_path, args, names):
    out = tmp_path / "result.json"
    proc = subprocess.run([sys.executable, "-m", "cohfipy.cli", "run", os.path.join(models_dir, "riser.py"),
                           *args, "--json", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert names in lines[0]
    assert not out.exists()


def test_missing_model_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.py")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.py" in err[0]


def test_unknown_option_is_one_line(capsys, models_dir):
    assert main(["run", os.path.join(models_dir, "riser.py"), "--bogus"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_closures_lists_every_kind(capsys):
    assert main(["closures"]) == 0
    out = capsys.readouterr().out
    for kind in ("drag", "radial", "kinetic", "solids_drag", "cohesion", "exchange"):
        assert f"{kind}  (default:" in out
    assert "koch_hill_benyahia" in out and "iddir_arastoopour" in out


def test_sweep_writes_tables_and_figures(models_dir, tmp_path, capsys):
    out = tmp_path / "case1"
    assert main(["sweep", os.path.join(models_dir, "case1.py"), "--out", str(out), "--no-progress",
                 "--set", "end_time=0.5", "--jobs", "2", "--scene", "homogeneous"]) == 0
    doc = json.loads((out / "case1.json").read_text())
    rows = doc["rows"]
    assert [r["cohesion.v_a_crit"] for r in rows] == [0.22e-2, 0.34e-2, 0.45e-2, 0.59e-2]
    assert (out / "case1.csv").read_text().count("\n") == 5
    assert doc["complete"] and doc["figures_complete"] and doc["figures"] == ["fig2a", "fig2b", "case1_theta"]
    import matplotlib.image

    for fig in ("fig2a", "fig2b"):
        pixels = matplotlib.image.imread(out / f"{fig}.png")
        assert pixels.shape[0] > 300 and pixels.std() > 0.05   # a drawn figure, not a blank canvas


def test_sweep_figure_shows_the_rows_with_units(tmp_path):
    """What a figure draws is the sweep's numbers, in the axis units it states."""
    import cohfipy as cf
    from cohfipy import plots

    rows = [{"cohesion.v_a_crit": v, "agglomerate_fraction": f, "steady": s}
            for v, f, s in ((0.22e-2, 0.077, True), (0.34e-2, 0.115, True), (0.59e-2, 0.196, False))]
    drawn = plots.sweep_figure(rows, cf.Figure("f", y="agglomerate_fraction"), "cohesion.v_a_crit",
                               str(tmp_path / "f.png"))
    ax = drawn["axes"][0]
    assert ax["xlabel"] == "v_a,crit [cm s^-1]" and ax["ylabel"] == "agglomerate fraction 2n2/(n1+2n2) [-]"
    line = ax["lines"][0]
    assert line["x"] == pytest.approx([0.22, 0.34, 0.59], rel=1e-12) and line["y"] == [0.077, 0.115, 0.196]
    assert ax["lines"][1]["label"].startswith("not steady") and ax["lines"][1]["x"] == pytest.approx([0.59])
    series = plots.time_series_figure([0.0, 1.0], {"theta": [1e-6, 2e-5], "entrainment_rate": [0.0, 6.0]},
                                      str(tmp_path / "t.png"), title="riser")
    labels = [a["ylabel"] for a in series["axes"]]
    assert labels == ["granular temperature T_s/m1\n[m^2 s^-2]", "entrainment rate J_s\n[kg m^-2 s^-1]"]
    assert series["axes"][-1]["xlabel"] == "time [s]" and series["axes"][0]["yscale"] == "log"
    assert series["suptitle"] == "riser"


def test_sweep_needs_a_sweep(models_dir, capsys):
    assert main(["sweep", os.path.join(models_dir, "riser.py")]) == 2
    assert "sweep" in capsys.readouterr().err


def test_vcrit_subcommand(capsys):
    assert main(["vcrit", "--hamaker", "1.0103e-19", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["v_a_crit"] == pytest.approx(0.34e-2, rel=1e-3)
    assert main(["vcrit", "--hamaker=-1e-19"]) == 2


def test_failing_point_loses_nothing_already_computed(models_dir, tmp_path, monkeypatch, capsys):
    """A sweep point whose integration fails is reported; every other point is still written."""
    import cohfipy.homogeneous as hom
    from cohfipy.errors import RunError

    real = hom.run_batch

    def flaky(scenes, **kwargs):
        if any(s.cohesion.v_a_crit == 0.45e-2 for s in scenes):
            if len(scenes) > 1:
                raise RunError("batch failed")
            raise RunError("integrator stopped at t = 0.1 s: step size too small")
        return real(scenes, **kwargs)

    monkeypatch.setattr(hom, "run_batch", flaky)
    out = tmp_path / "case1"
    code = main(["sweep", os.path.join(models_dir, "case1.py"), "--out", str(out), "--no-progress",
                 "--set", "end_time=0.3"])
    assert code == 3
    err = capsys.readouterr().err
    assert "1 of 4 sweep points failed" in err and "0.0045" in err
    doc = json.loads((out / "case1.json").read_text())
    assert [r["cohesion.v_a_crit"] for r in doc["rows"]] == [0.22e-2, 0.34e-2, 0.59e-2]
    assert doc["complete"] is False and doc["finished"] == 3 and doc["points"] == 4
    assert (out / "case1.csv").read_text().count("\n") == 4
    assert "kept:" in err and "case1.csv" in err


def test_run_out_writes_time_series(models_dir, tmp_path, capsys):
    from cohfipy import io

    assert main(["run", os.path.join(models_dir, "riser.py"), "--set", "end_time=0.4", "--out", str(tmp_path)]) == 0
    header = (tmp_path / "riser_series.csv").read_text().splitlines()[0].split(",")
    assert "time [s]" in header and "entrainment_rate [kg m^-2 s^-1]" in header and "theta [m^2 s^-2]" in header
    rows = io.read_csv(tmp_path / "riser_series.csv")
    assert len(rows) == 401 and float(rows[-1]["time"]) == pytest.approx(0.4)
    assert float(rows[0]["agglomerate_fraction"]) == 0.0 < float(rows[-1]["agglomerate_fraction"])
    result = json.loads((tmp_path / "riser.json").read_text())   # --out keeps the result JSON too
    assert result["series"]["agglomerate_fraction"][-1] == pytest.approx(float(rows[-1]["agglomerate_fraction"]),
                                                                        rel=1e-12)
    assert result["units"]["entrainment_rate"] == "kg m^-2 s^-1" and len(result["series"]["time"]) == 401


def test_case1_driven_by_hamaker_constants(models_dir, tmp_path, capsys):
    """Case I from material properties: the four Hamaker constants give the paper's v_a,crit."""
    out = tmp_path / "hamaker"
    assert main(["sweep", os.path.join(models_dir, "case1_hamaker.py"), "--out", str(out), "--no-progress",
                 "--set", "end_time=0.3"]) == 0
    rows = json.loads((out / "case1_hamaker.json").read_text())["rows"]
    got = [r["v_a_crit"] for r in rows]
    # the constants are given to 5 digits; v_a,crit ~ A^0.83, so 1e-4 relative is ample
    assert got == pytest.approx([0.22e-2, 0.34e-2, 0.45e-2, 0.59e-2], rel=1e-4)
    assert all(r["v_b_crit"] == pytest.approx(1.502 * r["v_a_crit"], rel=1e-12) for r in rows)
    f = [r["agglomerate_fraction"] for r in rows]
    assert f == sorted(f)


def test_python_m_cohfipy_is_the_command(models_dir, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", os.path.join(models_dir, "riser.py"),
                           "--set", "end_time=0.1", "--json", "-"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == ""
    assert json.loads(proc.stdout)["scene"] == "homogeneous"
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", "/no/such/model.py"], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("cohfipy: error: MODEL")


def test_units_block_lists_only_keys_in_the_document(models_dir, capsys):
    riser = os.path.join(models_dir, "riser.py")
    assert main(["run", riser, "--set", "end_time=0.2", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["units"]) <= set(doc) and "theta" in doc["units"] and "k_21" not in doc["units"]
    assert main(["run", riser, "--set", "end_time=0.2", "--json", "-", "--series"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["units"]) <= set(doc) | set(doc["series"]) and doc["units"]["k_21"] == "kg m^-3 s^-1"
    assert main(["vcrit", "--hamaker", "1e-19", "--json", "-"]) == 0   # the same units as a run's
    doc = json.loads(capsys.readouterr().out)
    assert doc["units"]["v_a_crit"] == "m s^-1" == doc["units"]["v_b_crit"] and doc["units"]["d_min"] == "m"
    assert set(doc["units"]) <= set(doc) and doc["units"]["material"]["rho"] == "kg m^-3"
    assert "MODEL.md" not in doc["reference"] and "docs/model.md §8" in doc["reference"]


def test_gas_free_series_has_no_gas_columns(tmp_path, capsys):
    model = tmp_path / "cooling.py"
    model.write_text("import cohfipy as cf\nscene = cf.Scene(name='c', gas=None, end_time=0.2)\n")
    assert main(["run", str(model), "--out", str(tmp_path / "out")]) == 0
    header = (tmp_path / "out" / "c_series.csv").read_text().splitlines()[0]
    assert "theta [m^2 s^-2]" in header and "beta" not in header and "u_g" not in header


def test_relative_plugin_paths_in_a_model_resolve_against_its_folder(tmp_path, monkeypatch, capsys):
    """As cf.load_model does (docs/closures.md §9): the model runs from any working folder."""
    from cohfipy import closures

    closures.available()
    monkeypatch.setattr(closures, "_registry", dict(closures._registry))   # forget these plugins afterwards
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "my_drag.py").write_text(
        "def stokes(phi, phi_i, slip, d_i, rho_g, mu_g):\n    return 18.0 * mu_g * phi_i / d_i**2 + 0.0 * slip\n")
    (folder / "model.py").write_text(
        "import cohfipy as cf\nscene = cf.Scene(end_time=0.2, closures={'drag': 'my_drag.py:stokes'})\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(folder / "model.py"), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["closures"]["drag"] == f"{folder / 'my_drag.py'}:stokes"
    (elsewhere / "my_drag.py").write_text("")   # a --set path stays relative to the working folder
    assert main(["run", str(folder / "model.py"), "--set", "closures.drag=my_drag.py:stokes"]) == 2
    assert "has no attribute 'stokes'" in capsys.readouterr().err


def test_sweep_units_block_names_the_keys_of_its_rows(models_dir, tmp_path, capsys):
    out = tmp_path / "case1"
    assert main(["sweep", os.path.join(models_dir, "case1.py"), "--out", str(out), "--no-progress",
                 "--set", "end_time=0.2"]) == 0
    doc = json.loads((out / "case1.json").read_text())
    keys = {k for r in doc["rows"] for k in r}
    assert set(doc["units"]) <= keys and doc["units"]["cohesion.v_a_crit"] == "m s^-1"
    assert doc["units"]["entrainment_rate"] == "kg m^-2 s^-1"


def test_settings_of_one_group_apply_together_in_any_order():
    """dt_min <= dt_initial <= dt_max is checked once all three are set: the order of --set is free."""
    for order in (["numerics.dt_initial=1e-3", "numerics.dt_min=1e-3", "numerics.dt_max=1e-3"],
                  ["numerics.dt_max=2e-5", "numerics.dt_min=2e-5", "numerics.dt_initial=2e-5"]):
        scene = cf.apply_settings(cf.Scene(), order)
        assert scene.numerics.dt_min == scene.numerics.dt_initial == scene.numerics.dt_max
    with pytest.raises(cf.InputError, match="numerics.dt_initial"):
        cf.apply_settings(cf.Scene(), ["numerics.dt_initial=1e-2", "numerics.dt_max=1e-3"])


def test_the_sweep_table_on_the_console_carries_units(tmp_path, capsys):
    """Under the column names, a row of units as the CSV's headers have them."""
    import os

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    assert main(["sweep", os.path.join(root, "models", "case1.py"), "--no-progress", "--out", str(tmp_path),
                 "--scene", "homogeneous"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names, units = lines[0].split(), lines[1].split()
    assert names[:3] == ["v_a_crit", "agglomerate_fraction", "entrainment_rate"]
    assert units[:5] == ["[m", "s^-1]", "[-]", "[kg", "m^-2"]          # "[m s^-1]", "[-]", "[kg m^-2 s^-1]"
    assert "[m^2 s^-2]" in lines[1] and "[kg m^-2 s^-1]" in lines[1]
