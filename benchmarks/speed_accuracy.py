"""Speed against accuracy: every scene, grid and step of the paper's cases on one chart per quantity.

    python benchmarks/speed_accuracy.py [--quick] [--run-missing]

The cases are the seeded riser at v_a,crit = 0.34 cm/s and phi = 0.00225, 0.01 and 0.04 (seed
Case II; phi = 0.01 is also Case I at 0.34 cm/s). For each case:

- the homogeneous scene at numerics.rtol = 1e-3, 1e-4 (its default) and 1e-6, each timed here as
  the process a user starts (``cohfipy run models/riser.py --scene homogeneous ... --json F``);
- the field scenes of benchmarks/structured.py (its JSON: wall time as a process, start-up
  included): the 1-D column on 56 / 112 / 224 cells and with dt_max halved, the 2-D plane on
  13 x 56 and 25 x 112, the 3-D box (0.25 s only: its cost is on the chart, its error is not, as a
  0.25-s mean is not the 1-2 s one). Field runs it lacks are listed as skipped, with why;
  ``--run-missing`` runs them first (through benchmarks/structured.py, ~45 min on one core);
- the model's own uncertainty: the homogeneous answer with each alternative of the model's open
  options (cohfipy.stability.analysis.OPTION_ALTERNATIVES), whose spread is drawn as a band;
- ``--scene auto``'s pick, from cohfipy.stability.analysis.decide.

Each run's value is its mean over the window 1 s to the end (the structured runs' window; the
homogeneous series over the same window), with the standard error of that mean from BATCHES batch
means (0 for the homogeneous scene, which does not fluctuate). The error of a run is relative to
its case's finest run (the most cells; of equal grids the longer window). A run is "as accurate"
when its difference from the finest is within the 95 % interval of the difference,
COVERAGE sqrt(se^2 + se_finest^2) (Student's t, BATCHES - 1 degrees of freedom): the finest run's
own statistical uncertainty is the floor.

Writes benchmarks/results/speed_accuracy.json, speed_accuracy_<quantity>.png and the tables in
docs/speed_accuracy.md (both redrawn from the JSON with --redraw, the verdicts judged again).
``--quick`` reruns only the homogeneous scenes and the band (about a minute) and takes the field
runs from structured.json as they are.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import structured  # noqa: E402
from _common import WRAPPER, doc_path, machine, parse, parser, run_main  # noqa: E402

RISER = os.path.join(ROOT, "models", "riser.py")
PHIS = (0.00225, 0.01, 0.04)
QUANTITIES = {"agglomerate_fraction": "f_agg", "entrainment_rate": "J_s", "theta": "θ"}
RTOLS = (1e-3, 1e-4, 1e-6)
BATCHES = 4
#: the 95 % two-sided quantile of Student's t with BATCHES - 1 degrees of freedom (3.18 for 4
#: batches): a standard error from four batch means is itself uncertain, and 2 (the normal
#: quantile) would call two windows of one plane's chaotic flow different one time in five
COVERAGE = 3.1824463052837078
WINDOW_START = 1.0   # [s], as benchmarks/structured.py for its 2-s runs
#: the reduced models' labels (structured.REDUCED's tags)
REDUCED_LABELS = {"algebraic": "algebraic θ", "equilibrium": "population at eq."}


def field_runs(phi):
    """(structured case, scene, label, model) of the case's field runs; model "full" or a reduced
    model's tag (structured.REDUCED, docs/reduced.md)."""
    runs = [(f"1d_phi{phi}_56cells", "1d", "1-D 56"), (f"1d_phi{phi}", "1d", "1-D 112"),
            (f"1d_phi{phi}_dtmax1.25e-4", "1d", "1-D 112, dt/2"), (f"1d_phi{phi}_224cells", "1d", "1-D 224"),
            (f"2d_phi{phi}_13x56", "2d", "2-D 13×56"), (f"2d_phi{phi}_va0.34", "2d", "2-D 25×112"),
            (f"2d_phi{phi}_va0.34_4s", "2d", "2-D 25×112, 4 s"), (f"3d_phi{phi}", "3d", "3-D 25×112×25")]
    if phi == 0.04:
        runs.insert(3, ("1d_phi0.04_dtmax6.25e-5", "1d", "1-D 112, dt/4"))
    runs = [(*r, "full") for r in runs]
    for tag, what in REDUCED_LABELS.items():
        runs += [(f"1d_phi{phi}_{tag}", "1d", f"1-D 112, {what}", tag),
                 (f"2d_phi{phi}_13x56_{tag}", "2d", f"2-D 13×56, {what}", tag)]
    return [r for r in runs if r[0] in structured.CASES]   # the 3-D box and 4-s planes only where it has them


