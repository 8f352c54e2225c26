"""Granular energy (seed Eq. 25, corrected; docs/model.md s2):

    (3/2)[d(rho_s phi theta)/dt + div(rho_s phi theta U_1)]
        = production + div(kappa_theta grad theta + mu_n grad n_eq)
          - (3/2) rho_s phi theta zeta_U div u_1 + gain - loss

gain = K21 |u_1 - u_2|^2 (+ the transfer heating, + the slip heating) and loss = the collisional
dissipation and J_gas come from Physics.sources, exactly as in the homogeneous scene.
production = -(P_s I - tau_s) : grad u_1 = -P_s div u_1 + tau_s : grad u_1 with option
``stress_work = "dissipative"`` (the default: viscous work heats, as it must), or the printed
-(P_s I + tau_s) : grad u_1 with ``"seed-literal"``, in which shear would cool the particles
(the spec's sign of tau_s, kept as an option and compared in the tests).

FiPy terms (fipy_terms.energy): TransientTerm(1.5 rho_s phi) + UpwindConvectionTerm(mass flux)
== DiffusionTerm(kappa_theta) + ImplicitSourceTerm(sinks / theta) + explicit sources. Sinks
proportional to theta are implicit (FiPy's rule: only what reinforces the diagonal), every
source explicit, convection upwind: theta stays positive; a value below the floor that the
solver leaves is raised to numerics.theta_floor and counted.

options.granular_energy = "algebraic" replaces the balance by its local equilibrium (MFIX's
algebraic granular energy; docs/reduced.md): every local term (production, the dilatation
term, K21 heating, dissipation, J_gas) balances in each cell, and the transient, convection,
conduction and the density-gradient flux are dropped. :func:`equilibrium` takes one Newton step
in ln theta per sweep, so theta converges with the coupling loop, and measures what was dropped.
"""
from __future__ import annotations

import numpy as np

from .context import Context, sources_at
from . import terms
from .operators import Stencil
from .solvers import sweep_atol
from .terms import Equation


def production(ctx: Context, *, stress_work="dissipative", kin=None):
    """(-P_s div u_1, tau_s : grad u_1, div u_1) at the cells [W m^-3, W m^-3, s^-1], central
    gradients; ``kin``: the kinetic closure's result to use (default: the context's)."""
    g = ctx.grid
    kin = ctx.loc.kinetic if kin is None else kin
    u = ctx.state.u[0]
    grad = [[g.cell_gradient(u[c], a) for a in range(g.dim)] for c in range(g.dim)]   # grad[c][a] = du_c/dx_a
    div = sum(grad[a][a] for a in range(g.dim))
    shear = sum((grad[c][a] + grad[a][c]) * grad[c][a] for c in range(g.dim) for a in range(g.dim))
    work = kin.mu_s * shear + kin.lambda_s * div * div
    return -kin.pressure * div, (work if stress_work == "dissipative" else -work), div


def density_gradient_flux(ctx: Context) -> list:
    """Per axis, mu_n grad n_eq on its faces [W m^-2]: the part of the granular heat flux that the
    density gradient drives (closures.md, the MFIX Kphi_s term), from the dense side to the dilute.
    Its face coefficient is the harmonic mean by default (Context.face_coefficient), so a cell with
    no granular energy exports none: mu_n ~ theta^(3/2)/n is 0 there."""
    g, kin = ctx.grid, ctx.loc.kinetic
    n_eq = (ctx.alpha[0] + ctx.alpha[1]) / ctx.physics.v_1
    return [ctx.face_coefficient(kin.mu_n, a) * g.face_gradient(n_eq, a) for a in range(g.dim)]


