"""The sphere in time (leidensweep.dynamics) against exact limits: the Reynolds drainage
law, the steady solve, the linearised oscillation about the float; conservation of vapour
and of evaporated mass; the measured convergence orders; and one-line errors."""

import math
from dataclasses import replace

import numpy as np
import pytest

from leidensweep import drop, solve
from leidensweep.cli import main
from leidensweep.config import ConfigError, loads
from leidensweep.coupling.compliance import HALFSPACE, RIGID
from leidensweep.dynamics.integrator import integrate
from leidensweep.dynamics.modes import sphere_mode
from leidensweep.dynamics.run import run
from leidensweep.dynamics.scene import DropScene, DropSettings, NDScene, Units
from leidensweep.scales import Material, scales
from leidensweep.settings import settings_for

M = Material()
SC = scales(M)
U = Units.of(M, SC)


def _drainage_end(refine: float, steps: int) -> float:
    """D(t_end)/D0 of a rigid sphere under its weight without evaporation, fixed steps."""
    tau = 6 * math.pi * M.eta * M.R**2 / SC.F
    scene = DropScene(height=10e-6, contact_height=1e-9, t_end=2 * tau, inertia=False, evaporation=False)
    st = settings_for("default")
    st = replace(st, mesh=replace(st.mesh, refine=refine))
    r = run(M, SC, scene, RIGID, st, DropSettings(), fixed_dt=2 * tau / U.T / steps)
    return r.history.h0[-1] * SC.delta_H / 10e-6


@pytest.mark.slow  # 5 s of convergence orders (test_adaptive_steps_follow_the_drainage_law stays in make test)
def test_squeeze_film_drainage_law_and_convergence_orders():
    """W = 6 pi eta R^2 (-dD/dt) / D, so D(t) = D0 exp(-W t / (6 pi eta R^2)): the time steps
    converge at second order (BDF2), the film mesh at second order, and the extrapolated
    limit meets the law to 1e-3 (measured: 4.4e-3 on the default mesh, 1.1e-3 on refine 2,
    5e-5 extrapolated)."""
    exact = math.exp(-2.0)
    t = {k: _drainage_end(1.0, k) for k in (20, 40, 80)}
    e1, e2 = abs(t[20] - t[40]), abs(t[40] - t[80])
    assert 1.7 < math.log2(e1 / e2) < 2.8  # time order
    s1 = _drainage_end(1.0, 80) / exact - 1
    s2 = _drainage_end(2.0, 80) / exact - 1
    assert 1.7 < math.log2(abs(s1) / abs(s2)) < 2.5  # mesh order
    assert abs((4 * s2 - s1) / 3) < 1e-3 and abs(s2) < 2e-3


def test_adaptive_steps_follow_the_drainage_law():
    tau = 6 * math.pi * M.eta * M.R**2 / SC.F
    r = drop(R=M.R, E=M.E, height=10e-6, compliance="rigid", evaporation=False, inertia=False,
             contact_height=1e-9, t_end=2 * tau, rtol=1e-5)
    D = r.result.history.h0 * SC.delta_H
    t = r.time_s
    law = D[0] * np.exp(-(t - t[0]) / tau)
    assert r.outcome == "running" and np.max(np.abs(D / law - 1)) < 6e-3  # the default mesh's 4.4e-3


def test_the_quadratic_guess_only_saves_newton_iterations(monkeypatch):
    """Newton's start from the last three states (Integrator.guess) against the linear one
    it replaced: the same accepted and rejected steps and the same drop to the Newton
    tolerance, in fewer iterations (a wrong extrapolation would cost iterations or steps)."""
    from leidensweep.dynamics.integrator import Integrator

    def run():
        return drop(R=7e-3, E=50e3, height=100e-6, t_end=0.004, velocity=0.02)

    quad = run()
    quadratic = Integrator.guess

    def linear(self, x, dt, w):
        back, self.back = self.back, None
        try:
            return quadratic(self, x, dt, w)
        finally:
            self.back = back

    monkeypatch.setattr(Integrator, "guess", linear)
    lin = run()
    a, b = quad.result, lin.result
    assert (a.steps, a.rejected) == (b.steps, b.rejected) and a.outcome == b.outcome
    # against the offset's range (it passes through zero): measured 4.2e-8 over a whole rebound
    # at the default Newton tolerance (1e-4 rtol)
    d = np.max(np.abs(a.history.h0 - b.history.h0)) / np.ptp(b.history.h0)
    assert d < 1e-6, d
    assert a.newton_iterations < 0.95 * b.newton_iterations, (a.newton_iterations, b.newton_iterations)


