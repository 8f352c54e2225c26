"""Field output: ParaView time series (VTU + PVD, XDMF) and restart checkpoints (.npz).

Every file is written to a temporary sibling and renamed into place (an interrupted run never
leaves half a file) and is remembered with :func:`cohfipy.io.record_written`.

Files written into a folder DIR for a series called NAME:

* ``NAME_00000.vtu``, ``NAME_00001.vtu``, ... one frame each (meshio, binary, zlib);
  ``NAME.pvd`` the ParaView collection of the frames with their times, rewritten after each frame;
* ``NAME.xdmf`` with its binary side files ``NAME_xdmf_00000.bin``, ... (the mesh once, then one
  file per field and frame; no HDF5, so no h5py), the index rewritten after each frame;
* ``NAME_units.json``: label and SI unit of every field (VTU/XDMF have no place for units).

The mesh is the physical box in metres: 3-D hexahedra; 2-D quadrilaterals in the x-y plane (z = 0);
1-D hexahedra of the box's full cross-section W x L stacked along y (rather than line cells, which
ParaView draws as a thin line and a slice turns into a point): cell volumes are then the true
volumes, so ParaView's integrals are physical totals, and a slice normal to y is a visible W x L
rectangle. Velocities are written as 3-vectors (x, y, z) in the lab frame.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
from xml.etree import ElementTree as ET
from xml.sax.saxutils import quoteattr

import numpy as np

from .. import io
from ..errors import InputError, RunError
from ..report import QUANTITIES
from .grid import Grid
from .state import PHASES, VELOCITY_NAMES, FieldState

#: field name -> (label, SI unit); "-" is dimensionless. Velocities are 3-vectors in the lab frame.
FIELDS = {
    "n_1": ("singlet number density", "m^-3"),
    "n_2": ("doublet number density", "m^-3"),
    "phi_1": ("singlet volume fraction n_1 v_1", "-"),
    "phi_2": ("doublet volume fraction 2 n_2 v_1", "-"),
    "phi": ("solid volume fraction phi_1 + phi_2", "-"),
    "f_agg": QUANTITIES["agglomerate_fraction"],
    "theta": QUANTITIES["theta"],
    "p": ("periodic gas pressure (P_g = p - G y)", "Pa"),
    "u_1": ("singlet velocity (lab)", "m s^-1"),
    "u_2": ("doublet velocity (lab)", "m s^-1"),
    "u_g": ("gas velocity (lab)", "m s^-1"),
}
CHECKPOINT_FORMAT = 1
_META_KEY = "cohfipy_checkpoint"     # the npz entry holding the metadata as JSON; marks a checkpoint


# ---------------------------------------------------------------------------------- atomic writes
@contextlib.contextmanager
def _atomic_path(path: str):
    """Yield a temporary sibling of ``path`` to write (by name: meshio and numpy take file names);
    renamed onto ``path`` when the block succeeds, removed when it fails."""
    folder = os.path.dirname(os.path.abspath(path))
    # a fresh name, created by the writer itself: mkstemp's mode 0600 would stay on the output
    tmp = os.path.join(folder, f".{os.path.basename(path)}.{secrets.token_hex(6)}.part")
    try:
        os.makedirs(folder, exist_ok=True)
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise RunError(f"cannot write {path} ({exc.strerror})") from None
        raise
    io.record_written(path)


# ---------------------------------------------------------------------------------- mesh and fields
def box_mesh(grid: Grid):
    """(points [m], cells) of the box for ParaView, cells in the grid's order (see module doc):
    points of shape (P, 3); cells a meshio list [("quad" | "hexahedron", connectivity)]."""
    if grid.dim == 2:
        (nx, ny), (w, h, _) = grid.cells, grid.box_size
        x, y = np.meshgrid(np.linspace(0.0, w, nx + 1), np.linspace(0.0, h, ny + 1))   # x fastest
        points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
        j, i = np.divmod(np.arange(grid.n), nx)

        def pid(di, dj):
            return (j + dj) * (nx + 1) + i + di

        return points, [("quad", np.column_stack([pid(0, 0), pid(1, 0), pid(1, 1), pid(0, 1)]))]
    m = [1, 1, 1]                     # cells along x, y, z: one across each unresolved axis
    for a, c in zip(grid.axes, grid.cells):
        m[a] = c
    z, y, x = np.meshgrid(*[np.linspace(0.0, s, c + 1) for s, c in zip(grid.box_size[::-1], m[::-1])],
                          indexing="ij")   # x fastest when raveled
    points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    ids = np.arange(grid.n)
    i, j, k = ids % m[0], ids // m[0] % m[1], ids // (m[0] * m[1])

    def pid(di, dj, dk):
        return ((k + dk) * (m[1] + 1) + j + dj) * (m[0] + 1) + i + di

    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    return points, [("hexahedron", np.column_stack([pid(*c) for c in corners]))]


def _shift_vector(shift) -> np.ndarray:
    """The lab-frame shift as (x, y, z) [m s^-1]; a single number is the vertical (y) shift."""
    c = np.asarray(shift, dtype=float)
    return np.array([0.0, float(c), 0.0]) if c.ndim == 0 else c.reshape(3).copy()


def cell_fields(state: FieldState, *, v_1: float, shift=0.0) -> dict:
    """The exported cell arrays of ``state`` (units in :data:`FIELDS`): scalars of shape (N,),
    velocities of shape (N, 3). ``v_1`` is the singlet volume [m^3]; ``shift`` the uniform
    velocity [m s^-1] added to every phase to go from the solved frame to the lab frame."""
    phi_1, phi_2, _ = state.fractions(v_1)
    particles = state.n_1 + 2.0 * state.n_2
    f_agg = np.divide(2.0 * state.n_2, particles, out=np.zeros_like(particles), where=particles > 0)
    out = dict(n_1=state.n_1, n_2=state.n_2, phi_1=phi_1, phi_2=phi_2, phi=phi_1 + phi_2,
               f_agg=f_agg, theta=state.theta, p=state.p)
    c = _shift_vector(shift)
    for k, name in enumerate(VELOCITY_NAMES):
        vec = np.tile(c, (state.grid.n, 1))           # unresolved components: 0 + shift
        for comp, axis in enumerate(state.grid.axes):
            vec[:, axis] += state.u[k][comp]
        out[name] = vec
    return {k: np.ascontiguousarray(v, dtype=float) for k, v in out.items()}


def write_units(directory: str, name: str) -> str:
    """Write ``NAME_units.json``: {field: {"label", "unit"}} plus the time and coordinate units."""
    path = os.path.join(directory, f"{name}_units.json")
    doc = {"fields": {k: {"label": lab, "unit": u} for k, (lab, u) in FIELDS.items()},
           "time": "s", "coordinates": "m", "velocity_frame": "lab", "vertical": "y"}
    io.write_json(doc, path)
    return path


# ---------------------------------------------------------------------------------- VTU + PVD
#: the files of a series this package names (NAME_<5 digits>.vtu, NAME_xdmf_<5 digits>.bin)
_VTU_FILE = r"^{name}_(\d{{5}})\.vtu$"
_XDMF_SIDE_FILE = r"^{name}_xdmf_(\d{{5}})\.bin$"


def _remove(directory: str, pattern: str, name: str, *, first: int = 0) -> int:
    """Remove the files of ``directory`` that this package named by ``pattern`` for ``name`` with
    an index >= ``first`` (stale frames of an earlier run); returns how many."""
    rx = re.compile(pattern.format(name=re.escape(name)))
    gone = 0
    for entry in os.listdir(directory) if os.path.isdir(directory) else ():
        m = rx.match(entry)
        if m and int(m.group(1)) >= first:
            try:
                os.unlink(os.path.join(directory, entry))
                gone += 1
            except FileNotFoundError:
                pass
    return gone


def keep_frames(directory: str, name: str, until: float) -> int:
    """A restart at time ``until`` [s]: cut ``DIR/NAME.pvd`` to its frames at or before it and
    return the index the next frame takes (after the last kept one; 0 without a PVD)."""
    pvd = os.path.join(directory, f"{name}.pvd")
    if not os.path.exists(pvd):
        return 0
    kept = [(t, f, k) for t, f, k in _series_frames(pvd, name) if t <= until * (1 + 1e-12)]
    _write_pvd(pvd, [(t, f) for t, f, _ in kept])
    return max((k for _, _, k in kept), default=-1) + 1


def clear_frames(directory: str, name: str, *, first: int = 0) -> None:
    """Before a run writes frames from ``first`` on: drop the VTU frames of an earlier run into this
    folder from that index on (a fresh run, ``first`` = 0, also drops its PVD), so that no stale
    frame sits beside the new collection. Only files of this package's naming are touched."""
    _remove(directory, _VTU_FILE, name, first=first)
    if first == 0:
        for suffix in (".pvd",):
            try:
                os.unlink(os.path.join(directory, name + suffix))
            except FileNotFoundError:
                pass


