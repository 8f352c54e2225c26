"""Which scene solves a :class:`~cohfipy.params.Scene`, and running it.

Model no more than a scene needs: for now the homogeneous (0-D) scene is the only solver; the
periodic FiPy fields and the stability-based selection (MODEL.md s4) plug in here.
"""
from __future__ import annotations

from .errors import InputError
from .params import Scene

SCENE_KINDS = ("homogeneous",)


def run_scene(scene: Scene, kind: str = "homogeneous"):
    """Run ``scene`` with the solver ``kind``; returns a result with ``.report`` and ``.to_dict()``."""
    if kind not in SCENE_KINDS:
        raise InputError("--scene", kind, f"must be one of {', '.join(SCENE_KINDS)}")
    from . import homogeneous

    return homogeneous.run(scene)


def run_report(args) -> dict:
    """Picklable worker for sweeps: (point, scene, kind) -> {point keys..., report...}."""
    point, scene, kind = args
    result = run_scene(scene, kind)
    return {**point, **result.report, "stats": result.stats}
