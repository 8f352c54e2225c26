"""Field output: VTU + PVD and XDMF series read back equal; checkpoints round-trip bit for bit and
refuse what does not fit; ParaView itself opens the series and renders a slice."""
import json
import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import io
from cohfipy.errors import InputError, RunError
from cohfipy.fields import output
from cohfipy.fields.grid import Grid
from cohfipy.fields.state import FieldState
from cohfipy.report import QUANTITIES

meshio = pytest.importorskip("meshio")

BOX = cf.Box(size=(0.02, 0.05, 0.01), cells=(5, 8, 4))   # W, H, L [m]; distinct, to catch swaps
V_1 = 1.2e-13                                           # singlet volume [m^3]
SHIFT = 0.7                                             # lab-frame shift, vertical [m s^-1]
SCENE = {"box": {"size": BOX.size, "cells": BOX.cells}, "solids_fraction": 0.01, "name": "t"}
KINDS = ("1d", "2d", "3d")


def random_state(kind, seed=0, t=0.25):
    grid = Grid.of(BOX, kind)
    rng = np.random.default_rng(seed)
    n, d = grid.n, grid.dim
    state = FieldState(grid, t, 17, 1.5e-4, rng.uniform(0.5, 1.5, n) * 7e10, rng.uniform(0, 1, n) * 1e10,
                       [[rng.normal(size=n) for _ in range(d)] for _ in range(3)],
                       rng.uniform(1e-6, 1e-4, n), rng.normal(size=n) * 10.0,
                       [[rng.normal(size=n) for _ in range(d)] for _ in range(3)])
    return state


def expected_fields(state):
    """The exported fields, computed here from their definitions (not by the code under test)."""
    phi_1, phi_2 = state.n_1 * V_1, 2 * state.n_2 * V_1
    out = {"n_1": state.n_1, "n_2": state.n_2, "phi_1": phi_1, "phi_2": phi_2, "phi": phi_1 + phi_2,
           "f_agg": 2 * state.n_2 / (state.n_1 + 2 * state.n_2), "theta": state.theta, "p": state.p}
    for k, name in enumerate(("u_1", "u_2", "u_g")):
        vec = np.zeros((state.grid.n, 3))
        vec[:, 1] = SHIFT
        for c, axis in enumerate(state.grid.axes):
            vec[:, axis] += state.u[k][c]
        out[name] = vec
    return out


def assert_fields_equal(cell_data, state):
    expected = expected_fields(state)
    assert set(cell_data) == set(expected)
    for name, value in expected.items():
        got = np.asarray(cell_data[name][0])
        assert got.shape == value.shape, name
        np.testing.assert_allclose(got, value, rtol=1e-15, atol=0, err_msg=name)


def files_in(folder):
    return sorted(os.listdir(folder))


# ---------------------------------------------------------------------------------- mesh
@pytest.mark.parametrize("kind", KINDS)
def test_mesh_is_the_box_in_cell_order(kind):
    grid = Grid.of(BOX, kind)
    points, [(cell_type, conn)] = output.box_mesh(grid)
    assert cell_type == ("quad" if kind == "2d" else "hexahedron")
    assert conn.shape[0] == grid.n
    corners = points[conn]                                     # (N, corners, 3)
    centres = corners.mean(axis=1)
    for c, axis in enumerate(grid.axes):                       # same cell order as the grid
        np.testing.assert_allclose(centres[:, axis], grid.centers[c], rtol=1e-12)
    np.testing.assert_allclose(points.min(axis=0), 0.0)
    size = np.array(BOX.size) * (np.array([1, 1, 0]) if kind == "2d" else 1)
    np.testing.assert_allclose(points.max(axis=0), size, rtol=1e-15)
    extent = corners.max(axis=1) - corners.min(axis=1)
    if kind != "2d":   # hexahedra: true cell volumes (1-D: the full W x L cross-section)
        np.testing.assert_allclose(np.prod(extent, axis=1), grid.volume, rtol=1e-12)
    # VTK's corner order (VTK_QUAD, VTK_HEXAHEDRON): counter-clockwise, then the top face above it
    vtk_order = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                          (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)])[: conn.shape[1]]
    unit = (corners - corners.min(axis=1, keepdims=True)) / np.where(extent > 0, extent, 1)[:, None, :]
    np.testing.assert_allclose(unit, np.broadcast_to(vtk_order, unit.shape), atol=1e-9)


