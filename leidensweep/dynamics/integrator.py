"""Time integration of the drop system: variable-step BDF2 (BDF1 for the first step) with the
local error estimated from the linear predictor (:class:`StepController`), a ringing sphere's
free flights between bounces propagated exactly (:class:`Flight`), the bookkeeping of works,
vapour balance and frames (:class:`Recorder`), and the events that end a run as trackers
(:class:`Touchdown`, :class:`Apex`, :class:`Settled`), checked after every step.

A run also stops at its caps (the wall time, the step count): outcome "stopped", with the
state it reached and which cap (docs/dynamics.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..coupling.compliance import Gap
from ..solution import neck_of
from .scene import DropSettings, NDScene, Outcome, StopAt, Units
from .system import DropSystem, History

#: A long run tells its progress this often [s of wall time].
PROGRESS_EVERY_S = 5.0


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
    r_contact: np.ndarray      # the largest radius with the gap below the contact height (0: none)
    kinetic: np.ndarray        # energies in units of W delta_H
    gravity: np.ndarray
    film_work: np.ndarray      # work done on the sphere by the film (cumulative)
    support_work: np.ndarray
    elastic: np.ndarray        # the ringing sphere's elastic energy: modes and static correction (else 0)
    contact_work: np.ndarray   # work done on the sphere by the contact law (cumulative)
    damping_work: np.ndarray   # energy dissipated by the gel's damping (cumulative)
    collocation_work: np.ndarray  # the load's work through the compliance's antisymmetric part (cumulative)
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
    flights: int = 0                # free flights propagated exactly (Flight)
    wall_time_s: float = 0.0
    message: str = ""
    lam: float = math.nan
    settings: dict = field(default_factory=dict)


def bdf(dt: float, dt_prev: float | None):
    """Coefficients (c0, c1, c2) of y' ~ c0 y_{n+1} + c1 y_n + c2 y_{n-1} (BDF1 without dt_prev)."""
    if dt_prev is None:
        return 1.0 / dt, -1.0 / dt, 0.0
    w = dt / dt_prev
    c0 = (1.0 + 2.0 * w) / (dt * (1.0 + w))
    c2 = w * w / (dt * (1.0 + w))
    return c0, -(c0 + c2), c2


@dataclass
class StepState:
    """The integrator's current state and the increments of the step that led to it."""

    t: float
    P: np.ndarray
    h0: float
    V: float
    a: np.ndarray
    h: np.ndarray
    inc: tuple          # (dh, dh0, dV, da, dP, dq) of the last step (zeros at the start)
    f: float = 0.0      # film (and contact) force / W
    s: float = 0.0      # support force / W
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))   # the solid's own state (a ringing sphere)


def no_increments(n: int, nq: int) -> tuple:
    """StepState.inc where no step led to the state (the start, a flight's sample)."""
    return np.zeros(n), 0.0, 0.0, np.zeros(n), np.zeros(n), np.zeros(nq)


@dataclass
class StepController:
    """The step size from the local error: err = C |y - y_pred| / (rtol scale), C = 0.2 for BDF2
    (0.5 for BDF1, about half the change over the step); a step with err > 1 is rejected and
    retried at max(0.2, 0.9 err^(-1/3)) of its size, an accepted one grows by
    0.9 err^(-1/3), within [0.5, 2]."""

    rtol: float
    v_scale: float
    inertia: bool
    err: float = 1.0

    def error(self, dh, pred_dh, h, dV, pred_dV, V, V_old, two: bool) -> float:
        C = 0.2 if two else 0.5
        err = C * float(np.max(np.abs(dh - pred_dh) / (self.rtol * h)))
        if self.inertia:  # V is a state; without inertia it follows the force balance
            vscale = max(abs(V), abs(V_old), self.v_scale)
            err = max(err, C * abs(dV - pred_dV) / (self.rtol * vscale))
        return err

    @staticmethod
    def shrink(err: float) -> float:
        return max(0.2, 0.9 * err ** (-1.0 / 3.0))

    def grow(self) -> float:
        return min(2.0, max(0.5, 0.9 * max(self.err, 1e-10) ** (-1.0 / 3.0)))


