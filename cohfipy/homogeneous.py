"""The homogeneous (0-D) scene: the balances of MODEL.md with every gradient zero (MODEL.md s4).

Unknowns (n_1, n_2, u_1y, u_2y, u_gy, theta). The momenta are integrated in conservative form,
M_i = rho_s phi_i u_i and M_g = rho_g eps_g u_g, so that total momentum and n_1 + 2 n_2 are linear
invariants that the stiff integrator preserves to round-off; theta is integrated as ln(theta),
which keeps it positive across the many decades it visits. Exact for the uniform state of the
periodic box, for as long as that state is stable. Never imports FiPy.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .errors import RunError
from .physics import Physics, agglomerate_fraction, lab_frame_shift
from .params import Scene

# u_2 = M_2/(rho_s phi_2) is 0/0 while there are no doublets: new doublets are born with u_1
# (the transfer term), so regularise with a vanishing phantom doublet fraction moving with u_1.
_PHI_FLOOR = 1e-14


@dataclass
class HomogeneousResult:
    """Time series and final report of one homogeneous run (lab-frame velocities)."""

    scene: Scene
    time: np.ndarray
    series: dict            # name -> array over time
    report: dict            # final values and diagnostics
    stats: dict = field(default_factory=dict)   # integrator counters and wall time

    def to_dict(self, *, series=False) -> dict:
        out = {**self.report, "scene": self.scene.to_dict(), "closures": dict(self.scene.all_closures),
               "options": self.scene.to_dict()["options"], "stats": self.stats}
        if series:
            out["series"] = {"time": self.time.tolist(), **{k: v.tolist() for k, v in self.series.items()}}
        return out


class HomogeneousODE:
    """Right-hand side of the 0-D balances on the scaled state z (vectorised over columns)."""

    def __init__(self, physics: Physics, phi: float):
        self.physics = physics
        self.phi = phi
        self.n_ref = phi / physics.v_1                 # singlet-equivalent density [m^-3]
        self.m_ref = physics.rho_s * phi               # momentum per (m/s) [kg m^-3]
        self.G = physics.mean_pressure_gradient(phi)
        self.rho_g = physics.gas.rho if physics.gas is not None else 0.0

    def unpack(self, z):
        """Physical state (n_1, n_2, u_1, u_2, u_g, theta) from the scaled state z."""
        ph = self.physics
        n_1, n_2 = z[0] * self.n_ref, z[1] * self.n_ref
        phi_1, phi_2 = n_1 * ph.v_1, n_2 * ph.v_2
        eps_g = 1.0 - self.phi
        m_1, m_2, m_g = z[2] * self.m_ref, z[3] * self.m_ref, z[4] * self.m_ref
        u_1 = m_1 / (ph.rho_s * phi_1)
        floor = _PHI_FLOOR * self.phi
        u_2 = (m_2 + ph.rho_s * floor * u_1) / (ph.rho_s * (phi_2 + floor))
        u_g = m_g / (self.rho_g * eps_g) if self.rho_g > 0 else 0.0 * u_1
        return n_1, n_2, u_1, u_2, u_g, np.exp(z[5])

    def sources(self, z):
        n_1, n_2, u_1, u_2, u_g, theta = self.unpack(z)
        return self.physics.sources(n_1, n_2, u_1, u_2, u_g, theta, self.G, phi=self.phi), theta

    def __call__(self, t, z):
        src, theta = self.sources(z)
        # (3/2) rho_s phi dtheta/dt = energy source (phi is constant in 0-D)
        phi = src.local.phi
        dlntheta = src.energy / (1.5 * self.physics.rho_s * phi * theta)
        return np.array([src.n_1 / self.n_ref, src.n_2 / self.n_ref, src.mom_1 / self.m_ref,
                         src.mom_2 / self.m_ref, src.mom_g / self.m_ref, dlntheta])

    def initial(self, theta0):
        return np.array([1.0, 0.0, 0.0, 0.0, 0.0, np.log(theta0)])


def _series(ode: HomogeneousODE, scene: Scene, z: np.ndarray) -> dict:
    """Reported quantities over time (z has shape (6, nt)); velocities in the lab frame."""
    src, theta = ode.sources(z)
    n_1, n_2, u_1, u_2, u_g, _ = ode.unpack(z)
    loc = src.local
    out = dict(n_1=n_1, n_2=n_2, theta=theta, agglomerate_fraction=agglomerate_fraction(n_1, n_2),
               e_eff=loc.e_eff, s_agg=loc.s_agg, s_brk=loc.s_brk, k_21=loc.k_21,
               beta_1=loc.beta_1, beta_2=loc.beta_2)
    if scene.gas is not None:
        c = lab_frame_shift(u_g, loc.eps_g, scene.gas.velocity, scene.options.gas_velocity_kind)
        out.update(u_1=u_1 + c, u_2=u_2 + c, u_g=u_g + c, slip_singlet=u_g - u_1, slip_doublet=u_g - u_2,
                   entrainment_rate=ode.physics.rho_s * (loc.phi_1 * (u_1 + c) + loc.phi_2 * (u_2 + c)))
    else:
        out.update(u_1=u_1, u_2=u_2)
    out["mixture_momentum"] = (z[2] + z[3] + z[4]) * ode.m_ref   # zero-momentum frame: stays 0
    out["particle_volume"] = (z[0] + 2.0 * z[1])                  # (n_1 + 2 n_2)/n_ref: stays 1
    return out


STEADY_KEYS = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet")


def steadiness(t, series, tolerance):
    """Max relative change of the reported quantities over the last quarter of the run."""
    last = t >= t[0] + 0.75 * (t[-1] - t[0])
    changes = {}
    for key in STEADY_KEYS:
        if key in series:
            q = series[key][last]
            scale = max(abs(q[-1]), 1e-300)
            changes[key] = float((q.max() - q.min()) / scale)
    worst = max(changes.values()) if changes else 0.0
    return worst <= tolerance, changes


def run(scene: Scene) -> HomogeneousResult:
    """Integrate the homogeneous scene from the paper's initial state to ``scene.end_time``."""
    start = time.perf_counter()
    physics = Physics(scene)
    ode = HomogeneousODE(physics, scene.solids_fraction)
    t_eval = np.linspace(0.0, scene.end_time, scene.numerics.samples)
    rtol = scene.numerics.rtol
    sol = solve_ivp(ode, (0.0, scene.end_time), ode.initial(scene.theta0), method=scene.numerics.method,
                    t_eval=t_eval, rtol=rtol, atol=rtol * 1e-3, vectorized=True)
    if sol.status != 0:
        raise RunError(f"homogeneous integrator stopped at t = {sol.t[-1] if sol.t.size else 0.0:.6g} s: "
                       f"{sol.message}")
    series = _series(ode, scene, sol.y)
    steady, changes = steadiness(sol.t, series, scene.options.steady_tolerance)
    final = {k: float(v[-1]) for k, v in series.items()}
    report = dict(scene_kind="homogeneous", name=scene.name, solids_fraction=scene.solids_fraction,
                  v_a_crit=physics.v_a_crit, v_b_crit=physics.v_b_crit,
                  agglomerate_fraction=final["agglomerate_fraction"], theta=final["theta"],
                  e_eff=final["e_eff"], s_agg=final["s_agg"], s_brk=final["s_brk"],
                  steady=bool(steady), relative_change_last_quarter=changes,
                  end_time=scene.end_time)
    if physics.cohesion.hamaker is not None:
        report["hamaker"] = physics.cohesion.hamaker
    for key in ("entrainment_rate", "slip_singlet", "slip_doublet", "u_1", "u_2", "u_g"):
        if key in final:
            report[key] = final[key]
    stats = dict(nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu),
                 wall_time=time.perf_counter() - start)
    return HomogeneousResult(scene, sol.t, series, report, stats)