def test_agglomerate_fraction_is_zero_without_particles():
    state = random_state("2d")
    state.n_1[:3] = 0.0
    state.n_2[:3] = 0.0
    fields = output.cell_fields(state, v_1=V_1)
    assert np.all(fields["f_agg"][:3] == 0.0)
    n_1, n_2 = state.n_1[3:], state.n_2[3:]
    np.testing.assert_allclose(fields["f_agg"][3:], 2 * n_2 / (n_1 + 2 * n_2))


def test_shift_vector_goes_to_every_component():
    state = random_state("1d")
    fields = output.cell_fields(state, v_1=V_1, shift=(0.1, 0.2, 0.3))
    np.testing.assert_array_equal(fields["u_g"][:, 0], 0.1)
    np.testing.assert_array_equal(fields["u_g"][:, 2], 0.3)
    np.testing.assert_array_equal(fields["u_g"][:, 1], state.u[2][0] + 0.2)


# ---------------------------------------------------------------------------------- VTU + PVD
@pytest.mark.parametrize("kind", KINDS)
def test_vtu_frames_and_pvd_read_back(tmp_path, kind):
    io.forget_written()
    states = [random_state(kind, seed=i, t=0.1 * i + 1e-3 / 3) for i in range(3)]
    for i, s in enumerate(states):
        path = output.write_vtu_frame(str(tmp_path), "fields", s, i, v_1=V_1, shift=SHIFT)
        assert path == str(tmp_path / f"fields_{i:05d}.vtu")
    for i, s in enumerate(states):
        mesh = meshio.read(tmp_path / f"fields_{i:05d}.vtu")
        assert_fields_equal(mesh.cell_data, s)
        np.testing.assert_array_equal(mesh.points, output.box_mesh(s.grid)[0])
    # the collection lists every frame with its time, exactly (repr of the float)
    root = ET.parse(tmp_path / "fields.pvd").getroot()
    assert root.get("type") == "Collection"
    entries = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
    assert entries == [(s.t, f"fields_{i:05d}.vtu") for i, s in enumerate(states)]
    assert files_in(tmp_path) == ["fields.pvd", "fields_00000.vtu", "fields_00001.vtu",
                                  "fields_00002.vtu", "fields_units.json"]
    assert str(tmp_path / "fields_00002.vtu") in io.kept_summary() or "more" in io.kept_summary()


def test_rewriting_a_frame_ends_the_collection_there(tmp_path):
    for i in range(4):
        output.write_vtu_frame(str(tmp_path), "f", random_state("1d", t=float(i)), i, v_1=V_1)
    output.write_vtu_frame(str(tmp_path), "f", random_state("1d", t=1.5), 2, v_1=V_1)   # a restart
    assert output.read_pvd(str(tmp_path / "f.pvd")) == [(0.0, "f_00000.vtu"), (1.0, "f_00001.vtu"),
                                                        (1.5, "f_00002.vtu")]
    output.write_vtu_frame(str(tmp_path), "f", random_state("1d", t=9.0), 0, v_1=V_1)    # a new run
    assert output.read_pvd(str(tmp_path / "f.pvd")) == [(9.0, "f_00000.vtu")]


def test_units_are_recorded_for_every_field(tmp_path):
    output.write_vtu_frame(str(tmp_path), "f", random_state("3d"), 0, v_1=V_1)
    doc = json.loads((tmp_path / "f_units.json").read_text())
    names = set(meshio.read(tmp_path / "f_00000.vtu").cell_data)
    assert set(doc["fields"]) == names
    assert (doc["time"], doc["coordinates"]) == ("s", "m")
    units = {k: v["unit"] for k, v in doc["fields"].items()}
    assert units["n_1"] == "m^-3" and units["p"] == "Pa" and units["phi"] == "-"
    for key in names & set(QUANTITIES):    # the same units as the rest of the reports
        assert units[key] == QUANTITIES[key][1], key


