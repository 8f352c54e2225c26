"""The coupling loop: backward-Euler time steps, each a sequence of sweeps over the balances.

One sweep (outer iteration) of a step from time level n to n+1, at the current iterate:
1. closures on every cell (cohfipy.physics, once per sweep: cohfipy.fields.context);
2. population (n_1, n_2) with the current face velocities;
3. momentum, per component, the three phases together, with those face velocities and the new
   volume fractions (so the conservative transient and convection match the continuity that was
   just solved);
4. Rhie-Chow face velocities and the pressure correction (the volume constraint);
5. granular energy with the corrected singlet face velocities.
A step ends when every residual (momentum, continuity, the change of n_1, n_2 and theta over the
sweep) is below ``numerics.sweep_tolerance``; each is recorded. A step that needs more than
``numerics.sweeps`` sweeps, or produces a non-finite value, is retried with half the time step,
down to ``numerics.dt_min``. The next step is the smallest of: the CFL limit (``numerics.cfl``) of
the phases that carry mass across each face (a solid phase below ``numerics.residual_fraction`` on
the upwind side of a face moves nothing there, whatever its velocity), ``numerics.dt_max``, and the
sweep rule ``numerics.dt_control``: ``"cost"`` (the default) moves dt by a factor DT_FACTOR in the
direction that lowers the sweeps spent per simulated second (failed attempts included), re-judged
every COST_WINDOW steps, as MFIX's ADJUSTDT does with its solver iterations; ``"target"`` aims at
TARGET_SWEEPS sweeps a step. Each step records which of these set the next one (StepStats.limit).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import RunError
from . import context, energy, gas, momentum, population
from .solvers import LINEAR_SCALE, LinearSolver
from .state import SOLIDS, VELOCITY_NAMES, FieldState

TARGET_SWEEPS = 6    # dt_control "target": a step converging in about this many sweeps keeps its time step
COST_WINDOW = 5      # dt_control "cost": steps over which the sweeps per simulated second are measured
DT_FACTOR = 1.1      # dt_control "cost": the change of dt per window (MFIX's DT_FAC = 0.9, inverted)
STALL_WINDOW = 5     # sweeps over which a step's convergence rate is judged (from sweep 2 x this on)
#: what can set the next time step (StepStats.limit; the run adds "frame": shortened to land on an
#: output time, and "end")
LIMITS = ("cfl", "sweeps", "dt_max", "dt_min")


#: A step is converged after at least this many sweeps: the first sweep's change is the step's
#: own increment, not the iteration's, so with a tolerance above the increment (a nearly uniform
#: flow at numerics.sweep_tolerance = 1e-4) one sweep would be accepted. That is a linearly
#: implicit step with lagged coefficients, and it put the growth of a seeded wave 1-4 % off and
#: stopped its error falling with the grid (tests/test_fields_wave.py); with two the growth rate
#: is that of steps converged to 1e-6, within 0.1 % of its error.
MIN_SWEEPS = 2

#: [m^2 s^-2] a failed step of the algebraic granular energy with theta above this (fluctuations of
#: 1 m/s, a hundred times a doublet's terminal slip here) names it as the cause (Stepper._algebraic_hint)
HOT_THETA = 1.0


@dataclass
class StepStats:
    sweeps: int = 0
    residuals: dict = field(default_factory=dict)   # name -> relative residual at the last sweep
    history: list = field(default_factory=list)     # residuals per sweep
    clipped: dict = field(default_factory=dict)     # name -> cells clipped (n < 0, theta < floor)
    retries: int = 0
    failures: list = field(default_factory=list)    # why each retried attempt failed
    failed_sweeps: int = 0                          # sweeps spent in attempts that were retried
    seconds: float = 0.0
    limit: str = ""                                 # what set the next time step (LIMITS)
    stalled_at: float = 0.0                         # > 0: accepted stalled at this worst residual
    flux_change: list = None                        # the last sweep's change of the solids' face fluxes
    #: options.granular_energy = "algebraic": the terms it drops over the box's dissipation (energy.equilibrium),
    #: evaluated for the accepted sweep only (``dropped_of``: the last sweep's, on demand)
    dropped: float = math.nan
    dropped_of: object = None
    #: options.population = "equilibrium": the doublets' transport over their formation (population.equilibrium)
    dropped_population: float = math.nan
    #: options.granular_energy = "algebraic": (the largest theta [m^2 s^-2], its cell, its phi) of the last sweep
    hottest: tuple = None


class NotConverged(Exception):
    def __init__(self, why):
        super().__init__(why)
        self.why = why


class Stepper:
    """Advances a :class:`FieldState` of one scene; keeps the linear solvers (and their cached
    preconditioners) of every equation between steps."""

    def __init__(self, physics, grid, numerics, options, G, phi_mean):
        self.physics, self.grid, self.numerics, self.options, self.G = physics, grid, numerics, options, G
        self.phi_mean = phi_mean
        self.fipy = None
        if numerics.assembly == "fipy":   # the baseline: FiPy's declarations, FiPy's default solver
            from . import fipy_terms

            self.fipy = fipy_terms.Declarations(grid)
            # FiPy's default (LU) solver class with a tight tolerance: at its default 1e-5 it returns
            # the previous sweep's iterate unchanged, and the sweeps would stop with a wrong answer
            self.fipy_solver = self.fipy.fp.LinearLUSolver(tolerance=1e-12, iterations=10)
        tr, pr, rtol = numerics.transport_solver, numerics.pressure_solver, numerics.linear_rtol
        self.solvers = {
            "population": LinearSolver("population", tr, rtol=rtol),
            "momentum": LinearSolver("momentum", tr, rtol=rtol),
            "pressure": LinearSolver("pressure correction", pr, rtol=rtol, singular=True),
            "energy": LinearSolver("granular energy", tr, rtol=rtol),
        }
        self._attempt = None   # the stats of the attempt in progress (its sweeps count when it fails)
        self._cost = dict(direction=1, sweeps=0, time=0.0, steps=0, rate=math.inf, dt=None)

    # ------------------------------------------------------------------ one step
    def _sweep(self, it: FieldState, old: FieldState, dt: float, stats: StepStats):
        g, num = self.grid, self.numerics
        ctx = context.build(self.physics, it, old, dt, self.G, self.phi_mean, num.convection,
                            vanishing=num.vanishing, residual_fraction=num.residual_fraction,
                            coefficients=num.face_coefficients)
        flux = it.flux
        if self.fipy is not None:
            return self._sweep_fipy(ctx, it, stats)
        if self.options.population == "equilibrium":
            n_1, n_2, clip_n, stats.dropped_population = population.equilibrium(ctx, flux, self.solvers["population"])
        else:
            n_1, n_2, clip_n, _ = population.solve(ctx, flux, self.solvers["population"])
        change_n = _change(n_1 + 2 * n_2, it.n_1 + 2 * it.n_2) + _change(n_2, it.n_2, scale=np.max(n_1 + 2 * n_2))
        it.n_1, it.n_2 = n_1, n_2
        ctx.alpha = it.fractions(self.physics.v_1)
        u_star = [[None] * g.dim for _ in range(3)]
        d, res_abs, res_scale = None, 0.0, 0.0
        linear = min(num.sweep_tolerance, LINEAR_SCALE)   # the linear solves' residual scale
        for c in range(g.dim):
            comps, d_c, (r_c, scale_c), _ = momentum.solve(ctx, c, flux, self.solvers["momentum"],
                                                           tolerance=linear, coefficients=c == 0)
            res_abs, res_scale = max(res_abs, r_c), max(res_scale, scale_c)
            for k in range(3):
                u_star[k][c] = comps[k]
            d = d_c if d is None else d
        res_m = res_abs / res_scale if res_scale > 0 else 0.0
        face = gas.face_velocities(ctx, u_star, d, it.p)
        u, face, p, res_cont, _ = gas.correct(ctx, u_star, face, d, self.solvers["pressure"],
                                              relaxation=num.pressure_relaxation, tolerance=linear)
        change_u = velocity_change(u, it.u, ctx.alpha, num.residual_fraction)
        face, stats.flux_change = relax_flips(face, it.flux, stats.flux_change, num.flip_relaxation)
        it.u, it.flux, it.p = u, face, p
        theta, clip_t, res_e = self._energy(ctx, face, stats, linear)
        change_t = _change(theta, it.theta)
        it.theta = theta
        residuals = dict(momentum=res_m, continuity=res_cont, energy=res_e, population_change=change_n,
                         velocity_change=change_u, theta_change=change_t)
        stats.history.append(residuals)
        stats.residuals = residuals
        stats.clipped["n"] = stats.clipped.get("n", 0) + clip_n
        stats.clipped["theta"] = stats.clipped.get("theta", 0) + clip_t
        self._check_finite(it, ctx, stats.sweeps + 1)
        return max(residuals.values())

    def _energy(self, ctx, face, stats: StepStats, linear: float) -> tuple:
        """(new theta, cells clipped, residual) of the granular energy, transported or algebraic
        (options.granular_energy; the algebraic form records its dropped share in ``stats``)."""
        work = self.options.stress_work
        if self.options.granular_energy == "algebraic":
            theta, clipped, residual, stats.dropped_of = energy.equilibrium(ctx, face, stress_work=work)
            i = int(np.argmax(theta))
            stats.hottest = (float(theta[i]), i, float(ctx.alpha[0][i] + ctx.alpha[1][i]))
            return theta, clipped, residual
        theta, clipped, residual, _ = energy.solve(ctx, face, self.solvers["energy"], stress_work=work,
                                                   tolerance=linear)
        return theta, clipped, residual

    def _check_finite(self, it: FieldState, ctx, sweep: int):
        """NotConverged naming the first non-finite unknown: the variable (and phase), the cell and
        where it is, and what the local closures say there (Physics.diagnose)."""
        g = self.grid
        fields = [("n_1", it.n_1), ("n_2", it.n_2), ("theta", it.theta), ("p", it.p)]
        fields += [(f"{VELOCITY_NAMES[k]} component {g.axes[c]}", it.u[k][c]) for k in range(3) for c in range(g.dim)]
        for name, value in fields:
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                i = int(bad[0])
                where = ", ".join(f"{'xyz'[a]} = {1e3 * x:.3g} mm" for a, x in zip(g.axes, g.centers[:, i]))
                state = (ctx.state.n_1[i], ctx.state.n_2[i], [u[i] for u in ctx.state.u[0]],
                         [u[i] for u in ctx.state.u[1]], [u[i] for u in ctx.state.u[2]],
                         max(ctx.state.theta[i], self.physics.theta_floor))
                why = self.physics.diagnose(*state, self.G)
                raise NotConverged(f"{name} is not finite after sweep {sweep} in cell {i} ({where}; {bad.size} "
                                   f"cells)" + (f": {why}" if why else ", though every closure and source there is"))

    def _sweep_fipy(self, ctx, it, stats):
        """The same sweep with every balance declared as FiPy terms, rebuilt and solved by FiPy."""
        from . import fipy_terms

        g, dec, flux = self.grid, self.fipy, it.flux
        n_1, n_2 = fipy_terms.solve_population(dec, ctx, flux, self.fipy_solver)
        if self.options.population == "equilibrium":
            n_1, n_2, stats.dropped_population, ctx.split_transfer = population.split(
                ctx, flux, np.maximum(n_1, 0.0), np.maximum(n_2, 0.0))
        change_n = _change(n_1 + 2 * n_2, it.n_1 + 2 * it.n_2) + _change(n_2, it.n_2, scale=np.max(n_1 + 2 * n_2))
        it.n_1, it.n_2 = np.maximum(n_1, 0.0), np.maximum(n_2, 0.0)
        ctx.alpha = it.fractions(self.physics.v_1)
        u_star = [[None] * g.dim for _ in range(3)]
        for c in range(g.dim):
            comps = fipy_terms.solve_momentum(dec, ctx, c, flux, self.fipy_solver)
            for k in range(3):
                u_star[k][c] = comps[k]
        d = momentum.pressure_coefficients(ctx, momentum.assemble(ctx, 0, flux))
        face = gas.face_velocities(ctx, u_star, d, it.p)
        m = gas.imbalance(ctx, face)
        scale = sum(np.sum(np.abs(ctx.face_alpha(k, a, face) * face[k][a])) * g.area(a)
                    for k in range(3) for a in range(g.dim)) + 1e-300
        p_corr = fipy_terms.solve_pressure(dec, gas.declare_correction(ctx, face, d, m), self.fipy_solver)
        face = [[face[k][a] - g.face_average(d[k], a) * g.face_gradient(p_corr, a) for a in range(g.dim)]
                for k in range(3)]
        u = [[u_star[k][c] - d[k] * g.cell_gradient(p_corr, c) for c in range(g.dim)] for k in range(3)]
        change_u = velocity_change(u, it.u, ctx.alpha, self.numerics.residual_fraction)
        face, stats.flux_change = relax_flips(face, it.flux, stats.flux_change, self.numerics.flip_relaxation)
        p = it.p + self.numerics.pressure_relaxation * p_corr
        it.u, it.flux, it.p = u, face, p - np.mean(p)
        if self.options.granular_energy == "algebraic":   # an algebraic equation: no FiPy term to declare
            theta, _, _, stats.dropped_of = energy.equilibrium(ctx, face, stress_work=self.options.stress_work)
        else:
            theta = fipy_terms.solve_energy(dec, ctx, face, stress_work=self.options.stress_work,
                                            solver=self.fipy_solver)
        change_t = _change(theta, it.theta)
        it.theta = np.maximum(theta, self.physics.theta_floor)
        # FiPy solves each equation to its solver's tolerance and reports no residual of its own:
        # the momentum and energy residuals are not measured here (nan); the changes decide
        residuals = dict(momentum=float("nan"), continuity=float(np.sum(np.abs(m)) / scale), energy=float("nan"),
                         population_change=change_n, velocity_change=change_u, theta_change=change_t)
        stats.history.append(residuals)
        stats.residuals = residuals
        return max(v for v in residuals.values() if v == v)

    def step(self, state: FieldState, dt: float) -> tuple:
        """One converged step of size dt (or a RunError / NotConverged). Returns (new state, stats)."""
        start = time.perf_counter()
        it = state.copy()
        it.t, it.step, it.dt = state.t + dt, state.step + 1, dt
        stats = StepStats()
        self._attempt = stats
        num = self.numerics
        worst_by_sweep = []
        for _ in range(num.sweeps):
            worst = self._sweep(it, state, dt, stats)
            stats.sweeps += 1
            if worst <= num.sweep_tolerance and stats.sweeps >= MIN_SWEEPS:
                return it, _accepted(stats, start)
            worst_by_sweep.append(worst)
            if _cannot_converge(worst_by_sweep, num.sweep_tolerance, num.sweeps):
                if worst <= num.stall_tolerance:   # stalled close enough: accepted, and counted
                    stats.stalled_at = worst
                    return it, _accepted(stats, start)
                raise NotConverged(f"stalled after {stats.sweeps} sweeps ({_worst(stats)}): at its rate of "
                                   f"the last {STALL_WINDOW} sweeps it would not converge in {num.sweeps}")
        raise NotConverged(f"{num.sweeps} sweeps without convergence ({_worst(stats)})")

    def advance(self, state: FieldState) -> tuple:
        """A step with the state's planned dt, halved until it converges (down to dt_min);
        returns (new state whose .dt is the next step's, stats)."""
        dt = state.dt
        failures, wasted = [], 0
        while True:
            self._attempt = None
            try:
                new, stats = self.step(state, dt)
                break
            # a step can fail by not converging, by a non-finite or singular local block, or by a
            # linear solve that does not converge (a RunError naming the equation): a smaller step
            # is easier in each case
            except (NotConverged, np.linalg.LinAlgError, FloatingPointError, RunError) as exc:
                why = exc.why if isinstance(exc, NotConverged) else (
                    str(exc) if isinstance(exc, RunError) else f"{type(exc).__name__}: {exc}")
                wasted += self._attempt.sweeps if self._attempt is not None else 0
                failures.append(f"dt = {dt:.3g} s: {why}")
                dt *= 0.5
                if dt < self.numerics.dt_min:
                    raise RunError(f"the field step from t = {state.t:.6g} s did not converge down to "
                                   f"numerics.dt_min = {self.numerics.dt_min:g} s; last attempt: {why}"
                                   + self._algebraic_hint()) from None
        stats.retries, stats.failures, stats.failed_sweeps = len(failures), failures, wasted
        new.dt, stats.limit = self.next_dt(new, dt, stats)
        return new, stats

    def _algebraic_hint(self) -> str:
        """What the algebraic granular energy did in the failed attempt, where it explains it: its
        local equilibrium has no bound where a cell empties (the viscous heating stays while the
        dissipation goes as phi^2), and a transported theta is what the full balance gives there."""
        hot = self._attempt.hottest if self._attempt is not None else None
        if hot is None or hot[0] < HOT_THETA:
            return ""
        theta, i, phi = hot
        return (f"; the algebraic granular energy reached theta = {theta:.3g} m^2/s^2 in cell {i} (phi = {phi:.3g}), "
                "where the local balance leaves the shear heating nothing to balance it: run "
                "options.granular_energy=transport (docs/reduced.md)")

    def cfl_dt(self, state: FieldState) -> float:
        """The CFL limit [s]: numerics.cfl h / |U_k,f| over the faces where phase k carries mass (gas
        everywhere; a solid where its upwind fraction is at least numerics.residual_fraction)."""
        g, num = self.grid, self.numerics
        alpha = state.fractions(self.physics.v_1)
        speed = 0.0
        for k in range(3):
            for a in range(g.dim):
                f = np.abs(state.flux[k][a])
                if k in SOLIDS:
                    f = np.where(g.upwind(alpha[k], state.flux[k][a], a) >= num.residual_fraction, f, 0.0)
                speed = max(speed, float(np.max(f)) / g.spacing[a])
        return num.cfl / speed if speed > 0 else math.inf

    def next_dt(self, state: FieldState, dt: float, stats: StepStats) -> tuple:
        """(the next step [s], what set it: one of LIMITS) after a converged step of ``dt``."""
        num = self.numerics
        if num.dt_control == "target":
            swept = dt * min(1.5, max(0.5, (TARGET_SWEEPS / max(stats.sweeps, 1)) ** 0.5))
        else:
            swept = self._cost_rule(dt, stats)
        # in this order, so that a cap the sweep rule merely reached is named as the cap
        candidates = {"dt_max": num.dt_max, "cfl": self.cfl_dt(state), "sweeps": swept}
        limit = min(candidates, key=candidates.get)
        value = candidates[limit]
        if value < num.dt_min:
            return float(num.dt_min), "dt_min"
        if limit != "sweeps":   # the rule goes on from where the cap put dt
            self._cost.update(dt=value, direction=1, sweeps=0, time=0.0, steps=0, rate=math.inf)
        return float(value), limit

    def _cost_rule(self, dt: float, stats: StepStats) -> float:
        """MFIX's ADJUSTDT on sweeps: every COST_WINDOW steps compare the sweeps spent per simulated
        second (retried attempts included) with the previous window's; keep moving dt by DT_FACTOR
        in the same direction unless it rose by more than one sweep a step would explain, and turn
        round when it did. A retry halves dt (in advance) and turns the rule downwards; a cap
        (dt_max, CFL) turns it upwards again, so it can come back down from the cap."""
        c = self._cost
        if stats.retries:
            c.update(direction=-1, sweeps=0, time=0.0, steps=0, rate=math.inf, dt=dt)
            return dt
        c["sweeps"] += stats.sweeps + stats.failed_sweeps
        c["time"] += dt
        c["steps"] += 1
        base = c.get("dt") or dt
        if c["steps"] < COST_WINDOW:
            return base
        rate = c["sweeps"] / c["time"]
        # sweeps are whole numbers: going up, a rise of one sweep a step is noise, not a trend (at 4
        # sweeps a step it alone moves the rate by 25 %, and turned the rule round at random); going
        # down, any rise turns it round. The bias to longer steps is deliberate: a step also costs
        # what the sweep count does not see (closures, assembly, output checks)
        noise = c["steps"] / c["sweeps"] if c["direction"] > 0 else 0.0
        if rate > c["rate"] * (1.0 + noise) or (c["direction"] < 0 and rate >= c["rate"]):
            c["direction"] = -c["direction"]
        c.update(rate=rate, sweeps=0, time=0.0, steps=0)
        c["dt"] = base * DT_FACTOR ** c["direction"]
        return c["dt"]


def _cannot_converge(worst, tolerance, sweeps) -> bool:
    """True when the worst residual, falling at its geometric rate over the last STALL_WINDOW
    sweeps, would not reach ``tolerance`` within ``sweeps`` in all: the step is retried with a
    smaller dt now instead of spending the remaining sweeps (a cell chattering across a jump of a
    closure, such as Koch-Hill-Benyahia's at phi = 0.01, stalls a step this way)."""
    done = len(worst)
    if done < 2 * STALL_WINDOW:
        return False
    now, then = worst[-1], worst[-1 - STALL_WINDOW]
    if not (now > 0.0 and then > 0.0):
        return False
    rate = (now / then) ** (1.0 / STALL_WINDOW)
    if rate >= 1.0:
        return True
    return math.log(tolerance / now) / math.log(rate) > sweeps - done


def _worst(stats) -> str:
    measured = {k: v for k, v in stats.residuals.items() if v == v}
    name = max(measured, key=measured.get)
    return f"worst residual {name} = {measured[name]:.3g}"


def _change(new, old, *, scale=None):
    scale = float(np.max(np.abs(new))) if scale is None else float(scale)
    if scale == 0.0:
        return 0.0
    return float(np.max(np.abs(new - old)) / scale)


def _accepted(stats: StepStats, start: float) -> StepStats:
    """The stats of a step whose last sweep is accepted: its wall time, and what is measured of the
    accepted sweep only (the algebraic granular energy's dropped share)."""
    if stats.dropped_of is not None:
        stats.dropped, stats.dropped_of = stats.dropped_of(), None
    stats.seconds = time.perf_counter() - start
    return stats


def relax_flips(face, old, previous, relaxation) -> tuple:
    """(face fluxes to carry into the next sweep, their change over this sweep) [m/s]. On each
    face of each solid phase where this sweep's change of the flux reverses the sign of the last
    sweep's (``previous``; None on a step's first sweep) only ``relaxation`` of it is taken (the
    gas's fluxes, which carry the volume constraint just solved, are kept whole). An iteration
    flipping between two values there, with a factor below -1 per sweep, then contracts: a factor
    lambda becomes 1 - relaxation (1 - lambda), -0.03 for lambda = -1.05 at 0.5; a face converging
    monotonically is left alone. Where the iteration converges the changes vanish, so the answer
    is the unrelaxed one; what it moves between sweeps is conserved as any flux is (the population
    and momentum balances are conservative for whatever face fluxes they are given)."""
    change = [[face[k][a] - old[k][a] for a in range(len(face[k]))] for k in range(3)]
    if previous is None or relaxation >= 1.0:
        return face, change
    out = [list(fk) for fk in face]
    for k in SOLIDS:
        for a in range(len(face[k])):
            flip = change[k][a] * previous[k][a] < 0.0
            if flip.any():
                out[k][a] = np.where(flip, old[k][a] + relaxation * change[k][a], face[k][a])
                change[k][a] = out[k][a] - old[k][a]
    return out, change


def velocity_change(new, old, alpha, residual_fraction) -> float:
    """The largest change of a velocity over a sweep, relative to the largest speed [-], each cell
    counted by the volume flux the change moves: a solid phase's change is weighted by
    min(1, alpha_k / <alpha_k>) (the gas's by 1), and not counted where the phase is below
    numerics.residual_fraction, as in the CFL limit. Where a phase holds at least its mean fraction
    this is its velocity change; where it holds a thousandth of it, an error of a thousand times
    the tolerance moves what a converged cell's error would. A phase with next to nothing in a cell
    can chatter there between sweeps without moving anything: below the residual fraction that
    chatter stalled the structured 2-D plane at phi = 0.01 (velocity_change 1e-3 to 4e-2, retried
    down to 1e-5 s); just above it (doublets at phi_2 = 3e-6 beside singlets at 2e-3, flipping
    between two values every sweep) it still held that plane's step near 6e-5 s."""
    weights = [np.where(alpha[k] >= residual_fraction, np.minimum(1.0, alpha[k] / max(float(np.mean(alpha[k])),
                                                                                        1e-300)), 0.0)
               for k in SOLIDS] + [np.ones_like(alpha[2])]
    speed = max(float(np.max(np.abs(c)[weights[k] > 0.0], initial=0.0)) for k, uk in enumerate(new) for c in uk) + 1e-12
    change = max(float(np.max(weights[k] * np.abs(n - o), initial=0.0))
                 for k, (nk, ok) in enumerate(zip(new, old)) for n, o in zip(nk, ok))
    return change / speed


__all__ = ["Stepper", "StepStats", "NotConverged", "LIMITS", "relax_flips", "velocity_change"]
