"""Command line: ``cohfipy run | sweep | closures | vcrit``.

Exit statuses: 0 done; 2 bad input (one line naming the parameter, the value and the allowed
range, before any work and with nothing written); 3 a run that failed (one line: what, where and
what was kept); 130 interrupted (Ctrl-C; one line saying what was kept); 143 SIGTERM, handled as
Ctrl-C; 141 the reader of the output went away (``cohfipy run ... | head``); 1 an internal error
(a bug: one line, and the traceback with COHFIPY_DEBUG=1). Option names avoid FiPy's own (--petsc, --scipy, ...).
"""
from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings

from .cli_common import Parser, attach_negative_numbers, guarded, load
from .errors import EXIT_BAD_INPUT, EXIT_OK, InputError

RESULT_ROWS = (   # key, display format (labels and units: cohfipy.report.QUANTITIES)
    ("agglomerate_fraction", "{:.5f}"), ("entrainment_rate", "{:.5g}"), ("theta", "{:.4e}"),
    ("slip_singlet", "{:.5f}"), ("slip_doublet", "{:.5f}"), ("e_eff", "{:.5f}"), ("s_agg", "{:.5f}"),
    ("s_brk", "{:.5f}"), ("v_a_crit", "{:.5g}"), ("v_b_crit", "{:.5g}"), ("hamaker", "{:.5g}"),
)


def format_report(report: dict) -> str:
    from .report import QUANTITIES

    lines = [f"cohfipy {report.get('scene', '')} scene '{report.get('name', '')}', "
             f"solids fraction {report.get('solids_fraction')}, t = {report.get('end_time')} s"
             + (f", {' x '.join(map(str, report['cells']))} cells, {report['steps']} steps, "
                f"{report['wall_time']:.1f} s" if "cells" in report else "")]
    for key, fmt in RESULT_ROWS:
        if report.get(key) is not None:
            label, unit = QUANTITIES[key]
            value = report[key]
            text = fmt.format(0.0 if value == 0 else value)   # never "-0.00000"
            lines.append(f"  {label:<36} {text:>12}  {unit}")
    if "phi_std" in report:
        lines.append(f"  {'phi non-uniformity std/mean':<36} {report['phi_std']:>12.3g}  -")
    changes = report.get("relative_change", {})
    worst = max(changes.values()) if changes else 0.0
    lines.append(f"  {'steady (change over last quarter)':<36} {str(report.get('steady')):>12}  ({worst:.1e})")
    if report.get("time_step"):
        ts = report["time_step"]
        total = sum(ts["limits"].values()) or 1
        by = ", ".join(f"{name} {100 * count / total:.0f} %" for name, count in ts["limits"].items())
        lines.append(f"  {'time step min / median / max':<36} {ts['dt_min']:.2e} / {ts['dt_median']:.2e} / "
                     f"{ts['dt_max']:.2e} s")
        lines.append(f"  {'time step set by':<36} {by}; {ts['retries']} retries"
                     + (f" (first: {ts['retry_reasons'][0]})" if ts["retry_reasons"] else ""))
        if ts.get("stalled_accepted"):
            lines.append(f"  {'steps accepted stalled':<36} {ts['stalled_accepted']} (worst residual "
                         f"{ts['stalled_worst_residual']:.2g}, numerics.stall_tolerance)")
    if report.get("scene_reason"):
        lines.append(f"  scene (auto): {report['scene_reason']}")
    if report.get("stability_warning"):
        lines.append(f"  warning: {report['stability_warning']}")
    for note in report.get("notes", []):
        lines.append(f"  note: {note}")
    return "\n".join(lines)


