"""The static Newton of the finite-strain body: equilibrium internal(X) = load (+ a follower
load) with prescribed dofs, by load continuation in equal increments, a step halved when its
Newton fails, and modified Newton on a kept factorisation.

The kept factorisation (:class:`KeptFactor`) is reused across iterations, load steps and
calls while it contracts the residual by REFACTOR_RATIO per iteration, and only for the same
key: the constrained dofs, the shift of the matrix (K + shift M) and whether a follower load's
stiffness is in it.  A matrix of another key is always factorised afresh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sparse import block
from .sparse import lu as sparse_lu

#: Newton refactorises the tangent when a step with the kept factorisation reduced the
#: residual by less than this factor (modified Newton otherwise).
REFACTOR_RATIO = 0.2
#: Step halvings of one Newton iteration when it inverts an element (ln J undefined).
MAX_BACKTRACKS = 12


@dataclass
class NewtonReport:
    converged: bool
    iterations: int            # Newton iterations over all load steps
    residual: float            # final residual norm, relative to the load's
    steps: int                 # load steps taken
    message: str = ""


class KeptFactor:
    """A factorisation of a free tangent and the key it was made under (see module docstring)."""

    def __init__(self):
        self.lu, self.key = None, None
        self.made = 0   # factorisations made so far (a caller tells whether one was made since)

    def usable(self, key) -> bool:
        return self.lu is not None and self.key == key

    def make(self, K, free, key) -> None:
        self.lu, self.key = sparse_lu(block(K, free, free)), key
        self.made += 1

    @staticmethod
    def key_of(fixed, follower: bool, shift: float = 0.0) -> tuple:
        """The key of a factorisation: constrained dofs, shift, follower stiffness in it."""
        return (np.asarray(fixed, int).tobytes(), float(shift), bool(follower))

    def forget(self) -> None:
        """Drop the kept factorisation (it was made on the way to a failed step)."""
        self.lu, self.key = None, None

    def adopt(self, lu, fixed, follower: bool) -> None:
        """Keep a factorisation made elsewhere of the same free tangent (the coupling's, at the
        state the next Newton starts from)."""
        self.lu, self.key = lu, self.key_of(fixed, follower)


@dataclass
class _Problem:
    """One equilibrium problem: the body's equations with its loads and constraints."""

    body: object
    load: np.ndarray
    fixed: np.ndarray
    free: np.ndarray
    follower: object
    scale: float
    tol: float
    max_iter: int
    key: tuple

    def equations(self, Y, t, tangent):
        return self.body.equations(Y, t * self.load, tangent, self.follower, t)


def _load_step(pb: _Problem, X, t, step_fixed, res):
    """Newton at load fraction t from X; returns (converged, state, iterations, residual)."""
    fixed, free, kept = pb.fixed, pb.free, pb.body.kept
    Y = X.copy()
    k, prev, dY, backtracks, res_prev = 0, None, None, 0, np.inf
    while k < pb.max_iter:
        R, _ = pb.equations(Y, t, False)
        if not np.isfinite(R[free]).all():
            # the step inverted an element (J <= 0: ln J undefined): halve it
            if prev is None or backtracks >= MAX_BACKTRACKS:
                break
            backtracks += 1
            dY = 0.5 * dY
            Y = prev.copy()
            Y[free] += dY
            continue
        K = None
        if k == 0 and np.any(step_fixed != 0):
            # the prescribed increment enters through the tangent (a predictor): imposed on
            # the boundary alone it would invert the elements next to it
            K = pb.equations(Y, t, True)[1]
            R = R + block(K, slice(None), fixed) @ step_fixed
        # relative to the load, or to the reactions where the loading is a prescribed
        # displacement (no load at all)
        res = np.linalg.norm(R[free]) / max(pb.scale, np.linalg.norm(R[fixed]))
        if k > 0 and res < pb.tol:
            return True, Y, k, res
        # modified Newton: the kept factorisation while it contracts the residual by
        # REFACTOR_RATIO per step; a factorisation costs ~50 of its solves
        if K is not None or not kept.usable(pb.key) or res > REFACTOR_RATIO * res_prev:
            if K is None:
                K = pb.equations(Y, t, True)[1]
            try:
                kept.make(K, free, pb.key)
            except RuntimeError:
                break
        res_prev = res
        dY = kept.lu.solve(-R[free])
        if not np.all(np.isfinite(dY)):
            break
        if k == 0:
            Y[fixed] += step_fixed
        prev, backtracks = Y.copy(), 0
        Y[free] += dY
        k += 1
    return False, Y, k, res


def equilibrium(body, load: np.ndarray, fixed: np.ndarray, values: np.ndarray | None = None,
                X0: np.ndarray | None = None, steps: int = 1, tol: float = 1e-10, max_iter: int = 25,
                max_halvings: int = 6, follower=None) -> tuple[np.ndarray, NewtonReport]:
    """Equilibrium body.internal(X) = load with X[fixed] = values, by Newton with load (and
    prescribed-displacement) continuation in `steps` equal increments; a step whose Newton
    fails is halved, at most max_halvings times.  tol: residual norm relative to the load's,
    or the reactions' when there is no load (a prescribed displacement).  follower: a
    configuration-dependent load, follower(X, tangent) -> (F, dF/dX or None), scaled with
    the continuation like `load`."""
    fixed = np.asarray(fixed, int)
    values = np.zeros(fixed.size) if values is None else np.asarray(values, float)
    free = np.setdiff1d(np.arange(body.n), fixed)
    X = np.zeros(body.n) if X0 is None else np.array(X0, float)
    start = X[fixed].copy()
    scale = np.linalg.norm(load[free])
    if follower is not None:
        scale = np.hypot(scale, np.linalg.norm(follower(X, False)[0][free]))
    pb = _Problem(body, load, fixed, free, follower, max(scale, 1e-300), tol, max_iter,
                  KeptFactor.key_of(fixed, follower is not None))
    its, done, s, ds, halvings, res = 0, 0.0, 0, 1.0 / steps, 0, np.inf
    while done < 1.0 - 1e-12:
        t = min(1.0, done + ds)
        ok, Y, k, res = _load_step(pb, X, t, start + t * (values - start) - X[fixed], res)
        its += k
        if ok:
            X, done, s = Y, t, s + 1
            continue
        # the kept factorisation was made on the way to the failure, at a state the retry does
        # not start from: reused, its first step from the retry's start is as wrong, and every
        # halving failed the same way (l_H/R 0.975 on the fast mesh: down to load fraction 0.016)
        body.kept.forget()
        halvings += 1
        if halvings > max_halvings:
            return X, NewtonReport(False, its, float(res), s, f"Newton failed at load fraction {t:.3g}")
        ds *= 0.5
    return X, NewtonReport(True, its, float(res), s)
