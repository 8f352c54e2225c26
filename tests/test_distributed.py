"""Sweeps and stability maps on executors beyond one process: a real dask.distributed LocalCluster
(scheduler and worker processes on this machine), a worker killed mid-sweep, and lost workers
simulated deterministically."""
from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import cohfipy as cf
from cohfipy import executors
from cohfipy.errors import InputError, RunError
from cohfipy.params import apply_settings
from cohfipy.executors import WORKER_RETRIES
from cohfipy.sweep import run_sweep

distributed = pytest.importorskip("distributed")

QUANTITIES = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet")


@pytest.fixture(scope="module")
def client():
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as cluster, distributed.Client(cluster) as c:
        c.wait_for_workers(2)
        yield c


def _riser(**settings):
    scene = cf.load_model(os.path.join(os.path.dirname(__file__), "..", "models", "riser.py")).scene
    return apply_settings(scene, settings)


def _same_rows(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert ra["solids_fraction"] == rb["solids_fraction"]
        for q in QUANTITIES:   # the same integration in another process: equal to round-off
            assert ra[q] == pytest.approx(rb[q], rel=1e-12, abs=1e-300), q


# ------------------------------------------------------------------ the --executor argument
@pytest.mark.parametrize("spec,expected", [
    ("dask://127.0.0.1:8786", ("dask", "tcp://127.0.0.1:8786")),
    ("dask://node-3.cluster:9000", ("dask", "tcp://node-3.cluster:9000")),
    ("dask-local:2", ("dask-local", 2)),
    ("mpi", ("mpi", None)),
])
def test_executor_specs(spec, expected):
    assert executors.parse(spec) == expected


@pytest.mark.parametrize("spec", ["", "dask", "dask://", "dask://host", "dask://:8786", "dask://host:0",
                                  "dask://host:65536", "dask://host:port", "dask://a/b:1", "tcp://host:8786",
                                  "dask-local:0", "dask-local:65", "dask-local:-1", "dask-local:1.5",
                                  "dask-local:", "MPI", "processes:2", "dask-local:2 x", "\x00", "dask-local:\u00b2",
                                  "dask-local:\u0662", "dask://\u00e9:80", "dask://h:80:81", "dask://::1:8786",
                                  "dask://[:80", "x" * 5000])
def test_bad_executor_specs_name_the_argument(spec):
    with pytest.raises(InputError, match=r"^--executor = .*must be dask://HOST:PORT"):
        executors.parse(spec)


def test_a_scheduler_that_does_not_answer_is_refused_in_one_line(monkeypatch):
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 1)
    with pytest.raises(InputError, match=r"--executor = 'dask://127\.0\.0\.1:9': no dask scheduler answered"):
        with executors.open_executor("dask://127.0.0.1:9"):
            pass


@pytest.mark.parametrize("extra,param", [(["--executor", "dask:/x"], "--executor"),
                                         (["--executor", "dask-local:2", "--jobs", "2"], "--jobs")])
def test_the_command_line_refuses_bad_executor_input_with_status_2(tmp_path, extra, param):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "sweep", "models/case2.py", "--scene", "homogeneous",
                           "--out", str(out), "--no-progress", *extra], capture_output=True, text=True,
                          cwd=os.path.join(os.path.dirname(__file__), ".."))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and param in proc.stderr, proc.stderr
    assert not out.exists()


# ------------------------------------------------------------------ lost workers, deterministically
class LosingExecutor(concurrent.futures.Executor):
    """Runs tasks in this thread; the first ``lose`` submissions of each point come back as a lost
    worker (ConnectionError), as a dask or MPI worker that died would."""

    def __init__(self, lose, key=lambda args: tuple(sorted(args[0][0][0].items()))):
        self.lose, self.submitted, self.key = lose, {}, key

    def submit(self, fn, *args, **kwargs):
        point = self.key(args)
        self.submitted[point] = self.submitted.get(point, 0) + 1
        fut = concurrent.futures.Future()
        if self.submitted[point] <= self.lose:
            fut.set_exception(ConnectionError("worker tcp://10.0.0.7:40001 closed its connection"))
        else:
            try:
                fut.set_result(fn(*args, **kwargs))
            except BaseException as exc:
                fut.set_exception(exc)
        return fut


def _small_sweep(phis=(0.0025, 0.01, 0.04)):
    return cf.Sweep(grid={"solids_fraction": list(phis)}, x="solids_fraction", name="small")


