"""One drop, from the scene to its judged result: where the integration starts, the run in
the drop's Hertzian units, and :class:`DropRun`, the run in SI units with its outcome, event
times, evidence and validity (what `leidensweep drop` prints and saves; docs/dynamics.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .. import regimes, validity
from ..coupling.compliance import CORRECTED, HALFSPACE, Compliance, compliance_of
from ..coupling.modal import ModalSpec, contact_reach, film_settings, modal_gap
from ..geometry import SPHERE
from ..scales import Material, Scales
from ..settings import SolverSettings
from ..solid.modes import lamb_roots
from ..solution import Solution
from .bounces import bounce_table
from .elastic import ElasticDropSystem
from .integrator import DropResult, integrate
from .scene import DropScene, DropSettings, Elasticity, NDScene, Outcome, Units

#: the quasi-static elasticity needs the film's time scale >= this many elastic transit times
MIN_QUASI_STATIC_RATIO = 10.0
#: `auto` rings the sphere where a Hertz impact lasts under this many periods of its lowest mode
MIN_QUASI_STATIC_PERIODS = 10.0


@dataclass(frozen=True)
class Ringing:
    """The ringing sphere's choices: the gel's modal damping ratio, the contact law's hardness
    k h_c / E and the modal basis (coupling.modal.ModalSpec)."""

    damping: float = 0.01
    hardness: float = 100.0
    spec: ModalSpec = ModalSpec()


def impact_speed(material: Material, scene: DropScene) -> float:
    """The speed of a free fall from the release height at the plate [m/s] (a string: its speed)."""
    if scene.string:
        return scene.string_speed
    return math.sqrt(scene.velocity**2 + 2.0 * material.g * (1.0 - scene.support_fraction) * scene.height)


def hertz_periods(material: Material, speed: float) -> float:
    """A Hertz impact's duration t_c = 2.87 (m^2 / (R E*^2 v))^(1/5) over the period of the free
    sphere's lowest (n = 2) mode, 2 pi R / (eta_2 c_s)."""
    m = material
    E_star = m.E / (1.0 - m.nu**2)
    mass = 4.0 / 3.0 * math.pi * m.rho_solid * m.R**3
    t_c = 2.87 * (mass**2 / (m.R * E_star**2 * max(speed, 1e-12))) ** 0.2
    c_s = math.sqrt(m.E / (2.0 * (1.0 + m.nu)) / m.rho_solid)
    return t_c / (2.0 * math.pi * m.R / (lamb_roots(2, min(m.nu, 0.4999))[0] * c_s))


def choose_elasticity(material: Material, scale: Scales, scene: DropScene, asked: str) -> tuple[str, str]:
    """(quasi-static | dynamic, why): `auto` rings the sphere where an impact at the scene's
    speed lasts under MIN_QUASI_STATIC_PERIODS periods of its lowest mode, and the finite sphere
    exists (l_H/R in its range)."""
    n = hertz_periods(material, impact_speed(material, scene))
    lo, hi = CORRECTED.lH_over_R_range
    ranged = lo <= scale.lH_over_R < hi
    if asked != Elasticity.AUTO:
        return Elasticity(asked).value, f"--elasticity {asked}; a Hertz impact lasts {n:.3g} periods of the lowest mode"
    if not ranged:
        return Elasticity.QUASI_STATIC.value, f"l_H/R = {scale.lH_over_R:.3g} is outside the finite sphere's range [{lo:g}, {hi:g})"
    if n < MIN_QUASI_STATIC_PERIODS:
        return Elasticity.DYNAMIC.value, (f"a Hertz impact lasts {n:.3g} < {MIN_QUASI_STATIC_PERIODS:g} periods of the lowest"
                           " mode: the sphere rings")
    return Elasticity.QUASI_STATIC.value, (f"a Hertz impact lasts {n:.3g} >= {MIN_QUASI_STATIC_PERIODS:g} periods of the lowest"
                            " mode: the sphere follows its load")


def squeeze_time(units: Units, scene: DropScene) -> float:
    """6 pi eta R^2 / W_net [s]: the rigid sphere's squeeze force over its net weight is this
    times v / D (its speed over its gap)."""
    m = units.material
    return 6.0 * math.pi * m.eta * m.R**2 / (units.scales.F * (1.0 - scene.support_fraction))


