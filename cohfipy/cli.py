"""Command line: ``cohfipy run | sweep | closures | vcrit``.

Bad input (unknown parameter, value out of range, unknown closure, missing model file, malformed
``--set``) prints one line naming the parameter, the value and the allowed range, and exits with
status 2 before anything is written. Option names avoid FiPy's own (--petsc, --scipy, ...).
"""
from __future__ import annotations

import argparse
import os
import sys

from .errors import InputError, RunError

RESULT_ROWS = (
    ("agglomerate_fraction", "agglomerate fraction 2n2/(n1+2n2)", "-", "{:.5f}"),
    ("entrainment_rate", "entrainment rate J_s", "kg/m^2/s", "{:.5g}"),
    ("theta", "granular temperature T_s/m1", "m^2/s^2", "{:.4e}"),
    ("slip_singlet", "slip u_g - u_1", "m/s", "{:.5f}"),
    ("slip_doublet", "slip u_g - u_2", "m/s", "{:.5f}"),
    ("e_eff", "<e_eff>", "-", "{:.5f}"),
    ("s_agg", "S_agg", "-", "{:.5f}"),
    ("s_brk", "S_break", "-", "{:.5f}"),
    ("v_a_crit", "v_a,crit", "m/s", "{:.5g}"),
    ("v_b_crit", "v_b,crit", "m/s", "{:.5g}"),
    ("hamaker", "Hamaker constant A", "J", "{:.5g}"),
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def format_report(report: dict) -> str:
    lines = [f"cohfipy {report.get('scene_kind', '')} scene '{report.get('name', '')}', "
             f"solids fraction {report.get('solids_fraction')}, t = {report.get('end_time')} s"]
    for key, label, unit, fmt in RESULT_ROWS:
        if report.get(key) is not None:
            lines.append(f"  {label:<36} {fmt.format(report[key]):>12}  {unit}")
    changes = report.get("relative_change_last_quarter", {})
    worst = max(changes.values()) if changes else 0.0
    lines.append(f"  {'steady (change over last quarter)':<36} {str(report.get('steady')):>12}  ({worst:.1e})")
    return "\n".join(lines)


def _load(args):
    from .model import load_model
    from .params import apply_settings

    model = load_model(args.model)
    scene = apply_settings(model.scene, args.set or [])
    return model, scene


def cmd_run(args) -> int:
    from . import io, plots
    from .scenes import run_scene

    model, scene = _load(args)
    result = run_scene(scene, args.scene)
    if args.json != "-":
        print(format_report(result.report))
    if args.json:
        io.write_json(result.to_dict(series=args.series), args.json)
        if args.json != "-":
            print(f"  result written to {args.json}")
    if args.out:
        io.write_series_csv(result.time, result.series, os.path.join(args.out, f"{scene.name}_series.csv"))
        plots.time_series_figure(result.time, result.series, os.path.join(args.out, f"{scene.name}_series.png"))
        print(f"  time series and figure written to {args.out}")
    return 0


def cmd_sweep(args) -> int:
    from .sweep import run_sweep

    model, scene = _load(args)
    if model.sweep is None:
        raise InputError("MODEL", args.model, "defines no 'sweep = cohfipy.Sweep(...)'")
    out = args.out or os.path.join("results", model.sweep.name)
    rows = run_sweep(scene, model.sweep, kind=args.scene, jobs=args.jobs, out_dir=out,
                     progress=not args.no_progress)
    keys = list(model.sweep.grid)
    cols = ["agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet", "steady"]
    print(" ".join(f"{k.split('.')[-1]:>16}" for k in keys + cols))
    for r in rows:
        print(" ".join(f"{r[k]:>16.6g}" if isinstance(r[k], float) else f"{str(r[k]):>16}" for k in keys + cols))
    print(f"results: {out}/{model.sweep.name}.csv, .json and figures "
          + ", ".join(f"{f.name}.png" for f in model.sweep.figures))
    return 0


def cmd_closures(args) -> int:
    from . import closures

    current = None
    for rec in closures.records():
        if rec.kind != current:
            current = rec.kind
            print(f"{rec.kind}  (default: {closures.KINDS[rec.kind]})")
        print(f"  {rec.name:<28} {rec.description}" + ("" if rec.origin == "built-in" else f"  [{rec.origin}]"))
    return 0


def cmd_vcrit(args) -> int:
    from . import cli_vcrit

    return cli_vcrit.run(args)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cohfipy", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def model_args(p):
        p.add_argument("model", help="model script defining 'scene' (e.g. models/riser.py)")
        p.add_argument("--scene", default="homogeneous", help="solver: homogeneous (default)")
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a parameter by dotted key, e.g. cohesion.v_a_crit=0.0059 (repeatable)")

    p = sub.add_parser("run", help="run one scene and print the result table")
    model_args(p)
    p.add_argument("--json", metavar="PATH|-", help="write the JSON result (- for standard output)")
    p.add_argument("--series", action="store_true", help="include the time series in the JSON")
    p.add_argument("--out", metavar="DIR", help="write the time series CSV and figure here")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="run the model's sweep (Case I / Case II), write CSV, JSON, figures")
    model_args(p)
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<sweep name>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("closures", help="list every registered closure")
    p.set_defaults(func=cmd_closures)

    from . import cli_vcrit

    p = sub.add_parser("vcrit", help="critical velocity of agglomeration from a Hamaker constant (or inverse)")
    cli_vcrit.add_arguments(p)
    p.set_defaults(func=cmd_vcrit)
    return parser


def main(argv=None) -> int:
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as stop:   # --help, or a usage error already printed on one line
            return int(stop.code or 0)
        return args.func(args)
    except InputError as exc:
        print(f"cohfipy: error: {exc}", file=sys.stderr)
        return 2
    except RunError as exc:
        print(f"cohfipy: run failed: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
