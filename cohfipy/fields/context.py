"""What every balance of one sweep needs: the closures on every cell and the derived fields.

Built once per sweep (outer iteration) from the current iterate: :meth:`Physics.sources` on the
arrays of cells (the very code the homogeneous scene evaluates on scalars), the volume fractions
and their upwind face values, the face mass fluxes, and the pressure gradients. The balances
(population, momentum, gas, energy) read it and never evaluate a closure themselves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..differentiable import magnitude
from .. import physics as physics_module
from ..physics import Physics, Sources, pair
from .grid import Grid
from .state import FieldState

PHI_FLOOR = physics_module.PHI_FLOOR   # its one home: cohfipy.physics
# a cell whose total solid fraction is within this (relative) of the box mean is at the box mean:
# Case I sits at phi = 0.01 exactly, where Koch-Hill-Benyahia drag jumps by 10 %, and the
# round-off of phi_1 + phi_2 must not split a uniform run between the two branches
PHI_SNAP = 1e-12


@dataclass
class Context:
    grid: Grid
    physics: Physics
    state: FieldState          # the current iterate (time level n+1)
    old: FieldState            # time level n
    dt: float
    G: float                   # imposed mean pressure gradient [Pa m^-1]
    src: Sources               # closures and local sources on every cell
    alpha: tuple               # (phi_1, phi_2, eps_g) per cell, current iterate
    alpha_old: tuple
    k_agg: np.ndarray          # R_agg = k_agg n_1 [s^-1]
    k_brk: np.ndarray          # R_brk = k_brk n_2 [s^-1]
    floor: float               # phantom fraction PHI_FLOOR <phi> [-]
    scheme: str = "upwind"     # face values of convection (numerics.convection)
    #: the gas drag (beta_1, beta_2) [kg m^-3 s^-1] of the momentum balances: the closure's, or with
    #: numerics.vanishing = "drag" the closure's at the residual fraction where a phase is below it
    beta: tuple = None
    #: numerics.vanishing = "neighbour": per solid phase, the cells where it is below the residual
    #: fraction (its momentum row is replaced there); None otherwise
    vanishing: tuple = None
    #: numerics.face_coefficients: "harmonic" or "arithmetic" face values of the solids' kinetic
    #: transport coefficients (kappa_theta, mu_n, mu_s)
    coefficients: str = "harmonic"
    #: the total solid fraction the closures saw (snapped) and the drag law's (branch_phi) [-]
    phi: np.ndarray = None
    drag_phi: np.ndarray = None
    #: options.population = "equilibrium": the mass its split moves (singlets to doublets, back)
    #: [kg m^-3 s^-1] beyond R_agg and R_brk, whose momentum the momentum balances carry
    split_transfer: tuple = None

    @property
    def drag(self):
        """(beta_1, beta_2) [kg m^-3 s^-1] for the momentum balances (see ``beta``)."""
        return self.beta if self.beta is not None else (self.src.local.beta_1, self.src.local.beta_2)

    @property
    def loc(self):
        return self.src.local

    @property
    def density(self):
        """(rho_s, rho_s, rho_g) [kg m^-3]."""
        ph = self.physics
        return (ph.rho_s, ph.rho_s, ph.rho_g)

    def face_coefficient(self, q, a: int):
        """A kinetic-theory transport coefficient [any unit] on the faces of axis a: its harmonic
        mean (the default) or the arithmetic one (numerics.face_coefficients, docs/fields.md).
        Between a plug and the void beside it these coefficients per particle jump by decades, and
        the arithmetic mean hands the plug's faces the void's value: that ran the seeded 1-D column
        at phi = 0.04 away at t = 0.51 s (theta 3e6 m^2/s^2) with 2.5e-4 s steps."""
        if self.coefficients == "harmonic":
            return self.grid.face_harmonic(q, a)
        return self.grid.face_average(q, a)

    def face_alpha(self, k: int, a: int, flux=None):
        """Phase k's volume fraction on the faces of axis a (upwind of its face velocity, or the
        face average with central convection): the value the population balance convects."""
        flux = self.state.flux if flux is None else flux
        return self.grid.face_value(self.alpha[k], flux[k][a], a, self.scheme)

    def mass_flux(self, k: int, a: int, flux=None):
        """rho_k alpha_k,f U_k,f A [kg s^-1] through the faces of axis a."""
        flux = self.state.flux if flux is None else flux
        return self.density[k] * self.face_alpha(k, a, flux) * flux[k][a] * self.grid.area(a)


def build(physics: Physics, state: FieldState, old: FieldState, dt: float, G: float,
          phi_mean: float, scheme: str = "upwind", *, vanishing: str = "none",
          residual_fraction: float = 0.0, coefficients: str = "harmonic") -> Context:
    """The closures and derived fields of the current iterate ``state``; ``phi_mean`` is the
    box's total solid fraction, exactly as given (it is conserved). ``vanishing`` and
    ``residual_fraction``: numerics.vanishing and numerics.residual_fraction; ``coefficients``:
    numerics.face_coefficients (docs/fields.md)."""
    g = physics.v_1
    alpha = state.fractions(g)
    alpha_old = old.fractions(g)
    theta = np.maximum(state.theta, physics.theta_floor)
    phi = snapped(alpha[0] + alpha[1], phi_mean)
    drag_phi = branch_phi(physics, phi, alpha_old, phi_mean)
    src = physics.sources(state.n_1, state.n_2, state.u[0], state.u[1], state.u[2], theta, G,
                          phi=phi, transport=True, drag_phi=drag_phi)
    k_agg, k_brk = physics.rate_constants(src.local, state.n_1, theta)
    floor = PHI_FLOOR * float(np.mean(alpha[0] + alpha[1]))
    ctx = Context(state.grid, physics, state, old, dt, G, src, alpha, alpha_old, k_agg, k_brk, floor, scheme,
                  coefficients=coefficients, phi=phi, drag_phi=drag_phi)
    below = (alpha[0] < residual_fraction, alpha[1] < residual_fraction)
    if vanishing == "drag" and physics.has_gas and (below[0].any() or below[1].any()):
        ctx.beta = residual_drag(physics, state, alpha, phi, src.local, residual_fraction, below)
    elif vanishing == "neighbour":
        ctx.vanishing = below
    return ctx


def sources_at(ctx: Context, theta) -> Sources:
    """The closures and local sources of the current iterate with the granular temperature
    ``theta`` [m^2 s^-2] instead of its own (the algebraic granular energy's Newton slope)."""
    st = ctx.state
    return ctx.physics.sources(st.n_1, st.n_2, st.u[0], st.u[1], st.u[2], theta, ctx.G, phi=ctx.phi,
                               transport=True, drag_phi=ctx.drag_phi)


def snapped(phi, phi_mean):
    """phi [-] with the cells within PHI_SNAP of the box mean set to it exactly."""
    return np.where(np.abs(phi - phi_mean) <= PHI_SNAP * phi_mean, phi_mean, phi)


def branch_phi(physics: Physics, phi, alpha_old, phi_mean):
    """The total solid fraction the drag law sees: phi, except that a cell which started the time
    step on one side of a jump of the law (physics.drag_jumps: Koch-Hill-Benyahia's 10 % at
    0.01) is held on that side, at the jump, until the step ends. Without this a cell whose phi
    crosses the jump between sweeps flips the drag by 10 % from sweep to sweep and the step's sweeps
    stall (measured: the seeded 2-D riser at phi = 0.01, whose every cell starts within 1e-6 of
    the jump). The fraction it differs by is the cell's change within one step; between steps a
    cell crosses freely. None when the law has no jumps."""
    if not physics.drag_jumps:
        return None
    before = snapped(alpha_old[0] + alpha_old[1], phi_mean)
    out = phi
    for jump in physics.drag_jumps:
        out = np.where(before <= jump, np.minimum(out, jump), np.maximum(out, np.nextafter(jump, 1.0)))
    return out


def residual_drag(physics: Physics, state: FieldState, alpha, phi, loc, residual_fraction, below):
    """(beta_1, beta_2) [kg m^-3 s^-1]: the drag closure's, except where a solid phase is below
    ``residual_fraction``; there, the closure evaluated with that phase's fraction raised to it
    (as OpenFOAM's multiphaseEuler evaluates drag at max(alpha, residualAlpha)). A vanishing
    phase then relaxes to the gas at a finite rate per particle instead of at a rate that vanishes
    with it, and its velocity stays bounded; the drag is an exchange pair, so the mixture
    momentum is untouched, and nothing changes in cells where both phases are above the fraction."""
    raised = [np.maximum(alpha[i], residual_fraction) for i in range(2)]
    total = phi + (raised[0] - alpha[0]) + (raised[1] - alpha[1])
    slip = [magnitude([g - u for g, u in zip(state.u[2], state.u[i])]) for i in range(2)]
    physics_args = (total, pair(raised[0], raised[1]), pair(slip[0], slip[1]),
                    pair(physics.d_1 + 0.0 * total, physics.d_2 + 0.0 * total), physics.rho_g, physics.mu_g)
    beta = physics.drag(*physics_args)
    return tuple(np.where(below[i], beta[i], (loc.beta_1, loc.beta_2)[i]) for i in range(2))


__all__ = ["Context", "build", "sources_at", "residual_drag", "PHI_FLOOR"]
