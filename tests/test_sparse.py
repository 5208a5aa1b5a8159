"""The sphere's sparse LU (leidensweep.solid.sparse): the ordering of A + A^T with diagonal
pivots where it is stable, the default where it is not."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from leidensweep.coupling.condensed import FemProblem, FemSpec
from leidensweep.solid import sparse


def _stiffness(rho_c=0.1, spec=FemSpec(n_contact=3.0, n_neck=2.0)):
    el = FemProblem(1e-3, rho_c, 0.5, spec, None).el
    free = np.setdiff1d(np.arange(el.n), el.fixed)
    return el.K[free][:, free].tocsc()


def test_the_mixed_stiffness_is_factorised_with_less_fill_and_solves_as_the_default():
    """The Taylor-Hood stiffness (a zero solid-pressure block at nu = 0.5): diagonal pivots on
    A + A^T fill L + U less than COLAMD, and give the same solution to round-off."""
    A = _stiffness()
    f, ref = sparse.lu(A), spla.splu(A)
    assert f.L.nnz + f.U.nnz < 0.6 * (ref.L.nnz + ref.U.nnz)
    assert sparse.backward_error(A, f) < 1e-14
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    x, x_ref = f.solve(b), ref.solve(b)
    assert np.max(np.abs(x - x_ref)) < 1e-8 * np.max(np.abs(x_ref))


def test_a_tiny_diagonal_pivot_falls_back_to_partial_pivoting():
    """[[1e-14, 1], [1, 1]] on its diagonal grows by 1e14: the check sees it and the result is
    the partially pivoted factorisation, accurate to round-off."""
    A = sp.csc_matrix(np.array([[1e-14, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 3.0]]))
    diag = spla.splu(A, **sparse.SYMMETRIC)
    assert sparse.backward_error(A, diag) > sparse.BACKWARD_TOL
    f = sparse.lu(A)
    assert sparse.backward_error(A, f) < 1e-15
    b = np.array([1.0, 2.0, 3.0])
    assert np.allclose(A @ f.solve(b), b, rtol=0, atol=1e-14)


def test_a_singular_matrix_is_refused():
    with pytest.raises(RuntimeError):
        sparse.lu(sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 4.0]])))


def test_a_rank_one_update_solves_the_dense_matrix_without_filling_the_lu():
    """A + u v^T (the balanced film load's tangent): its factorisation solves the dense matrix
    to round-off (normwise backward error) for a block of right-hand sides, holds no more L + U
    entries than A's, and block / minus agree with the dense matrix's slices and difference;
    an update that makes the matrix singular is refused.  (A coarse sphere: the dense
    reference of ~3,000 dofs, not the 8,500 of the fill test.)"""
    A = _stiffness(0.5, FemSpec(n_contact=0.5, n_neck=0.5))
    rng = np.random.default_rng(3)
    n = A.shape[0]
    u, v = rng.standard_normal(n), rng.standard_normal(n) * 1e-2
    M = sparse.RankOne(A, u, v)
    dense = A.toarray() + np.outer(u, v)
    f = sparse.lu(M)
    assert f.f.L.nnz + f.f.U.nnz == sparse.lu(A).L.nnz + sparse.lu(A).U.nnz
    b = rng.standard_normal((n, 3))
    x = f.solve(b)
    norm = np.abs(dense).sum(axis=1).max()     # normwise backward error, infinity norms
    assert np.max(np.abs(dense @ x - b)) < 1e-13 * (norm * np.max(np.abs(x)) + np.max(np.abs(b)))
    y = rng.standard_normal(n)
    assert np.allclose(M @ y, dense @ y, rtol=0, atol=1e-12 * np.max(np.abs(dense @ y)))
    rows, cols = np.arange(0, n, 3), np.arange(1, n, 2)
    assert np.array_equal(sparse.block(M, rows, cols).toarray(), dense[rows][:, cols])
    K = sp.identity(n, format="csr")
    D = sparse.minus(K, 0.5, M)
    assert np.allclose(D.toarray(), K.toarray() - 0.5 * dense, rtol=0, atol=1e-14 * np.max(np.abs(dense)))
    # A + u v^T singular: u = -A w, v = w / (w . w) sends w to zero
    w = rng.standard_normal(n)
    with pytest.raises(RuntimeError):
        sparse.lu(sparse.RankOne(A, -(A @ w), w / (w @ w)))
