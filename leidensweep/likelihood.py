"""The statistics of a least-squares fit, apart from the model: the covariance (J^T J)^-1 by
SVD, standard errors, the correlation matrix and its degeneracy warnings, and the
profile-likelihood interval (Delta chi^2 = 1) of each parameter."""

from __future__ import annotations

import math

import numpy as np

#: Correlation beyond which two parameters are reported as not separately identifiable.
DEGENERATE_RHO = 0.99


def correlation(fit, cov):
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    return {a: {b: float(rho[i, j]) for j, b in enumerate(fit)} for i, a in enumerate(fit)}, rho


def degeneracy_warnings(fit, rho, params) -> list[str]:
    out = []
    for i in range(len(fit)):
        for j in range(i + 1, len(fit)):
            r_ij = rho[i, j]
            if not np.isfinite(r_ij) or abs(r_ij) > DEGENERATE_RHO:
                unbounded = (not np.isfinite(r_ij) or abs(r_ij) > 0.999
                             or any(params[fit[i]].interval_open) or any(params[fit[j]].interval_open))
                inflation = 1.0 / math.sqrt(max(1.0 - r_ij**2, 1e-300)) if np.isfinite(r_ij) else math.inf
                head = "are not separately identifiable from" if unbounded else "are nearly degenerate in"
                out.append(f"{fit[i]} and {fit[j]} {head} these data (correlation {r_ij:+.4f}: each error is"
                           f" {inflation:.3g}x what it would be with the other fixed); mainly a combination"
                           " of them is measured: add neck heights, whole profiles or a wider spread of"
                           " radii, or fix one")
    return out


def cov(J):
    """(J^T J)^-1 by SVD; a direction the data do not constrain gets an infinite variance."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    inv = np.where(s > s[0] * 1e-12, 1.0 / np.where(s > 0, s, 1.0) ** 2, np.inf) if s.size else s
    with np.errstate(invalid="ignore"):
        return (Vt.T * inv) @ Vt if np.all(np.isfinite(inv)) else np.full((J.shape[1],) * 2, np.inf)


def stderr(J):
    return np.sqrt(np.diag(cov(J)))


def profile_interval(resid, u_hat, j, se, chi2_min, lo, hi):
    """The Delta chi^2 = 1 interval of parameter j, minimising over the others at each value."""
    from scipy.optimize import brentq, least_squares  # scipy.optimize only when fitting

    others = np.arange(u_hat.size) != j
    warm = {-1: u_hat[others].copy(), 1: u_hat[others].copy()}

    def prof(t, d):
        uf = u_hat.copy()
        uf[j] = t
        if not others.any():
            r = resid(uf)
            return float(r @ r) - chi2_min - 1.0
        # from the last profile point and from the estimate: a warm start alone can stall where
        # the other parameter's effect is stationary (nu = 0 in E / (1 - nu^2))
        best = None
        for x0 in (warm[d], u_hat[others]):
            res = least_squares(lambda v: resid(v, others, uf), x0, bounds=(lo[others], hi[others]),
                                x_scale="jac", diff_step=1e-6, xtol=1e-10, ftol=1e-10)
            if best is None or res.cost < best.cost:
                best = res
            if np.array_equal(warm[d], u_hat[others]):
                break
        warm[d] = best.x
        return float(best.fun @ best.fun) - chi2_min - 1.0

    ends, opened = [], []
    for d in (-1, 1):
        step = se if np.isfinite(se) and se > 0 else 0.1
        step = min(max(step, 1e-6), 1.0)
        a, fa = u_hat[j], -1.0
        bound = lo[j] if d < 0 else hi[j]
        end, op = bound, True
        for _ in range(40):
            b = a + d * step
            if (b - bound) * d >= 0:
                b = bound
            fb = prof(b, d)
            if fb >= 0:
                known = {a: fa, b: fb}  # the inner minimum is warm-started: reuse the bracket's values

                def g(t):
                    return known[t] if t in known else prof(t, d)

                tol = 1e-4 * min(max(se, 1e-6), 1.0) if np.isfinite(se) else 1e-4
                end, op = brentq(g, min(a, b), max(a, b), xtol=tol), False
                break
            if b == bound:
                break
            a, fa, step = b, fb, step * 2.0
        ends.append(end)
        opened.append(op)
    return (ends[0], ends[1]), (opened[0], opened[1])