def test_a_point_whose_worker_is_lost_is_run_again_and_kept_once(tmp_path):
    base, sweep = _riser(), _small_sweep()
    pool = LosingExecutor(lose=WORKER_RETRIES)
    rows = run_sweep(base, sweep, kind="homogeneous", executor=pool, out_dir=str(tmp_path), progress=False)
    assert set(pool.submitted.values()) == {WORKER_RETRIES + 1}
    _same_rows(rows, run_sweep(base, sweep, kind="homogeneous", progress=False, batch=False))
    saved = json.load(open(tmp_path / "small.json"))
    assert saved["complete"] and saved["finished"] == 3 and not saved["running"]
    assert [r["solids_fraction"] for r in saved["rows"]] == [0.0025, 0.01, 0.04]


def test_a_point_lost_more_often_than_the_retries_fails_with_its_reason():
    base, sweep = _riser(), _small_sweep()
    with pytest.raises(RunError, match=r"3 of 3 sweep points failed; .*its worker was lost \(ConnectionError"):
        run_sweep(base, sweep, kind="homogeneous", executor=LosingExecutor(lose=WORKER_RETRIES + 1), progress=False)


def test_a_point_that_raises_by_itself_is_reported_and_not_run_again(monkeypatch):
    """An exception of the point's own (a plugin, a bug) is not a lost worker: one submission,
    reported with what it raised; the other points are kept."""
    import cohfipy.sweep as sweep_module

    original = sweep_module.run_reports

    def flaky(chunk):
        if chunk[0][0]["solids_fraction"] == 0.01:
            raise ZeroDivisionError("division by zero in a plugin")
        return original(chunk)

    monkeypatch.setattr(sweep_module, "run_reports", flaky)
    pool = LosingExecutor(lose=0)
    with pytest.raises(RunError, match=r"1 of 3 sweep points failed; first: .*raised ZeroDivisionError"):
        run_sweep(_riser(), _small_sweep(), kind="homogeneous", executor=pool, progress=False)
    assert set(pool.submitted.values()) == {1}


def test_a_point_that_fails_by_itself_is_not_run_again(monkeypatch):
    """A RunError is the point's own answer (it would fail again): submitted once, reported."""
    import cohfipy.sweep as sweep_module

    calls = []

    def failing(chunk):
        calls.append(chunk)
        raise RunError("homogeneous run 'riser' stopped at t = 0.1 s: step size too small")

    monkeypatch.setattr(sweep_module, "run_reports", failing)
    with pytest.raises(RunError, match="2 of 2 sweep points failed; first: .*step size too small"):
        run_sweep(_riser(), _small_sweep((0.01, 0.02)), kind="homogeneous", executor=LosingExecutor(lose=0),
                  progress=False)
    assert len(calls) == 2


# ------------------------------------------------------------------ a real LocalCluster
def test_a_sweep_on_a_local_cluster_equals_the_serial_sweep_point_for_point(client, tmp_path):
    base = _riser()
    sweep = cf.Sweep(grid={"cohesion.v_a_crit": [0.0034, 0.0059], "solids_fraction": [0.00225, 0.01, 0.04]},
                     x="solids_fraction", name="case2_small")
    rows = run_sweep(base, sweep, kind="homogeneous", executor=client.get_executor(pure=False),
                     out_dir=str(tmp_path), progress=False)
    serial = run_sweep(base, sweep, kind="homogeneous", progress=False, batch=False)
    _same_rows(rows, serial)
    assert [(r["cohesion.v_a_crit"], r["solids_fraction"]) for r in rows] == \
        [(v, p) for v in (0.0034, 0.0059) for p in (0.00225, 0.01, 0.04)]   # grid order, whatever finished first
    with open(tmp_path / "case2_small.csv") as f:
        assert len(f.read().strip().splitlines()) == 1 + 6


def test_a_sweep_survives_a_worker_killed_mid_sweep_with_every_point_once(client, tmp_path):
    """1-D field points of ~1-2 s each; as soon as a worker is running one, its process is killed
    (SIGKILL): the scheduler runs the lost point again, its nanny restarts the worker."""
    base = dataclasses.replace(_riser(**{"box.cells": "1,28,1", "end_time": 0.03}), perturbation=1e-4)
    sweep = cf.Sweep(grid={"solids_fraction": [0.0025, 0.005, 0.01, 0.02]}, x="solids_fraction", name="killed")
    pids = client.run(os.getpid)
    killed = []

    def kill_a_busy_worker():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                time.sleep(0.3)   # well into the point
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(busy[0])
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
    killer.start()
    rows = run_sweep(base, sweep, kind="1d", executor=client.get_executor(pure=False), out_dir=str(tmp_path),
                     progress=False)
    killer.join()
    assert killed, "no worker was seen busy"
    assert [r["solids_fraction"] for r in rows] == [0.0025, 0.005, 0.01, 0.02]
    saved = json.load(open(tmp_path / "killed.json"))
    assert saved["complete"] and saved["finished"] == 4 and not saved["failures"]
    serial = run_sweep(base, sweep, kind="1d", progress=False)
    _same_rows(rows, serial)
    client.wait_for_workers(2, timeout=60)   # the nanny brought it back for the next test


