"""Running a :class:`~cohfipy.model.Sweep`: serially, on a process pool, or on any
``concurrent.futures`` executor."""
from __future__ import annotations

import multiprocessing
import os
import signal

from tqdm import tqdm

from . import io, plots
from .errors import InputError, RunError
from .model import Sweep
from .params import Scene, check_jobs
from .scenes import SCENE_KINDS, batches, run_reports


def run_sweep(base: Scene, sweep: Sweep, *, kind="homogeneous", jobs=1, out_dir=None,
              progress=True, executor=None, batch=True) -> list[dict]:
    """Run every point of ``sweep`` on ``base``; returns the rows in grid order.

    Every scene is validated before any runs. With ``out_dir``, the CSV is rewritten after each
    finished point (a failing point loses nothing already computed), then the JSON and figures.
    The JSON says whether the set is ``complete``; a sweep with failed points, or one interrupted
    (Ctrl-C: the JSON is written, ``interrupted``, the figures are not redrawn), is marked
    incomplete, and so are the titles of figures drawn from an incomplete set.
    ``executor``: any ``concurrent.futures.Executor`` (a dask ``Client.get_executor()``,
    mpi4py.futures, a ``ProcessPoolExecutor``; cohfipy.executors opens them from ``--executor``),
    each point one task; a point whose worker was lost is submitted again, up to WORKER_RETRIES
    times (dask's scheduler itself re-runs the tasks of a worker that died), and is kept once. By
    default a process pool of ``jobs`` workers, or in-process for ``jobs == 1``. On Ctrl-C the
    default pool's workers are terminated at once (the running chunks are lost, the finished
    points kept); an executor given here is shut down without waiting.
    ``batch``: homogeneous scenes that differ only in numbers are integrated together as one
    vectorised system (homogeneous.run_batch), in about ``jobs`` chunks; ``False`` runs each alone.
    """
    if kind not in SCENE_KINDS:
        raise InputError("--scene", kind, f"must be one of {', '.join(SCENE_KINDS)}")
    check_jobs(jobs)
    sweep.check(base, kind)
    tasks = [(point, scene, kind) for point, scene in sweep.scenes(base)]
    rows: list = [None] * len(tasks)
    csv_path = os.path.join(out_dir, f"{sweep.name}.csv") if out_dir else None
    bar = tqdm(total=len(tasks), desc=sweep.name, disable=not progress, unit="scene",
               bar_format="{l_bar}{bar}| {n:.1f}/{total} scenes [{elapsed}<{remaining}]")
    failures = []

    # on an executor each point is one task: the unit a lost worker's scheduler re-runs
    chunks = batches(tasks, jobs) if batch and executor is None else [[i] for i in range(len(tasks))]

    shown = [0.0]   # scenes' worth of progress shown on the bar

    def advance(to):
        if to > shown[0]:
            bar.update(to - shown[0])
            shown[0] = to

    def finished(chunk, chunk_rows):
        for i, row in zip(chunk, chunk_rows):
            if "error" in row:
                failures.append((tasks[i][0], row["error"]))
            else:
                rows[i] = row
        advance(float(sum(r is not None for r in rows) + len(failures)))
        if csv_path:   # both streamed, in grid order, as points finish
            io.write_csv([r for r in rows if r is not None], csv_path)
            _write_json(sweep, rows, failures, tasks, out_dir, running=True)

    try:
        if executor is None and jobs == 1:
            end_time = base.end_time
            for chunk in chunks:
                before = shown[0]
                # a batch advances the bar by its share of simulated time (monotone)
                on_time = (lambda t, b=before, n=len(chunk): advance(b + n * min(t / end_time, 1.0) * 0.999))
                try:
                    finished(chunk, run_reports([tasks[i] for i in chunk], on_time=on_time))
                except RunError as exc:
                    failures.append((tasks[chunk[0]][0], str(exc)))
        elif executor is None:
            # workers ignore Ctrl-C: the main process handles it once and terminates them (leaving
            # the with-block terminates the pool, without waiting for the running chunks)
            with multiprocessing.Pool(min(jobs, len(chunks)), initializer=_ignore_sigint) as pool:
                for chunk, chunk_rows, error in pool.imap_unordered(_run_chunk, [(c, [tasks[i] for i in c])
                                                                                   for c in chunks]):
                    if error is None:
                        finished(chunk, chunk_rows)
                    else:
                        failures.append((tasks[chunk[0]][0], error))
        else:
            _run_on(executor, tasks, finished, failures)
    except KeyboardInterrupt:
        bar.close()
        if out_dir:
            _write_json(sweep, rows, failures, tasks, out_dir, interrupted=True)
        raise
    finally:
        bar.close()
    done = [r for r in rows if r is not None]
    if out_dir:
        # the JSON says which figures are drawn: an interrupted set of figures is never mistaken
        # for a complete one
        _write_json(sweep, rows, failures, tasks, out_dir, figures=[])
        incomplete = None if len(done) == len(tasks) else f"incomplete: {len(done)} of {len(tasks)} points"
        others = [k for k in sweep.grid if k != sweep.x]
        drawn = []
        try:
            for fig in sweep.figures:
                series_key = next((k for k in others if k not in fig.where), None)
                plots.sweep_figure(done, fig, sweep.x, os.path.join(out_dir, f"{fig.name}.png"),
                                   series_key=series_key, incomplete=incomplete)
                drawn.append(fig.name)
        except KeyboardInterrupt:   # the points are all there, the figures are not
            _write_json(sweep, rows, failures, tasks, out_dir, interrupted=True, figures=drawn)
            raise
        _write_json(sweep, rows, failures, tasks, out_dir, figures=drawn)
    if failures:
        failures.sort(key=lambda f: str(f[0]))
        raise RunError(f"{len(failures)} of {len(tasks)} sweep points failed; first: {failures[0][0]}: "
                       f"{failures[0][1]}" + (f" (finished points are in {out_dir})" if out_dir else ""))
    return done