def window_stats(t, x, start):
    """(mean, standard error of the mean by BATCHES batch means) of x over t >= start."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    keep = t >= start
    t, x = t[keep], x[keep]
    if x.size < BATCHES:
        return float(np.mean(x)), float("nan")
    edges = np.linspace(t[0], t[-1] + 1e-12, BATCHES + 1)
    means = [np.mean(x[(t >= a) & (t < b)]) for a, b in zip(edges[:-1], edges[1:]) if np.any((t >= a) & (t < b))]
    return float(np.mean(x)), float(np.std(means, ddof=1) / np.sqrt(len(means)))


def _process(argv):
    """Run ``cohfipy ARGV`` as a process: (wall [s], CPU [s], peak MB, exit code)."""
    with tempfile.TemporaryDirectory() as tmp:
        info = os.path.join(tmp, "info.json")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", WRAPPER, info, *argv], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, cwd=ROOT)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        meta = json.load(open(info)) if os.path.exists(info) else {"code": -1, "maxrss_kb": 0}
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, meta["maxrss_kb"] / 1024.0, meta["code"]


def homogeneous_runs(phi):
    rows = []
    for rtol in RTOLS:
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "r.json")
            wall, cpu, peak, code = _process(["run", RISER, "--scene", "homogeneous", "--set", f"solids_fraction={phi}",
                                              "--set", f"numerics.rtol={rtol:g}", "--json", out, "--series"])
            if code != 0:
                rows.append(dict(scene="homogeneous", label=f"0-D rtol {rtol:g}", failed=f"exit {code}"))
                continue
            res = json.load(open(out))
        s = res["series"]
        stats = {q: window_stats(s["time"], s[q], WINDOW_START) for q in QUANTITIES}
        rows.append(dict(scene="homogeneous", label=f"0-D rtol {rtol:g}", cells=1, rtol=rtol, wall_time=wall,
                         cpu_time=cpu, peak_memory_mb=peak, end_time=res["end_time"], default=rtol == 1e-4,
                         **{q: dict(mean=m, se=0.0) for q, (m, _) in stats.items()}))
    return rows


def structured_rows(phi, recorded):
    """The case's field runs from structured.json's ``recorded`` cases, and those it lacks."""
    rows, skipped = [], []
    for name, scene, label, model in field_runs(phi):
        r = recorded.get(name)
        if r is None or "stats" not in r:
            why = "failed" if r is not None else "not run yet (python benchmarks/speed_accuracy.py --run-missing)"
            skipped.append(dict(name=name, label=label, why=why))
            continue
        s = r["series"]
        start = min(WINDOW_START, 0.5 * r["end_time"])
        made_before = structured.pre_fix(r)
        row = dict(scene=scene, label=label + (" †" if made_before else ""), name=name, model=model,
                   pre_fix=made_before, cells=int(np.prod(r["cells"])), wall_time=r["wall_time"],
                   peak_memory_mb=r["peak_memory_mb"], end_time=r["end_time"], steps=r["steps"],
                   default=name in (f"1d_phi{phi}", f"2d_phi{phi}_va0.34", f"3d_phi{phi}"))
        for q in QUANTITIES:
            m, se = window_stats(s["time"], s[q], start)
            row[q] = dict(mean=m, se=se)
        flags = [n for n in r.get("notes", []) if "does not hold here" in n]
        if flags:
            row["flagged"] = flags
        if r["end_time"] < 2.0:
            row["not_compared"] = (f"{r['end_time']:g} s only: its {start:g}-{r['end_time']:g} s mean is a "
                                   "transient's, not the 1-2 s state (benchmarks/structured.py projects the 2-s cost)")
        rows.append(row)
    return rows, skipped


def model_band(phi):
    """The homogeneous answer with each alternative of the model's options: {option: {q: mean}}."""
    import cohfipy as cf
    from cohfipy import homogeneous
    from cohfipy.params import apply_settings
    from cohfipy.stability.analysis import OPTION_ALTERNATIVES

    base = apply_settings(cf.load_model(RISER).scene, {"solids_fraction": phi})
    out = {}
    for key, value in (("default", None),) + OPTION_ALTERNATIVES:
        variant = base if value is None else apply_settings(base, {key: value})
        try:
            res = homogeneous.run(variant)
        except Exception as exc:   # noqa: BLE001 - an option that fails here is recorded, not fatal
            out[f"{key}={value}"] = dict(failed=str(exc))
            continue
        s = res.series
        out["default" if value is None else f"{key}={value}"] = {
            q: window_stats(res.time, s[q], WINDOW_START)[0] for q in QUANTITIES}
    return out


