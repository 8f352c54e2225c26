"""The homogeneous (0-D) scene: the balances of docs/model.md §3 with every gradient zero (§6).

Unknowns (n_1, n_2, u_1y, u_2y, u_gy, theta). The momenta are integrated in conservative form,
M_i = rho_s phi_i u_i and M_g = rho_g eps_g u_g, so that total momentum and n_1 + 2 n_2 are linear
invariants that the stiff integrator preserves to round-off; theta is integrated as ln(theta),
which keeps it positive across the many decades it visits. Exact for the uniform state of the
periodic box, for as long as that state is stable. Never imports FiPy.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from . import report as reporting
from .errors import ClosureError, RunError
from .params import Scene
from .physics import PHI_FLOOR, Physics

# u_i = M_i/(rho_s phi_i) is 0/0 while a species is absent (no doublets at the start; no singlets
# when everything sticks): regularise each with a vanishing phantom fraction moving with the
# solids' mean velocity, so that new doublets (or singlets) are born with the velocity they carry.
_PHI_FLOOR = PHI_FLOOR
# the integrator's absolute tolerance on every scaled unknown (n_i/n_ref, M_i/m_ref, ln theta) is
# _ATOL_PER_RTOL numerics.rtol; a number density within _NEGATIVE_ATOLS of those below zero is
# that tolerance at work, clipped to 0 in the report; below that it is an error
_ATOL_PER_RTOL = 1e-3
_NEGATIVE_ATOLS = 10.0


class _NonFinite(Exception):
    """Raised inside the right-hand side: the state or its derivative is not finite at time t."""

    def __init__(self, t, z):
        super().__init__(t)
        self.t, self.z = t, np.array(z, copy=True)


class _TooManyEvaluations(Exception):
    """Raised inside the right-hand side: numerics.max_rhs_evaluations reached at time t."""

    def __init__(self, t):
        super().__init__(t)
        self.t = t


@dataclass
class HomogeneousResult:
    """Time series and final report of one homogeneous run (lab-frame velocities)."""

    scene: Scene
    time: np.ndarray
    series: dict            # name -> array over time
    report: dict            # final values and diagnostics
    stats: dict = field(default_factory=dict)   # integrator counters and wall time

    def to_dict(self, *, series=False) -> dict:
        scene = self.scene.to_dict()
        out = {**self.report, "definition": scene, "closures": scene["closures"], "options": scene["options"],
               "stats": self.stats}
        if series:
            out["series"] = {"time": self.time.tolist(), **{k: v.tolist() for k, v in self.series.items()}}
        # the units of the quantities this document holds (report keys; series keys with the series)
        out["units"] = reporting.units_of(list(self.report) + list(out.get("series", ())))
        return out


class HomogeneousODE:
    """Right-hand side of the 0-D balances of k scenes at once on the scaled state z.

    z has 6 k entries laid out component-major, (n_1, n_2, M_1, M_2, M_g, ln theta) x k scenes;
    the call is vectorised over extra columns (z of shape (6 k, m)), as solve_ivp's
    finite-difference Jacobian wants. ``physics`` is one scene's Physics (k = 1) or a
    :meth:`Physics.stacked` batch whose constants are (k, 1) columns.
    """

    def __init__(self, physics: Physics, phi, on_time=None, max_evaluations=None):
        self.physics = physics
        self.on_time = on_time   # progress callback, called with each t the integrator visits
        self.max_evaluations, self.evaluations = max_evaluations, 0
        self.k = np.size(phi)
        self.phi = np.reshape(np.asarray(phi, dtype=float), (self.k, 1)) if self.k > 1 else float(phi)
        self.n_ref = self.phi / physics.v_1                 # singlet-equivalent density [m^-3]
        self.m_ref = physics.rho_s * self.phi               # momentum per (m/s) [kg m^-3]
        self.G = physics.mean_pressure_gradient(self.phi)

    def _split(self, z):
        if z.ndim == 1 and self.k == 1 and not np.iscomplexobj(z):
            # one scene, one state (solve_ivp's usual call): numpy scalars cost ~2x less than 1x1 arrays
            return [float(v) for v in z]
        return np.reshape(z, (6, self.k, -1))

    def unpack(self, z):
        """Physical state (n_1, n_2, u_1, u_2, u_g, theta), each of shape (k, m) (or scalars for a
        single state of a single scene); velocities are the vertical components [m s^-1]."""
        ph, z = self.physics, self._split(z)
        n_1, n_2 = z[0] * self.n_ref, z[1] * self.n_ref
        phi_1, phi_2 = n_1 * ph.v_1, n_2 * ph.v_2
        m_1, m_2, m_g = z[2] * self.m_ref, z[3] * self.m_ref, z[4] * self.m_ref
        floor = _PHI_FLOOR * self.phi
        u_s = (m_1 + m_2) / (ph.rho_s * self.phi)          # the solids' mean velocity
        u_1 = (m_1 + ph.rho_s * floor * u_s) / (ph.rho_s * (phi_1 + floor))
        u_2 = (m_2 + ph.rho_s * floor * u_s) / (ph.rho_s * (phi_2 + floor))
        u_g = m_g / (ph.rho_g * (1.0 - self.phi)) if ph.has_gas else 0.0 * u_1
        return n_1, n_2, u_1, u_2, u_g, np.exp(z[5])

    def sources(self, z, *, transport=False, check=False):
        n_1, n_2, u_1, u_2, u_g, theta = self.unpack(z)
        src = self.physics.sources(n_1, n_2, (u_1,), (u_2,), (u_g,), theta, self.G,
                                   phi=self.phi + 0.0 * n_1, transport=transport, check=check)
        return src, theta

    def __call__(self, t, z):
        if self.on_time is not None:
            self.on_time(t)
        self.evaluations += 1
        if self.max_evaluations is not None and self.evaluations > self.max_evaluations:
            raise _TooManyEvaluations(t)
        try:
            src, theta = self.sources(z)
        except ClosureError as exc:   # a plugin's result refused: say when
            raise ClosureError(exc.kind, exc.label, f"{exc.problem} at t = {t:.6g} s") from None
        # (3/2) rho_s phi dtheta/dt = energy source (phi is constant in 0-D)
        dlntheta = src.energy / (1.5 * self.physics.rho_s * self.phi * theta)
        out = [src.n_1 / self.n_ref, src.n_2 / self.n_ref, src.mom_1[0] / self.m_ref,
               src.mom_2[0] / self.m_ref, src.mom_g[0] / self.m_ref, dlntheta]
        if z.ndim == 1 and self.k == 1:
            out = np.array(out if np.iscomplexobj(z) else [float(v) for v in out])
        else:
            out = np.stack(out).reshape(z.shape)
        if not np.isfinite(out).all():   # one check per call: a few microseconds
            raise _NonFinite(t, z)
        return out

    def initial(self, theta0):
        theta0 = np.broadcast_to(np.asarray(theta0, dtype=float), (self.k,))
        zeros = np.zeros(self.k)
        return np.concatenate([zeros + 1.0, zeros, zeros, zeros, zeros, np.log(theta0)])

    def jac_sparsity(self):
        """Scenes are independent: 6 x 6 dense blocks, one per scene (6 groups of columns)."""
        from scipy.sparse import csr_matrix, eye, kron

        return csr_matrix(kron(np.ones((6, 6)), eye(self.k)))

    def diagnosis(self, t, z) -> str:
        """One line: what was not finite at (t, z), and in which scene of a batch."""
        zs = np.reshape(np.asarray(z, dtype=float), (6, self.k, -1))[..., 0]
        ph = self.physics
        for i in range(self.k):
            one = ph if self.k == 1 else _column(ph, i)
            phi = self.phi if self.k == 1 else float(self.phi[i, 0])
            ode = HomogeneousODE(one, phi)
            zi = zs[:, i]
            if not np.all(np.isfinite(zi)):
                why = "the state itself is not finite"
            else:
                n_1, n_2, u_1, u_2, u_g, theta = ode.unpack(zi)
                # transport=False: the path the integration takes (HomogeneousODE.sources)
                why = one.diagnose(n_1, n_2, (u_1,), (u_2,), (u_g,), theta, ode.G, phi=phi, transport=False)
            if why:
                where = f" in scene {i + 1} of {self.k}" if self.k > 1 else ""
                return f"non-finite value at t = {t:.6g} s{where}: {why}"
        return f"non-finite value at t = {t:.6g} s"


def _column(physics: Physics, i: int) -> Physics:
    """Scene i of a stacked batch as a one-scene Physics."""
    import copy

    out = copy.copy(physics)
    for name, value in vars(physics).items():
        if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[1] == 1:
            setattr(out, name, float(value[i, 0]))
    return out


def _series(ode: HomogeneousODE, scenes, z: np.ndarray, clip: float) -> list:
    """Reported quantities over time for each scene (z: (6 k, nt)); velocities in the lab frame.
    ``clip``: |n_i| below clip n_ref is the integrator's tolerance at work, reported as >= 0."""
    src, theta = ode.sources(z)
    n_1, n_2, u_1, u_2, u_g, _ = ode.unpack(z)
    loc = src.local
    zs = ode._split(z)
    m_ref = np.broadcast_to(ode.m_ref, (ode.k, 1))
    n_ref = np.broadcast_to(ode.n_ref, (ode.k, 1))
    # the integrator's tolerance can leave a species that never forms slightly below 0: clip that
    # to zero (a real negative density is an error, raised by run_batch)
    n_1 = np.where(np.abs(n_1) < clip * n_ref, np.maximum(n_1, 0.0), n_1)
    n_2 = np.where(np.abs(n_2) < clip * n_ref, np.maximum(n_2, 0.0), n_2)
    every = dict(n_1=n_1, n_2=n_2, theta=theta, agglomerate_fraction=reporting.agglomerate_fraction(n_1, n_2),
                 e_eff=loc.e_eff, s_agg=loc.s_agg, s_brk=loc.s_brk, k_21=loc.k_21,
                 beta_1=loc.beta_1, beta_2=loc.beta_2, u_1=u_1, u_2=u_2, u_g=u_g,
                 energy_gain=src.energy_gain, energy_loss=src.energy_loss,
                 phi_1=loc.phi_1, phi_2=loc.phi_2,
                 # zero-momentum frame: stays 0 (unless a scene's term puts a net force on the box)
                 mixture_momentum=(zs[2] + zs[3] + zs[4]) * m_ref,
                 particle_volume=zs[0] + 2.0 * zs[1])                # (n_1 + 2 n_2)/n_ref: stays 1
    out = []
    for i, scene in enumerate(scenes):
        s = {key: np.broadcast_to(val, (ode.k, z.shape[-1]))[i].copy() for key, val in every.items()}
        phi_1, phi_2 = s.pop("phi_1"), s.pop("phi_2")
        if scene.gas is not None:
            c = reporting.lab_frame_shift(s["u_g"], 1.0 - scene.solids_fraction, scene.gas.velocity,
                                          scene.options.gas_velocity_kind)
            slip_1, slip_2 = s["u_g"] - s["u_1"], s["u_g"] - s["u_2"]
            s.update(u_1=s["u_1"] + c, u_2=s["u_2"] + c, u_g=s["u_g"] + c,
                     slip_singlet=slip_1, slip_doublet=slip_2)
            s["entrainment_rate"] = reporting.entrainment_rate(scene.particles.rho,
                                                               phi_1 * s["u_1"] + phi_2 * s["u_2"])
        else:   # no gas: no gas velocity, no gas drag
            for key in ("u_g", "beta_1", "beta_2"):
                del s[key]
        out.append(s)
    return out