def sources(ctx: Context, *, stress_work="dissipative"):
    """(rate [W m^-3 per m^2 s^-2], explicit [W m^-3]) of the granular energy at the current
    iterate: the theta-proportional terms as a rate (FiPy's ImplicitSourceTerm: implicit where it is
    a sink), and the rest explicit, except that a negative explicit part (the density-gradient flux
    mu_n grad n can draw energy out of a dilute cell) becomes a sink proportional to theta too
    (Patankar): explicit, it drove theta below zero there, the solver's answer was clipped to the
    floor, and the clipped cells left a residual (~1e-6) no step could get under, whatever its dt
    (measured: the seeded 1-D column at phi = 0.04 at t = 1.17 s, stalled down to dt = 4e-9 s)."""
    g, ph, src = ctx.grid, ctx.physics, ctx.src
    kin = ctx.loc.kinetic
    phi = ctx.alpha[0] + ctx.alpha[1]
    theta = np.maximum(ctx.state.theta, ph.theta_floor)
    density_flux = density_gradient_flux(ctx)
    pressure_work, viscous_work, div = production(ctx, stress_work=stress_work)
    # pressure_work is -P_s div u_1 (heating where the solids are compressed); before this was
    # written -pressure_work, which cooled them there (tests/test_fields_mms.py, the wave tests)
    rate = (pressure_work - 1.5 * ph.rho_s * phi * theta * kin.zeta_U * div - src.energy_loss) / theta
    explicit = g.divergence(density_flux) + viscous_work + src.energy_gain
    rate = rate + np.minimum(explicit, 0.0) / theta
    return np.where(np.isfinite(rate), rate, 0.0), np.maximum(explicit, 0.0)


def declare(ctx: Context, flux, *, stress_work="dissipative") -> list:
    """The balance as FiPy's terms (one :class:`~cohfipy.fields.terms.Equation` for theta): the
    singlets' face velocities ``flux[0]`` convect it, kappa_theta diffuses it, the
    theta-proportional terms are an ImplicitSourceTerm (implicit where they are sinks, explicit by
    FiPy's rule where they are sources) and the rest an explicit source (:func:`sources`)."""
    g, ph = ctx.grid, ctx.physics
    kin = ctx.loc.kinetic
    phi, phi_old = ctx.alpha[0] + ctx.alpha[1], ctx.alpha_old[0] + ctx.alpha_old[1]
    rate, explicit = sources(ctx, stress_work=stress_work)
    return [Equation(transient=(1.5 * ph.rho_s * phi, 1.5 * ph.rho_s * phi_old), old=ctx.old.theta,
                     convection=[1.5 * ph.rho_s * g.face_value(phi, flux[0][a], a, ctx.scheme) * flux[0][a]
                                 for a in range(g.dim)], scheme=ctx.scheme,
                     diffusion=[ctx.face_coefficient(kin.kappa_theta, a) for a in range(g.dim)],
                     sink=rate, current=np.maximum(ctx.state.theta, ph.theta_floor), source=explicit)]


def assemble(ctx: Context, flux, *, stress_work="dissipative") -> Stencil:
    return terms.assemble(ctx.grid, declare(ctx, flux, stress_work=stress_work), ctx.dt)


def solve(ctx: Context, flux, solver, *, stress_work="dissipative", tolerance=0.0):
    """New theta [m^2 s^-2], the cells clipped to the floor, the relative residual of the current
    iterate and the solve info. ``tolerance``: the linear residual scale, as in momentum.solve
    (0: the solver's own numerics.linear_rtol only)."""
    st = assemble(ctx, flux, stress_work=stress_work)
    a = st.matrix()
    floor = ctx.physics.theta_floor
    r = st.residual(ctx.state.theta)
    atol = sweep_atol(tolerance, float(np.linalg.norm(st.rhs)), float(np.linalg.norm(r))) if tolerance else 0.0
    # a cell held at the floor whose equation would take theta lower still satisfies the bounded
    # problem (its bound is active): its residual is not a lack of convergence (without this one
    # clipped cell left a residual of ~1e-6 that no step could get under, whatever its dt)
    r = np.where((ctx.state.theta <= floor) & (r < 0.0), 0.0, r)
    residual = float(np.linalg.norm(r) / (np.linalg.norm(st.rhs) or 1.0))
    theta, info = solver.solve(a, st.rhs, ctx.state.theta, where=" (granular energy)", atol=atol)
    clipped = int(np.sum(theta < floor))
    return np.maximum(theta, floor), clipped, residual, info


