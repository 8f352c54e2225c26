"""Linear solvers for the field balances: Krylov methods with pyamg or block-Jacobi preconditioners.

Never FiPy's default direct solver beyond 1-D (docs/fields.md: a minute and gigabytes on the paper's 3-D
grid). Each equation has its own :class:`LinearSolver`, which keeps its preconditioner (a pyamg
hierarchy or block inverses) and rebuilds it only when the operator has changed by more than
``rebuild`` in relative Frobenius norm; the cached hierarchy keeps its own copy of the matrix
(nothing here aliases a matrix the caller rewrites). A solve that does not reach its tolerance
raises :class:`~cohfipy.errors.RunError` naming the equation (FiPy only warns).

Methods (``numerics.solvers``):
* ``"cg-rs"``: conjugate gradients preconditioned by Ruge-Stueben AMG (the periodic pressure
  Poisson equation, singular: its right side is projected on the range and the mean of the
  solution removed; smoothed aggregation failed on its high-contrast coefficients, docs/fields.md);
* ``"gmres-sa"``: GMRES preconditioned by pyamg smoothed aggregation;
* ``"gmres-bj"``: GMRES preconditioned by the inverses of each cell's local block (coupled phases
  or species, where drag and reactions couple the unknowns of one cell far more strongly than
  transport couples neighbouring cells);
* ``"direct"``: scipy's sparse LU (tests);
* ``"banded"``: the matrix reordered by reverse Cuthill-McKee (once per sparsity pattern) and
  solved as a band by LAPACK's banded LU, exact in one pass. A periodic column folds into a band
  of 2 cells: 0.2-0.4 ms a solve on the paper's 112 cells, 3-4x below GMRES's per-call overhead;
* ``"auto"`` (the default): ``banded`` where the band is at most BANDED_LIMIT wide (1-D columns),
  else ``cg-rs`` for the pressure and ``gmres-bj`` for transport.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import get_lapack_funcs

from ..errors import RunError
from ..params import SOLVER_METHODS as METHODS

#: up to this many unknowns a failed Krylov solve falls back to a sparse LU (2-D grids: always)
DIRECT_LIMIT = 200_000
#: "auto" takes the banded LU up to this lower (= upper) bandwidth after reordering: measured here,
#: a 1-D column's 3-phase block (bandwidth 6) 0.37 ms against GMRES's 1.2 ms; the 2-D 13 x 56 plane
#: (26 for a scalar, 78 for 3 phases) 3.7 ms and 390 ms, far above the Krylov solvers
BANDED_LIMIT = 16
#: a linear solve inside a sweep leaves at most this fraction of the residual scale it is given
#: (the caller passes the matching absolute tolerance)
FORCING = 0.01
#: the residual scale of the linear solves [-]: numerics.sweep_tolerance, but never above this.
#: A Krylov solve's leftover residual is noise in every direction, not a lag of the iteration, and
#: a seeded 2-D mode at 1e-4 of n_1 grew 25 % too fast with solves left at 0.01 x 1e-4 (its growth
#: is right with sweeps to 1e-4 and solves to 0.01 x 1e-6: tests/test_stability_fields.py)
LINEAR_SCALE = 1e-6
#: a linear solve inside a sweep need not cut the residual of the current iterate by more than
#: this factor (the inexact-Newton forcing term of Eisenstat and Walker, held constant): in the
#: first sweeps of a step, whose residuals are ~1e-2 of the equation, a solve to FORCING x
#: LINEAR_SCALE only refines what the next sweep's new coefficients change anyway. Near
#: convergence the residual is small and FORCING x LINEAR_SCALE binds again (``sweep_atol``)
CONTRACTION = 0.01


def sweep_atol(tolerance: float, scale: float, residual: float) -> float:
    """The absolute tolerance [units of the equation's right side] of a linear solve inside a
    sweep: the larger of FORCING x ``tolerance`` x ``scale`` (the equation's size, in the measure
    the sweep judges) and CONTRACTION x ``residual`` (|b - A x0| of the current iterate)."""
    return max(FORCING * tolerance * scale, CONTRACTION * residual)


@dataclass
class SolveInfo:
    iterations: int = 0
    residual: float = 0.0      # final relative residual |b - A x| / |b|
    seconds: float = 0.0
    rebuilt: bool = False


def small_inverse(blocks: np.ndarray) -> np.ndarray:
    """Inverses of many 2 x 2 or 3 x 3 matrices (shape (N, m, m)) by their cofactors, vectorised:
    ~20x faster than np.linalg.inv on this shape; other sizes fall back to it. A singular block
    raises np.linalg.LinAlgError, as np.linalg.inv does."""
    m = blocks.shape[-1]
    a = blocks
    if m == 2:
        det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
        adj = np.stack([np.stack([a[:, 1, 1], -a[:, 0, 1]], -1), np.stack([-a[:, 1, 0], a[:, 0, 0]], -1)], 1)
    elif m == 3:
        c00 = a[:, 1, 1] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 1]
        c01 = a[:, 1, 2] * a[:, 2, 0] - a[:, 1, 0] * a[:, 2, 2]
        c02 = a[:, 1, 0] * a[:, 2, 1] - a[:, 1, 1] * a[:, 2, 0]
        det = a[:, 0, 0] * c00 + a[:, 0, 1] * c01 + a[:, 0, 2] * c02
        adj = np.empty_like(a)
        adj[:, 0, 0], adj[:, 1, 0], adj[:, 2, 0] = c00, c01, c02
        adj[:, 0, 1] = a[:, 0, 2] * a[:, 2, 1] - a[:, 0, 1] * a[:, 2, 2]
        adj[:, 0, 2] = a[:, 0, 1] * a[:, 1, 2] - a[:, 0, 2] * a[:, 1, 1]
        adj[:, 1, 1] = a[:, 0, 0] * a[:, 2, 2] - a[:, 0, 2] * a[:, 2, 0]
        adj[:, 1, 2] = a[:, 0, 2] * a[:, 1, 0] - a[:, 0, 0] * a[:, 1, 2]
        adj[:, 2, 1] = a[:, 0, 1] * a[:, 2, 0] - a[:, 0, 0] * a[:, 2, 1]
        adj[:, 2, 2] = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    else:
        return np.linalg.inv(a)
    if not np.all(np.isfinite(det)) or np.any(det == 0.0):
        raise np.linalg.LinAlgError("Singular matrix")
    return adj / det[:, None, None]


def _direct(a, b, singular):
    """x with A x = b by a sparse LU. ``singular``: the periodic Poisson matrix, whose rows sum to
    zero: its first equation (implied by the others for a right side of zero mean) is replaced by
    x_0 = 0, which makes the matrix regular, and the mean of x is removed."""
    if singular:
        a = a.tolil(copy=True)
        a.rows[0], a.data[0] = [0], [1.0]
        b = b.copy()
        b[0] = 0.0
    x = spla.splu(sp.csc_matrix(a)).solve(b)
    return x - x.mean() if singular else x


_gbsv = get_lapack_funcs("gbsv", (np.zeros(1),))


class Banded:
    """A sparsity pattern reordered to a band (reverse Cuthill-McKee) and where each stored entry
    of a CSR matrix of that pattern lands in LAPACK's banded storage."""

    def __init__(self, a: sp.csr_matrix):
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        self.indptr, self.indices = a.indptr.copy(), a.indices.copy()
        self.pattern = (a.indices, a.indptr)
        # on the structure alone (an entry that is zero now, a reaction at t = 0, is still an entry),
        # made symmetric
        ones = sp.csr_matrix((np.ones(a.nnz), a.indices, a.indptr), shape=a.shape)
        perm = np.asarray(reverse_cuthill_mckee((ones + ones.T).tocsr(), symmetric_mode=True), dtype=np.int64)
        rank = np.empty_like(perm)
        rank[perm] = np.arange(perm.size)
        rows = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
        i, j = rank[rows], rank[a.indices]
        self.lower, self.upper = int(max(np.max(i - j), 0)), int(max(np.max(j - i), 0))
        self.perm, self.slot = perm, (self.upper + i - j, j)
        self.first_row = slice(int(a.indptr[0]), int(a.indptr[1]))

    def fits(self, a) -> bool:
        if a.indices is self.pattern[0] and a.indptr is self.pattern[1]:   # operators.Pattern's shared arrays
            return True
        return np.array_equal(a.indptr, self.indptr) and np.array_equal(a.indices, self.indices)

    @property
    def width(self) -> int:
        return max(self.lower, self.upper)

    def solve(self, a: sp.csr_matrix, b: np.ndarray, singular: bool) -> np.ndarray:
        """x with A x = b (``singular``: as :func:`_direct`, the first equation replaced by x_0 = 0
        and the mean removed)."""
        data, b = a.data, b
        if singular:
            data = data.copy()
            data[self.first_row] = np.where(a.indices[self.first_row] == 0, 1.0, 0.0)
            b = b.copy()
            b[0] = 0.0
        # LAPACK's gbsv directly: scipy's solve_banded around it cost ~0.1 ms of checks per call,
        # a tenth of a 1-D sweep's four solves. Its storage has kl extra rows for the LU's fill-in
        band = np.zeros((2 * self.lower + self.upper + 1, a.shape[0]))
        band[self.slot[0] + self.lower, self.slot[1]] = data
        _, _, y, info = _gbsv(self.lower, self.upper, band, b[self.perm], overwrite_ab=True, overwrite_b=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular banded matrix (LAPACK gbsv info {info})")
        x = np.empty_like(b)
        x[self.perm] = y
        return x - x.mean() if singular else x


class LinearSolver:
    """One equation's solver (``name`` appears in every error and log line)."""

    def __init__(self, name: str, method: str, *, rtol=1e-10, maxiter=200, rebuild=0.1, singular=False):
        if method not in METHODS:
            raise ValueError(f"unknown solver method {method!r}")
        self.name, self.requested, self.rtol, self.maxiter = name, method, rtol, maxiter
        #: the method that runs ("auto" settles on the first matrix)
        self.method = None if method == "auto" else method
        self._band = None
        self.rebuild, self.singular = rebuild, singular
        self._reference = None       # our own copy of the matrix the preconditioner was built from
        self._preconditioner = None
        self.builds = 0
        self.fallbacks = 0   # solves the Krylov method failed and a sparse LU answered
        self.solves = 0
        self.total_iterations = 0

    def _settle(self, a):
        """The banded LU's reordering of this matrix's pattern; under "auto", the method itself."""
        band = Banded(a)
        if self.requested == "auto":
            if band.width <= BANDED_LIMIT:
                self.method = "banded"
            else:
                self.method = "cg-rs" if self.singular else "gmres-bj"
                return
        self._band = band
        self.builds += 1

    # ------------------------------------------------------------------ preconditioners
    def _needs_rebuild(self, a: sp.csr_matrix) -> bool:
        ref = self._reference
        if ref is None or ref.shape != a.shape or ref.nnz != a.nnz or not np.array_equal(ref.indices, a.indices):
            return True
        change = np.linalg.norm(a.data - ref.data) / max(np.linalg.norm(ref.data), 1e-300)
        return change > self.rebuild

    def _build(self, a, blocks):
        import pyamg

        if self.method == "cg-rs":
            ml = pyamg.ruge_stuben_solver(a.copy(), max_coarse=50)
            return ml.aspreconditioner(cycle="V")
        if self.method == "gmres-sa":
            # "local" weighting of the prolongation smoother: the default estimates a spectral radius
            # from NumPy's global random state, so the hierarchy (and a high-contrast solve's
            # iteration count, measured 31-147) depended on what ran before; this one is deterministic
            ml = pyamg.smoothed_aggregation_solver(a.copy(), max_coarse=50, smooth=("jacobi", {"weighting": "local"}))
            return ml.aspreconditioner(cycle="V")
        if self.method == "gmres-bj":
            if blocks is None:   # scalar equation: the diagonal
                inv = 1.0 / a.diagonal()
                return spla.LinearOperator(a.shape, matvec=lambda r: inv * r, dtype=float)
            # the block inverses as a block-diagonal BSR matrix: its C matvec takes 0.64 ms on the 3-D
            # box's 70 000 3 x 3 blocks, einsum 1.5 ms
            n = blocks.shape[0]
            return sp.bsr_matrix((small_inverse(blocks), np.arange(n), np.arange(n + 1)), shape=a.shape)
        raise AssertionError(f"no preconditioner for {self.method}")   # direct solves factor per call

    def _krylov(self, a, b, x0, atol):
        count = [0]

        def callback(_):
            count[0] += 1

        x0 = None if x0 is None else np.asarray(x0, dtype=float)
        if self.method == "cg-rs":
            x, _ = spla.cg(a, b, x0=x0, rtol=self.rtol, atol=atol, maxiter=self.maxiter,
                           M=self._preconditioner, callback=callback)
        else:
            x, _ = spla.gmres(a, b, x0=x0, rtol=self.rtol, atol=atol, restart=30, maxiter=max(1, self.maxiter // 30),
                              M=self._preconditioner, callback=callback, callback_type="pr_norm")
        return x, count[0]

    # ------------------------------------------------------------------ solve
    def solve(self, a: sp.csr_matrix, b: np.ndarray, x0=None, *, blocks=None, where="", atol=0.0) -> tuple:
        """Solve A x = b to |b - A x| <= max(rtol |b|, ``atol``); ``blocks``: (N, m, m) local blocks
        for ``gmres-bj``. ``atol`` (in the units of b) is what the sweep that asks needs: a sweep
        judges its residuals against numerics.sweep_tolerance, so a linear solve far more exact
        than that only costs iterations (an inexact-Newton forcing term). Returns (x, info)."""
        start = time.perf_counter()
        info = SolveInfo()
        if self.method is None or (self.method == "banded" and (self._band is None or not self._band.fits(a))):
            self._settle(a)
        if self.singular:
            b = b - b.mean()   # periodic Poisson: the right side must be orthogonal to constants
        norm_b = float(np.linalg.norm(b))
        if norm_b == 0.0:
            return np.zeros_like(b), info
        if self.method == "direct":   # a fresh factorisation of this very matrix: exact, never stale
            x = _direct(a, b, self.singular)
            self.builds += 1
            info.iterations, info.rebuilt = 1, True
        elif self.method == "banded":
            x = self._band.solve(a, b, self.singular)
            info.iterations = 1
        else:
            # block inverses are cheap and exact for this operator: always fresh; a hierarchy only
            # when the operator has drifted
            if (self.method == "gmres-bj" and blocks is not None) or self._needs_rebuild(a):
                self._preconditioner = self._build(a, blocks)
                self._reference = a.copy()
                self.builds += 1
                info.rebuilt = True
            x, info.iterations = self._krylov(a, b, x0, atol)
        if self.singular:
            x = x - x.mean()
        info.residual = float(np.linalg.norm(b - a @ x) / norm_b)
        info.seconds = time.perf_counter() - start
        self.solves += 1
        self.total_iterations += info.iterations
        # accepted: within 1000 x the tolerance asked for (relative, at most 1e-6, or absolute)
        accept = max(1e3 * self.rtol, 1e-6, 10.0 * atol / norm_b)
        if (not np.all(np.isfinite(x)) or info.residual > accept) and a.shape[0] <= DIRECT_LIMIT:
            # a Krylov method can stagnate at a tolerance near round-off (its basis then built from
            # noise): fall back to a sparse LU for this one solve, and count it
            x = _direct(a, b, self.singular)
            info.residual = float(np.linalg.norm(b - a @ x) / norm_b)
            self.fallbacks += 1
        if not np.all(np.isfinite(x)) or info.residual > accept:
            raise RunError(f"the {self.name} equation did not converge{where}: relative residual "
                           f"{info.residual:.3g} after {info.iterations} {self.method} iterations")
        return x, info


__all__ = ["LinearSolver", "Banded", "SolveInfo", "METHODS", "FORCING", "LINEAR_SCALE", "CONTRACTION", "BANDED_LIMIT",
           "small_inverse", "sweep_atol"]