@pytest.mark.parametrize("compliance", ["halfspace", "fem"])
def test_slow_lowering_settles_on_the_steady_solve(compliance):
    """A string lowered at 1 mm/s hands the weight to the film; the settled float is the
    steady solve of the same scene (measured: ~1e-6 in h_center and h_neck)."""
    run = drop(R=7e-3, E=50e3, height=50e-6, t_end=1.5, string_speed=1e-3, string_stiffness=50.0,
               compliance=compliance)
    ref = solve(R=7e-3, E=50e3, model="fem" if compliance == "fem" else "halfspace")
    f = run.final()
    assert run.outcome == "float" and f["support_fraction"] == 0.0
    assert f["h_center_m"] / ref.h_center_m == pytest.approx(1.0, abs=1e-4)
    assert f["h_neck_m"] / ref.h_neck_m == pytest.approx(1.0, abs=1e-4)
    assert f["supported_fraction"] == pytest.approx(1.0, abs=1e-4)
    # vapour mass per step to the solver's tolerance: within 100 of its accepted residual (the
    # balance sums the rows, each judged against its own terms: measured at most 70)
    H = run.result.history
    assert np.all(H.mass_error <= 100 * H.residual + 1e-9)


def test_constant_support_equals_the_steady_solve_with_a_lighter_weight():
    run = drop(R=7e-3, E=50e3, height=30e-6, t_end=0.5, support_fraction=0.3, inertia=False)
    ref = solve(R=7e-3, E=50e3, support_fraction=0.3)
    f = run.final()
    assert run.outcome == "float"
    assert f["h_center_m"] / ref.h_center_m == pytest.approx(1.0, abs=1e-4)
    assert f["supported_fraction"] == pytest.approx(0.7, abs=1e-4)
    # and the steady scene with a support is the scene with the weight scaled by (1 - F)
    assert ref.h_center_m == pytest.approx(solve(R=7e-3, E=50e3, g=9.81 * (1 - 0.3)).h_center_m, rel=1e-12)


def test_small_oscillation_matches_the_linearised_float():
    """A small kick from the steady float: frequency and damping of the integration against
    the sphere mode of the linearised problem (the film as spring and dashpot, from the
    steady Jacobian); the numerical damping of BDF2 falls at third order in the step."""
    st = settings_for("fast")
    steady = solve(R=7e-3, E=50e3, preset="fast")
    gap = HALFSPACE.build(SC.lam, SC.lH_over_R, 0.5, st)
    mu = sphere_mode(gap, SC.lam, U.Gamma, steady.p, steady.h0)
    w, g = abs(mu.imag), -mu.real
    assert g > 0  # the worked sphere's float is stable (weakly damped: Q ~ 2700)
    period = 2 * np.pi / w
    errs = []
    for per in (200, 400):
        nd = NDScene(height=1.0, string_speed=None, string_stiffness=None, support_fraction=0.0,
                     contact_height=1e-3, t_end=3 * period, inertia=True, evaporation=True, ablation=False,
                     v_scale=1e-9)
        r = integrate(gap, SC.lam, U.Gamma, U.eps, nd,
                         {"P": steady.p, "h0": steady.h0, "V": 1e-4 * steady.h_center * w},
                         DropSettings(frames=2, settle_tol=0.0, stop_at="settle"), fixed_dt=period / per)
        V, t = r.history.V, r.history.t
        down = [t[i] + (t[i + 1] - t[i]) * V[i] / (V[i] - V[i + 1]) for i in range(V.size - 1) if V[i] > 0 >= V[i + 1]]
        peaks = [i for i in range(1, V.size - 1) if V[i] > V[i - 1] and V[i] >= V[i + 1]]
        gam = -np.polyfit(t[peaks], np.log(V[peaks]), 1)[0]
        errs.append((np.mean(np.diff(down)) / period - 1, gam / g - 1))
    assert abs(errs[1][0]) < 1e-2 and abs(errs[1][1]) < 1e-2
    assert abs(errs[0][1]) / abs(errs[1][1]) > 5  # ~2^3