class OutLock:
    """``DIR/NAME.lock`` holding this process's id while a run writes into DIR: a second run into
    the same folder and name is refused (InputError, --out) instead of interleaving its frames with
    the first's. A lock whose process is gone (a run killed with SIGKILL) is taken over."""

    def __init__(self, directory: str, name: str):
        self.path = os.path.join(directory, f"{name}.lock")
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                if holder is not None and _alive(holder):
                    raise InputError("--out", directory, f"is in use by another run (process {holder}, "
                                                         f"{self.path}); give another folder") from None
                try:
                    os.unlink(self.path)       # stale: its run is gone
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()}\n")
            return
        raise InputError("--out", directory, f"cannot take {self.path}")

    def _holder(self):
        try:
            with open(self.path) as fh:
                return int(fh.read().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def release(self) -> None:
        if self._holder() == os.getpid():
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # someone else's process: alive
        return True
    return True


def read_pvd(path: str) -> list:
    """The (time [s], file name) entries of a PVD collection, in file order."""
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def _series_frames(pvd: str, name: str) -> list:
    """The (time [s], file name, frame index) entries of ``pvd`` that name this package's frames of
    ``name`` (NAME_<5 digits>.vtu), in file order; RunError if it cannot be read."""
    try:
        entries = read_pvd(pvd)
    except (ET.ParseError, TypeError, ValueError) as exc:
        raise RunError(f"cannot extend {pvd}: not a readable PVD collection ({exc})") from None
    rx = re.compile(_VTU_FILE.format(name=re.escape(name)))
    return [(t, f, int(m.group(1))) for t, f in entries if (m := rx.match(f or ""))]


def _write_pvd(path: str, entries) -> None:
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(f)}/>'
              for t, f in entries]   # repr: the shortest text that reads back to the same float
    lines += ["  </Collection>", "</VTKFile>", ""]
    with _atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write("\n".join(lines))