def test_failed_frame_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    output.write_vtu_frame(str(tmp_path), "f", random_state("2d", t=1.0), 0, v_1=V_1)
    before = (tmp_path / "f_00000.vtu").read_bytes()

    def broken(path, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"half a file")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(meshio, "write", broken)
    with pytest.raises(RunError, match="f_00000.vtu"):
        output.write_vtu_frame(str(tmp_path), "f", random_state("2d", t=2.0), 0, v_1=V_1)
    assert (tmp_path / "f_00000.vtu").read_bytes() == before
    assert not [f for f in files_in(tmp_path) if f.endswith(".part")]


# ---------------------------------------------------------------------------------- XDMF
@pytest.mark.parametrize("kind", KINDS)
def test_series_stay_in_their_folder_and_xdmf_reads_back(tmp_path, monkeypatch, kind):
    elsewhere, out = tmp_path / "elsewhere", tmp_path / "out"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)          # meshio alone would put the .bin files here
    states = [random_state(kind, seed=i, t=0.2 * i) for i in range(3)]
    series = output.XdmfSeries(str(out), "fields", states[0].grid)
    for i, s in enumerate(states):
        series.write(s, v_1=V_1, shift=SHIFT)
        output.write_vtu_frame(str(out), "fields", s, i, v_1=V_1, shift=SHIFT)
    assert files_in(elsewhere) == []
    names = files_in(out)
    assert "fields.xdmf" in names and "fields_units.json" in names
    assert all(n.startswith("fields") and not n.endswith(".part") for n in names)
    points, cells, frames = output.read_xdmf(str(out / "fields.xdmf"))
    assert os.getcwd() == str(elsewhere)  # restored
    np.testing.assert_array_equal(points, output.box_mesh(states[0].grid)[0])
    np.testing.assert_array_equal(cells[0].data, output.box_mesh(states[0].grid)[1][0][1])
    assert [t for t, _ in frames] == [s.t for s in states]
    for (_, cell_data), s in zip(frames, states):
        assert_fields_equal(cell_data, s)


# ---------------------------------------------------------------------------------- VTK's reader
#: VTK's own XML readers on a PVD and its VTU frames; what they read goes to an npz for the test
VTK_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    from vtkmodules.vtkIOXMLParser import vtkXMLDataParser
    folder, pvd, out = sys.argv[1:4]
    parser = vtkXMLDataParser()            # the PVD through VTK's XML parser (its reader is ParaView's)
    parser.SetFileName(pvd)
    assert parser.Parse() == 1
    root = parser.GetRootElement()
    collection = root.GetNestedElement(0)
    entries = [collection.GetNestedElement(i) for i in range(collection.GetNumberOfNestedElements())]
    got = {"root": np.array([root.GetName(), root.GetAttribute("type")]),
           "timesteps": np.array([float(e.GetAttribute("timestep")) for e in entries])}
    for i, entry in enumerate(entries):
        reader = vtkXMLUnstructuredGridReader()
        reader.SetFileName(folder + "/" + entry.GetAttribute("file"))
        reader.Update()
        grid = reader.GetOutput()
        got[f"{i}/cells"] = np.array([grid.GetNumberOfCells(), grid.GetCellType(0)])
        got[f"{i}/points"] = vtk_to_numpy(grid.GetPoints().GetData())
        data = grid.GetCellData()
        for a in range(data.GetNumberOfArrays()):
            got[f"{i}/{data.GetArrayName(a)}"] = vtk_to_numpy(data.GetArray(a))
    np.savez(out, **got)
    print("READ", len(entries))
