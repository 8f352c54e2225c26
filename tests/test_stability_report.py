"""The stability report, the admissible modes, --scene auto and `cohfipy stability`.

* the batched spectra (shift-invert, transverse blocks apart) equal the QZ algorithm one k at a
  time, on the grid and in the continuum (a second method);
* the grid symbols tend to the continuum as the cells shrink (at fixed k), and a cell count
  changes nothing at k -> 0;
* the admissible modes are those a box of NX x NY cells holds, below its checkerboard;
* the smallest unstable box, found by scanning theta = k h, admits a growing mode and a box one
  cell shorter admits none (checked by the spectra directly);
* a closure jump is found where it is (Koch-Hill-Benyahia at phi = 0.01) and nowhere else;
* the auto rule on hand-made growth rates; the CLI's table, JSON and figures; bad input.
"""
import json
import os

import numpy as np
import pytest

import cohfipy as cf
from cohfipy.cli import main
from cohfipy.stability import Linearization
from cohfipy.stability import analysis, modes
from cohfipy.stability.linear import Symbols

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RISER = os.path.join(ROOT, "models", "riser.py")
CASE2 = os.path.join(ROOT, "models", "case2.py")


@pytest.fixture(scope="module")
def lin04():
    return Linearization(cf.Scene(solids_fraction=0.04))


@pytest.mark.parametrize("grid", [False, True])
def test_batched_spectra_equal_the_qz_algorithm(lin04, grid):
    box = cf.Scene().box
    h = modes.spacing(box) if grid else None
    idx = np.array([(0, 1, 0), (0, 9, 0), (3, 0, 0), (2, 7, 0), (12, 55, 0), (1, 1, 1), (0, 3, 4)])
    ks = modes.wavevectors(box, idx)
    batch = lin04.spectra(ks, h)
    for row, k in zip(batch, ks):
        ref, _ = lin04.eigen(k, h)
        ref = ref[np.abs(ref) < 1e9]
        got = row[np.isfinite(row)]
        assert len(got) == len(ref)
        # the batched path and QZ are different algorithms on stiff pencils (moduli up to 1e9 are
        # kept), so their agreement is round-off amplified by conditioning, and moves with LAPACK/BLAS:
        # measured up to 1.3e-8 relative here, so 1e-6 (1e-6 s^-1 below |s| = 1) keeps ~80x margin
        # and is still far below any wrong mode or lost branch
        for value in ref:
            assert np.min(np.abs(got - value)) < 1e-6 * max(abs(value), 1.0), (k, value)


def test_grid_symbols_tend_to_the_continuum(lin04):
    k = np.array([300.0, 2000.0, 0.0])
    exact = lin04.growth_rate(k)
    errors = []
    for h in (1e-4, 5e-5, 2.5e-5):
        errors.append(abs(lin04.growth_rate(k, (h, h, h)) - exact))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] / errors[1] == pytest.approx(0.5, abs=0.1)      # upwind: first order in h
    sym = Symbols(k, lin04.velocities, (1e-9, 1e-9, 1e-9))
    cont = Symbols(k, lin04.velocities)
    assert np.allclose(sym.grad, cont.grad, rtol=1e-9) and sym.laplacian == pytest.approx(cont.laplacian, rel=1e-9)


def test_admissible_modes_stop_below_the_checkerboard():
    assert modes.indices((25, 112, 25), "vertical")[-1].tolist() == [0, 55, 0]
    assert modes.indices((25, 112, 25), "horizontal")[-1].tolist() == [12, 0, 0]
    assert len(modes.indices((25, 112, 25), "oblique")) == 12 * 55
    assert len(modes.indices((1, 112, 1), "horizontal")) == 0
    assert len(modes.indices((4, 5, 1), "oblique")) == 1 * 2


