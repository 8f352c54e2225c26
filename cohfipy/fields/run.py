"""Running a field scene: the time loop with monitors, output, checkpoints and a progress bar.

``run(scene, kind, out=None, restart=None)`` advances the paper's initial state (or a checkpoint)
to ``scene.end_time`` on the periodic grid of ``kind`` ("1d", "2d", "3d") and returns a
:class:`FieldResult` whose report has every key of the homogeneous result (box averages, lab
frame, the steady/unsteady summary of cohfipy.report) plus the scene, the cells, the steps, the
wall time, the solvers that ran and how structured the flow became.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits

from .. import report as reporting
from ..errors import InputError, RunError
from ..physics import Physics
from .checks import check
from . import energy, population
from .coupling import Stepper
from .grid import Grid
from .state import FieldState


@dataclasses.dataclass
class FieldResult:
    scene: object
    kind: str
    grid: Grid
    time: np.ndarray
    series: dict
    report: dict
    stats: dict
    state: FieldState

    def to_dict(self, *, series=False) -> dict:
        scene = self.scene.to_dict()
        out = {**self.report, "definition": scene, "closures": scene["closures"], "options": scene["options"],
               "stats": self.stats, "units": reporting.units_of(list(self.report) + list(self.series))}
        if series:
            out["series"] = {"time": self.time.tolist(), **{k: np.asarray(v).tolist() for k, v in self.series.items()}}
        return out


def box_averages(state: FieldState, physics: Physics, scene) -> dict:
    """The reported quantities of the box (docs/model.md s3), lab frame: phase-weighted mean vertical
    velocities, slips, J_s, f_agg from the box totals, mean theta, and how uniform phi is."""
    g = state.grid
    phi_1, phi_2, eps_g = state.fractions(physics.v_1)
    up = g.vertical
    means = [float(np.mean(a)) for a in (phi_1, phi_2, eps_g)]
    flux = [float(np.mean(a * state.u[k][up])) for k, a in enumerate((phi_1, phi_2, eps_g))]
    u = [f / m if m > 0 else float(np.mean(state.u[k][up])) for k, (f, m) in enumerate(zip(flux, means))]
    c = reporting.lab_frame_shift(u[2], means[2], scene.gas.velocity, scene.options.gas_velocity_kind)
    n_1, n_2 = float(np.mean(state.n_1)), float(np.mean(state.n_2))
    phi = phi_1 + phi_2
    out = dict(agglomerate_fraction=reporting.agglomerate_fraction(n_1, n_2) if n_1 + n_2 > 0 else 0.0,
               theta=float(np.mean(state.theta)), n_1=n_1, n_2=n_2,
               u_1=u[0] + c, u_2=u[1] + c, u_g=u[2] + c, slip_singlet=u[2] - u[0], slip_doublet=u[2] - u[1],
               entrainment_rate=reporting.entrainment_rate(physics.rho_s,
                                                           flux[0] + flux[1] + c * (means[0] + means[1])),
               particle_volume=float(np.mean(phi)) / scene.solids_fraction,
               mixture_momentum=physics.rho_s * (flux[0] + flux[1]) + physics.rho_g * flux[2],
               phi_std=float(np.std(phi)) / max(float(np.mean(phi)), 1e-300),
               phi_max=float(np.max(phi)), phi_min=float(np.min(phi)))
    coh = physics.cohesion_model(np.maximum(state.theta, physics.theta_floor), physics.v_a_crit,
                                 physics.v_b_crit, physics.e_int)
    w = phi / max(float(np.sum(phi)), 1e-300)   # solids-weighted means of the success factors
    out.update(e_eff=float(np.sum(w * coh.e_eff)), s_agg=float(np.sum(w * coh.s_agg)),
               s_brk=float(np.sum(w * coh.s_brk)))
    return out


RESIDUALS = ("momentum", "continuity", "energy", "population_change", "velocity_change", "theta_change")


REPORT_KEYS = ("agglomerate_fraction", "theta", "e_eff", "s_agg", "s_brk", "entrainment_rate",
               "slip_singlet", "slip_doublet", "u_1", "u_2", "u_g", "phi_std")


def run(scene, kind: str, *, out=None, restart=None, progress=False, on_step=None, initial=None) -> FieldResult:
    """Run ``scene`` on the periodic grid of ``kind`` to ``scene.end_time``; ``initial``: a
    FieldState on that grid to start from instead of the paper's initial state (studies that
    start from the homogeneous steady state: benchmarks/numerical_stability.py)."""
    grid = check(scene, kind)
    start = time.perf_counter()
    physics = Physics(scene)
    phi_mean = scene.solids_fraction
    G = physics.mean_pressure_gradient(phi_mean)
    num = scene.numerics
    stepper = Stepper(physics, grid, num, scene.options, G, phi_mean)
    algebraic = scene.options.granular_energy == "algebraic"
    equilibrium = scene.options.population == "equilibrium"
    writer = None
    state, series = _start(scene, grid, physics, restart, initial)
    frame_times = np.linspace(0.0, scene.end_time, num.frames + 1)
    next_frame = int(np.searchsorted(frame_times, state.t - 1e-9 * scene.end_time))
    if out is not None:
        writer = Writer(out, scene, grid, physics.v_1, restart_time=state.t if restart is not None else None)

    def record(st, stats=None):
        row = box_averages(st, physics, scene)
        row.update(time=st.t, dt=st.dt, sweeps=stats.sweeps if stats else 0,
                   **{f"residual_{k}": (stats.residuals[k] if stats else math.nan) for k in RESIDUALS})
        if algebraic:
            row["energy_dropped_share"] = stats.dropped if stats else math.nan
        if equilibrium:
            row["population_dropped_share"] = stats.dropped_population if stats else math.nan
        for key, value in row.items():
            series.setdefault(key, []).append(value)

    def lab_shift(st):
        """The uniform vertical velocity [m s^-1] added to every phase in the lab frame."""
        eps_g = st.fractions(physics.v_1)[2]
        gas = float(np.mean(eps_g * st.u[2][grid.vertical])) / float(np.mean(eps_g))
        return reporting.lab_frame_shift(gas, float(np.mean(eps_g)), scene.gas.velocity,
                                         scene.options.gas_velocity_kind)

    if not series:
        record(state)
        if next_frame == 0:
            if writer is not None:
                writer.frame(state, lab_shift(state))
            next_frame = 1
    elif next_frame < len(frame_times) and abs(frame_times[next_frame] - state.t) <= 1e-9 * scene.end_time:
        next_frame += 1   # the checkpoint's own time was a frame time: written before
    bar = _progress(progress, scene.end_time, state.t)
    totals = dict(sweeps=0, retries=0, clipped_n=0, clipped_theta=0)
    steps = StepLog()
    last_good = state
    # one BLAS thread: the vectors here (1e2-1e5 entries) are too short for threads to pay, and on
    # a machine whose cores are busy (two runs side by side on 2 cores) OpenBLAS's threads made a
    # 2-D step 1.6x slower (measured here: 585 -> 366 ms a step; a 14 000-entry norm 0.24-2.5 ms
    # with two threads, 0.01-0.07 ms with one)
    blas = threadpool_limits(limits=1, user_api="blas")
    try:
        while state.t < scene.end_time * (1 - 1e-12):
            planned = state.dt
            # steps land on the frame times whether or not frames are written: --out changes nothing
            target = frame_times[next_frame] if next_frame < len(frame_times) else scene.end_time
            state.dt = min(planned, target - state.t)
            if state.dt <= 1e-12 * scene.end_time:   # a rounding sliver before an output time
                state.dt = min(planned, scene.end_time - state.t)
            try:
                new, stats = stepper.advance(state)
            except RunError as exc:
                if writer is not None:
                    writer.checkpoint(last_good, series)
                raise RunError(f"{kind} run '{scene.name}' stopped at t = {state.t:.6g} s (step {state.step}): "
                               f"{exc}") from None
            taken = state.dt
            if new.dt < planned and state.dt < planned and stats.retries == 0:
                new.dt = planned   # a step shortened only to land on an output time keeps its pace
            state = last_good = new
            steps.record(taken, planned, stats)
            totals["sweeps"] += stats.sweeps
            totals["retries"] += stats.retries
            totals["clipped_n"] += stats.clipped.get("n", 0)
            totals["clipped_theta"] += stats.clipped.get("theta", 0)
            record(state, stats)
            if bar is not None:
                bar.update(state.t - bar.n)
                bar.set_postfix_str(f"dt {state.dt:.1e} s, {stats.sweeps} sweeps", refresh=False)
            if on_step is not None:
                on_step(state, stats)
            if next_frame < len(frame_times) and state.t >= frame_times[next_frame] * (1 - 1e-12):
                if writer is not None:
                    writer.frame(state, lab_shift(state))
                next_frame += 1
            if writer is not None:
                if state.step % num.checkpoint_every == 0:
                    writer.checkpoint(state, series)
    except KeyboardInterrupt:
        if writer is not None:
            writer.checkpoint(last_good, series)
        raise
    except BaseException:
        if writer is not None:   # the run ends here: its --out folder is free again
            writer.release()
        raise
    finally:
        blas.unregister()
        if bar is not None:
            bar.close()
    if writer is not None:
        writer.checkpoint(state, series)
        writer.release()
    totals["lu_fallbacks"] = sum(s.fallbacks for s in stepper.solvers.values())
    return _result(scene, kind, grid, physics, stepper, state, series, totals, steps, time.perf_counter() - start)


#: a reduced model (options.granular_energy = "algebraic", options.population = "equilibrium")
#: starts from the homogeneous state at this time [s] or later
WARM_START_TIME = 2.0


def reduced(scene) -> bool:
    """Whether the scene runs a reduced model (docs/reduced.md)."""
    return scene.options.granular_energy == "algebraic" or scene.options.population == "equilibrium"


def _start(scene, grid, physics, restart, initial) -> tuple:
    """(state, series so far) a run starts from: a checkpoint's (``restart``, validated whole),
    the caller's ``initial`` state, or the paper's uniform start (seeded by scene.perturbation)."""
    if restart is not None:
        from . import output

        arrays, meta = output.read_checkpoint(restart, output.checkpoint_meta(grid, restart_key(scene)))
        state = FieldState.from_arrays(grid, arrays)
        series = {k: list(np.asarray(v, dtype=float)) for k, v in meta["extra"].get("series", {}).items()}
        if state.t >= scene.end_time * (1 - 1e-12):
            raise InputError("--restart", restart, f"is at t = {state.t:.6g} s, not before end_time = "
                                                   f"{scene.end_time:g} s: set a later end_time")
        return state, series
    if initial is not None:
        return initial, {}
    if reduced(scene):
        # the reduced models have no cold start: nothing heats the paper's all-singlet start (K21
        # heating needs doublets, which need theta to form), so there the local equilibrium of the
        # granular energy is theta = 0 and stays so; and cold singlets cannot break up, so there
        # the population's equilibrium is all doublets. Start from the homogeneous steady state
        # instead, seeded alike (docs/reduced.md)
        from ..stability.linear import base_state

        # the homogeneous run goes on to the paper's 2 s at least (a short field run's own end_time
        # would hand it a state still on its way there)
        full = dataclasses.replace(scene, end_time=max(scene.end_time, WARM_START_TIME),
                                   options=dataclasses.replace(scene.options, granular_energy="transport",
                                                               population="transport"))
        return FieldState.steady(grid, base_state(full), dt=scene.numerics.dt_initial,
                                 perturbation=scene.perturbation), {}
    return FieldState.uniform(grid, n_1=scene.solids_fraction / physics.v_1, theta=scene.theta0,
                              dt=scene.numerics.dt_initial, perturbation=scene.perturbation), {}


def _result(scene, kind, grid, physics, stepper, state, series, totals, steps, wall) -> "FieldResult":
    """The run's report (the homogeneous scene's keys plus the field's), series and statistics."""
    last = box_averages(state, physics, scene)
    t = np.asarray(series["time"])
    arrays = {k: np.asarray(v, dtype=float) for k, v in series.items() if k != "time"}
    summary = reporting.summarise(t, arrays, steady_tolerance=scene.options.steady_tolerance,
                                  averaging_window=scene.options.averaging_window,
                                  floors={"theta": scene.numerics.theta_floor})
    values = summary["values"]
    rep = dict(scene=kind, name=scene.name, solids_fraction=scene.solids_fraction,
               v_a_crit=physics.v_a_crit, v_b_crit=physics.v_b_crit, end_time=scene.end_time,
               cells=list(grid.cells), steps=state.step, wall_time=wall)
    rep.update({k: values[k] for k in REPORT_KEYS if k in values})
    rep.update(steady=summary["steady"], reported_as=summary["reported_as"],
               relative_change=summary["relative_change"], not_judged=summary["not_judged"],
               steady_window=summary["steady_window"], average_window=summary["average_window"],
               mean={k: summary["mean"][k] for k in REPORT_KEYS if k in summary["mean"]},
               std={k: summary["std"][k] for k in REPORT_KEYS if k in summary["std"]},
               notes=_notes(summary, last, totals) + _dropped_notes(t, series, summary))
    rep["time_step"] = steps.summary()
    if physics.cohesion.hamaker is not None:
        rep["hamaker"] = physics.cohesion.hamaker
    stats = dict(totals, wall_time=wall, steps=state.step, time_step=rep["time_step"], solvers={
        name: dict(method=s.method, solves=s.solves, iterations=s.total_iterations, preconditioner_builds=s.builds,
                   lu_fallbacks=s.fallbacks)
        for name, s in stepper.solvers.items()})
    return FieldResult(scene, kind, grid, t, arrays, rep, stats, state)


