"""Speed of the stability analysis as a user meets it.

    python benchmarks/stability.py [--repeats 5]

* one wavevector: the generalised eigenproblem by QZ (``Linearization.eigen``) and per k in the
  batched spectra of a scene's 727 admissible modes (``Linearization.spectra``), in-process;
* ``--scene auto`` against ``--scene homogeneous``: ``cohfipy run models/riser.py`` (phi = 0.01,
  where the drag jump makes auto analyse both branches) and at phi = 0.00225 (one branch), as
  processes interleaved round by round; the ratio is what the decision adds;
* the stability map: ``cohfipy stability models/case2.py`` as a process (13 x 6 map points and the
  14 cases, each scanned on the grid and in the continuum).

Targets (issue): one wavevector <= 10 ms, the map <= 60 s, auto adds <= 5 % to a homogeneous run.
Writes benchmarks/results/stability.json and stability.png.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _common import machine, median_time, parse, parser, run_main, time_commands  # noqa: E402

RISER = os.path.join(ROOT, "models", "riser.py")
CASE2 = os.path.join(ROOT, "models", "case2.py")


def per_wavevector(repeats) -> dict:
    import cohfipy as cf
    from cohfipy.stability import Linearization
    from cohfipy.stability.modes import FAMILIES, indices, spacing, wavevectors

    scene = cf.Scene(solids_fraction=0.04)
    lin = Linearization(scene)
    box = scene.box
    ks = np.concatenate([wavevectors(box, indices(box.cells, f)) for f in FAMILIES])
    h = spacing(box)
    qz, _ = median_time(lambda: [lin.eigen(k, h) for k in ks[:50]], repeats)
    batch, _ = median_time(lambda: lin.spectra(ks, h), repeats)
    build, _ = median_time(lambda: Linearization(scene, lin.base), repeats)
    return {"modes": len(ks), "qz_per_k_ms": 1e3 * qz / 50, "batched_per_k_ms": 1e3 * batch / len(ks),
            "batched_all_modes_ms": 1e3 * batch, "linearisation_ms": 1e3 * build}


def main(argv=None):
    args = parse(parser(__doc__, repeats=5), argv)
    one = per_wavevector(args.repeats)
    print(f"one wavevector: QZ {one['qz_per_k_ms']:.2f} ms, batched {one['batched_per_k_ms']:.3f} ms "
          f"({one['modes']} modes in {one['batched_all_modes_ms']:.0f} ms)", flush=True)
    exe = [sys.executable, "-m", "cohfipy.cli"]
    low = ["--set", "solids_fraction=0.00225"]
    runs = time_commands({
        "homogeneous_riser": exe + ["run", RISER, "--scene", "homogeneous", "--json", os.devnull],
        "auto_riser": exe + ["run", RISER, "--scene", "auto", "--json", os.devnull],
        "homogeneous_0.00225": exe + ["run", RISER, "--scene", "homogeneous", "--json", os.devnull] + low,
        "auto_0.00225": exe + ["run", RISER, "--scene", "auto", "--json", os.devnull] + low,
    }, args.repeats, cwd=ROOT)
    for name, r in runs.items():
        print(f"{name}: {r['median']:.3f} s (exit {r['returncode']})", flush=True)
    added = {"riser (phi = 0.01, two branches)": runs["auto_riser"]["median"] / runs["homogeneous_riser"]["median"] - 1,
             "phi = 0.00225 (one branch)": runs["auto_0.00225"]["median"] / runs["homogeneous_0.00225"]["median"] - 1}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        mapped = time_commands({"map": exe + ["stability", CASE2, "--out", tmp, "--json", os.devnull]}, 1, cwd=ROOT)
        map_wall = time.perf_counter() - start
    print(f"stability map of case2: {mapped['map']['median']:.1f} s (exit {mapped['map']['returncode']})", flush=True)
    result = {"machine": machine(), "repeats": args.repeats, "one_wavevector": one, "commands": runs,
              "auto_adds_fraction": added, "map": mapped["map"], "map_wall_s": map_wall,
              "targets": {"one_wavevector_ms": 10.0, "map_s": 60.0, "auto_adds_fraction": 0.05}}
    with open(os.path.join(args.out, "stability.json"), "w") as fh:
        json.dump(result, fh, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110, layout="constrained")
    names = list(runs)
    ax.barh(names, [runs[n]["median"] for n in names], color=["tab:gray", "tab:blue"] * 2)
    for i, n in enumerate(names):
        ax.text(runs[n]["median"], i, f" {runs[n]['median']:.2f} s", va="center", fontsize=7)
    ax.set_xlabel("wall time as a process [s] (median)")
    ax.set_title(f"--scene auto adds {100 * added['riser (phi = 0.01, two branches)']:.0f} % (riser) and "
                 f"{100 * added['phi = 0.00225 (one branch)']:.0f} % (phi = 0.00225); map of case2 "
                 f"{mapped['map']['median']:.0f} s", fontsize=8)
    fig.savefig(os.path.join(args.out, "stability.png"))
    print(f"results in {args.out}/stability.json")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