def cmd_run(args) -> int:
    from . import io
    from .scenes import run_scene

    from .scenes import FIELD_KINDS, check_scene, resolve

    model, scene = load(args)   # every parameter is checked here, before any folder is made
    check_scene(scene, args.scene)
    if args.restart is not None and args.scene not in FIELD_KINDS:
        raise InputError("--restart", args.restart, "only field scenes (--scene 1d|2d|3d) restart from a "
                                                    "checkpoint (--scene auto chooses afresh)")
    if args.restart is not None:
        from .fields import output
        from .fields.grid import Grid
        from .fields.run import restart_key

        grid = Grid.of(scene.box, args.scene)
        output.read_checkpoint(args.restart, output.checkpoint_meta(grid, restart_key(scene)))
    json_path = io.check_output_file(args.json, "--json") if args.json is not None else None
    out = io.check_output_dir(args.out, "--out") if args.out is not None else None
    quiet = json_path == "-"
    resolved = resolve(scene, args.scene)
    kind = resolved[0]
    field = kind in FIELD_KINDS
    if field:
        from .fields.checks import duration, estimate
        from .fields.grid import Grid

        seconds, steps = estimate(resolved[1], kind)
        cells = " x ".join(map(str, Grid.of(resolved[1].box, kind).cells))
        why = (f"--scene auto runs the {kind} scene: {resolved[2].reason}; " if resolved[2] is not None
               else f"the {kind} scene: ")
        # stderr, so that --json - keeps standard output for the JSON
        print(f"cohfipy: {why}about {duration(seconds)} here ({cells} cells, ~{steps} steps)"
              + ("; --scene homogeneous answers the uniform state in a second" if resolved[2] is not None else ""),
              file=sys.stderr, flush=True)
    else:
        from .params import ignored_by_homogeneous, parse_settings

        ignored = ignored_by_homogeneous([k for k, _ in parse_settings(args.set or [])], auto=args.scene == "auto")
        if ignored:
            warnings.warn(f"{', '.join(ignored)}: only the field scenes read "
                          f"{'this' if len(ignored) == 1 else 'these'}; the homogeneous scene "
                          + ("that --scene auto chose " if args.scene == "auto" else "") + "ignores "
                          + ("it" if len(ignored) == 1 else "them"), stacklevel=1)
    result = run_scene(scene, args.scene, out=out if field else None, restart=args.restart,
                       progress=field and not args.no_progress, resolved=resolved)
    if not quiet:
        print(format_report(result.report), flush=True)
    document = result.to_dict(series=args.series)
    if json_path:
        io.write_json(document, json_path)
        if not quiet:
            print(f"  result written to {json_path}")
    if out:
        from . import plots

        io.write_json(result.to_dict(series=True), os.path.join(out, f"{scene.name}.json"))
        io.write_series_csv(result.time, result.series, os.path.join(out, f"{scene.name}_series.csv"))
        title = f"{scene.name}: {kind} scene, solids fraction {scene.solids_fraction}"
        plots.time_series_figure(result.time, result.series, os.path.join(out, f"{scene.name}_series.png"),
                                 title=title)
        if field:
            plots.field_snapshot(result, os.path.join(out, f"{scene.name}_snapshot.png"), title=title)
        if not quiet:
            print(f"  result JSON, time series CSV and figures written to {out}"
                  + (" (frames: .pvd/.xdmf, checkpoint: _checkpoint.npz)" if field else ""))
    return EXIT_OK


def cmd_sweep(args) -> int:
    from . import io
    from .sweep import run_sweep

    from .params import apply_settings, check_jobs, parse_settings

    check_jobs(args.jobs)
    model, _ = load(args)
    if model.sweep is None:
        raise InputError("MODEL", args.model, "defines no 'sweep = cohfipy.Sweep(...)'")
    model.sweep.check_settings([key for key, _value in parse_settings(args.set or [])])
    scene = apply_settings(model.scene, args.set or [])
    model.sweep.check(scene, args.scene)   # every point's scene and figure, before any folder is made
    with contextlib.ExitStack() as stack:
        executor = None
        if args.executor is not None:
            from . import executors

            executors.check(args.executor)
            if args.jobs != 1:
                raise InputError("--jobs", args.jobs, "must be 1 with --executor (its workers run the points)")
            executor = stack.enter_context(executors.open_executor(args.executor))   # refused if it is not there
        out = io.check_output_dir(args.out if args.out is not None else os.path.join("results", model.sweep.name),
                                  "--out")
        rows = run_sweep(scene, model.sweep, kind=args.scene, jobs=args.jobs, out_dir=out,
                         progress=not args.no_progress, executor=executor)
    keys = list(model.sweep.grid)
    cols = ["agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet", "steady"]
    from .report import units_of

    units = units_of(keys + cols)
    print(" ".join(f"{k.split('.')[-1]:>16}" for k in keys + cols))
    print(" ".join(f"{'[' + units[k] + ']' if units.get(k) else '':>16}" for k in keys + cols))   # as the CSV's
    for r in rows:
        print(" ".join(f"{r[k]:>16.6g}" if isinstance(r.get(k), float) else f"{str(r.get(k)):>16}"
                       for k in keys + cols))
    print(f"results: {out}/{model.sweep.name}.csv, .json and figures "
          + ", ".join(f"{f.name}.png" for f in model.sweep.figures))
    return EXIT_OK


