"""Speed and accuracy of the homogeneous (0-D) scene; writes JSON and a work-precision chart.

    python benchmarks/homogeneous.py [--repeats 5]

Measures, side by side in one run (this machine is shared and noisy, so compare ratios):
* the median wall time of one 2-s riser scene and its right-hand-side evaluations;
* the whole Case I + Case II sweep (18 scenes): serially scene by scene, batched in one vectorised
  integration, and with --jobs 2;
* work against precision: error of the agglomerate fraction, entrainment rate and theta over the
  whole 2-s history (max over the samples, relative to the quantity's largest value) and at the
  end, against a tight reference (Radau, rtol 1e-11), for each stiff method and tolerance.
Targets from the issue: <= 20 ms per scene, <= 1 s for the whole sweep.
"""
from __future__ import annotations

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

import cohfipy as cf  # noqa: E402
from cohfipy import homogeneous  # noqa: E402
from cohfipy.sweep import run_sweep  # noqa: E402

sys.path.insert(0, HERE)
from _common import median_time as timed, parse, parser, run_main  # noqa: E402

KEYS = ("agglomerate_fraction", "entrainment_rate", "theta")


def sweep_scenes():
    out = []
    for name in ("case1.py", "case2.py"):
        m = cf.load_model(os.path.join(ROOT, "models", name))
        out.append((m.scene, m.sweep))
    return out


def main(argv=None):
    args = parse(parser(__doc__, repeats=5), argv)
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}

    scene = cf.Scene()
    t_scene, res = timed(lambda: homogeneous.run(scene), args.repeats)
    result["one_scene"] = dict(median_s=t_scene, nfev=res.stats["nfev"], njev=res.stats["njev"],
                               rtol=scene.numerics.rtol, method=res.stats["method"],
                               per_rhs_ms=1e3 * t_scene / res.stats["nfev"], target_s=0.020)

    sweeps = sweep_scenes()
    n = sum(len(s.points()) for _, s in sweeps)

    def serial():
        return [run_sweep(b, s, progress=False, batch=False) for b, s in sweeps]

    def batched():
        return [run_sweep(b, s, progress=False) for b, s in sweeps]

    def jobs2():
        return [run_sweep(b, s, progress=False, jobs=2) for b, s in sweeps]

    reps = max(1, args.repeats // 2)
    t_serial, _ = timed(serial, reps)
    t_batched, _ = timed(batched, reps)
    t_jobs2, _ = timed(jobs2, reps)
    result["sweep_case1_case2"] = dict(scenes=n, serial_s=t_serial, batched_s=t_batched, jobs2_s=t_jobs2,
                                       speedup_batched=t_serial / t_batched, speedup_jobs2=t_serial / t_jobs2,
                                       target_s=1.0)

    # work against precision
    ref_run = homogeneous.run(cf.Scene(numerics=cf.Numerics(rtol=1e-11, method="Radau")))
    ref = ref_run.report
    rows = []
    for method in ("BDF", "Radau", "LSODA"):
        for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
            sc = cf.Scene(numerics=cf.Numerics(rtol=rtol, method=method))
            t, r = timed(lambda: homogeneous.run(sc), max(1, args.repeats // 2))
            end_err = max(abs(r.report[k] / ref[k] - 1) for k in KEYS)
            hist_err = max(float(abs(r.series[k] - ref_run.series[k]).max() / abs(ref_run.series[k]).max())
                           for k in KEYS)
            rows.append(dict(method=method, rtol=rtol, time_s=t, nfev=r.stats["nfev"],
                             history_rel_error=hist_err, final_rel_error=end_err))
    result["work_precision"] = rows
    with open(os.path.join(args.out, "homogeneous.json"), "w") as fh:
        json.dump(result, fh, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4), dpi=110)
    for method in ("BDF", "Radau", "LSODA"):
        sel = [r for r in rows if r["method"] == method]
        ax.loglog([max(r["history_rel_error"], 1e-16) for r in sel], [1e3 * r["time_s"] for r in sel], "o-",
                  label=method)
    default = cf.Numerics()
    single = "LSODA" if default.method == "auto" else default.method   # what "auto" picks for one scene
    mark = [r for r in rows if r["method"] == single and r["rtol"] == default.rtol]
    ax.plot([mark[0]["history_rel_error"]], [1e3 * mark[0]["time_s"]], "k*", ms=12, label="default")
    ax.axhline(20, color="gray", ls="--", lw=0.8, label="target 20 ms")
    ax.set_xlabel("max error of f_agg, J_s, theta over the 2-s history (relative)")
    ax.set_ylabel("wall time of one 2-s scene [ms]")
    ax.set_title("homogeneous riser: work against precision", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "homogeneous_work_precision.png"))
    print(json.dumps({k: v for k, v in result.items() if k != "work_precision"}, indent=2))


if __name__ == "__main__":
    sys.exit(run_main(main))
