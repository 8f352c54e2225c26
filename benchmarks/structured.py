"""The paper's structured field runs as a user runs them: 2-s seeded columns and planes, as processes.

    python benchmarks/structured.py [--only NAME ...] [--kind 1d|2d|3d] [--end-time T] [--list]
    python benchmarks/structured.py --merge OTHER/structured.json ...   # runs made in another checkout

Every case is ``cohfipy run models/riser.py --scene KIND --set perturbation=1e-4 --set ...`` run as
a process (start-up included) with its peak memory. From the JSON and series it writes, this
records the means and standard deviations over the averaging window (from 1 s, or half the run if it
is shorter, to its end: 1-2 s for the paper's 2 s) of f_agg, J_s, theta, both slips, phi_max and the phi non-uniformity,
the two halves of that window (the time averages have converged when they agree within their
std), the steps, the time step (min / median / max and what set it), the wall time and the memory.
Results go to benchmarks/results/structured.json (merged: a run of some cases keeps the others),
figures to benchmarks/results/structured_*.png (histories, time steps, end snapshots of phi and
f_agg), and the table to docs/structured.md, all redrawn from the JSON.

The numerics study (the 1-D phi = 0.04 column on 56 / 112 / 224 cells and with dt_max halved, the
2-D plane on 13 x 56 and 25 x 112) is the raw data of the speed-accuracy chart.
"""
from __future__ import annotations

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
from _common import WRAPPER, commit, doc_path, machine, parse, parser, run_main  # noqa: E402

RISER = os.path.join(ROOT, "models", "riser.py")
NON_COHESIVE = ["closures.cohesion=non_cohesive", "options.mfix_gas_terms=true"]
#: the reduced models' case-name tags and settings
REDUCED = {"algebraic": "options.granular_energy=algebraic", "equilibrium": "options.population=equilibrium"}
QUANTITIES = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet", "phi_max",
              "phi_std")


