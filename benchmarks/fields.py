"""Speed of the field scenes as a user meets it: the CLI as a process, per step and per simulated
second, against the cell count, and FiPy's straightforward version of the same model.

    python benchmarks/fields.py [--end-time 0.005] [--full]

Every configuration runs ``cohfipy run models/riser.py --scene KIND --set box.cells=...`` as a
process at a fixed time step for the same simulated time (so every grid takes the same steps
through the same start-up transient, and the baseline is at equal accuracy), records its wall time
(start-up included), the solver's own wall time and step count from the JSON, and its peak memory.
Side by side on the smaller grids the same runs use ``numerics.assembly=fipy``: every balance
declared as FiPy terms, rebuilt every sweep and solved by FiPy's default solver. ``--full`` adds
the paper's 2-s runs in 1-D and 2-D (minutes).
Writes benchmarks/results/fields.json and fields.png.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _common import WRAPPER, machine, run_main  # noqa: E402

RISER = os.path.join(ROOT, "models", "riser.py")
CONFIGS = [("1d", "1,112,1"), ("2d", "25,112,1"), ("3d", "12,56,12"), ("3d", "25,112,25")]
BASELINE = {("1d", "1,112,1"), ("2d", "25,112,1")}
# a step FiPy's baseline and the fast path both take unchanged (the CFL limit is ~2.4e-4 s)
FIXED = ["numerics.dt_initial=1e-4", "numerics.dt_max=1e-4", "numerics.dt_min=2.5e-5", "numerics.cfl=10",
         "numerics.frames=1"]


def run(kind, cells, end_time, extra=(), tree=None):
    """One configuration as a process; ``tree``: another checkout of cohfipy to run instead (its
    package and its models/riser.py), for a like-for-like comparison."""
    env = dict(os.environ, PYTHONPATH=tree) if tree else None
    riser = os.path.join(tree, "models", "riser.py") if tree else RISER
    with tempfile.TemporaryDirectory() as tmp:
        result, info = os.path.join(tmp, "result.json"), os.path.join(tmp, "info.json")
        argv = ["run", riser, "--scene", kind, "--set", f"box.cells={cells}", "--set", f"end_time={end_time}",
                "--json", result, "--no-progress"]
        for s in [*FIXED, *extra]:
            argv += ["--set", s]
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", WRAPPER, info, *argv], capture_output=True, text=True, env=env)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"{kind} {cells}: {proc.stderr.strip()}")
        meta = json.load(open(info))
        if meta["code"] != 0:
            raise SystemExit(f"{kind} {cells} {' '.join(extra)}: cohfipy exited with {meta['code']}: "
                             f"{proc.stderr.strip()}")
        doc = json.load(open(result))
        mem = meta["maxrss_kb"] / 1024.0
    return dict(kind=kind, cells=cells, n=cells_of(kind, cells), end_time=end_time, process_wall_s=wall,
                solver_wall_s=doc["wall_time"], steps=doc["steps"],
                per_step_s=doc["wall_time"] / doc["steps"], per_simulated_second_s=doc["wall_time"] / end_time,
                sweeps=doc["stats"]["sweeps"], peak_memory_mb=mem,
                agglomerate_fraction=(doc["series"]["agglomerate_fraction"][-1] if "series" in doc
                                      else doc["agglomerate_fraction"]),
                theta=doc["theta"], entrainment_rate=doc["entrainment_rate"])


def cells_of(kind, cells):
    c = [int(v) for v in cells.split(",")]
    return c[1] if kind == "1d" else c[0] * c[1] if kind == "2d" else c[0] * c[1] * c[2]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--end-time", type=float, default=0.005, help="simulated time of each timed run [s]")
    ap.add_argument("--baseline-end-time", type=float, default=0.005, help="... of each FiPy baseline run [s]")
    ap.add_argument("--full", action="store_true", help="also the paper's 2-s runs in 1-D and 2-D")
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    ap.add_argument("--against", metavar="TREE", default=None,
                    help="only compare this checkout with another one (a git worktree of an earlier commit), "
                         "like for like: the 1-D and 2-D grids run alternately, --repeats times each")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    if args.against:
        return against(args)
    rows = []
    for kind, cells in CONFIGS:
        row = run(kind, cells, args.end_time)
        rows.append(row)
        print(f"{kind} {cells:>10}: {row['per_step_s'] * 1e3:8.1f} ms/step, {row['steps']} steps, "
              f"{row['peak_memory_mb']:.0f} MB, process {row['process_wall_s']:.1f} s", flush=True)
    baseline = []
    for kind, cells in CONFIGS:
        if (kind, cells) not in BASELINE:
            continue
        fast = run(kind, cells, args.baseline_end_time)
        slow = run(kind, cells, args.baseline_end_time, extra=["numerics.assembly=fipy"])
        pair = dict(kind=kind, cells=cells, n=cells_of(kind, cells), fast=fast, fipy=slow,
                    speedup_per_step=slow["per_step_s"] / fast["per_step_s"],
                    speedup_process=slow["process_wall_s"] / fast["process_wall_s"],
                    difference={k: abs(slow[k] - fast[k]) / abs(fast[k]) for k in ("agglomerate_fraction", "theta",
                                                                                   "entrainment_rate")})
        baseline.append(pair)
        print(f"baseline {kind} {cells}: FiPy {slow['per_step_s'] * 1e3:.0f} ms/step vs {fast['per_step_s'] * 1e3:.1f} "
              f"ms/step: {pair['speedup_per_step']:.1f}x; results differ by {max(pair['difference'].values()):.1e}",
              flush=True)
    n = np.array([r["n"] for r in rows], dtype=float)
    per_step = np.array([r["per_step_s"] for r in rows])
    per_sweep = np.array([r["solver_wall_s"] / r["sweeps"] for r in rows])
    # fitted from 2-D up (the 1-D column's 112 cells are bound by per-call overhead)
    exponent = float(np.polyfit(np.log(n[1:]), np.log(per_step[1:]), 1)[0])
    exponent_sweep = float(np.polyfit(np.log(n[1:]), np.log(per_sweep[1:]), 1)[0])
    full = []
    if args.full:
        for kind, cells in (("1d", "1,112,1"), ("2d", "25,112,1")):
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                proc = subprocess.run([sys.executable, "-m", "cohfipy.cli", "run", RISER, "--scene", kind,
                                       "--set", f"box.cells={cells}", "--json", os.path.join(tmp, "r.json"),
                                       "--no-progress"], capture_output=True, text=True)
                wall = time.perf_counter() - start
                doc = json.load(open(os.path.join(tmp, "r.json"))) if proc.returncode == 0 else {}
            full.append(dict(kind=kind, cells=cells, wall_s=wall, returncode=proc.returncode,
                             steps=doc.get("steps"), agglomerate_fraction=doc.get("agglomerate_fraction")))
            print(f"paper's 2-s run {kind} {cells}: {wall:.0f} s", flush=True)
    result = dict(machine=machine(), end_time=args.end_time, fixed_step=FIXED, runs=rows, baseline=baseline,
                  exponent_per_step_vs_cells=exponent, exponent_per_sweep_vs_cells=exponent_sweep,
                  target_exponent=1.15, full_runs=full,
                  targets={"speedup": 5.0, "1d_2s_run_s": 120.0, "2d_2s_run_s": 900.0})
    with open(os.path.join(args.out, "fields.json"), "w") as fh:
        json.dump(result, fh, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110, layout="constrained")
    ax.loglog(n, per_step * 1e3, "o-", label=f"cohfipy (fast assembly); slope {exponent:.2f} from 2-D up")
    for r in rows:
        ax.annotate(f"{r['kind']} {r['cells']}", (r["n"], r["per_step_s"] * 1e3), fontsize=7,
                    textcoords="offset points", xytext=(4, -10))
    if baseline:
        ax.loglog([b["n"] for b in baseline], [b["fipy"]["per_step_s"] * 1e3 for b in baseline], "s--", color="tab:red",
                  label="FiPy terms rebuilt every sweep, FiPy's default solver")
    ref = per_step[1] * 1e3 * (n / n[1]) ** 1.15
    ax.loglog(n, ref, ":", color="gray", label="cells^1.15 (target)")
    ax.set_xlabel("cells [-]")
    ax.set_ylabel("wall time per time step [ms]")
    ax.set_title(f"field scenes, fixed dt = 1e-4 s, {args.end_time:g} s simulated per run", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(os.path.join(args.out, "fields.png"))
    print(f"per-step cost ~ cells^{exponent:.2f}, per sweep ~ cells^{exponent_sweep:.2f}; "
          f"results in {args.out}/fields.json")
    return 0


def against(args):
    """This checkout against ``args.against``, per step, alternately (the machine is shared: a
    ratio of runs side by side in one run is what can be trusted); writes fields_against.json."""
    def commit(tree):
        out = subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        return out.stdout.strip() or "?"

    pairs = []
    for kind, cells in CONFIGS[:2]:
        here, there = [], []
        for _ in range(args.repeats):
            here.append(run(kind, cells, args.end_time))
            there.append(run(kind, cells, args.end_time, tree=os.path.abspath(args.against)))
        a = float(np.median([r["per_step_s"] for r in here]))
        b = float(np.median([r["per_step_s"] for r in there]))
        same = all(r["steps"] == there[0]["steps"] and r["sweeps"] == there[0]["sweeps"] for r in here)
        pairs.append(dict(kind=kind, cells=cells, per_step_s=a, other_per_step_s=b, ratio=a / b,
                          same_steps_and_sweeps=same, runs=here, other_runs=there))
        print(f"{kind} {cells}: {a * 1e3:.1f} ms/step here, {b * 1e3:.1f} ms/step there: {a / b:.3f}x"
              f"{'' if same else ' (steps or sweeps differ)'}", flush=True)
    with open(os.path.join(args.out, "fields_against.json"), "w") as fh:
        json.dump(dict(machine=machine(), end_time=args.end_time, fixed_step=FIXED, here=commit(ROOT),
                       there=commit(args.against), pairs=pairs), fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