def test_smallest_unstable_box_admits_growth_and_one_cell_less_does_not(lin04):
    box = cf.Scene().box
    height = modes.smallest_unstable(lin04, box, 1, "grid")
    h = modes.spacing(box)[1]
    n = int(round(height / h))

    def grows(cells):
        j = np.arange(1, (cells - 1) // 2 + 1)
        ks = np.zeros((len(j), 3))
        ks[:, 1] = 2 * np.pi * j / (cells * h)
        return bool(np.any(lin04.spectra(ks, modes.spacing(box))[:, 0].real > 0)) if len(j) else False

    assert grows(n) and not grows(n - 1)
    # no horizontal wave grows at all: there is no smallest unstable width
    assert modes.smallest_unstable(lin04, box, 0, "grid") is None


def test_the_drag_jump_is_found_where_it_is():
    assert analysis.drag_jumps(cf.Scene(solids_fraction=0.01))
    assert not analysis.drag_jumps(cf.Scene(solids_fraction=0.02))
    assert not analysis.drag_jumps(cf.apply_settings(cf.Scene(solids_fraction=0.01), {"closures.drag": "wen_yu"}))
    labels = [label for label, _ in analysis.sides(cf.Scene(solids_fraction=0.01))]
    assert len(labels) == 2


class _Mode:
    def __init__(self, family, rate):
        self.family, self.growth_rate, self.index = family, rate, (0, 1, 0)


@pytest.mark.parametrize("growing, box_x, expected", [([], 25, "homogeneous"), (["vertical"], 25, "1d"),
                                                      (["vertical", "oblique"], 25, "2d"), (["horizontal"], 25, "2d"),
                                                      (["vertical", "oblique"], 1, "1d")])
def test_the_auto_rule(growing, box_x, expected):
    scene = cf.apply_settings(cf.Scene(), {"box.cells": f"{box_x},112,25"})
    kind, reason = analysis.choose(growing, _Mode("vertical", 5.0), 2.0, scene.numerics, scene.box)
    assert kind == expected and "growth rate 5" in reason


def test_auto_runs_homogeneous_where_stable_and_says_why(capsys):
    assert main(["run", RISER, "--set", "solids_fraction=0.00225", "--json", "-"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["scene"] == "homogeneous"
    assert "stable" in rep["scene_reason"] and 0 < rep["growth_rate"] * 2.0 < 6.9   # 0.26 s^-1: 0.5 e-folds
    assert len(rep["wavevector"]) == 3
    assert rep["stability_warning"] is None
    assert rep["units"]["growth_rate"] == "s^-1" and rep["units"]["wavevector"] == "m^-1"


def test_across_a_drag_jump_the_branch_that_grows_decides():
    """phi = 0.01 sits on Koch-Hill-Benyahia's jump: its own branch decays (-0.03 s^-1), the other
    grows at 12 s^-1 (vertical and oblique). The seeded 2-D plane there forms strands, and the
    homogeneous answer is 20x off its f_agg (benchmarks/speed_accuracy.py), so "both" (the default)
    sends it to the plane; "own" (the rule before) keeps the homogeneous answer, with the warning."""
    from cohfipy import homogeneous

    scene = cf.Scene(solids_fraction=0.01)
    both = analysis.decide(scene, homogeneous.run(scene))
    assert both.kind == "2d" and "other branch" in both.reason and "jump" in both.warning
    assert both.growth_rate == pytest.approx(12.0, rel=0.05)
    full = analysis.analyse(scene)
    assert full["scene"] == "2d" and full["growth_rate"] == pytest.approx(both.growth_rate, rel=1e-9)
    assert full["mechanism"]["family"] == full["fastest_mode"]["family"]
    # the verdict is the deciding branch's; the closure's own branch alone is stable
    assert full["stable"] is False and full["own_branch_stable"] is True
    own = cf.apply_settings(scene, {"numerics.auto_branches": "own"})
    kept = analysis.decide(own)
    assert kept.kind == "homogeneous" and kept.growth_rate < 0 and "jump" in kept.warning
    kept_report = analysis.analyse(own, with_mechanism=False)
    assert kept_report["scene"] == "homogeneous" and kept_report["stable"] is True
    # a run too short for the other branch to grow a thousandfold (12 s^-1 x 0.5 s = 6 e-folds) stays 0-D
    assert analysis.decide(cf.apply_settings(scene, {"end_time": 0.5})).kind == "homogeneous"
    with pytest.raises(cf.InputError, match="numerics.auto_branches"):
        cf.apply_settings(scene, {"numerics.auto_branches": "either"})


def test_auto_agrees_with_the_analysis_on_the_paper_cases():
    from cohfipy import homogeneous

    for phi, expected in ((0.00225, "homogeneous"), (0.01, "2d"), (0.04, "2d")):
        scene = cf.Scene(solids_fraction=phi)
        decision = analysis.decide(scene, homogeneous.run(scene))
        full = analysis.analyse(scene, with_mechanism=False)
        assert decision.kind == full["scene"] == expected
        assert decision.growth_rate == pytest.approx(full["growth_rate"], rel=1e-9)


def test_stability_command_table_json_and_figures(tmp_path, capsys):
    out = tmp_path / "stab"
    assert main(["stability", RISER, "--set", "solids_fraction=0.04", "--out", str(out),
                 "--json", str(tmp_path / "s.json")]) == 0
    text = capsys.readouterr().out
    assert "vertical" in text and "oblique" in text and "mechanism" in text and "scene (auto): 2d" in text
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["scene"] == "2d" and doc["stable"] is False
    assert doc["growth_rate"] > 20 and len(doc["wavevector"]) == 3 and doc["phase_speed"] is not None
    assert doc["mechanism"]["verdict"].startswith("drag-inertia")
    vec = doc["fastest_mode"]["eigenvector"]
    assert vec["phi_1"]["amplitude"] + vec["phi_2"]["amplitude"] > 0.5   # a density wave
    assert (out / "riser_growth_rate.png").stat().st_size > 10_000
    assert json.loads((out / "riser_stability.json").read_text())["scene"] == "2d"


def test_stability_map_of_case2(tmp_path, capsys, monkeypatch):
    from cohfipy import cli_stability

    monkeypatch.setattr(cli_stability, "MAP_PHI", 4)
    monkeypatch.setattr(cli_stability, "MAP_V", 2)
    out = tmp_path / "map"
    assert main(["stability", CASE2, "--out", str(out), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cases = doc["map"]["cases"]
    assert len(cases) == 14 and len(doc["map"]["points"]) == 8
    by = {(c["solids_fraction"], c["cohesion.v_a_crit"]): c for c in cases}
    assert by[(0.04, 0.0034)]["scene_auto"] == "2d" and by[(0.00225, 0.0034)]["scene_auto"] == "homogeneous"
    assert by[(0.01, 0.0034)]["stability_warning"]
    assert (out / "case2_stability_map.png").stat().st_size > 10_000
    assert (out / "case2_stability_map.csv").read_text().count("\n") == 9


@pytest.mark.parametrize("argv, needle", [
    (["stability", RISER, "--set", "solids_fraction=2"], "solids_fraction"),
    (["stability", RISER, "--set", "numerics.stability_basis=fourier"], "numerics.stability_basis"),
    (["stability", RISER, "--set", "numerics.auto_efolds=-1"], "numerics.auto_efolds"),
    (["stability", os.path.join(ROOT, "models", "cooling.py")], "gas"),
    (["run", RISER, "--scene", "auto", "--restart", "x.npz"], "--restart"),
    (["run", RISER, "--scene", "fourier"], "--scene"),
])
def test_bad_input_one_line_exit_2(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "results").exists()