def _cases():
    cases = {}
    for phi in (0.00225, 0.01, 0.04):
        cases[f"1d_phi{phi}"] = ("1d", [f"solids_fraction={phi}"])
        for v in (0.34, 0.59):
            cases[f"2d_phi{phi}_va{v}"] = ("2d", [f"solids_fraction={phi}", f"cohesion.v_a_crit={v * 1e-2:g}"])
    for phi in (0.01, 0.04):
        for kind in ("1d", "2d"):
            cases[f"{kind}_noncohesive_phi{phi}"] = (kind, [f"solids_fraction={phi}", *NON_COHESIVE])
    # the numerics study (speed-accuracy raw data): grid, step, sweep tolerance
    for phi in (0.00225, 0.01, 0.04):   # each of the speed-accuracy chart's cases (v_a,crit 0.34 cm/s)
        cases[f"1d_phi{phi}_56cells"] = ("1d", [f"solids_fraction={phi}", "box.cells=1,56,1"])
        cases[f"1d_phi{phi}_224cells"] = ("1d", [f"solids_fraction={phi}", "box.cells=1,224,1"])
        cases[f"1d_phi{phi}_dtmax1.25e-4"] = ("1d", [f"solids_fraction={phi}", "numerics.dt_max=1.25e-4"])
        cases[f"2d_phi{phi}_13x56"] = ("2d", [f"solids_fraction={phi}", "box.cells=13,56,1"])
    # the reduced models (docs/reduced.md) on the chart's column and coarse plane
    for phi in (0.00225, 0.01, 0.04):
        for tag, setting in REDUCED.items():
            cases[f"1d_phi{phi}_{tag}"] = ("1d", [f"solids_fraction={phi}", setting])
            cases[f"2d_phi{phi}_13x56_{tag}"] = ("2d", [f"solids_fraction={phi}", "box.cells=13,56,1", setting])
    cases["1d_phi0.04_dtmax6.25e-5"] = ("1d", ["solids_fraction=0.04", "numerics.dt_max=6.25e-5"])
    for tol in ("1e-5", "1e-6"):
        cases[f"1d_phi0.04_sweeptol{tol}"] = ("1d", ["solids_fraction=0.04", f"numerics.sweep_tolerance={tol}"])
    # the numerics before: arithmetic face coefficients (which ran away at 2.5e-4 s), 1e-4 s, 1e-6
    old = ["numerics.face_coefficients=arithmetic", "numerics.sweep_tolerance=1e-6"]
    cases["1d_phi0.04_arithmetic_sweeptol1e-6"] = ("1d", ["solids_fraction=0.04", *old])
    cases["1d_phi0.04_dtmax1e-4_arithmetic_sweeptol1e-6"] = ("1d", ["solids_fraction=0.04", "numerics.dt_max=1e-4",
                                                                   *old])
    cases["1d_noncohesive_phi0.04_dtmax1e-4_sweeptol1e-6"] = ("1d", ["solids_fraction=0.04", *NON_COHESIVE,
                                                                    "numerics.dt_max=1e-4",
                                                                    "numerics.sweep_tolerance=1e-6"])
    # the step controller's rules and the vanishing-phase treatments, like for like
    cases["1d_phi0.04_dtcontrol_target"] = ("1d", ["solids_fraction=0.04", "numerics.dt_control=target"])
    for rule in ("neighbour", "none"):
        cases[f"2d_phi0.01_va0.34_{rule}"] = ("2d", ["solids_fraction=0.01", "cohesion.v_a_crit=0.0034",
                                                     f"numerics.vanishing={rule}"])
    for phi in (0.01, 0.04):
        cases[f"3d_phi{phi}"] = ("3d", [f"solids_fraction={phi}"])
    # chaotic planes whose 1-2 s halves did not agree, averaged over 1-4 s instead
    for base in ("1d_phi0.04", "2d_phi0.01_va0.59", "2d_phi0.04_va0.34"):
        cases[f"{base}_4s"] = (*cases[base], 4.0)
    return cases


def window_start(end_time):
    """Where the averaging window starts [s]: after the first second, or half a shorter run."""
    return min(1.0, 0.5 * end_time)


CASES = _cases()

#: runs recorded without the code's commit predate the pressure-work sign fix (e37e065) of the
#: fields' granular energy; every run since records the commit it ran
PRE_FIX = ("**†  made before the sign fix:** rows marked † predate the correction (2026-12-18, e37e065) of the "
           "pressure work in the field scenes' granular energy, −P_s ∇·u₁, which the fields had with the "
           "opposite sign; their numbers are kept for the record and are not results.")


def pre_fix(case) -> bool:
    """Whether a recorded run predates the sign fix (runs since record their commit)."""
    return "commit" not in case


