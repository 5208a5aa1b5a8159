"""What a drop is: the experiment's scene (SI), the integrator's settings, the drop's Hertzian
units, and the scene in those units (:class:`NDScene`), for the sphere in time
(docs/dynamics.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import Enum, StrEnum

from ..coupling.compliance import COMPLIANCES
from ..errors import ParameterError, within
from ..scales import Material, Scales
from ..settings import PRESETS


class StopAt(StrEnum):
    """When a free drop's float is decided: at its first rebound apex (the default: a float
    rings with Q ~ 2700 on its vapour cushion, so settling can take longer than any cap),
    or when it has settled.  A drop without inertia (on a string) has no apex and is always
    decided when settled."""

    SETTLE = "settle"
    APEX = "apex"


class Elasticity(StrEnum):
    """How a drop treats the sphere's elasticity: quasi-static (the compliance answers the
    load at once), dynamic (the sphere rings: modes, contact and lift-off) or auto (dynamic
    where an impact lasts under 10 periods of the lowest mode; docs/dynamics.md)."""

    QUASI_STATIC = "quasi-static"
    DYNAMIC = "dynamic"
    AUTO = "auto"


ELASTICITIES = tuple(e.value for e in Elasticity)


class Outcome(StrEnum):
    """How a run ended: touched down, floated (decided at an apex or settled), still running
    at t_end, stopped at a cap (wall time, steps: a resource limit, not a result), or failed
    (a step's Newton could not be solved)."""

    TOUCH = "touch"
    FLOAT = "float"
    RUNNING = "running"
    STOPPED = "stopped"
    FAILED = "failed"


@dataclass(frozen=True)
class DropParam:
    """One parameter of a drop: its name (Python keyword and config key; the CLI's flag with
    dashes), default, SI unit, the allowed range as errors state it, the CLI's help, and
    where it goes: the scene (:class:`DropScene`), the integrator (:class:`DropSettings`) or
    the run (the compliance, the film mesh preset).  :meth:`check` is the one validation of
    the API, the CLI and configs."""

    name: str
    default: object
    unit: str
    allowed: str
    help: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True
    choices: tuple = ()       # a name among these
    flag: bool = False        # on/off (True/False, or 1/0 in a config)
    optional: bool = False    # may be None: not given
    target: str = "scene"     # "scene" | "settings" | "run"
    cli: bool = True          # offered by `leidensweep drop` (else the API's switch only)
    sweep: bool = True        # a sweep's point parameter (else the scene's: support, preset, cap)
    option: str = ""          # the CLI's option name, when not the name with dashes
    integer: bool = False     # a whole number

    @property
    def flag_name(self) -> str:
        return self.option or self.name.replace("_", "-")

    def _bad(self, value):
        return ParameterError(self.flag_name, value, self.allowed)

    def check(self, value):
        """The validated value (float, bool, a choice's name, or None where optional)."""
        if value is None and self.optional:
            return None
        if self.choices:
            if isinstance(value, Enum):
                value = value.value
            if not isinstance(value, str) or value not in self.choices:
                raise self._bad(value)
            return value
        if self.flag:
            if isinstance(value, bool) or (isinstance(value, (int, float)) and value in (0, 1)):
                return bool(value)
            raise self._bad(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self._bad(value)
        try:
            v = float(value)
        except OverflowError:   # a 200,000-digit integer
            raise self._bad("a number too large for a float") from None
        if not within(v, self.low, self.high, self.low_open, self.high_open):
            raise self._bad(value)
        if self.integer:
            if v != math.floor(v):
                raise self._bad(value)
            return int(v)
        return v


#: The wall-time cap of one drop [s] when none is asked for.
TIME_CAP_S = 300.0

#: Every parameter of a drop, once (the API's keywords, the CLI's options, the config keys).
DROP_PARAMS: tuple[DropParam, ...] = (
    DropParam("height", 1e-3, "m", "release height of the lowest point [m], 0 < H <= 10",
              "release height of the sphere's lowest point above the plate [m]", 0.0, 10.0, high_open=False),
    DropParam("velocity", 0.0, "m/s", "downward approach velocity [m/s], 0 <= V <= 100",
              "downward velocity at release [m/s]", 0.0, 100.0, low_open=False, high_open=False),
    DropParam("support_fraction", 0.0, "1", "0 <= F < 1 (F >= 1 leaves nothing to hold the sphere down)",
              "constant fraction of the weight carried by a support, 0 <= F < 1", 0.0, 1.0, low_open=False,
              sweep=False),
    DropParam("string_speed", None, "m/s", "lowering speed [m/s], 0 < S <= 10",
              "lower the sphere on a string at this speed [m/s]", 0.0, 10.0, high_open=False, optional=True),
    DropParam("string_stiffness", None, "N/m", "string stiffness [N/m], 0 < K <= 1e9",
              "stiffness of that string [N/m]", 0.0, 1e9, high_open=False, optional=True),
    DropParam("ablation", False, "1", "0 (off) or 1 (on)",
              "the gel surface recedes at the local evaporative mass flux", flag=True),
    DropParam("t_end", 1.0, "s", "end time [s], 1e-6 <= t <= 3600", "end time [s]", 1e-6, 3600.0,
              low_open=False, high_open=False),
    DropParam("contact_height", 1e-6, "m", "touchdown gap [m], 0 < HC < the release height",
              "touchdown when the min gap falls below this [m] (a roughness scale)", 0.0, 10.0),
    DropParam("inertia", None, "1", "0 (force balance), 1 (the sphere's inertia), or not given (on for a"
              " free drop, off on a string)", "the sphere's inertia", flag=True, optional=True, cli=False, sweep=False),
    DropParam("evaporation", True, "1", "0 (the squeeze film alone: a cold plate) or 1",
              "evaporation (--no-evaporation: a cold plate, the squeeze film alone)", flag=True, sweep=False),
    DropParam("film", True, "1", "0 (a dry impact: no vapour, the contact law alone) or 1", "the vapour film",
              flag=True, cli=False, sweep=False),
    DropParam("elasticity", "quasi-static", "1", " | ".join(ELASTICITIES),
              "the sphere's elasticity: quasi-static, dynamic (it rings: modes, contact and lift-off), or auto"
              " (dynamic where an impact lasts under 10 periods of its lowest mode)", choices=ELASTICITIES,
              target="run"),
    DropParam("damping", 0.01, "1", "modal damping ratio 0 <= zeta < 1",
              "the gel's modal damping ratio zeta (tan delta / 2) of the ringing sphere", 0.0, 1.0,
              low_open=False, target="run"),
    DropParam("contact_stiffness", 100.0, "1", "hardness k h_c / E of the contact law, 1 <= kappa <= 1e6",
              "hardness of the plate's contact law, k h_c / E (Pc = k (h_c - h)^2 / h below h_c)", 1.0, 1e6,
              low_open=False, high_open=False, target="run"),
    DropParam("compliance", "halfspace", "1", " | ".join(COMPLIANCES), "elastic compliance of the underbelly",
              choices=tuple(COMPLIANCES), target="run"),
    DropParam("preset", "default", "1", " | ".join(PRESETS), "film mesh preset", choices=tuple(map(str, PRESETS)),
              target="run", sweep=False),
    DropParam("rtol", 1e-4, "1", "local error per step, 0 < rtol < 0.1", "local error per time step",
              0.0, 0.1, target="settings"),
    DropParam("bounces", 1, "1", "whole number of rebound apexes, 1 <= N <= 10000",
              "stop at this rebound apex (a ringing sphere lifts off and bounces again)", 1.0, 1e4, low_open=False,
              high_open=False, target="settings", integer=True),
    DropParam("stop_at", "apex", "1", " | ".join(s.value for s in StopAt),
              "decide a float when settled, or at the first rebound apex", choices=tuple(s.value for s in StopAt),
              target="settings"),
    DropParam("exact_flight", True, "1", "0 (stepped through, the film's force in it) or 1",
              "a ringing sphere's flights between bounces propagated exactly (--no-exact-flight: stepped"
              " through, the film's force above 1e-3 of the weight in them)", flag=True, target="settings"),
    DropParam("settle_tol", 1e-5, "1", "0 <= tol < 1 (0: run to t_end)",
              "settled: force balance and rates below this (0: never, run to --t-end)", 0.0, 1.0,
              low_open=False, target="settings"),
    DropParam("max_time_s", TIME_CAP_S, "s", "wall-time cap of one run [s], > 0",
              "wall-time cap of the run [s]: the run stops there with the state it reached", 0.0, math.inf,
              target="settings", sweep=False, option="max-time"),
    DropParam("max_steps", 200000, "1", "step cap of one run, whole number 1 <= N <= 2e6 (its history is kept:"
              " 3-4.5 kB a step)", "step cap of the run: the run stops there with the state it reached",
              1.0, 2e6, low_open=False, high_open=False, target="settings", sweep=False, integer=True,
              option="max-steps"),
)
#: the table by name
PARAM = {p.name: p for p in DROP_PARAMS}


def _default(name: str):
    return field(default=PARAM[name].default)


def split_keywords(keywords: dict) -> tuple[dict, dict, dict, dict]:
    """Drop keywords as (scene, settings, run, the rest: the material's), by the table."""
    out = {"scene": {}, "settings": {}, "run": {}}
    rest = {}
    for k, v in keywords.items():
        if k in PARAM:
            out[PARAM[k].target][k] = v
        else:
            rest[k] = v
    return out["scene"], out["settings"], out["run"], rest


#: a step's Newton solve stops at this fraction of its error tolerance rtol (its scaled
#: residual): the solve's error stays 1e4 below the step's.  Measured on six ringing bounces
#: from 3 mm at rtol 1e-3, against the fixed 1e-10 it replaces: Newton iterations 57,932 ->
#: 43,119, wall 14.3 -> 10.7 s, the same 9,584 steps; restitutions by 4e-10, apexes by 1e-9
NEWTON_PER_RTOL = 1e-4
#: ... and with constant steps (convergence studies: no error tolerance to follow, and a
#: small oscillation's changes are 1e-4 of the state's size)
FIXED_STEP_NEWTON_TOL = 1e-10


@dataclass(frozen=True)
class DropSettings:
    """Integrator settings (dimensionless unless stated); rtol, stop_at, settle_tol, bounces,
    exact_flight, max_time_s and max_steps are validated by DROP_PARAMS, the rest are
    numerical internals."""

    rtol: float = _default("rtol")              # local error per step, relative (gap, velocity)
    newton_tol: float | None = None  # max scaled residual of a step's Newton solve (None: NEWTON_PER_RTOL
    #                                  rtol, or FIXED_STEP_NEWTON_TOL with constant steps)
    max_newton: int = 25
    max_steps: int = _default("max_steps")       # step cap of one run
    max_time_s: float = _default("max_time_s")  # wall-time cap of one run [s]
    settle_tol: float = _default("settle_tol")  # settled: |force balance|, |V|/(h omega) and gap rates below this
    frames: int = 48              # h(r, t), P(r, t) stored at about this many times
    contact_frames: bool = False  # ... and at every step of a compression (film force above the weight)
    start_force: float = 1e-3     # integration starts where the rigid squeeze force is this fraction of W
    exact_flight: bool = _default("exact_flight")   # a ringing sphere's flights propagated exactly
    #                                                 (integrator.Flight), not stepped
    dt_first: float = 1e-3        # first step, in units of the film time T
    stop_at: StopAt = _default("stop_at")   # a free drop's float is decided at the first apex, or when settled
    bounces: int = _default("bounces")      # with stop_at = apex: stop at this apex

    def __post_init__(self):
        for name in ("rtol", "max_time_s", "max_steps", "settle_tol", "stop_at", "bounces", "exact_flight"):
            object.__setattr__(self, name, PARAM[name].check(getattr(self, name)))
        object.__setattr__(self, "stop_at", StopAt(self.stop_at))

    def newton_tol_for(self, fixed_step: bool) -> float:
        """The scaled residual a step's Newton solve stops at: newton_tol, or by default
        NEWTON_PER_RTOL of the step's error tolerance (FIXED_STEP_NEWTON_TOL with constant
        steps)."""
        if self.newton_tol is not None:
            return self.newton_tol
        return FIXED_STEP_NEWTON_TOL if fixed_step else NEWTON_PER_RTOL * self.rtol


@dataclass(frozen=True)
class DropScene:
    """What the experiment does (SI units; DROP_PARAMS holds each field's range and default)."""

    height: float = _default("height")                      # release height of the lowest point [m]
    velocity: float = _default("velocity")                  # downward velocity at release [m/s]
    support_fraction: float = _default("support_fraction")  # constant fraction of the weight carried by a support
    string_speed: float | None = _default("string_speed")   # string lowered at this speed [m/s] ...
    string_stiffness: float | None = _default("string_stiffness")  # ... with this stiffness [N/m]
    ablation: bool = _default("ablation")
    contact_height: float = _default("contact_height")      # touchdown when the min gap falls below this [m]
    t_end: float = _default("t_end")                        # [s]
    inertia: bool | None = _default("inertia")              # None: on for a free drop, off on a string
    evaporation: bool = _default("evaporation")             # False: the squeeze film alone (drainage law)
    film: bool = _default("film")                           # False: a dry impact (the contact law alone)

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, PARAM[f.name].check(getattr(self, f.name)))
        problem = self.combination_problem()
        if problem:
            raise ParameterError(*problem)

    def combination_problem(self) -> tuple | None:
        """(field, value, allowed) of an invalid combination of valid fields, else None."""
        if not self.contact_height < self.height:
            return "contact-height", self.contact_height, f"0 < HC < the release height {self.height:g} m"
        if (self.string_speed is None) != (self.string_stiffness is None):
            return ("string-speed" if self.string_speed is None else "string-stiffness", None,
                    "both --string-speed and --string-stiffness, or neither")
        if self.string_speed is not None and self.support_fraction:
            return "support-fraction", self.support_fraction, "0 with a string (the string is the support)"
        if self.string_speed is not None and self.velocity:
            return "velocity", self.velocity, "0 with a string (the string sets the approach)"
        return None

    @property
    def string(self) -> bool:
        return self.string_speed is not None

    @property
    def with_inertia(self) -> bool:
        """The sphere's inertia is kept for a free drop (it bounces or floats) and left out on a
        string, where the sphere is in force balance at every instant: the film's squeeze
        damping is weak (a float rings for seconds, nothing else here dissipates), and a slow
        lowering excites no ringing to speak of."""
        return (not self.string) if self.inertia is None else bool(self.inertia)


@dataclass(frozen=True)
class Units:
    """The Hertzian units of a drop and its extra dimensionless groups."""

    scales: Scales
    material: Material
    T: float          # film time eta l_H^2 / (delta_H^2 P_H) [s]
    Gamma: float      # inertia g T^2 / delta_H
    eps: float        # rho_v / rho_s

    @classmethod
    def of(cls, material: Material, scales: Scales) -> "Units":
        T = material.eta * scales.l_H**2 / (scales.delta_H**2 * scales.P_H)
        return cls(scales, material, T, material.g * T**2 / scales.delta_H, material.rho_vapor / material.rho_solid)

    @property
    def elastic_transit_s(self) -> float:
        """R / sqrt(E / rho_s): the elastic wave transit time of the sphere [s]."""
        m = self.material
        return m.R / math.sqrt(m.E / m.rho_solid)


@dataclass(frozen=True)
class NDScene:
    """The scene in the drop's Hertzian units (lengths in delta_H, time in T, forces in W):
    what the integrator needs of it."""

    height: float
    string_speed: float | None
    string_stiffness: float | None
    support_fraction: float
    contact_height: float
    t_end: float
    inertia: bool
    evaporation: bool
    ablation: bool
    v_scale: float            # the velocity scale of the error control
    film: bool = True
    contact_modulus: float = 1.0   # E / P_H: the contact law's pressure scale
    squeeze: float = 0.0      # the rigid squeeze force over the net weight is squeeze |V| / D (0: no film)

    @property
    def string(self) -> bool:
        return self.string_speed is not None
