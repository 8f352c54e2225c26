"""What a new user meets first: short forms of box.cells, a field run that says what it will do
and how long it will take, and messages that name what was wrong."""
import json
import os
import subprocess
import sys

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
