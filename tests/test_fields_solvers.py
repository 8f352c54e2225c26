"""The linear solvers of the field scenes (cohfipy/fields/solvers.py): cached preconditioners that
are rebuilt only when the operator changed, never alias the caller's matrix, the singular periodic
Poisson equation, and failures that name the equation."""
import numpy as np
import pytest

from cohfipy.errors import RunError
from cohfipy.fields import solvers
from cohfipy.fields.grid import Grid
from cohfipy.fields.operators import Stencil
from cohfipy.params import Box


def poisson(n=32, contrast=1.0):
    g = Grid.of(Box(size=(1, 1, 1), cells=(n, n, 1)), "2d")
    x, y = g.centers
    blob = lambda xx, yy: np.where((xx - 0.5) ** 2 + (yy - 0.5) ** 2 < 0.05, 1.0, 1.0 / contrast)   # noqa: E731
    st = Stencil(g).diffusion([blob(x + 0.5 * g.spacing[0], y), blob(x, y + 0.5 * g.spacing[1])])
    return g, st.matrix()


def test_hierarchy_is_reused_until_the_operator_changes_and_never_aliased():
    g, a = poisson()
    b = np.random.default_rng(0).standard_normal(g.n)
    s = solvers.LinearSolver("pressure correction", "cg-rs", rtol=1e-10, singular=True, rebuild=0.1)
    _, first = s.solve(a, b)
    _, small = s.solve(a * 1.01, b)            # 1 % change: the cached hierarchy still serves
    assert first.rebuilt and not small.rebuilt and s.builds == 1
    a.data *= 3.0                              # the caller rewrites its matrix in place ...
    _, again = s.solve(a, b)                   # ... and the solver sees it (its own copy is intact)
    assert again.rebuilt and s.builds == 2


def test_singular_periodic_poisson_solves_with_the_mean_removed():
    g, a = poisson()
    b = np.random.default_rng(1).standard_normal(g.n)
    x, info = solvers.LinearSolver("pressure correction", "cg-rs", rtol=1e-12, singular=True).solve(a, b)
    assert abs(x.mean()) < 1e-12 * np.abs(x).max()
    np.testing.assert_allclose(a @ x, b - b.mean(), rtol=0, atol=1e-9 * np.abs(b).max())


@pytest.mark.parametrize("method", ["cg-rs", "gmres-sa"])
def test_high_contrast_pressure_equation(method):
    """A dense cluster in a dilute gas: face coefficients differing 1e6-fold. Measured here:
    Ruge-Stueben CG 8 iterations, smoothed aggregation 38 (both to 1e-10), whatever ran before (the
    SA hierarchy used to depend on NumPy's global random state: 31-147 iterations)."""
    g, a = poisson(64, contrast=1e6)
    b = np.random.default_rng(2).standard_normal(g.n)
    x, info = solvers.LinearSolver("pressure correction", method, rtol=1e-10, singular=True).solve(a, b)
    # iteration counts move with round-off (BLAS, SIMD builds) in the aggregation and the Krylov
    # recurrences: < 100 leaves room over the 38 measured, and still fails if the multigrid stops
    # paying off (Jacobi-preconditioned CG needs 272 here)
    assert info.residual < 1e-8 and info.iterations < 100


def test_a_failing_solve_names_its_equation(monkeypatch):
    g, a = poisson(16)
    import scipy.sparse as sp

    g, a = poisson(64)
    monkeypatch.setattr(solvers, "DIRECT_LIMIT", 0)          # no sparse-LU fallback
    s = solvers.LinearSolver("granular energy", "gmres-bj", rtol=1e-14, maxiter=1)
    with pytest.raises(RunError, match="granular energy equation did not converge"):
        s.solve(sp.csr_matrix(a + 1e-6 * sp.eye(g.n)), np.random.default_rng(3).standard_normal(g.n))


def test_krylov_failure_falls_back_to_sparse_lu():
    import scipy.sparse as sp

    g, a = poisson(64)
    s = solvers.LinearSolver("granular energy", "gmres-bj", rtol=1e-14, maxiter=1)
    m = sp.csr_matrix(a + 1e-6 * sp.eye(g.n))
    b = np.random.default_rng(3).standard_normal(g.n)
    x, info = s.solve(m, b)
    # sparse LU's relative residual is bounded by ~eps cond(m) ~ 2e-9 (cond ~ 8e6; measured 6e-12,
    # which depends on the pivoting and BLAS): 1e-8 holds on any build, while keeping the failed
    # one-iteration Krylov answer (the fallback threshold is a residual above 1e-6) still fails
    assert s.fallbacks == 1 and info.residual < 1e-8


@pytest.mark.parametrize("m", [2, 3])
def test_small_inverses_equal_numpy(m):
    rng = np.random.default_rng(m)
    blocks = rng.normal(size=(50, m, m)) + 3 * np.eye(m)
    np.testing.assert_allclose(solvers.small_inverse(blocks), np.linalg.inv(blocks), rtol=1e-12, atol=1e-14)
    blocks[7] = 0.0
    with pytest.raises(np.linalg.LinAlgError):
        solvers.small_inverse(blocks)


def test_banded_lu_equals_sparse_lu_and_refuses_a_singular_matrix():
    """The banded LU (LAPACK gbsv on the reverse-Cuthill-McKee band) solves a periodic 3-phase
    1-D block system as a sparse LU does, and a singular matrix raises LinAlgError (which the
    stepper retries with a smaller step), not a wrong answer."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    rng = np.random.default_rng(5)
    n, m = 40, 3
    blocks = sp.block_diag([rng.normal(size=(m, m)) + 6 * np.eye(m) for _ in range(n)])
    shift = sp.kron(sp.diags([np.ones(n - 1), np.ones(1)], [1, -(n - 1)]), -np.eye(m))   # periodic neighbour
    a = sp.csr_matrix(blocks + shift + shift.T)
    b = rng.normal(size=n * m)
    band = solvers.Banded(a)
    assert band.width < n * m // 4                           # the periodic wrap reordered into a band
    np.testing.assert_allclose(band.solve(a, b, False), spla.spsolve(sp.csc_matrix(a), b), rtol=1e-10, atol=1e-12)
    dense = a.toarray()
    dense[1] = dense[0]                                      # two equal rows
    singular = sp.csr_matrix(dense)
    with pytest.raises(np.linalg.LinAlgError):
        solvers.Banded(singular).solve(singular, b, False)
