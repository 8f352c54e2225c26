"""Running a :class:`~cohfipy.model.Sweep`: serially or on any ``concurrent.futures`` executor."""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from tqdm import tqdm

from . import io, plots
from .errors import InputError, RunError
from .model import Sweep
from .params import Scene
from .scenes import SCENE_KINDS, run_report


def run_sweep(base: Scene, sweep: Sweep, *, kind="homogeneous", jobs=1, out_dir=None,
              progress=True, executor=None) -> list[dict]:
    """Run every point of ``sweep`` on ``base``; returns the rows in grid order.

    Every scene is validated before any runs. With ``out_dir``, the CSV is rewritten after each
    finished point (a failing point loses nothing already computed), then the JSON and figures.
    ``executor``: any ``concurrent.futures.Executor`` (e.g. mpi4py.futures on a cluster); by
    default a process pool of ``jobs`` workers, or in-process for ``jobs == 1``.
    """
    if kind not in SCENE_KINDS:
        raise InputError("--scene", kind, f"must be one of {', '.join(SCENE_KINDS)}")
    if not isinstance(jobs, int) or jobs < 1:
        raise InputError("--jobs", jobs, "must be an integer >= 1")
    tasks = [(point, scene, kind) for point, scene in sweep.scenes(base)]
    rows: list = [None] * len(tasks)
    csv_path = os.path.join(out_dir, f"{sweep.name}.csv") if out_dir else None
    bar = tqdm(total=len(tasks), desc=sweep.name, disable=not progress, unit="scene")
    failures = []

    def finished(i, row):
        rows[i] = row
        bar.update(1)
        if csv_path:
            io.write_csv([r for r in rows if r is not None], csv_path)

    try:
        if executor is None and jobs == 1:
            for i, task in enumerate(tasks):
                try:
                    finished(i, run_report(task))
                except RunError as exc:
                    failures.append((task[0], str(exc)))
        else:
            own = executor is None
            pool = executor or ProcessPoolExecutor(max_workers=jobs)
            try:
                futures = {pool.submit(run_report, task): i for i, task in enumerate(tasks)}
                for fut in as_completed(futures):
                    try:
                        finished(futures[fut], fut.result())
                    except RunError as exc:
                        failures.append((tasks[futures[fut]][0], str(exc)))
            finally:
                if own:
                    pool.shutdown()
    finally:
        bar.close()
    done = [r for r in rows if r is not None]
    if out_dir:
        io.write_json({"sweep": sweep.name, "grid": sweep.grid, "rows": done,
                       "failures": [dict(point=p, error=e) for p, e in failures]},
                      os.path.join(out_dir, f"{sweep.name}.json"))
        others = [k for k in sweep.grid if k != sweep.x]
        for fig in sweep.figures:
            series_key = next((k for k in others if k not in fig.where), None)
            plots.sweep_figure(done, fig, sweep.x, os.path.join(out_dir, f"{fig.name}.png"), series_key=series_key)
    if failures:
        raise RunError(f"{len(failures)} of {len(tasks)} sweep points failed; first: {failures[0][0]}: "
                       f"{failures[0][1]}" + (f" (finished points are in {out_dir})" if out_dir else ""))
    return done