class StepLog:
    """What set each time step, counted: the step controller's limits (coupling.LIMITS),
    "dt_initial" for the first, "frame" for a step shortened to land on an output time, "retry" for
    one that converged only after halving (the reasons are kept); and the steps' sizes (min / median
    / max)."""

    KEEP_FAILURES = 20   # the first retries' reasons kept word for word; all are counted

    def __init__(self):
        self.dt, self.limits, self.failures, self.retries = [], {}, [], 0
        self.stalled, self.stalled_worst = 0, 0.0   # steps accepted stalled, their worst residual
        self.planned_by = "dt_initial"   # what set the step now planned

    def record(self, taken, planned, stats):
        """A converged step of ``taken`` seconds that was planned as ``planned`` (stats: its StepStats)."""
        self.dt.append(taken)
        if stats.retries:
            limit = "retry"
        elif taken < planned * (1 - 1e-9):
            limit = "frame"
        else:
            limit = self.planned_by
        self.planned_by = stats.limit
        self.limits[limit] = self.limits.get(limit, 0) + 1
        if stats.stalled_at:
            self.stalled += 1
            self.stalled_worst = max(self.stalled_worst, stats.stalled_at)
        self.retries += stats.retries
        for why in stats.failures:
            if len(self.failures) < self.KEEP_FAILURES:
                self.failures.append(why)

    def summary(self) -> dict:
        dt = np.asarray(self.dt) if self.dt else np.zeros(1)
        return dict(dt_min=float(dt.min()), dt_median=float(np.median(dt)), dt_max=float(dt.max()),
                    limits=dict(sorted(self.limits.items(), key=lambda kv: -kv[1])), retries=self.retries,
                    retry_reasons=list(self.failures), stalled_accepted=self.stalled,
                    stalled_worst_residual=self.stalled_worst)


