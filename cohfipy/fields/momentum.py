"""Momentum balances: one per size and the gas, per velocity component (seed Eqs. 17-18, 27, corrected).

For phase k (alpha = phi_1, phi_2, eps_g; rho = rho_s, rho_s, rho_g), component c, in conservative form
(docs/model.md s2):

    d(rho alpha u)/dt + div(rho alpha U u) = -alpha dp/dx_c + alpha (G - rho g) [c vertical]
        solids:  - (alpha/phi) dP_s/dx_c + div((alpha/phi) tau_s)_c        (tau_s built on u_1)
        gas:     + div(tau_g)_c,   tau_g = eps_g mu_g (grad u + grad u^T - (2/3) div u I)
        + the drag couplings beta_1 (u_g - u_1), beta_2 (u_g - u_2), K21 (u_2 - u_1)
        + the momentum carried by aggregation and breakage, +-2 m_1 (R_brk u_2 - R_agg u_1)

FiPy terms (fipy_terms.momentum): TransientTerm(rho alpha) + UpwindConvectionTerm(mass flux) ==
DiffusionTerm(viscosity) + the couplings + explicit sources. The three phases of one component
are solved together: drag couples them so strongly (beta dt/(rho_g eps_g) >> 1) that a
Gauss-Seidel pass over the phases stalls (docs/fields.md), and FiPy's coupled equations would silently
drop such couplings; here every coupling goes into the matrix. Every interphase term appears with
opposite signs in the two rows it couples, the pressure and body forces sum to a gradient and a
zero-mean force, and the stresses are divergences: the mixture momentum of the box is conserved
(a scene's terms, cohfipy.Term, may add a net force; it then changes at that force's box mean).
The parts of the stresses that couple components (grad u^T, the bulk term) and the doublets'
share of the solids stress are explicit, updated every sweep.
"""
from __future__ import annotations

import numpy as np

from ..params import G_ACCEL
from .context import Context
from . import terms
from .operators import BlockStencil
from .solvers import small_inverse, sweep_atol
from .state import DOUBLETS, GAS, SINGLETS, SOLIDS
from .terms import Equation


def stress_divergence(grid, u, mu, lam, c, *, laplacian, face_share=None, face_mean=None):
    """Component c of div(s (mu (grad u + grad u^T) + lam div(u) I)) at the cells [Pa m^-1], for a
    cell viscosity ``mu`` and second coefficient ``lam`` [Pa s], velocity components ``u`` and the
    face share ``s`` of the stress (``face_share[a]`` on the faces of axis a; None: 1).
    ``laplacian=False`` leaves out div(s mu grad u_c), the part that goes into the matrix.
    ``face_mean(q, a)``: how ``mu`` goes onto the faces (Context.face_coefficient; None: the
    arithmetic mean)."""
    out = 0.0
    div = sum(grid.cell_gradient(u[a], a) for a in range(grid.dim))
    share = face_share if face_share is not None else [1.0] * grid.dim
    face_mean = grid.face_average if face_mean is None else face_mean
    for a in range(grid.dim):
        mu_f = share[a] * face_mean(mu, a)
        # d u_a / d x_c on the faces of axis a
        if a == c:
            transposed = grid.face_gradient(u[a], a)
        else:
            transposed = grid.face_average(grid.cell_gradient(u[a], c), a)
        face = mu_f * transposed
        if laplacian:
            face = face + mu_f * grid.face_gradient(u[c], a)
        out = out + (face - face[grid.minus[a]]) / grid.spacing[a]
    bulk = share[c] * grid.face_average(lam * div, c)
    return out + (bulk - bulk[grid.minus[c]]) / grid.spacing[c]


