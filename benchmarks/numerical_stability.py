"""Where the field solver fails: a numerical stability map over time step x cell count x scheme.

    python benchmarks/numerical_stability.py

For one case the analysis calls stable on the paper's grid (phi = 0.00225, run 0.1 s) and one it
calls unstable (phi = 0.04, run 0.4 s: the growing waves reach their nonlinear plugs), the 1-D
column of the paper's height runs from the homogeneous steady state plus the fastest (or least
damped) resolved vertical eigenmode of the analysis at 1e-4 of n_1 and 1e-7 noise, at fixed time
steps dt (CFL not limiting) on 28 ... 224 cells, with each convection scheme offered
(numerics.convection). Each run is classified:

* sweep limit       - a step did not meet the sweep tolerance in numerics.sweeps sweeps (at a fixed
                      dt the run stops there);
* diverged          - the run stopped otherwise (a non-finite value, a linear solve that failed);
* clipping          - n or theta had to be clipped at zero (the scheme is not bounded there);
* spurious          - the perturbation ends dominated by waves shorter than 4 cells;
* linear            - the seeded mode (16 cells or more a wave; its amplitude in the FFT of
                      n_1 + 2 n_2, fitted over the second half of its linear phase: until any
                      wave reaches 1e-2 of the mean) grows or decays as the linear
                      analysis on that grid and scheme says, taken through implicit Euler at that
                      dt (Re of -ln(1 - s dt)/dt), within 20 % of max(|s|, 1 s^-1);
* inaccurate        - none of the above, but off the linear prediction.

Writes benchmarks/results/numerical_stability.json and .png (one panel per case and scheme).
"""
from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _common import machine, parse, parser, run_main  # noqa: E402

CASES = {0.00225: 0.1, 0.04: 0.4}   # solids fraction [-]: end time [s]
LINEAR_LIMIT = 1e-2                 # a wave above this fraction of the mean is no longer linear
CELLS = (28, 56, 112, 224)
STEPS = (2.5e-5, 1e-4, 2.5e-4, 4e-4, 1.6e-3)   # [s]; 2.5e-4 is the safe limit (cohfipy.fields.checks)
SCHEMES = ("upwind", "central")
CLASSES = ("linear", "inaccurate", "spurious", "clipping", "sweep limit", "diverged")


def prediction(lin, box, dt) -> np.ndarray:
    """The fastest root of every vertical mode j = 1 ... on the grid, through implicit Euler at
    dt: Re(-ln(1 - s dt)/dt) [s^-1]."""
    from cohfipy.stability.modes import indices, spacing, wavevectors

    k = wavevectors(box, indices(box.cells, "vertical"))
    s = lin.spectra(k, spacing(box))
    growth = np.real(-np.log(1.0 - np.where(np.isfinite(s), s, 0.0) * dt) / dt)
    return np.max(np.where(np.isfinite(s), growth, -np.inf), axis=1)