def write_vtu_frame(directory: str, name: str, state: FieldState, frame: int, *, v_1: float,
                    shift=0.0) -> str:
    """Write ``state`` at its time ``state.t`` [s] as ``DIR/NAME_<frame:05d>.vtu`` and list it in
    ``DIR/NAME.pvd``; returns the VTU's path. ``v_1`` [m^3] and ``shift`` [m s^-1] as in
    :func:`cell_fields`. Writing frame k drops the PVD's entries of frames k and later (a run
    restarted from an earlier checkpoint rewrites them), so frames are written in order."""
    import meshio

    file_name = f"{name}_{int(frame):05d}.vtu"
    path = os.path.join(directory, file_name)
    points, cells = box_mesh(state.grid)
    data = {k: [v] for k, v in cell_fields(state, v_1=v_1, shift=shift).items()}
    with _atomic_path(path) as tmp:
        meshio.write(tmp, meshio.Mesh(points, cells, cell_data=data), file_format="vtu")
    pvd = os.path.join(directory, f"{name}.pvd")
    earlier = _series_frames(pvd, name) if frame > 0 and os.path.exists(pvd) else []
    _write_pvd(pvd, [(t, f) for t, f, k in earlier if k < frame] + [(state.t, file_name)])
    if frame == 0 or not os.path.exists(os.path.join(directory, f"{name}_units.json")):
        write_units(directory, name)
    return path


