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
"""
from __future__ import annotations

import numpy as np

from .context import Context
from . import terms
from .operators import Stencil
from .solvers import sweep_atol
from .terms import Equation


def production(ctx: Context, *, stress_work="dissipative"):
    """(-P_s div u_1, tau_s : grad u_1) at the cells [W m^-3], central gradients."""
    g, kin = ctx.grid, ctx.loc.kinetic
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


__all__ = ["declare", "assemble", "solve", "production", "sources", "density_gradient_flux"]
