"""FiPy's back end of the declared balances: the reference and the baseline.

Each balance is declared once (population.declare, momentum.declare, energy.declare: a list of
:class:`cohfipy.fields.terms.Equation`); :meth:`Declarations.equation` turns a declaration into
the equation a FiPy user writes (TransientTerm, UpwindConvectionTerm, DiffusionTerm,
ImplicitSourceTerm and cell-variable sources, coupled with ``&``). The fast back end
(cohfipy.fields.terms.assemble) builds the same matrices with numpy; tests/test_fields_fipy.py
checks that the two agree balance by balance, and ``numerics.assembly = "fipy"`` runs the whole
model through FiPy's equations, rebuilt every sweep and solved by FiPy's default LU solver (its
tolerance tightened to 1e-12: at its default 1e-5 it returns the previous iterate unchanged): the
straightforward FiPy version that benchmarks/fields.py times as the baseline. The pressure
correction is declared too (gas.declare_correction); FiPy's direct solver needs it pinned in one
cell, which :func:`pressure` adds to the declaration.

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
from . import population as population_balance
from ._fipy import fipy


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

    def equation(self, variables, equations):
        """FiPy's coupled equation of ``variables`` from their declarations (a list of
        :class:`~cohfipy.fields.terms.Equation`, one per variable, the back end
        :func:`cohfipy.fields.terms.assemble` builds the fast matrices from)."""
        fp = self.fp
        total = None
        for var, eq in zip(variables, equations):
            lhs = 0
            if eq.transient is not None:
                new, old = eq.transient
                coeff = self.cell(new, old=old) if np.ndim(new) else new
                lhs = fp.TransientTerm(coeff=coeff, var=var)
            if eq.convection is not None:
                term = fp.UpwindConvectionTerm if eq.scheme == "upwind" else fp.CentralDifferenceConvectionTerm
                lhs = lhs + term(coeff=self.velocity(eq.convection), var=var)
            rhs = 0
            if eq.diffusion is not None:
                rhs = rhs + fp.DiffusionTerm(coeff=self.face(eq.diffusion), var=var)
            if eq.sink is not None:
                rhs = rhs + fp.ImplicitSourceTerm(coeff=self.cell(eq.sink), var=var)
            if eq.source is not None:
                rhs = rhs + self.cell(eq.source)
            for j, c in eq.couplings:
                rhs = rhs + self.coupling(coeff=self.cell(c), var=variables[j])
            one = (rhs == 0) if eq.transient is None else (lhs == rhs)   # a steady equation: 0 == rhs
            total = one if total is None else total & one
        return total


# ---------------------------------------------------------------------------- the balances

def population(dec: Declarations, ctx, flux):
    """(equation, (n_1, n_2) variables) of the population balance (population.declare)."""
    variables = (dec.cell(ctx.state.n_1, old=ctx.old.n_1), dec.cell(ctx.state.n_2, old=ctx.old.n_2))
    return dec.equation(variables, population_balance.declare(ctx, flux)), variables


def momentum(dec: Declarations, ctx, c, flux):
    """(equation, (u_1, u_2, u_g) variables) of component c (momentum.declare)."""
    variables = [dec.cell(ctx.state.u[k][c], old=ctx.old.u[k][c]) for k in range(3)]
    return dec.equation(variables, momentum_balance.declare(ctx, c, flux)), variables


def energy(dec: Declarations, ctx, flux, *, stress_work="dissipative"):
    """(equation, theta variable) of the granular energy (energy.declare)."""
    theta = dec.cell(ctx.state.theta, old=ctx.old.theta)
    return dec.equation([theta], energy_balance.declare(ctx, flux, stress_work=stress_work)), theta


def pressure(dec: Declarations, correction, *, pin=True):
    """(equation, p' variable) of the pressure correction declared by gas.declare_correction.
    ``pin``: one cell held at 0 (FiPy's direct solver needs a regular matrix; the mean is removed
    afterwards), by a coupling of p' to itself there, which always enters the matrix (FiPy's own
    ImplicitSourceTerm would move it to the right-hand side: no pin at all)."""
    import dataclasses

    g = dec.grid
    p = dec.cell(np.zeros(g.n))
    if pin:
        mask = np.zeros(g.n)
        mask[0] = 1.0
        scale = float(np.max(np.abs(correction.diffusion[0]))) / min(g.spacing) ** 2 * 1e6
        correction = dataclasses.replace(correction, couplings=[*correction.couplings, (0, -mask * scale)])
    return dec.equation([p], [correction]), p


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


def solve_pressure(dec, correction, solver=None):
    eq, p = pressure(dec, correction)
    _solve(eq, p, None, solver)
    value = np.array(p.value)
    return value - value.mean()