def restart_key(scene) -> dict:
    """What a checkpoint must share with the run that restarts from it: everything in the scene
    but its run time and output settings (a restart usually runs on to a later end_time)."""
    out = scene.to_dict()
    out.pop("end_time", None)
    out.pop("name", None)
    for key in ("frames", "checkpoint_every"):
        out["numerics"].pop(key, None)
    return out


class Writer:
    """The --out folder of a field run: frames as VTU + PVD and XDMF, and the checkpoint."""

    def __init__(self, out, scene, grid, v_1, *, restart_time=None):
        """``restart_time`` [s]: the checkpoint's time of a restarted run, whose frames before it
        are kept (the PVD's entries, the XDMF's frames); a fresh run clears the frames an earlier
        run left in ``out``. The folder is locked for the run (OutLock; release())."""
        from .. import io
        from . import output

        io.check_output_dir(out, "--out")   # the command line's check, for a run from Python too
        self.lock = output.OutLock(out, scene.name)
        self.output, self.out, self.name, self.grid, self.v_1 = output, out, scene.name, grid, v_1
        self.scene_key = restart_key(scene)
        # a restart keeps the frames written up to its checkpoint's time, whatever their spacing was,
        # and numbers its own after them; a fresh run starts the series anew
        self.frames = output.keep_frames(out, scene.name, restart_time) if restart_time is not None else 0
        output.clear_frames(out, scene.name, first=self.frames)
        self.xdmf = output.XdmfSeries(out, scene.name, grid, keep_before=restart_time)
        self.path = os.path.join(out, f"{scene.name}_checkpoint.npz")

    def release(self):
        self.lock.release()

    def frame(self, state, shift):
        self.output.write_vtu_frame(self.out, self.name, state, self.frames, v_1=self.v_1, shift=shift)
        self.xdmf.write(state, v_1=self.v_1, shift=shift)
        self.frames += 1

    def checkpoint(self, state, series):
        extra = dict(series={k: np.asarray(v, dtype=float) for k, v in series.items()})
        self.output.write_checkpoint(self.path, state, self.output.checkpoint_meta(self.grid, self.scene_key, extra))