def auto_pick(phi):
    import cohfipy as cf
    from cohfipy.params import apply_settings
    from cohfipy.stability.analysis import decide

    scene = apply_settings(cf.load_model(RISER).scene, {"solids_fraction": phi})
    d, before = decide(scene), decide(apply_settings(scene, {"numerics.auto_branches": "own"}))
    return dict(scene=d.kind, reason=d.reason, growth_rate=d.growth_rate, own_branch_rule=before.kind)


def judge(case):
    """Errors against the case's finest compared run, and which runs are as accurate."""
    compared = [r for r in case["runs"] if "failed" not in r and "not_compared" not in r]
    # the reference is the full model's finest run (a reduced model is what is being judged)
    finest = max((r for r in compared if r.get("model", "full") == "full"),
                 key=lambda r: (r["cells"], r["end_time"], -r["wall_time"]))
    case["finest"] = finest["label"]
    for r in compared:
        r["error"], r["as_accurate"] = {}, {}
        for q in QUANTITIES:
            ref, ref_se = finest[q]["mean"], finest[q]["se"]
            diff = abs(r[q]["mean"] - ref)
            allowed = COVERAGE * np.hypot(r[q]["se"], ref_se)
            r["error"][q] = diff / abs(ref) if ref != 0 else float("nan")
            r["as_accurate"][q] = bool(diff <= allowed) if np.isfinite(allowed) else None
    case["floor"] = {q: COVERAGE * finest[q]["se"] / abs(finest[q]["mean"]) for q in QUANTITIES}
    default = case["band"].get("default", {})
    case["band_relative"] = {q: sorted(abs(v[q] - default[q]) / abs(default[q]) for k, v in case["band"].items()
                                       if k != "default" and "failed" not in v and default.get(q))
                             for q in QUANTITIES}
    for key, pick in (("", case["auto"]["scene"]), ("own_branch_rule_", case["auto"].get("own_branch_rule"))):
        picked = [r for r in compared if r["scene"] == pick and r.get("default")]
        case["auto"][f"{key}run"] = picked[0]["label"] if picked else None
        case["auto"][f"{key}as_accurate"] = picked[0]["as_accurate"] if picked else None
    cheapest = sorted((r for r in compared if all(r["as_accurate"].get(q) for q in QUANTITIES)),
                      key=lambda r: r["wall_time"])
    case["cheapest_as_accurate"] = cheapest[0]["label"] if cheapest else None
    return case


MARKERS = {"homogeneous": "o", "1d": "s", "2d": "^", "3d": "D"}
MODEL_MARKERS = {"algebraic": "P", "equilibrium": "X"}   # a reduced model's marker, in its scene's colour
COLOURS = {"homogeneous": "tab:blue", "1d": "tab:green", "2d": "tab:orange", "3d": "tab:red"}


