"""Each balance of the field scenes declared as FiPy terms: the reference and the baseline.

These are the equations of cohfipy.fields.population, momentum, energy and gas written the way a
FiPy user writes them (TransientTerm, UpwindConvectionTerm, DiffusionTerm, ImplicitSourceTerm and
cell-variable sources, coupled with ``&``), from the same coefficients. The fast path assembles the
same matrices with numpy (cohfipy.fields.operators); tests/test_fields_fipy.py checks that the two
agree balance by balance, and ``numerics.assembly = "fipy"`` runs the whole model through these
declarations, rebuilt every sweep and solved by FiPy's default LU solver (its tolerance tightened to 1e-12:
at its default 1e-5 it returns the previous iterate unchanged):
the straightforward FiPy version that benchmarks/fields.py times as the baseline.

Two FiPy behaviours are handled here (docs/fields.md, measured on FiPy 4.0.3): inside coupled equations an
ImplicitSourceTerm on another variable whose sign does not reinforce the diagonal is silently moved
to the right-hand side, so the couplings use :class:`CouplingTerm`, which always goes into the
matrix; and constrain() is never used on the periodic mesh: the singular pressure equation is
pinned in one cell (FiPy's direct solver needs a regular matrix) and its mean removed afterwards.
"""
from __future__ import annotations

import numpy as np

from . import energy as energy_balance
from . import momentum as momentum_balance
from ._fipy import fipy
from .state import GAS, SINGLETS, SOLIDS


def _coupling_class():
    fp = fipy()

    class CouplingTerm(fp.ImplicitSourceTerm):
        """coeff x_other on the right of '==' that always goes into the matrix (both signs)."""

        def _getWeight(self, var, transientGeomCoeff=None, diffusionGeomCoeff=None):
            return {"diagonal": np.ones(var.shape, dtype=bool), "old value": np.zeros(var.shape),
                    "b vector": np.zeros(var.shape), "new value": np.zeros(var.shape)}

    return CouplingTerm


class Declarations:
    """FiPy's mesh of a grid, with the conversions of cohfipy's per-axis face arrays."""

    def __init__(self, grid):
        self.grid = grid
        self.fp = fipy()
        self.mesh = grid.fipy_mesh()
        self.coupling = _coupling_class()
        # FiPy's cells of a 1-D (2-D) grid have unit cross-section (depth): its volume integrals
        # are ours divided by this, which changes no solution
        self.depth = grid.volume / float(np.asarray(self.mesh.cellVolumes)[0])

    def cell(self, value, old=None):
        fp = self.fp
        var = fp.CellVariable(mesh=self.mesh, value=np.asarray(value, dtype=float), hasOld=old is not None)
        if old is not None:
            var.setValue(np.asarray(old, dtype=float))
            var.updateOld()
            var.setValue(np.asarray(value, dtype=float))
        return var

    def face(self, per_axis):
        return self.fp.FaceVariable(mesh=self.mesh, value=self.grid.to_fipy_faces(self.mesh, per_axis))

    def velocity(self, per_axis):
        """A rank-1 FaceVariable whose normal component is the given per-axis face value."""
        return self.fp.FaceVariable(mesh=self.mesh, rank=1,
                                    value=self.grid.to_fipy_faces(self.mesh, per_axis, normal=True))

    def transport_equation(self, var, stencil_terms):
        """FiPy's equation for one field from the pieces a cohfipy Stencil is built from."""
        fp = self.fp
        t = stencil_terms
        lhs = fp.TransientTerm(coeff=t["transient"], var=var)
        if t.get("convection") is not None:
            upwind = t.get("scheme", "upwind") == "upwind"
            term = fp.UpwindConvectionTerm if upwind else fp.CentralDifferenceConvectionTerm
            lhs = lhs + term(coeff=t["convection"], var=var)
        rhs = 0
        if t.get("diffusion") is not None:
            rhs = rhs + fp.DiffusionTerm(coeff=t["diffusion"], var=var)
        if t.get("sink") is not None:
            rhs = rhs + fp.ImplicitSourceTerm(coeff=t["sink"], var=var)
        if t.get("source") is not None:
            rhs = rhs + t["source"]
        for other, coeff in t.get("couplings", ()):
            rhs = rhs + self.coupling(coeff=coeff, var=other)
        return lhs == rhs


