"""The vanishing-phase treatments compared on a structured 2-D plane, like for like.

    python benchmarks/vanishing.py --from CHECKPOINT [--window 0.03]

CHECKPOINT: a checkpoint of the seeded 2-D plane at phi = 0.01 once it is structured and its
doublets have all but vanished from the dilute cells (``python benchmarks/structured.py --only
2d_phi0.01_va0.34 --keep DIR`` leaves DIR/2d_phi0.01_va0.34/riser_checkpoint.npz). From that same
state each treatment of numerics.vanishing (drag, neighbour, none) runs the same window, each in its
own process, and the JSON (benchmarks/results/vanishing.json) records what each costs (steps,
sweeps, retries, the step size, the wall time) and what it does to the physics (the largest doublet
slip where the doublets are below the residual fraction and where they are not, the drift of the
particle volume and of the mixture momentum, f_agg and J_s at the end).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _common import commit, machine, parse, parser, run_main  # noqa: E402

RULES = ("drag", "neighbour", "none")
SETS = ["solids_fraction=0.01", "cohesion.v_a_crit=0.0034", "numerics.frames=1"]


def one(rule: str, checkpoint: str, window: float) -> dict:
    """Run ``rule`` from the checkpoint's state for ``window`` seconds (in this process)."""
    import warnings

    warnings.simplefilter("ignore")
    import cohfipy as cf
    from cohfipy.fields import run as field_run
    from cohfipy.fields.grid import Grid
    from cohfipy.fields.state import FieldState

    with np.load(checkpoint) as data:
        arrays = {k[len("state."):]: data[k] for k in data.files if k.startswith("state.")}
    scene = cf.load_model(os.path.join(ROOT, "models", "riser.py")).scene
    t0 = float(arrays["t"])
    scene = cf.apply_settings(scene, [*SETS, f"end_time={t0 + window!r}", f"numerics.vanishing={rule}"])
    grid = Grid.of(scene.box, "2d")
    start = FieldState.from_arrays(grid, arrays)
    from cohfipy.physics import Physics

    v_1 = Physics(scene).v_1
    counts = dict(steps=0, sweeps=0, failed_sweeps=0, retries=0)
    slips = dict(below=0.0, above=0.0)
    residual = scene.numerics.residual_fraction

    def on_step(st, stats):
        counts["steps"] += 1
        counts["sweeps"] += stats.sweeps
        counts["failed_sweeps"] += stats.failed_sweeps
        counts["retries"] += stats.retries
        phi_2 = st.fractions(v_1)[1]
        slip = np.sqrt(sum((st.u[1][c] - st.u[2][c]) ** 2 for c in range(grid.dim)))
        below = phi_2 < residual
        if below.any():
            slips["below"] = max(slips["below"], float(np.max(slip[below])))
        if (~below).any():
            slips["above"] = max(slips["above"], float(np.max(slip[~below])))

    clock = time.perf_counter()
    res = field_run.run(scene, "2d", initial=start, on_step=on_step)
    wall = time.perf_counter() - clock
    series = res.series
    volume = np.asarray(series["particle_volume"])
    momentum = np.asarray(series["mixture_momentum"])
    return dict(rule=rule, t_start=t0, window=window, wall_time=wall, **counts,
                dt_median=res.report["time_step"]["dt_median"],
                retry_reasons=res.report["time_step"]["retry_reasons"][:5],
                max_doublet_slip_below_residual=slips["below"], max_doublet_slip_elsewhere=slips["above"],
                particle_volume_drift=float(np.max(np.abs(volume - volume[0])) / volume[0]),
                mixture_momentum_max=float(np.max(np.abs(momentum))),
                agglomerate_fraction_end=float(series["agglomerate_fraction"][-1]),
                entrainment_rate_end=float(series["entrainment_rate"][-1]),
                cells_below_residual_end=int(np.sum(res.state.fractions(v_1)[1] < residual)))


def main(argv=None) -> int:
    ap = parser(__doc__)
    ap.add_argument("--from", dest="checkpoint", required=False, help="checkpoint of the structured 2-D plane")
    ap.add_argument("--window", type=float, default=0.03, help="simulated seconds per treatment [s]")
    ap.add_argument("--one", choices=RULES, help=argparse_hidden())
    args = parse(ap, argv)
    if args.one:
        print(json.dumps(one(args.one, args.checkpoint, args.window)))
        return 0
    if not args.checkpoint or not os.path.exists(args.checkpoint):
        raise SystemExit("--from CHECKPOINT: a checkpoint of the structured 2-D plane (see the docstring)")
    runs = []
    for rule in RULES:
        print(f"{rule} ...", flush=True)
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--from", args.checkpoint,
                               "--window", str(args.window), "--one", rule, "--out", args.out],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            runs.append(dict(rule=rule, failed=(proc.stderr.strip().splitlines() or ["?"])[-1]))
        else:
            runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print("  ", {k: v for k, v in runs[-1].items() if k != "retry_reasons"}, flush=True)
    path = os.path.join(args.out, "vanishing.json")
    with open(path + ".tmp", "w") as f:
        json.dump({"machine": machine(), "commit": commit(), "checkpoint": os.path.basename(args.checkpoint),
                   "runs": runs}, f, indent=1)
    os.replace(path + ".tmp", path)
    return 0


def argparse_hidden():
    import argparse

    return argparse.SUPPRESS


if __name__ == "__main__":
    sys.exit(run_main(main))