def draw(data, out_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = data["cases"]
    for q, sym in QUANTITIES.items():
        fig, axes = plt.subplots(1, len(cases), figsize=(4.6 * len(cases), 4.2), squeeze=False)
        for ax, (name, case) in zip(axes[0], cases.items()):
            floor_y = max(case["floor"][q], 1e-6)
            band = [b for b in case["band_relative"][q] if b > 0]
            if band:
                ax.axhspan(min(band), max(band), color="0.85", zorder=0,
                           label="model options' spread")
            ax.axhline(floor_y, color="k", ls="--", lw=0.8, label="95 % interval of the finest run")
            for r in case["runs"]:
                if "failed" in r:
                    continue
                if "not_compared" in r:   # cost only: a tick on the bottom edge
                    ax.axvline(r["wall_time"], color=COLOURS[r["scene"]], ls=":", lw=1)
                    ax.annotate(r["label"] + " (0.25 s)", (r["wall_time"], 0.02), xycoords=("data", "axes fraction"),
                                fontsize=6, rotation=90, color=COLOURS[r["scene"]])
                    continue
                y = max(r["error"][q], 1e-6)
                if r["label"] == case["finest"]:
                    y = 1e-6
                marker = MODEL_MARKERS.get(r.get("model"), MARKERS[r["scene"]])
                ax.scatter(r["wall_time"], y, marker=marker, color=COLOURS[r["scene"]], zorder=3,
                           edgecolor="k" if r["as_accurate"][q] else "none", s=36)
                ax.annotate(r["label"], (r["wall_time"], y), fontsize=6, xytext=(3, 2), textcoords="offset points")
                if r["label"] == case["auto"].get("run"):
                    ax.scatter(r["wall_time"], y, s=180, facecolor="none", edgecolor="m", lw=1.5, zorder=4,
                               label="--scene auto's pick")
            ax.set_xscale("log")
            ax.set_yscale("log")
            errors = [r["error"][q] for r in case["runs"] if "error" in r and np.isfinite(r["error"][q])]
            ax.set_ylim(5e-7, max([3.0] + [3.0 * e for e in errors]))
            ax.set_xlabel("wall time as a process [s]")
            ax.set_ylabel(f"|{sym} − finest| / finest")
            ax.set_title(f"{name} (finest: {case['finest']})", fontsize=9)
            ax.grid(True, which="both", alpha=0.2)
        handles = {}
        for ax in axes[0]:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(lab, h)
        for scene, m in MARKERS.items():
            handles[scene] = plt.Line2D([], [], marker=m, color=COLOURS[scene], ls="none")
        for tag, m in MODEL_MARKERS.items():
            handles[REDUCED_LABELS[tag]] = plt.Line2D([], [], marker=m, color="0.4", ls="none")
        fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=4, fontsize=7)
        fig.suptitle(f"speed against accuracy: {sym} (edged: as accurate as the finest run; the finest at the "
                     "bottom edge)", fontsize=9)
        fig.tight_layout(rect=(0, 0.08, 1, 0.95))
        path = os.path.join(out_dir, f"speed_accuracy_{q}.png")
        fig.savefig(path + ".tmp.png", dpi=110)
        os.replace(path + ".tmp.png", path)
        plt.close(fig)


def _yes(flags):
    return "–" if flags is None else ("yes" if all(flags.values()) else "no")


def _fmt(x, se=None):
    return f"{x:.4g}" + (f" ± {se:.2g}" if se else "")


