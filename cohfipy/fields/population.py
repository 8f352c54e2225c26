"""Population balance (seed Eqs. 1-2): n_1 and n_2, each convected by its own phase velocity.

    dn_1/dt + div(n_1 U_1) = -2 k_agg n_1 + 2 k_brk n_2
    dn_2/dt + div(n_2 U_2) =    k_agg n_1 -   k_brk n_2          (R_agg = k_agg n_1, R_brk = k_brk n_2)

FiPy terms (fipy_terms.population): TransientTerm + UpwindConvectionTerm per species, and the
reactions as implicit couplings of the two species. Both species are solved together, implicitly
(backward Euler), with upwind face values: the matrix is an M-matrix, so neither density can go
negative, and each column of the reaction block sums to zero in the weights (1, 2), so the total
particle volume n_1 + 2 n_2 changes only by what the faces carry, which sums to zero on the
periodic box. The Krylov solve is accurate to its tolerance only, so the total is then made
exact: n_1 = q - 2 n_2 with q = n_1 + 2 n_2 updated explicitly from the face fluxes of the solution
(the reactions cancel in q), which telescope to zero over the box: the total particle volume is
conserved to round-off whatever the solver's tolerance. Values below zero that the solver leaves
(of the order of its tolerance) are clipped to zero and counted.
"""
from __future__ import annotations

import numpy as np

from .context import Context
from . import terms
from .operators import BlockStencil
from .terms import Equation


def declare(ctx: Context, flux) -> list:
    """The balance as FiPy's terms (:class:`~cohfipy.fields.terms.Equation` for n_1, then n_2)
    for face velocities ``flux`` (flux[k][a], m s^-1): each species convected by its own phase,
    the reactions as couplings of the two (implicit in both: an M-matrix whose columns conserve
    the particle volume)."""
    g = ctx.grid
    return [Equation(transient=(1.0, 1.0), old=old, convection=[flux[k][a] for a in range(g.dim)], scheme=ctx.scheme,
                     couplings=couplings)
            for k, (old, couplings) in enumerate((
                (ctx.old.n_1, [(0, -2.0 * ctx.k_agg), (1, 2.0 * ctx.k_brk)]),
                (ctx.old.n_2, [(1, -ctx.k_brk), (0, ctx.k_agg)])))]


def assemble(ctx: Context, flux) -> BlockStencil:
    """The coupled 2-species system (unknowns interleaved n_1, n_2 per cell)."""
    return terms.assemble(ctx.grid, declare(ctx, flux), ctx.dt)


def solve(ctx: Context, flux, solver):
    """New (n_1, n_2) and the number of cells clipped to zero."""
    blk = assemble(ctx, flux)
    x0 = np.stack([ctx.state.n_1, ctx.state.n_2], axis=1).ravel()
    x, info = solver.solve(blk.matrix(), blk.rhs(), x0, blocks=blk.local_blocks(), where=" (population)")
    x = x.reshape(-1, 2)
    n_1, n_2 = x[:, 0], x[:, 1]
    g = ctx.grid
    outflow = np.zeros(g.n)   # net volume outflow of q = n_1 + 2 n_2 per cell, with the convected faces
    for k, (n, weight) in enumerate(((n_1, 1.0), (n_2, 2.0))):
        for a in range(g.dim):
            f = weight * g.face_value(n, flux[k][a], a, ctx.scheme) * flux[k][a] * g.area(a)
            outflow += f - f[g.minus[a]]
    q = ctx.old.n_1 + 2.0 * ctx.old.n_2 - ctx.dt / g.volume * outflow
    n_1 = q - 2.0 * n_2
    clipped = int(np.sum(n_1 < 0.0) + np.sum(n_2 < 0.0))
    return np.maximum(n_1, 0.0), np.maximum(n_2, 0.0), clipped, info


__all__ = ["declare", "assemble", "solve"]
