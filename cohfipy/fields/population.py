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

options.population = "equilibrium" takes aggregation and breakage as instantaneous against
transport (docs/reduced.md): :func:`equilibrium` splits each cell's total q = n_1 + 2 n_2, as the
balance above transports it, at R_agg = R_brk, i.e. k_agg n_1 = k_brk n_2, and measures the
doublets' transport that this leaves out against their formation rate.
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


#: the population at local equilibrium is flagged where the doublets' transport exceeds this share
#: of their formation rate (as the algebraic granular energy's energy.DROPPED_LIMIT)
DROPPED_LIMIT = 0.1


def equilibrium(ctx: Context, flux, solver):
    """(n_1, n_2, cells clipped, dropped share) with the reactions at equilibrium: :func:`solve`'s
    answer (each species convected by its own phase, the total conserved to round-off) put
    through :func:`split`, whose mass transfer goes to ``ctx.split_transfer`` for the momentum."""
    n_1, n_2, clipped, _ = solve(ctx, flux, solver)
    n_1, n_2, dropped, ctx.split_transfer = split(ctx, flux, n_1, n_2)
    return n_1, n_2, clipped, dropped


def split(ctx: Context, flux, n_1, n_2):
    """(n_1, n_2, dropped share, transfer): the total q = n_1 + 2 n_2 split in each cell so that
    k_agg n_1 = k_brk n_2 (k_agg, k_brk from the current iterate: both are proportional to n_1, so
    the split does not depend on it); a cell where nothing collides keeps the given split. The
    dropped share is what the full doublet balance's transient and convection amount to at the
    split, over the box's aggregation rate: sum |V (dn_2/dt + div(n_2 U_2) - R_agg + R_brk)| /
    sum(V R_agg). ``transfer``: the mass the split moves beyond the solve's reactions, per unit
    volume and time, singlets to doublets and back, (2 m_1 max(dn_2, 0), 2 m_1 max(-dn_2, 0)) / dt
    [kg m^-3 s^-1]; the momentum balances carry its momentum (momentum.declare), or the split
    would move mass between the sizes without the momentum it has."""
    q = n_1 + 2.0 * n_2
    solved = n_2
    rates = ctx.k_brk + 2.0 * ctx.k_agg
    doublet_share = np.where(rates > 0.0, ctx.k_agg / np.where(rates > 0.0, rates, 1.0),
                             n_2 / np.where(q > 0.0, q, 1.0))
    n_2 = doublet_share * q
    n_1 = np.maximum(q - 2.0 * n_2, 0.0)
    g = ctx.grid
    outflow = np.zeros(g.n)
    for a in range(g.dim):
        f = g.face_value(n_2, flux[1][a], a, ctx.scheme) * flux[1][a] * g.area(a)
        outflow += f - f[g.minus[a]]
    transport = g.volume * (n_2 - ctx.old.n_2) / ctx.dt + outflow
    reaction = g.volume * (ctx.k_agg * n_1 - ctx.k_brk * n_2)
    formed = float(np.sum(g.volume * ctx.k_agg * n_1))
    dropped = float(np.sum(np.abs(transport - reaction)) / formed) if formed > 0.0 else 0.0
    moved = 2.0 * ctx.physics.m_1 * (n_2 - solved) / ctx.dt
    return n_1, n_2, dropped, (np.maximum(moved, 0.0), np.maximum(-moved, 0.0))


__all__ = ["declare", "assemble", "solve", "equilibrium", "split"]