def run(scene: Scene) -> HomogeneousResult:
    """Integrate the homogeneous scene from the paper's initial state to ``scene.end_time``."""
    return run_batch([scene])[0]


def batch_key(scene: Scene):
    """Scenes with equal keys can share one vectorised integration (:func:`run_batch`)."""
    return (tuple(sorted(scene.all_closures.items())), scene.options, scene.gas is None,
            scene.end_time, scene.numerics)


REPORT_KEYS = ("agglomerate_fraction", "theta", "e_eff", "s_agg", "s_brk", "entrainment_rate",
               "slip_singlet", "slip_doublet", "u_1", "u_2", "u_g")
GAS_KEYS = ("entrainment_rate", "slip_singlet", "slip_doublet", "u_g")   # reported only with gas


def row_keys(scene: Scene) -> set:
    """The numeric quantities a run of ``scene`` reports (a sweep row's keys to draw)."""
    keys = {"solids_fraction", "v_a_crit", "v_b_crit", "end_time", *REPORT_KEYS}
    if scene.gas is None:
        keys -= set(GAS_KEYS)
    if scene.cohesion.hamaker is not None:
        keys.add("hamaker")
    return keys


def run_batch(scenes: list, *, on_time=None) -> list:
    """Integrate k scenes that differ only in numbers (materials, cohesion, phi, theta0) as one
    vectorised stiff system with a block-diagonal Jacobian: a sweep costs little more than one
    scene. The common step size is set by the hardest scene, so each result matches its own run
    to the integrator's tolerance. Returns one :class:`HomogeneousResult` per scene.
    ``on_time(t)`` is called as the integration advances (progress bars).

    A non-finite value, a negative number density, more than ``numerics.max_rhs_evaluations``
    evaluations or an integrator failure raises :class:`~cohfipy.errors.RunError` saying what,
    where and when (a misbehaving closure by name). NumPy's floating-point warnings are silenced
    throughout: what they would warn of is caught by these checks.
    """
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return _run_batch(scenes, on_time)