def cmd_closures(args) -> int:
    from . import closures

    current = None
    for rec in closures.records():
        if rec.kind != current:
            current = rec.kind
            print(f"{rec.kind}  (default: {closures.KINDS[rec.kind]})")
        print(f"  {rec.name:<28} {rec.description}" + ("" if rec.origin == "built-in" else f"  [{rec.origin}]"))
    return EXIT_OK


def cmd_vcrit(args) -> int:
    from . import cli_vcrit

    # its errors carry its own prefix, like argparse's errors of the subcommand
    return guarded(lambda: cli_vcrit.run(args), cli_vcrit.PROG)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    from .scenes import DEFAULT_KIND, SCENE_KINDS

    parser = Parser(prog="cohfipy", description="continuum simulation of lightly-cohesive particles in "
                                                 "gas-solid flows (see README.md)")
    parser.add_argument("--version", action="version", version=f"cohfipy {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")

    def model_args(p):
        p.add_argument("model", help="model script defining 'scene' (e.g. models/riser.py)")
        p.add_argument("--scene", default=DEFAULT_KIND, choices=SCENE_KINDS,
                       help="solver: auto (default: the homogeneous scene where the uniform state is "
                            "stable on the box, else the field scene it needs), homogeneous, or the periodic "
                            "fields 1d (vertical column), 2d (x-y), 3d on box.cells")
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a parameter by dotted key, e.g. cohesion.v_a_crit=0.0059 (repeatable)")

    p = sub.add_parser("run", help="run one scene and print the result table")
    model_args(p)
    p.add_argument("--json", metavar="PATH|-", help="write the JSON result (- for standard output)")
    p.add_argument("--series", action="store_true", help="include the time series in the JSON")
    p.add_argument("--out", metavar="DIR", help="write the result JSON, time-series CSV and figure here "
                                                 "(field scenes: also VTU/PVD and XDMF frames and checkpoints)")
    p.add_argument("--restart", metavar="FILE", help="continue a field scene from its checkpoint (.npz)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (field scenes)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="run the model's sweep (Case I / Case II), write CSV, JSON, figures")
    model_args(p)
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--executor", metavar="SPEC", help="run the points on dask://HOST:PORT (a dask scheduler), "
                                                      "dask-local:N (a LocalCluster started here) or mpi "
                                                      "(mpi4py.futures); docs/distributed.md")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<sweep name>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    from . import cli_stability

    p = sub.add_parser("stability", help="linear stability of the uniform state on the box, and the scene it needs")
    p.add_argument("model", help="model script defining 'scene' (and, for the map, a sweep over "
                                 "solids_fraction and cohesion.v_a_crit)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter by dotted key")
    cli_stability.add_arguments(p)
    p.set_defaults(func=cli_stability.run)

    p = sub.add_parser("closures", help="list every registered closure")
    p.set_defaults(func=cmd_closures)

    from . import cli_vcrit

    p = sub.add_parser("vcrit", help="critical velocity of agglomeration from a Hamaker constant (or inverse)")
    cli_vcrit.add_arguments(p)
    p.set_defaults(func=cmd_vcrit)
    return parser


USAGE = "usage: cohfipy {run,sweep,closures,vcrit} ... (cohfipy --help for more)"


def _main(argv: list) -> int:
    if not argv:
        print(USAGE, file=sys.stderr)
        return EXIT_BAD_INPUT
    from . import io

    io.forget_written()
    try:
        args = build_parser().parse_args(attach_negative_numbers(argv))
    except SystemExit as stop:   # --help, --version, or a usage error already printed on one line
        return int(stop.code or 0)
    return args.func(args)


def main(argv=None) -> int:
    """The ``cohfipy`` command. ``argv=None``: the process's own arguments (the console script),
    which also makes a Ctrl-C after the work is done harmless."""
    console = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    return guarded(lambda: _main(argv), "cohfipy", console=console)


if __name__ == "__main__":
    sys.exit(main())