# ---------------------------------------------------------------------------- the balances

def population(dec: Declarations, ctx, flux):
    """(equation, (n_1, n_2) variables) of the population balance."""
    g = dec.grid
    n1 = dec.cell(ctx.state.n_1, old=ctx.old.n_1)
    n2 = dec.cell(ctx.state.n_2, old=ctx.old.n_2)
    eqs = []
    for k, (var, other, sink, gain) in enumerate(((n1, n2, -2.0 * ctx.k_agg, 2.0 * ctx.k_brk),
                                                 (n2, n1, -ctx.k_brk, ctx.k_agg))):
        terms = dict(transient=1.0, convection=dec.velocity([flux[k][a] for a in range(g.dim)]), scheme=ctx.scheme,
                     couplings=[(var, dec.cell(sink)), (other, dec.cell(gain))])
        eqs.append(dec.transport_equation(var, terms))
    return eqs[0] & eqs[1], (n1, n2)


def momentum(dec: Declarations, ctx, c, flux):
    """(equation, (u_1, u_2, u_g) variables) of component c; the explicit forces are the ones
    cohfipy.fields.momentum computes (one home for them)."""
    g, loc = dec.grid, ctx.loc
    rho = ctx.density
    blk = momentum_balance.assemble(ctx, c, flux)     # its explicit forces, per field
    v = g.volume
    variables = [dec.cell(ctx.state.u[k][c], old=ctx.old.u[k][c]) for k in range(3)]
    kin = loc.kinetic
    r_agg, r_brk = 2.0 * ctx.physics.m_1 * loc.r_agg, 2.0 * ctx.physics.m_1 * loc.r_brk
    beta_1, beta_2 = ctx.drag
    # couplings per row: (k, other, rate) with rate the coefficient on the right of '=='
    couplings = {0: [(0, -(beta_1 + loc.k_21 + r_agg)), (2, beta_1), (1, loc.k_21 + r_brk)],
                 1: [(1, -(beta_2 + loc.k_21 + r_brk)), (2, beta_2), (0, loc.k_21 + r_agg)],
                 2: [(2, -(beta_1 + beta_2)), (0, beta_1), (1, beta_2)]}
    eqs = []
    for k in range(3):
        floor = ctx.floor if k in SOLIDS else 0.0
        coeff = dec.cell(rho[k] * (ctx.alpha[k] + floor), old=rho[k] * (ctx.alpha_old[k] + floor))
        mass = [ctx.mass_flux(k, a, flux) / g.area(a) for a in range(g.dim)]
        if k == SINGLETS:
            shares = momentum_balance.solids_face_shares(g, momentum_balance.solids_shares(ctx.alpha))
            diffusion = dec.face(momentum_balance.singlet_viscosity(g, shares, kin.mu_s, ctx.face_coefficient))
        elif k == GAS:
            diffusion = dec.face([g.face_average(ctx.alpha[2] * ctx.physics.mu_g, a) for a in range(g.dim)])
        else:
            diffusion = None
        # the explicit forces: the right-hand side cohfipy assembled, minus its transient part
        transient_rhs = rho[k] * (ctx.alpha_old[k] + floor) * v / ctx.dt * ctx.old.u[k][c]
        force = (blk.fields[k].rhs - transient_rhs) / v
        terms = dict(transient=coeff, convection=dec.velocity(mass), diffusion=diffusion, scheme=ctx.scheme,
                     source=dec.cell(force),
                     couplings=[(variables[j], dec.cell(rate)) for j, rate in couplings[k]])
        eqs.append(dec.transport_equation(variables[k], terms))
    return eqs[0] & eqs[1] & eqs[2], variables


