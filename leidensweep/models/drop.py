"""`model = "drop"`: the sphere in time -- approach, squeeze film, touchdown or float,
settling, support by a string or a constant force, and ablation of the underbelly
(docs/dynamics.md).

Dimensional model (lengths in m, time in s):

* gap       h(r, t) = D(t) + r^2/(2R) + u(r, t) + a(r, t)   (D: height of the undeformed
  lowest point, u: quasi-static elastic deflection from the current pressure through the
  scene's compliance, a: ablated depth);
* film      dh/dt = (1/(12 eta r)) d/dr (r h^3 dP/dr) + e kappa dT / (rho_v L h),  P = 0 at
  the outer edge (e = 1 with evaporation; its steady form is the paper's Eq. 2);
* sphere    M D'' = int 2 pi r P dr - M g + F_s(t),   M = (4/3) pi R^3 rho_s;
* support   F_s = f W (a constant fraction), or a string lowered at speed S from the release
  height with stiffness K: F_s = max(0, W + K (H - S t - D)) (it carries the weight at the
  start and goes slack when the film takes it);
* ablation  da/dt = kappa dT / (rho_s L h) (optional).

In Hertzian units (r~ = r/l_H, h~ = h/delta_H, P~ = P/P_H) with the film time
T = eta l_H^2 / (delta_H^2 P_H) the film equation reads

    dh~/dt~ = (1/r~) d/dr~ (r~ h~^3/12 dP~/dr~) + e lam / h~,

the force balance  h0~'' = Gamma (3 int r~ P~ dr~ - 1 + s),  Gamma = g T^2 / delta_H (inertia),
and the ablation  a~' = eps lam / h~,  eps = rho_v / rho_s.  h0~ = D / delta_H is the
steady solver's rigid-body offset (Eq. S12).

Numerics: the same finite volumes and compliance as the steady film problem
(:class:`leidensweep.film.FilmProblem`); the unknowns of a step are the nodal pressures,
h0 and its rate V (the gap follows from the elastic relation h = h0 + base + G P + a).  Each
implicit step is a Newton solve with the exact Jacobian of the steady problem plus the
storage and inertia terms; variable-step BDF2 (BDF1 for the first step) with the local
error estimated from the predictor, and the ablated depth lagged inside a step's Newton
iteration (its coupling is of order eps = rho_v/rho_s).  Events: touchdown (min gap below the
contact height), rebound apex (V from up to down), settled (force balance, velocity and
gap rates below tolerances); a wall-time cap.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla

from .. import validity
from ..errors import ParameterError
from ..film import FilmProblem, reynolds_jacobian
from ..geometry import SPHERE
from ..mesh import make_mesh
from ..scales import Material, Scales
from ..settings import SolverSettings
from . import fem
from ..solution import Solution, neck_of

#: the quasi-static elasticity needs the film's time scale >= this many elastic transit times
MIN_QUASI_STATIC_RATIO = 10.0
#: A long run tells its progress this often [s of wall time].
PROGRESS_EVERY_S = 5.0


@dataclass(frozen=True)
class DropSettings:
    """Integrator settings (dimensionless unless stated)."""

    rtol: float = 1e-4            # local error per step, relative (gap, velocity)
    newton_tol: float = 1e-10     # max scaled residual of a step's Newton solve
    max_newton: int = 25
    max_steps: int = 200000
    max_time_s: float = 300.0     # wall-time cap of one run [s]
    settle_tol: float = 1e-5      # settled: |force balance|, |V|/(h omega) and gap rates below this
    frames: int = 48              # h(r, t), P(r, t) stored at about this many times
    start_force: float = 1e-3     # integration starts where the rigid squeeze force is this fraction of W
    dt_first: float = 1e-3        # first step, in units of the film time T
    stop_at: str = "settle"       # "settle": a float is decided when settled; "apex": at the first apex


@dataclass(frozen=True)
class DropScene:
    """What the experiment does (SI units)."""

    height: float = 1e-3              # release height of the lowest point [m]
    velocity: float = 0.0             # downward velocity at release [m/s]
    support_fraction: float = 0.0     # constant fraction of the weight carried by a support
    string_speed: float | None = None     # string lowered at this speed [m/s] ...
    string_stiffness: float | None = None  # ... with this stiffness [N/m]
    ablation: bool = False
    contact_height: float = 1e-6      # touchdown when the min gap falls below this [m]
    t_end: float = 1.0                # [s]
    inertia: bool | None = None       # None: on for a free drop, off (force balance) on a string
    evaporation: bool = True          # False: the squeeze film alone (drainage law)

    def __post_init__(self):
        def bad(name, value, allowed):
            raise ParameterError(name, value, allowed)

        if not (math.isfinite(self.height) and self.height > 0):
            bad("height", self.height, "release height of the lowest point [m], > 0")
        if not (math.isfinite(self.velocity) and self.velocity >= 0):
            bad("velocity", self.velocity, "downward approach velocity [m/s], >= 0")
        if not (math.isfinite(self.support_fraction) and 0 <= self.support_fraction < 1):
            bad("support-fraction", self.support_fraction, "0 <= F < 1 (F >= 1 leaves nothing to hold the"
                " sphere down)")
        if not (math.isfinite(self.contact_height) and 0 < self.contact_height < self.height):
            bad("contact-height", self.contact_height, f"0 < HC < the release height {self.height:g} m")
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            bad("t-end", self.t_end, "end time [s], > 0")
        if (self.string_speed is None) != (self.string_stiffness is None):
            bad("string-speed" if self.string_speed is None else "string-stiffness",
                None, "both --string-speed and --string-stiffness, or neither")
        if self.string_speed is not None:
            if not (math.isfinite(self.string_speed) and self.string_speed > 0):
                bad("string-speed", self.string_speed, "lowering speed [m/s], > 0")
            if not (math.isfinite(self.string_stiffness) and self.string_stiffness > 0):
                bad("string-stiffness", self.string_stiffness, "string stiffness [N/m], > 0")
            if self.support_fraction:
                bad("support-fraction", self.support_fraction, "0 with a string (the string is the support)")
            if self.velocity:
                bad("velocity", self.velocity, "0 with a string (the string sets the approach)")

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
class DropHistory:
    """Time series of a run (dimensionless: Hertzian units, time in T; see Units)."""

    t: np.ndarray
    h0: np.ndarray
    V: np.ndarray
    force: np.ndarray          # film force / weight
    support: np.ndarray        # support force / weight
    h_center: np.ndarray
    h_neck: np.ndarray
    r_neck: np.ndarray
    min_gap: np.ndarray
    kinetic: np.ndarray        # energies in units of W delta_H
    gravity: np.ndarray
    film_work: np.ndarray      # work done on the sphere by the film (cumulative)
    support_work: np.ndarray
    mass_error: np.ndarray     # per step: |storage - production + outflow| / (sum of their sizes)
    residual: np.ndarray       # per step: the accepted Newton residual (each row against its own terms)
    evaporated: np.ndarray     # cumulative vapour volume produced (Hertzian units: delta_H l_H^2)
    ablated: np.ndarray        # cumulative ablated volume
    frame_t: np.ndarray
    frame_h: np.ndarray        # (frames, nodes)
    frame_p: np.ndarray
    frame_a: np.ndarray


@dataclass(frozen=True)
class DropResult:
    """A run: its outcome, events, evidence and history."""

    outcome: str
    r: np.ndarray
    history: DropHistory
    units: Units | None
    t_touch: float = math.nan       # [T]
    t_settle: float = math.nan      # [T]
    t_apex: tuple = ()              # [T]
    t_start: float = 0.0            # free-fall time before the integration started [T]
    steps: int = 0
    rejected: int = 0
    newton_iterations: int = 0
    wall_time_s: float = 0.0
    message: str = ""
    lam: float = math.nan
    settings: dict = field(default_factory=dict)


class _Stepper:
    """BDF1/BDF2 steps of the drop system on one film problem."""

    def __init__(self, prob: FilmProblem, lam: float, Gamma: float, eps: float, scene_nd: dict,
                 st: DropSettings, sag: np.ndarray | None = None):
        self.prob, self.lam, self.Gamma, self.eps = prob, lam, Gamma, eps
        # The finite sphere's gravity sag (pinned top pole).  A support (a constant force or
        # the string) lifts the sphere as a whole, like a reduced weight, so the elastic load
        # is the film's pressure and the share f of the weight it carries: the sag enters as
        # sag f, a rank-one part of the compliance, and the pole carries no load at any
        # instant (zero for the half-space and rigid compliances, which carry no body load)
        self.sag = np.zeros(prob.n) if sag is None else np.asarray(sag, float)
        self.G = prob.G + np.outer(self.sag, prob.w / prob.target)
        self.nd, self.st = scene_nd, st
        self.m = prob.m
        self.area = prob.rey.area
        self.e = 1.0 if scene_nd["evaporation"] else 0.0
        self.inertia = scene_nd["inertia"]
        self.ablation = scene_nd["ablation"]
        self._lu = None  # (LU factors, c0): a chord Newton reuses them across iterations and steps
        self.last_residual = 0.0

    def support(self, t: float, h0: float) -> tuple[float, float]:
        """(support force / W, its derivative in h0)."""
        nd = self.nd
        if nd["string_speed"] is None:
            return nd["support_fraction"], 0.0
        s = 1.0 + nd["string_stiffness"] * (nd["height"] - nd["string_speed"] * t - h0)
        return (s, -nd["string_stiffness"]) if s > 0 else (0.0, 0.0)

    def gap(self, P, h0, a, t):
        return h0 + self.prob.base + self.G @ P + a

    def force(self, P) -> float:
        return float(self.prob.w @ P) / self.prob.target

    def rates(self, P, h0, V, a, t, k: "_History"):
        """(dh/dt, dh0/dt, dV/dt) by the step's BDF formula, from the increments over the step
        (h - h_n = (h0 - h0_n) + G (P - P_n) + (a - a_n)): far out the gap is ~1e4 and
        differencing gaps would lose the increments to round-off."""
        dh = (h0 - k.h0) + self.G @ (P - k.P) + (a - k.a)
        return (k.c0 * dh - k.c2 * k.dh, k.c0 * (h0 - k.h0) - k.c2 * k.dh0, k.c0 * (V - k.V) - k.c2 * k.dV)

    def residual(self, P, h0, V, a, t, k: "_History"):
        """Scaled residual: Reynolds rows with storage, the kinematics and the force balance."""
        prob, lam = self.prob, self.lam
        h = self.gap(P, h0, a, t)
        hdot, h0dot, Vdot = self.rates(P, h0, V, a, t, k)
        R = np.empty(self.m + 2)
        R[: self.m] = prob.rey.residual(h, P, lam) - (1.0 - self.e) - h[: self.m] * hdot[: self.m] / lam
        R[self.m] = h0dot - V
        s, _ = self.support(t, h0)
        R[self.m + 1] = (Vdot / self.Gamma if self.inertia else 0.0) - (self.force(P) - 1.0 + s)
        return R, h, hdot

    def jacobian(self, P, h0, a, t, k: "_History", h, hdot):
        prob, lam, m, c0 = self.prob, self.lam, self.m, k.c0
        dP, (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
        hd = hd - (c0 * h[:m] + hdot[:m]) / lam  # the storage term h dh/dt / lam
        J = np.zeros((m + 2, m + 2))
        reynolds_jacobian(J, dP, (hl, hd, hu), self.G)  # the steady rows, with the storage
        _, ds = self.support(t, h0)
        J[m, m], J[m, m + 1] = c0, -1.0     # h0' = V
        J[m + 1, :m] = -prob.w[:m] / prob.target
        J[m + 1, m] = -ds
        J[m + 1, m + 1] = c0 / self.Gamma if self.inertia else 0.0
        return J

    def row_scale(self, h, P, hdot) -> np.ndarray:
        """The size of each row's own terms: far out the gap is large and its flux and storage
        terms dwarf the O(1) evaporation term, so a residual is judged against them (row
        scaling changes no Newton step, only when a step counts as converged)."""
        m, lam = self.m, self.lam
        q = np.abs(self.prob.rey.fluxes(h, P))
        flux = np.concatenate(([0.0], q))[:m] + q[:m]
        out = np.ones(m + 2)
        out[:m] = 1.0 + h[:m] * (flux / self.area[:m] + np.abs(hdot[:m])) / lam
        return out

    def solve_step(self, y0, t, k: "_History"):
        """Newton for one step from the guess y0 = (P, h0, V); returns (P, h0, V, a, h, hdot,
        iterations) or None when it fails."""
        P, h0, V = y0
        st = self.st
        a = k.a
        step_rel = np.inf
        rn_prev = None
        for it in range(1, st.max_newton + 1):
            if self.ablation:  # lagged: a's coupling to the step is O(eps)
                h = self.gap(P, h0, a, t)
                a = k.a + (self.eps * self.lam * self.e / np.maximum(h, 1e-300) + k.c2 * k.da) / k.c0
            R, h, hdot = self.residual(P, h0, V, a, t, k)
            if not np.all(np.isfinite(R)) or np.any(h <= 0):
                return None
            rn = float(np.max(np.abs(R) / self.row_scale(h, P, hdot)))
            if rn < st.newton_tol or (step_rel < 1e-13 and rn < math.sqrt(st.newton_tol)):
                self.last_residual = rn
                return P, h0, V, a, h, hdot, it - 1
            # chord Newton: the last factorisation while it converges fast and the step's c0 is
            # close to the one it was made with; a fresh exact Jacobian otherwise
            fresh = (self._lu is None or abs(self._lu[1] / k.c0 - 1.0) > 0.3
                     or (rn_prev is not None and rn > 0.3 * rn_prev))
            if fresh:
                try:
                    J = self.jacobian(P, h0, a, t, k, h, hdot)
                    self._lu = (sla.lu_factor(J, check_finite=False), k.c0)
                except (ValueError, sla.LinAlgError):
                    return None
            rn_prev = rn
            dx = sla.lu_solve(self._lu[0], -R, check_finite=False)
            dP = np.zeros_like(P)
            dP[: self.m] = dx[: self.m]
            dh = self.G @ dP + dx[self.m]
            alpha = 1.0
            neg = dh < 0
            if np.any(neg):  # positivity: a gap may shrink by at most half in one iteration
                alpha = min(1.0, float(np.min(0.5 * h[neg] / -dh[neg])))
            P, h0, V = P + alpha * dP, h0 + alpha * dx[self.m], V + alpha * dx[self.m + 1]
            step_rel = alpha * float(np.max(np.abs(dh) / h))
        R, h, hdot = self.residual(P, h0, V, a, t, k)
        self.last_residual = float(np.max(np.abs(R) / self.row_scale(h, P, hdot))) if np.all(h > 0) else math.inf
        ok = bool(np.all(np.isfinite(R)) and np.all(h > 0) and self.last_residual < math.sqrt(st.newton_tol))
        return (P, h0, V, a, h, hdot, st.max_newton) if ok else None


@dataclass(frozen=True)
class _History:
    """What a BDF step needs of the past: the last state and the increments of the step
    before it, with the step's coefficients y' ~ c0 (y - y_n) - c2 (y_n - y_{n-1})."""

    c0: float
    c2: float
    P: np.ndarray
    h0: float
    V: float
    a: np.ndarray
    dh: np.ndarray
    dh0: float
    dV: float
    da: np.ndarray


def _bdf(dt: float, dt_prev: float | None):
    """Coefficients (c0, c1, c2) of y' ~ c0 y_{n+1} + c1 y_n + c2 y_{n-1} (BDF1 without dt_prev)."""
    if dt_prev is None:
        return 1.0 / dt, -1.0 / dt, 0.0
    w = dt / dt_prev
    c0 = (1.0 + 2.0 * w) / (dt * (1.0 + w))
    c2 = w * w / (dt * (1.0 + w))
    return c0, -(c0 + c2), c2


