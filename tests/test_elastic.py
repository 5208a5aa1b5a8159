"""The ringing sphere's drop system (dynamics/elastic.py) against exact references: a free
sphere conserves its vibration energy (the time step's order measured), the contact law is
C1 and its Jacobian exact, a dry impact is Hertz's (contact time and maximum approach within
2 %), its restitution tends to 1 without damping as V -> 0 while the energy left in vibration
grows with V, and a damped sphere loses what its damping dissipates; the float's small
oscillation on the ringing sphere meets its linearised mode and tends to the quasi-static
drop's as the modes' inertia vanishes (at second order); a slow string lowering settles at the
quasi-static drop's float, decaying at the linearised rate where the steps resolve it."""

import math
from dataclasses import replace

import numpy as np
import pytest

from leidensweep import api
from leidensweep.coupling.compliance import Gap
from leidensweep.coupling.modal import BALANCED, ModalSpec
from leidensweep.dynamics.run import Ringing, run_scene
from leidensweep.dynamics.elastic import ElasticDropSystem, contact_pressure
from leidensweep.dynamics.integrator import integrate
from leidensweep.dynamics.modes import ringing_mode, sphere_mode
from leidensweep.dynamics.scene import DropScene, DropSettings, NDScene
from leidensweep.film import FilmProblem, newton
from leidensweep.geometry import SPHERE
from leidensweep.halfspace import solve_halfspace
from leidensweep.scales import Material, scales
from leidensweep.solution import neck_of


def _free(worked_modal, zeta=0.0):
    """A dry (no film), free-falling ringing sphere far above the plate, its n = 2 mode
    started at amplitude 1 delta_H."""
    pt, u, _, gap = worked_modal
    nd = NDScene(height=1e6, string_speed=None, string_stiffness=None, support_fraction=0.0,
                 contact_height=1e-3, t_end=2.0 * 2 * math.pi / gap.Omega[0], inertia=True, evaporation=False,
                 ablation=False, v_scale=1.0, film=False, contact_modulus=pt.material.E / pt.scales.P_H)
    st = DropSettings(settle_tol=0.0, stop_at="settle")
    sp = ElasticDropSystem(gap, pt.scales.lam, u.Gamma, u.eps, nd, st, zeta, 100.0, 10, film=False)
    q = np.zeros(sp.nq)
    q[0] = 1.0
    return gap, nd, st, sp, {"h0": 1e5, "V": 0.0, "q": q}


def _energy_drift(worked_modal, steps):
    gap, nd, st, sp, y0 = _free(worked_modal)
    res = integrate(gap, sp.lam, sp.Gamma, sp.eps, nd, y0, st, fixed_dt=nd.t_end / steps, system=sp)
    H = res.history
    total = H.kinetic + H.elastic + H.gravity
    return float(np.max(np.abs(total - total[0]))) / float(H.elastic[0]), res


def test_a_free_sphere_conserves_its_vibration_energy_at_the_time_steps_order(worked_modal):
    """Two periods of the n = 2 mode with no film and no damping: the integrator's numerical
    damping is the only loss.  It falls at second order in dt (measured 2.08 from 400 to 800
    steps over two periods: 1.7e-3 and 3.9e-4 of the energy), the order of the first step,
    BDF1, whose loss (omega dt)^2 outweighs the BDF2 steps' (omega dt)^3 each."""
    e1, r1 = _energy_drift(worked_modal, 400)
    e2, _ = _energy_drift(worked_modal, 800)
    assert r1.outcome == "running"                 # to t_end, not touching: a free sphere
    order = math.log2(e1 / e2)
    assert e2 < 1e-3
    assert 1.8 < order < 2.4, (e1, e2, order)


def test_the_damping_dissipates_what_the_sphere_loses(worked_modal):
    """With zeta = 0.05, the vibration energy decays as exp(-2 zeta omega t) (to the
    integrator's error), and the recorded dissipation closes the balance."""
    gap, nd, st, sp, y0 = _free(worked_modal, zeta=0.05)
    res = integrate(gap, sp.lam, sp.Gamma, sp.eps, nd, y0, st, fixed_dt=nd.t_end / 800, system=sp)
    H = res.history
    decay = H.elastic[-1] / H.elastic[0]
    assert decay == pytest.approx(math.exp(-2 * 0.05 * gap.Omega[0] * H.t[-1]), rel=2e-2)
    total = H.kinetic + H.elastic + H.gravity + H.damping_work
    assert float(np.max(np.abs(total - total[0]))) / H.elastic[0] < 2e-3