def run_case(name, end_time, keep=None, limit=None):
    """Run one case; ``keep``: a folder to keep its frames and checkpoints in (DIR/NAME; a later
    run can restart from them), else they go with a temporary folder; ``limit``: wall seconds
    after which the run is stopped and recorded as failed, with how far it got."""
    kind, sets, *fixed = CASES[name]
    end_time = fixed[0] if fixed else end_time
    with tempfile.TemporaryDirectory() as tmp:
        result, info = os.path.join(tmp, "result.json"), os.path.join(tmp, "info.json")
        frames = os.path.join(keep, name) if keep else os.path.join(tmp, "frames")
        argv = ["run", RISER, "--scene", kind, "--set", "perturbation=1e-4", "--set", f"end_time={end_time}",
                "--set", "numerics.frames=4", "--json", result, "--series", "--no-progress", "--out", frames]
        for s in sets:
            argv += ["--set", s]
        start = time.perf_counter()
        # the child ends with this benchmark (Ctrl-C, SIGTERM): an orphaned run would go on
        # loading the machine and writing into the same --out as the next one
        child = subprocess.Popen([sys.executable, "-c", WRAPPER, info, *argv], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        try:
            _, stderr = child.communicate(timeout=limit)
        except subprocess.TimeoutExpired:
            child.terminate()   # SIGTERM: the run keeps a checkpoint and says where it was
            _, stderr = child.communicate()
            stderr = (stderr.strip() + f"\nstopped by the benchmark's --limit of {limit:g} s"
                      + _reached(frames)).strip()
        finally:
            if child.poll() is None:
                child.kill()
        proc = subprocess.CompletedProcess(child.args, child.returncode, "", stderr)
        wall = time.perf_counter() - start
        if not os.path.exists(info) or json.load(open(info))["code"] != 0:
            return dict(kind=kind, sets=sets, end_time=end_time, commit=commit(),
                        failed=proc.stderr.strip().splitlines()[-2:] if "--limit" in proc.stderr
                        else proc.stderr.strip().splitlines()[-1:], wall_time=wall)
        meta, res = json.load(open(info)), json.load(open(result))
        out = summarise(name, kind, sets, end_time, res, wall, meta["maxrss_kb"] / 1024.0, frames)
        if "cpu_s" in meta:
            out["cpu_time"] = meta["cpu_s"]
        return out


def _reached(frames) -> str:
    """' at t = T s (step N, dt D s)' from the checkpoint a stopped run kept in ``frames``, or ''."""
    import glob

    for path in glob.glob(os.path.join(frames, "*_checkpoint.npz")):
        try:
            with np.load(path) as cp:
                return (f" at t = {float(cp['state.t']):.4g} s (step {int(cp['state.step'])}, "
                        f"dt {float(cp['state.dt']):.2g} s)")
        except (OSError, KeyError, ValueError):
            pass
    return ""


def summarise(name, kind, sets, end_time, res, wall, peak_mb, frames):
    s = {k: np.asarray(v, dtype=float) for k, v in res["series"].items()}
    t = s["time"]
    start = window_start(end_time)
    window = t >= start
    mid = 0.5 * (start + end_time)
    halves = (window & (t < mid), t >= mid)
    stats = {}
    for q in QUANTITIES:
        x = s[q]
        stats[q] = dict(mean=float(np.mean(x[window])), std=float(np.std(x[window])),
                        halves=[float(np.mean(x[h])) for h in halves])
    dt = np.diff(t)
    snapshot = _snapshot(frames, res["cells"])
    return dict(kind=kind, sets=sets, end_time=end_time, commit=commit(), window_start=start, cells=res["cells"],
                steps=res["steps"],
                wall_time=wall, solver_time=res["wall_time"], peak_memory_mb=peak_mb, stats=stats,
                time_step=res["time_step"],
                series=dict(time=t[::10].tolist(), dt=np.r_[dt, dt[-1:]][::10].tolist(),
                            **{q: s[q][::10].tolist() for q in QUANTITIES}),
                snapshot=snapshot, steady=res["steady"], notes=res.get("notes", []))


def _snapshot(frames, cells):
    """phi and f_agg at the end from the run's final checkpoint: the column of 1-D, the plane of
    2-D, the mid-plane z = L/2 of 3-D (cells numbered x fastest, then y, then z)."""
    path = os.path.join(frames, "riser_checkpoint.npz")
    if not os.path.exists(path):
        return None
    data = np.load(path, allow_pickle=False)
    v_1 = np.pi / 6.0 * 64e-6 ** 3                      # the riser's singlet volume [m^3]
    n_1, n_2 = data["state.n_1"], data["state.n_2"]
    phi = (n_1 + 2 * n_2) * v_1
    f_agg = 2 * n_2 / np.maximum(n_1 + 2 * n_2, 1e-300)
    if len(cells) == 3:
        plane = cells[0] * cells[1]
        middle = slice(cells[2] // 2 * plane, (cells[2] // 2 + 1) * plane)
        phi, f_agg = phi[middle], f_agg[middle]
    return dict(phi=phi.tolist(), f_agg=f_agg.tolist())


# ---------------------------------------------------------------------------- figures and table

#: the paper's structured runs, the figures' subject (the table lists every case): per solids
#: fraction, the case-name pattern and its label
PAPER_PHI = ("0.00225", "0.01", "0.04")
PAPER_RUNS = (("1d_phi{}", "1-D"), ("2d_phi{}_va0.34", "2-D, v_a,crit 0.34 cm/s"),
              ("2d_phi{}_va0.59", "2-D, v_a,crit 0.59 cm/s"), ("1d_noncohesive_phi{}", "1-D non-cohesive"),
              ("2d_noncohesive_phi{}", "2-D non-cohesive"), ("3d_phi{}", "3-D"))
SHOWN = (("agglomerate_fraction", "f_agg [-]"), ("entrainment_rate", "J_s [kg m$^{-2}$ s$^{-1}$]"),
         ("theta", "θ [m$^2$ s$^{-2}$]"))


def paper_runs(done) -> dict:
    """{phi: [(label, name, run), ...]} of the paper's runs among ``done``, in PAPER_RUNS order."""
    return {phi: [(label, pattern.format(phi), done[pattern.format(phi)]) for pattern, label in PAPER_RUNS
                  if pattern.format(phi) in done] for phi in PAPER_PHI}


def draw(results, out_dir):
    """The paper's runs: histories of f_agg, J_s and theta and the time step (a column per solids
    fraction), and the end snapshots of phi and f_agg of the planes (mid-planes of the boxes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = {k: v for k, v in results.items() if "stats" in v}
    runs = paper_runs(done)
    if not any(runs.values()):
        return []
    paths = []
    colours = {label: f"C{i}" for i, (_, label) in enumerate(PAPER_RUNS)}
    fig, axes = plt.subplots(len(SHOWN) + 1, len(PAPER_PHI), figsize=(13, 11), sharex=True, squeeze=False)
    for j, phi in enumerate(PAPER_PHI):
        axes[0, j].set_title(f"φ = {phi}")
        for label, _, r in runs[phi]:
            t = np.asarray(r["series"]["time"])
            for i, (q, _) in enumerate(SHOWN):
                axes[i, j].plot(t, r["series"][q], lw=0.8, color=colours[label], label=label)
            axes[-1, j].semilogy(t, r["series"]["dt"], lw=0.6, color=colours[label])
        for i, (q, ylabel) in enumerate(SHOWN):
            axes[i, j].set_ylabel(ylabel)
            if q == "theta":
                axes[i, j].set_yscale("log")
        axes[-1, j].set_ylabel("Δt [s]")
        axes[-1, j].set_xlabel("t [s]")
        if runs[phi]:
            axes[0, j].legend(fontsize=7)
    fig.suptitle("The paper's structured runs, seeded 1e-4 (benchmarks/structured.py)", fontsize=10)
    fig.tight_layout()
    paths.append(_save(fig, out_dir, "structured_histories.png"))
    snaps = [(phi, label, r) for phi in PAPER_PHI for label, _, r in runs[phi]
             if r.get("snapshot") and r["kind"] != "1d"]
    if snaps:
        fig, axes = plt.subplots(2, len(snaps), figsize=(1.9 * len(snaps) + 1, 7.5), squeeze=False)
        for j, (phi, label, r) in enumerate(snaps):
            nx, ny = r["cells"][0], r["cells"][1]
            for i, key in enumerate(("phi", "f_agg")):
                field = np.asarray(r["snapshot"][key]).reshape(ny, nx)
                im = axes[i, j].imshow(field, origin="lower", aspect="auto", cmap="viridis")
                axes[i, j].set_title(f"φ = {phi}, {label.replace(', ', chr(10))}\n{key} at {r['end_time']:g} s",
                                     fontsize=7)
                axes[i, j].set_xticks([])
                axes[i, j].set_yticks([])
                # six digits: a plane that stays uniform spans 1e-5 of its mean
                bar = fig.colorbar(im, ax=axes[i, j], format="%.6g")
                bar.ax.tick_params(labelsize=6)
        fig.tight_layout()
        paths.append(_save(fig, out_dir, "structured_snapshots.png"))
    return paths


def _save(fig, out_dir, name):
    import matplotlib.pyplot as plt

    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def table(results) -> str:
    rows = ["| case | cells | t [s] | f_agg | J_s [kg m⁻² s⁻¹] | θ [m² s⁻²] | slip₁ [m/s] | slip₂ [m/s] | φ_max "
            "| φ std/mean | halves agree | steps | Δt median [s] | wall | peak MB |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        if "stats" not in r:
            # the run's own line (and a --limit's), without the temporary paths it kept
            why = "; ".join(line.split("; kept:")[0] for line in r["failed"])
            rows.append(f"| {name}{' †' if pre_fix(r) else ''} | | {r['end_time']:g} | failed: {why} "
                        f"| | | | | | | | | | {r['wall_time']:.0f} s | |")
            continue
        st = r["stats"]
        cell = lambda q, f: f"{st[q]['mean']:{f}} ± {st[q]['std']:.2g}"   # noqa: E731
        agree = all(abs(st[q]["halves"][0] - st[q]["halves"][1]) <= max(st[q]["std"], 1e-3 * abs(st[q]["mean"]))
                    for q in ("agglomerate_fraction", "entrainment_rate", "theta"))
        rows.append(f"| {name}{' †' if pre_fix(r) else ''} | {'×'.join(map(str, r['cells']))} | {r['end_time']:g} "
                    f"| {cell('agglomerate_fraction', '.4f')} "
                    f"| {cell('entrainment_rate', '.3g')} | {cell('theta', '.3g')} | {cell('slip_singlet', '.4f')} "
                    f"| {cell('slip_doublet', '.4f')} | {st['phi_max']['mean']:.3f} | {st['phi_std']['mean']:.3g} "
                    f"| {'yes' if agree else 'no'} | {r['steps']} | {r['time_step']['dt_median']:.2e} "
                    f"| {_minutes(r['wall_time'])} | {r['peak_memory_mb']:.0f} |")
    return "\n".join(rows)


def _minutes(seconds):
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def write_doc(results, path):
    text = ["# Structured field runs (benchmarks/structured.py)", "",
            "Generated by `python benchmarks/structured.py` from `benchmarks/results/structured.json`; do not edit by",
            "hand. Each case is `cohfipy run models/riser.py --scene KIND --set perturbation=1e-4` with the",
            "settings in its name, run as a process on this 2-core machine. Values are means ± std from 1 s (or",
            "half a shorter run) to the end (1–2 s for 2-s runs, 1–4 s for the 4-s ones); 'halves agree' when",
            "the means of its two halves differ by less",
            "than the std (or 0.1 % of the mean, for a state that does not fluctuate) for f_agg, J_s and θ. "
            "Wall time and peak memory are the process's.", "",
            *([PRE_FIX, ""] if any(map(pre_fix, results.values())) else []),
            table(results), ""]
    for name, label in (("structured_histories.png", "histories and time steps"),
                        ("structured_snapshots.png", "snapshots")):
        if os.path.exists(os.path.join(HERE, "results", name)):
            text.append(f"![{label}](../benchmarks/results/{name})")
    text.append("")
    with open(path, "w") as f:
        f.write("\n".join(text))


def compact(obj, digits=6):
    """``obj`` with every float of a case's series and snapshot rounded to ``digits`` significant
    digits (what the figures and tables can show): the JSON of every structured run stays small
    enough to keep in the repository. The statistics keep their full precision."""
    def rounded(x):
        if isinstance(x, float):
            return float(f"{x:.{digits}g}")
        if isinstance(x, list):
            return [rounded(v) for v in x]
        if isinstance(x, dict):
            return {k: rounded(v) for k, v in x.items()}
        return x

    if isinstance(obj, dict) and "cases" in obj:
        return {**obj, "cases": {n: {k: (rounded(v) if k in ("series", "snapshot") else v) for k, v in c.items()}
                                 for n, c in obj["cases"].items()}}
    return obj


def _terminate_as_interrupt():
    """SIGTERM (a scheduler's time limit, `kill`) ends the benchmark as Ctrl-C does, through the
    finally that ends its child run."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def _write(data, path):
    """The JSON, compacted, replaced whole (a reader never sees half of it)."""
    with open(path + ".tmp", "w") as f:
        json.dump(compact(data), f, separators=(",", ":"))
    os.replace(path + ".tmp", path)


def merge(data, paths) -> list:
    """Copy into ``data`` each case of the structured.json files ``paths`` that is a run since the
    sign fix (it records its commit) and differs from this JSON's; the names taken."""
    taken = []
    for other in paths:
        with open(other) as f:
            cases = json.load(f)["cases"]
        for name, case in cases.items():
            mine = data["cases"].get(name)
            if pre_fix(case) or case == mine:
                continue
            data["cases"][name] = case
            taken.append(name)
    return taken


def main(argv=None):
    _terminate_as_interrupt()
    ap = parser(__doc__)
    ap.add_argument("--only", nargs="*", default=None, help="case names (see --list)")
    ap.add_argument("--kind", choices=("1d", "2d", "3d"), default=None)
    ap.add_argument("--end-time", type=float, default=2.0)
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--redraw", action="store_true", help="only redraw figures and the table from the JSON")
    ap.add_argument("--keep", default=None, help="keep each case's frames and checkpoints in KEEP/NAME")
    ap.add_argument("--limit", type=float, default=None, help="stop a case after LIMIT wall seconds (recorded "
                                                              "as failed, with where it was)")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="take into this JSON the cases of these structured.json files (runs made in other "
                         "worktrees) that record a commit and differ from this JSON's, then redraw")
    args = parse(ap, argv)
    if args.list:
        print("\n".join(f"{n}: {c[0]} {' '.join(c[1])}" + (f" end_time={c[2]:g}" if len(c) > 2 else "")
                        for n, c in CASES.items()))
        return 0
    path = os.path.join(args.out, "structured.json")
    data = json.load(open(path)) if os.path.exists(path) else {"machine": machine(), "cases": {}}
    if args.merge:
        bad = [p for p in args.merge if not os.path.isfile(p)]
        if bad:
            ap.error(f"--merge: no such file {bad[0]!r} (a structured.json of another checkout)")
        try:
            taken = merge(data, args.merge)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            ap.error(f"--merge: not a structured.json ({type(exc).__name__}: {exc})")
        print(f"merged {len(taken)} cases: {' '.join(taken) or '(none newer)'}")
        _write(data, path)
    elif not args.redraw:
        names = args.only or [n for n, (k, *_) in CASES.items() if args.kind in (None, k) and k != "3d"]
        for name in names:
            if name not in CASES:
                raise SystemExit(f"unknown case {name!r}; --list shows them")
            print(f"{name} ...", flush=True)
            r = run_case(name, args.end_time, args.keep, args.limit)
            # re-read before writing: another run of this benchmark may have added cases meanwhile
            data = json.load(open(path)) if os.path.exists(path) else {"cases": {}}
            data["cases"][name], data["machine"] = r, machine()
            _write(data, path)
            print(f"  {r.get('failed') or ''} {r['wall_time']:.0f} s", flush=True)
    ordered = {n: data["cases"][n] for n in CASES if n in data["cases"]}
    draw(ordered, args.out)
    write_doc(ordered, doc_path(args.out, "structured.md"))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
