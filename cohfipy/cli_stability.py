"""``cohfipy stability MODEL``: is the uniform state of the periodic box stable, and which scene does it need?

    cohfipy stability models/riser.py [--set KEY=VALUE ...] [--json PATH|-] [--out DIR]
    cohfipy stability models/case2.py          (also the map over phi x v_a,crit, the cases marked)

Prints, per side of a drag jump and per basis (the field grid, the continuum), the fastest
admissible mode of each family (growth rate, e-folds over the run, phase speed, wavelength), the
smallest unstable box, the mechanism of the fastest mode and the scene ``--scene auto`` runs. The
JSON carries all of it (growth_rate, wavevector, stable: the deciding branch's verdict, and
own_branch_stable, scene, scene_reason, phase_speed, the dominant eigenvector, the growth-rate
curves); ``--out DIR`` (default results/<name>_stability) gets the JSON and the figures: growth
rate against |k| per family, and for a model with a sweep over solids_fraction and
cohesion.v_a_crit the stability map.
"""
from __future__ import annotations

import contextlib
import os

import numpy as np

from .errors import RunError

MAP_PHI = 13        # map points along phi (log-spaced over the sweep's range)
MAP_V = 6           # ... along v_a,crit (linear)


def format_table(rep: dict, name: str) -> str:
    box = rep["box"]
    size = " x ".join(f"{1e3 * s:.3f}" for s in box["size"])
    lines = [f"cohfipy stability '{name}': box {size} mm, {' x '.join(map(str, box['cells']))} cells, "
             f"run of {rep['end_time']:g} s"]
    head = (f"    {'basis':<10} {'family':<11} {'mode (i,j,l)':<13} {'growth [1/s]':>12} {'e-folds':>8} "
            f"{'phase speed [m/s]':>18} {'wavelength [mm]':>16} {'growing':>8}")
    for side in rep["sides"]:
        lines.append(f"  {side['label']}")
        lines.append(head)
        for basis in ("grid", "continuum"):
            for family, m in side[basis]["families"].items():
                lines.append(f"    {basis:<10} {family:<11} {str(tuple(m['index'])):<13} {m['growth_rate']:>12.4g} "
                             f"{m['growth_rate'] * rep['end_time']:>8.3g} {m['phase_speed_lab']:>18.4g} "
                             f"{1e3 * m['wavelength']:>16.4g} {m['growing_modes']:>8}")
            box_ = side[basis]["smallest_unstable_box"]
            txt = ", ".join(f"{k} {1e3 * v:.3g} mm" if v is not None else f"{k}: none" for k, v in box_.items())
            lines.append(f"    {basis:<10} smallest unstable box: {txt}")
    mech = rep.get("mechanism")
    if mech:
        rates = ", ".join(f"{k.replace('_', ' ')} {v:.3g}" for k, v in mech["growth_rate"].items())
        lines.append(f"  mechanism ({mech['family']} modes, growth rate [1/s]: {rates}): {mech['verdict']}")
    lines.append(f"  scene (auto): {rep['scene']}: {rep['scene_reason']}")
    if rep.get("warning"):
        lines.append(f"  warning: {rep['warning']}")
    return "\n".join(lines)


def run(args) -> int:
    from . import io
    from .cli_common import load

    model, scene = load(args)
    if scene.gas is None:
        from .errors import InputError

        raise InputError("gas", None, "the stability of the riser's uniform state needs a gas phase")
    quiet = args.json == "-"
    json_path = io.check_output_file(args.json, "--json") if args.json not in (None, "-") else args.json
    from .stability.analysis import check_modes

    check_modes(scene.box)    # before any folder is made
    sweep = model.sweep
    mapped = sweep is not None and not args.no_map and {"solids_fraction", "cohesion.v_a_crit"} <= set(sweep.grid)
    with contextlib.ExitStack() as stack:
        executor = None
        if args.executor is not None:
            from . import executors

            executors.check(args.executor)
            if mapped:   # connected (or refused) before any work or folder
                executor = stack.enter_context(executors.open_executor(args.executor))
        return _report(args, model, scene, quiet, json_path, mapped, executor)