# ---------------------------------------------------------------------------------- XDMF
def _xdmf_writer_class():
    import meshio

    class FolderWriter(meshio.xdmf.TimeSeriesWriter):
        """meshio's XDMF writer, its "Binary" side files written beside the .xdmf file (meshio
        writes them into the current directory), each atomically, and named relative to it."""

        def numpy_to_xml_string(self, data):
            name = f"{self.filename.stem}_xdmf_{self.data_counter:05d}.bin"
            self.data_counter += 1
            with _atomic_path(os.path.join(self.filename.parent, name)) as tmp:
                np.ascontiguousarray(data).tofile(tmp)
            return name

    return FolderWriter


class XdmfSeries:
    """An XDMF time series of a grid's fields in ``DIR/NAME.xdmf`` (+ binary side files there).

    Each :meth:`write` adds a frame and rewrites the index atomically, so the series on disk is
    complete after every frame (no close needed). A new series replaces an older one of that name.
    """

    def __init__(self, directory: str, name: str, grid: Grid, *, keep_before=None):
        """``keep_before`` [s]: a restart's time; the frames of an existing series up to it stay in
        the new one. Only its index is read: their side files are kept as they are and the new
        frames' side files are numbered after them (a restarted 3-D series is not read back into
        memory). Without it, or without a series, a new one replaces any older of that name."""
        self.path = os.path.abspath(os.path.join(directory, f"{name}.xdmf"))
        self.grid = grid
        self._writer = _xdmf_writer_class()(self.path, data_format="Binary")
        if keep_before is not None and os.path.exists(self.path):
            kept = self._continue(directory, name, keep_before)
        else:
            kept = 0
        if not kept:
            _remove(directory, _XDMF_SIDE_FILE, name)     # every side file is written again below
            self._writer = _xdmf_writer_class()(self.path, data_format="Binary")
            self._writer.write_points_cells(*box_mesh(grid))
        with _atomic_path(self.path) as tmp:   # the index on disk names no frame after the restart
            ET.ElementTree(self._writer.xdmf_file).write(tmp)
        write_units(directory, name)

    def _continue(self, directory: str, name: str, until: float) -> int:
        """Take over the series at ``self.path`` with its frames at or before ``until`` [s]: the
        writer's XML becomes that index less the later frames, and its side-file counter goes on
        after the highest side file the kept index names (later ones are removed). Returns the
        frames kept; RunError if the index cannot be read or names a side file that is missing."""
        w = self._writer
        try:
            root = ET.parse(self.path).getroot()
            domain = root.find("Domain")
            collection = next(g for g in domain.findall("Grid") if g.get("GridType") == "Collection")
            frames = collection.findall("Grid")
            late = [g for g in frames if float(g.find("Time").get("Value")) > until * (1 + 1e-12)]
        except (ET.ParseError, AttributeError, StopIteration, TypeError, ValueError) as exc:
            raise RunError(f"cannot extend {self.path}: not a readable XDMF series ({exc})") from None
        for g in late:
            collection.remove(g)
        rx = re.compile(_XDMF_SIDE_FILE.format(name=re.escape(name)))
        named = [(item.text or "").strip() for item in root.iter("DataItem")]
        used = [int(m.group(1)) for f in named if (m := rx.match(f))]
        missing = [f for f in named if rx.match(f) and not os.path.exists(os.path.join(directory, f))]
        if missing:
            raise RunError(f"cannot extend {self.path}: its side file {missing[0]} is missing")
        _remove(directory, _XDMF_SIDE_FILE, name, first=max(used, default=-1) + 1)
        w.xdmf_file, w.domain, w.collection = root, domain, collection
        w.has_mesh, w.data_counter = True, max(used, default=-1) + 1
        return len(frames) - len(late)

    def write(self, state: FieldState, *, v_1: float, shift=0.0) -> None:
        """Add ``state`` at time ``state.t`` [s] (``v_1``, ``shift`` as in :func:`cell_fields`)."""
        data = {k: [v] for k, v in cell_fields(state, v_1=v_1, shift=shift).items()}
        self._writer.write_data(state.t, cell_data=data)
        with _atomic_path(self.path) as tmp:
            ET.ElementTree(self._writer.xdmf_file).write(tmp)