def test_a_free_flight_rings_each_mode_as_the_damped_oscillator(worked_modal):
    """ElasticDropSystem.free_flight against scipy's integration of the modal equations
    y' = Omega u, u' = -Omega y - 2 zeta Omega u over a quarter period of the lowest mode,
    every mode started at random."""
    from scipy.integrate import solve_ivp

    _, _, _, sp, _ = _free(worked_modal, zeta=0.05)
    N, Om = sp.N, sp.Om
    q = np.zeros(sp.nq)
    q[:2 * N] = np.random.default_rng(3).standard_normal(2 * N)
    tau = 0.5 * math.pi / Om[0]
    ref = solve_ivp(lambda t, z: np.r_[Om * z[N:], -Om * z[:N] - 2 * 0.05 * Om * z[N:]], (0, tau), q[:2 * N],
                    method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    got, hdot = sp.free_flight(q, tau)
    assert np.max(np.abs(got[:2 * N] - ref)) < 1e-8 * np.max(np.abs(ref))
    assert np.all(got[2 * N:] == 0)                                    # no contact in flight
    assert np.allclose(hdot, sp.A @ (Om * got[N:2 * N]), rtol=1e-12, atol=1e-15)


def test_a_thrown_sphere_flies_exactly(worked_modal):
    """A dry ringing sphere thrown up (no film: the flight starts after the first step):
    the flight is ballistic to its apex, where the run stops, and its energy (kinetic,
    gravitational, the modes' and what the damping took) is constant to round-off."""
    pt, u, _, _ = worked_modal
    gap, nd, _, sp, y0 = _free(worked_modal, zeta=0.05)
    st = DropSettings(stop_at="apex", bounces=1)
    nd = replace(nd, t_end=1e7)                                       # the apex at 1.4e5 T
    V0 = 0.2 * u.T / pt.scales.delta_H                                # 0.2 m/s up
    res = integrate(gap, sp.lam, sp.Gamma, sp.eps, nd, {**y0, "V": V0}, st, system=sp)
    H = res.history
    assert res.outcome == "float" and res.flights == 1 and res.steps == 1
    t1, h1, V1 = H.t[1], H.h0[1], H.V[1]                              # after the one step
    assert res.t_apex[0] == pytest.approx(t1 + V1 / sp.Gamma, rel=1e-12)
    # as the bounce table reads it: the apex is a sample of the flight
    assert np.interp(res.t_apex[0], H.t, H.h0) == pytest.approx(h1 + V1**2 / (2 * sp.Gamma), rel=1e-12)
    total = (H.kinetic + H.elastic + H.gravity + H.damping_work)[1:]
    assert np.max(np.abs(total - total[0])) < 1e-12 * np.max(np.abs(total))
    assert H.damping_work[-1] > 0.5 * H.elastic[1]                    # the modes have rung down


@pytest.mark.parametrize("t_end, flights", [(1e-3, 0), (5e4, 1)])
def test_a_flight_ends_at_t_end(worked_modal, t_end, flights):
    """t_end at the first step (no flight left to fly) or inside the flight (its apex at
    1.4e5 T): the run ends there, its record strictly increasing in time."""
    pt, u, _, _ = worked_modal
    gap, nd, _, sp, y0 = _free(worked_modal, zeta=0.05)
    res = integrate(gap, sp.lam, sp.Gamma, sp.eps, replace(nd, t_end=t_end),
                    {**y0, "V": 0.2 * u.T / pt.scales.delta_H}, DropSettings(stop_at="apex"), system=sp)
    t = res.history.t
    assert res.outcome == "running" and res.flights == flights and res.steps == 1
    assert t[-1] == pytest.approx(t_end, rel=1e-12) and np.all(np.diff(t) > 0)


@pytest.mark.slow
def test_a_dry_rebound_flies_as_stepped():
    """A dry impact (no film: nothing is neglected in flight) to its rebound apex, the flight
    exact (the default) and stepped through (exact_flight=False, the API's keyword): the same
    restitution, the apex within 1e-6 (measured 7e-8), on 319 steps instead of 5,877."""
    out = {}
    for exact in (True, False):
        run, _, _, _ = _dry_impact(0.05, stop_at="apex", t_end=1.0, exact_flight=exact)
        out[exact] = run
    (a,), (b,) = out[True].bounces, out[False].bounces
    assert out[True].result.flights == 1 and out[False].result.flights == 0
    assert a["restitution"] == pytest.approx(b["restitution"], rel=1e-9)
    assert a["apex_height_m"] == pytest.approx(b["apex_height_m"], rel=1e-6)
    assert out[True].result.steps < 0.2 * out[False].result.steps


@pytest.mark.slow
def test_an_exact_flight_is_the_stepped_one():
    """One bounce of the worked sphere from 3 mm onto the hot plate, its flight
    propagated exactly or stepped through (rtol 1e-4): the same impact and restitution (the
    flight begins after the rebound), the apex within 2e-4 (measured 5.5e-5: the film's
    force above the start height, below 1e-3 of the weight, which the release neglects too),
    on fewer than half the steps (measured 0.37)."""
    out = {}
    for exact in (True, False):
        st = DropSettings(rtol=1e-4, bounces=1, stop_at="apex", exact_flight=exact)
        out[exact] = api.drop(DropScene(height=3e-3, t_end=1.0), settings=st, elasticity="dynamic")
    (a,), (b,) = out[True].bounces, out[False].bounces
    assert out[True].result.flights == 1 and out[False].result.flights == 0
    assert a["impact_velocity"] == pytest.approx(b["impact_velocity"], rel=1e-9)
    assert a["restitution"] == pytest.approx(b["restitution"], rel=1e-6)
    assert a["apex_height_m"] == pytest.approx(b["apex_height_m"], rel=2e-4)
    assert out[True].result.steps < 0.5 * out[False].result.steps
    # the energy balance, the collocation's work counted apart, closes to the integrator's
    # error (measured 5.0e-6 both ways), where that work itself is 7.4e-3
    for r in out.values():
        assert r.energy_error < 2e-5 and r.collocation_work > 1e-3


def test_the_energy_balance_closes_with_the_time_step():
    """The same bounce at rtol 1e-3 and 1e-4: the energy balance (the collocation's work
    counted apart) falls with the step (measured 1.25e-4 -> 5.0e-6 on 567 -> 1756 steps: 25x,
    order 2.9 in the number of steps, BDF2's local error), while the collocation's work
    stays what it is (7.38e-3, 7.43e-3): a property of the compliance, not of the steps."""
    runs = [api.drop(DropScene(height=3e-3, t_end=1.0), settings=DropSettings(rtol=rtol, bounces=1, stop_at="apex"),
                     elasticity="dynamic") for rtol in (1e-3, 1e-4)]
    coarse, fine = runs
    assert fine.energy_error < coarse.energy_error / 10
    order = math.log(coarse.energy_error / fine.energy_error) / math.log(fine.result.steps / coarse.result.steps)
    assert order > 2.0
    assert fine.collocation_work == pytest.approx(coarse.collocation_work, rel=0.05)


def test_an_impact_beyond_the_contact_laws_nodes_fails_with_its_reason():
    """At 1 m/s the worked sphere's contact (Hertz: 0.57 R) spreads past the film's core,
    where the contact law acts: the run ends there as failed, saying why, its energy balance
    intact (measured 4.9e-7), the bounce without a restitution (it did not rebound)."""
    out = api.drop(DropScene(height=1e-3, velocity=1.0, t_end=1.0), elasticity="dynamic")
    assert out.result.outcome == "failed" and "past the contact law's nodes" in out.result.message
    assert out.energy_error < 1e-4
    assert out.bounces[0]["touched"] and math.isnan(out.bounces[0]["restitution"])


def test_the_collocation_work_closes_the_static_corrections_energy(worked_modal):
    """Loads p_k on the ringing sphere's static correction G_res: the trapezoid of their work
    on its displacement, sum (p_k + p_k+1)/2 . diag(wt) G_res (p_k+1 - p_k), is the change of
    its stored energy 1/2 p.S.p plus the collocation's work, sum p_k . K p_k+1 (S and K the
    symmetric and antisymmetric parts of diag(wt) G_res), to round-off; the latter is not
    small (the compliance is 4 % asymmetric), so the balance needs it."""
    _, _, _, sp, _ = _free(worked_modal)
    rng = np.random.default_rng(5)
    loads = []
    for _ in range(12):
        P = np.abs(rng.normal(size=sp.n)) * np.exp(-np.linspace(0.0, 4.0, sp.n))
        P[-1] = 0.0
        q = np.zeros(sp.nq)
        q[2 * sp.N:] = np.abs(rng.normal(size=sp.mc))
        loads.append((P, q))
    work = colloc = 0.0
    for (P0, q0), (P1, q1) in zip(loads[:-1], loads[1:]):
        p0, p1 = sp.load(P0, q0), sp.load(P1, q1)
        work += 0.5 * float((sp.wt * (p0 + p1)) @ (sp.G @ (p1 - p0)))
        colloc += sp.collocation_work(P0, q0, P1, q1)
    stored = sp.residual_energy(*loads[-1]) - sp.residual_energy(*loads[0])
    assert work == pytest.approx(stored + colloc, rel=1e-12, abs=1e-14 * abs(work))
    assert abs(colloc) > 1e-3 * abs(work)


def test_the_contact_law_is_c1_at_the_contact_height_and_its_derivative_exact():
    hc, kc = 0.3, 7.0
    h = np.array([0.05, 0.1, 0.2, 0.299999, 0.3, 0.31, 2.0])
    p, dp = contact_pressure(h, hc, kc)
    assert np.all(p[h >= hc] == 0) and np.all(dp[h >= hc] == 0)
    assert p[3] < 1e-9 and abs(dp[3]) < 1e-3          # no kick at touchdown
    eps = 1e-7
    num = (contact_pressure(h[:3] + eps, hc, kc)[0] - contact_pressure(h[:3] - eps, hc, kc)[0]) / (2 * eps)
    assert num == pytest.approx(dp[:3], rel=1e-6)
    assert np.all(np.diff(p[:4]) < 0)                # it grows as the gap closes


def _dry_impact(a_over_R, rtol=1e-3, damping=0.0, **run):
    """A dry impact of a small stiff sphere (R = 0.125 mm, E = 1 MPa: gravity 0.1 % of the
    peak force) at the speed whose Hertz contact radius is a_over_R R (a = sqrt(R delta),
    delta from the impact energy), just above the plate, to shortly after lift-off (run:
    other drop keywords, t_end among them)."""
    R, E, rho, nu = 1.25e-4, 1e6, 1000.0, 0.5
    Es = E / (1 - nu**2)
    V = math.sqrt(a_over_R**5 * 4 * Es / (5 * math.pi * rho))
    m = 4 / 3 * math.pi * rho * R**3
    tc = 2.87 * (m**2 / (R * Es**2 * V)) ** 0.2
    run = api.drop(R=R, E=E, height=2e-6, velocity=V, film=False, contact_height=1e-8, elasticity="dynamic",
                   damping=damping, rtol=rtol, **{"t_end": 2e-6 / V + 1.5 * tc, **run})
    b = run.bounces[0]
    v = b["impact_velocity"]
    return run, b, 2.87 * (m**2 / (R * Es**2 * v)) ** 0.2, (15 * m * v**2 / (16 * Es * math.sqrt(R))) ** 0.4


@pytest.mark.slow
def test_a_dry_impact_is_hertzs():
    """Contact time 2.87 (m^2 / (R E*^2 V))^(1/5) and maximum approach
    (15 m V^2 / (16 E* R^(1/2)))^(2/5) within 2 % (measured -1.1 % and -0.1 % at a/R = 0.05:
    the finite sphere's departure from Hertz grows as a/R, -3 % at a/R = 0.1)."""
    run, b, tc, dmax = _dry_impact(0.05)
    assert b["touched"] and run.elasticity == "dynamic"
    assert b["contact_time"] / tc - 1 == pytest.approx(0.0, abs=0.02)
    assert b["max_compression_m"] / dmax - 1 == pytest.approx(0.0, abs=0.02)


@pytest.mark.slow
def test_restitution_tends_to_one_as_the_impact_slows():
    """Without damping the energy the sphere keeps ringing with after lift-off, 1 - e^2,
    grows with the impact speed, and e -> 1 as V -> 0."""
    loss = []
    for aR in (0.03, 0.06):
        run, b, _, _ = _dry_impact(aR, rtol=1e-4)
        loss.append(1 - b["restitution"] ** 2)
    assert 0 < loss[0] < loss[1] < 2e-3, loss


def _lowered(worked_modal, zeta, st, t_end):
    """The ringing worked sphere (gel damping zeta) lowered on a string (1 mm/s, 50 N/m, from
    50 um), integrated with the settings st to t_end [s] or its stop rule."""
    pt, u, _, gap = worked_modal
    sc = pt.scales
    nd = NDScene(height=50e-6 / sc.delta_H, string_speed=1e-3 * u.T / sc.delta_H,
                 string_stiffness=50.0 * sc.delta_H / sc.F, support_fraction=0.0, contact_height=1e-6 / sc.delta_H,
                 t_end=t_end / u.T, inertia=True, evaporation=True, ablation=False, v_scale=1e-3, film=True,
                 contact_modulus=pt.material.E / sc.P_H)
    sp = ElasticDropSystem(gap, sc.lam, u.Gamma, u.eps, nd, st, zeta, 100.0, 10)
    return integrate(gap, sc.lam, u.Gamma, u.eps, nd, {"h0": nd.height, "V": 0.0}, st, system=sp)


def test_a_ringing_sphere_on_a_string_has_no_rebound_apex(worked_modal):
    """Lowered on a string (1 mm/s, 50 N/m, from 50 um), the ringing sphere's modes make it
    wiggle (V > 0 for a moment) as the film takes its load: that is no rebound apex.  The
    default stop rule (apex) ended such a run 'float' after 29 steps with the string still
    carrying 99.85 % of the weight; it now runs on to its settling or t_end."""
    res = _lowered(worked_modal, 0.01, DropSettings(), 0.01)   # the default stop rule: apex
    assert res.outcome == "running" and not res.t_apex, res.message
    assert res.history.t[-1] * worked_modal[1].T == pytest.approx(0.01, rel=1e-9)


@pytest.mark.slow  # 70 s: three impacts of the worked sphere
def test_restitution_converges_in_the_fe_mesh():
    """One impact of the worked sphere (0.3 m/s from 1 mm, zeta = 0, rtol 1e-4) on the FE
    sphere's mesh at 10.7, 16 (the default) and 24 elements per contact radius: the
    restitution's changes shrink (measured 3.1e-5 then 1.1e-5, an apparent order 2.5 for the
    nominal 1.5x refinement) and the default is within 1e-4 of the finest."""
    m = Material(R=7e-3, E=50e3)
    ds = DropSettings(rtol=1e-4, stop_at="apex", max_time_s=600)
    e = []
    for n in (10.7, 16.0, 24.0):
        spec = ModalSpec(fe=replace(BALANCED, n_contact=n))
        run = run_scene(m, scales(m), DropScene(height=1e-3, velocity=0.3), drop_settings=ds, elasticity="dynamic",
                        ringing=Ringing(damping=0.0, spec=spec))
        e.append(run.bounces[0]["restitution"])
    d1, d2 = abs(e[1] - e[0]), abs(e[2] - e[1])
    assert d2 < 0.6 * d1 and d2 < 1e-4, e



@pytest.fixture(scope="module")
def float_state(worked_modal):
    """The worked sphere's steady float on the ringing sphere's slow limit G_res + A Omega^-2 B
    (the same film nodes) as a quasi-static Gap, and that float's state."""
    pt, u, st, gap = worked_modal
    lam, p = pt.scales.lam, gap.problem
    slow = Gap(FilmProblem(p.r, gap.quasi_static(), p.base, SPHERE), np.zeros(p.n))
    steady = newton(slow.problem, slow.problem.from_solution(solve_halfspace(lam, st)), lam, st, math.inf).state
    return slow, steady


def _oscillation(t, V):
    """(period, damping rate) of the sphere's decaying oscillation from its speed V(t): the
    mean interval between downward zero crossings, the decay of the speed's peaks."""
    down = [t[i] + (t[i + 1] - t[i]) * V[i] / (V[i] - V[i + 1]) for i in range(V.size - 1) if V[i] > 0 >= V[i + 1]]
    peaks = [i for i in range(1, V.size - 1) if V[i] > V[i - 1] and V[i] >= V[i + 1]]
    return float(np.mean(np.diff(down))), float(-np.polyfit(t[peaks], np.log(V[peaks]), 1)[0])


def _kicked(worked_modal, float_state, zeta, periods, steps, mu, ringing=True, skip=1 / 3):
    """A small kick (1e-4 of the float's speed scale) from the steady float, integrated at
    `steps` fixed steps per period 2 pi / Im mu: on the ringing sphere (its modes at their
    static amplitudes) or on the quasi-static slow limit.  Returns (t, V) after the first
    `skip` of the run (a third: where the kick's modal transient has died at zeta = 0.05)."""
    pt, u, _, gap = worked_modal
    slow, steady = float_state
    lam, period = pt.scales.lam, 2 * math.pi / abs(mu.imag)
    nd = NDScene(height=1.0, string_speed=None, string_stiffness=None, support_fraction=0.0, contact_height=1e-3,
                 t_end=periods * period, inertia=True, evaporation=True, ablation=False, v_scale=1e-9,
                 contact_modulus=pt.material.E / pt.scales.P_H)
    ds = DropSettings(frames=2, settle_tol=0.0, stop_at="settle")
    kick = {"P": steady.P, "h0": steady.h0, "V": 1e-4 * steady.h[0] * abs(mu.imag)}
    if ringing:
        sp = ElasticDropSystem(gap, lam, u.Gamma, u.eps, nd, ds, zeta, 100.0, 10)
        q = np.zeros(sp.nq)
        q[:sp.N] = sp.Bs @ steady.P
        res = integrate(gap, lam, u.Gamma, u.eps, nd, dict(kick, q=q), ds, fixed_dt=period / steps, system=sp)
    else:
        res = integrate(slow, lam, u.Gamma, u.eps, nd, kick, ds, fixed_dt=period / steps)
    assert res.outcome == "running"
    t, V = res.history.t, res.history.V
    keep = t >= skip * periods * period
    return t[keep], V[keep]


def test_the_ringing_float_oscillates_at_its_linearised_mode(worked_modal, float_state):
    """A kick from the steady float of the ringing sphere (zeta = 0.05, 9 periods): its period
    and damping against the root of the linearised float with the modes' dynamic compliance
    (dynamics.modes.ringing_mode, linear algebra, no time stepping).  Measured: 8e-5 and 9e-5
    at 400 steps a period, 3.3e-4 and 1.8e-3 at 200 (BDF2's numerical damping, third order
    in the step: the damping's error falls 20-fold)."""
    pt, u, _, gap = worked_modal
    steady = float_state[1]
    zeta = 0.05
    mu = ringing_mode(gap, zeta, pt.scales.lam, u.Gamma, steady.P, steady.h0)
    period, rate = 2 * math.pi / abs(mu.imag), -mu.real
    errs = []
    for steps in (200, 400):
        T, g = _oscillation(*_kicked(worked_modal, float_state, zeta, 9, steps, mu))
        errs.append((T / period - 1, g / rate - 1))
    assert abs(errs[1][0]) < 1e-3 and abs(errs[1][1]) < 1e-3, errs
    assert abs(errs[0][1]) > 5 * abs(errs[1][1]), errs


def test_the_float_tends_to_the_quasi_static_float_as_the_modes_stiffen(worked_modal, float_state):
    """The quasi-static limit of the float's small oscillation: with every mode's frequency
    scaled by s (and its force by s^2, so that its static amplitude stays), the ringing
    float's mode tends to the quasi-static drop's (dynamics.modes.sphere_mode on the slow
    limit) as the modes' inertia, (omega / Omega)^2 ~ s^-2.  Measured at zeta = 0, s = 1, 2,
    4, 8: damping -2.9e-2, -7.1e-3, -1.8e-3, -4.4e-4; frequency -5.4e-3 ... -8.4e-5 (order
    2.00).  The worked sphere itself (s = 1: its float's period 18.9 ms is 4.7 times its
    lowest mode's) is within 1e-2 of the quasi-static period, 3e-2 of its damping."""
    pt, u, _, gap = worked_modal
    slow, steady = float_state
    args = (pt.scales.lam, u.Gamma, steady.P, steady.h0)
    mq = sphere_mode(slow, *args)
    err = []
    for s in (1, 2, 4, 8):
        mr = ringing_mode(replace(gap, Omega=s * gap.Omega, B=s * s * gap.B), 0.0, *args)
        err.append((mr.imag / mq.imag - 1, mr.real / mq.real - 1))
    err = np.abs(np.array(err))
    orders = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(orders - 2) < 0.1), orders
    assert err[0, 0] < 1e-2 and err[0, 1] < 5e-2 and np.all(err[-1] < 1e-3), err


