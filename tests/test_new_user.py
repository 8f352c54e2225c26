"""What a new user meets first: short forms of box.cells, a field run that says what it will do
and how long it will take, and messages that name what was wrong."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import cohfipy as cf

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RISER = os.path.join(ROOT, "models", "riser.py")


@pytest.mark.parametrize("given, cells", [("56", (1, 56, 1)), ("13,56", (13, 56, 1)), ("25,112,25", (25, 112, 25)),
                                          ("1e3", (1, 1000, 1))])
def test_box_cells_takes_ny_for_a_column_and_nx_ny_for_a_plane(given, cells):
    assert cf.apply_settings(cf.Scene(), {"box.cells": given}).box.cells == cells


@pytest.mark.parametrize("given, shown", [("1e9", "1000000000"), ("2.5,3", "2.5"), ("a,b", "'a' is not a number"),
                                          ("1,2,3,4", "(1, 2, 3, 4)"), ("0", "(0,)")])
def test_bad_box_cells_name_the_value_and_the_range(given, shown):
    with pytest.raises(cf.InputError) as info:
        cf.apply_settings(cf.Scene(), {"box.cells": given})
    text = str(info.value)
    assert text.startswith("box.cells") and shown in text
    assert "comma-separated" in text or "[1, 1000000]" in text


def test_a_field_run_says_what_it_runs_and_how_long_on_stderr_even_with_json_to_stdout():
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", RISER, "--scene", "1d", "--set", "box.cells=16",
                           "--set", "end_time=0.002", "--json", "-"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["scene"] == "1d"            # stdout holds the JSON alone
    first = proc.stderr.splitlines()[0]
    assert first.startswith("cohfipy: the 1d scene: about ") and "16 cells" in first and "steps" in first
    assert "t = " in proc.stderr                                # the progress bar, on stderr


def test_field_only_settings_on_a_homogeneous_run_are_one_warning_line():
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", RISER, "--scene", "homogeneous", "--set",
                           "box.cells=56", "--set", "perturbation=1e-4", "--set", "numerics.rtol=1e-5", "--json", "-"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "box.cells, perturbation" in lines[0] and "ignores them" in lines[0]
    assert "numerics.rtol" not in lines[0]                       # the homogeneous scene's own setting


def test_box_settings_are_not_ignored_by_auto_whose_analysis_is_on_the_box():
    from cohfipy.params import ignored_by_homogeneous

    keys = ["box.cells", "perturbation", "numerics.dt_max", "numerics.auto_efolds", "solids_fraction"]
    assert ignored_by_homogeneous(keys, auto=True) == ["perturbation", "numerics.dt_max"]
    assert ignored_by_homogeneous(keys, auto=False) == ["box.cells", "perturbation", "numerics.dt_max"]


@pytest.mark.parametrize("cells", ["1000,1000,1000", "300,300,300", "1000000,1000000,1"])
def test_a_box_this_machine_cannot_hold_is_refused_before_any_work(cells, tmp_path):
    """box.cells whose run would need more memory than this machine has available: one line naming
    box.cells, the cell count, the memory it needs and the most cells that fit, exit 2, nothing
    made (before, 300^3 allocated 2.6 GB in 20 s and 1e6 x 1e6 ended in a MemoryError)."""
    import time

    from cohfipy.fields import checks

    n = int(np.prod([int(c) for c in cells.split(",")]))
    assert checks.memory_needed(n) > checks.memory_available()     # true of any machine of this kind
    out = tmp_path / "out"
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", RISER, "--scene", "3d", "--set",
                           f"box.cells={cells}", "--out", str(out)], capture_output=True, text=True, timeout=60)
    code, err = proc.returncode, proc.stderr
    assert time.monotonic() - start < 10 and code == 2 and not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cohfipy: error: box.cells = '{cells}': makes {n:,} cells")
    assert "available, enough for about" in lines[0]


def test_stability_with_json_to_stdout_writes_nothing_else(tmp_path):
    """``cohfipy stability MODEL --json -`` answers on standard output and makes no results/ folder
    in the current one (it used to); a grid with more modes than the scan takes is refused."""
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "stability", RISER, "--json", "-"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["scene"] in ("homogeneous", "1d", "2d", "3d")
    assert os.listdir(tmp_path) == []
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "stability", RISER, "--set", "box.cells=1000000,1000000,1",
                           "--json", "-"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == "" and os.listdir(tmp_path) == []
    assert proc.stderr.startswith("cohfipy: error: box.cells = '1000000,1000000,1': gives 249,999,000,001 "
                                  "oblique modes")