def one_run(phi, cells, dt, scheme, end_time, base):
    import cohfipy as cf
    from cohfipy.errors import RunError
    from cohfipy.fields import run as field_run
    from cohfipy.fields.grid import Grid
    from cohfipy.fields.state import FieldState
    from cohfipy.stability import Linearization

    scene = cf.apply_settings(cf.Scene(solids_fraction=phi), {
        "box.cells": f"1,{cells},1", "end_time": end_time, "numerics.frames": 1, "numerics.convection": scheme,
        "numerics.dt_max": dt, "numerics.dt_min": dt, "numerics.dt_initial": dt, "numerics.cfl": 10.0})
    lin = Linearization(scene, base)
    predicted = prediction(lin, scene.box, dt)
    from cohfipy.stability.modes import spacing

    grid = Grid.of(scene.box, "1d")
    resolved = max(1, cells // 16)           # waves of 16 cells or more: the ones a scheme must resolve
    j = int(np.argmax(predicted[:resolved])) + 1   # the fastest (or least damped) of them
    k = np.array([0.0, 2 * np.pi * j / scene.box.size[1], 0.0])
    s, vec = lin.spectra(k[None], spacing(scene.box), vectors=True)
    vec = vec[0, :, 0]
    # the mode at 1e-4 of n_1, and 1e-7 noise for whatever the scheme lets grow on its own
    start = FieldState.steady(grid, base, dt=dt, perturbation=1e-7, seed=cells).add_mode(
        k, 1e-4 * base.n_1 / abs(vec[0]) * vec)
    history, sweeps_hit = [], [0]

    def on_step(st, stats):
        dphi = st.n_1 + 2 * st.n_2 - (base.n_1 + 2 * base.n_2)
        history.append((st.t, dphi.copy()))
        if stats.sweeps >= scene.numerics.sweeps:
            sweeps_hit[0] += 1

    wall = time.perf_counter()
    try:
        res = field_run.run(scene, "1d", on_step=on_step, initial=start)
        failed, clipped = None, int(res.stats.get("clipped_n", 0)) + int(res.stats.get("clipped_theta", 0))
    except RunError as exc:
        failed, clipped = str(exc), 0
    wall = time.perf_counter() - wall
    row = {"solids_fraction": phi, "cells": cells, "dt": dt, "scheme": scheme, "end_time": end_time,
           "predicted_growth": float(np.max(predicted)),
           "cfl": dt * max(abs(u) for u in base.u) * cells / scene.box.size[1], "wall_s": wall,
           "steps": len(history), "clipped": clipped, "sweep_limit_steps": sweeps_hit[0], "error": failed}
    row.update(mode=j, mode_predicted=float(predicted[j - 1]))
    if history and all(np.all(np.isfinite(h[1])) for h in history):
        t = np.array([h[0] for h in history])
        spectra = np.abs(np.array([np.fft.rfft(h[1]) for h in history])) * 2 / cells / (base.n_1 + 2 * base.n_2)
        amp = spectra[:, j]
        nonlinear = np.flatnonzero(spectra[:, 1:].max(axis=1) > LINEAR_LIMIT)
        t_linear = t[nonlinear[0]] if nonlinear.size else t[-1]
        late = (t >= 0.5 * t_linear) & (t <= t_linear)
        row["linear_until_s"] = float(t_linear)
        v_1 = np.pi * scene.particles.d ** 3 / 6                    # singlet volume [m^3]
        row["phi_range"] = [float(phi + v_1 * np.min(history[-1][1])), float(phi + v_1 * np.max(history[-1][1]))]
        row["measured_growth"] = float(np.polyfit(t[late], np.log(np.maximum(amp[late], 1e-300)), 1)[0])
        row["mode_error"] = float(abs(row["measured_growth"] - predicted[j - 1]) / max(abs(predicted[j - 1]), 1.0))
        spec = np.abs(np.fft.rfft(history[-1][1])) ** 2
        row["short_wave_fraction"] = float(spec[len(spec) // 2:].sum() / max(spec[1:].sum(), 1e-300))
    row["class"] = classify(row)
    return row


def classify(row) -> str:
    if row["error"] and "sweeps without convergence" in row["error"] or row["sweep_limit_steps"]:
        return "sweep limit"
    if row["error"] or row.get("measured_growth") is None:
        return "diverged"
    if row["clipped"]:
        return "clipping"
    if row["short_wave_fraction"] > 0.5:
        return "spurious"
    return "linear" if row["mode_error"] <= 0.2 else "inaccurate"


def main(argv=None):
    ap = parser(__doc__)
    ap.add_argument("--end-time", type=float, default=None, help="one end time for both cases [s]")
    ap.add_argument("--replot", action="store_true", help="classify and chart the runs of the JSON again")
    ap.add_argument("--add", metavar="DT", type=float, nargs="+",
                    help="run these time steps [s] (again) and merge them into the JSON")
    ap.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES), help="with --add: these schemes")
    args = parse(ap, argv)
    path = os.path.join(args.out, "numerical_stability.json")
    if args.replot:
        with open(path) as fh:
            result = json.load(fh)
        for row in result["runs"]:
            row["class"] = classify(row)
        with open(path, "w") as fh:
            json.dump(result, fh, indent=2)
        chart(result["runs"], path[:-5] + ".png")
        return 0
    import cohfipy as cf
    from cohfipy.stability import base_state

    rows, steps, schemes = [], STEPS, SCHEMES
    if args.add:
        with open(path) as fh:
            old = json.load(fh)
        steps, schemes = tuple(args.add), tuple(args.schemes)
        rows = [r for r in old["runs"] if not (r["dt"] in steps and r["scheme"] in schemes)]
    for phi, end_time in CASES.items():
        base = base_state(cf.Scene(solids_fraction=phi))
        for scheme in schemes:
            for cells in CELLS:
                for dt in steps:
                    row = one_run(phi, cells, dt, scheme, args.end_time or end_time, base)
                    rows.append(row)
                    print(f"phi {phi:<7g} {scheme:<8} {cells:>4} cells dt {dt:.1e} (CFL {row['cfl']:.2f}): "
                          f"{row['class']:<11} measured {row.get('measured_growth') or float('nan'):8.3g} "
                          f"predicted {row['mode_predicted']:8.3g} s^-1 (mode {row['mode']}), {row['wall_s']:.1f} s",
                          flush=True)
    result = {"machine": machine(), "end_time": args.end_time or CASES, "linear_limit": LINEAR_LIMIT,
              "classes": CLASSES, "runs": rows}
    with open(path, "w") as fh:
        json.dump(result, fh, indent=2)
    chart(rows, path[:-5] + ".png")
    print(f"results in {args.out}/numerical_stability.json")
    return 0


def chart(rows, path):
    import matplotlib

    from cohfipy.fields.checks import SAFE_DT

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = dict(zip(CLASSES, ("tab:green", "tab:olive", "tab:orange", "tab:purple", "tab:brown", "tab:red")))
    fig, axes = plt.subplots(len(CASES), len(SCHEMES), figsize=(9, 6.4), dpi=110, sharex=True, sharey=True,
                             layout="constrained")
    for i, phi in enumerate(sorted({r["solids_fraction"] for r in rows})):
        for j, scheme in enumerate(SCHEMES):
            ax = axes[i][j]
            for r in rows:
                if r["solids_fraction"] == phi and r["scheme"] == scheme:
                    ax.scatter(r["cells"], r["dt"], s=260, marker="s", color=colours[r["class"]])
                    g = r.get("measured_growth")
                    ax.annotate(f"{g:.3g}" if g is not None else "-", (r["cells"], r["dt"]), fontsize=6,
                                ha="center", va="center", color="w")
            mine = sorted((r["cells"], 0.5 * r["dt"] / r["cfl"]) for r in rows
                          if r["solids_fraction"] == phi and r["scheme"] == scheme and r["cfl"] > 0)
            if mine:   # the step the default numerics.cfl = 0.5 allows
                ax.plot(*zip(*mine), "k--", lw=0.8, label="CFL 0.5 (default)")
            ax.axhline(SAFE_DT, color="k", ls=":", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(CELLS, [str(c) for c in CELLS])
            ax.minorticks_off()
            ends = {r.get("end_time") for r in rows if r["solids_fraction"] == phi}
            ax.set_title(f"phi = {phi:g}, {scheme} convection" + (f", {ends.pop():g} s" if len(ends) == 1 else ""),
                         fontsize=8)
            if i == len(CASES) - 1:
                ax.set_xlabel("cells over the box height [-]")
            if j == 0:
                ax.set_ylabel("time step [s]")
    handles = [plt.Line2D([], [], marker="s", ls="", color=c, label=k, markersize=8) for k, c in colours.items()]
    handles.append(plt.Line2D([], [], ls="--", color="k", lw=0.8, label="CFL 0.5 (the default)"))
    handles.append(plt.Line2D([], [], ls=":", color="k", lw=0.8, label="dt_max (the default)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=7)
    fig.suptitle("1-D field solver from the steady state + its fastest resolved mode at 1e-4: class of each run "
                 "(numbers: measured growth of that mode [s^-1])", fontsize=8)
    fig.savefig(path)


if __name__ == "__main__":
    sys.exit(run_main(main))
