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
    failed).  Raises RuntimeError (scipy's) when A is singular for both."""
    A = sp.csc_matrix(A)
    try:
        f = spla.splu(A, **SYMMETRIC)
        if backward_error(A, f) <= BACKWARD_TOL:
            return f
    except RuntimeError:
        pass
    return spla.splu(A, **FALLBACK)
