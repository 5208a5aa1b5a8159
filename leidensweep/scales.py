"""Dimensional parameters, their validation, and the map to Hertzian scales and lambda.

This is the only module that knows Table S1 and Eq. 4 of the paper.  Everything else in
leidensweep works in Hertzian units (r~ = r/l_H, h~ = h/delta_H, P~ = P/P_H), in which the
steady half-space problem (Eq. S12) has the single parameter lambda.

Defaults are the hydrogel values of Table S2 (SI units).  One deliberate deviation: the
table prints the hydrogel density as "10e3" kg/m^3; a water-saturated gel (>95 % water)
has the density of water, and only rho_solid = 1000 kg/m^3 reproduces the paper's worked
example (lambda ~ 1e-5, contact height ~ 15 um for R = 7 mm, E = 50 kPa).  We use 1000.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from .errors import ParameterError

#: Units of every dimensional input (SI).
UNITS = {
    "R": "m",
    "E": "Pa",
    "nu": "1",
    "rho_solid": "kg m-3",
    "g": "m s-2",
    "eta": "Pa s",
    "kappa": "W m-1 K-1",
    "latent_heat": "J kg-1",
    "rho_vapor": "kg m-3",
    "delta_T": "K",
}

LONG_NAMES = {
    "R": "sphere radius",
    "E": "Young's modulus",
    "nu": "Poisson ratio",
    "rho_solid": "solid density",
    "g": "gravitational acceleration",
    "eta": "vapour viscosity",
    "kappa": "vapour thermal conductivity",
    "latent_heat": "latent heat of vaporisation",
    "rho_vapor": "vapour density",
    "delta_T": "plate superheat",
}


@dataclass(frozen=True)
class Material:
    """Dimensional inputs of the floating-sphere scene (SI units, Table S2 defaults).

    R [m], E [Pa], nu [-], rho_solid [kg/m^3] (1000: see module docstring), g [m/s^2],
    eta [Pa s], kappa [W/m/K], latent_heat [J/kg], rho_vapor [kg/m^3], delta_T [K].
    """

    R: float = 7e-3
    E: float = 50e3
    nu: float = 0.5
    rho_solid: float = 1000.0
    g: float = 9.81
    eta: float = 2e-5
    kappa: float = 3e-2
    latent_heat: float = 2.6e6
    rho_vapor: float = 0.5
    delta_T: float = 115.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ParameterError(f.name, v, "a real number")
            if not math.isfinite(v):
                raise ParameterError(f.name, v, "a finite number")
            if f.name == "nu":
                if not (-1.0 < v <= 0.5):
                    raise ParameterError("nu", v, "-1 < nu <= 0.5")
            elif v <= 0:
                raise ParameterError(f.name, v, f"> 0 [{UNITS[f.name]}]")

    def replace(self, **kw) -> "Material":
        return replace(self, **kw)

    def asdict(self) -> dict:
        return asdict(self)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class Scales:
    """Derived scales of Table S1 and the elastic Leidenfrost number (Eq. 4).

    Pi0 [N]   = kappa delta_T eta / (latent_heat rho_vapor)     (vapour force scale)
    F [N]     = (4 pi / 3) rho_solid g R^3                      (weight)
    l_H [m]   = [3 (1 - nu^2) F R / (4 E)]^(1/3)                (Hertz contact radius)
    delta_H [m] = l_H^2 / R                                     (Hertz deflection)
    P_H [Pa]  = 3 F / (2 pi l_H^2)                              (Hertz pressure scale)
    lam [-]   = (2 pi/3) [4E / (3(1-nu^2))]^(4/3) Pi0 F^(-7/3) R^(8/3)   (Eq. 4)
              = Pi0 l_H^2 / (P_H delta_H^4)                     (Eq. S13, same number)
    """

    lam: float
    l_H: float
    delta_H: float
    P_H: float
    Pi0: float
    F: float

    @property
    def lH_over_R(self) -> float:
        return self.delta_H / self.l_H  # = l_H / R since delta_H = l_H^2 / R


def scales(material: Material) -> Scales:
    """Map a dimensional scene to (lambda, l_H, delta_H, P_H, Pi0, F); Eq. 4 and Table S1.
    Products of powers only: with R an array (infer's distinct radii) every field is one."""
    m = material
    Pi0 = m.kappa * m.delta_T * m.eta / (m.latent_heat * m.rho_vapor)
    F = 4.0 * math.pi / 3.0 * m.rho_solid * m.g * m.R**3
    Es = 4.0 * m.E / (3.0 * (1.0 - m.nu**2))  # 4E/(3(1-nu^2)), the Hertz modulus combination
    l_H = (F * m.R / Es) ** (1.0 / 3.0)
    delta_H = l_H**2 / m.R
    P_H = 3.0 * F / (2.0 * math.pi * l_H**2)
    lam = 2.0 * math.pi / 3.0 * Es ** (4.0 / 3.0) * Pi0 * F ** (-7.0 / 3.0) * m.R ** (8.0 / 3.0)
    return Scales(lam=lam, l_H=l_H, delta_H=delta_H, P_H=P_H, Pi0=Pi0, F=F)


def cylinder_scales(material: Material) -> Scales:
    """Hertz line-contact scales of a cylinder on its side, per unit length (docs/cylinder.md).

    F [N/m]      = W = rho_solid g pi R^2          (weight per unit length)
    l_H [m]      = b = sqrt(4 W R / (pi E')),  E' = E / (1 - nu^2)   (contact half-width)
    delta_H [m]  = b^2 / R;   P_H [Pa] = p0 = 2 W / (pi b)   (peak Hertz pressure)
    lam [-]      = Pi0 b^2 / (p0 delta_H^4)         (the cylinder's Leidenfrost number)
    """
    m = material
    Pi0 = m.kappa * m.delta_T * m.eta / (m.latent_heat * m.rho_vapor)
    W = m.rho_solid * m.g * math.pi * m.R**2
    Ep = m.E / (1.0 - m.nu**2)
    b = np.sqrt(4.0 * W * m.R / (math.pi * Ep))   # numpy: R may be an array of radii (infer)
    delta = b**2 / m.R
    p0 = 2.0 * W / (math.pi * b)
    lam = Pi0 * b**2 / (p0 * delta**4)
    return Scales(lam=lam, l_H=b, delta_H=delta, P_H=p0, Pi0=Pi0, F=W)


#: The accepted range of lambda, for every model and geometry.  The halfspace solver is
#: measured to converge over all of it (tests/test_extremes.py); below ~1e-22 its neck
#: becomes narrower than the mesh family can resolve in double precision, and above 1e20
#: the scene is rigid to every printed digit.  Outside, a solve is refused at once.
LAM_MIN = 1e-20
LAM_MAX = 1e20


def check_lambda(lam, source: str = "") -> float:
    """Validate lambda: a finite number in [LAM_MIN, LAM_MAX].

    source: where a derived lambda came from (e.g. "R = 0.007, E = 1e-60"), for the message.
    """
    allowed = f"{LAM_MIN:g} <= lambda <= {LAM_MAX:g}"
    if isinstance(lam, bool) or not isinstance(lam, numbers.Real) or not math.isfinite(lam):
        raise ParameterError("lambda", lam, "a finite number, " + allowed)
    if not (LAM_MIN <= lam <= LAM_MAX):
        hint = f"lambda of {source}" if source else ""
        raise ParameterError("lambda", float(lam), allowed, hint=hint)
    return float(lam)