def start_state(units: Units, scene: DropScene, st: DropSettings) -> tuple[float, float, float]:
    """(D, downward speed, free-fall time) where the integration starts, all SI.

    Far from the plate the film force is negligible: the sphere falls freely from the release
    height H (at V) under its net weight (1 - F) W until the rigid squeeze force
    6 pi eta R^2 v / D reaches `start_force` of that net weight; the integration starts there,
    at the speed of the free fall.  A free fall that outlasts t_end ends where the sphere is at
    t_end (D = H - V t - g (1 - F) t^2 / 2): the run then reports that state, not one it never
    reached.  A string-held sphere starts at H at rest (the string carries it), as does a
    release below that point."""
    if scene.string or not scene.with_inertia:  # held, or in force balance (no free fall)
        return scene.height, 0.0, 0.0
    c = squeeze_time(units, scene) / st.start_force
    g_eff = units.material.g * (1.0 - scene.support_fraction)
    D = scene.height
    for _ in range(60):  # D = c v(D), v(D)^2 = V^2 + 2 g_eff (H - D): a contraction
        v = math.sqrt(scene.velocity**2 + 2.0 * g_eff * max(scene.height - D, 0.0))
        D_new = min(scene.height, max(c * v, 1e-12))
        if abs(D_new - D) <= 1e-12 * scene.height:
            break
        D = D_new
    v = math.sqrt(scene.velocity**2 + 2.0 * g_eff * max(scene.height - D, 0.0))
    t_fall = (v - scene.velocity) / g_eff if g_eff > 0 and scene.height > D else 0.0
    if t_fall > scene.t_end:   # still falling freely at t_end
        t = scene.t_end
        return scene.height - scene.velocity * t - 0.5 * g_eff * t * t, scene.velocity + g_eff * t, t
    return D, v, t_fall


def run(material: Material, scale: Scales, scene: DropScene, compliance: "str | Compliance" = HALFSPACE,
        settings=None, drop_settings: DropSettings = DropSettings(), fixed_dt: float | None = None,
        progress=None, ringing: Ringing | None = None) -> DropResult:
    """One drop (dimensional scene; see the module docstring).  Returns a DropResult in
    Hertzian units with its Units attached (times in T, lengths in delta_H and l_H).
    progress: callable(str), told the simulated time, steps and gap every few seconds.
    ringing: the sphere rings (the modal finite sphere, coupling.modal, with the contact law
    and lift-off; the compliance is then the finite sphere's); None: quasi-static."""
    st = settings or SolverSettings()
    u = Units.of(material, scale)
    lam = scale.lam
    system, contact_nodes = None, 0
    if ringing is None:
        gap = compliance_of(compliance).build(lam, scale.lH_over_R, material.nu, st)
    else:
        reach = ringing.spec.reach * contact_reach(scale.lH_over_R, material.nu, material,
                                                   impact_speed(material, scene))
        reach = min(reach, 0.8 * regimes.MAX_FILM_EXTENT / scale.lH_over_R)
        gap = modal_gap(lam, scale.lH_over_R, material.nu, material, u.T, film_settings(st, reach, ringing.spec),
                        ringing.damping, ringing.spec)
        contact_nodes = int(np.searchsorted(gap.problem.r, reach))
    if ringing is not None:   # a ringing sphere keeps its profiles through every compression
        drop_settings = replace(drop_settings, contact_frames=True)
    D, v, t_fall = start_state(u, scene, drop_settings)
    dH, T = scale.delta_H, u.T
    h_est = (6.0 * lam) ** 0.25 if lam < 1.0 else SPHERE.h0_rigid(lam)
    # the velocity scale of the error control: the float's oscillation speed (or, without
    # inertia, the rigid drainage rate 1/9 per T) at an estimate of its gap
    omega = math.sqrt(4.0 * u.Gamma / h_est) if scene.with_inertia else 1.0 / 9.0
    nd = NDScene(height=scene.height / dH, string_speed=None if not scene.string else scene.string_speed * T / dH,
                 string_stiffness=None if not scene.string else scene.string_stiffness * dH / scale.F,
                 support_fraction=scene.support_fraction, contact_height=scene.contact_height / dH,
                 t_end=max(scene.t_end / T - t_fall / T, 0.0), inertia=scene.with_inertia,
                 evaporation=scene.evaporation, ablation=scene.ablation, v_scale=max(v * T / dH, 1e-3 * h_est * omega),
                 film=scene.film, contact_modulus=material.E / scale.P_H,
                 squeeze=squeeze_time(u, scene) / T if scene.film and scene.support_fraction < 1 else 0.0)
    if ringing is not None:
        nd = replace(nd, inertia=True)
        system = ElasticDropSystem(gap, lam, u.Gamma, u.eps, nd, drop_settings, ringing.damping, ringing.hardness,
                                   contact_nodes, film=scene.film)

    def tell(t, steps, gap):
        progress(f"t = {(t * T + t_fall) * 1e3:.4g} ms of {scene.t_end * 1e3:.4g} ms, {steps} steps,"
                 f" min gap {gap * dH * 1e6:.4g} um")

    res = integrate(gap, lam, u.Gamma, u.eps, nd, {"h0": D / dH, "V": -v * T / dH}, drop_settings, fixed_dt,
                    tell if progress is not None else None, system)
    info = {}
    if ringing is not None:
        info = {"modes": gap.modes, "eta_max": ringing.spec.eta_max, "damping": ringing.damping,
                "contact_stiffness": ringing.hardness, "contact_reach_lH": float(gap.problem.r[contact_nodes - 1]),
                "film_nodes": gap.problem.n, "fe_dofs": gap.n_dofs, "asymmetry": gap.asymmetry,
                "lowest_mode_hz": float(gap.Omega[0] / (2 * math.pi * T))}
    return replace(res, units=u, t_start=t_fall / T, settings=info)


