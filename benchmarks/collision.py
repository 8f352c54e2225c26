"""Speed of the collision model, and the chart of v_a,crit against the Hamaker constant.

    python benchmarks/collision.py

Writes benchmarks/results/collision.json (median wall times of one v_a,crit, one inverse and the
whole chart; the Case I Hamaker constants) and benchmarks/results/vcrit_vs_hamaker.png: v_a,crit
against A for D_min = 0.165 nm and 0.4 nm, 40 points each, with the paper's Case I range
0.22-0.59 cm/s shaded. Targets (reported, not asserted): v_a,crit <= 0.5 s, inverse <= 5 s,
chart <= 30 s. Table 3 material throughout.
"""
from __future__ import annotations

import json
import platform
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

from cohfipy.collision import critical_velocity, hamaker_for_critical_velocity  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, run_main  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
CUTOFFS = (0.165e-9, 0.4e-9)                 # D_min [m]
HAMAKERS = np.geomspace(1e-21, 1e-17, 40)    # A [J], spans Case I for both cut-offs
CASE_I = (0.22e-2, 0.34e-2, 0.45e-2, 0.59e-2)  # v_a,crit of seed Case I [m/s]
TARGETS = {"vcrit_s": 0.5, "inverse_s": 5.0, "chart_s": 30.0}


def chart_data():
    """v_a,crit [m/s] at every A of HAMAKERS, for each cut-off: {d_min: array}."""
    return {d_min: np.array([critical_velocity(hamaker=a, d_min=d_min) for a in HAMAKERS])
            for d_min in CUTOFFS}


def plot(curves, case_i, path):
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    ax.axhspan(CASE_I[0] * 100, CASE_I[-1] * 100, color="tab:orange", alpha=0.2,
               label="seed Case I, 0.22–0.59 cm/s")
    for (d_min, v_crit), colour in zip(curves.items(), ("tab:blue", "tab:green")):
        ax.loglog(HAMAKERS, v_crit * 100, "o-", ms=3, color=colour,
                  label=f"$D_{{min}}$ = {d_min * 1e9:g} nm")
        ax.plot(case_i[d_min], np.array(CASE_I) * 100, "k+", ms=9)
    ax.plot([], [], "k+", ms=9, label="Case I Hamaker constants")
    ax.set_xlabel("Hamaker constant A [J]")
    ax.set_ylabel(r"$v_{a,crit}$ [cm/s]")
    ax.set_title("Head-on collision of two 64 µm glass beads (seed Table 3)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    RESULTS.mkdir(exist_ok=True)
    t_vcrit, v_ref = median_time(lambda: critical_velocity(hamaker=1e-19), 9)
    t_inverse, a_ref = median_time(lambda: hamaker_for_critical_velocity(0.34e-2), 5)
    t_chart, curves = median_time(chart_data, 3)
    case_i = {d_min: [hamaker_for_critical_velocity(v, d_min=d_min) for v in CASE_I]
              for d_min in CUTOFFS}
    plot(curves, case_i, RESULTS / "vcrit_vs_hamaker.png")
    report = {
        "median_seconds": {"vcrit": t_vcrit, "inverse": t_inverse, "chart_80_points": t_chart},
        "targets_seconds": TARGETS,
        "within_targets": {"vcrit": t_vcrit <= TARGETS["vcrit_s"],
                           "inverse": t_inverse <= TARGETS["inverse_s"],
                           "chart": t_chart <= TARGETS["chart_s"]},
        "repeats": {"vcrit": 9, "inverse": 5, "chart": 3},
        "vcrit_at_1e-19_J_m_per_s": v_ref,
        "hamaker_for_0.34_cm_per_s_J": a_ref,
        "case_i_hamaker_J": {f"{d_min:.4g}": dict(zip((f"{v:g}" for v in CASE_I), a))
                             for d_min, a in case_i.items()},
        "chart": {"hamaker_J": HAMAKERS.tolist(),
                  "v_a_crit_m_per_s": {f"{d:.4g}": v.tolist() for d, v in curves.items()}},
        "rtol": 1e-8,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "scipy": scipy.__version__, "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine()},
    }
    (RESULTS / "collision.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps({k: report[k] for k in ("median_seconds", "within_targets",
                                             "case_i_hamaker_J")}, indent=2))


if __name__ == "__main__":
    sys.exit(run_main(main))
