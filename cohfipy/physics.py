"""The model: chosen closures + options -> the local source terms of MODEL.md, on arrays.

One source of truth for every scene: the homogeneous ODEs, the FiPy fields and the stability
analysis all evaluate :meth:`Physics.local` and :meth:`Physics.sources`. Inputs are numpy arrays
of any (common, broadcastable) shape; nothing here knows about meshes. Index 1 = singlets,
2 = doublets, g = gas; y (index 1 of a vector) is vertical, gravity is -|g| y.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import closures as registry
from .closures.cohesion import collision_rates
from .closures.exchange import koch_sangani_slip_source
from .closures.kinetic import KineticCoefficients, gas_modified_transport
from .closures.radial import carnahan_starling_derivative, carnahan_starling_g0
from .params import G_ACCEL, Scene

DOUBLET_DIAMETER_RATIO = 2.0 ** (1.0 / 3.0)   # volume-equivalent d_2 / d_1 (CLOSURES.md s0)


@dataclass(frozen=True)
class Local:
    """Local algebraic closures at one state (arrays, SI units)."""

    phi_1: np.ndarray      # singlet volume fraction [-]
    phi_2: np.ndarray      # doublet volume fraction [-]
    phi: np.ndarray        # total solid fraction [-]
    eps_g: np.ndarray      # gas volume fraction [-]
    g0_11: np.ndarray      # pair radial distribution functions [-]
    g0_12: np.ndarray
    s_agg: np.ndarray      # success factor of aggregation [-] (seed Eq. 3)
    s_brk: np.ndarray      # success factor of breakage [-] (seed Eq. 4)
    e_eff: np.ndarray      # <e_eff> [-] (seed Eq. 9)
    n_11: np.ndarray       # collision rates N_11, N_12 [m^-3 s^-1]
    n_12: np.ndarray
    r_agg: np.ndarray      # aggregation rate N_11 S_agg [m^-3 s^-1]
    r_brk: np.ndarray      # breakage rate N_12 S_brk [m^-3 s^-1]
    beta_1: np.ndarray     # gas-solid drag coefficients [kg m^-3 s^-1]
    beta_2: np.ndarray
    k_21: np.ndarray       # singlet-doublet drag coefficient [kg m^-3 s^-1]
    zeta0: np.ndarray      # zeroth-order cooling rate [s^-1]
    j_gas: np.ndarray      # net gas-solid fluctuation exchange (sink) [W m^-3]
    kinetic: Optional[KineticCoefficients]  # Garzo-Dufty set at total phi, d_1, <e_eff> (transport=True)


@dataclass(frozen=True)
class Sources:
    """Local (gradient-free) source terms of the balances (MODEL.md s2), arrays, SI units."""

    n_1: np.ndarray        # dn1/dt sources [m^-3 s^-1]: -2 R_agg + 2 R_brk
    n_2: np.ndarray        #                              R_agg - R_brk
    mom_1: np.ndarray      # y-momentum sources per volume [N m^-3], conservative form
    mom_2: np.ndarray
    mom_g: np.ndarray
    energy: np.ndarray     # (3/2) d(rho_s phi theta)/dt source [W m^-3]
    local: Local


class Physics:
    """The model of one :class:`~cohfipy.params.Scene`: resolved closures, constants and sources."""

    def __init__(self, scene: Scene):
        self.scene = scene
        p, c = scene.particles, scene.cohesion.resolved(scene.particles)
        self.cohesion = c
        self.d_1 = p.d                                   # [m]
        self.d_2 = DOUBLET_DIAMETER_RATIO * p.d          # volume-equivalent doublet diameter [m]
        self.d_12 = c.d12_ratio * p.d                    # singlet-doublet collision diameter [m]
        self.v_1 = p.volume                              # [m^3]
        self.v_2 = 2.0 * p.volume
        self.m_1 = p.mass                                # [kg]
        self.m_2 = 2.0 * p.mass
        self.rho_s = p.rho
        self.e_int = p.e_int
        self.v_a_crit = c.v_a_crit
        self.v_b_crit = c.v_b_crit
        self.has_gas = scene.gas is not None
        self.rho_g = scene.gas.rho if self.has_gas else 0.0      # [kg m^-3]
        self.mu_g = scene.gas.mu if self.has_gas else 0.0        # [Pa s]
        names = scene.all_closures
        self.drag = registry.get("drag", names["drag"])
        self.radial = registry.get("radial", names["radial"])
        self.kinetic = registry.get("kinetic", names["kinetic"])
        self.solids_drag = registry.get("solids_drag", names["solids_drag"])
        self.cohesion_model = registry.get("cohesion", names["cohesion"])
        self.exchange = registry.get("exchange", names["exchange"])
        self.options = scene.options

    # ------------------------------------------------------------------------------------------
    def mean_pressure_gradient(self, phi_mean) -> float:
        """G = (rho_s <phi> + rho_g <eps_g>) |g| [Pa m^-1], the imposed mean pressure gradient."""
        return (self.rho_s * phi_mean + self.rho_g * (1.0 - phi_mean)) * G_ACCEL

    # numeric constants that may differ between the scenes of a batch (see :meth:`stacked`)
    BATCHABLE = ("d_1", "d_2", "d_12", "v_1", "v_2", "m_1", "m_2", "rho_s", "e_int",
                 "v_a_crit", "v_b_crit", "rho_g", "mu_g")

    @classmethod
    def stacked(cls, physics: list) -> "Physics":
        """One Physics for k scenes that differ only in numbers: each constant becomes a (k, 1)
        column, so states of shape (k, m) evaluate all k scenes at once (batched sweeps)."""
        first = physics[0]
        for other in physics[1:]:
            if not first.batchable_with(other):
                raise ValueError("scenes differ in closures, options or gas presence: not batchable")
        out = copy.copy(first)
        for name in cls.BATCHABLE:
            setattr(out, name, np.array([getattr(p, name) for p in physics], dtype=float)[:, None])
        return out

    def batchable_with(self, other: "Physics") -> bool:
        return (self.scene.all_closures == other.scene.all_closures and self.options == other.options
                and self.has_gas == other.has_gas)

    def local(self, n_1, n_2, theta, slip_1, slip_2, slip_12, *, phi=None, transport=True) -> Local:
        """Local closures at number densities n_i [m^-3], theta [m^2 s^-2] and slip magnitudes
        |u_g - u_1|, |u_g - u_2|, |u_1 - u_2| [m s^-1].

        ``transport=False`` skips the Garzo-Dufty transport coefficients (only zeta0 is needed
        without gradients) when the kinetic closure offers a ``cooling_rate`` fast path.
        ``phi``: the total solid fraction when the caller knows it exactly (the homogeneous scene,
        where n_1 + 2 n_2 is invariant); otherwise phi_1 + phi_2. This matters at phi = 0.01 exactly
        (Case I), where Koch-Hill-Benyahia drag jumps by 10 % and round-off would flip it."""
        phi_1, phi_2 = n_1 * self.v_1, n_2 * self.v_2
        phi = phi_1 + phi_2 if phi is None else phi + 0.0 * phi_1
        g0_11, g0_12 = self.radial(phi_1, phi_2, self.d_1, self.d_2)
        coh = self.cohesion_model(theta, self.v_a_crit, self.v_b_crit, self.e_int)
        n_11, n_12 = collision_rates(n_1, n_2, self.d_1, self.d_12, g0_11, g0_12, theta,
                                     kind=self.options.collision_rates)
        if self.has_gas:
            # both species in one vectorised call (the drag laws broadcast over a leading axis)
            beta_1, beta_2 = self.drag(phi, _pair(phi_1, phi_2), _pair(slip_1, slip_2),
                                       _pair(self.d_1 + 0.0 * phi, self.d_2 + 0.0 * phi), self.rho_g, self.mu_g)
        else:
            beta_1 = beta_2 = np.zeros_like(phi)
        k_21 = self.solids_drag(n_1, n_2, self.m_1, self.m_2, self.d_12, g0_12, coh.e_eff, theta, slip_12)
        # the monodisperse Garzo-Dufty closures at total phi, d_1 and <e_eff> (MODEL.md s2)
        g0 = carnahan_starling_g0(phi)
        fast = getattr(self.kinetic, "cooling_rate", None)
        if transport or fast is None:
            kin = self.kinetic(phi, theta, self.d_1, self.rho_s, coh.e_eff, g0,
                               carnahan_starling_derivative(phi), chi_derivative=self.options.chi_derivative)
            zeta0 = kin.zeta0
            if self.options.mfix_gas_terms and self.has_gas:
                kin = gas_modified_transport(kin, phi, theta, self.d_1, self.rho_s, g0, beta_1 + beta_2)
        else:
            kin, zeta0 = None, fast(phi, theta, self.d_1, coh.e_eff, g0)
        j_gas = self.exchange(beta_1, beta_2, theta)
        if self.options.mfix_gas_terms and self.has_gas:   # slip production counts as negative J_gas
            j_gas = j_gas - (koch_sangani_slip_source(phi_1, slip_1, self.d_1, g0, self.mu_g, self.rho_s, theta)
                             + koch_sangani_slip_source(phi_2, slip_2, self.d_2, g0, self.mu_g, self.rho_s, theta))
        return Local(phi_1, phi_2, phi, 1.0 - phi, g0_11, g0_12, coh.s_agg, coh.s_brk, coh.e_eff,
                     n_11, n_12, n_11 * coh.s_agg, n_12 * coh.s_brk, beta_1, beta_2, k_21, zeta0, j_gas, kin)

    def sources(self, n_1, n_2, u_1, u_2, u_g, theta, G, *, phi=None, transport=True) -> Sources:
        """Gradient-free sources of MODEL.md s2 at vertical velocities u_i [m s^-1] and the mean
        pressure gradient G [Pa m^-1] (the homogeneous scene is exactly these)."""
        loc = self.local(n_1, n_2, theta, np.abs(u_g - u_1), np.abs(u_g - u_2), np.abs(u_1 - u_2), phi=phi,
                         transport=transport)
        g = G_ACCEL
        drag_1, drag_2 = loc.beta_1 * (u_g - u_1), loc.beta_2 * (u_g - u_2)
        f_21 = loc.k_21 * (u_2 - u_1)                                  # on singlets (seed Eq. 20)
        transfer = 2.0 * self.m_1 * (loc.r_brk * u_2 - loc.r_agg * u_1)  # mass 2 m_1 = m_2 carries u
        mom_1 = loc.phi_1 * G - self.rho_s * loc.phi_1 * g + drag_1 + f_21 + transfer
        mom_2 = loc.phi_2 * G - self.rho_s * loc.phi_2 * g + drag_2 - f_21 - transfer
        if self.has_gas:
            mom_g = loc.eps_g * G - loc.eps_g * self.rho_g * g - drag_1 - drag_2
        else:
            mom_g = np.zeros_like(mom_1)
        energy = (-1.5 * self.rho_s * loc.phi * theta * loc.zeta0
                  + loc.k_21 * (u_1 - u_2) ** 2 - loc.j_gas)
        return Sources(-2.0 * loc.r_agg + 2.0 * loc.r_brk, loc.r_agg - loc.r_brk,
                       mom_1, mom_2, mom_g, energy, loc)


def _pair(a, b):
    """a and b stacked along a new leading axis (broadcast first if their shapes differ)."""
    if np.shape(a) == np.shape(b):
        return np.array([a, b])
    return np.stack(np.broadcast_arrays(a, b))


def agglomerate_fraction(n_1, n_2):
    """f_agg = 2 n_2 / (n_1 + 2 n_2) [-]: the fraction of primary particles in doublets."""
    return 2.0 * n_2 / (n_1 + 2.0 * n_2)


def lab_frame_shift(u_g, eps_g, gas_velocity, kind) -> float:
    """The uniform velocity c [m s^-1] added to every phase so the mean gas velocity is gas.velocity."""
    if kind == "interstitial":
        return gas_velocity - u_g
    return gas_velocity / eps_g - u_g   # superficial: eps_g (u_g + c) = U


__all__ = ["Physics", "Local", "Sources", "agglomerate_fraction", "lab_frame_shift"]