def test_the_ringing_float_keeps_the_quasi_static_period(worked_modal, float_state):
    """Integrated, with no gel damping: the ringing sphere's float and the quasi-static drop's
    on the slow limit (the same nodes, the same kick) oscillate with periods within 1e-2
    (measured 5.45e-3), and the difference is the modes' inertia that the linearised modes
    give (5.42e-3).  (Their damping differs by 3e-2, the same inertia: the test above; at
    zeta = 0 the kick's modal transient rings on, so the integrated damping is not measured
    here.)"""
    pt, u, _, gap = worked_modal
    slow, steady = float_state
    args = (pt.scales.lam, u.Gamma, steady.P, steady.h0)
    mq, mr = sphere_mode(slow, *args), ringing_mode(gap, 0.0, *args)
    Tq = _oscillation(*_kicked(worked_modal, float_state, 0.0, 3, 400, mq, ringing=False, skip=0))[0]
    Tr = _oscillation(*_kicked(worked_modal, float_state, 0.0, 3, 400, mq, skip=0))[0]
    assert Tr / Tq - 1 == pytest.approx(0.0, abs=1e-2)
    assert Tr / Tq - 1 == pytest.approx(mq.imag / mr.imag - 1, abs=1e-3)




def _settling(rtol):
    """Run until settled on the film (to 1e-6), at the local error rtol."""
    return DropSettings(settle_tol=1e-6, stop_at="settle", rtol=rtol)


