"""The model: chosen closures + options -> the local source terms of docs/model.md §5, on arrays.

One source of truth for every scene: the homogeneous ODEs, the FiPy fields and the stability
analysis all evaluate :meth:`Physics.local` and :meth:`Physics.sources`. Inputs are numpy arrays
of any common (broadcastable) shape, real or complex: nothing here drops an imaginary part, so
the stability analysis can differentiate the sources by the complex step. Velocities are vectors,
given as a sequence of components (1, 2 or 3); the vertical component is the only one of a 1-D
column and component 1 (y) otherwise; gravity is -|g| along it. Nothing here knows about meshes.
Index 1 = singlets, 2 = doublets, g = gas.
"""
from __future__ import annotations

import copy
import numbers
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import closures as registry
from .closures.cohesion import collision_rates
from .closures.exchange import koch_sangani_slip_source
from .closures.kinetic import KineticCoefficients, gas_modified_transport
from .closures.radial import carnahan_starling, carnahan_starling_derivative, carnahan_starling_g0
from .differentiable import magnitude
from .params import G_ACCEL, Scene
from .user_terms import PHASE_OF

DOUBLET_DIAMETER_RATIO = 2.0 ** (1.0 / 3.0)   # volume-equivalent d_2 / d_1 (docs/closures.md §1)

#: a vanishing phantom volume fraction, relative to the mean solid fraction [-]: it keeps a
#: species' momentum regular while the species is absent (no doublets at the start; no singlets
#: once all have stuck), in the homogeneous and the field scenes alike
PHI_FLOOR = 1e-14


def vertical_axis(components: int) -> int:
    """Index of the vertical component in a velocity of ``components`` components (y is vertical;
    a 1-D column has only its vertical component)."""
    if components not in (1, 2, 3):
        raise ValueError(f"a velocity has 1, 2 or 3 components, not {components}")
    return 0 if components == 1 else 1


@dataclass(frozen=True)
class Local:
    """Local algebraic closures at one state (arrays, SI units)."""

    phi_1: np.ndarray      # singlet volume fraction [-]
    phi_2: np.ndarray      # doublet volume fraction [-]
    phi: np.ndarray        # total solid fraction [-]
    eps_g: np.ndarray      # gas volume fraction [-]
    g0_11: np.ndarray      # pair radial distribution functions [-]
    g0_12: np.ndarray
    g0: np.ndarray         # one-size g0 at total phi, as the Garzo-Dufty closures take it [-]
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
    j_gas: np.ndarray      # gas-solid fluctuation exchange, a sink [W m^-3]
    slip_heating: np.ndarray   # Koch-Sangani slip production (mfix_gas_terms) [W m^-3]
    kinetic: Optional[KineticCoefficients]  # Garzo-Dufty set at total phi, d_1, <e_eff> (transport=True)


@dataclass(frozen=True)
class Sources:
    """Local (gradient-free) source terms of the balances (docs/model.md §3, §5), arrays, SI units.

    Momentum sources are per volume in conservative form, one array per velocity component.
    """

    n_1: np.ndarray        # dn1/dt sources [m^-3 s^-1]: -2 R_agg + 2 R_brk
    n_2: np.ndarray        #                              R_agg - R_brk
    mom_1: tuple           # momentum sources per component [N m^-3]
    mom_2: tuple
    mom_g: tuple
    energy: np.ndarray     # (3/2) d(rho_s phi theta)/dt source = gain - loss [W m^-3]
    energy_gain: np.ndarray    # K21|u1-u2|^2 (+ transfer heating, + slip heating) [W m^-3]
    energy_loss: np.ndarray    # collisional dissipation + J_gas (+ terms' sinks), floored at theta_floor [W m^-3]
    local: Local
    #: the vertical body forces the scene's terms put on (singlets, doublets, gas) [N m^-3]
    #: (already in mom_*; the field scenes' momentum declares them as explicit sources)
    user_force: tuple = (0.0, 0.0, 0.0)