class Touchdown:
    """The min gap falls below the contact height: the time interpolated within the step."""

    def __init__(self):
        self.t = math.nan

    def __call__(self, it, x, new, hdot, dt):
        hm = float(np.min(new.h))
        if hm < it.nd.contact_height and math.isnan(self.t):
            hp = float(np.min(x.h))
            frac = (hp - it.nd.contact_height) / (hp - hm) if hp > hm else 1.0
            self.t = x.t + frac * dt
            if not it.sp.nq:   # a quasi-static sphere cannot lift off: the run ends here
                return Outcome.TOUCH, "min gap below the contact height"
        return None


class ContactEdge:
    """A ringing sphere's contact spreads past the nodes its contact law acts on (the film's
    uniform core, sized for the expected Hertz contact): beyond them nothing holds the gap
    open, so the run ends here, failed, with the reason, instead of shrinking its step to
    nothing on a collapsing gap."""

    def __call__(self, it, x, new, hdot, dt):
        sp = it.sp
        if not sp.nq or sp.mc >= sp.n:
            return None
        beyond = np.nonzero(new.h[sp.mc:] < it.nd.contact_height)[0]
        if beyond.size:
            r = float(sp.prob.r[sp.mc + beyond[-1]])
            return Outcome.FAILED, (f"the contact spread to r = {r:.3g} l_H, past the contact law's nodes"
                                    f" (r <= {float(sp.prob.r[sp.mc - 1]):.3g} l_H), at t = {new.t:.4g} T: an impact"
                                    " beyond the ringing sphere's range")
        return None


class Apex:
    """V changes from up to down (a rebound apex); ends the run with stop_at = apex.  A
    sphere lowered on a string has no rebound: its first wiggle on the string (a ringing
    sphere's modes start it) is no apex, and it is decided when it settles."""

    def __init__(self):
        self.times: list = []

    def __call__(self, it, x, new, hdot, dt):
        if it.nd.inertia and not it.nd.string and x.V > 0.0 >= new.V:
            self.times.append(x.t + dt * x.V / (x.V - new.V) if x.V != new.V else new.t)
            if it.st.stop_at is StopAt.APEX and len(self.times) >= it.st.bounces:
                if it.sp.nq and not math.isnan(it.touchdown.t):
                    return Outcome.TOUCH, f"touched and rebounded: apex {len(self.times)} reached (--bounces)"
                return Outcome.FLOAT, (f"rebound apex {len(self.times)} reached without touching (stop_at = apex,"
                                       " --bounces)")
        return None


class Settled:
    """The support steady (constant, or the string slack), the forces balanced and the motion
    slow against the float's own rate: its oscillation, or without inertia the squeeze-film
    relaxation of the flattened underbelly, (16/9) h~(0)^2 per T."""

    def __init__(self):
        self.t = math.nan

    def __call__(self, it, x, new, hdot, dt):
        nd, tol, h = it.nd, it.st.settle_tol, new.h
        omega = math.sqrt(4.0 * it.sp.Gamma / h[0]) if nd.inertia else 16.0 / 9.0 * h[0] ** 2
        if ((not nd.string or new.s == 0.0) and abs(new.f - 1.0 + new.s) < tol
                and abs(new.V) < tol * h[0] * omega and float(np.max(np.abs(hdot) / h)) < tol * omega):
            self.t = new.t
            if new.f < 0.5:   # a support carries the most of the weight
                return Outcome.FLOAT, (f"settled in force balance, the film carrying {100 * new.f:.3g} % of the"
                                       " weight and the support the rest")
            return Outcome.FLOAT, "settled on the film"
        return None


