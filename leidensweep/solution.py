"""The result object shared by every model (docs/datasets.md): frozen, built complete.

A solver returns a raw :class:`Solution` (profiles and the evidence of its solve); the
model's :meth:`~leidensweep.models.registry.Model.finish` adds the scene's material, scales,
rung and validity in one :func:`dataclasses.replace`.  Nothing changes a Solution after
that: its fields are frozen and its arrays read-only.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np

from .scales import Material, Scales


class FrozenDict(dict):
    """A read-only dict: a result's extras, settings and accuracy.  Still a dict (JSON, **,
    .get) and picklable (a pool sends results between processes); any mutation raises."""

    def _read_only(self, *args, **kwargs):
        raise TypeError("a Solution is frozen: its mappings are read-only (dataclasses.replace makes a new one)")

    __setitem__ = __delitem__ = __ior__ = clear = pop = popitem = setdefault = update = _read_only

    def __reduce__(self):
        return (FrozenDict, (dict(self),))

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return FrozenDict(copy.deepcopy(dict(self), memo))


def freeze(value):
    """Mappings as FrozenDicts, lists as tuples and arrays read-only copies, all the way down."""
    if isinstance(value, dict):
        return FrozenDict({k: freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    if isinstance(value, np.ndarray):
        a = np.array(value)
        a.flags.writeable = False
        return a
    return value


@dataclass(frozen=True)
class Solution:
    """A steady floating state in Hertzian units (r~ = r/l_H, h~ = h/delta_H, P~ = P/P_H).

    Profiles ``r, h, p`` are arrays on the model's nodes.  ``h_center`` = h~(0);
    ``h_neck`` = min_r h~ and ``r_neck`` its position (0 when the minimum is at the centre,
    i.e. no neck); ``p_max`` = max P~; ``h0`` is the rigid-body offset of Eq. S12.

    Evidence of the solve: ``converged``, ``iterations``, ``residual`` (max scaled Reynolds
    residual), ``force_error`` (|3 int r P dr - 1|, the relative force-balance error),
    ``mass_error`` (relative mismatch between the vapour outflow through the face nearest
    r = 2a, a the lateral scale, and the evaporation source integrated independently up to
    it; :meth:`leidensweep.film.FilmProblem.diagnostics`), ``wall_time_s`` and ``message``.
    """

    lam: float
    r: np.ndarray
    h: np.ndarray
    p: np.ndarray
    h0: float
    model: str
    converged: bool = True
    iterations: int = 0
    residual: float = 0.0
    force_error: float = 0.0
    mass_error: float = float("nan")
    wall_time_s: float = 0.0
    message: str = ""
    geometry: str = "sphere"
    material: Optional[Material] = None
    scales: Optional[Scales] = None
    settings: dict = field(default_factory=dict)
    warnings: tuple = ()
    valid: bool = True  # inside the assumptions of its model (leidensweep.validity)
    rung: str = ""      # the rung that solved it, as datasets name it (`halfspace:default`)
    slenderness: float = float("nan")  # gap / lateral film scale (dimensional calls)
    extras: dict = field(default_factory=dict)  # a model's own per-point results (drop: outcome, times)
    # measured relative error per quantity of the rung at this point (registry.accuracy_of)
    accuracy: dict = field(default_factory=dict)

    def __post_init__(self):
        for k in ("r", "h", "p"):
            a = np.array(getattr(self, k), dtype=float)
            a.flags.writeable = False
            object.__setattr__(self, k, a)  # frozen: the one place the arrays are set
        object.__setattr__(self, "warnings", tuple(self.warnings))
        for k in ("settings", "extras", "accuracy"):
            object.__setattr__(self, k, freeze(getattr(self, k)))
        if not self.rung:
            object.__setattr__(self, "rung", self.model)

    # -- derived quantities ---------------------------------------------------------
    @property
    def h_center(self) -> float:
        return float(self.h[0])

    @cached_property
    def _neck(self) -> tuple[float, float]:
        # computed once: h_neck, r_neck and p_neck all read it (profiles are not mutated)
        return neck_of(self.r, self.h)

    @property
    def h_neck(self) -> float:
        return self._neck[0]

    @property
    def r_neck(self) -> float:
        return self._neck[1]

    @property
    def p_max(self) -> float:
        return float(np.max(self.p))

    @property
    def p_neck(self) -> float:
        """P~ at r_neck (linear interpolation)."""
        return float(np.interp(self.r_neck, self.r, self.p))

    @property
    def n_nodes(self) -> int:
        return int(self.r.size)

    # -- dimensional views (dimensional calls only) ----------------------------------
    def _s(self) -> Scales:
        if self.scales is None:
            raise AttributeError("dimensional quantities need a dimensional solve (R=..., E=...)")
        return self.scales

    @property
    def l_H(self) -> float:
        return self._s().l_H

    @property
    def delta_H(self) -> float:
        return self._s().delta_H

    @property
    def P_H(self) -> float:
        return self._s().P_H

    @property
    def h_center_m(self) -> float:
        return self.h_center * self._s().delta_H

    @property
    def h_neck_m(self) -> float:
        return self.h_neck * self._s().delta_H

    def summary(self) -> dict:
        """The JSON contract of ``leidensweep solve --format json`` (docs/datasets.md)."""
        out = {
            "lam": self.lam,
            "h_center": self.h_center,
            "h_neck": self.h_neck,
            "r_neck": self.r_neck,
            "h0": self.h0,
            "p_max": self.p_max,
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "wall_time_s": self.wall_time_s,
            "model": self.model,
            "geometry": self.geometry,
            "residual": self.residual,
            "force_error": self.force_error,
            "mass_error": self.mass_error,
            "n_nodes": self.n_nodes,
            "message": self.message,
            "warnings": list(self.warnings),
            "valid": bool(self.valid),
            "accuracy": dict(self.accuracy),
        }
        if self.extras:   # a model's own per-point results (neohookean: stretches, coupling)
            out["extras"] = {k: _json(v) for k, v in self.extras.items()}
        if self.scales is not None:
            out.update(
                l_H=self.l_H,
                delta_H=self.delta_H,
                P_H=self.P_H,
                h_center_m=self.h_center_m,
                h_neck_m=self.h_neck_m,
                lH_over_R=self.scales.lH_over_R,
                material=self.material.asdict(),
            )
        out = {k: _json(v) for k, v in out.items()}
        return out


def _json(v):
    """A value as the JSON contract has it: a non-finite float (no value produced) is null."""
    return None if isinstance(v, float) and not np.isfinite(v) else v


def neck_of(r: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """(h_min, r_min) with a parabolic refinement through the three nodes around the minimum.

    Returns (h[0], 0) when the minimum sits at the centre (no neck), and the nodal minimum
    where the parabola would dip to a gap <= 0.
    """
    i = int(np.argmin(h))
    if i == 0:
        return float(h[0]), 0.0
    if i == r.size - 1:
        return float(h[i]), float(r[i])
    x0, x1, x2 = r[i - 1], r[i], r[i + 1]
    y0, y1, y2 = h[i - 1], h[i], h[i + 1]
    # Vertex of the interpolating parabola (non-uniform spacing).
    d01 = (y1 - y0) / (x1 - x0)
    d12 = (y2 - y1) / (x2 - x1)
    c2 = (d12 - d01) / (x2 - x0)
    if c2 <= 0:
        return float(y1), float(x1)
    xv = 0.5 * (x0 + x1) - d01 / (2.0 * c2)
    xv = min(max(xv, x0), x2)
    yv = y1 + d01 * (xv - x1) + c2 * (xv - x0) * (xv - x1)
    if yv <= 0.0:
        # a gap is positive: a parabola through a kink (a touchdown's V) that dips below zero
        # is no model of it, and the nodal minimum is the measurement
        return float(y1), float(x1)
    return float(yv), float(xv)
