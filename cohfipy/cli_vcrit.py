"""``cohfipy vcrit``: critical velocity of agglomeration from material properties, or its inverse.

    cohfipy vcrit --hamaker A [--d-min D] [--json PATH|-]   (v_a,crit for Hamaker constant A)
    cohfipy vcrit --v-crit V  [--d-min D] [--json PATH|-]   (the A that gives v_a,crit = V)
    material: [--E PA] [--nu NU] [--d DIAMETER] [--rho RHO] [--e-int E_INT] (seed Table 3 default)

SI units throughout (J, m, m/s, Pa, kg/m^3). Head-on collision of two identical spheres, seed
Section 2.2 corrected per docs/model.md §8 (see ``cohfipy.collision``); v_b,crit = 1.502 v_a,crit
(seed Table 2; ``--v-b-ratio`` changes it). ``--json -`` prints only the JSON document to stdout.
Every option has the range of the scene parameter it stands for (``--set``; cohfipy.params).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

from .errors import InputError
from .params import D_MIN_DEFAULT, Cohesion, Particles, check_rtol
from .report import unit, units_of

PROG = "cohfipy vcrit"
DESCRIPTION = ("critical velocity of agglomeration v_a,crit from material properties, or the "
               "Hamaker constant for a given v_a,crit (SI units)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``vcrit`` options to parser (a subcommand parser or a stand-alone one)."""
    defaults = Particles()   # the collision model's material defaults are the scene's particles
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--hamaker", type=float, metavar="A",
                        help="Hamaker constant A [J]: compute v_a,crit")
    target.add_argument("--v-crit", type=float, metavar="V", dest="v_crit",
                        help="critical velocity of agglomeration [m/s]: compute A")
    parser.add_argument("--d-min", type=float, metavar="D", dest="d_min",
                        default=D_MIN_DEFAULT,
                        help="vdW cut-off separation D_min [m] (default %(default)g)")
    parser.add_argument("--E", type=float, dest="E", metavar="PA", default=defaults.E,
                        help="Young's modulus [Pa] (default %(default)g, seed Table 3)")
    parser.add_argument("--nu", type=float, default=defaults.nu,
                        help="Poisson ratio [-] (default %(default)g)")
    parser.add_argument("--d", type=float, dest="d", metavar="DIAMETER", default=defaults.d,
                        help="particle diameter [m] (default %(default)g)")
    parser.add_argument("--rho", type=float, default=defaults.rho,
                        help="particle density [kg/m^3] (default %(default)g)")
    parser.add_argument("--e-int", type=float, dest="e_int", default=defaults.e_int,
                        help="intrinsic coefficient of restitution [-] (default %(default)g)")
    parser.add_argument("--v-b-ratio", type=float, dest="v_b_ratio", default=Cohesion().v_b_ratio,
                        help="v_b,crit / v_a,crit [-] (default %(default)g, seed Table 2)")
    parser.add_argument("--rtol", type=float, default=1e-8,
                        help="relative tolerance of the result (default %(default)g)")
    parser.add_argument("--json", metavar="PATH", dest="json_path", default=None,
                        help="also write the result as JSON to PATH ('-': only JSON, to stdout)")


OPTION_OF = {"particles.d": "--d", "particles.rho": "--rho", "particles.E": "--E", "particles.nu": "--nu",
             "particles.e_int": "--e-int", "cohesion.v_b_ratio": "--v-b-ratio", "e_int": "--e-int",
             "cohesion.hamaker": "--hamaker", "cohesion.v_a_crit": "--v-crit", "v_a_crit": "--v-crit",
             "cohesion.d_min": "--d-min", "rtol": "--rtol"}


def compute(args) -> dict:
    """The result document for parsed args (raises InputError on bad input, before any work)."""
    try:
        return _compute(args)
    except InputError as exc:   # name the option the user typed, not the dataclass field
        raise InputError(OPTION_OF.get(exc.parameter, exc.parameter), exc.value, exc.allowed) from None