@dataclass(frozen=True)
class DropRun:
    """A drop in SI units: the outcome, its times, the final state, validity and evidence
    (what `leidensweep drop` prints and saves; the run itself in `result`).  The derived
    values that scan the history (min gap, quasi-static ratio, energy balance) are computed
    once."""

    result: DropResult
    scene: DropScene
    compliance: str
    warnings: tuple = ()
    elasticity: str = Elasticity.QUASI_STATIC.value
    elasticity_reason: str = ""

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

    @cached_property
    def min_gap_m(self) -> float:
        return float(np.min(self.result.history.min_gap)) * self.units.scales.delta_H

    @cached_property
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

    @cached_property
    def _energy_scale(self) -> float:
        H = self.result.history
        return max(float(np.max(np.abs(H.kinetic))), float(np.ptp(H.gravity)), float(np.max(H.elastic)), 1e-300)

    @cached_property
    def energy_error(self) -> float:
        """The change over the run of kinetic + elastic + gravitational energy - the works of
        film, contact and support + the damping's dissipation + the collocation's work (a
        ringing sphere's load through its compliance's antisymmetric part), in units of the
        largest of those terms (a quasi-static sphere keeps no elastic energy: its film work
        is on the rigid motion).  Zero but for the integrator's error."""
        H = self.result.history
        total = (H.kinetic + H.elastic + H.gravity - H.film_work - H.contact_work - H.support_work + H.damping_work
                 + H.collocation_work)
        return float(np.max(np.abs(total - total[0]))) / self._energy_scale

    @cached_property
    def collocation_work(self) -> float:
        """The largest |collocation work| of the run in the units of energy_error: what the
        balance would miss without it (a ringing sphere's; 0 when quasi-static)."""
        return float(np.max(np.abs(self.result.history.collocation_work))) / self._energy_scale

    @cached_property
    def bounces(self) -> list[dict]:
        """One entry per bounce (dynamics.bounces): speeds, restitution, contact, apex."""
        r = self.result
        return bounce_table(r.history, r.t_apex, self.units, r.t_start, self.scene.contact_height
                            / self.units.scales.delta_H, self.units.scales.lH_over_R)

    @property
    def valid(self) -> bool:
        return not self.warnings

    def solution(self) -> Solution:
        """The run as a steady-contract result: the final profiles (Hertzian units) and the
        outcome, event times [s], min gap [m] and evidence as extras; its validity its own."""
        r, H = self.result, self.result.history
        first = self.bounces[0] if self.bounces else {}
        extras = {"outcome": r.outcome, "t_touch": self.t_touch, "t_settle": self.t_settle,
                  "min_gap_m": self.min_gap_m, "steps": float(r.steps),
                  "supported_fraction": float(H.force[-1]), "quasi_static_ratio": self.quasi_static_ratio,
                  "energy_error": self.energy_error, "elasticity": self.elasticity,
                  "restitution": first.get("restitution", math.nan) if first.get("complete") else math.nan,
                  "contact_time": first.get("contact_time", math.nan),
                  "apex_height_m": first.get("apex_height_m", math.nan),
                  "peak_strain": max((b["peak_strain"] for b in self.bounces), default=math.nan)}
        return Solution(lam=r.lam, r=r.r, h=H.frame_h[-1], p=H.frame_p[-1], h0=float(H.h0[-1]), model="drop",
                        converged=r.outcome != Outcome.FAILED, iterations=r.newton_iterations,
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
               "rejected_steps": r.rejected, "newton_iterations": r.newton_iterations, "flights": r.flights,
               "wall_time_s": r.wall_time_s, "final": self.final(), "lam": r.lam, "compliance": self.compliance,
               "quasi_static_ratio": self.quasi_static_ratio, "energy_error": self.energy_error,
               "collocation_work": self.collocation_work, "elasticity": self.elasticity, "elasticity_reason": self.elasticity_reason,
               "bounces": self.bounces, "ringing": dict(r.settings),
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


def run_scene(material: Material, scale: Scales, scene: DropScene, compliance: "str | Compliance" = HALFSPACE,
              settings: SolverSettings | None = None, drop_settings: DropSettings = DropSettings(),
              progress=None, elasticity: str = Elasticity.QUASI_STATIC.value, ringing: Ringing = Ringing()) -> DropRun:
    """One drop, judged: the run with the warnings of its assumptions -- quasi-static
    elasticity (the film time scale against the elastic transit time, >= 10) or, for a
    ringing sphere, its peak strain (the contact radius within the linear sphere's range)
    and the contact within the film's uniform core, the compliance's l_H/R range, and a thin
    film at the closest approach.  elasticity: quasi-static | dynamic | auto
    (:func:`choose_elasticity`)."""
    comp = compliance_of(compliance)
    chosen, why = choose_elasticity(material, scale, scene, elasticity)
    if chosen == Elasticity.DYNAMIC:
        CORRECTED.check_range(scale.lH_over_R)
        comp = CORRECTED
        res = run(material, scale, scene, comp, settings, drop_settings, progress=progress, ringing=ringing)
    else:
        res = run(material, scale, scene, comp, settings, drop_settings, progress=progress)
    out = DropRun(res, scene, comp.name, elasticity=chosen, elasticity_reason=why)
    warns = []
    if chosen == Elasticity.DYNAMIC:
        warns += _ringing_warnings(out)
    elif out.quasi_static_ratio < MIN_QUASI_STATIC_RATIO:
        warns.append(f"film time scale / elastic transit time = {out.quasi_static_ratio:.3g} <"
                     f" {MIN_QUASI_STATIC_RATIO:g}: the gap moves too fast for quasi-static"
                     " elasticity (elastic inertia matters)")
    lr = scale.lH_over_R
    k = int(np.argmin(res.history.min_gap))  # the film is judged where it matters most
    slender = validity.slenderness(float(res.history.h_center[k]), scale.lam, lr)
    warns += comp.warnings(lr) + validity.film_warnings(slender)
    return replace(out, warnings=tuple(warns))


def _ringing_warnings(out: DropRun) -> list[str]:
    """A ringing sphere's limits: linear strains (the contact radius below the linear finite
    sphere's l_H/R limit) and the contact inside the film's uniform core."""
    warns = []
    peak = max((b["peak_strain"] for b in out.bounces), default=0.0)
    if peak >= regimes.FEM_MAX_LH_OVER_R:
        warns.append(f"peak strain (contact radius / R) {peak:.3g} >= {regimes.FEM_MAX_LH_OVER_R}: past the linear"
                     " sphere's limit (finite-strain dynamics is not built)")
    reach = out.result.settings.get("contact_reach_lH", math.inf)
    r_max = float(np.max(np.maximum(out.result.history.r_neck, out.result.history.r_contact)))
    if r_max > reach:
        warns.append(f"the contact spread to r = {r_max:.3g} l_H, past the film's uniform core ({reach:.3g} l_H)")
    return warns
