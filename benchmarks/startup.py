"""What a user waits for at the command line: each command timed as a whole process.

    python benchmarks/startup.py [--repeats 9]

Side by side in one run, interleaved round by round (the machine is shared and noisy: read the
ratios), against the floor ``python -c "import numpy, scipy"``:
* ``cohfipy run models/riser.py --scene homogeneous``: the main job's uniform state, end to end
  (target <= 1.5 s); ``--scene auto`` at phi = 0.00225, where it decides for the homogeneous
  scene, against ``--scene homogeneous`` there: what auto's decision adds (target <= 5 %);
* ``cohfipy run models/riser.py --set particles.d=-1``: bad input refused (target <= 1 s);
* ``cohfipy --version`` and ``cohfipy closures``;
* ``cohfipy run models/case1_hamaker.py --scene homogeneous``: a Hamaker-given cohesion (the
  collision model runs once).
Writes benchmarks/results/startup.json and startup.png.
"""
from __future__ import annotations

import json
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _common import machine, parse, parser, run_main, time_commands  # noqa: E402

TARGETS = {"run riser": 1.5, "bad --set": 1.0}


def commands() -> dict:
    exe = shutil.which("cohfipy")
    cli = [exe] if exe else [sys.executable, "-m", "cohfipy.cli"]
    riser = os.path.join(ROOT, "models", "riser.py")
    return {
        "floor: import numpy, scipy": [sys.executable, "-c", "import numpy, scipy"],
        "cohfipy --version": cli + ["--version"],
        "bad --set": cli + ["run", riser, "--set", "particles.d=-1"],
        "cohfipy closures": cli + ["closures"],
        "run riser": cli + ["run", riser, "--scene", "homogeneous"],
        "phi 0.00225 homogeneous": cli + ["run", riser, "--scene", "homogeneous", "--set", "solids_fraction=0.00225"],
        "phi 0.00225 auto": cli + ["run", riser, "--scene", "auto", "--set", "solids_fraction=0.00225"],
        "run case1_hamaker": cli + ["run", os.path.join(ROOT, "models", "case1_hamaker.py"), "--scene", "homogeneous"],
    }


def main(argv=None):
    args = parse(parser(__doc__, repeats=9), argv)
    timings = time_commands(commands(), args.repeats, cwd=ROOT)
    floor = timings["floor: import numpy, scipy"]["median"]
    for name, t in timings.items():
        t["ratio_to_floor"] = t["median"] / floor
        if name in TARGETS:
            t["target"] = TARGETS[name]
            t["meets_target"] = t["median"] <= TARGETS[name]
    expected = {"bad --set": 2}
    bad = {n: t["returncode"] for n, t in timings.items() if t["returncode"] != expected.get(n, 0)}
    auto = timings["phi 0.00225 auto"]["median"] / timings["phi 0.00225 homogeneous"]["median"] - 1.0
    result = {"machine": machine(), "repeats": args.repeats, "timings": timings, "unexpected_exit": bad,
              "auto_overhead": auto, "auto_overhead_target": 0.05}
    with open(os.path.join(args.out, "startup.json"), "w") as fh:
        json.dump(result, fh, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(timings)
    fig, ax = plt.subplots(figsize=(7.0, 3.4), dpi=110, layout="constrained")
    med = [timings[n]["median"] for n in names]
    ax.barh(names, med, xerr=[[m - timings[n]["min"] for m, n in zip(med, names)],
                              [timings[n]["max"] - m for m, n in zip(med, names)]], color="tab:blue", alpha=0.8)
    for i, n in enumerate(names):
        ax.text(med[i], i, f"  {med[i]:.2f} s ({timings[n]['ratio_to_floor']:.1f}x)", va="center", fontsize=8)
        if n in TARGETS:
            ax.plot([TARGETS[n]] * 2, [i - 0.4, i + 0.4], "r-", lw=2)
    ax.invert_yaxis()
    ax.set_xlabel("wall time as a process [s] (median, min-max; red: target)")
    ax.set_title(f"cohfipy start-up against the numpy+scipy import floor ({args.repeats} rounds)", fontsize=9)
    ax.set_xlim(0, max(max(med), 1.6) * 1.35)
    fig.savefig(os.path.join(args.out, "startup.png"))
    for n in names:
        t = timings[n]
        print(f"{n:<28} {t['median']:.3f} s  (x{t['ratio_to_floor']:.2f} of the floor)")
    print(f"--scene auto's decision adds {100 * auto:.1f} % to the homogeneous run (target <= 5 %)")
    if bad:
        print("unexpected exit statuses:", bad)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