def _assert_settled_at(res, float_state):
    slow, steady = float_state
    H = res.history
    assert res.outcome == "float" and H.support[-1] == 0.0, res.message
    h_neck, _ = neck_of(slow.problem.r, steady.h)
    assert H.h_center[-1] / steady.h[0] - 1 == pytest.approx(0.0, abs=1e-4)
    assert H.h_neck[-1] / h_neck - 1 == pytest.approx(0.0, abs=1e-4)
    assert H.min_gap[-1] / steady.h.min() - 1 == pytest.approx(0.0, abs=1e-4)


def test_a_string_lowering_settles_at_the_quasi_static_float(worked_modal, float_state):
    """The quasi-static limit of a slow deposition: the ringing sphere lowered on a string
    settles, once the string is slack, at the quasi-static drop's float on the same nodes (its
    fixed point: the steady float on the slow limit G_res + A Omega^-2 B) to 1e-4 in h(0), the
    neck and the minimum gap.  Measured at zeta = 0.3 and the default rtol 1e-4 (settled at
    0.93 s): 2.2e-8, 3.5e-9 and 1.4e-8; at the default zeta = 0.01 (settled at 3.4 s):
    1.8e-8, 2.3e-9, 1.1e-8.  Where it settles is exact; how soon is the integrator's once the
    float's oscillation is below the step's error tolerance (the next test)."""
    _assert_settled_at(_lowered(worked_modal, 0.3, _settling(1e-4), 1.5), float_state)


