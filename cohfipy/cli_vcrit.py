"""``cohfipy vcrit``: critical velocity of agglomeration from material properties, or its inverse.

    cohfipy vcrit --hamaker A [--d-min D] [--json PATH|-]   (v_a,crit for Hamaker constant A)
    cohfipy vcrit --v-crit V  [--d-min D] [--json PATH|-]   (the A that gives v_a,crit = V)
    material: [--E PA] [--nu NU] [--d DIAMETER] [--rho RHO] [--e-int E_INT] (seed Table 3 default)

SI units throughout (J, m, m/s, Pa, kg/m^3). Head-on collision of two identical spheres, seed
Section 2.2 corrected per MODEL.md s6 (see ``cohfipy.collision``); v_b,crit = 1.502 v_a,crit
(seed Table 2). ``--json -`` prints only the JSON document to stdout.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from . import collision
from .errors import InputError

PROG = "cohfipy vcrit"
DESCRIPTION = ("critical velocity of agglomeration v_a,crit from material properties, or the "
               "Hamaker constant for a given v_a,crit (SI units)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``vcrit`` options to parser (a subcommand parser or a stand-alone one)."""
    defaults = collision.Material()
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--hamaker", type=float, metavar="A",
                        help="Hamaker constant A [J]: compute v_a,crit")
    target.add_argument("--v-crit", type=float, metavar="V", dest="v_crit",
                        help="critical velocity of agglomeration [m/s]: compute A")
    parser.add_argument("--d-min", type=float, metavar="D", dest="d_min",
                        default=collision.D_MIN_DEFAULT,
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
    parser.add_argument("--rtol", type=float, default=1e-8,
                        help="relative tolerance of the result (default %(default)g)")
    parser.add_argument("--json", metavar="PATH", dest="json_path", default=None,
                        help="also write the result as JSON to PATH ('-': only JSON, to stdout)")


def compute(args) -> dict:
    """The result document for parsed args (raises InputError on bad input, before any work)."""
    material = collision.Material(d=args.d, rho=args.rho, E=args.E, nu=args.nu, e_int=args.e_int)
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
        "v_b_crit": collision.V_B_OVER_V_A * v_a_crit,
        "hamaker": hamaker,
        "d_min": args.d_min,
        "vdw_work": collision.vdw_work(hamaker=hamaker, material=material, d_min=args.d_min),
        "vdw_force_cap": collision.vdw_force(args.d_min, hamaker=hamaker, material=material,
                                             d_min=args.d_min),
        "rtol": args.rtol,
        "material": dataclasses.asdict(material),
        "units": {"v_a_crit": "m/s", "v_b_crit": "m/s", "hamaker": "J", "d_min": "m",
                  "vdw_work": "J", "vdw_force_cap": "N", "material": "SI"},
        "reference": "seed Sec. 2.2, Eqs. 29-35 corrected per MODEL.md s6; v_b/v_a from Table 2",
    }


def format_table(result: dict) -> str:
    """A short human-readable table of a ``compute`` result."""
    mat = result["material"]
    mark = lambda key: "  (given)" if result["given"] == key else ""  # noqa: E731
    rows = [
        ("Hamaker constant A", f"{result['hamaker']:.6g} J{mark('hamaker')}"),
        ("cut-off D_min", f"{result['d_min'] * 1e9:.4g} nm"),
        ("v_a,crit", f"{result['v_a_crit'] * 100:.6g} cm/s{mark('v_a_crit')}"),
        ("v_b,crit = 1.502 v_a,crit", f"{result['v_b_crit'] * 100:.6g} cm/s"),
        ("vdW work W, cap F(D_min)",
         f"{result['vdw_work']:.4g} J, {result['vdw_force_cap']:.4g} N"),
        ("material", f"d = {mat['d'] * 1e6:g} um, rho = {mat['rho']:g} kg/m^3, "
                     f"E = {mat['E']:g} Pa, nu = {mat['nu']:g}, e_int = {mat['e_int']:g}"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)


def run(args) -> int:
    """Run ``cohfipy vcrit`` for parsed args; InputError propagates to the caller."""
    result = compute(args)
    text = json.dumps(result, indent=2)
    if args.json_path == "-":
        print(text)
        return 0
    print(f"{PROG}: head-on collision of two identical spheres")
    print(format_table(result))
    if args.json_path is not None:
        with open(args.json_path, "w", encoding="utf-8") as stream:
            stream.write(text + "\n")
    return 0


class _OneLineParser(argparse.ArgumentParser):
    """Reports a usage error as one line, like an InputError (the usage is in --help)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv=None) -> int:
    """Stand-alone entry point: bad input gives one line on stderr and exit status 2.

    A negative value in exponent notation must be attached: ``--hamaker=-1e-19`` (argparse reads
    ``-1e-19`` alone as an option).
    """
    parser = _OneLineParser(prog=PROG, description=DESCRIPTION)
    add_arguments(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, or a usage error already printed on one line
        return int(stop.code or 0)
    try:
        return run(args)
    except InputError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
