"""The stability of one scene's uniform state, and the scene it therefore needs.

``analyse(scene)`` linearises about the homogeneous steady state, scans every admissible mode
of the box per family on the field grid and in the continuum, finds the mechanism of the fastest
one by switching feedbacks off, and decides the scene (``--scene auto``):

* no admissible mode grows by more than ``numerics.auto_efolds`` e-folds over the run -> the
  homogeneous scene is the answer;
* only vertical modes grow -> the 1-D column;
* otherwise -> the 2-D plane.

Where the drag closure jumps at the scene's solid fraction (Koch-Hill-Benyahia at phi = 0.01,
Case I) it has no derivative there: both sides are analysed (phi and phi (1 + 1e-9), each with its
own steady state). The decision is the scene's own branch, the one the closure takes at phi and
infinitesimal disturbances keep (the fields snap cells within 1e-12 of phi onto it); where the
other branch is less stable the report says so (``warning``): a finite disturbance that carries
cells across the jump meets it.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .linear import Linearization, base_state
from .modes import FAMILIES, BASES, fastest as fastest_admissible, mode_at, scan, smallest_unstable

JUMP_PROBE = 1e-9   # relative offset of phi that probes a closure's jump [-]


def drag_jumps(scene) -> bool:
    """Whether the scene's drag closure is discontinuous in phi at the scene's solid fraction."""
    from ..physics import Physics

    ph = Physics(scene)
    phi = scene.solids_fraction
    slip = 0.3
    lo, hi = (ph.drag(p, p, slip, ph.d_1, ph.rho_g, ph.mu_g) for p in (phi * (1 - JUMP_PROBE), phi * (1 + JUMP_PROBE)))
    lo, hi = float(np.real(lo)), float(np.real(hi))
    return abs(hi - lo) > 1e-6 * max(abs(lo), abs(hi))


def sides(scene) -> list:
    """[(label, scene)]: the scene itself, and across a drag jump the scene just above it."""
    phi = scene.solids_fraction
    if not drag_jumps(scene):
        return [(f"phi = {phi:g}", scene)]
    above = dataclasses.replace(scene, solids_fraction=phi * (1 + JUMP_PROBE))
    return [(f"phi = {phi:g} (the drag law's branch at phi)", scene),
            (f"phi = {phi:g} (1 + {JUMP_PROBE:g}) (the drag law's other branch)", above)]


def _basis_report(lin, box, basis, end_time) -> dict:
    families = {}
    worst = None
    for family in FAMILIES:
        sc = scan(lin, box, family, basis)
        i = sc.fastest()
        if i is None:
            continue
        mode = mode_at(lin, box, family, sc.index[i], basis)
        families[family] = mode.to_dict()
        families[family]["growing_modes"] = int(np.sum(sc.s.real > 0))
        families[family]["curve"] = {"k": np.linalg.norm(sc.k, axis=1).tolist(), "growth_rate": sc.s.real.tolist()}
        if worst is None or mode.growth_rate > worst.growth_rate:
            worst = mode
    return {"stable": worst is None or worst.growth_rate <= 0.0, "fastest": worst, "families": families,
            "efolds": None if worst is None else worst.growth_rate * end_time,
            "smallest_unstable_box": {"height": smallest_unstable(lin, box, 1, basis),
                                      "width": smallest_unstable(lin, box, 0, basis) if box.cells[0] > 2 else None}}


def mechanism(scene, base, box, family, basis) -> dict:
    """The fastest growth rate of ``family`` [s^-1] with feedbacks switched off, and the verdict:
    drag-inertia (grows with theta and the population frozen: the classic two-fluid instability),
    granular temperature (cooling) feedback (decays once theta is frozen), aggregation feedback
    (decays once the population is frozen)."""
    rates = {}
    for name, kw in (("full", {}), ("theta_frozen", {"freeze_theta": True}),
                     ("population_frozen", {"freeze_population": True}),
                     ("two_fluid", {"freeze_theta": True, "freeze_population": True})):
        lin = Linearization(scene, base, **kw)
        rates[name] = float(np.nanmax(scan(lin, box, family, basis).s.real))
    full = rates["full"]
    if full <= 0:
        verdict = "no growing mode"
    elif rates["two_fluid"] > 0.5 * full:
        verdict = ("drag-inertia: the mode grows with theta and the population frozen (the classic "
                   "two-fluid density-wave instability)")
    elif rates["theta_frozen"] <= 0 < rates["population_frozen"]:
        verdict = "granular-temperature feedback: the mode decays once theta is frozen (cooling-driven)"
    elif rates["population_frozen"] <= 0 < rates["theta_frozen"]:
        verdict = "aggregation feedback: the mode decays once aggregation and breakage are frozen"
    else:
        verdict = "coupled: no single feedback switched off removes it"
    return {"family": family, "growth_rate": rates, "verdict": verdict}


#: the most oblique modes (i, j) of a grid the analysis scans: (NX/2)(NY/2) of them, each an
#: eigenproblem of a few microseconds' worth, so a 2000 x 2000 grid takes a minute; beyond it the
#: scan would take hours and its mode list gigabytes
MAX_MODES = 1_000_000


def check_modes(box):
    """Refuse (InputError, exit 2) a box whose grid has more admissible modes than MAX_MODES."""
    from ..errors import InputError

    modes = ((int(box.cells[0]) - 1) // 2) * ((int(box.cells[1]) - 1) // 2)
    if modes > MAX_MODES:
        raise InputError("box.cells", ",".join(map(str, box.cells)),
                         f"gives {modes:,} oblique modes to scan; the stability analysis takes up to "
                         f"{MAX_MODES:,} (NX x NY up to about 2000 x 2000)")


def analyse(scene, *, with_mechanism: bool = True) -> dict:
    """The stability report of ``scene`` (JSON-ready; units in the key names' docs of docs/stability.md)."""
    check_modes(scene.box)
    box, end_time = scene.box, scene.end_time
    num = scene.numerics
    out_sides = []
    for label, side in sides(scene):
        base = base_state(side)
        lin = Linearization(side, base)
        entry = {"label": label, "solids_fraction": side.solids_fraction, "base_state": dataclasses.asdict(base)}
        for basis in BASES:
            entry[basis] = _basis_report(lin, box, basis, end_time)
        entry["_base"], entry["_scene"] = base, side
        out_sides.append(entry)
    own = out_sides[0]
    rep = own[num.stability_basis]
    worst, base, mech_scene = rep["fastest"], own.pop("_base"), own.pop("_scene")
    growth = {f: m["growth_rate"] for f, m in rep["families"].items()}
    others, other_sides = [], []
    for other in out_sides[1:]:
        other_sides.append((other.pop("_scene"), other.pop("_base")))
        o = other[num.stability_basis]
        others.append(({f: m["growth_rate"] for f, m in o["families"].items()}, o["fastest"]))
    growing, worst, warning, across = branch_rule(scene, growth, worst, others)
    if across:   # the mechanism is the other branch's, about its own steady state
        mech_scene, base = other_sides[[m for _, m in others].index(worst)]
    kind, reason = choose(growing, worst, end_time, num, box)
    reason += ACROSS if across else ""
    report = {"scene": kind, "scene_reason": reason, "basis": num.stability_basis,
              # the deciding mode's verdict (across a drag jump with auto_branches = both, the other
              # branch's), and the closure's own branch's alone
              "stable": worst is None or worst.growth_rate <= 0.0, "own_branch_stable": rep["stable"],
              "growth_rate": None if worst is None else worst.growth_rate,
              "wavevector": None if worst is None else list(worst.wavevector),
              "fastest_mode": None if worst is None else worst.to_dict(),
              "phase_speed": None if worst is None else worst.phase_speed,
              "efolds": None if worst is None else worst.growth_rate * end_time,
              "auto_efolds": num.auto_efolds, "end_time": end_time,
              "warning": warning, "box": {"size": list(box.size), "cells": list(box.cells)}, "sides": out_sides}
    if with_mechanism and worst is not None and worst.growth_rate > 0:
        report["mechanism"] = mechanism(mech_scene, base, box, worst.family, num.stability_basis)
    for entry in out_sides:
        for basis in BASES:
            fastest = entry[basis].pop("fastest")
            entry[basis]["fastest"] = None if fastest is None else fastest.to_dict()
    return report


ACROSS = (" on the drag law's other branch, across its jump at phi (numerics.auto_branches = both: a seeded "
          "field carries cells across it at once)")


def branch_rule(scene, growth, fastest, others) -> tuple:
    """(growing families, deciding mode, warning, across) from the scene's own branch (``growth``:
    {family: fastest growth rate [s^-1]}, ``fastest``: its fastest mode) and, across a drag jump,
    the ``others`` [(growth, fastest)]. A less stable other branch gives the warning; with
    numerics.auto_branches = "both" its growing families also decide, and its mode is reported."""
    num, end_time = scene.numerics, scene.end_time

    def past(g):
        return [f for f in FAMILIES if f in g and g[f] * end_time > num.auto_efolds]

    growing, warning, across = past(growth), None, False
    for other_growth, mode in others:
        if mode is None or mode.growth_rate <= 0 or (fastest is not None and mode.growth_rate <= fastest.growth_rate):
            continue
        warning = (f"phi = {scene.solids_fraction:g} sits on the drag law's jump: across it the uniform "
                   f"state grows at {mode.growth_rate:.3g} s^-1 ({mode.family} {tuple(mode.index)}), so a "
                   f"finite disturbance that carries cells across the jump splits it")
        if num.auto_branches == "both" and past(other_growth):
            growing = [f for f in FAMILIES if f in growing or f in past(other_growth)]
            fastest, across = mode, True
    return growing, fastest, warning, across


def choose(growing, worst, end_time, num, box) -> tuple:
    """(scene kind, reason) from the families whose fastest mode grows past the threshold."""
    basis = "on the field grid" if num.stability_basis == "grid" else "in the continuum"
    if worst is None:
        return "homogeneous", "the box admits no mode"
    what = (f"fastest admissible mode {basis}: {worst.family} {tuple(worst.index)}, growth rate "
            f"{worst.growth_rate:.3g} s^-1, {worst.growth_rate * end_time:.3g} e-folds in {end_time:g} s")
    if not growing:
        return "homogeneous", f"uniform state stable to within {num.auto_efolds:g} e-folds ({what})"
    if growing == ["vertical"] or box.cells[0] == 1:
        return "1d", f"only vertical modes grow ({what})"
    return "2d", f"{', '.join(growing)} modes grow ({what})"


@dataclasses.dataclass(frozen=True)
class Decision:
    """What ``--scene auto`` runs, and why."""

    kind: str                 # homogeneous, 1d or 2d
    reason: str
    growth_rate: float | None   # of the fastest admissible mode [s^-1]
    wavevector: list | None     # its k [m^-1]
    warning: str | None         # the other side of a drag jump, when less stable

    def report(self) -> dict:
        return {"scene": self.kind, "scene_reason": self.reason, "growth_rate": self.growth_rate,
                "wavevector": self.wavevector, "stability_warning": self.warning}


def decide(scene, result=None) -> Decision:
    """The scene ``--scene auto`` needs (the rule of this module's docstring), from the admissible
    modes on ``numerics.stability_basis``; ``result``: the scene's homogeneous run, if done."""
    num, box, end_time = scene.numerics, scene.box, scene.end_time
    from .. import homogeneous

    steady, own, others = True, None, []
    for n, (_, side) in enumerate(sides(scene)):
        res = result if (n == 0 and result is not None) else homogeneous.run(side)
        steady = steady and bool(res.report.get("steady", True))
        lin = Linearization(side, base_state(side, res))
        best = None
        fam_growth = {}
        for family in FAMILIES:
            sc = scan(lin, box, family, num.stability_basis)
            i = sc.fastest()
            if i is None:
                continue
            fam_growth[family] = float(sc.s[i].real)
            if best is None or sc.s[i].real > best[0]:
                best = (float(sc.s[i].real), family, sc.index[i])
        mode = None if best is None else mode_at(lin, box, best[1], best[2], num.stability_basis)
        if n == 0:
            own = (fam_growth, mode)
        else:
            others.append((fam_growth, mode))
    growing, fastest, warning, across = branch_rule(scene, *own, others)
    kind, reason = choose(growing, fastest, end_time, num, box)
    reason += ACROSS if across else ""
    if not steady:
        reason += "; the homogeneous run is not steady at its end: the analysis freezes its end state"
    return Decision(kind, reason, None if fastest is None else fastest.growth_rate,
                    None if fastest is None else list(fastest.wavevector), warning)


#: the model's open choices (docs/model.md) and their alternatives to the defaults
OPTION_ALTERNATIVES = (("options.energy_exchange", "none"), ("options.collision_rates", "seed-literal"),
                       ("options.gas_velocity_kind", "superficial"), ("options.chi_derivative", "log"),
                       ("options.mfix_gas_terms", True), ("options.transfer_heating", "mixing"),
                       ("closures.drag", "wen_yu"), ("closures.solids_drag", "syamlal"))


def option_sensitivity(scene) -> list[dict]:
    """How the fastest admissible growth rate [s^-1] (grid and continuum) and auto's scene move with
    each alternative of the model's options (the scene's own branch at a drag jump)."""
    from .. import homogeneous
    from ..params import apply_settings

    rows = []
    for key, value in (("default", None),) + OPTION_ALTERNATIVES:
        variant = scene if value is None else apply_settings(scene, {key: value})
        res = homogeneous.run(variant)
        lin = Linearization(variant, base_state(variant, res))
        row = {"option": key, "value": value, "agglomerate_fraction": res.report["agglomerate_fraction"],
               "theta": res.report["theta"]}
        for basis in BASES:
            rate, family, index = fastest_admissible(lin, scene.box, basis)
            row[f"growth_rate_{basis}"], row[f"mode_{basis}"] = rate, [family, list(index or ())]
        row["scene_auto"] = decide(variant, res).kind
        rows.append(row)
    return rows


__all__ = ["ACROSS", "Decision", "OPTION_ALTERNATIVES", "analyse", "branch_rule", "choose", "decide", "drag_jumps",
           "mechanism", "option_sensitivity", "sides"]