def test_the_stability_map_on_a_local_cluster_equals_the_serial_map(client, monkeypatch):
    from cohfipy import cli_stability

    monkeypatch.setattr(cli_stability, "MAP_PHI", 3)
    monkeypatch.setattr(cli_stability, "MAP_V", 2)
    sweep = cf.Sweep(grid={"cohesion.v_a_crit": [0.0034, 0.0059], "solids_fraction": [0.0025, 0.04]},
                     x="solids_fraction")
    serial = cli_stability.stability_map(_riser(), sweep, None, True)
    spread = cli_stability.stability_map(_riser(), sweep, None, True, client.get_executor(pure=False))
    assert len(spread["points"]) == 6 and len(spread["cases"]) == 4
    for a, b in zip(serial["points"] + serial["cases"], spread["points"] + spread["cases"]):
        assert a == b   # one batched integration a line in both: the same numbers
    assert np.isfinite([r["growth_rate_grid"] for r in spread["points"]]).all()


def test_a_stability_map_line_whose_worker_is_lost_is_run_again(monkeypatch):
    from cohfipy import cli_stability

    monkeypatch.setattr(cli_stability, "MAP_PHI", 3)   # so the map's line is not the cases' line
    monkeypatch.setattr(cli_stability, "MAP_V", 1)
    sweep = cf.Sweep(grid={"cohesion.v_a_crit": [0.0034], "solids_fraction": [0.0025, 0.04]}, x="solids_fraction")
    serial = cli_stability.stability_map(_riser(), sweep, None, True)
    pool = LosingExecutor(lose=WORKER_RETRIES, key=lambda args: repr(args[1]))   # a line: its points
    again = cli_stability.stability_map(_riser(), sweep, None, True, pool)
    assert set(pool.submitted.values()) == {WORKER_RETRIES + 1}
    assert again["points"] == serial["points"] and again["cases"] == serial["cases"]
    with pytest.raises(RunError, match=r"2 of 2 lines of the stability map failed; first: its worker was lost"):
        cli_stability.stability_map(_riser(), sweep, None, True,
                                    LosingExecutor(lose=WORKER_RETRIES + 1, key=lambda args: repr(args[1])))


@pytest.mark.parametrize("delay", [0.0, 0.3, 0.8])
def test_ctrl_c_while_a_local_cluster_starts_is_one_line_and_exit_130(tmp_path, delay):
    """A terminal's Ctrl-C goes to the whole process group, half-started dask workers included
    (2-3 s into the start here, they printed tracebacks, and dask's exit hook printed another):
    one line, exit 130, no process left behind. The Ctrl-C comes ``delay`` after the first worker
    process appears (earlier, while Python imports, it can land in an import lock's weakref
    callback, where CPython reports it as ignored: not this project's to mend)."""
    def default_signals():
        signal.signal(signal.SIGINT, signal.default_int_handler)

    proc = subprocess.Popen([sys.executable, "-m", "cohfipy", "sweep", "models/case2.py", "--scene", "homogeneous",
                             "--executor", "dask-local:2", "--no-progress", "--out", str(tmp_path / "out")],
                            cwd=os.path.join(os.path.dirname(__file__), ".."), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_signals)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        group = subprocess.run(["ps", "-o", "pid=", "-g", str(proc.pid)], capture_output=True, text=True).stdout
        if len(group.split()) > 1:   # the cluster has started spawning
            break
        time.sleep(0.05)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cohfipy: interrupted;"), err
    # the workers leave with the run (within dask's close timeout); a zombie awaiting its reaper is gone
    deadline, left = time.monotonic() + 20.0, None
    while time.monotonic() < deadline:
        ps = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(proc.pid)], capture_output=True, text=True).stdout
        left = [line.split()[0] for line in ps.splitlines() if not line.split()[1].startswith("Z")]
        if not left:
            break
        time.sleep(0.5)
    assert left == [], f"processes left in the run's group: {left}"