class Flight:
    """A ringing sphere's free flight, propagated exactly instead of stepped.

    Once the sphere has lifted off (rising, no gap below the contact height) to where the
    rigid sphere's squeeze force, squeeze |V| / D of its net weight, and the film's own force
    are below `start_force` of it, as where a release's integration starts
    (run.start_state), the film and the contact are dropped: the rigid motion is
    ballistic under the net weight, D = D_0 + V_0 t - Gamma (1 - s) t^2 / 2, and each mode
    rings as a free damped oscillator (ElasticDropSystem.free_flight).  The flight ends back
    at the height it began, falling as fast as it rose (the film's force is then that small
    again), or at t_end; the steps resume there from rest of the film (P = 0).  In flight
    the steps would follow the modes' ringing (about 40 a period of the lowest mode, 4 ms for
    the worked sphere) over the whole flight.  Recorded at SAMPLES even times, the apex and
    the frame times; constant-step runs (the convergence studies) step every flight."""

    #: samples of a flight's history (besides its apex and frame times)
    SAMPLES = 32

    def __init__(self, sp, nd: NDScene, st: DropSettings, fixed_dt):
        self.sp = sp
        self.on = bool(sp.nq) and nd.inertia and not nd.string and st.exact_flight and fixed_dt is None
        self.g = sp.Gamma * (1.0 - nd.support_fraction)   # the net weight's deceleration [delta_H / T^2]
        self.limit = st.start_force * (1.0 - nd.support_fraction)
        self.start_force, self.squeeze, self.hc = st.start_force, nd.squeeze, nd.contact_height
        self.t_end = nd.t_end
        self.count = 0

    def begins(self, x: StepState) -> bool:
        # the film's own force alone is not enough: it passes through 0 as a compression
        # ends, where the suction of the lift-off begins
        return (self.on and self.g > 0.0 and x.V > 0.0 and x.t < self.t_end * (1 - 1e-12)
                and self.squeeze * x.V < self.start_force * x.h0 and abs(x.f) < self.limit
                and float(np.min(x.h)) > self.hc)

    def times(self, x: StepState, frame_times) -> np.ndarray:
        """The sample times of the flight that begins at x (after x.t, its last t_end or its return)."""
        t1 = min(x.t + 2.0 * x.V / self.g, self.t_end)
        ts = np.linspace(x.t, t1, self.SAMPLES + 1)[1:]
        apex = x.t + x.V / self.g
        extra = [f for f in frame_times if x.t < f < t1] + ([apex] if apex < t1 else [])
        return np.union1d(ts, extra)

    def state(self, x: StepState, t: float) -> tuple[StepState, np.ndarray]:
        """(state, dh/dt) at time t of the flight that began at x."""
        sp, tau = self.sp, t - x.t
        q, hdot_modes = sp.free_flight(x.q, tau)
        h0, V = x.h0 + x.V * tau - 0.5 * self.g * tau * tau, x.V - self.g * tau
        P = np.zeros_like(x.P)
        h = sp.gap(P, h0, x.a, q)
        return (StepState(t, P, h0, V, x.a, h, no_increments(P.size, sp.nq), 0.0, sp.support(t, h0)[0], q),
                V + hdot_modes)