def _report(args, model, scene, quiet, json_path, mapped, executor) -> int:
    from . import io
    from .stability.analysis import analyse

    # --json - asks for the answer on standard output: no folder unless --out is given too
    out = None if quiet and args.out is None else io.check_output_dir(
        args.out if args.out is not None else os.path.join("results", f"{scene.name}_stability"), "--out")
    rep = analyse(scene)
    rep["name"] = scene.name
    if not quiet:
        print(format_table(rep, scene.name), flush=True)
    document = {**rep, "units": {"growth_rate": "s^-1", "wavevector": "m^-1", "phase_speed": "m s^-1",
                                 "frequency": "rad s^-1", "wavelength": "m", "box.size": "m"}}
    if mapped:
        document["map"] = stability_map(scene, model.sweep, out, quiet, executor)
    if args.options:
        from .stability.analysis import option_sensitivity

        document["options"] = rows = option_sensitivity(scene)
        if not quiet:
            print("  the model's options (fastest admissible growth rate [1/s]; the scene's own branch):")
            print(f"    {'option':<28} {'value':<14} {'f_agg':>8} {'grid':>10} {'continuum':>10} {'auto':>12}")
            for r in rows:
                print(f"    {r['option']:<28} {str(r['value']):<14} {r['agglomerate_fraction']:>8.4f} "
                      f"{r['growth_rate_grid']:>10.4g} {r['growth_rate_continuum']:>10.4g} {r['scene_auto']:>12}")
    if json_path:
        io.write_json(document, json_path)
    if out is None:
        return 0
    from . import plots

    plots.growth_rate_figure(rep, os.path.join(out, f"{scene.name}_growth_rate.png"),
                             title=f"{scene.name}: growth rate of the admissible modes")
    io.write_json(document, os.path.join(out, f"{scene.name}_stability.json"))
    if not quiet:
        print(f"  JSON and figures written to {out}")
    return 0


def _lines_on(executor, fn, lines) -> list:
    """``fn(*line)`` for every line, in order: here, or on ``executor`` with a lost worker's line
    submitted again (executors.run_all); a line that fails stops the map with what failed."""
    if executor is None:
        return [fn(*line) for line in lines]
    from .executors import run_all

    done, failures = [None] * len(lines), []
    run_all(executor, lambda i: executor.submit(fn, *lines[i]), len(lines),
            done.__setitem__, lambda i, why: failures.append(why))
    if failures:
        raise RunError(f"{len(failures)} of {len(lines)} lines of the stability map failed; first: {failures[0]}")
    return done


def stability_map(scene, sweep, out, quiet, executor=None) -> dict:
    """The map over the sweep's (phi, v_a,crit) range, its points marked; returns its JSON part.
    ``executor``: a concurrent.futures.Executor to spread the map's lines of constant v_a,crit over."""
    from . import io, plots
    from .stability.maps import plane, point_rows

    phis_case = sorted(set(sweep.grid["solids_fraction"]))
    v_case = sorted(set(sweep.grid["cohesion.v_a_crit"]))
    phis = np.geomspace(min(phis_case), max(phis_case), MAP_PHI)
    vs = np.linspace(min(v_case), max(v_case), MAP_V) if len(v_case) > 1 else np.array(v_case)
    scenes, points = plane(scene, phis, vs)
    case_scenes, case_points = plane(scene, phis_case, v_case)
    # one task a line of constant v_a,crit, its points one batched integration, with or without an
    # executor: a map is the same whichever runs it
    lines = [(scenes[i:i + len(phis)], points[i:i + len(phis)]) for i in range(0, len(scenes), len(phis))]
    lines += [(case_scenes[i:i + len(phis_case)], case_points[i:i + len(phis_case)])
              for i in range(0, len(case_scenes), len(phis_case))]
    done = _lines_on(executor, point_rows, lines)
    grid_rows = [r for rows in done[:len(vs)] for r in rows]
    case_rows = [r for rows in done[len(vs):] for r in rows]
    if not quiet:
        print(f"  the sweep's cases ({sweep.name}):")
        print(f"    {'phi':>9} {'v_a,crit [m/s]':>15} {'grid growth [1/s]':>18} {'continuum [1/s]':>16} "
              f"{'auto scene':>11}")
        for r in case_rows:
            print(f"    {r['solids_fraction']:>9.4g} {r['cohesion.v_a_crit']:>15.4g} {r['growth_rate_grid']:>18.4g} "
                  f"{r['growth_rate_continuum']:>16.4g} {r['scene_auto']:>11}"
                  + ("  (jump: the other branch grows)" if r["stability_warning"] else ""))
    if out is None:   # --json - alone: the map goes into the JSON only
        return {"points": grid_rows, "cases": case_rows}
    path = os.path.join(out, f"{sweep.name}_stability_map.png")
    plots.stability_map_figure(grid_rows, case_rows, scene.end_time, scene.numerics.auto_efolds, path,
                               title=f"{sweep.name}: stability of the uniform state on the box")
    io.write_csv(grid_rows, os.path.join(out, f"{sweep.name}_stability_map.csv"))
    return {"points": grid_rows, "cases": case_rows}


def add_arguments(p) -> None:
    p.add_argument("--json", metavar="PATH|-", help="write the JSON report (- for standard output only)")
    p.add_argument("--out", metavar="DIR", help="folder for the JSON and figures (default results/<name>_stability)")
    p.add_argument("--no-map", action="store_true", help="skip the (phi, v_a,crit) map of a sweep model")
    p.add_argument("--executor", metavar="SPEC", help="compute the map on dask://HOST:PORT, dask-local:N or mpi "
                                                      "(as cohfipy sweep --executor; docs/distributed.md)")
    p.add_argument("--options", action="store_true",
                   help="also: how the answer moves with each alternative of the model's options")


__all__ = ["add_arguments", "format_table", "run", "stability_map"]