def energy(dec: Declarations, ctx, flux, *, stress_work="dissipative"):
    """(equation, theta variable) of the granular energy."""
    g, ph = dec.grid, ctx.physics
    kin = ctx.loc.kinetic
    phi, phi_old = ctx.alpha[0] + ctx.alpha[1], ctx.alpha_old[0] + ctx.alpha_old[1]
    theta = dec.cell(ctx.state.theta, old=ctx.old.theta)
    rate, explicit = energy_balance.sources(ctx, stress_work=stress_work)   # one home for the sources
    terms = dict(transient=dec.cell(1.5 * ph.rho_s * phi, old=1.5 * ph.rho_s * phi_old),
                 convection=dec.velocity([1.5 * ph.rho_s * g.face_value(phi, flux[0][a], a, ctx.scheme) * flux[0][a]
                                          for a in range(g.dim)]), scheme=ctx.scheme,
                 diffusion=dec.face([ctx.face_coefficient(kin.kappa_theta, a) for a in range(g.dim)]),
                 sink=dec.cell(rate), source=dec.cell(explicit))
    return dec.transport_equation(theta, terms), theta


def pressure(dec: Declarations, coeff, imbalance, *, pin=True):
    """(equation, p' variable) of the pressure correction div(D grad p') = div(sum alpha U*):
    ``coeff`` the face coefficient per axis, ``imbalance`` the net volume outflow per cell [m^3/s].
    ``pin``: one cell held at 0 (for FiPy's direct solver; the mean is removed afterwards)."""
    fp = dec.fp
    g = dec.grid
    p = dec.cell(np.zeros(g.n))
    source = dec.cell(imbalance / g.volume)
    if pin:
        # on the right of '==' with a positive rate it has the sign of the left side's diagonal
        # (FiPy's own ImplicitSourceTerm would move it to the right-hand side: no pin at all)
        mask = np.zeros(g.n)
        mask[0] = 1.0
        scale = float(np.max(np.abs(coeff[0]))) / min(g.spacing) ** 2 * 1e6
        pinned = dec.coupling(coeff=dec.cell(mask * scale), var=p)
        eq = fp.DiffusionTerm(coeff=dec.face(coeff), var=p) == source + pinned
    else:
        eq = fp.DiffusionTerm(coeff=dec.face(coeff), var=p) == source
    return eq, p


__all__ = ["Declarations", "population", "momentum", "energy", "pressure"]


# ---------------------------------------------------------------------------- solving with FiPy

def _solve(eq, var, dt, solver):
    if solver is None:
        eq.solve(var=var, dt=dt)           # FiPy's default solver (scipy: a direct LU)
    else:
        eq.solve(var=var, dt=dt, solver=solver)


def solve_population(dec, ctx, flux, solver=None):
    eq, (n1, n2) = population(dec, ctx, flux)
    eq.solve(dt=ctx.dt, solver=solver) if solver is not None else eq.solve(dt=ctx.dt)
    return np.array(n1.value), np.array(n2.value)


def solve_momentum(dec, ctx, c, flux, solver=None):
    eq, variables = momentum(dec, ctx, c, flux)
    eq.solve(dt=ctx.dt, solver=solver) if solver is not None else eq.solve(dt=ctx.dt)
    return [np.array(v.value) for v in variables]


def solve_energy(dec, ctx, flux, *, stress_work="dissipative", solver=None):
    eq, theta = energy(dec, ctx, flux, stress_work=stress_work)
    _solve(eq, theta, ctx.dt, solver)
    return np.array(theta.value)


def solve_pressure(dec, coeff, imbalance, solver=None):
    eq, p = pressure(dec, coeff, imbalance)
    _solve(eq, p, None, solver)
    value = np.array(p.value)
    return value - value.mean()