def write_doc(data, path):
    """docs/speed_accuracy.md: the chart's tables, generated from the JSON."""
    text = ["# Speed against accuracy (benchmarks/speed_accuracy.py)", "",
            "Generated by `python benchmarks/speed_accuracy.py` from `benchmarks/results/speed_accuracy.json`; do not",
            "edit by hand. Each case is the seeded riser (`models/riser.py`) at v_a,crit = 0.34 cm/s. Values are",
            f"means from {data['window_start']:g} s to the end ± the standard error of the mean "
            f"({data['batches']} batch means); errors are relative to the case's finest run; a run is",
            "*as accurate* when its",
            f"difference from the finest is within the 95 % interval of that difference ({COVERAGE:.2f} standard",
            f"errors: Student's t with {data['batches'] - 1} degrees of freedom), for f_agg, J_s and θ alike.",
            "The model's spread is the largest relative change of the homogeneous answer over the",
            "alternatives of the model's open options. Wall times are those of the process a user starts.",
            "Reduced models (docs/reduced.md) are judged against the full model's finest run; a run its own",
            "flag calls outside the reduced model's assumption says so.", ""]
    if any(r.get("pre_fix", True) for c in data["cases"].values() for r in c["runs"] if r["scene"] != "homogeneous"):
        text += [structured.PRE_FIX, ""]
    for name, case in data["cases"].items():
        auto = case["auto"]
        text += [f"## φ = {case['solids_fraction']:g}", "",
                 f"`--scene auto` picks **{auto['scene']}** ({auto['reason']}); its run: {auto['run']}, as accurate: "
                 f"{_yes(auto['as_accurate'])}"
                 + ("" if auto.get("own_branch_rule", auto["scene"]) == auto["scene"] else
                    f" (the rule before, numerics.auto_branches = own, picked {auto['own_branch_rule']}: "
                    f"{auto['own_branch_rule_run']}, as accurate: {_yes(auto['own_branch_rule_as_accurate'])})")
                 + f". Cheapest run as accurate as the finest ({case['finest']}): "
                 f"**{case['cheapest_as_accurate']}**.", "",
                 "| run | wall | f_agg | J_s [kg m⁻² s⁻¹] | θ [m² s⁻²] | error f_agg | error J_s | error θ "
                 "| as accurate |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for r in case["runs"]:
            if "failed" in r:
                text.append(f"| {r['label']} | | failed: {r['failed']} | | | | | | |")
                continue
            cells = [_fmt(r[q]["mean"], r[q]["se"]) for q in QUANTITIES]
            if "not_compared" in r:
                errs, acc = ["–"] * 3, "not compared: " + r["not_compared"]
            else:
                errs = [f"{r['error'][q]:.2g}" for q in QUANTITIES]
                acc = _yes(r["as_accurate"]) + ("; flagged: its assumption does not hold" if r.get("flagged") else "")
            text.append(f"| {r['label']} | {r['wall_time']:.3g} s | " + " | ".join(cells) + " | "
                        + " | ".join(errs) + f" | {acc} |")
        spread = {q: (max(v) if v else 0.0) for q, v in case["band_relative"].items()}
        text += ["", "The 95 % interval of the finest run, relative: " + ", ".join(
                     f"{QUANTITIES[q]} {case['floor'][q]:.2g}" for q in QUANTITIES)
                 + ". The model's spread over its options: " + ", ".join(
                     f"{QUANTITIES[q]} {spread[q]:.2g}" for q in QUANTITIES) + "."]
        if case["skipped"]:
            text += ["", "Skipped: " + "; ".join(f"{s['label']} ({s['why']})" for s in case["skipped"]) + "."]
        text.append("")
    for q in QUANTITIES:
        text.append(f"![{q}](../benchmarks/results/speed_accuracy_{q}.png)")
    text.append("")
    with open(path, "w") as f:
        f.write("\n".join(text))


def main(argv=None):
    ap = parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="rerun only the homogeneous scenes and the band")
    ap.add_argument("--run-missing", action="store_true", help="first run the field runs structured.json lacks")
    ap.add_argument("--redraw", action="store_true", help="only redraw the figures from the JSON")
    args = parse(ap, argv)
    path = os.path.join(args.out, "speed_accuracy.json")
    doc = doc_path(args.out, "speed_accuracy.md")
    if args.redraw:   # the verdicts are judged again: they follow from the runs' numbers
        data = json.load(open(path))
        data["cases"] = {name: judge(case) for name, case in data["cases"].items()}
        return _finish(data, path, args.out, doc)
    spath = os.path.join(args.out, "structured.json")
    if args.run_missing and not args.quick:
        have = json.load(open(spath))["cases"] if os.path.exists(spath) else {}
        missing = [n for phi in PHIS for n, kind, _, _ in field_runs(phi)
                   if n not in have and kind != "3d" and n in structured.CASES]
        if missing:
            print(f"running {len(missing)} field runs first: {' '.join(missing)}", flush=True)
            structured.main(["--only", *missing, "--out", args.out])
    structured_cases = json.load(open(spath))["cases"] if os.path.exists(spath) else {}
    data = {"machine": machine(), "window_start": WINDOW_START, "batches": BATCHES, "cases": {}}
    for phi in PHIS:
        name = f"phi{phi}"
        print(f"{name} ...", flush=True)
        runs = homogeneous_runs(phi)
        fields, skipped = structured_rows(phi, structured_cases)
        case = dict(solids_fraction=phi, v_a_crit=0.0034, runs=runs + fields, skipped=skipped,
                    band=model_band(phi), auto=auto_pick(phi))
        data["cases"][name] = judge(case)
        c = data["cases"][name]
        print(f"  finest {c['finest']}; auto {c['auto']['scene']} ({c['auto']['run']}); cheapest as accurate: "
              f"{c['cheapest_as_accurate']}; skipped {len(skipped)}", flush=True)
    return _finish(data, path, args.out, doc)


def _finish(data, path, out_dir, doc):
    """The JSON (written whole, then moved into place), the figures and the tables, from ``data``."""
    with open(path + ".tmp", "w") as f:
        json.dump(data, f, indent=1)
    os.replace(path + ".tmp", path)
    draw(data, out_dir)
    write_doc(data, doc)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