@contextlib.contextmanager
def _inside(folder: str):
    """Run the block with ``folder`` as the current directory (restored afterwards)."""
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def read_xdmf(path: str):
    """(points, cells, [(t, cell_data), ...]) of an XDMF time series, read with meshio (whose
    reader opens "Binary" side files relative to the current directory, hence the chdir)."""
    import meshio

    path = os.path.abspath(path)
    with _inside(os.path.dirname(path)), meshio.xdmf.TimeSeriesReader(path) as reader:
        points, cells = reader.read_points_cells()
        frames = []
        for k in range(reader.num_steps):
            t, _, cell_data = reader.read_data(k)
            frames.append((t, cell_data))
    return points, cells, frames


# ---------------------------------------------------------------------------------- checkpoints
def scene_fingerprint(scene: dict) -> str:
    """SHA-256 of the scene dict in canonical JSON (sorted keys; tuples as lists)."""
    text = json.dumps(io._plain(scene), sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def checkpoint_meta(grid: Grid, scene: dict, extra: dict | None = None) -> dict:
    """The metadata of a checkpoint of ``grid`` in ``scene`` (pass only the settings that must match
    on restart); ``extra`` holds whatever the caller wants back (numbers, strings, lists, nested
    dicts, numpy arrays, kept bit for bit). Also the ``expected_meta`` of :func:`read_checkpoint`."""
    from .. import __version__

    return {"format": CHECKPOINT_FORMAT, "cohfipy": __version__, "kind": grid.kind,
            "cells": list(grid.cells), "box_size": list(grid.box_size),
            "scene": scene_fingerprint(scene), "settings": io._plain(scene), "extra": dict(extra or {})}


def _differences(old, new, prefix="") -> list:
    """The dotted keys whose values differ between two nested scene dicts, with both values."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new), key=str):
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [f"{prefix[:-1]} = {old!r} (this run: {new!r})"]


def _check_values(state: dict, refuse):
    """A checkpoint's state must be one a run could have written: finite everywhere, t >= 0,
    dt > 0, the number densities >= 0 and theta > 0."""
    for key, value in state.items():
        if not np.issubdtype(value.dtype, np.number) or np.iscomplexobj(value):
            refuse(f"is damaged: state.{key} is not real numbers ({value.dtype})")
        if not np.all(np.isfinite(value)):
            refuse(f"is damaged: state.{key} holds non-finite values")
    rules = (("t", lambda v: v >= 0.0, "must be >= 0 s"), ("step", lambda v: v >= 0 and v == np.floor(v),
             "must be a whole number >= 0"), ("dt", lambda v: v > 0.0, "must be > 0 s"),
             ("n_1", lambda v: np.all(v >= 0.0), "must be >= 0 m^-3 everywhere"),
             ("n_2", lambda v: np.all(v >= 0.0), "must be >= 0 m^-3 everywhere"),
             ("theta", lambda v: np.all(v > 0.0), "must be > 0 m^2 s^-2 everywhere"))
    for key, ok, allowed in rules:
        if not ok(state[key]):
            low = float(np.min(state[key]))
            refuse(f"is damaged: state.{key} {allowed} (its smallest value is {low:g})")


def _pack(value, arrays: dict):
    """JSON-able copy of ``value`` with each numpy array moved into ``arrays`` (saved as npz)."""
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError("checkpoint metadata cannot hold object arrays")
        key = f"meta.{len(arrays)}"
        arrays[key] = value
        return {"__array__": key}
    if isinstance(value, dict):
        return {str(k): _pack(v, arrays) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_pack(v, arrays) for v in value]
    return value.item() if isinstance(value, np.generic) else value


def _unpack(value, data):
    if isinstance(value, dict):
        if set(value) == {"__array__"}:
            return data[value["__array__"]]
        return {k: _unpack(v, data) for k, v in value.items()}
    if isinstance(value, list):
        return [_unpack(v, data) for v in value]
    return value


def write_checkpoint(path: str, state: FieldState, meta: dict) -> None:
    """Save ``state`` (its :meth:`FieldState.arrays`) and ``meta`` (from :func:`checkpoint_meta`)
    as an uncompressed numpy .npz at ``path``, atomically."""
    arrays = {}
    text = json.dumps(_pack(meta, arrays))     # floats as repr: exact; NaN allowed (read by json)
    arrays.update({f"state.{k}": np.asarray(v) for k, v in state.arrays().items()})
    arrays[_META_KEY] = np.array(text)
    with _atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)                  # a file object: savez would append .npz to a name


_MATCHED = (("kind", "scene kind"), ("cells", "grid cells"), ("box_size", "box size [m]"),
            ("scene", "scene fingerprint"))


def read_checkpoint(path: str, expected_meta: dict):
    """(state arrays, meta) of the checkpoint at ``path``: the arrays for
    :meth:`FieldState.from_arrays`, the meta as written (numpy arrays restored). Raises
    :class:`InputError` (``--restart``) for a file that is missing, not a checkpoint, of another
    format version, or of another scene kind, grid, box or scene than ``expected_meta``."""
    def refuse(problem):
        raise InputError("--restart", path, problem)

    if not os.path.exists(path):
        refuse("no such file")
    if os.path.isdir(path):
        refuse("is a folder, not a checkpoint file")
    try:   # our own handle: np.load leaves a file it opened unclosed when it refuses it
        with open(path, "rb") as fh:
            loaded = np.load(fh, allow_pickle=False)   # never unpickle what a file says
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                refuse("is not a cohfipy checkpoint (a single numpy array, not an .npz)")
            data = {k: loaded[k] for k in loaded.files}
        meta = json.loads(data[_META_KEY].item()) if _META_KEY in data else None
    except InputError:
        raise
    except Exception as exc:   # truncated, garbage, unreadable: numpy/zipfile raise many kinds
        refuse(f"is not a cohfipy checkpoint (cannot read it: {' '.join(str(exc).split()) or type(exc).__name__})")
    if not isinstance(meta, dict):
        refuse("is not a cohfipy checkpoint (no checkpoint metadata in it)")
    if meta.get("format") != expected_meta["format"]:
        refuse(f"is checkpoint format {meta.get('format')!r}; this cohfipy reads format {expected_meta['format']}")
    if meta.get("cohfipy") != expected_meta["cohfipy"]:
        refuse(f"was written by cohfipy {meta.get('cohfipy')}, this is {expected_meta['cohfipy']}: a restart "
               "must run the code that wrote it (its numerics and defaults may differ)")
    def shown(key, value):     # a fingerprint's first 12 hex digits tell two scenes apart
        return f"{value[:12]}..." if key == "scene" and isinstance(value, str) else value

    wrong = [f"{label} {shown(key, meta.get(key))} (this run: {shown(key, expected_meta[key])})"
             for key, label in _MATCHED if meta.get(key) != expected_meta[key]]
    if wrong and wrong[-1].startswith("scene fingerprint") and isinstance(meta.get("settings"), dict):
        changed = _differences(io._plain(meta["settings"]), io._plain(expected_meta["settings"]))
        if changed:   # say which settings differ rather than two hashes
            more = f"; and {len(changed) - 5} more" if len(changed) > 5 else ""
            wrong[-1] = "settings " + "; ".join(changed[:5]) + more
    if wrong:
        refuse("does not match this run: " + "; ".join(wrong))
    n, d = int(np.prod(meta["cells"])), len(meta["cells"])
    shapes = dict(t=(), step=(), dt=(), n_1=(n,), n_2=(n,), theta=(n,), p=(n,),
                  u=(len(PHASES), d, n), flux=(len(PHASES), d, n))
    state = {k: data.get(f"state.{k}") for k in shapes}
    bad = [k for k, s in shapes.items() if state[k] is None or state[k].shape != s]
    if bad:
        refuse(f"is damaged: arrays {', '.join(bad)} missing or not of the grid's shape")
    _check_values(state, refuse)
    return state, _unpack(meta, data)


__all__ = ["OutLock", "clear_frames", "keep_frames", "FIELDS", "CHECKPOINT_FORMAT", "box_mesh", "cell_fields",
           "write_units", "read_pvd", "write_vtu_frame", "XdmfSeries", "read_xdmf", "scene_fingerprint",
           "checkpoint_meta", "write_checkpoint", "read_checkpoint"]
