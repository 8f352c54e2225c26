"""Gas continuity and the volume constraint: face velocities and the pressure correction.

With eps_g + phi_1 + phi_2 = 1 the three continuity equations give the volume constraint
div(eps_g U_g + phi_1 U_1 + phi_2 U_2) = 0, which determines the periodic pressure p (seed
Eqs. 26-27 with docs/model.md s2). Per sweep:

1. face velocities by Rhie-Chow: U_k,f = mean(u_k) - d_k,f (dp/dn|_f - mean(dp/dx)|_f), with the
   compact face gradient of p in place of the interpolated cell gradient, so p cannot checkerboard;
2. the pressure correction p' from sum_k div(alpha_k,f U_k,f) = sum_k div(alpha_k,f d_k,f grad p'):
   a periodic Poisson equation (FiPy: DiffusionTerm with the face coefficient sum_k alpha_k,f d_k,f),
   singular (p is defined up to a constant): its right side sums to zero on the periodic box, so
   the mean is removed, never constrain() (docs/fields.md);
3. corrections: U_k,f -= d_k,f dp'/dn (the face fluxes then satisfy the constraint to the solver's
   tolerance), u_k -= d_k grad p' at the cells, p += relaxation p'.
alpha_k,f is each phase's upwind face fraction, the same the population balance convects.
"""
from __future__ import annotations

import numpy as np

from .context import Context
from . import terms
from .solvers import sweep_atol
from .terms import Equation


def face_velocities(ctx: Context, u, d, p) -> list:
    """Rhie-Chow face velocities flux[k][a] [m s^-1] from cell velocities u[k][c] and PEA d[k]."""
    g = ctx.grid
    out = []
    for k in range(3):
        d_f = [g.face_average(d[k], a) for a in range(g.dim)]
        out.append([g.face_average(u[k][a], a)
                    - d_f[a] * (g.face_gradient(p, a) - g.face_average(g.cell_gradient(p, a), a))
                    for a in range(g.dim)])
    return out


def imbalance(ctx: Context, flux) -> np.ndarray:
    """Net volume outflow of every cell, sum_k sum_faces alpha_k,f U_k,f A [m^3 s^-1]."""
    g = ctx.grid
    out = np.zeros(g.n)
    for k in range(3):
        out += g.divergence([ctx.face_alpha(k, a, flux) * flux[k][a] for a in range(g.dim)]) * g.volume
    return out


def declare_correction(ctx: Context, flux, d, m) -> Equation:
    """The pressure correction as FiPy's terms: 0 == DiffusionTerm(sum_k alpha_k,f d_k,f) p' - m/V,
    i.e. div(sum_k alpha_k,f d_k,f grad p') = the net volume outflow per volume ``m`` / V of the
    predicted face velocities (a steady equation: no transient)."""
    g = ctx.grid
    coeff = [sum(ctx.face_alpha(k, a, flux) * g.face_average(d[k], a) for k in range(3)) for a in range(g.dim)]
    return Equation(transient=None, old=None, diffusion=coeff, source=-m / g.volume)


def correct(ctx: Context, u, flux, d, solver, *, relaxation=1.0, tolerance=0.0):
    """Solve the pressure correction; returns corrected (u, flux), the new p, the relative
    continuity residual before the correction and the solve info. ``tolerance``: the linear
    residual scale (numerics.sweep_tolerance, at most solvers.LINEAR_SCALE): the solve leaves an
    imbalance of at most solvers.FORCING of it (in the L1 measure of the continuity residual, via
    |r|_1 <= sqrt(N) |r|_2), or of solvers.CONTRACTION of the imbalance it corrects."""
    g = ctx.grid
    m = imbalance(ctx, flux)
    scale = sum(np.sum(np.abs(ctx.face_alpha(k, a, flux) * flux[k][a])) * g.area(a)
                for k in range(3) for a in range(g.dim)) + 1e-300
    residual = float(np.sum(np.abs(m)) / scale)
    st = terms.assemble(g, [declare_correction(ctx, flux, d, m)])
    p_corr, info = solver.solve(st.matrix(), st.rhs, where=" (pressure correction)",
                                atol=sweep_atol(tolerance, scale / np.sqrt(g.n), float(np.linalg.norm(m))))
    new_flux = [[flux[k][a] - g.face_average(d[k], a) * g.face_gradient(p_corr, a) for a in range(g.dim)]
                for k in range(3)]
    new_u = [[u[k][c] - d[k] * g.cell_gradient(p_corr, c) for c in range(g.dim)] for k in range(3)]
    p = ctx.state.p + relaxation * p_corr
    return new_u, new_flux, p - np.mean(p), residual, info


__all__ = ["face_velocities", "imbalance", "declare_correction", "correct"]