#: the algebraic form's Newton step in ln theta: its finite-difference increment, the largest
#: change per sweep (a factor of 10), and the slope used where the measured one is not a
#: decreasing balance (dissipation ~ theta^(3/2) against heating ~ theta^(1/2): d ln(H/C)/d ln theta = -1)
NEWTON_DELTA = 0.05
NEWTON_MAX_STEP = np.log(10.0)
NEWTON_SLOPE = -1.0
#: the algebraic form is flagged where the terms it drops exceed this share of the box's dissipation
DROPPED_LIMIT = 0.1


def local_balance(ctx: Context, src, theta, *, stress_work="dissipative"):
    """(heating, cooling) [W m^-3] of the local terms at ``theta`` [m^2 s^-2], whose sources
    ``src`` are the context's (at its own theta) or :func:`context.sources_at` another: the stress
    work, the dilatation term and the closures' gain and loss; work that removes energy cools."""
    ph = ctx.physics
    pressure_work, viscous_work, div = production(ctx, stress_work=stress_work, kin=src.local.kinetic)
    phi = ctx.alpha[0] + ctx.alpha[1]
    work = pressure_work + viscous_work - 1.5 * ph.rho_s * phi * theta * src.local.kinetic.zeta_U * div
    return src.energy_gain + np.maximum(work, 0.0), src.energy_loss + np.maximum(-work, 0.0)


def equilibrium(ctx: Context, flux, *, stress_work="dissipative"):
    """The algebraic granular energy: (new theta [m^2 s^-2], cells clipped to the floor, the
    relative local imbalance of the current iterate, the dropped share as a function of no
    arguments). One Newton step per cell on ln(heating / cooling) = 0 in ln theta, its slope by a
    finite difference (so every closure and plugin enters with its own theta dependence). The
    dropped share is what the full balance's transient, convection, conduction and density-gradient
    flux amount to at the new theta, as a fraction of the box's dissipation: sum |residual of the
    full balance| / sum(V x cooling). Where it is small the local equilibrium is what the full
    balance would give (theta differs by about that fraction: docs/reduced.md). It costs an
    assembly of the full balance, and only the accepted sweep's is kept, so it is evaluated on
    demand (coupling.Stepper.step)."""
    floor = ctx.physics.theta_floor
    theta = np.maximum(ctx.state.theta, floor)
    tiny = np.finfo(float).tiny
    heat, cool = local_balance(ctx, ctx.src, theta, stress_work=stress_work)
    f = np.log(heat + tiny) - np.log(cool + tiny)
    shifted = theta * np.exp(NEWTON_DELTA)
    heat_d, cool_d = local_balance(ctx, sources_at(ctx, shifted), shifted, stress_work=stress_work)
    slope = (np.log(heat_d + tiny) - np.log(cool_d + tiny) - f) / NEWTON_DELTA
    slope = np.where(np.isfinite(slope) & (slope < -0.1), slope, NEWTON_SLOPE)
    step = np.clip(-f / slope, -NEWTON_MAX_STEP, NEWTON_MAX_STEP)
    new = theta * np.exp(np.where(np.isfinite(step), step, 0.0))
    clipped = int(np.sum(new < floor))
    new = np.maximum(new, floor)
    residual = float(np.linalg.norm(heat - cool) / (np.linalg.norm(cool) or 1.0))
    current = ctx.state.theta

    def dropped() -> float:
        # the balance linearised about this sweep's theta, as when it was solved, though the
        # iterate has moved on to ``new`` since
        later, ctx.state.theta = ctx.state.theta, current
        try:
            full = assemble(ctx, flux, stress_work=stress_work)
        finally:
            ctx.state.theta = later
        return float(np.sum(np.abs(full.residual(new))) / (np.sum(ctx.grid.volume * cool) or 1.0))

    return new, clipped, residual, dropped


__all__ = ["declare", "assemble", "solve", "production", "sources", "density_gradient_flux", "local_balance",
           "equilibrium"]