def declare(ctx: Context, c: int, flux) -> list:
    """Component c of the three phases' momentum as FiPy's terms (one
    :class:`~cohfipy.fields.terms.Equation` each for u_1, u_2, u_g): conservative transient and
    convection with the phase's mass flux, the singlets' and the gas's viscous diffusion implicit,
    every other force an explicit source, and the drag, singlet-doublet drag and the momentum the
    mass transfer carries as couplings between the phases."""
    g, ph, loc = ctx.grid, ctx.physics, ctx.loc
    st_new, st_old = ctx.state, ctx.old
    rho = ctx.density
    vertical = c == g.vertical
    share = solids_shares(ctx.alpha)                                # the sizes' shares of the solids stress
    face_share = solids_face_shares(g, share)
    kin = loc.kinetic
    grad_p = g.cell_gradient(st_new.p, c)
    grad_ps = g.cell_gradient(kin.pressure, c)
    beta_1, beta_2 = ctx.drag
    # mass transfer carries momentum: singlets lose 2 m1 R_agg u_1, gain 2 m1 R_brk u_2; doublets the reverse
    r_agg, r_brk = 2.0 * ph.m_1 * loc.r_agg, 2.0 * ph.m_1 * loc.r_brk
    if ctx.split_transfer is not None:   # the population at equilibrium moves more (population.split)
        r_agg, r_brk = r_agg + ctx.split_transfer[0], r_brk + ctx.split_transfer[1]
    # drag beta_i (u_g - u_i) on phase i and the opposite on the gas; K21 (u_2 - u_1) on singlets
    couplings = {SINGLETS: [(0, -(beta_1 + loc.k_21 + r_agg)), (2, beta_1), (1, loc.k_21 + r_brk)],
                 DOUBLETS: [(1, -(beta_2 + loc.k_21 + r_brk)), (2, beta_2), (0, loc.k_21 + r_agg)],
                 GAS: [(2, -(beta_1 + beta_2)), (0, beta_1), (1, beta_2)]}
    equations = []
    for k in range(3):
        floor = ctx.floor if k in SOLIDS else 0.0
        force = -ctx.alpha[k] * grad_p
        if vertical:   # the imposed mean gradient G and gravity (-|g| along y), and the scene's terms' forces
            force = force + ctx.alpha[k] * (ctx.G - rho[k] * G_ACCEL) + ctx.src.user_force[k]
        diffusion = None
        if k in SOLIDS:
            force = force - share[k] * grad_ps
            if k == SINGLETS:   # singlets: div(share mu grad u_1c) implicit, the rest of their share explicit
                diffusion = singlet_viscosity(g, face_share, kin.mu_s, ctx.face_coefficient)
                force = force + stress_divergence(g, st_new.u[0], kin.mu_s, kin.lambda_s, c, laplacian=False,
                                                  face_share=[f[0] for f in face_share],
                                                  face_mean=ctx.face_coefficient)
            else:        # doublets: their share of the stress of the singlets' motion, explicit
                force = force + stress_divergence(g, st_new.u[0], kin.mu_s, kin.lambda_s, c, laplacian=True,
                                                  face_share=[f[1] for f in face_share],
                                                  face_mean=ctx.face_coefficient)
        else:
            visc = ctx.alpha[2] * ph.mu_g
            diffusion = [g.face_average(visc, a) for a in range(g.dim)]
            force = force + stress_divergence(g, st_new.u[2], visc, -2.0 / 3.0 * visc, c, laplacian=False)
        equations.append(Equation(
            transient=(rho[k] * (ctx.alpha[k] + floor), rho[k] * (ctx.alpha_old[k] + floor)), old=st_old.u[k][c],
            convection=[ctx.mass_flux(k, a, flux) / g.area(a) for a in range(g.dim)], scheme=ctx.scheme,
            diffusion=diffusion, source=force, couplings=couplings[k]))
    return equations


def assemble(ctx: Context, c: int, flux) -> BlockStencil:
    """The 3-phase system of component c (unknowns u_1, u_2, u_g interleaved per cell): the
    declaration's matrix, with numerics.vanishing = "neighbour"'s row rule where it applies (a
    constraint, not a term: the FiPy back end refuses that rule)."""
    blk = terms.assemble(ctx.grid, declare(ctx, c, flux), ctx.dt)
    if ctx.vanishing is not None:
        for k in range(2):
            if ctx.vanishing[k].any():
                neighbour_rule(blk, k, ctx.vanishing[k], ctx.density[k] * ctx.floor / ctx.dt + ctx.drag[k])
    return blk


def solids_shares(alpha):
    """(phi_1/phi, phi_2/phi) per cell [-], each size's share of the solids stress; where a cell
    holds no solids at all, the singlets take it all (the stress is zero there anyway)."""
    phi = alpha[0] + alpha[1]
    safe = np.where(phi > 0.0, phi, 1.0)
    return np.where(phi > 0.0, alpha[0] / safe, 1.0), np.where(phi > 0.0, alpha[1] / safe, 0.0)


def solids_face_shares(grid, share) -> list:
    """Per axis, (s_1, s_2) on its faces [-]: each size's share of the solids stress flux through
    a face, the smaller of its two cells' shares, normalised so that the two add up to 1 (so the
    whole stress passes and the mixture momentum is conserved). Not the face average: where a size
    falls five decades across a face, the average would hand a cell holding 1e-8 of the solids half
    its neighbour's share of the stress, and accelerate that phase there to metres per second
    (measured: a doublet at 6.6 m/s against the gas in tests/test_fields_structured.py's column)."""
    out = []
    for a in range(grid.dim):
        low = [np.minimum(s, s[grid.plus[a]]) for s in share]
        total = low[0] + low[1]
        safe = np.where(total > 0.0, total, 1.0)
        # two cells that share no size at all (one all singlets, the other all doublets): averages
        out.append(tuple(np.where(total > 0.0, low[k] / safe, grid.face_average(share[k], a)) for k in range(2)))
    return out


def singlet_viscosity(grid, face_share, mu_s, face_mean=None):
    """The face coefficient [Pa s] of the singlets' implicit div(s_1 mu_s grad u_1c) (the diffusion
    term FiPy declares, fields.fipy_terms, and the fast assembly alike); ``face_mean`` as in
    stress_divergence."""
    face_mean = grid.face_average if face_mean is None else face_mean
    return [face_share[a][0] * face_mean(mu_s, a) for a in range(grid.dim)]


