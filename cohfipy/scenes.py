"""Which scene solves a :class:`~cohfipy.params.Scene`, and running it.

Model no more than a scene needs: the homogeneous (0-D) scene answers the uniform state in
milliseconds; the periodic fields (cohfipy.fields) solve the same balances on 1-D, 2-D or 3-D
grids; ``auto`` (the default) runs the homogeneous scene, asks the linear stability analysis
(cohfipy.stability.analysis.decide) whether its uniform state survives on the box, and runs the
field scene it needs if not.
"""
from __future__ import annotations

import dataclasses

from .errors import InputError, RunError
from .params import Scene

SCENE_KINDS = ("auto", "homogeneous", "1d", "2d", "3d")
FIELD_KINDS = ("1d", "2d", "3d")
DEFAULT_KIND = "auto"
#: the seed (Scene.perturbation) of a field scene that auto runs because a mode grows, when the
#: scene has none: without one the exactly uniform start keeps its symmetry to round-off
AUTO_SEED = 1e-4


def check_scene(scene: Scene, kind: str):
    """Refuse what the scene ``kind`` cannot run, before any work (InputError); for ``auto``,
    every field scene it may choose."""
    if kind not in SCENE_KINDS:
        raise InputError("--scene", kind, f"must be one of {', '.join(SCENE_KINDS)}")
    from .fields.checks import check

    if kind in FIELD_KINDS:
        check(scene, kind, warn=False)     # the field run warns as it starts (fields.run.run)
    elif kind == "auto" and scene.gas is not None:
        for candidate in ("1d", "2d") if scene.box.cells[0] > 1 else ("1d",):
            # memory only once auto has chosen a field (fields.run.run checks it then): a machine
            # short of memory for the plane still runs a scene that auto keeps homogeneous
            check(scene, candidate, warn=False, memory=False)


def resolve(scene: Scene, kind: str):
    """(kind to run, scene to run, the auto Decision or None, the homogeneous result if done)."""
    if kind != "auto":
        return kind, scene, None, None
    from . import homogeneous
    from .stability.analysis import Decision, decide

    result = homogeneous.run(scene)
    if scene.gas is None:
        return "homogeneous", scene, Decision("homogeneous", "a gas-free scene: the field scenes need a gas phase",
                                              None, None, None), result
    decision = decide(scene, result)
    if decision.kind == "homogeneous":
        return "homogeneous", scene, decision, result
    if scene.perturbation == 0.0:
        scene = dataclasses.replace(scene, perturbation=AUTO_SEED)
    return decision.kind, scene, decision, None


def run_scene(scene: Scene, kind: str = DEFAULT_KIND, *, out=None, restart=None, progress=False, resolved=None):
    """Run ``scene`` with the solver ``kind`` (``cohfipy.run``); what ``cohfipy run`` does.

    Parameters
    ----------
    scene : Scene
    kind : str
        ``"auto"`` (the default: the homogeneous scene where the uniform state is stable over the
        run, else the field scene its growing modes need, docs/stability.md), ``"homogeneous"``,
        ``"1d"``, ``"2d"`` or ``"3d"``.
    out : str, optional
        Field scenes: the folder for frames, checkpoints and the series.
    restart : str, optional
        Field scenes: a checkpoint of the same scene to continue from.
    progress : bool
        Field scenes: a progress bar on stderr.
    resolved : tuple, optional
        What :func:`resolve` returned for this scene and kind, if called already.

    Returns
    -------
    result
        ``.report`` (what every scene reports, in the units of docs/model.md: f_agg,
        J_s [kg m^-2 s^-1], theta [m^2 s^-2], slips [m s^-1], whether it is steady...),
        ``.series`` and ``.to_dict()``.

    Examples
    --------
    The homogeneous riser: doublets form from nothing and the mixture keeps its particles.

    >>> import cohfipy as cf
    >>> result = cf.run(cf.Scene(end_time=0.5), "homogeneous")
    >>> 0.0 < result.report["agglomerate_fraction"] < 1.0
    True
    """
    check_scene(scene, kind)
    if restart is not None and kind not in FIELD_KINDS:
        raise InputError("--restart", restart, "only field scenes (--scene 1d|2d|3d) restart from a checkpoint")
    run_kind, run_scene_, decision, result = resolved or resolve(scene, kind)
    if result is None and run_kind in FIELD_KINDS:
        from .fields.run import run

        result = run(run_scene_, run_kind, out=out, restart=restart, progress=progress)
    elif result is None:
        from . import homogeneous

        result = homogeneous.run(scene)
    if decision is not None:
        result.report.update(decision.report())
        if run_scene_ is not scene:
            result.report.setdefault("notes", []).append(
                f"--scene auto seeded the uniform start with relative noise {AUTO_SEED:g} in n_1 "
                "(Scene.perturbation) so the growing modes can grow")
    return result


def run_report(args) -> dict:
    """Picklable worker for sweeps: (point, scene, kind) -> {point keys..., report...}."""
    point, scene, kind = args
    result = run_scene(scene, kind)
    return {**point, **result.report, "stats": result.stats}


def run_reports(chunk, on_time=None) -> list:
    """Picklable worker for sweeps: a list of (point, scene, kind) sharing one batch key, run as
    one vectorised homogeneous integration -> one row per point. ``on_time(t)``: progress."""
    from . import homogeneous

    if len(chunk) == 1:
        return [run_report(chunk[0])]
    try:
        results = homogeneous.run_batch([scene for _, scene, _ in chunk], on_time=on_time)
    except RunError:
        # one hard scene stops the whole batch: run each alone so only the bad one fails
        return [_row_or_error(task) for task in chunk]
    rows = []
    for (point, scene, kind), res in zip(chunk, results):
        if kind == "auto":   # the batch is each point's homogeneous run; decide from it
            from .stability.analysis import decide

            decision = decide(scene, res)
            if decision.kind != "homogeneous":
                rows.append(_row_or_error((point, scene, kind)))
                continue
            res.report.update(decision.report())
        rows.append({**point, **res.report, "stats": res.stats})
    return rows


def _row_or_error(task) -> dict:
    try:
        return run_report(task)
    except RunError as exc:
        return {**task[0], "error": str(exc)}


def batches(tasks, parts: int) -> list:
    """Group sweep tasks into chunks that can share one vectorised integration, split into about
    ``parts`` chunks in all (one per worker). Returns lists of task indices."""
    from .homogeneous import batch_key

    groups: dict = {}
    for i, (_, scene, kind) in enumerate(tasks):
        key = batch_key(scene) if kind in ("homogeneous", "auto") else ("single", i)
        groups.setdefault(key, []).append(i)
    chunks = []
    for members in groups.values():
        n = max(1, min(len(members), round(parts * len(members) / len(tasks))))
        chunks += [members[j::n] for j in range(n)]
    return chunks
