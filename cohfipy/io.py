"""Results on disk: JSON and CSV (fields and checkpoints come with the FiPy scenes)."""
from __future__ import annotations

import csv
import json
import math
import os
import sys

import numpy as np


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else (1e308 if value > 0 else -1e308)
    return value


def write_json(data: dict, path: str) -> None:
    """Write ``data`` as JSON to ``path``, or to standard output for ``"-"``."""
    text = json.dumps(_plain(data), indent=2)
    if path == "-":
        sys.stdout.write(text + "\n")
        return
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".part"
    with open(tmp, "w") as fh:   # write then rename: a crash never leaves half a file
        fh.write(text + "\n")
    os.replace(tmp, path)


SCALAR_TYPES = (int, float, str, bool, np.floating, np.integer)


def csv_columns(rows: list[dict]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        for key, value in row.items():
            if key not in cols and isinstance(value, SCALAR_TYPES):
                cols.append(key)
    return cols


def write_csv(rows: list[dict], path: str) -> None:
    """Write the scalar entries of ``rows`` as CSV (one row per dict)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    cols = csv_columns(rows)
    tmp = path + ".part"
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _plain(row.get(k, "")) for k in cols})
    os.replace(tmp, path)


def write_series_csv(time, series: dict, path: str) -> None:
    """Time series (one column per quantity) as CSV."""
    rows = [{"time": float(t), **{k: float(v[i]) for k, v in series.items()}} for i, t in enumerate(time)]
    write_csv(rows, path)