class Recorder:
    """The run's time series and frames, and the works, vapour balance and volumes per step."""

    SERIES = ("t", "h0", "V", "force", "support", "h_center", "h_neck", "r_neck", "min_gap", "r_contact", "kinetic",
              "gravity", "film_work", "support_work", "elastic", "contact_work", "damping_work", "collocation_work",
              "mass_error", "residual", "evaporated", "ablated")

    def __init__(self, sp: DropSystem, nd: NDScene, st: DropSettings):
        self.sp, self.nd = sp, nd
        self.hist = {k: [] for k in self.SERIES}
        self.frames = {"t": [], "h": [], "p": [], "a": []}
        t_end = nd.t_end
        # frames at log-spaced times (the fast start) and at even times (a slow deposition)
        self.frame_times = (np.union1d(np.geomspace(max(st.dt_first, t_end * 1e-6), t_end, st.frames // 2),
                                       np.linspace(t_end / (st.frames // 2), t_end, st.frames // 2))
                            if t_end > 0 else [])
        self.next_frame = 0
        self.contact_frames = st.contact_frames
        self.W_film = self.W_sup = self.W_con = self.W_damp = self.W_col = 0.0
        self.evap = self.abl = self.rate_prev = 0.0

    def production(self, h) -> float:
        sp = self.sp
        return float(np.sum(sp.e * sp.lam * sp.area[: sp.m] / h[: sp.m]))

    def record(self, x: StepState, merr: float, residual: float | None = None) -> None:
        """The state's entry of every series; residual: its Newton residual (default: the
        system's last accepted one)."""
        sp, H = self.sp, self.hist
        hn, rn = neck_of(sp.prob.r, x.h)
        on = np.nonzero(x.h < self.nd.contact_height)[0]
        vals = (x.t, x.h0, x.V, x.f, x.s, float(x.h[0]), hn, rn, float(np.min(x.h)),
                float(sp.prob.r[on[-1]]) if on.size else 0.0,
                x.V * x.V / (2.0 * sp.Gamma) if self.nd.inertia else 0.0, x.h0, self.W_film, self.W_sup,
                sp.modal_energy(x.q) + sp.residual_energy(x.P, x.q), self.W_con, self.W_damp, self.W_col, merr,
                sp.last_residual if residual is None else residual, self.evap, self.abl)
        for k, v in zip(self.SERIES, vals):
            H[k].append(v)

    def frame(self, x: StepState) -> None:
        if self.frames["t"] and self.frames["t"][-1] == x.t:
            return
        for k, v in (("t", x.t), ("h", x.h.copy()), ("p", x.P.copy()), ("a", x.a.copy())):
            self.frames[k].append(v)

    def accept(self, x: StepState, new: StepState, hdot, dt: float) -> None:
        """Works, the vapour balance of the step, evaporated and ablated volumes, the record."""
        sp, m, area = self.sp, self.sp.m, self.sp.area
        dh0 = new.h0 - x.h0
        self.W_sup += 0.5 * (new.s + x.s) * dh0
        if sp.nq:   # the loads' work on the moving surface (exact for the linear elasticity)
            dh = new.inc[0]
            wt = sp.wt
            self.W_film += 0.5 * float((wt * (new.P + x.P)) @ dh)
            pc_new, pc_old = sp.split(new.q)[2], sp.split(x.q)[2]
            self.W_con += 0.5 * float((wt[: sp.mc] * (pc_new + pc_old)) @ dh[: sp.mc])
            self.W_damp += 0.5 * dt * (sp.damping_power(new.q) + sp.damping_power(x.q))
            self.W_col += sp.collocation_work(x.P, x.q, new.P, new.q)
        else:       # the film's work on the rigid motion (its elastic energy is not kept)
            self.W_film += 0.5 * (new.f + x.f) * dh0
        prod = self.production(new.h)
        stor = float(np.sum(area[:m] * hdot[:m]))
        q_out = -float(sp.prob.rey.fluxes(new.h, new.P)[-1])
        # relative to the size of the terms balanced (a Newton tolerance per row)
        merr = abs(stor - prod + q_out) / max(prod + float(np.sum(area[:m] * np.abs(hdot[:m]))) + abs(q_out),
                                              1e-300)
        self.evap += 0.5 * dt * (prod + self.rate_prev)  # the trapezoid rule of the production rate
        self.rate_prev = prod
        self.abl = float(np.sum(area[:m] * new.a[:m]))
        self.record(new, merr)
        if self.contact_frames and new.f > 1.0:
            self.frame(new)
        self.frames_due(new)

    def frames_due(self, new: StepState) -> None:
        """new as the frame of each frame time it has reached."""
        while self.next_frame < len(self.frame_times) and new.t >= self.frame_times[self.next_frame] * (1 - 1e-12):
            self.frame(new)
            self.next_frame += 1

    def coast(self, x: StepState, new: StepState) -> None:
        """A flight's sample (Flight): the support's work, the gel's dissipation (all the modes
        lose: nothing else acts on them in flight), the vapour made, the record and frames.
        The film is not solved in flight: its work is nil, its mass-balance and residual
        entries 0."""
        sp = self.sp
        self.W_sup += 0.5 * (new.s + x.s) * (new.h0 - x.h0)
        self.W_damp += sp.modal_energy(x.q) - sp.modal_energy(new.q)
        prod = self.production(new.h)
        self.evap += 0.5 * (new.t - x.t) * (prod + self.rate_prev)
        self.rate_prev = prod
        self.record(new, 0.0, residual=0.0)
        self.frames_due(new)

    def history(self, x: StepState) -> DropHistory:
        if not self.frames["t"] or self.frames["t"][-1] != x.t:  # the last state as a frame
            self.frame(x)
        H = {k: np.asarray(v, dtype=float) for k, v in self.hist.items()}
        fr = self.frames
        return DropHistory(**H, frame_t=np.asarray(fr["t"]), frame_h=np.asarray(fr["h"]),
                           frame_p=np.asarray(fr["p"]), frame_a=np.asarray(fr["a"]))


class Integrator:
    """The time loop of :func:`integrate`: steps with error control, the record, the events."""

    def __init__(self, sp: DropSystem, nd: NDScene, st: DropSettings, fixed_dt):
        self.sp, self.nd, self.st, self.fixed_dt = sp, nd, st, fixed_dt
        self.newton_tol = st.newton_tol_for(fixed_dt is not None)
        self.rec = Recorder(sp, nd, st)
        self.ctrl = StepController(st.rtol, nd.v_scale, nd.inertia)
        self.touchdown, self.apex, self.settled = Touchdown(), Apex(), Settled()
        self.flight = Flight(sp, nd, st, fixed_dt)
        self.trackers = (self.touchdown, ContactEdge(), self.apex, self.settled)
        self.steps = self.rejected = self.newton_its = 0
        self.dt_prev = None
        self.back = None    # (dt, increments) of the step before the last: the quadratic guess

    def try_step(self, x: StepState, dt: float):
        """(new state, hdot, rejected-step factor): the step's state, or None and the factor
        to shrink dt by when Newton failed or the local error was too large."""
        sp = self.sp
        two = self.dt_prev is not None  # BDF2 (else BDF1, the first step)
        c0, _, c2 = bdf(dt, self.dt_prev)
        inc = x.inc
        k = History(c0, c2, x.P, x.h0, x.V, x.a, inc[0], inc[1], inc[2], inc[3], x.q, inc[5])
        w = dt / self.dt_prev if two else 0.0
        guess = self.guess(x, dt, w)
        res = sp.solve_step(guess, x.t + dt, k, self.newton_tol)
        if res is None:
            return None, None, 0.25
        P, h0, V, q, a, h, hdot, its = res
        self.newton_its += its
        dh = sp.increment(P - x.P, h0 - x.h0, q - x.q, a - x.a)  # the increment, without cancellation
        if self.fixed_dt is None:
            err = self.ctrl.error(dh, w * inc[0], h, V - x.V, w * inc[2], V, x.V, two)
            err = max(err, sp.error(q - x.q, w * inc[5], q, x.q, self.ctrl.rtol, 0.2 if two else 0.5))
            if err > 1.0 and dt > 1e-14:
                return None, None, self.ctrl.shrink(err)
            self.ctrl.err = err
        new = StepState(x.t + dt, P, h0, V, a, h, (dh, h0 - x.h0, V - x.V, a - x.a, P - x.P, q - x.q),
                        sp.force(P, q), sp.support(x.t + dt, h0)[0], q)
        return new, hdot, None

    def guess(self, x: StepState, dt: float, w: float) -> tuple:
        """Newton's start (P, h0, V, q): the quadratic extrapolation through the last three
        states where there are three and it keeps every gap positive, else the linear one (the
        first step: the velocity).  Only the start: the step's error is still measured
        against the linear predictor."""
        inc = x.inc
        lin = (x.P + w * inc[4], x.h0 + (w * inc[1] if w else dt * x.V), x.V + w * inc[2], x.q + w * inc[5])
        if self.back is None:
            return lin
        h1, (h2, old) = self.dt_prev, self.back
        c = dt * (dt + h1) / (h1 + h2)
        quad = tuple(y + c * (inc[j] / h1 - old[j] / h2) for y, j in zip(lin, (4, 1, 2, 5)))
        return quad if np.all(self.sp.gap(quad[0], quad[1], x.a, quad[3]) > 0) else lin

    def event(self, x, new, hdot, dt):
        """(outcome, message) when a tracker ends the run at this step, else None."""
        for tr in self.trackers:
            ended = tr(self, x, new, hdot, dt)
            if ended:
                return ended
        return None

    def fly(self, x: StepState):
        """(the state where the flight that begins at x ends, (outcome, message) if an event
        ended the run in it): its samples recorded and shown to the trackers."""
        fl, x0 = self.flight, x
        fl.count += 1
        for t in fl.times(x0, self.rec.frame_times):
            new, hdot = fl.state(x0, t)
            self.rec.coast(x, new)
            ended = self.event(x, new, hdot, t - x.t)
            x = new
            if ended:
                return x, ended
        return x, None

    def cap(self, x: StepState, t0w: float):
        """(outcome, message) when a cap or t_end ends the run before the next step, else None.
        A cap is a resource limit, not a result: the run is "stopped" with the state it
        reached, never given an outcome it did not reach."""
        st = self.st
        if time.perf_counter() - t0w > st.max_time_s:
            return Outcome.STOPPED, (f"stopped by the wall-time cap of {st.max_time_s:g} s (max_time_s, --max-time)"
                               f" at t = {x.t:.4g} T, before the run's end (touchdown, its apex, settling or t_end)")
        if self.steps >= st.max_steps:
            return Outcome.STOPPED, (f"stopped by the step cap of {st.max_steps} steps (max_steps, --max-steps)"
                                  f" at t = {x.t:.4g} T, before the run's end (touchdown, its apex, settling or t_end)")
        if x.t >= self.nd.t_end * (1 - 1e-12):
            return Outcome.RUNNING, "t_end reached before touchdown or settling"
        return None

    def run(self, x: StepState, t0w: float, progress=None):
        told = t0w
        self.rec.rate_prev = self.rec.production(x.h)
        self.rec.record(x, 0.0)
        dt = self.fixed_dt if self.fixed_dt is not None else self.st.dt_first * min(1.0, max(x.h[0], 1e-6))
        while True:
            stop = self.cap(x, t0w)
            if stop:
                return x, *stop
            if progress is not None and time.perf_counter() - told > PROGRESS_EVERY_S:
                told = time.perf_counter()
                progress(x.t, self.steps, float(np.min(x.h)))
            dt = min(dt, self.nd.t_end - x.t)
            new, hdot, shrink = self.try_step(x, dt)
            if new is None:
                if (self.fixed_dt is not None and shrink == 0.25) or dt < 1e-14:
                    return x, Outcome.FAILED, f"a step's Newton solve failed at t = {x.t:.4g} T (dt = {dt:.3g})"
                dt *= shrink
                self.rejected += 1
                continue
            self.steps += 1
            self.rec.accept(x, new, hdot, dt)
            ended = self.event(x, new, hdot, dt)
            self.back = (self.dt_prev, x.inc) if self.dt_prev is not None else None
            x = new
            if ended:
                return x, *ended
            self.dt_prev = dt
            if self.fixed_dt is None:
                dt *= self.ctrl.grow()
            if self.flight.begins(x):
                x, ended = self.fly(x)
                if ended:
                    return x, *ended
                self.dt_prev, self.back = None, None   # the steps resume from one state: BDF1


def integrate(gap: Gap, lam: float, Gamma: float, eps: float, nd: NDScene, y_start: dict,
              st: DropSettings = DropSettings(), fixed_dt: float | None = None, progress=None,
              system=None) -> DropResult:
    """Integrate the drop system from y_start = {h0, V, t, optionally P} (Hertzian units) to
    nd.t_end, the gap from a built compliance (:meth:`leidensweep.coupling.compliance.Compliance.build`).

    fixed_dt: constant steps (no error control), for convergence studies.
    progress: callable(t, steps, min gap) (Hertzian units), told every PROGRESS_EVERY_S of
    wall time, so that a long run is not silent.
    system: the drop system (default: the quasi-static :class:`DropSystem` on `gap`; a ringing
    sphere's is :class:`leidensweep.dynamics.elastic.ElasticDropSystem`), with y_start["q"]
    its solid state (default: at rest, undeformed).
    """
    t0w = time.perf_counter()
    sp = system if system is not None else DropSystem(gap, lam, Gamma, eps, nd, st)
    n = gap.problem.n
    P = np.array(y_start["P"], float) if "P" in y_start else np.zeros(n)  # default: no load yet
    a = np.zeros(n)
    q = np.array(y_start["q"], float) if "q" in y_start else np.zeros(sp.nq)
    h0, V, t = float(y_start["h0"]), float(y_start["V"]), float(y_start.get("t", 0.0))
    x = StepState(t, P, h0, V, a, sp.gap(P, h0, a, q), no_increments(n, sp.nq), sp.force(P, q),
                  sp.support(t, h0)[0], q)
    it = Integrator(sp, nd, st, fixed_dt)
    x, outcome, msg = it.run(x, t0w, progress)
    return DropResult(outcome=outcome, r=gap.problem.r.copy(), history=it.rec.history(x), units=None,
                      t_touch=it.touchdown.t, t_settle=it.settled.t, t_apex=tuple(it.apex.times), steps=it.steps,
                      rejected=it.rejected, newton_iterations=it.newton_its, flights=it.flight.count,
                      wall_time_s=time.perf_counter() - t0w,
                      message=msg, lam=lam)
