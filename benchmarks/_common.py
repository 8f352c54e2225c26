"""What every benchmark shares: timing (median of repeats), timing whole commands as processes
side by side, and a description of the machine for the JSON."""
from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time

#: ``python -c WRAPPER INFO.json ARGS...``: the cohfipy CLI in a fresh interpreter, writing its exit
#: code, its own peak memory [kB] and CPU time [s] to INFO.json (benchmarks/fields.py,
#: benchmarks/structured.py): the CPU time is the cost a run would have alone, whatever else shares
#: the cores with it (the wall time is what the user waits, load included)
WRAPPER = """
import json, resource, sys
from cohfipy.cli import main
code = main(sys.argv[2:])
use = resource.getrusage(resource.RUSAGE_SELF)
json.dump({"code": code, "maxrss_kb": use.ru_maxrss, "cpu_s": use.ru_utime + use.ru_stime}, open(sys.argv[1], "w"))
"""


def median_time(fun, repeats):
    """Median wall time of fun() over ``repeats`` calls [s], and the last return value."""
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fun()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def time_commands(commands: dict, repeats: int, *, cwd=None) -> dict:
    """Wall time of each command run as a process, start-up included, interleaved round by round
    (so a load on this shared machine hits every command alike). Returns {name: {median, min,
    max, runs, returncode}} [s]."""
    times = {name: [] for name in commands}
    codes = {}
    for _ in range(repeats):
        for name, argv in commands.items():
            start = time.perf_counter()
            proc = subprocess.run(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times[name].append(time.perf_counter() - start)
            codes[name] = proc.returncode
    return {name: {"median": statistics.median(t), "min": min(t), "max": max(t), "runs": t,
                   "returncode": codes[name]} for name, t in times.items()}


def commit() -> str:
    """The checked-out commit of the code a benchmark runs (short hash; "unknown" outside git):
    results record it, so a later change can tell which runs came before it."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        out = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine() -> dict:
    import numpy
    import scipy

    return {"python": sys.version.split()[0], "numpy": numpy.__version__, "scipy": scipy.__version__,
            "cpus": os.cpu_count(), "platform": platform.platform()}


def parser(doc: str, *, repeats=None):
    """The argument parser every benchmark starts from: its docstring's first line, ``--out``
    (the results folder) and, when it repeats timings, ``--repeats``."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    if repeats is not None:
        ap.add_argument("--repeats", type=int, default=repeats)
    ap.add_argument("--out", default=RESULTS)
    return ap


RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def doc_path(out: str, name: str) -> str:
    """Where a benchmark writes its generated page ``name``: docs/ for the committed results
    folder, beside the JSON for any other --out (a trial run leaves the tree as it was)."""
    if os.path.abspath(out) == RESULTS:
        return os.path.join(os.path.dirname(os.path.dirname(RESULTS)), "docs", name)
    return os.path.join(out, name)


def parse(ap, argv):
    """Parsed arguments, with the results folder made."""
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    return args


def run_main(main):
    """Run a benchmark's main as a command: Ctrl-C (or SIGTERM where the benchmark turns it into
    one) ends it with one line and exit status 130, keeping what it wrote before, not a traceback."""
    try:
        return main()
    except KeyboardInterrupt:
        print("interrupted: the results written before are kept", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 141
