"""Radial meshes for the half-space problem, adapted to lambda (Hertzian units).

The solution has three length scales (SM section II):

* the lateral scale of the underbelly, a = max(1, rigid scale) with the rigid scale
  sqrt(2 h0_rigid) (the geometry's, :meth:`leidensweep.geometry.Geometry.lateral_scale`;
  sqrt(6) (lambda/2)^(1/4) for the sphere);
* for lambda -> 0, the neck at r~ = 1 of width delta = lambda^(3/16) (Eq. S30);
* the far field, where the pressure decays like ln(r)/r^6 and the mesh grows
  geometrically out to the truncation radius r_max = trunc * a.

Node spacing is the smaller of a core spacing a/n_core (growing linearly, i.e.
geometrically, beyond core * a) and a neck spacing delta/n_neck, uniform over the neck
zone 1 - zone_in delta < r < 1 + zone_out delta (the neck's minimum sits near
r = 1 - delta and its contact side is the wider) and growing linearly with slope `grading` outside it.  `refine` divides every spacing (and the grading) by the same
factor, so refine = 4 is a uniform 4x refinement of the same mesh family.
The FE meshes of the sphere's meridian are :mod:`leidensweep.solid.meshes`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cache import Cache
from .geometry import SPHERE, Geometry

#: band meshes by (lambda band, spec, geometry): a sweep's neighbours share one mesh
MESHES = Cache("meshes", 64)


@dataclass(frozen=True)
class MeshSpec:
    """Mesh-family parameters (see module docstring)."""

    n_core: float = 80.0      # nodes per lateral scale in the core
    # n_neck 36 and far_growth 0.04 (were 30 and 0.06): the smallest change of the family that
    # brings p_max (the rigid side, set by the spacing just outside the core) and p_neck (the
    # Hertz side, on the neck's steep flank) within 1e-4 over lambda 1e-12..1e6
    # (scripts/accuracy_table.py, docs/physics.md), for 11-26 % more nodes and 1.33x the time
    n_neck: float = 36.0      # nodes per neck width delta inside the neck zone
    zone_in: float = 4.0      # the neck zone is 1 - zone_in delta < r < 1 + zone_out delta
    zone_out: float = 2.0
    grading: float = 0.08     # growth slope of the spacing away from the neck zone
    far_growth: float = 0.04  # geometric growth of the spacing in the far field
    core: float = 3.0         # the core (uniform spacing) extends to core * a (rigid regime)
    core_hertz: float = 1.3   # ... and to core_hertz * a for lam < 1e-3 (log-blend between)
    trunc: float = 300.0      # truncation radius in lateral scales
    refine: float = 1.0       # uniform refinement factor
    band_decades: float = 0.5  # single-lambda meshes are shared over bands this wide


def neck_width(lam: float) -> float:
    """delta = lambda^(3/16) (Eq. S30)."""
    return lam ** (3.0 / 16.0)


def spacing(r: np.ndarray | float, lam_lo: float, lam_hi: float, spec: MeshSpec,
            geometry: Geometry = SPHERE):
    """Target node spacing at r for a mesh valid over lambda in [lam_lo, lam_hi]."""
    a_lo = geometry.lateral_scale(lam_lo)
    a_hi = geometry.lateral_scale(lam_hi)
    s_core = a_lo / spec.n_core
    # Below lam ~ 1e-3 the film pressure outside the contact is O(lam) and the core can
    # stop just outside r = 1; in the rigid regime the pressure tail needs ~3 scales.
    t = min(1.0, max(0.0, (math.log10(lam_hi) + 3.0) / 2.0))
    core_end = (spec.core_hertz + t * (spec.core - spec.core_hertz)) * a_hi
    s = np.maximum(s_core, spec.far_growth * (np.asarray(r) - core_end) + s_core)
    d = neck_width(lam_lo)
    d_hi = neck_width(lam_hi)  # the zone must hold the widest neck of the band
    if d < 0.5:
        x = np.asarray(r) - 1.0
        x = np.maximum(np.maximum(-x - spec.zone_in * d_hi, x - spec.zone_out * d_hi), 0.0)
        s_neck = d / spec.n_neck + spec.grading * x
        s = np.minimum(s, s_neck)
    return s / spec.refine


def make_mesh(lam: float | tuple[float, float], spec: MeshSpec = MeshSpec(),
              geometry: Geometry = SPHERE) -> np.ndarray:
    """Nodes 0 = r_0 < ... < r_N = trunc * a for one lambda or a band (lo, hi) of lambda.

    A band mesh resolves the neck of its smallest lambda, holds the neck zone of its
    largest and extends to the truncation radius of its largest, so one mesh (and one
    cached deflection operator) serves the whole band at no loss of accuracy.  A single
    lambda gets the mesh of its band [10^(k b), 10^((k+1) b)) with b = spec.band_decades
    (b = 0: a mesh for exactly that lambda), so direct solves and sweeps of nearby lambdas
    share meshes and operators.  Meshes are memoised; the returned array is read-only.
    """
    if np.isscalar(lam):
        lo, hi = band(float(lam), spec.band_decades)
    else:
        lo, hi = min(lam), max(lam)
    lo, hi = float(lo), float(hi)
    return MESHES.get((lo, hi, spec, geometry.name), lambda: _make_mesh(lo, hi, spec, geometry))


def band(lam: float, decades: float) -> tuple[float, float]:
    """The lambda band [10^(k b), 10^((k+1) b)) that contains lam (b = decades)."""
    if decades <= 0:
        return lam, lam
    k = math.floor(math.log10(lam) / decades + 1e-12)
    return 10.0 ** (k * decades), 10.0 ** ((k + 1) * decades)


def _make_mesh(lam_lo: float, lam_hi: float, spec: MeshSpec, geometry: Geometry = SPHERE) -> np.ndarray:
    r_max = spec.trunc * geometry.lateral_scale(lam_hi)
    nodes = [0.0]
    r = 0.0
    # March with a midpoint estimate of the spacing; the spacing varies slowly
    # (relative change <= grading per element), so this is smooth and cheap.
    while True:
        s1 = float(spacing(r, lam_lo, lam_hi, spec, geometry))
        s2 = float(spacing(r + 0.5 * s1, lam_lo, lam_hi, spec, geometry))
        if r + s2 >= r_max:
            break
        r = r + s2
        nodes.append(r)
    # Close on r_max without moving any interior node (the neck zone must stay at r = 1).
    if r_max - nodes[-1] < 0.5 * (nodes[-1] - nodes[-2]):
        nodes.pop()
    nodes.append(r_max)
    nodes = np.asarray(nodes)
    nodes.setflags(write=False)
    return nodes