def _run_batch(scenes: list, on_time) -> list:
    start = time.perf_counter()
    if len({batch_key(s) for s in scenes}) != 1:
        raise ValueError("run_batch: scenes differ in closures, options, gas, end_time or numerics")
    first = scenes[0]
    numerics = first.numerics
    physics = [Physics(s) for s in scenes]
    batch = physics[0] if len(scenes) == 1 else Physics.stacked(physics)
    ode = HomogeneousODE(batch, np.array([s.solids_fraction for s in scenes]) if len(scenes) > 1
                         else first.solids_fraction, on_time=on_time, max_evaluations=numerics.max_rhs_evaluations)
    t_eval = np.linspace(0.0, first.end_time, numerics.samples)
    atol = _ATOL_PER_RTOL * numerics.rtol
    method = numerics.method
    if method == "auto":
        method = "BDF" if len(scenes) > 1 else "LSODA"
    extra = {"jac_sparsity": ode.jac_sparsity()} if len(scenes) > 1 and method != "LSODA" else {}
    z0 = ode.initial([s.theta0 for s in scenes])
    try:
        ode(0.0, z0 if len(scenes) == 1 else z0[:, None])   # a plugin's first result is checked here
        sol = solve_ivp(ode, (0.0, first.end_time), z0, method=method, t_eval=t_eval, rtol=numerics.rtol,
                        atol=atol,
                        # one scene: scalar calls take the RHS's fast path; a batch: one call per
                        # column group of the block-diagonal finite-difference Jacobian
                        vectorized=len(scenes) > 1, **extra)
    except _NonFinite as bad:
        raise RunError(f"homogeneous run stopped: {ode.diagnosis(bad.t, bad.z)}") from None
    except _TooManyEvaluations as stop:
        raise RunError(f"homogeneous run stopped at t = {stop.t:.6g} s of {first.end_time:g} s: "
                       f"{numerics.max_rhs_evaluations} right-hand-side evaluations "
                       "(numerics.max_rhs_evaluations) were not enough; the scene is extremely stiff "
                       "(check the closures), or raise that cap") from None
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:   # e.g. a singular Newton matrix
        raise RunError(f"homogeneous integrator ({method}) failed: {type(exc).__name__}: {exc}") from None
    if sol.status != 0:
        raise RunError(f"homogeneous integrator stopped at t = {sol.t[-1] if sol.t.size else 0.0:.6g} s: "
                       f"{sol.message}")
    wall = time.perf_counter() - start
    clip = _NEGATIVE_ATOLS * atol
    results = []
    for i, (scene, phys, series) in enumerate(zip(scenes, physics, _series(ode, scenes, sol.y, clip))):
        zs = np.reshape(sol.y, (6, len(scenes), -1))[:, i]   # z_0, z_1 = n_1/n_ref, n_2/n_ref
        if np.min(zs[:2]) < -clip:
            species = "n_1" if np.min(zs[0]) < np.min(zs[1]) else "n_2"
            raise RunError(f"homogeneous run: {species} became negative ({np.min(zs[:2]):.3g} n_ref, beyond the "
                           f"integrator's tolerance) in scene '{scene.name}'; tighten numerics.rtol")
        summary = reporting.summarise(sol.t, series, steady_tolerance=scene.options.steady_tolerance,
                                      averaging_window=scene.options.averaging_window,
                                      floors={"theta": scene.numerics.theta_floor})
        values = summary["values"]
        report = dict(scene="homogeneous", name=scene.name, solids_fraction=scene.solids_fraction,
                      v_a_crit=phys.v_a_crit, v_b_crit=phys.v_b_crit, end_time=scene.end_time)
        report.update({k: values[k] for k in REPORT_KEYS if k in values})
        report.update(steady=summary["steady"], reported_as=summary["reported_as"],
                      relative_change=summary["relative_change"], not_judged=summary["not_judged"],
                      steady_window=summary["steady_window"],
                      average_window=summary["average_window"],
                      mean={k: summary["mean"][k] for k in REPORT_KEYS if k in summary["mean"]},
                      std={k: summary["std"][k] for k in REPORT_KEYS if k in summary["std"]},
                      notes=_notes(scene, phys, values, summary))
        if phys.cohesion.hamaker is not None:
            report["hamaker"] = phys.cohesion.hamaker
        stats = dict(nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu), wall_time=wall,
                     batch_size=len(scenes), method=method)
        results.append(HomogeneousResult(scene, sol.t, series, report, stats))
    return results