""")


def vtk_python():
    """A Python with VTK's readers: this one when the vtk module is installed, else ParaView's
    pvpython (Debian's python3-paraview, which .ci/run installs), else None."""
    try:
        import vtkmodules.vtkIOXML  # noqa: F401
        return [sys.executable]
    except ImportError:
        return [shutil.which("pvpython")] if shutil.which("pvpython") else None


def test_vtk_xml_reader_opens_vtu_and_pvd(tmp_path):
    python = vtk_python()
    if python is None:
        pytest.skip("neither the vtk Python module nor pvpython (python3-paraview) is installed")
    states = [random_state("3d", seed=i, t=0.5 * i) for i in range(2)]
    for i, s in enumerate(states):
        output.write_vtu_frame(str(tmp_path), "f", s, i, v_1=V_1, shift=SHIFT)
    (tmp_path / "read.py").write_text(VTK_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run = subprocess.run(python + [str(tmp_path / "read.py"), str(tmp_path), str(tmp_path / "f.pvd"),
                                   str(tmp_path / "read.npz")], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path, env=env)
    assert run.returncode == 0 and "READ 2" in run.stdout, run.stdout[-2000:] + run.stderr[-2000:]
    got = np.load(tmp_path / "read.npz")
    assert list(got["root"]) == ["VTKFile", "Collection"]
    assert list(got["timesteps"]) == [s.t for s in states]
    for i, state in enumerate(states):
        assert list(got[f"{i}/cells"]) == [state.grid.n, 12]          # 12: VTK_HEXAHEDRON
        np.testing.assert_array_equal(got[f"{i}/points"], output.box_mesh(state.grid)[0])
        for name, value in expected_fields(state).items():
            np.testing.assert_allclose(got[f"{i}/{name}"], value, rtol=1e-15, err_msg=name)


# ---------------------------------------------------------------------------------- ParaView
PV_SCRIPT = textwrap.dedent("""
    import json, sys
    from paraview.simple import (ColorBy, GetActiveViewOrCreate, OpenDataFile, SaveScreenshot, Show,
                                 Slice)
    pvd, xdmf, png, y_cut, cx, cz = sys.argv[1:4] + [float(a) for a in sys.argv[4:7]]
    view = GetActiveViewOrCreate("RenderView")
    view.OrientationAxesVisibility = 0
    report = {}
    for label, path in (("pvd", pvd), ("xdmf", xdmf)):
        reader = OpenDataFile(path)
        reader.UpdatePipelineInformation()
        times = list(reader.TimestepValues)
        reader.UpdatePipeline(times[-1])
        cut = Slice(Input=reader)
        cut.SliceType = "Plane"
        cut.SliceType.Origin = [cx, y_cut, cz]
        cut.SliceType.Normal = [0.0, 1.0, 0.0]
        cut.UpdatePipeline(times[-1])
        report[label] = {"times": times, "arrays": sorted(reader.CellData.keys()),
                         "slice_cells": cut.GetDataInformation().GetNumberOfCells(),
                         "slice_phi": list(cut.CellData["phi"].GetRange())}
        if label == "pvd":
            view.ViewTime = times[-1]
            shown = Show(cut, view)
            ColorBy(shown, ("CELLS", "phi"))
            shown.RescaleTransferFunctionToDataRange(True)
            view.CameraPosition = [cx, y_cut + 1.0, cz]   # look down the vertical onto the slice
            view.CameraFocalPoint = [cx, y_cut, cz]
            view.CameraViewUp = [0.0, 0.0, 1.0]
            view.ResetCamera()
            SaveScreenshot(png, view, ImageResolution=[320, 240])
    print("REPORT " + json.dumps(report))
""")


def pvpython_command():
    """pvpython, under a virtual X server when there is one: Debian's ParaView is built for X
    only, so even --force-offscreen-rendering crashes (SIGSEGV in XSync) without a display."""
    command = [shutil.which("pvpython"), "--force-offscreen-rendering"]
    xvfb = shutil.which("xvfb-run")
    return ["xvfb-run", "-a"] + command if xvfb else command


@pytest.mark.skipif(shutil.which("pvpython") is None,
                    reason="pvpython (Debian package python3-paraview) is not installed")
def test_paraview_opens_the_series_and_renders_a_slice(tmp_path, monkeypatch):
    import matplotlib.image

    monkeypatch.chdir(tmp_path)           # whatever goes astray stays out of the repository
    out = tmp_path / "out"
    states = [random_state("3d", seed=i, t=0.1 * i) for i in range(3)]
    series = output.XdmfSeries(str(out), "fields", states[0].grid)
    for i, s in enumerate(states):
        output.write_vtu_frame(str(out), "fields", s, i, v_1=V_1, shift=SHIFT)
        series.write(s, v_1=V_1, shift=SHIFT)
    (tmp_path / "render.py").write_text(PV_SCRIPT)
    grid = states[0].grid
    w, h, l = BOX.size
    y_cut = h - grid.spacing[grid.vertical] / 2          # through the centres of the top row
    png = tmp_path / "slice.png"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    for _attempt in range(4):
        run = subprocess.run(pvpython_command() + [str(tmp_path / "render.py"), str(out / "fields.pvd"),
                                                   str(out / "fields.xdmf"), str(png), repr(y_cut),
                                                   repr(w / 2), repr(l / 2)],
                             capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
        # xvfb-run -a can hand out a display whose server is not accepting yet (a race measured
        # here in ~1 of 6 starts on a loaded machine): that is the X server, not ParaView; retry it
        if "bad X server connection" not in run.stdout + run.stderr:
            break
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("REPORT ")]
    assert run.returncode == 0 and lines, (
        f"pvpython failed ({run.returncode}); without a display it needs xvfb-run (apt-get install xvfb "
        f"xauth):\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    report = json.loads(lines[-1][len("REPORT "):])
    top = expected_fields(states[-1])["phi"].reshape(grid.cells[::-1])[:, -1, :]   # (z, y, x) order
    for label in ("pvd", "xdmf"):
        got = report[label]
        assert got["times"] == pytest.approx([s.t for s in states], abs=1e-12), label
        assert got["arrays"] == sorted(output.FIELDS), label
        assert got["slice_cells"] >= top.size, label      # the slice may split quads in triangles
        np.testing.assert_allclose(got["slice_phi"], [top.min(), top.max()], rtol=1e-12, err_msg=label)
    image = matplotlib.image.imread(png)[..., :3]
    assert image.shape[:2] == (240, 320)
    assert image.std() > 0.05                                        # not a blank background
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 10         # a colour map, not one colour


# ---------------------------------------------------------------------------------- checkpoints
def extra():
    rng = np.random.default_rng(5)
    return {"controller": {"dt": 1.5e-4, "rejected": 3, "mode": "cfl", "window": [0.1, 0.2]},
            "history": {"time": np.linspace(0, 1, 7), "phi": rng.random(7),
                        "f_agg": np.array([np.nan, 0.1, np.inf])},
            "steps": np.arange(7, dtype=np.int64)}


@pytest.mark.parametrize("kind", KINDS)
def test_checkpoint_round_trips_bit_for_bit(tmp_path, kind):
    state = random_state(kind, t=0.1 / 3)
    meta = output.checkpoint_meta(state.grid, SCENE, extra())
    path = str(tmp_path / "ckpt.npz")
    output.write_checkpoint(path, state, meta)
    arrays, back = output.read_checkpoint(path, output.checkpoint_meta(state.grid, SCENE))
    for key, value in state.arrays().items():
        assert np.array_equal(arrays[key], value), key
        assert arrays[key].dtype == np.asarray(value).dtype, key
    again = FieldState.from_arrays(state.grid, arrays)
    assert (again.t, again.step, again.dt) == (state.t, state.step, state.dt)
    want = extra()
    assert back["extra"]["controller"] == want["controller"]
    for key in ("time", "phi", "f_agg"):
        assert np.array_equal(back["extra"]["history"][key], want["history"][key], equal_nan=True)
    assert back["extra"]["steps"].dtype == np.int64 and np.array_equal(back["extra"]["steps"], want["steps"])
    assert back["kind"] == kind and back["cohfipy"] == cf.__version__
    assert back["format"] == output.CHECKPOINT_FORMAT
    assert files_in(tmp_path) == ["ckpt.npz"]


def refusal(path, expected_meta):
    with pytest.raises(InputError) as info:
        output.read_checkpoint(str(path), expected_meta)
    message = str(info.value)
    assert "\n" not in message and message.startswith("--restart = ") and str(path) in message
    return message


@pytest.fixture
def checkpoint(tmp_path):
    state = random_state("2d")
    path = tmp_path / "ckpt.npz"
    output.write_checkpoint(str(path), state, output.checkpoint_meta(state.grid, SCENE))
    return path, state


@pytest.mark.parametrize("change, words", [
    (lambda m: m.update(kind="3d"), "scene kind 2d (this run: 3d)"),
    (lambda m: m.update(cells=[5, 9]), "grid cells [5, 8] (this run: [5, 9])"),
    (lambda m: m.update(box_size=[0.02, 0.06, 0.01]), "box size [m]"),
    (lambda m: m.update(scene=output.scene_fingerprint({**SCENE, "solids_fraction": 0.02})),
     "scene fingerprint"),
    (lambda m: m.update(format=99), "is checkpoint format 1; this cohfipy reads format 99"),
    (lambda m: m.update(cohfipy="0.0.1"), ", this is 0.0.1: a restart must run the code that wrote it"),
    (lambda m: m.update(settings={**SCENE, "solids_fraction": 0.02},
                        scene=output.scene_fingerprint({**SCENE, "solids_fraction": 0.02})),
     "does not match this run: settings solids_fraction = 0.01 (this run: 0.02)"),
])
def test_checkpoint_of_another_run_is_refused(checkpoint, change, words):
    path, state = checkpoint
    expected = output.checkpoint_meta(state.grid, SCENE)
    change(expected)
    assert words in refusal(path, expected)


def test_scene_fingerprint_sees_values_not_spelling():
    assert output.scene_fingerprint(SCENE) == output.scene_fingerprint(
        json.loads(json.dumps({k: SCENE[k] for k in reversed(list(SCENE))})))   # order, tuples
    assert output.scene_fingerprint(SCENE) != output.scene_fingerprint({**SCENE, "name": "u"})


#: a checkpoint whose state no run could have written: (array, value put into it)
VALUE_DAMAGE = {"nan n_1": ("state.n_1", np.nan), "negative theta": ("state.theta", -1e-6),
                "negative n_2": ("state.n_2", -1.0), "negative t": ("state.t", -1.0),
                "zero dt": ("state.dt", 0.0), "fractional step": ("state.step", 2.5),
                "inf p": ("state.p", np.inf)}


@pytest.mark.parametrize("damage, words", [
    ("missing", "no such file"),
    ("folder", "is a folder"),
    ("truncated", "not a cohfipy checkpoint"),
    ("garbage", "not a cohfipy checkpoint"),
    ("empty", "not a cohfipy checkpoint"),
    ("npy", "not a cohfipy checkpoint"),
    ("plain npz", "no checkpoint metadata"),
    ("wrong arrays", "is damaged: arrays n_1"),
    ("nan n_1", "state.n_1 holds non-finite values"),
    ("negative theta", "state.theta must be > 0 m^2 s^-2 everywhere"),
    ("negative n_2", "state.n_2 must be >= 0"),
    ("negative t", "state.t must be >= 0 s (its smallest value is -1)"),
    ("zero dt", "state.dt must be > 0 s"),
    ("fractional step", "state.step must be a whole number"),
    ("inf p", "state.p holds non-finite values"),
])
def test_what_is_not_a_checkpoint_is_refused(checkpoint, tmp_path, damage, words):
    path, state = checkpoint
    bad = tmp_path / "bad.npz"
    good = path.read_bytes()
    if damage == "folder":
        bad.mkdir()
    elif damage == "truncated":
        bad.write_bytes(good[: len(good) // 2])
    elif damage == "garbage":
        bad.write_bytes(np.random.default_rng(1).bytes(4000))
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "npy":
        with open(bad, "wb") as fh:
            np.save(fh, np.arange(3.0))
    elif damage == "plain npz":
        with open(bad, "wb") as fh:
            np.savez(fh, n_1=np.arange(3.0))
    elif damage == "wrong arrays":
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        arrays["state.n_1"] = arrays["state.n_1"][:-1]
        with open(bad, "wb") as fh:
            np.savez(fh, **arrays)
    elif damage in VALUE_DAMAGE:
        with np.load(path) as data:
            arrays = {k: data[k].copy() for k in data.files}
        key, value = VALUE_DAMAGE[damage]
        arrays[key] = np.asarray(arrays[key], dtype=float)
        if arrays[key].ndim:
            arrays[key].flat[3] = value
        else:
            arrays[key] = np.array(value)
        with open(bad, "wb") as fh:
            np.savez(fh, **arrays)
    assert words in refusal(bad, output.checkpoint_meta(state.grid, SCENE))


def test_the_usage_page_opens_both_series(tmp_path):
    """The Python block of docs/usage.md ("Opening the frames"), run as written on a real run's
    --out folder: meshio's TimeSeriesReader reads every XDMF frame and meshio.read every VTU the PVD
    lists, at the same times and with the same phi."""
    import re

    from cohfipy.cli import main

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = tmp_path / "results" / "r1d"
    assert main(["run", os.path.join(root, "models", "riser.py"), "--scene", "1d", "--set", "box.cells=8",
                 "--set", "end_time=0.002", "--set", "numerics.frames=2", "--out", str(out), "--no-progress"]) == 0
    page = open(os.path.join(root, "docs", "usage.md")).read()
    block = re.search(r"\*\*Opening the frames\.\*\*.*?```python\n(.*?)```", page, re.S).group(1)
    scope = {}
    here = os.getcwd()
    os.chdir(tmp_path)            # the block's folder is relative, as a user's would be
    try:
        exec(compile(block, "docs/usage.md", "exec"), scope)
    finally:
        os.chdir(here)
    assert os.getcwd() == here
    assert [round(t, 12) for t, _, _ in scope["xdmf"]] == [round(t, 12) for t, _ in scope["pvd"]] == [0.0, 0.001, 0.002]
    np.testing.assert_array_equal(scope["phi"], scope["pvd"][-1][1].cell_data["phi"][0])
    assert scope["phi"].shape == (8,) and np.all(scope["phi"] > 0)


def _run_into(out, end_time, frames, *, restart=None, kind="1d"):
    import cohfipy as cf
    from cohfipy.fields import run as field_run

    scene = cf.apply_settings(cf.Scene(), {"box.cells": "1,4,1", "end_time": end_time, "numerics.frames": frames})
    return field_run.run(scene, kind, out=str(out), restart=restart)


def _series_times(out):
    pvd = [t for t, _ in output.read_pvd(str(out / "scene.pvd"))]
    xdmf = [t for t, _ in output.read_xdmf(str(out / "scene.xdmf"))[2]]
    vtu = sorted(f for f in os.listdir(out) if f.endswith(".vtu"))
    return pvd, xdmf, vtu


def test_a_restarted_series_is_whole(tmp_path):
    """Restarted into its own --out with another end_time (so other frame times), a run keeps the
    frames written up to its checkpoint in the PVD and the XDMF, and numbers its own after them
    (the PVD used to lose the frames between, the XDMF everything before the restart)."""
    out = tmp_path / "out"
    _run_into(out, 0.002, 4)
    _run_into(out, 0.004, 4, restart=str(out / "scene_checkpoint.npz"))
    pvd, xdmf, vtu = _series_times(out)
    expected = [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.003, 0.004]
    np.testing.assert_allclose(pvd, expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(xdmf, expected, rtol=1e-9, atol=1e-15)
    assert vtu == [f"scene_{i:05d}.vtu" for i in range(7)]


def test_a_fresh_run_into_a_used_folder_leaves_no_stale_frames(tmp_path):
    out = tmp_path / "out"
    _run_into(out, 0.002, 4)
    (out / "notes.txt").write_text("mine")         # not ours: left alone
    _run_into(out, 0.002, 2)
    pvd, xdmf, vtu = _series_times(out)
    np.testing.assert_allclose(pvd, [0.0, 0.001, 0.002], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(xdmf, pvd, rtol=1e-9, atol=1e-15)
    assert vtu == [f"scene_{i:05d}.vtu" for i in range(3)] and (out / "notes.txt").read_text() == "mine"
    assert not (out / "scene.lock").exists()


def test_a_folder_in_use_by_another_run_is_refused(tmp_path):
    """A second run into an --out another live run holds is refused (one line, --out, exit 2 from
    the command line) instead of interleaving frames; a lock left by a run that is gone is taken over."""
    import subprocess

    import cohfipy as cf

    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / "scene.lock").write_text(f"{holder.pid}\n")
        with pytest.raises(cf.InputError) as info:
            _run_into(out, 0.001, 1)
        assert info.value.parameter == "--out" and f"in use by another run (process {holder.pid}" in str(info.value)
    finally:
        holder.kill()
        holder.wait()
    _run_into(out, 0.001, 1)                      # its holder is gone: taken over
    assert not (out / "scene.lock").exists() and (out / "scene.pvd").exists()


def _side_files(out):
    return sorted(f for f in os.listdir(out) if f.endswith(".bin"))


def test_a_restarted_xdmf_keeps_its_frames_on_disk_as_they_were(tmp_path):
    """A restart takes over the XDMF index, not the data: the frames kept read back bit for bit as
    before, their side files are the same files, untouched, and every side file left is one the
    index names. Taking over at an earlier time drops the later frames and their side files."""
    from cohfipy.fields.grid import Grid

    out = tmp_path / "out"
    _run_into(out, 0.002, 4)
    before = output.read_xdmf(str(out / "scene.xdmf"))[2]
    stamps = {f: os.stat(out / f).st_mtime_ns for f in _side_files(out)}
    _run_into(out, 0.004, 4, restart=str(out / "scene_checkpoint.npz"))
    after = output.read_xdmf(str(out / "scene.xdmf"))[2]
    assert len(after) == len(before) + 2
    for (t0, d0), (t1, d1) in zip(before, after):
        assert t0 == t1 and d0.keys() == d1.keys()
        for key in d0:
            np.testing.assert_array_equal(d0[key][0], d1[key][0])
    assert all(os.stat(out / f).st_mtime_ns == ns for f, ns in stamps.items())
    named = {(i.text or "").strip() for i in ET.parse(out / "scene.xdmf").getroot().iter("DataItem")}
    assert set(_side_files(out)) == {f for f in named if f.endswith(".bin")}

    grid = Grid.of(cf.apply_settings(cf.Scene(), {"box.cells": "1,4,1"}).box, "1d")
    series = output.XdmfSeries(str(out), "scene", grid, keep_before=0.001)
    assert [t for t, _ in output.read_xdmf(str(out / "scene.xdmf"))[2]] == pytest.approx([0.0, 0.0005, 0.001])
    named = {(i.text or "").strip() for i in ET.parse(out / "scene.xdmf").getroot().iter("DataItem")}
    assert set(_side_files(out)) == {f for f in named if f.endswith(".bin")}
    assert series._writer.data_counter == max(int(f[-9:-4]) for f in _side_files(out)) + 1


def test_an_xdmf_index_naming_a_missing_side_file_is_refused(tmp_path):
    from cohfipy.errors import RunError

    out = tmp_path / "out"
    _run_into(out, 0.002, 4)
    os.unlink(out / _side_files(out)[2])
    with pytest.raises(RunError, match="side file .* is missing"):
        _run_into(out, 0.004, 4, restart=str(out / "scene_checkpoint.npz"))
