"""Finite-volume matrices of FiPy's terms, assembled with numpy on the periodic grid.

FiPy declares each balance (:mod:`cohfipy.fields.fipy_terms`); building its matrices term by term
costs milliseconds of Python per equation per sweep, which would dominate every run. These
functions build the same matrices (the same cell/face discretisation, FiPy's sign convention
``A x = b`` with a positive diagonal) from coefficient arrays in a few vectorised operations, on a
sparsity pattern computed once; tests/test_fields_operators.py checks each against FiPy's own
matrix to round-off. All coefficients are per cell (length N) or per face (one array of length N
per resolved axis, see :mod:`cohfipy.fields.grid`).

A :class:`Stencil` collects the coefficients of one scalar equation: ``diag`` (N), and for each
axis the couplings ``up[a]`` (row i, column plus[a][i]) and ``down[a]`` (row plus[a][i], column i).
A :class:`BlockStencil` holds m interleaved fields per cell (unknown index cell * m + field): a
dense m x m local block per cell (the drag and reaction couplings) and per-field transport.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .grid import Grid


class Pattern:
    """The CSR structure of a stencil on a grid, computed once; values are summed into it."""

    def __init__(self, rows, cols, n):
        keys = rows.astype(np.int64) * n + cols
        uniq, self.inverse = np.unique(keys, return_inverse=True)
        self.indices = (uniq % n).astype(np.int32)
        counts = np.bincount((uniq // n).astype(np.int64), minlength=n)
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        self.n, self.nnz = n, uniq.size
        # every matrix of this pattern shares these (read-only: nothing can rewrite the pattern in
        # place), so a solver can tell a matrix of a pattern it knows by identity
        self.indices.flags.writeable = False
        self.indptr.flags.writeable = False

    def matrix(self, values) -> sp.csr_matrix:
        data = np.bincount(self.inverse, weights=values, minlength=self.nnz)
        m = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n), copy=False)
        m.has_canonical_format = True    # np.unique sorted them, without duplicates
        return m


class Stencil:
    """Coefficients of one scalar equation on ``grid``: A[i,i] = diag, A[i, plus_a(i)] = up[a],
    A[plus_a(i), i] = down[a]; ``rhs`` the right-hand side b (length N)."""

    def __init__(self, grid: Grid):
        self.grid = grid
        n = grid.n
        self.diag = np.zeros(n)
        self.up = [np.zeros(n) for _ in range(grid.dim)]
        self.down = [np.zeros(n) for _ in range(grid.dim)]
        self.rhs = np.zeros(n)

    # ---------------------------------------------------------------- FiPy's terms
    def transient(self, coeff, dt, old):
        """TransientTerm(coeff): coeff V/dt on the diagonal, coeff_old V/dt q_old on the right
        (``coeff`` a pair (new, old) for the conservative form with a changing coefficient)."""
        new, was = coeff if isinstance(coeff, tuple) else (coeff, coeff)
        v = self.grid.volume / dt
        self.diag += new * v
        self.rhs += was * v * old
        return self

    def implicit_source(self, coeff, current):
        """ImplicitSourceTerm(coeff) on the right side of FiPy's '==' [coeff in s^-1 x the
        equation's coefficient]: as FiPy does, the part that reinforces the diagonal (a sink,
        coeff < 0) is implicit, -coeff V on the diagonal; a growth (coeff > 0) is explicit,
        coeff V q_current on the right, which keeps a positive quantity positive."""
        v = self.grid.volume
        sink = coeff < 0
        self.diag -= np.where(sink, coeff, 0.0) * v
        self.rhs += np.where(sink, 0.0, coeff) * v * current
        return self

    def source(self, value):
        """An explicit source (per volume) on the right side: value V."""
        self.rhs += value * self.grid.volume
        return self

    def diffusion(self, gamma):
        """DiffusionTerm(coeff=gamma) on the right side of '==': -div(gamma grad q), with the
        face coefficient ``gamma`` per axis (gamma A/h between each pair of cells)."""
        g = self.grid
        for a in range(g.dim):
            w = gamma[a] * g.area(a) / g.spacing[a]
            self.diag += w + w[g.minus[a]]
            self.up[a] -= w
            self.down[a] -= w
        return self

    def convection_upwind(self, flux, *, conservative=True):
        """UpwindConvectionTerm on the left: div(F q) with the face flux F = u_f A per axis
        [m^3 s^-1 x coefficient] (positive along +axis). ``conservative=False`` subtracts
        q div(F) (the advective form F.grad q, as in the velocity form of a momentum balance)."""
        g = self.grid
        for a in range(g.dim):
            f = flux[a]
            out, into = np.maximum(f, 0.0), np.maximum(-f, 0.0)
            self.diag += out + into[g.minus[a]]
            self.up[a] -= into
            self.down[a] -= out
            if not conservative:
                self.diag -= f - f[g.minus[a]]
        return self

    def convection(self, flux, scheme="upwind"):
        """div(F q_f) with the face value q_f of ``scheme`` (numerics.convection): first-order
        upwind (bounded) or central (second order, unbounded)."""
        return self.convection_upwind(flux) if scheme == "upwind" else self.convection_central(flux)

    def convection_central(self, flux):
        """CentralDifferenceConvectionTerm on the left: div(F q_f), q_f the face average."""
        g = self.grid
        for a in range(g.dim):
            half = 0.5 * flux[a]
            self.diag += half - half[g.minus[a]]
            self.up[a] += half
            self.down[a] -= half
        return self

    # ---------------------------------------------------------------- as a matrix
    def matrix(self, pattern: "Pattern | None" = None) -> sp.csr_matrix:
        g = self.grid
        pattern = pattern or scalar_pattern(g)
        return pattern.matrix(np.concatenate([self.diag, *self.up, *self.down]))

    def residual(self, x) -> np.ndarray:
        """b - A x, without forming the matrix."""
        g = self.grid
        r = self.rhs - self.diag * x
        for a in range(g.dim):
            r = r - self.up[a] * x[g.plus[a]]
            r = r - np.bincount(g.plus[a], weights=self.down[a] * x, minlength=g.n)
        return r


_PATTERNS: dict = {}


def scalar_pattern(grid: Grid) -> Pattern:
    """The pattern of a :class:`Stencil` on ``grid`` (cached per grid)."""
    key = ("scalar", grid)
    if key not in _PATTERNS:
        n = grid.n
        cells = np.arange(n)
        rows = [cells] + [cells for _ in range(grid.dim)] + [p for p in grid.plus]
        cols = [cells] + [p for p in grid.plus] + [cells for _ in range(grid.dim)]
        _PATTERNS[key] = Pattern(np.concatenate(rows), np.concatenate(cols), n)
    return _PATTERNS[key]


class BlockStencil:
    """m coupled fields per cell: ``local[a][b]`` (N) couples field b into the row of field a in
    the same cell; ``fields[a]`` is the transport :class:`Stencil` of field a (its ``diag`` adds to
    local[a][a]). Unknowns are interleaved: index cell * m + field."""

    def __init__(self, grid: Grid, m: int):
        self.grid, self.m = grid, m
        self.local = [[np.zeros(grid.n) for _ in range(m)] for _ in range(m)]
        self.fields = [Stencil(grid) for _ in range(m)]

    def couple(self, a, b, coeff):
        """Add coeff V x_b to the row of field a (coeff > 0 on the left side of '=='), b != a:
        the term that FiPy's coupled equations would otherwise move to the right-hand side."""
        self.local[a][b] += coeff * self.grid.volume
        return self

    def local_blocks(self) -> np.ndarray:
        """The m x m diagonal block of every cell (transport diagonal included), shape (N, m, m)."""
        out = np.empty((self.grid.n, self.m, self.m))
        for a in range(self.m):
            for b in range(self.m):
                out[:, a, b] = self.local[a][b] + (self.fields[a].diag if a == b else 0.0)
        return out

    def rhs(self) -> np.ndarray:
        return np.stack([f.rhs for f in self.fields], axis=1).ravel()

    def matrix(self) -> sp.csr_matrix:
        g, m = self.grid, self.m
        pattern = block_pattern(g, m)
        local = self.local_blocks()
        up = [np.stack([self.fields[f].up[a] for f in range(m)], axis=1).ravel() for a in range(g.dim)]
        down = [np.stack([self.fields[f].down[a] for f in range(m)], axis=1).ravel() for a in range(g.dim)]
        return pattern.matrix(np.concatenate([local.ravel(), *up, *down]))


def block_pattern(grid: Grid, m: int) -> Pattern:
    key = ("block", grid, m)
    if key not in _PATTERNS:
        n = grid.n
        cells = np.arange(n)
        a_idx, b_idx = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        local_rows = (cells[:, None, None] * m + a_idx[None]).ravel()
        local_cols = (cells[:, None, None] * m + b_idx[None]).ravel()
        f = np.arange(m)
        rows, cols = [local_rows], [local_cols]
        for p in grid.plus:
            rows.append((cells[:, None] * m + f).ravel())
            cols.append((p[:, None] * m + f).ravel())
        for p in grid.plus:
            rows.append((p[:, None] * m + f).ravel())
            cols.append((cells[:, None] * m + f).ravel())
        _PATTERNS[key] = Pattern(np.concatenate(rows), np.concatenate(cols), n * m)
    return _PATTERNS[key]


__all__ = ["Stencil", "BlockStencil", "Pattern", "scalar_pattern", "block_pattern"]
