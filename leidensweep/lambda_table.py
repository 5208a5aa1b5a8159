"""The half-space ladder's heights and profiles tabulated in lambda, for fits: every rung
depends on lambda alone in Hertzian units, so h~(0), min h~ and h~(r~) are solved once per
fit on a fixed lambda grid (PER_DECADE nodes per decade, with continuation, extended on
demand) and interpolated by local cubic Hermite polynomials in ln lambda: a node, once
solved, never changes, so neither does a fit's objective."""

from __future__ import annotations

import math

import numpy as np

from .api import solve
from .cache import Cache
from .scales import LAM_MAX, LAM_MIN
from .scene import Scene

#: The fixed grid of reduced radii on which profiles are tabulated: dense around the neck.
#: (disjoint pieces: knots a rounding error apart would make the spline through them wild)
R_GRID = np.r_[np.linspace(0, 0.8, 161)[:-1], np.linspace(0.8, 1.2, 801), np.linspace(1.2, 4, 561)[1:],
               np.linspace(4, 20, 161)[1:]]
PER_DECADE = 16
#: the table's nodes stay inside the accepted lambda range: its padding must not ask for
#: a solve that a scene inside the range would never need
K_MIN, K_MAX = math.ceil(PER_DECADE * math.log10(LAM_MIN)), math.floor(PER_DECADE * math.log10(LAM_MAX))


class ModelFailure(RuntimeError):
    """The solver did not converge at a lambda the fit needed."""


def spline(x, y):
    """A cubic spline (scipy.interpolate, ~0.4 s to import, loaded on first use)."""
    from scipy.interpolate import CubicSpline

    return CubicSpline(x, y)

#: lambda tables by (the whole frozen scene, profiles): repeated fits share their solves
TABLES = Cache("lambda tables", 8)


def table_for(scene: Scene, profiles: bool) -> "LambdaTable":
    """The process's table for this scene (in memory only: repeated fits share their solves)."""
    return TABLES.get((scene, profiles), lambda: LambdaTable(scene, profiles))


class LambdaTable:
    """h~(0), min h~ and (optionally) h~ on R_GRID as functions of lambda, for one rung of the
    half-space ladder, tabulated at 10^(k/16) and interpolated by cubic splines in ln lambda."""

    def __init__(self, scene: Scene, profiles: bool = False):
        self.scene, self.profiles = scene, profiles
        self.nodes: dict[int, tuple] = {}
        self.solves = 0

    def _ensure(self, lam_lo: float, lam_hi: float):
        k0 = max(K_MIN, math.floor(PER_DECADE * math.log10(lam_lo)) - 2)
        k1 = min(K_MAX, math.ceil(PER_DECADE * math.log10(lam_hi)) + 2)
        if self.nodes:
            k0, k1 = min(k0, min(self.nodes)), max(k1, max(self.nodes))
        missing = [k for k in range(k0, k1 + 1) if k not in self.nodes]
        if not missing:
            return
        # continuation outwards from the nodes already solved (or from the middle)
        have = sorted(self.nodes)
        mid = have[len(have) // 2] if have else (k0 + k1) // 2
        up = [k for k in missing if k >= mid]
        down = sorted((k for k in missing if k < mid), reverse=True)
        for seq in (up, down):
            guess = None
            for k in seq:
                nb = [j for j in (k - 1, k + 1) if j in self.nodes]
                guess = self.nodes[nb[0]][-1] if nb and guess is None else guess
                sol = solve(10.0 ** (k / PER_DECADE), scene=self.scene, guess=guess)
                self.solves += 1
                if not sol.converged:
                    raise ModelFailure(f"the {self.scene.model} solver did not converge at lambda = {sol.lam:.3g}"
                                       f" ({sol.message})")
                prof = None
                if self.profiles:
                    keep = sol.r <= R_GRID[-1] * 1.05
                    prof = spline(sol.r[keep], np.log(sol.h[keep]))(R_GRID)
                self.nodes[k] = (math.log(sol.h_center), math.log(sol.h_neck), prof, sol)
                guess = sol

    def _hermite(self, lam, i: int) -> np.ndarray:
        """Cubic Hermite interpolation in ln lambda between the two nodes around each lam
        (an array: 10^6 spheres in one call; or one lambda with profile nodes), slopes by
        central differences: local (a node added far away changes nothing here, so the
        objective stays fixed during a fit) and continuously differentiable; at the ends of
        the lambda range, where the outer node would lie outside it, the slope is one-sided."""
        x = PER_DECADE * np.log10(lam)
        k = np.minimum(np.floor(x), K_MAX - 1).astype(int)
        t = x - k
        # only the nodes the stencils reach (a profile node is a whole h~(r~) row)
        k_lo, k_hi = max(K_MIN, int(np.min(k)) - 1), min(K_MAX, int(np.max(k)) + 2)
        col = np.asarray([self.nodes[j][i] for j in range(k_lo, k_hi + 1)])

        def at(j):   # the nodes at k + j; NaN outside the lambda range
            kk = k + j
            return np.where((kk >= K_MIN) & (kk <= K_MAX), col[np.clip(kk - k_lo, 0, len(col) - 1)], np.nan)

        f = [at(j) for j in (-1, 0, 1, 2)]
        d0 = np.where(np.isnan(f[0]), f[2] - f[1], (f[2] - f[0]) / 2.0)
        d1 = np.where(np.isnan(f[3]), f[2] - f[1], (f[3] - f[1]) / 2.0)
        t2, t3 = t * t, t * t * t
        return ((2 * t3 - 3 * t2 + 1) * f[1] + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * f[2]
                + (t3 - t2) * d1)

    def heights(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h~(0), min h~) at each lambda."""
        lam = np.asarray(lam, float)
        self._ensure(lam.min(), lam.max())
        return np.exp(self._hermite(lam, 0)), np.exp(self._hermite(lam, 1))

    def profile(self, lam: float, rt: np.ndarray) -> np.ndarray:
        """h~ at reduced radii rt (<= 20) at one lambda."""
        self._ensure(lam, lam)
        logh = self._hermite(np.float64(lam), 2)
        return np.exp(spline(R_GRID, logh)(np.clip(rt, 0.0, R_GRID[-1])))