def _compute(args) -> dict:
    from . import collision   # scipy.integrate/optimize: only when vcrit really runs

    # the ranges of --set (cohfipy.params) for every option, before any work
    material = collision.Material(d=args.d, rho=args.rho, E=args.E, nu=args.nu, e_int=args.e_int)
    Cohesion(v_b_ratio=args.v_b_ratio, d_min=args.d_min, hamaker=args.hamaker, v_a_crit=args.v_crit)
    check_rtol("rtol", args.rtol)
    if args.v_crit is not None:
        hamaker = collision.hamaker_for_critical_velocity(args.v_crit, material=material,
                                                          d_min=args.d_min, rtol=args.rtol)
        # report the forward value at the solved A, as a check of the inverse
        v_a_crit = collision.critical_velocity(hamaker=hamaker, material=material,
                                               d_min=args.d_min, rtol=args.rtol)
        given = "v_a_crit"
    else:
        hamaker = args.hamaker
        v_a_crit = collision.critical_velocity(hamaker=hamaker, material=material,
                                               d_min=args.d_min, rtol=args.rtol)
        given = "hamaker"
    return {
        "given": given,
        "v_a_crit": v_a_crit,
        "v_b_crit": args.v_b_ratio * v_a_crit,
        "v_b_ratio": args.v_b_ratio,
        "hamaker": hamaker,
        "d_min": args.d_min,
        "vdw_work": collision.vdw_work(hamaker=hamaker, material=material, d_min=args.d_min),
        "vdw_force_cap": collision.vdw_force(args.d_min, hamaker=hamaker, material=material,
                                             d_min=args.d_min),
        "rtol": args.rtol,
        "material": dataclasses.asdict(material),
        "units": {**units_of(("v_a_crit", "v_b_crit", "v_b_ratio", "hamaker", "d_min", "vdw_work", "vdw_force_cap",
                              "rtol")),
                  "material": {**{k: unit(f"particles.{k}") for k in ("d", "rho", "E", "nu", "e_int")},
                               "roughness": unit("cohesion.roughness")}},
        "reference": "seed Sec. 2.2, Eqs. 29-35 corrected per docs/model.md §8; v_b/v_a from Table 2",
    }


def format_table(result: dict) -> str:
    """A short human-readable table of a ``compute`` result."""
    mat = result["material"]
    mark = lambda key: "  (given)" if result["given"] == key else ""  # noqa: E731
    rows = [
        ("Hamaker constant A", f"{result['hamaker']:.6g} J{mark('hamaker')}"),
        ("cut-off D_min", f"{result['d_min'] * 1e9:.4g} nm"),
        ("v_a,crit", f"{result['v_a_crit'] * 100:.6g} cm/s{mark('v_a_crit')}"),
        (f"v_b,crit = {result['v_b_ratio']:g} v_a,crit", f"{result['v_b_crit'] * 100:.6g} cm/s"),
        ("vdW work W, cap F(D_min)",
         f"{result['vdw_work']:.4g} J, {result['vdw_force_cap']:.4g} N"),
        ("material", f"d = {mat['d'] * 1e6:g} um, rho = {mat['rho']:g} kg/m^3, "
                     f"E = {mat['E']:g} Pa, nu = {mat['nu']:g}, e_int = {mat['e_int']:g}"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)


def run(args) -> int:
    """Run ``cohfipy vcrit`` for parsed args; InputError propagates to the caller."""
    from . import io

    if args.json_path is not None:
        io.check_output_file(args.json_path, "--json")   # before the work, not after
    result = compute(args)
    if args.json_path == "-":
        io.write_json(result, "-")
        return 0
    print(f"{PROG}: head-on collision of two identical spheres")
    print(format_table(result))
    if args.json_path is not None:
        io.write_json(result, args.json_path)
    return 0


def main(argv=None) -> int:
    """Stand-alone entry point (``python -m cohfipy.cli_vcrit``), with the exit statuses and
    one-line errors of ``cohfipy`` (cohfipy.cli)."""
    from .cli_common import Parser, attach_negative_numbers, guarded

    def work():
        parser = Parser(prog=PROG, description=DESCRIPTION)
        add_arguments(parser)
        try:
            args = parser.parse_args(attach_negative_numbers(list(sys.argv[1:] if argv is None else argv)))
        except SystemExit as stop:  # --help, or a usage error already printed on one line
            return int(stop.code or 0)
        return run(args)

    return guarded(work, PROG, console=argv is None)


if __name__ == "__main__":
    sys.exit(main())