def _notes(scene, phys, values, summary) -> list:
    """Plain-language remarks a user should see beside the numbers."""
    notes = []
    if not summary["steady"]:
        t0, t1 = summary["average_window"]
        notes.append(f"not steady: the values are means over t in [{t0:.6g}, {t1:.6g}] s (std in 'std'); "
                     "run longer (end_time) for the steady state")
    if values["theta"] <= reporting.AT_FLOOR * phys.theta_floor:
        notes.append("theta is at numerics.theta_floor: nothing heats the particles in this uniform state "
                     "(no doublets, so no singlet-doublet slip)")
    if scene.solids_fraction in phys.drag_jumps:   # the closure declares where it jumps
        notes.append(f"phi = {scene.solids_fraction:g} is a branch point of the drag closure "
                     f"{scene.closures['drag']} (Koch-Hill-Benyahia's jumps by 10 % there); the dilute branch is used")
    chosen = [f"options.{k} = {v}" for k, v in (("granular_energy", scene.options.granular_energy),
                                                 ("population", scene.options.population))
              if v in ("algebraic", "equilibrium")]
    if chosen:
        notes.append(f"{' and '.join(chosen)}: a field-scene reduction; a uniform box transports nothing, so its "
                     "steady state is the local equilibrium already, and this scene integrates the full balances "
                     "to it (from the cold start the reduced forms would not leave it: docs/reduced.md)")
    return notes