def neighbour_rule(blk: BlockStencil, k: int, dilute, scale):
    """MFIX's dilute-cell rule (numerics.vanishing = "neighbour"): in the cells ``dilute``, phase
    k's momentum row becomes u_k = the mean of u_k over its face neighbours that are not dilute, or
    u_k = u_g where every neighbour is dilute. ``scale`` [kg m^-3 s^-1] (per cell) sizes the new
    row like the old one. The row no longer balances forces, so the mixture momentum is not
    conserved to round-off where it acts (by up to rho_s residual_fraction |u_k - u_k,neighbours|)."""
    g = blk.grid
    st = blk.fields[k]
    v = g.volume * scale
    count = sum((~dilute[g.plus[a]]).astype(float) + (~dilute[g.minus[a]]).astype(float) for a in range(g.dim))
    weight = np.where(count > 0, 1.0 / np.maximum(count, 1.0), 0.0) * v
    for b in range(blk.m):
        blk.local[k][b] = np.where(dilute, 0.0, blk.local[k][b])
    st.diag = np.where(dilute, 0.0, st.diag)
    blk.local[k][k] = np.where(dilute, v, blk.local[k][k])
    blk.local[k][2] = np.where(dilute & (count == 0), -v, blk.local[k][2])
    st.rhs = np.where(dilute, 0.0, st.rhs)
    for a in range(g.dim):
        # row i's coefficient on plus_a(i) is up[a][i]; on minus_a(i) it is down[a][minus_a(i)]
        st.up[a] = np.where(dilute, -weight * ~dilute[g.plus[a]], st.up[a])
        row_of_down = dilute[g.plus[a]]     # down[a][j] sits in the row of cell plus_a(j)
        st.down[a] = np.where(row_of_down, -weight[g.plus[a]] * ~dilute, st.down[a])


def pressure_coefficients(ctx: Context, blk: BlockStencil) -> np.ndarray:
    """d_k per cell (shape (3, N)) [m^3 s kg^-1]: the velocity change of each phase per unit
    pressure gradient, delta u_k = -d_k grad p', from each cell's 3 x 3 block (partial elimination:
    the phases' response through the drag, not each phase alone), with the neighbours' transport
    coefficients taken off its diagonal (SIMPLEC: a correction moves the neighbours too, so the
    pressure correction needs no under-relaxation; plain SIMPLE's d let the sweeps amplify
    horizontal round-off in 2-D)."""
    g = ctx.grid
    blocks = blk.local_blocks()
    for k in range(3):
        st = blk.fields[k]
        neighbours = sum(st.up[a] + st.down[a][g.minus[a]] for a in range(g.dim))   # <= 0
        if ctx.vanishing is not None and k in SOLIDS:   # a row the neighbour rule replaced keeps its diagonal
            neighbours = np.where(ctx.vanishing[k], 0.0, neighbours)
        blocks[:, k, k] += neighbours
    rhs = np.stack(ctx.alpha, axis=1) * ctx.grid.volume
    if ctx.vanishing is not None:   # a row the neighbour rule replaced does not feel the pressure
        for k in range(2):
            rhs[ctx.vanishing[k], k] = 0.0
    return np.einsum("nij,nj->in", small_inverse(blocks), rhs)


def solve(ctx: Context, c: int, flux, solver, *, tolerance=0.0, coefficients=True):
    """Predicted velocities (u_1, u_2, u_g) of component c, the PEA coefficients d (None unless
    ``coefficients``: one component's are enough) and the solve info. ``tolerance``: the linear
    residual scale (numerics.sweep_tolerance, at most solvers.LINEAR_SCALE); the solve leaves a
    residual of at most solvers.FORCING of it relative to the equation's size (the measure the
    sweep judges), or of solvers.CONTRACTION of the current iterate's (solvers.sweep_atol)."""
    blk = assemble(ctx, c, flux)
    x0 = np.stack([ctx.state.u[k][c] for k in range(3)], axis=1).ravel()
    a = blk.matrix()
    b = blk.rhs()
    # |b - A x| of the current iterate and the size of the equation, |b| + |A x| (a component
    # with no force, horizontal at rest, has |b| ~ 0: the caller normalises over all components)
    residual = (float(np.linalg.norm(b - a @ x0)), float(np.linalg.norm(b)) + float(np.linalg.norm(a @ x0)))
    x, info = solver.solve(a, b, x0, blocks=blk.local_blocks(), where=f" (momentum, component {c})",
                           atol=sweep_atol(tolerance, residual[1], residual[0]))
    x = x.reshape(-1, 3)
    return [x[:, k] for k in range(3)], pressure_coefficients(ctx, blk) if coefficients else None, residual, info


__all__ = ["declare", "assemble", "solve", "pressure_coefficients", "stress_divergence", "solids_shares",
           "solids_face_shares", "singlet_viscosity", "neighbour_rule"]