def _run_on(executor, tasks, finished, failures):
    """Every task on ``executor``, one point a task (executors.run_all: a point whose worker was
    lost is submitted again; one that raised by itself is reported with what it raised)."""
    from .executors import run_all

    run_all(executor, lambda i: executor.submit(run_reports, [tasks[i]]), len(tasks),
            lambda i, rows: finished([i], rows), lambda i, why: failures.append((tasks[i][0], why)))


def _ignore_sigint():
    """Pool workers leave Ctrl-C (sent to the whole process group by a terminal) to the parent,
    which stops the pool and keeps the finished points. SIGTERM gets its default back (a forked
    worker inherits the parent's handler, which raises): the pool's own terminate() sends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_chunk(args):
    """Pool worker: (chunk, tasks) -> (chunk, rows, None), or (chunk, None, message) if it failed."""
    chunk, chunk_tasks = args
    try:
        return chunk, run_reports(chunk_tasks), None
    except RunError as exc:
        return chunk, None, str(exc)


def _write_json(sweep, rows, failures, tasks, out_dir, *, interrupted=False, figures=(), running=False):
    """The sweep's JSON: rows, failures, and whether the set (points and figures) is complete;
    ``running``: written while points are still out (complete is then false)."""
    from .report import units_of

    done = [r for r in rows if r is not None]
    keys = sorted({k for r in done for k in r})
    figures = list(figures)
    complete = len(done) == len(tasks) and not interrupted and not running
    io.write_json({"sweep": sweep.name, "grid": sweep.grid, "complete": complete,
                   "running": running, "interrupted": interrupted, "points": len(tasks), "finished": len(done),
                   "figures": figures, "figures_complete": len(figures) == len(sweep.figures),
                   "rows": done, "failures": [dict(point=p, error=e) for p, e in failures],
                   "units": units_of(keys)},   # the rows' keys, the grid's among them
                  os.path.join(out_dir, f"{sweep.name}.json"))
