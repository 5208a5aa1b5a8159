"""The geometries of the floating solid, and the one registry that maps their names.

A geometry owns everything that differs between a sphere and a cylinder on its side:

* its Hertzian scales and lambda (Table S1 / Eq. 4 for the sphere, :mod:`leidensweep.scales`),
* its lateral film scale a(lambda) = max(1, sqrt(2 h0_rigid)) (mesh layout),
* its deflection operator (the elliptic kernel of Eq. S12, or the line contact's log
  kernel; :mod:`leidensweep.kernels`) and its force weights and target (int r P dr = 1/3,
  int P dx = pi/4),
* its base profile (the parabola r^2/2 in Hertzian units) and the flux weighting of its
  Reynolds equation (axisymmetric or planar),
* its closed-form rungs (rigid, hertz) and their first guesses, and its rigid exponent.

Which models support a geometry is the models' declaration (:mod:`leidensweep.models.registry`).

Names are resolved by :func:`get`, the one place where an unknown name is refused; no other
module compares geometry strings.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .errors import ParameterError, named
from .laws import cylinder, exponents, hertz, rigid
from .scales import Material, Scales, check_lambda, cylinder_scales, scales


class Geometry:
    """Interface of a geometry (see the module docstring); instances live in REGISTRY."""

    name: str
    force_target: float       # int_0^inf (r) P dr in Hertzian units
    planar: bool              # Reynolds flux weight: 1 (planar) or r (axisymmetric)
    rigid_exponent: float     # h ~ lambda^a in the rigid regime

    def scales(self, material: Material) -> Scales:
        raise NotImplementedError

    def checked_scales(self, material: Material) -> Scales:
        """The scales of a dimensional scene, refusing a lambda outside the accepted range."""
        try:
            sc = self.scales(material)
        except (OverflowError, ZeroDivisionError):
            sc = None
        lam = sc.lam if sc is not None else math.inf
        try:
            check_lambda(lam)
        except ParameterError:   # the message names what differs from Table S2 (built only then)
            table_s2 = Material()
            changed = ", ".join(f"{k} = {v:g}" for k, v in material.asdict().items() if v != getattr(table_s2, k))
            check_lambda(lam, changed or "the Table S2 scene")
        return sc

    def lateral_scale(self, lam: float) -> float:
        raise NotImplementedError

    def _build_deflection(self, r: np.ndarray, deadline: float | None) -> np.ndarray:
        raise NotImplementedError

    def deflection_matrix(self, r: np.ndarray, deadline: float | None = None) -> np.ndarray:
        """The (cached, read-only) half-space deflection operator on nodes r."""
        return kernels.cached_operator(self.name, r, lambda: self._build_deflection(r, deadline))

    def force_weights(self, r: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def base(self, r: np.ndarray) -> np.ndarray:
        """The undeformed gap above h0: the parabola r^2/2 (Hertzian units)."""
        return 0.5 * np.asarray(r, dtype=float) ** 2

    def h0_rigid(self, lam: float) -> float:
        raise NotImplementedError

    def rigid_pressure(self, r: np.ndarray, lam: float) -> np.ndarray:
        raise NotImplementedError

    def hertz_guess(self, r: np.ndarray, lam: float):
        """(P, h) of the Hertz rung on nodes r, or None where the rung gives no profile."""
        return None

    def solve_rigid(self, lam: float):
        raise NotImplementedError

    def solve_hertz(self, lam: float):
        raise NotImplementedError

    #: mathtext labels of the rigid, contact and neck asymptotes (figures)
    law_labels: tuple[str, str, str]

    def asymptotes(self, lam) -> dict:
        """Rigid, Hertz-contact and neck laws of h~ (Hertzian units), vectorised over lam."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<geometry {self.name}>"


class Sphere(Geometry):
    name = "sphere"
    force_target = 1.0 / 3.0
    planar = False
    rigid_exponent = 1.0 / 2.0

    def scales(self, material):
        return scales(material)

    def lateral_scale(self, lam):
        return max(1.0, math.sqrt(6.0) * (lam / 2.0) ** 0.25)

    def _build_deflection(self, r, deadline):
        return kernels.deflection_matrix_uncached(r, deadline=deadline)

    def force_weights(self, r):
        return kernels.force_weights(r)

    def h0_rigid(self, lam):
        return rigid.h0_rigid(lam)

    def rigid_pressure(self, r, lam):
        return rigid.pressure(r, lam)

    def hertz_guess(self, r, lam):
        return hertz.pressure(r), hertz.profile(r, lam)

    def solve_rigid(self, lam):
        return rigid.solve_rigid(lam)

    def solve_hertz(self, lam):
        return hertz.solve_hertz(lam)

    law_labels = (r"rigid: $3\sqrt{\lambda/2}\,\delta_H$", r"Hertz contact: $(6\lambda)^{1/4}\delta_H$",
                  rf"Hertz neck: ${hertz.NECK_H:.3g}\,\lambda^{{9/32}}\delta_H$")

    def asymptotes(self, lam):
        lam = np.asarray(lam, dtype=float)
        return {"rigid": rigid.h0_rigid_array(lam), "contact": (6.0 * lam) ** 0.25,
                "neck": hertz.NECK_H * lam ** exponents.NECK}


class Cylinder(Geometry):
    """A cylinder on its side: line contact, per unit length (docs/cylinder.md)."""

    name = "cylinder"
    force_target = cylinder.FORCE_TARGET
    planar = True
    rigid_exponent = 2.0 / 5.0

    def scales(self, material):
        return cylinder_scales(material)

    def lateral_scale(self, lam):
        return cylinder.lateral_scale(lam)

    def _build_deflection(self, r, deadline):
        return kernels.line_deflection_matrix_uncached(r)

    def force_weights(self, r):
        return kernels.line_force_weights(r)

    def h0_rigid(self, lam):
        return float(cylinder.h0_rigid(lam))

    def rigid_pressure(self, r, lam):
        return cylinder.rigid_pressure(r, lam)

    def solve_rigid(self, lam):
        return cylinder.solve_rigid(lam)

    def solve_hertz(self, lam):
        return cylinder.solve_hertz(lam)

    law_labels = (r"rigid: $(9\sqrt{2}\Lambda/2)^{2/5}\,\delta_c$", r"Hertz contact: $(12\Lambda)^{1/4}\delta_c$",
                  rf"Hertz neck: ${cylinder.NECK_H:.3g}\,\Lambda^{{9/32}}\delta_c$")

    def asymptotes(self, lam):
        lam = np.asarray(lam, dtype=float)
        return {"rigid": cylinder.h0_rigid(lam), "contact": (12.0 * lam) ** 0.25,
                "neck": cylinder.NECK_H * lam ** exponents.NECK}


SPHERE = Sphere()
CYLINDER = Cylinder()
REGISTRY: dict[str, Geometry] = {g.name: g for g in (SPHERE, CYLINDER)}
NAMES = tuple(REGISTRY)


def get(geometry: "str | Geometry") -> Geometry:
    """The geometry of a name (or the object itself); unknown names are refused here."""
    return named(REGISTRY, geometry, "geometry", Geometry)
