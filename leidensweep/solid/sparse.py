"""The sparse LU of the sphere's matrices (its stiffness, shifted stiffness and the neo-Hookean
tangent): the one place that decides how they are factorised.

These matrices have a symmetric pattern (the neo-Hookean follower load makes the values only
slightly unsymmetric) and, in the mixed form, a zero solid-pressure block. SuperLU's default,
a column ordering of A^T A (COLAMD) with partial pivoting, ignores the symmetric pattern. An
ordering of A + A^T (minimum degree) with diagonal pivots (SymmetricMode, pivot threshold 0)
keeps it. On the neo-Hookean sphere's tangent (fast preset, 21,376 free dofs) L + U then hold
3.2 M entries instead of 8.9 M, factorising takes 0.27x the time and solving half; on the
linear sphere's stiffness 3.4 M instead of 9.1 M (docs/benchmarks_lu.md). Any pivot threshold
above 0 lets the row pivoting undo the ordering (on a 31,580-dof tangent: 57 M entries at
1e-3, against 5.0 M at 0 and 15.8 M with COLAMD). With threshold 0 SuperLU takes the diagonal unless it is
exactly zero, so a small pivot is not caught by the factorisation itself: every factorisation
is checked by its normwise backward error on a random right-hand side, and is redone the
default way (:data:`FALLBACK`) when that exceeds :data:`BACKWARD_TOL`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: The ordering of A + A^T with diagonal pivots (see the module docstring).
SYMMETRIC = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
#: SuperLU's default: COLAMD with partial pivoting.
FALLBACK: dict = {}
#: Right-hand sides per SuperLU solve: its supernodal solve slows per column past ~24 of them
#: (the blocks fall out of cache).  165 columns on a 29,055-dof neo-Hookean tangent, medians of
#: 7, one core: 0.45 s in 16s, 0.51 s in 32s, 0.75 s at once.
SOLVE_BATCH = 16
#: Largest normwise backward error |A x - b| / (|A| |x| + |b|) (infinity norms) of a solve with
#: the diagonal-pivot factorisation; a stable one is at a few 1e-16 times its growth.
BACKWARD_TOL = 1e-10


def backward_error(A: sp.spmatrix, lu, rng: np.random.Generator | None = None) -> float:
    """The normwise backward error of lu.solve on a random right-hand side (infinity norms)."""
    b = (rng or np.random.default_rng(0)).standard_normal(A.shape[0])
    x = lu.solve(b)
    if not np.all(np.isfinite(x)):
        return np.inf
    norm_a = float(abs(A).sum(axis=1).max())
    return float(np.max(np.abs(A @ x - b)) / (norm_a * np.max(np.abs(x)) + np.max(np.abs(b))))


def lu(A: sp.spmatrix):
    """SuperLU factorisation of the square sparse A: diagonal pivots on an ordering of A + A^T,
    or COLAMD with partial pivoting where that one's backward error is above BACKWARD_TOL (or it
    failed).  Raises RuntimeError (scipy's) when A is singular for both.  A :class:`RankOne`
    is factorised as its sparse part, the term added in the solves."""
    if isinstance(A, RankOne):
        return _ShermanMorrison(lu(A.A), A.u, A.v)
    A = sp.csc_matrix(A)
    try:
        f = spla.splu(A, **SYMMETRIC)
        if backward_error(A, f) <= BACKWARD_TOL:
            return f
    except RuntimeError:
        pass
    return spla.splu(A, **FALLBACK)


class RankOne:
    """A + u v^T: a sparse matrix and a dense rank-one term kept apart, so that its LU is as
    sparse as A's and the term enters by Sherman-Morrison (:func:`lu`).  The neo-Hookean
    sphere's film load, balanced to the weight, has such a tangent: added to A, the term is a
    dense block on the surface dofs and fills the LU (Fig 2b's neo-Hookean points at l_H/R
    0.31-0.49 then took 1.3-1.5x as long, docs/neohookean.md)."""

    def __init__(self, A, u: np.ndarray, v: np.ndarray):
        self.A, self.u, self.v = sp.csr_matrix(A), np.asarray(u, float), np.asarray(v, float)

    @property
    def shape(self):
        return self.A.shape

    def __matmul__(self, x):
        return self.A @ x + np.multiply.outer(self.u, self.v @ x)

    def toarray(self) -> np.ndarray:
        return self.A.toarray() + np.outer(self.u, self.v)


def block(A, rows, cols):
    """A[rows][:, cols] of a sparse matrix or a :class:`RankOne`."""
    if isinstance(A, RankOne):
        return RankOne(A.A[rows][:, cols], A.u[rows], A.v[cols])
    return A[rows][:, cols]


def minus(K, t: float, D):
    """K - t D, D sparse or a :class:`RankOne` (then so is the result)."""
    if isinstance(D, RankOne):
        return RankOne(K - t * D.A, -t * D.u, D.v)
    return (K - t * D).tocsr()


class _ShermanMorrison:
    """Solves with A + u v^T from A's factorisation: x = y - z (v . y) / (1 + v . z), y = A^-1 b,
    z = A^-1 u."""

    def __init__(self, f, u, v):
        self.f, self.v = f, v
        self.z = f.solve(u)
        self.d = 1.0 + float(v @ self.z)
        if not (np.isfinite(self.d) and abs(self.d) > 1e-12 * (1.0 + abs(float(v @ self.z)))):
            raise RuntimeError("the rank-one update makes the matrix singular")

    def solve(self, b):
        y, c = self.parts(b)
        return y - np.multiply.outer(self.z, c)

    def parts(self, b):
        """(y, c) with the solution x = y - z c^T, kept apart: for many right-hand sides the
        dense rank-one product is as large as the solutions, and a caller that needs a few rows
        of x, or x times a vector, forms only those."""
        y = solve_columns(self.f, b)
        return y, (self.v @ y) / self.d


def solve_columns(f, b: np.ndarray, check=None) -> np.ndarray:
    """f.solve of the columns of b (a vector: one solve) in batches of SOLVE_BATCH, check()
    called before each batch (a wall-time cap)."""
    if b.ndim == 1:
        return f.solve(b)
    out = np.empty(b.shape)
    for j in range(0, b.shape[1], SOLVE_BATCH):
        if check is not None:
            check()
        out[:, j:j + SOLVE_BATCH] = f.solve(np.ascontiguousarray(b[:, j:j + SOLVE_BATCH]))
    return out


def solve_parts(f, b) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(y, z, c) with f's solution of the columns of b as y - z c^T (z, c None where f has no
    rank-one term)."""
    if isinstance(f, _ShermanMorrison):
        y, c = f.parts(b)
        return y, f.z, c
    return solve_columns(f, b), None, None
