"""Stability over a parameter plane: the fastest admissible mode at every (phi, v_a,crit).

Every point's base state comes from one batched homogeneous integration
(cohfipy.homogeneous.run_batch); each point is then scanned on the field grid and in the
continuum (cohfipy.stability.modes) and given the scene ``--scene auto`` would run.
"""
from __future__ import annotations

import dataclasses

from .analysis import decide
from .linear import Linearization, base_state
from .modes import BASES, fastest


def point_rows(scenes, points) -> list[dict]:
    """One row per scene: its point keys, the fastest growth on each basis, and auto's choice."""
    from .. import homogeneous

    results = homogeneous.run_batch(list(scenes)) if len(scenes) > 1 else [homogeneous.run(scenes[0])]
    rows = []
    for scene, point, res in zip(scenes, points, results):
        lin = Linearization(scene, base_state(scene, res))
        row = dict(point)
        for basis in BASES:
            rate, family, index = fastest(lin, scene.box, basis)
            row[f"growth_rate_{basis}"] = rate
            row[f"family_{basis}"] = family
            row[f"index_{basis}"] = list(index) if index else None
        decision = decide(scene, res)
        row.update(scene_auto=decision.kind, stability_warning=decision.warning,
                   agglomerate_fraction=res.report["agglomerate_fraction"])
        rows.append(row)
    return rows


def plane(base, phis, v_crits) -> tuple:
    """(scenes, points) over the plane phi x v_a,crit of ``base``."""
    from ..params import apply_settings

    scenes, points = [], []
    for v in v_crits:
        for phi in phis:
            scene = apply_settings(base, {"cohesion.v_a_crit": float(v)})
            scenes.append(dataclasses.replace(scene, solids_fraction=float(phi)))
            points.append({"solids_fraction": float(phi), "cohesion.v_a_crit": float(v)})
    return scenes, points


__all__ = ["plane", "point_rows"]