def _notes(summary, last, totals) -> list:
    notes = []
    if not summary["steady"]:
        t0, t1 = summary["average_window"]
        notes.append(f"not steady: the values are means over t in [{t0:.6g}, {t1:.6g}] s (std in 'std')")
    if last["phi_std"] > 1e-3:
        notes.append(f"the uniform state did not survive: phi varies by {last['phi_std']:.2g} (std/mean) "
                     f"between {last['phi_min']:.3g} and {last['phi_max']:.3g}")
    if totals["clipped_n"] or totals["clipped_theta"]:
        notes.append(f"clipping: {totals['clipped_n']} cell values of n below 0 and {totals['clipped_theta']} of "
                     "theta below its floor were raised (solver round-off)")
    if totals.get("lu_fallbacks"):
        notes.append(f"{totals['lu_fallbacks']} linear solves did not converge in their Krylov method and were "
                     "answered by a sparse LU (stats.solvers says which)")
    return notes


#: each reduced model's dropped-share series: (what it is, its limit, what it drops, against what,
#: the setting that runs the full model)
REDUCED = {
    "energy_dropped_share": ("algebraic granular energy", energy.DROPPED_LIMIT, "transient, convection, conduction",
                             "the dissipation", "options.granular_energy=transport"),
    "population_dropped_share": ("population at equilibrium", population.DROPPED_LIMIT,
                                 "the doublets' transient and convection", "their formation rate",
                                 "options.population=transport"),
}


