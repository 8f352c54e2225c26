"""Executors for work beyond one process: sweeps and stability maps on dask.distributed or MPI.

``--executor`` takes one of

- ``dask://HOST:PORT``: a running dask.distributed scheduler (``dask scheduler`` on one machine,
  ``dask worker HOST:PORT`` on each of the others; docs/distributed.md);
- ``dask-local:N``: a dask LocalCluster of N single-threaded worker processes on this machine,
  started for the run and closed after it;
- ``mpi``: mpi4py.futures' MPIPoolExecutor (under ``mpiexec -n N python -m mpi4py.futures``).

Each is used as a ``concurrent.futures.Executor`` (dask's ``Client.get_executor()``), so the
sweep's loop is the one any executor (e.g. a ``ProcessPoolExecutor``) gets from Python.
"""
from __future__ import annotations

import contextlib
import logging
import os
import re
from concurrent.futures import as_completed

from .errors import InputError, RunError

_HOST = re.compile(r"[A-Za-z0-9]([A-Za-z0-9.-]{0,251}[A-Za-z0-9])?")   # a host name or an IPv4 address
_NUMBER = re.compile(r"[0-9]{1,5}")                                     # ASCII digits only

#: seconds to wait for a dask scheduler to answer before the address is refused
CONNECT_TIMEOUT = 10
MAX_LOCAL_WORKERS = 64
FORMS = "dask://HOST:PORT, dask-local:N (1 <= N <= 64) or mpi"


def parse(spec: str) -> tuple:
    """``spec`` -> (kind, argument): ("dask", "tcp://HOST:PORT"), ("dask-local", N) or ("mpi", None);
    InputError naming --executor for anything else."""
    text = str(spec).strip()
    if text.startswith("dask://"):
        host, sep, port = text[len("dask://"):].rpartition(":")
        if sep and _HOST.fullmatch(host) and _NUMBER.fullmatch(port) and 0 < int(port) < 65536:
            return "dask", f"tcp://{host}:{int(port)}"
    elif text.startswith("dask-local:"):
        n = text[len("dask-local:"):]
        if _NUMBER.fullmatch(n) and 1 <= int(n) <= MAX_LOCAL_WORKERS:
            return "dask-local", int(n)
    elif text == "mpi":
        return "mpi", None
    shown = spec if len(str(spec)) <= 80 else f"{str(spec)[:77]}..."
    raise InputError("--executor", shown, f"must be {FORMS}")


def check(spec: str) -> tuple:
    """Parse ``spec`` and check that what it needs is installed (InputError, before any work)."""
    kind, arg = parse(spec)
    try:
        if kind == "mpi":
            import mpi4py.futures  # noqa: F401
        else:
            import distributed  # noqa: F401
    except ImportError:
        need = "mpi4py (pip install mpi4py, with an MPI library)" if kind == "mpi" else \
            "dask.distributed (pip install -e '.[distributed]')"
        raise InputError("--executor", spec, f"needs {need}, which is not installed") from None
    return kind, arg


@contextlib.contextmanager
def open_executor(spec: str):
    """The executor ``spec`` names, for the length of the with-block (a LocalCluster it started is
    closed after it). A scheduler that does not answer is refused in one line (InputError)."""
    kind, arg = check(spec)
    if kind == "mpi":
        from mpi4py.futures import MPIPoolExecutor

        with MPIPoolExecutor() as pool:
            yield pool
        return
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if kind == "dask-local":
            # one thread a worker: the solvers are numpy-bound, and threads would share one GIL; the
            # dashboard on a free port (None still takes 8787, and warns when another cluster has it)
            with _workers_start_quietly():
                cluster = stack.enter_context(LocalCluster(n_workers=arg, threads_per_worker=1, processes=True,
                                                           dashboard_address=":0", silence_logs=logging.ERROR))
            address = cluster.scheduler_address
        else:
            address = arg
        try:
            client = stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT))
        except (OSError, ValueError) as exc:   # nothing answers (a TimeoutError), or an address it cannot use
            raise InputError("--executor", spec, f"no dask scheduler answered at {address} within "
                                                 f"{CONNECT_TIMEOUT} s ({type(exc).__name__}); start one "
                                                 "with 'dask scheduler'") from None
        if kind == "dask-local":
            client.register_plugin(_ignore_sigint_plugin())
        yield client.get_executor(pure=False)