def test_vapour_and_evaporated_mass_are_conserved_with_ablation():
    run = drop(R=7e-3, E=50e3, height=50e-6, t_end=0.3, string_speed=1e-3, string_stiffness=50.0, ablation=True,
               preset="fast")
    H = run.result.history
    # storage = production - outflow, every step, to the step's accepted Newton residual
    assert np.all(H.mass_error <= 10 * H.residual + 1e-9) and np.median(H.mass_error) < 1e-9
    # the ablated gel volume is rho_v / rho_s times the vapour volume produced (Table S2's
    # vapour density 0.5 kg/m^3 over the gel's 1000 kg/m^3, typed here)
    assert H.ablated[-1] > 0
    assert H.ablated[-1] == pytest.approx((0.5 / 1000.0) * H.evaporated[-1], rel=2e-3)


def test_the_string_force_follows_the_lowering_history():
    """The string's force over a lowering, from the run's own history of the sphere's height:
    F_s / W = max(0, 1 + K (H - S t - D) / W) with t the time since release [s] and D the
    lowest point's height [m], computed here in SI from the inputs (S = 1 mm/s, K = 50 N/m,
    H = 50 um, W = (4/3) pi R^3 rho g typed from Table S2): the string carries the weight at
    release and goes slack as the film takes it."""
    R, S, K, H0 = 7e-3, 1e-3, 50.0, 50e-6
    run = drop(R=R, E=50e3, height=H0, t_end=0.5, string_speed=S, string_stiffness=K, preset="fast")
    Hs = run.result.history
    W = 4.0 / 3.0 * np.pi * R**3 * 1000.0 * 9.81
    t = run.time_s                                   # since release [s]
    D = Hs.h0 * run.units.scales.delta_H             # [m]
    expected = np.maximum(0.0, 1.0 + K * (H0 - S * t - D) / W)
    assert run.outcome == "float" and expected[0] == pytest.approx(1.0, abs=1e-9)   # settled on the film
    assert expected[-1] == 0.0 and np.any((expected > 0.1) & (expected < 0.9))   # slack at the end
    assert np.max(np.abs(Hs.support - expected)) < 1e-9


def test_ablation_removes_the_neck():
    """Diaz-Melian et al.: curvature inversion just after deposition, gone as evaporation
    reshapes the underbelly (the neck closes where the gap, and so the loss, is smallest)."""
    kw = dict(R=7e-3, E=50e3, height=50e-6, t_end=1.0, string_speed=1e-3, string_stiffness=50.0, preset="fast")
    plain, abl = drop(**kw), drop(**kw, ablation=True)
    assert plain.final()["r_neck_m"] > 0  # the steady float has a neck
    H = abl.result.history
    assert np.any(H.r_neck > 0) and H.r_neck[-1] == 0.0


def test_a_fast_drop_touches_and_a_slow_one_floats():
    slow = drop(R=7e-3, E=50e3, height=1e-3, velocity=0.05, stop_at="apex", preset="fast", rtol=1e-3)
    assert slow.outcome == "float" and slow.min_gap_m > 1e-6 and slow.summary()["t_apex"]
    assert slow.energy_error < 1e-3
    assert not slow.valid and "elastic inertia" in slow.warnings[0]  # 5 cm/s is too fast for quasi-static elasticity
    fast = drop(R=7e-3, E=50e3, height=1e-3, velocity=3.0, delta_T=20.0, stop_at="apex", preset="fast", rtol=1e-3)
    assert fast.outcome == "touch" and fast.t_touch > 0