def _dropped_notes(t, series, summary) -> list:
    """Each reduced model's flag: where the terms it drops reach its limit (energy.DROPPED_LIMIT,
    population.DROPPED_LIMIT) over the averaging window (steady or not: the first steps carry the
    start's own departure from the grid's equilibrium), the reduced model is not what the full
    balance would give there."""
    notes = []
    for key, (model, limit, drops, against, full) in REDUCED.items():
        if key not in series:
            continue
        share = np.asarray(series[key], dtype=float)
        window = share[(t >= summary["average_window"][0]) & np.isfinite(share)]
        if not window.size:
            continue
        mean, worst = float(np.mean(window)), float(np.max(window))
        if mean <= limit:
            notes.append(f"{model}: the terms it drops are {mean:.2g} of {against} on average (at most "
                         f"{worst:.2g}); within its limit {limit:g}")
        else:
            notes.append(f"{model} does not hold here: the terms it drops ({drops}) are {mean:.2g} of {against} "
                         f"on average (at most {worst:.2g}), above its limit {limit:g}; run {full}")
    return notes


def _progress(enabled, end_time, t0):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=end_time, initial=t0, unit="s", unit_scale=False,
                bar_format="{l_bar}{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}{postfix}]")


__all__ = ["run", "FieldResult", "StepLog", "box_averages", "check"]
