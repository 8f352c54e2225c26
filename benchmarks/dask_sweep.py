"""A Case II field sweep on a dask LocalCluster of 1 and of 2 workers, as the processes a user starts.

    python benchmarks/dask_sweep.py [--repeats 1] [--end-time 0.25] [--quick]

Each timing is ``cohfipy sweep models/case2.py --scene 1d --set end_time=T --executor dask-local:N``
as a process (start-up, the cluster's start and its workers' imports included), the 1- and
2-worker runs interleaved round by round so that a load on this shared machine hits both alike.
The 14 points (v_a,crit = 0.34 and 0.59 cm/s x 7 solids fractions) are 1-D columns of 112 cells.
Writes benchmarks/results/dask_sweep.json: the times, the speed-up, and whether both sweeps gave
the same numbers. The issue's target: the 2-worker sweep >= 1.8x faster than the 1-worker one.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _common import machine, parse, parser, run_main, time_commands  # noqa: E402

CASE2 = os.path.join(ROOT, "models", "case2.py")
QUANTITIES = ("agglomerate_fraction", "entrainment_rate", "theta")


def main(argv=None):
    ap = parser(__doc__, repeats=1)
    ap.add_argument("--end-time", type=float, default=0.25, help="simulated time of each column [s]")
    ap.add_argument("--quick", action="store_true", help="columns of 0.02 s")
    args = parse(ap, argv)
    end_time = 0.02 if args.quick else args.end_time
    with tempfile.TemporaryDirectory() as tmp:
        commands = {f"{n}_workers": [sys.executable, "-m", "cohfipy", "sweep", CASE2, "--scene", "1d",
                                     "--set", f"end_time={end_time}", "--no-progress",
                                     "--executor", f"dask-local:{n}", "--out", os.path.join(tmp, str(n))]
                    for n in (1, 2)}
        times = time_commands(commands, args.repeats, cwd=ROOT)
        rows = {n: json.load(open(os.path.join(tmp, str(n), "case2.json")))["rows"] for n in (1, 2)}
    same = all(a[q] == b[q] for a, b in zip(rows[1], rows[2]) for q in QUANTITIES) and len(rows[1]) == 14
    speedup = times["1_workers"]["median"] / times["2_workers"]["median"]
    result = {"machine": machine(), "end_time": end_time, "points": len(rows[2]), "times": times,
              "speedup": speedup, "target": 1.8, "same_numbers": same}
    name = "dask_sweep_quick.json" if args.quick else "dask_sweep.json"
    with open(os.path.join(args.out, name), "w") as f:
        json.dump(result, f, indent=1)
    print(f"1 worker {times['1_workers']['median']:.1f} s, 2 workers {times['2_workers']['median']:.1f} s: "
          f"{speedup:.2f}x (target >= 1.8x); the same numbers: {same}")
    return 0 if all(t["returncode"] == 0 for t in times.values()) else 1


if __name__ == "__main__":
    sys.exit(run_main(main))