@pytest.mark.parametrize("args,field", [
    (["--velocity", "-1"], "velocity"),
    (["--height", "0"], "height"),
    (["--height", "1e-3", "--contact-height", "2e-3"], "contact-height"),
    (["--support-fraction", "1.0"], "support-fraction"),
    (["--string-speed", "1e-3"], "string-stiffness"),
    (["--string-speed", "1e-3", "--string-stiffness", "10", "--velocity", "1"], "velocity"),
    (["--t-end", "-1"], "t-end"),
    (["--max-steps", "0"], "max-steps"),
    (["--max-steps", "2.5"], "max-steps"),
    (["--max-steps", "1e7"], "max-steps"),
])
def test_bad_drop_input_is_one_line(args, field, capsys):
    assert main(["drop", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err


def test_drop_json_dataset_and_sweep(tmp_path, capsys):
    """The JSON contract, the saved time series, and a sweep over velocity x superheat with
    its outcomes and checkpoints (each chunk's extras read back)."""
    import json

    import xarray as xr

    from leidensweep.config import loads
    from leidensweep.sweep import run

    out = tmp_path / "run.nc"
    assert main(["drop", "--velocity", "0.05", "--stop-at", "apex", "--preset", "fast", "--rtol", "1e-3",
                 "--format", "json", "--save", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("outcome", "t_touch", "t_settle", "min_gap_m", "steps", "wall_time_s", "final"):
        assert k in d
    assert set(d["final"]) >= {"h_center_m", "h_neck_m", "supported_fraction"}
    with xr.open_dataset(out) as ds:
        assert ds.D.attrs["units"] == "m" and ds.h.dims == ("frame", "node") and ds.time.size == d["steps"] + 1
        assert float(ds.min_gap.min()) == pytest.approx(d["min_gap_m"], rel=1e-12)
    cfg = loads('[scene]\nmodel = "drop"\npreset = "fast"\n[point]\nheight = 1e-3\nstop_at = \"apex\"\nrtol = 1e-3\n'
                '[grid]\nvelocity = [0.1, 3.0]\ndelta_T = [20.0, 200.0]\n', name="phase")
    rep = run(cfg, tmp_path / "phase.nc", workers=1, quiet=True)
    assert rep.n_points == 4 and not rep.failures
    with xr.open_dataset(tmp_path / "phase.nc") as ds:
        assert ds.outcome.dims == ("velocity", "delta_T")
        assert str(ds.outcome.sel(velocity=0.1, delta_T=200.0).values) == "float"
        assert str(ds.outcome.sel(velocity=3.0, delta_T=20.0).values) == "touch"
        assert np.isfinite(float(ds.t_touch.sel(velocity=3.0, delta_T=20.0)))
        assert int(ds.valid.sum()) == 0 and "elastic inertia" in str(ds.warning.values.ravel()[0])


def test_checkpoint_chunks_keep_the_extras(tmp_path):
    import io

    from leidensweep.store import record
    from leidensweep.checkpoints import decode_chunk, encode_chunk

    sol = solve(model="drop", R=7e-3, E=50e3, velocity=0.05, stop_at="apex", preset="fast")
    rec = {**record(sol), "lam": sol.lam, "key": [sol.lam, 1.0]}
    buf = io.BytesIO()
    np.savez(buf, **encode_chunk([rec], {"key_names": ["lam", "x"]}))
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as z:
        back = decode_chunk(z)[0]
    assert back["x_outcome"] == "float" and back["x_min_gap_m"] == pytest.approx(sol.extras["min_gap_m"])
    assert back["warnings"] == list(sol.warnings) and back["warnings"]


@pytest.mark.slow  # 5 s: a step-convergence study (400 and 800 steps a period); make test-all / make bench
def test_unstable_float_grows_at_the_eigenvalue():
    """Large soft spheres at low superheat (R 40 mm, E 10 kPa, delta_T 20 K, lambda 1.8e-10;
    docs/stability_map.md): the linearised float is weakly unstable (Re mu / |mu| = +5.7e-6,
    mesh-converged).  The time integration grows at that rate: BDF2's numerical damping
    (third order in dt) is removed by extrapolating 400 and 800 steps per period."""
    m = Material(R=40e-3, E=1e4, delta_T=20.0)
    sc, st = scales(m), settings_for("fast")
    u = Units.of(m, sc)
    steady = solve(R=40e-3, E=1e4, delta_T=20.0, preset="fast")
    gap = HALFSPACE.build(sc.lam, sc.lH_over_R, 0.5, st)
    mu = sphere_mode(gap, sc.lam, u.Gamma, steady.p, steady.h0)
    assert mu.real > 0
    period = 2 * np.pi / abs(mu.imag)
    rate = {}
    for per in (400, 800):
        nd = NDScene(height=1.0, string_speed=None, string_stiffness=None, support_fraction=0.0,
                     contact_height=1e-5, t_end=5 * period, inertia=True, evaporation=True, ablation=False,
                     v_scale=1e-12)
        r = integrate(gap, sc.lam, u.Gamma, u.eps, nd,
                         {"P": steady.p, "h0": steady.h0, "V": 1e-4 * steady.h_center * abs(mu.imag)},
                         DropSettings(frames=2, settle_tol=0.0, newton_tol=1e-12, stop_at="settle"),
                         fixed_dt=period / per)
        V, t = r.history.V, r.history.t
        peaks = [i for i in range(1, V.size - 1) if V[i] > V[i - 1] and V[i] >= V[i + 1]]
        rate[per] = np.polyfit(t[peaks], np.log(V[peaks]), 1)[0]
    assert (8 * rate[800] - rate[400]) / 7 / mu.real == pytest.approx(1.0, abs=1e-2)  # measured 1.0013


def test_a_capped_drop_stops_and_says_so_never_another_outcome(capsys):
    """A cap is a resource limit: a drop throttled to a tiny wall-time cap, or a few steps,
    ends `stopped` with the state it reached and a message naming the cap (exit status 4),
    where the same drop uncapped is decided; the capped run is the start of the full one."""
    kw = dict(R=7e-3, E=50e3, height=1e-3, velocity=0.1, preset="fast", rtol=1e-3)
    full = drop(**kw)
    assert full.outcome in ("float", "touch")
    cut = drop(**kw, max_time_s=1e-9)
    assert cut.outcome == "stopped" and "wall-time cap" in cut.result.message
    few = drop(DropScene(height=1e-3, velocity=0.1), settings=DropSettings(rtol=1e-3, max_steps=5),
               R=7e-3, E=50e3, preset="fast")
    assert few.outcome == "stopped" and "step cap" in few.result.message and few.result.steps == 5
    assert "--max-steps" in few.result.message
    n = few.result.history.h0.size
    assert np.array_equal(few.result.history.h0, full.result.history.h0[:n])
    assert main(["drop", "--velocity", "0.1", "--preset", "fast", "--max-time", "1e-9", "--quiet"]) == 4
    assert "stopped" in capsys.readouterr().out
    assert main(["drop", "--velocity", "0.1", "--preset", "fast", "--max-steps", "5", "--quiet"]) == 4
    assert "step cap of 5 steps" in capsys.readouterr().out


def test_a_free_fall_that_outlasts_t_end_reports_where_the_sphere_is():
    """A drop still falling freely at t_end (a 5 m release, or a support carrying all but a
    millionth of the weight) reports its height at t_end, H - g (1 - F) t^2 / 2, typed here;
    never the integration's start state."""
    r = drop(R=7e-3, E=50e3, height=5.0, t_end=1.0)
    assert r.outcome == "running" and r.min_gap_m == pytest.approx(5.0 - 0.5 * 9.81 * 1.0**2, rel=1e-12)
    r = drop(R=7e-3, E=50e3, height=1e-3, t_end=1.0, support_fraction=0.5, preset="fast")
    assert r.outcome in ("float", "touch")   # 2.2 ms of free fall at g/2 are well inside t_end
    txt = main(["drop", "--height", "5", "--quiet"])   # no steps at all: text mode prints, exit 0
    assert txt == 0


def test_a_drop_sweep_with_a_support_stores_what_the_api_computes(tmp_path):
    """A support acts in the drop's dynamics, not in its scales: a sweep with support_fraction
    stores the heights, lambda and scales of the run the API computes for the same scene, and
    solve(model="drop") counts the support once."""
    import xarray as xr

    from leidensweep.sweep import run as run_sweep

    cfg = loads('[scene]\nmodel = "drop"\npreset = "fast"\nsupport_fraction = 0.5\n[material]\nR = "7 mm"\n'
                'E = "50 kPa"\n[point]\nheight = "0.1 mm"\nrtol = 1e-3\n[grid]\nvelocity = [0.01, 0.02]\n',
                name="support")
    out = tmp_path / "support.nc"
    assert run_sweep(cfg, out, workers=1, quiet=True).exit_code == 0
    with xr.open_dataset(out) as ds:
        for j, V in enumerate(ds.velocity.values):
            api = drop(R=7e-3, E=50e3, height=1e-4, velocity=float(V), support_fraction=0.5, preset="fast",
                       rtol=1e-3)
            assert float(ds.h_center_m.values[j]) == pytest.approx(api.final()["h_center_m"], rel=1e-9)
            assert float(ds.lam.values[j]) == pytest.approx(SC.lam, rel=1e-12)   # the full weight's
    sol = solve(model="drop", R=7e-3, E=50e3, height=1e-4, velocity=0.01, support_fraction=0.5, preset="fast",
                rtol=1e-3)
    api = drop(R=7e-3, E=50e3, height=1e-4, velocity=0.01, support_fraction=0.5, preset="fast", rtol=1e-3)
    assert sol.h_center_m == pytest.approx(api.final()["h_center_m"], rel=1e-9)


def test_drop_configs_validate_as_the_cli_does():
    """The one table: a config's [point] is checked like the CLI's options, when it is read
    (rtol 0.5, ablation 0.5, velocity = true), its combinations before the sweep (a string
    with only its speed), and tol is refused for a drop."""
    head = '[scene]\nmodel = "drop"\n[material]\nR = "7 mm"\n[point]\n'
    for bad, field in (("rtol = 0.5", "rtol"), ("ablation = 0.5", "ablation"), ("velocity = true", "velocity"),
                       ('stop_at = "never"', "stop_at"), ('compliance = "elastic"', "compliance")):
        with pytest.raises(ConfigError, match=field):
            loads(head + bad + "\n[grid]\nE = [5e4]\n")
    from leidensweep.errors import ParameterError
    from leidensweep.sweep import plan

    with pytest.raises(ParameterError, match="string"):    # at planning: exit 2, before any solve
        plan(loads(head + "string_speed = 1e-3\n[grid]\nE = [5e4]\n"))
    with pytest.raises(ConfigError, match="tol"):
        loads('[scene]\nmodel = "drop"\ntol = 0.5\n[material]\nR = "7 mm"\n[grid]\nE = [5e4]\n')


def test_auto_rings_the_sphere_where_an_impact_is_short_against_its_lowest_mode():
    """choose_elasticity: the worked sphere's impacts last 1-3 periods of its n = 2 mode
    (dynamic); a slow string lowering lasts thousands (quasi-static); a scene outside the finite
    sphere's l_H/R range stays quasi-static, with the reason."""
    from leidensweep.dynamics.run import choose_elasticity, hertz_periods
    from leidensweep.dynamics.scene import DropScene
    from leidensweep.models import registry

    pt = registry.HALFSPACE.point(material={})
    m, s = pt.material, pt.scales
    # t_c / T_2 = 1.24 (c_s / V)^(1/5) at nu = 1/2 (typed from Hertz and Lamb's eta_2 = 2.6656)
    c_s = (m.E / 3 / m.rho_solid) ** 0.5
    assert hertz_periods(m, 0.3) == pytest.approx(1.24 * (c_s / 0.3) ** 0.2, rel=1e-2)
    assert choose_elasticity(m, s, DropScene(velocity=0.3), "auto")[0] == "dynamic"
    slow = DropScene(height=300e-6, string_speed=1e-6, string_stiffness=50.0)
    assert choose_elasticity(m, s, slow, "auto")[0] == "quasi-static"
    big = registry.HALFSPACE.point(material={"R": 0.2, "E": 1e3})
    kind, why = choose_elasticity(big.material, big.scales, DropScene(velocity=0.3), "auto")
    assert kind == "quasi-static" and "range" in why