@dataclass
class _State:
    """The integrator's current state and the increments of the step that led to it."""

    t: float
    P: np.ndarray
    h0: float
    V: float
    a: np.ndarray
    h: np.ndarray
    inc: tuple          # (dh, dh0, dV, da, dP) of the last step (zeros at the start)
    f: float = 0.0      # film force / W
    s: float = 0.0      # support force / W


class _Integrator:
    """The time loop of :func:`integrate`: steps with error control, bookkeeping, events."""

    SERIES = ("t", "h0", "V", "force", "support", "h_center", "h_neck", "r_neck", "min_gap", "kinetic",
              "gravity", "film_work", "support_work", "mass_error", "residual", "evaporated", "ablated")

    def __init__(self, sp: _Stepper, nd: dict, st: DropSettings, fixed_dt):
        self.sp, self.nd, self.st, self.fixed_dt = sp, nd, st, fixed_dt
        self.hist = {k: [] for k in self.SERIES}
        self.frames = {"t": [], "h": [], "p": [], "a": []}
        t_end = nd["t_end"]
        # frames at log-spaced times (the fast start) and at even times (a slow deposition)
        self.frame_times = (np.union1d(np.geomspace(max(st.dt_first, t_end * 1e-6), t_end, st.frames // 2),
                                       np.linspace(t_end / (st.frames // 2), t_end, st.frames // 2))
                            if t_end > 0 else [])
        self.next_frame = 0
        self.W_film = self.W_sup = self.evap = self.abl = 0.0
        self.steps = self.rejected = self.newton_its = 0
        self.apexes: list = []
        self.t_touch = self.t_settle = math.nan
        self.dt_prev = None
        self.err = 1.0

    def record(self, x: _State, merr: float) -> None:
        sp, H = self.sp, self.hist
        hn, rn = neck_of(sp.prob.r, x.h)
        vals = (x.t, x.h0, x.V, x.f, x.s, float(x.h[0]), hn, rn, float(np.min(x.h)),
                x.V * x.V / (2.0 * sp.Gamma) if self.nd["inertia"] else 0.0, x.h0, self.W_film, self.W_sup, merr,
                sp.last_residual, self.evap, self.abl)
        for k, v in zip(self.SERIES, vals):
            H[k].append(v)

    def frame(self, x: _State) -> None:
        for k, v in (("t", x.t), ("h", x.h.copy()), ("p", x.P.copy()), ("a", x.a.copy())):
            self.frames[k].append(v)

    def try_step(self, x: _State, dt: float):
        """(new state, hdot, rejected-step factor): the step's state, or None and the factor
        to shrink dt by when Newton failed or the local error was too large."""
        sp, st, nd = self.sp, self.st, self.nd
        two = self.dt_prev is not None  # BDF2 (else BDF1, the first step)
        c0, _, c2 = _bdf(dt, self.dt_prev)
        inc = x.inc
        k = _History(c0, c2, x.P, x.h0, x.V, x.a, inc[0], inc[1], inc[2], inc[3])
        w = dt / self.dt_prev if two else 0.0
        # Newton's guess: the linear extrapolation (the first step: the velocity)
        guess = (x.P + w * inc[4], x.h0 + (w * inc[1] if two else dt * x.V), x.V + w * inc[2])
        res = sp.solve_step(guess, x.t + dt, k)
        if res is None:
            return None, None, 0.25
        P, h0, V, a, h, hdot, its = res
        self.newton_its += its
        dh = (h0 - x.h0) + sp.G @ (P - x.P) + (a - x.a)  # the increment, without cancellation
        if self.fixed_dt is None:
            # local error: distance from the explicit (linear) predictor, for BDF2 ~ C |y - y_pred|;
            # BDF1: about half the change over the step
            C = 0.2 if two else 0.5
            err = C * float(np.max(np.abs(dh - w * inc[0]) / (st.rtol * h)))
            if nd["inertia"]:  # V is a state; without inertia it follows the force balance
                vscale = max(abs(V), abs(x.V), nd["v_scale"])
                err = max(err, C * abs((V - x.V) - w * inc[2]) / (st.rtol * vscale))
            if err > 1.0 and dt > 1e-14:
                return None, None, max(0.2, 0.9 * err ** (-1.0 / 3.0))
            self.err = err
        new = _State(x.t + dt, P, h0, V, a, h, (dh, h0 - x.h0, V - x.V, a - x.a, P - x.P), sp.force(P),
                     sp.support(x.t + dt, h0)[0])
        return new, hdot, None

    def accept(self, x: _State, new: _State, hdot, dt: float) -> None:
        """Works, the vapour balance of the step, evaporated and ablated volumes, the record."""
        sp, m, area = self.sp, self.sp.m, self.sp.area
        dh0 = new.h0 - x.h0
        self.W_film += 0.5 * (new.f + x.f) * dh0
        self.W_sup += 0.5 * (new.s + x.s) * dh0
        prod = float(np.sum(sp.e * sp.lam * area[:m] / new.h[:m]))
        stor = float(np.sum(area[:m] * hdot[:m]))
        q_out = -float(sp.prob.rey.fluxes(new.h, new.P)[-1])
        # relative to the size of the terms balanced (a Newton tolerance per row)
        merr = abs(stor - prod + q_out) / max(prod + float(np.sum(area[:m] * np.abs(hdot[:m]))) + abs(q_out),
                                              1e-300)
        self.evap += 0.5 * dt * (prod + self.rate_prev)  # the trapezoid rule of the production rate
        self.rate_prev = prod
        self.abl = float(np.sum(area[:m] * new.a[:m]))
        self.steps += 1
        self.record(new, merr)
        while self.next_frame < len(self.frame_times) and new.t >= self.frame_times[self.next_frame] * (1 - 1e-12):
            self.frame(new)
            self.next_frame += 1

    def event(self, x: _State, new: _State, hdot, dt: float):
        """(outcome, message) when the run ends at this step, else None."""
        nd, st = self.nd, self.st
        hm = float(np.min(new.h))
        if hm < nd["contact_height"]:
            hp = float(np.min(x.h))
            frac = (hp - nd["contact_height"]) / (hp - hm) if hp > hm else 1.0
            self.t_touch = x.t + frac * dt
            return "touch", "min gap below the contact height"
        if nd["inertia"] and x.V > 0.0 >= new.V:
            self.apexes.append(x.t + dt * x.V / (x.V - new.V) if x.V != new.V else new.t)
            if st.stop_at == "apex":
                return "float", "rebound apex reached without touching (stop_at = apex)"
        # settled: the support steady (constant, or the string slack), the forces balanced and
        # the motion slow against the float's own rate (its oscillation, or without inertia
        # the squeeze-film relaxation of the flattened underbelly, (16/9) h~(0)^2 per T)
        h = new.h
        omega = math.sqrt(4.0 * self.sp.Gamma / h[0]) if nd["inertia"] else 16.0 / 9.0 * h[0] ** 2
        if ((nd["string_speed"] is None or new.s == 0.0) and abs(new.f - 1.0 + new.s) < st.settle_tol
                and abs(new.V) < st.settle_tol * h[0] * omega
                and float(np.max(np.abs(hdot) / h)) < st.settle_tol * omega):
            self.t_settle = new.t
            return "float", "settled on the film"
        return None

    def run(self, x: _State, t0w: float, progress=None):
        st, t_end = self.st, self.nd["t_end"]
        told = t0w
        self.rate_prev = float(np.sum(self.sp.e * self.sp.lam * self.sp.area[: self.sp.m] / x.h[: self.sp.m]))
        self.record(x, 0.0)
        dt = self.fixed_dt if self.fixed_dt is not None else st.dt_first * min(1.0, max(x.h[0], 1e-6))
        while True:
            if time.perf_counter() - t0w > st.max_time_s:
                return x, "failed", f"time cap of {st.max_time_s} s reached at t = {x.t:.4g} T"
            if self.steps >= st.max_steps:
                return x, "failed", f"step cap of {st.max_steps} reached at t = {x.t:.4g} T"
            if x.t >= t_end * (1 - 1e-12):
                return x, "running", "t_end reached before touchdown or settling"
            if progress is not None and time.perf_counter() - told > PROGRESS_EVERY_S:
                told = time.perf_counter()
                progress(x.t, self.steps, float(np.min(x.h)))
            dt = min(dt, t_end - x.t)
            new, hdot, shrink = self.try_step(x, dt)
            if new is None:
                if (self.fixed_dt is not None and shrink == 0.25) or dt < 1e-14:
                    return x, "failed", f"a step's Newton solve failed at t = {x.t:.4g} T (dt = {dt:.3g})"
                dt *= shrink
                self.rejected += 1
                continue
            self.accept(x, new, hdot, dt)
            ended = self.event(x, new, hdot, dt)
            x = new
            if ended:
                return x, *ended
            self.dt_prev = dt
            if self.fixed_dt is None:
                dt *= min(2.0, max(0.5, 0.9 * max(self.err, 1e-10) ** (-1.0 / 3.0)))


def integrate(prob: FilmProblem, lam: float, Gamma: float, eps: float, nd: dict, y_start: dict,
              st: DropSettings = DropSettings(), fixed_dt: float | None = None,
              sag: np.ndarray | None = None, progress=None) -> DropResult:
    """Integrate the drop system from y_start = {h0, V, t, optionally P} (Hertzian units) to
    nd["t_end"].

    nd holds the non-dimensional scene: height, string_speed, string_stiffness,
    support_fraction, contact_height, t_end, inertia, evaporation, ablation, v_scale.
    fixed_dt: constant steps (no error control), for convergence studies.
    progress: callable(t, steps, min gap) (Hertzian units), told every PROGRESS_EVERY_S of
    wall time, so that a long run is not silent.
    """
    t0w = time.perf_counter()
    sp = _Stepper(prob, lam, Gamma, eps, nd, st, sag)
    n = prob.n
    P = np.array(y_start["P"], float) if "P" in y_start else np.zeros(n)  # default: no load yet
    a = np.zeros(n)
    h0, V, t = float(y_start["h0"]), float(y_start["V"]), float(y_start.get("t", 0.0))
    x = _State(t, P, h0, V, a, sp.gap(P, h0, a, t), (np.zeros(n), 0.0, 0.0, np.zeros(n), np.zeros(n)),
               sp.force(P), sp.support(t, h0)[0])
    it = _Integrator(sp, nd, st, fixed_dt)
    x, outcome, msg = it.run(x, t0w, progress)
    if not it.frames["t"] or it.frames["t"][-1] != x.t:  # the last state as a frame
        it.frame(x)
    H = {k: np.asarray(v, dtype=float) for k, v in it.hist.items()}
    fr = it.frames
    history = DropHistory(**H, frame_t=np.asarray(fr["t"]), frame_h=np.asarray(fr["h"]),
                          frame_p=np.asarray(fr["p"]), frame_a=np.asarray(fr["a"]))
    return DropResult(outcome=outcome, r=prob.r.copy(), history=history, units=None, t_touch=it.t_touch,
                      t_settle=it.t_settle, t_apex=tuple(it.apexes), steps=it.steps, rejected=it.rejected,
                      newton_iterations=it.newton_its, wall_time_s=time.perf_counter() - t0w, message=msg, lam=lam)


@dataclass(frozen=True)
class Compliance:
    """How the underbelly deflects under the film pressure during a drop: its film problem
    on the steady mesh (and the finite sphere's gravity sag, see _Stepper) and the l_H/R
    limit of its validity."""

    name: str
    build: object          # (lam, l_H/R, nu, settings) -> (FilmProblem, sag or None)
    warnings: object       # l_H/R -> list of validity warnings

    def problem(self, lam, lH_over_R, nu, settings):
        return self.build(lam, lH_over_R, nu, settings)


def _halfspace_problem(lam, lH_over_R, nu, settings):
    r = make_mesh(lam, settings.mesh, SPHERE)
    return FilmProblem.halfspace(r, SPHERE), None


def _rigid_problem(lam, lH_over_R, nu, settings):
    r = make_mesh(lam, settings.mesh, SPHERE)
    return FilmProblem(r, np.zeros((r.size, r.size)), SPHERE.base(r), SPHERE), None


def _fem_problem(lam, lH_over_R, nu, settings):
    # the steady base is the exact sphere plus the sag under the whole weight: the sag apart
    full = fem.corrected_problem(lam, lH_over_R, nu, settings)[0]
    rho = full.r * lH_over_R
    sphere = (1.0 - np.sqrt(1.0 - rho**2)) / lH_over_R**2
    return FilmProblem(full.r, full.G, sphere, SPHERE), full.base - sphere


HALFSPACE_COMPLIANCE = Compliance("halfspace", _halfspace_problem, validity.halfspace_warnings)
FEM_COMPLIANCE = Compliance("fem", _fem_problem, validity.fem_warnings)
RIGID_COMPLIANCE = Compliance("rigid", _rigid_problem, lambda lr: [])


def film_problem(compliance: str, lam: float, lH_over_R: float, nu: float, settings):
    """(film problem, gravity sag) of a drop with the named compliance: the half-space kernel
    ("halfspace"), the finite sphere's corrected compliance ("fem") or none ("rigid")."""
    return compliance_of(compliance).problem(lam, lH_over_R, nu, settings)


#: the compliances a drop can use, by name
COMPLIANCES = {c.name: c for c in (HALFSPACE_COMPLIANCE, FEM_COMPLIANCE, RIGID_COMPLIANCE)}


def compliance_of(name: str) -> Compliance:
    """The compliance of a name; unknown names are refused here."""
    try:
        return COMPLIANCES[name]
    except (KeyError, TypeError):
        raise ParameterError("compliance", name, " | ".join(COMPLIANCES)) from None


def start_state(units: Units, scene: DropScene, st: DropSettings) -> tuple[float, float, float]:
    """(D, downward speed, free-fall time) where the integration starts, all SI.

    Far from the plate the film force is negligible: the sphere falls freely from the release
    height H (at V) until the rigid squeeze force 6 pi eta R^2 v / D reaches `start_force` of
    its weight; the integration starts there, at the speed of the free fall.  A string-held
    sphere starts at H at rest (the string carries it), as does a release below that point."""
    m = units.material
    W = units.scales.F
    if scene.string or not scene.with_inertia:  # held, or in force balance (no free fall)
        return scene.height, 0.0, 0.0
    c = 6.0 * math.pi * m.eta * m.R**2 / (st.start_force * W)
    g_eff = m.g * (1.0 - scene.support_fraction)
    D = scene.height
    for _ in range(60):  # D = c v(D), v(D)^2 = V^2 + 2 g_eff (H - D): a contraction
        v = math.sqrt(scene.velocity**2 + 2.0 * g_eff * max(scene.height - D, 0.0))
        D_new = min(scene.height, max(c * v, 1e-12))
        if abs(D_new - D) <= 1e-12 * scene.height:
            break
        D = D_new
    v = math.sqrt(scene.velocity**2 + 2.0 * g_eff * max(scene.height - D, 0.0))
    t_fall = (v - scene.velocity) / g_eff if g_eff > 0 and scene.height > D else 0.0
    return D, v, t_fall


def run(material: Material, scale: Scales, scene: DropScene, compliance: str = "halfspace",
        settings=None, drop_settings: DropSettings = DropSettings(), fixed_dt: float | None = None,
        progress=None) -> DropResult:
    """One drop (dimensional scene; see the module docstring).  Returns a DropResult in
    Hertzian units with its Units attached (times in T, lengths in delta_H and l_H).
    progress: callable(str), told the simulated time, steps and gap every few seconds."""
    st = settings or SolverSettings()
    u = Units.of(material, scale)
    lam = scale.lam
    prob, sag = film_problem(compliance, lam, scale.lH_over_R, material.nu, st)
    D, v, t_fall = start_state(u, scene, drop_settings)
    dH, T = scale.delta_H, u.T
    h_est = (6.0 * lam) ** 0.25 if lam < 1.0 else SPHERE.h0_rigid(lam)
    # the velocity scale of the error control: the float's oscillation speed (or, without
    # inertia, the rigid drainage rate 1/9 per T) at an estimate of its gap
    omega = math.sqrt(4.0 * u.Gamma / h_est) if scene.with_inertia else 1.0 / 9.0
    nd = {"height": scene.height / dH, "string_speed": None if not scene.string else scene.string_speed * T / dH,
          "string_stiffness": None if not scene.string else scene.string_stiffness * dH / scale.F,
          "support_fraction": scene.support_fraction, "contact_height": scene.contact_height / dH,
          "t_end": max(scene.t_end / T - t_fall / T, 0.0), "inertia": scene.with_inertia,
          "evaporation": scene.evaporation, "ablation": scene.ablation,
          "v_scale": max(v * T / dH, 1e-3 * h_est * omega)}
    tell = None
    if progress is not None:
        def tell(t, steps, gap):
            progress(f"t = {(t * T + t_fall) * 1e3:.4g} ms of {scene.t_end * 1e3:.4g} ms, {steps} steps,"
                     f" min gap {gap * dH * 1e6:.4g} um")
    res = integrate(prob, lam, u.Gamma, u.eps, nd, {"h0": D / dH, "V": -v * T / dH}, drop_settings, fixed_dt,
                    sag, tell)
    return replace(res, units=u, t_start=t_fall / T)


@dataclass(frozen=True)
class DropRun:
    """A drop in SI units: the outcome, its times, the final state, validity and evidence
    (what `leidensweep drop` prints and saves; the run itself in `result`)."""

    result: DropResult
    scene: DropScene
    compliance: str
    warnings: tuple = ()

    @property
    def units(self) -> Units:
        return self.result.units

    def _s(self, t_nd: float) -> float:
        """Time since release [s] of a time in film units of the integration."""
        return (t_nd + self.result.t_start) * self.units.T if math.isfinite(t_nd) else math.nan

    @property
    def outcome(self) -> str:
        return self.result.outcome

    @property
    def t_touch(self) -> float:
        return self._s(self.result.t_touch)

    @property
    def t_settle(self) -> float:
        return self._s(self.result.t_settle)

    @property
    def time_s(self) -> np.ndarray:
        return (self.result.history.t + self.result.t_start) * self.units.T

    @property
    def min_gap_m(self) -> float:
        return float(np.min(self.result.history.min_gap)) * self.units.scales.delta_H

    @property
    def quasi_static_ratio(self) -> float:
        """Shortest time scale of the gap motion, min h(0)/|dh(0)/dt| over the run, against the
        elastic wave transit time R/sqrt(E/rho_s); the quasi-static elasticity needs >= 10."""
        H = self.result.history
        if H.t.size < 2:
            return math.inf
        rate = np.abs(np.diff(H.h_center) / np.diff(H.t))
        hc = 0.5 * (H.h_center[1:] + H.h_center[:-1])
        with np.errstate(divide="ignore"):
            t_film = float(np.min(np.where(rate > 0, hc / rate, np.inf))) * self.units.T
        return t_film / self.units.elastic_transit_s

    @property
    def energy_error(self) -> float:
        """|kinetic + gravitational - film work - support work| change over the run, in units
        of the largest of those terms (the trapezoid rule of the works: O(dt^2))."""
        H = self.result.history
        total = H.kinetic + H.gravity - H.film_work - H.support_work
        big = max(float(np.max(np.abs(H.kinetic))), float(np.ptp(H.gravity)), 1e-300)
        return float(np.max(np.abs(total - total[0]))) / big

    @property
    def valid(self) -> bool:
        return not self.warnings

    def solution(self) -> Solution:
        """The run as a steady-contract result: the final profiles (Hertzian units) and the
        outcome, event times [s], min gap [m] and evidence as extras; its validity its own."""
        r, H = self.result, self.result.history
        extras = {"outcome": r.outcome, "t_touch": self.t_touch, "t_settle": self.t_settle,
                  "min_gap_m": self.min_gap_m, "steps": float(r.steps),
                  "supported_fraction": float(H.force[-1]), "quasi_static_ratio": self.quasi_static_ratio,
                  "energy_error": self.energy_error}
        return Solution(lam=r.lam, r=r.r, h=H.frame_h[-1], p=H.frame_p[-1], h0=float(H.h0[-1]), model="drop",
                        converged=r.outcome in ("touch", "float", "running"), iterations=r.newton_iterations,
                        residual=float(np.max(H.residual)), mass_error=float(np.max(H.mass_error)),
                        wall_time_s=r.wall_time_s, message=r.message, settings={"compliance": self.compliance},
                        warnings=self.warnings, valid=not self.warnings, extras=extras)

    def final(self) -> dict:
        H, sc = self.result.history, self.units.scales
        return {"h_center_m": float(H.h_center[-1]) * sc.delta_H, "h_neck_m": float(H.h_neck[-1]) * sc.delta_H,
                "r_neck_m": float(H.r_neck[-1]) * sc.l_H, "D_m": float(H.h0[-1]) * sc.delta_H,
                "supported_fraction": float(H.force[-1]), "support_fraction": float(H.support[-1])}

    def summary(self) -> dict:
        """The JSON contract of `leidensweep drop --format json` (docs/datasets.md)."""
        r = self.result
        out = {"outcome": r.outcome, "t_touch": self.t_touch, "t_settle": self.t_settle,
               "t_apex": [self._s(t) for t in r.t_apex], "min_gap_m": self.min_gap_m, "steps": r.steps,
               "rejected_steps": r.rejected, "newton_iterations": r.newton_iterations,
               "wall_time_s": r.wall_time_s, "final": self.final(), "lam": r.lam, "compliance": self.compliance,
               "quasi_static_ratio": self.quasi_static_ratio, "energy_error": self.energy_error,
               "mass_error_max": float(np.max(r.history.mass_error)), "valid": self.valid,
               "warnings": list(self.warnings), "message": r.message,
               "film_time_s": self.units.T, "elastic_transit_s": self.units.elastic_transit_s}
        return _finite(out)


def _finite(v):
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def sphere_mode(prob: FilmProblem, lam: float, Gamma: float, P: np.ndarray, h0: float,
                sag: np.ndarray | None = None) -> complex:
    """The sphere's mode mu (in 1/T; delta y ~ exp(mu t)) of the drop system linearised about
    a steady float (P, h0): the film as a frequency-dependent spring and dashpot.

    Linearised film rows (the steady problem's Jacobian J through the elastic gap, against
    the storage (h/lam)(G dP + dh0)):  (J_P - mu S_P) dP = -(J_h0 - mu S_h0) dh0, so the film
    force answers  df(mu) = K(mu) dh0,  K(mu) = w.dP/target; the sphere,
    mu^2 dh0 = Gamma df, gives the characteristic equation  mu^2 = Gamma K(mu), solved by the
    secant method from the quasi-static oscillator mu = i sqrt(-Gamma K(0)).  Re mu > 0: the
    float is unstable (a self-excited oscillation)."""
    m = prob.m
    G = prob.G + (np.zeros((prob.n, prob.n)) if sag is None else np.outer(sag, prob.w / prob.target))
    h = h0 + prob.base + G @ P
    (pl, pd, pu), (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
    T = np.zeros((m, prob.n))  # dR/dh (tridiagonal, rows 0..m-1)
    idx = np.arange(m)
    T[idx, idx] = hd
    T[idx[1:], idx[1:] - 1] = hl[1:]
    T[idx, idx + 1] = hu
    JP = T @ G[:, :m]
    JP[idx, idx] += pd
    JP[idx[1:], idx[:-1]] += pl[1:]
    JP[idx[:-1], idx[1:]] += pu[:-1]
    Jh = T.sum(axis=1)
    SP = (h[:m] / lam)[:, None] * G[:m, :m]
    Sh = h[:m] / lam
    wt = prob.w[:m] / prob.target

    def K(mu):
        return complex(wt @ np.linalg.solve(JP - mu * SP, -(Jh - mu * Sh)))

    def F(mu):
        return mu * mu - Gamma * K(mu)

    k0 = K(0.0).real
    mu0 = 1j * math.sqrt(-Gamma * k0) if k0 < 0 else math.sqrt(Gamma * k0)
    mu1 = mu0 * (1.0 + 1e-3)
    f0, f1 = F(mu0), F(mu1)
    for _ in range(50):
        if f1 == f0:
            break
        mu2 = mu1 - f1 * (mu1 - mu0) / (f1 - f0)
        mu0, f0, mu1, f1 = mu1, f1, mu2, F(mu2)
        if abs(mu1 - mu0) <= 1e-13 * abs(mu1):
            break
    return complex(mu1)


def run_scene(material: Material, scale: Scales, scene: DropScene, compliance: str = "halfspace",
              settings: SolverSettings | None = None, drop_settings: DropSettings = DropSettings(),
              progress=None) -> DropRun:
    """One drop, judged: the run with the warnings of its assumptions -- quasi-static
    elasticity (the film time scale against the elastic transit time, >= 10), the
    compliance's l_H/R range, and a thin film at the closest approach."""
    res = run(material, scale, scene, compliance, settings, drop_settings, progress=progress)
    out = DropRun(res, scene, compliance)
    warns = []
    if out.quasi_static_ratio < MIN_QUASI_STATIC_RATIO:
        warns.append(f"film time scale / elastic transit time = {out.quasi_static_ratio:.3g} <"
                     f" {MIN_QUASI_STATIC_RATIO:g}: the gap moves too fast for quasi-static"
                     " elasticity (elastic inertia matters)")
    lr = scale.lH_over_R
    k = int(np.argmin(res.history.min_gap))  # the film is judged where it matters most
    slender = validity.slenderness(float(res.history.h_center[k]), scale.lam, lr)
    warns += compliance_of(compliance).warnings(lr) + validity.film_warnings(slender)
    return replace(out, warnings=tuple(warns))