class Physics:
    """The model of one :class:`~cohfipy.params.Scene`: resolved closures, constants and sources.

    Every number that may differ between scenes is a plain float attribute, so that
    :meth:`stacked` turns all of them (and only them) into columns for a batch.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        p, c = scene.particles, scene.cohesion
        if c.hamaker is not None:   # scipy.integrate/optimize only when a Hamaker constant is given
            from .collision import resolve_cohesion

            c = resolve_cohesion(c, p)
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
        self.theta_floor = scene.numerics.theta_floor            # [m^2 s^-2]
        self.names = dict(scene.all_closures)
        self.drag = registry.guarded("drag", self.names["drag"])
        #: total solid fractions where the drag law jumps (a closure's ``phi_jumps``) [-]
        self.drag_jumps = tuple(getattr(getattr(self.drag, "__wrapped_closure__", self.drag), "phi_jumps", ()))
        self.radial = registry.guarded("radial", self.names["radial"])
        self.kinetic = registry.guarded("kinetic", self.names["kinetic"])
        self.solids_drag = registry.guarded("solids_drag", self.names["solids_drag"])
        self.cohesion_model = registry.guarded("cohesion", self.names["cohesion"])
        self.exchange = registry.guarded("exchange", self.names["exchange"])
        self.options = scene.options
        self._radial_is_cs = self.radial is carnahan_starling
        self._kinetic_keywords = ({"chi_derivative": self.options.chi_derivative}
                                  if registry.accepts_keyword(self.kinetic, "chi_derivative") else {})
        #: the terms the scene adds to the balances (cohfipy.user_terms), checked
        self.terms = []
        if scene.terms:
            from .user_terms import UserTerm

            # checked when the scene was built: here only loaded (a stability analysis builds many)
            self.terms = [UserTerm(t, i, check=False) for i, t in enumerate(scene.terms)]

    # ------------------------------------------------------------------------------------------
    def mean_pressure_gradient(self, phi_mean):
        """G = (rho_s <phi> + rho_g <eps_g>) |g| [Pa m^-1], the imposed mean pressure gradient."""
        return (self.rho_s * phi_mean + self.rho_g * (1.0 - phi_mean)) * G_ACCEL

    def constants(self) -> dict:
        """The numeric constants of this scene (every plain real number attribute)."""
        return {k: v for k, v in vars(self).items()
                if isinstance(v, numbers.Real) and not isinstance(v, bool)}

    @classmethod
    def stacked(cls, physics: list) -> "Physics":
        """One Physics for k scenes that differ only in numbers: each numeric constant becomes a
        (k, 1) column, so states of shape (k, m) evaluate all k scenes at once (batched sweeps).
        Every other attribute (closures, options, gas presence) must agree."""
        first = physics[0]
        for other in physics[1:]:
            if not first.batchable_with(other):
                raise ValueError("scenes differ in closures, options or gas presence: not batchable")
        out = copy.copy(first)
        for name in first.constants():
            setattr(out, name, np.array([getattr(p, name) for p in physics], dtype=float)[:, None])
        return out

    def batchable_with(self, other: "Physics") -> bool:
        return (self.names == other.names and self.options == other.options
                and self.has_gas == other.has_gas and self.scene.terms == other.scene.terms)

    def monodisperse_g0(self, phi, *, derivative=False):
        """g0 (and d g0/d phi) of a one-size system of singlets at total phi, from the chosen
        radial closure: what the monodisperse Garzo-Dufty closures take (docs/closures.md §1)."""
        if self._radial_is_cs:
            g0 = carnahan_starling_g0(phi)
            return (g0, carnahan_starling_derivative(phi)) if derivative else g0

        def one_size(p):
            return self.radial(p, 0.0 * p, self.d_1, self.d_2)[0]

        g0 = one_size(phi)
        if not derivative:
            return g0
        # central difference: analytic in a complex phi as well; relative error ~ (h/phi)^2 ~ 1e-12
        h = 1e-6 * np.real(phi)
        return g0, (one_size(phi + h) - one_size(phi - h)) / (2.0 * h)

    def local(self, n_1, n_2, theta, slip_1, slip_2, slip_12, *, phi=None, transport=True,
              check=False, drag_phi=None) -> Local:
        """Local closures at number densities n_i [m^-3], theta [m^2 s^-2] and slip magnitudes
        |u_g - u_1|, |u_g - u_2|, |u_1 - u_2| [m s^-1].

        ``transport=False`` skips the Garzo-Dufty transport coefficients (only zeta0 is needed
        without gradients) when the kinetic closure offers a ``cooling_rate`` fast path.
        ``phi``: the total solid fraction when the caller knows it exactly (the homogeneous scene,
        where n_1 + 2 n_2 is invariant); otherwise phi_1 + phi_2. This matters at phi = 0.01 exactly
        (Case I), where Koch-Hill-Benyahia drag jumps by 10 % and round-off would flip it.
        ``check=True`` checks every closure's result (finite, sign; :func:`closures.check_result`),
        naming the first that fails: the diagnosis of a run that produced a non-finite value.
        ``drag_phi``: the total solid fraction the drag law is evaluated at, when it differs from
        ``phi`` (the field scenes keep a cell on one side of a jump of the law within a step).
        """
        def checked(kind, result, *args):
            if check:   # kind "kinetic.cooling_rate" is the kinetic closure's fast path
                registry.check_result(kind, self.names[kind.split(".")[0]], result, args)
            return result

        phi_1, phi_2 = n_1 * self.v_1, n_2 * self.v_2
        phi = phi_1 + phi_2 if phi is None else phi + 0.0 * phi_1
        g0_11, g0_12 = checked("radial", self.radial(phi_1, phi_2, self.d_1, self.d_2),
                               phi_1, phi_2, self.d_1, self.d_2)
        coh = checked("cohesion", self.cohesion_model(theta, self.v_a_crit, self.v_b_crit, self.e_int),
                      theta, self.v_a_crit, self.v_b_crit, self.e_int)
        n_11, n_12 = collision_rates(n_1, n_2, self.d_1, self.d_12, g0_11, g0_12, theta,
                                     kind=self.options.collision_rates)
        if self.has_gas:
            # both species in one vectorised call (the drag laws broadcast over a leading axis)
            args = (phi if drag_phi is None else drag_phi, pair(phi_1, phi_2), pair(slip_1, slip_2),
                    pair(self.d_1 + 0.0 * phi, self.d_2 + 0.0 * phi), self.rho_g, self.mu_g)
            beta_1, beta_2 = checked("drag", self.drag(*args), *args)
        else:
            beta_1 = beta_2 = 0.0 * phi
        k_21 = checked("solids_drag", self.solids_drag(n_1, n_2, self.m_1, self.m_2, self.d_12, g0_12,
                                                        coh.e_eff, theta, slip_12),
                       n_1, n_2, self.m_1, self.m_2, self.d_12, g0_12, coh.e_eff, theta, slip_12)
        fast = getattr(self.kinetic, "cooling_rate", None)
        if transport or fast is None:
            g0, dg0 = self.monodisperse_g0(phi, derivative=True)
            kin = checked("kinetic", self.kinetic(phi, theta, self.d_1, self.rho_s, coh.e_eff, g0, dg0,
                                                  **self._kinetic_keywords),
                          phi, theta, self.d_1, self.rho_s, coh.e_eff, g0, dg0)
            zeta0 = kin.zeta0
            if self.options.mfix_gas_terms and self.has_gas:
                kin = gas_modified_transport(kin, phi, theta, self.d_1, self.rho_s, g0, beta_1 + beta_2)
        else:
            g0 = self.monodisperse_g0(phi)
            kin = None
            zeta0 = checked("kinetic.cooling_rate", fast(phi, theta, self.d_1, coh.e_eff, g0),
                            phi, theta, self.d_1, coh.e_eff, g0)
        j_gas = checked("exchange", self.exchange(beta_1, beta_2, theta), beta_1, beta_2, theta)
        if self.options.mfix_gas_terms and self.has_gas:
            slip_heating = (koch_sangani_slip_source(phi_1, slip_1, self.d_1, g0, self.mu_g, self.rho_s, theta)
                            + koch_sangani_slip_source(phi_2, slip_2, self.d_2, g0, self.mu_g, self.rho_s, theta))
        else:
            slip_heating = 0.0 * theta
        return Local(phi_1, phi_2, phi, 1.0 - phi, g0_11, g0_12, g0, coh.s_agg, coh.s_brk, coh.e_eff,
                     n_11, n_12, n_11 * coh.s_agg, n_12 * coh.s_brk, beta_1, beta_2, k_21, zeta0, j_gas,
                     slip_heating, kin)

    def rate_constants(self, loc: Local, n_1, theta):
        """(k_agg, k_brk) [s^-1] with R_agg = k_agg n_1 and R_brk = k_brk n_2: the per-particle
        rates that an implicit, positivity-preserving population update needs, finite where n_1
        or n_2 vanish (the collision rates at unit densities, seed Eqs. 5-6, times n_1)."""
        c_11, c_12 = collision_rates(1.0, 1.0, self.d_1, self.d_12, loc.g0_11, loc.g0_12, theta,
                                     kind=self.options.collision_rates)
        return c_11 * n_1 * loc.s_agg, c_12 * n_1 * loc.s_brk

    def sources(self, n_1, n_2, u_1, u_2, u_g, theta, G, *, phi=None, transport=True,
                check=False, drag_phi=None) -> Sources:
        """Gradient-free sources of docs/model.md §5 (the homogeneous scene is exactly these).

        u_1, u_2, u_g: velocities [m s^-1] as sequences of 1-3 components (see the module doc);
        G: the imposed mean pressure gradient [Pa m^-1], along +y. Without gas the scene is solved
        in the freely falling frame: neither gravity nor G acts (nothing would carry the pressure
        gradient, so the box would accelerate). Returns momentum sources per component.
        """
        u_1, u_2, u_g = tuple(u_1), tuple(u_2), tuple(u_g)
        components = len(u_1)
        if not len(u_2) == len(u_g) == components:
            raise ValueError("u_1, u_2 and u_g must have the same number of components")
        up = vertical_axis(components)
        w_1 = [g - a for g, a in zip(u_g, u_1)]             # slips u_g - u_i
        w_2 = [g - b for g, b in zip(u_g, u_2)]
        w_21 = [b - a for a, b in zip(u_1, u_2)]             # u_2 - u_1
        loc = self.local(n_1, n_2, theta, magnitude(w_1), magnitude(w_2), magnitude(w_21), phi=phi,
                         transport=transport, check=check, drag_phi=drag_phi)
        user_gain, user_loss, user_force = self._terms(loc, theta)
        m_1, m_2, m_g = [], [], []
        for k in range(components):
            drag_1, drag_2 = loc.beta_1 * w_1[k], loc.beta_2 * w_2[k]
            f_21 = loc.k_21 * w_21[k]                                       # on singlets (seed Eq. 20)
            transfer = 2.0 * self.m_1 * (loc.r_brk * u_2[k] - loc.r_agg * u_1[k])  # mass 2 m_1 = m_2 carries u
            s_1 = drag_1 + f_21 + transfer
            s_2 = drag_2 - f_21 - transfer
            s_g = -drag_1 - drag_2
            if k == up and self.has_gas:
                g = G_ACCEL
                s_1 = s_1 + loc.phi_1 * G - self.rho_s * loc.phi_1 * g
                s_2 = s_2 + loc.phi_2 * G - self.rho_s * loc.phi_2 * g
                s_g = s_g + loc.eps_g * G - loc.eps_g * self.rho_g * g
            if k == up and self.terms:
                s_1, s_2 = s_1 + user_force[0], s_2 + user_force[1]
                s_g = s_g + user_force[2]
            m_1.append(s_1)
            m_2.append(s_2)
            m_g.append(s_g if self.has_gas else 0.0 * s_1)
        relative = sum(w * w for w in w_21)                                # |u_1 - u_2|^2
        gain = loc.k_21 * relative + loc.slip_heating + user_gain
        if self.options.transfer_heating == "mixing":   # mean-flow energy the mass transfer moves
            gain = gain + self.m_1 * (loc.r_agg + loc.r_brk) * relative
        # the floor: sinks scaled by (theta - floor)/(theta + floor), 1 - 2 floor/theta above the floor
        # and bounded below it, so theta (or ln theta) returns smoothly to the floor, never below 0
        floor = self.theta_floor
        loss = ((1.5 * self.rho_s * loc.phi * theta * loc.zeta0 + loc.j_gas + user_loss)
                * ((theta - floor) / (theta + floor)))
        return Sources(-2.0 * loc.r_agg + 2.0 * loc.r_brk, loc.r_agg - loc.r_brk, tuple(m_1), tuple(m_2),
                       tuple(m_g), gain - loss, gain, loss, loc, user_force)

    def _terms(self, loc: Local, theta) -> tuple:
        """(gain [W m^-3], loss [W m^-3], vertical forces on the three phases [N m^-3]) of the
        scene's terms at this state (0 without terms)."""
        gain = loss = 0.0
        force = [0.0, 0.0, 0.0]
        for term in self.terms:
            value = term(loc.phi_1, loc.phi_2, theta)
            if term.balance == "granular_energy":
                if term.kind == "source":
                    gain = gain + value
                else:
                    loss = loss + value
            else:
                k = PHASE_OF[term.balance]
                force[k] = force[k] + value
        return gain, loss, tuple(force)

    def diagnose(self, n_1, n_2, u_1, u_2, u_g, theta, G, *, phi=None, transport=True) -> Optional[str]:
        """Why the sources at this state are not finite: the first closure whose result fails its
        kind's checks, or the first non-finite source term; None if everything is finite.
        ``transport``: as the failing evaluation had it (False: the kinetic closure's
        ``cooling_rate`` fast path, which the homogeneous scene takes), so the closure named is the
        one that failed."""
        from .errors import ClosureError

        try:
            src = self.sources(n_1, n_2, u_1, u_2, u_g, theta, G, phi=phi, transport=transport, check=True)
        except ClosureError as exc:
            return str(exc)
        terms = dict(n_1=src.n_1, n_2=src.n_2, energy=src.energy,
                     **{f"mom_{s}[{k}]": v for s, m in (("1", src.mom_1), ("2", src.mom_2), ("g", src.mom_g))
                        for k, v in enumerate(m)})
        for name, value in terms.items():
            if not np.all(np.isfinite(value)):
                return f"the {name} source is not finite"
        return None


def pair(a, b):
    """a and b stacked along a new leading axis (broadcast first if their shapes differ)."""
    if np.shape(a) == np.shape(b):
        return np.array([a, b])
    return np.stack(np.broadcast_arrays(a, b))


__all__ = ["Physics", "Local", "Sources", "vertical_axis", "pair", "DOUBLET_DIAMETER_RATIO"]
