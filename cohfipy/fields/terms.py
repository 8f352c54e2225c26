"""A balance declared once, in FiPy's terms, with the coefficient arrays of the current sweep.

Each balance of the field scenes is a list of :class:`Equation`, one per unknown field, coupled
cell by cell::

    TransientTerm(transient) + ConvectionTerm(convection)
        == DiffusionTerm(diffusion) + ImplicitSourceTerm(sink) + source + sum_j coupling_j x_j

(FiPy's sign convention: the terms right of ``==`` are sources). The balance modules
(:mod:`~cohfipy.fields.population`, :mod:`~cohfipy.fields.momentum`,
:mod:`~cohfipy.fields.energy`) each declare their equations in one function, ``declare``, and
both back ends are built from that declaration: :func:`assemble` (the fast numpy matrices,
:mod:`cohfipy.fields.operators`) and :meth:`cohfipy.fields.fipy_terms.Declarations.equation`
(FiPy's own terms, rebuilt and solved by FiPy). tests/test_fields_fipy.py holds the two equal to
round-off, balance by balance.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .operators import BlockStencil, Stencil


@dataclass
class Equation:
    """One unknown field's balance. Arrays are per cell (length N) or, per axis, per face (one
    array of length N per resolved axis, face i between cell i and its + neighbour).

    transient : (new, old) coefficients of TransientTerm (the conservative form (c q - c_old
        q_old)/dt; equal for a constant coefficient), with ``old`` the field's value at the
        previous time level; None for a steady equation (the pressure correction: ``0 ==`` the
        terms on the right).
    convection : per axis, the face velocity times the transported coefficient [m s^-1 x
        coefficient] (FiPy's ConvectionTerm coefficient), or None.
    diffusion : per axis, the face coefficient of DiffusionTerm, or None.
    sink : the ImplicitSourceTerm coefficient per cell (implicit where negative, explicit on
        ``current`` where positive, as FiPy does), or None.
    source : explicit source per unit volume, or None.
    couplings : (field index j, c) pairs: c x_j on the right of ``==``, always in the matrix
        (j may be the field itself: a sink that is implicit whatever its sign).
    scheme : "upwind" or "central" face values of the convection.
    """

    transient: Optional[tuple]
    old: Optional[np.ndarray]
    convection: Optional[list] = None
    diffusion: Optional[list] = None
    sink: Optional[np.ndarray] = None
    current: Optional[np.ndarray] = None
    source: Optional[np.ndarray] = None
    couplings: list = field(default_factory=list)
    scheme: str = "upwind"


def _scalar(grid, eq: Equation, dt: float, stencil: Stencil) -> Stencil:
    if eq.transient is not None:
        stencil.transient(tuple(eq.transient), dt, eq.old)
    if eq.convection is not None:
        stencil.convection([eq.convection[a] * grid.area(a) for a in range(grid.dim)], eq.scheme)
    if eq.diffusion is not None:
        stencil.diffusion(eq.diffusion)
    if eq.sink is not None:
        stencil.implicit_source(eq.sink, eq.current)
    if eq.source is not None:
        stencil.source(eq.source)
    return stencil


def assemble(grid, equations, dt: float = None):
    """The fast back end: a :class:`Stencil` for one equation, a :class:`BlockStencil` of the
    fields interleaved per cell for several (their couplings in the local blocks)."""
    if len(equations) == 1 and not equations[0].couplings:
        return _scalar(grid, equations[0], dt, Stencil(grid))
    blk = BlockStencil(grid, len(equations))
    for i, eq in enumerate(equations):
        _scalar(grid, eq, dt, blk.fields[i])
        for j, c in eq.couplings:      # c x_j on the right is -c V on the left
            if i == j:
                blk.local[i][i] -= c * grid.volume
            else:
                blk.couple(i, j, -c)
    return blk


__all__ = ["Equation", "assemble"]
