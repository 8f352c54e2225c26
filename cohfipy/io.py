"""Results on disk: JSON and CSV, written atomically; output paths checked before any work.

Every file is written to a temporary sibling and renamed into place, so an interrupted or failed
write never leaves half a file (nor the temporary). Non-finite numbers are written as JSON
``null`` (never as a stand-in value) and as ``nan``/``inf`` in CSV. CSV headers carry the unit:
``entrainment_rate [kg m^-2 s^-1]``. The paths written in this process are remembered, so that a
run that fails or is interrupted can say what it kept (:func:`kept_summary`).
"""
from __future__ import annotations

import csv
import json
import math
import os
import stat
import sys
import tempfile

import numpy as np

from .errors import InputError

_written: list[str] = []   # files this process has completed, in order


def forget_written() -> None:
    """Start a new account of what was written (each command of the CLI)."""
    _written.clear()


def record_written(path: str) -> None:
    """Remember that ``path`` was completed (for :func:`kept_summary`)."""
    _written.append(path)


def kept_summary() -> str:
    """'kept: a.csv, b.json' for the files written so far, or 'nothing written'. Many files
    (field frames) are counted per folder; checkpoints and result files are always named."""
    if not _written:
        return "nothing written"
    shown = list(dict.fromkeys(_written))
    if len(shown) <= 6:
        return "kept: " + ", ".join(shown)
    named = [p for p in shown if p.endswith(("_checkpoint.npz", ".json", ".csv"))][-4:]
    folders = {}
    for p in shown:
        folders.setdefault(os.path.dirname(os.path.abspath(p)), []).append(p)
    counts = ", ".join(f"{len(files)} files in {folder}" for folder, files in folders.items())
    return "kept: " + ", ".join(named + [counts])


def _probe(folder: str, parameter: str, path: str) -> None:
    """Create and remove a file in ``folder``: the only sure test that outputs can be written."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".cohfipy-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(parameter, path, f"cannot write files there ({exc.strerror})") from None


def check_output_dir(path: str, parameter: str) -> str:
    """Create the folder ``path`` (with parents) now, before any work, or refuse it in one line."""
    if not isinstance(path, str) or not path.strip():
        raise InputError(parameter, path, "must be a folder name")
    if os.path.exists(path) and not os.path.isdir(path):
        raise InputError(parameter, path, "is a file, not a folder")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise InputError(parameter, path, f"cannot create the folder ({exc.strerror})") from None
    _probe(path, parameter, path)
    return path


def check_output_file(path: str, parameter: str) -> str:
    """Check that the file ``path`` can be written (its folder made), or refuse it; '-' is stdout."""
    if path == "-":
        return path
    if not isinstance(path, str) or not path.strip():
        raise InputError(parameter, path, "must be a file name or -")
    if os.path.isdir(path):
        raise InputError(parameter, path, "is a folder; give a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise InputError(parameter, path, f"{folder} is a file, not a folder")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise InputError(parameter, path, f"cannot create its folder ({exc.strerror})") from None
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise InputError(parameter, path, "is not writable")
    if not _written_through(path):   # a FIFO, a device or a symlink is written as it is, in place
        _probe(folder, parameter, path)
    return path


def _written_through(path: str) -> bool:
    """True for an existing path that is not a regular file (a symlink, a FIFO, a device such as
    /dev/stdout): it is opened and written, never replaced by a renamed temporary file."""
    try:
        return not stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str, write, *, binary=False) -> None:
    """Call ``write(stream)`` on a temporary file beside ``path``, then rename it into place. The
    file gets the permissions of any new file (0666 less the umask; mkstemp's are 0600), and a
    failed write is a :class:`~cohfipy.errors.RunError` naming it (exit 3). A path that exists and
    is not a regular file (a symlink, a FIFO, /dev/stdout) is written through, in place."""
    from .errors import RunError

    if _written_through(path):
        try:
            with open(path, "wb" if binary else "w", newline=None if binary else "") as stream:
                write(stream)
        except OSError as exc:
            raise RunError(f"cannot write {path} ({exc.strerror or exc})") from None
        record_written(path)
        return
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.", suffix=".part")
    except OSError as exc:   # checked before the work, so the disk or the folder changed since
        raise RunError(f"cannot write {path} ({exc.strerror or exc})") from None
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="")) as stream:
            write(stream)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise RunError(f"cannot write {path} ({exc.strerror or exc})") from None
        raise
    record_written(path)


def write_json(data: dict, path: str) -> None:
    """Write ``data`` as JSON to ``path`` (atomically), or to standard output for ``"-"``."""
    text = json.dumps(_plain(data), indent=2, allow_nan=False) + "\n"
    if path == "-":
        # in pieces: one large write that a closed pipe cuts short is reported as a short write,
        # not as an error, so a reader going away would pass unnoticed (exit 0, output lost)
        for start in range(0, len(text), 1 << 16):
            sys.stdout.write(text[start:start + (1 << 16)])
        sys.stdout.flush()
        return
    atomic_write(path, lambda fh: fh.write(text))


SCALAR_TYPES = (int, float, str, bool, np.floating, np.integer)


def csv_columns(rows: list[dict]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        for key, value in row.items():
            if key not in cols and isinstance(value, SCALAR_TYPES):
                cols.append(key)
    return cols


def column_header(key: str) -> str:
    """'key [unit]' for a reported quantity or a swept parameter, the bare key otherwise."""
    from .report import units_of

    u = units_of([key]).get(key)
    return f"{key} [{u}]" if u else key


def _csv_value(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def write_csv(rows: list[dict], path: str) -> None:
    """Write the scalar entries of ``rows`` as CSV (one row per dict), units in the header."""
    cols = csv_columns(rows)

    def write(fh):
        writer = csv.writer(fh)
        writer.writerow([column_header(c) for c in cols])
        for row in rows:
            writer.writerow([_csv_value(row.get(c, "")) for c in cols])

    atomic_write(path, write)


def write_series_csv(time, series: dict, path: str) -> None:
    """Time series (one column per quantity) as CSV."""
    rows = [{"time": float(t), **{k: float(v[i]) for k, v in series.items()}} for i, t in enumerate(time)]
    write_csv(rows, path)


def read_csv(path: str) -> list[dict]:
    """Rows of a CSV written by :func:`write_csv`, keyed by the bare column names (units dropped)."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = [h.split(" [")[0] for h in next(reader)]
        return [dict(zip(header, row)) for row in reader]