@contextlib.contextmanager
def _workers_start_quietly():
    """Standard error (file descriptor 2) on /dev/null while a LocalCluster starts its worker
    processes, which inherit it: a Ctrl-C to the terminal's process group in those 2-3 s reaches
    the half-started workers too, and each printed its KeyboardInterrupt traceback. This process
    gets the Ctrl-C as at any other time, and says so in its one line once standard error is back.
    The workers' own logs are silenced anyway (silence_logs); what a task raises comes back through
    its future."""
    import sys

    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):   # no usable fd 2 (an embedding host): nothing to redirect
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _ignore_sigint_plugin():
    """A worker plugin: the workers of a LocalCluster share the terminal's process group, so Ctrl-C
    reaches them too; they leave it to the sweep's process, which stops the cluster and keeps the
    finished points (as the local pool's workers do). Registered plugins also set up workers that
    a nanny restarts."""
    from distributed import WorkerPlugin

    class IgnoreSigint(WorkerPlugin):
        name = "cohfipy-ignore-sigint"

        def setup(self, worker):
            import signal
            import threading

            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreSigint()


__all__ = ["CONNECT_TIMEOUT", "FORMS", "check", "open_executor", "parse"]


#: times a task whose worker was lost (a failure of the worker, not of the task) is submitted
#: again before it counts as failed
WORKER_RETRIES = 2


def lost_worker_errors() -> tuple:
    """The exceptions that mean a worker, not the task, failed: a broken pool, a closed connection,
    and dask's KilledWorker / CommClosedError where dask is installed."""
    from concurrent.futures import BrokenExecutor

    kinds = [BrokenExecutor, ConnectionError, EOFError]
    try:
        from distributed import KilledWorker
        from distributed.comm.core import CommClosedError

        kinds += [KilledWorker, CommClosedError]
    except ImportError:
        pass
    return tuple(kinds)


def run_all(executor, submit, n, done, failed):
    """Tasks 0..n-1 on ``executor``: ``submit(i)`` returns task i's future; ``done(i, result)`` is
    called as each returns (in the order they finish) and ``failed(i, why)`` for one that failed.
    A task whose worker was lost is submitted again, up to WORKER_RETRIES times; one that raised
    by itself (a RunError, a plugin's exception) is not, as it would raise again. Ctrl-C cancels
    what is pending and shuts the executor down without waiting."""
    lost_kinds = lost_worker_errors()
    attempts, pending = {}, {}

    def again(i):
        attempts[i] = attempts.get(i, 0) + 1
        pending[submit(i)] = i

    try:
        for i in range(n):
            again(i)
        while pending:
            fut = next(as_completed(pending))
            i = pending.pop(fut)
            try:
                result = fut.result()
            except RunError as exc:   # the task's own failure: running it again gives the same
                failed(i, str(exc))
                continue
            except lost_kinds as exc:   # the worker, not the task
                why = f"its worker was lost ({type(exc).__name__}: {exc})"
                if attempts[i] > WORKER_RETRIES:
                    failed(i, f"{why}, {attempts[i]} times")
                    continue
                try:
                    again(i)
                except Exception:   # noqa: BLE001 - an executor that cannot take work any more
                    failed(i, why)
                continue
            except Exception as exc:   # noqa: BLE001 - raised by the task itself (a plugin, a bug)
                failed(i, f"raised {type(exc).__name__}: {exc}")
                continue
            done(i, result)   # outside the handlers: its own errors are not the task's
    except KeyboardInterrupt:
        for fut in pending:   # not every executor's shutdown takes cancel_futures (dask's does not)
            fut.cancel()
        executor.shutdown(wait=False)
        raise
