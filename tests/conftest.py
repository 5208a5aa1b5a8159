"""Test configuration, as py-pde does it: floating-point problems raise instead of passing
silently (underflow excepted: tails of the pressure underflow to zero by design), and every
warning is an error unless pyproject.toml names it with the reason."""

import numpy as np

np.seterr(all="raise", under="ignore")


def loglog_slope(x, y):
    """Least-squares slope of log y against log x and its standard error (test helper,
    independent of leidensweep.fit)."""
    lx, ly = np.log(x), np.log(y)
    A = np.vstack([np.ones_like(lx), lx]).T
    coef, res, *_ = np.linalg.lstsq(A, ly, rcond=None)
    dof = max(len(lx) - 2, 1)
    s2 = float(res[0]) / dof if res.size else 0.0
    cov = s2 * np.linalg.inv(A.T @ A)
    return coef[1], float(np.sqrt(cov[1, 1]))