@pytest.mark.slow  # 10-15 s: 6,000 steps
def test_the_settling_float_decays_at_its_linearised_rate_where_the_steps_resolve_it(worked_modal, float_state):
    """The gel's damping against the integrator's, kept apart: after the string goes slack the
    float's oscillation (its peaks of h(0) over 0.04-0.19 s after slack, amplitudes 8e-4 ->
    3e-4 of h(0)) decays at the rate of the linearised ringing float (dynamics.modes.ringing_mode,
    7.329 /s at zeta = 0.3) to 2 % at rtol 1e-5 (measured 7.336 /s); at rtol 1e-4 the steps
    outgrow the float's period as its amplitude falls below about 1e-3 and the decay is
    numerical (measured 16.3 /s, more than twice the gel's).  Both settle at the same float."""
    pt, u, _, gap = worked_modal
    steady = float_state[1]
    rate = -ringing_mode(gap, 0.3, pt.scales.lam, u.Gamma, steady.P, steady.h0).real / u.T
    measured = []
    for rtol in (1e-5, 1e-4):
        res = _lowered(worked_modal, 0.3, _settling(rtol), 1.5)
        _assert_settled_at(res, float_state)
        H = res.history
        t, h = H.t * u.T, H.h_center / steady.h[0] - 1
        t0 = t[np.argmax(H.support == 0.0)] + 0.04
        pk = np.array([i for i in range(1, t.size - 1) if h[i] > h[i - 1] and h[i] >= h[i + 1]
                       and t0 <= t[i] < t0 + 0.15 and h[i] > 0])
        measured.append(-np.polyfit(t[pk], np.log(h[pk]), 1)[0])
    assert measured[0] / rate - 1 == pytest.approx(0.0, abs=2e-2), (measured, rate)
    assert measured[1] > 1.5 * rate, (measured, rate)
