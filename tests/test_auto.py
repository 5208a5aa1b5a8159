"""`model = "auto"`: the cheapest rung whose measured error meets the tolerance."""

import pytest

from leidensweep import solve
from leidensweep.models import auto


# 3.3e-5 and 4.4e2 lie between the table's grid points: the conservative rule must hold there too
@pytest.mark.parametrize("lam", [1e-11, 1e-6, 3.3e-5, 1e-2, 1.0, 4.4e2, 1e3, 1e5])
def test_auto_meets_requested_accuracy(lam):
    ref = solve(lam=lam, preset="fine", settings=None)   # one reference for the three targets
    for acc in (1e-2, 1e-3, 2e-4):
        s = solve(lam=lam, model="auto", accuracy=acc)
        err = max(abs(s.h_center / ref.h_center - 1), abs(s.h_neck / ref.h_neck - 1))
        # measured against 'fine' (itself ~1e-5 off the converged answer)
        assert err <= acc + 3e-5, (acc, s.rung, err)
        assert s.message.startswith("auto:")


def test_auto_prefers_cheap_rungs():
    assert solve(lam=1e5, model="auto", accuracy=1e-3).rung == "rigid"
    assert solve(lam=1e-6, model="auto", accuracy=1e-3).rung == "halfspace:fast"
    assert solve(lam=1e-6, model="auto", accuracy=1e-4).rung == "halfspace:default"
    # unreachable accuracy: the most accurate rung, and the choice says so
    s = solve(lam=1e-6, model="auto", accuracy=1e-9)
    assert s.rung == "halfspace:fine" and "no rung reaches" in s.message


def test_shipped_table_matches_the_presets():
    """The ladder was measured with the preset definitions in use (else: re-run
    scripts/bench_models.py, which stamps the digest)."""
    assert not auto.stale(), "ladder.json is stale: re-run scripts/bench_models.py"


# -- auto over (lambda, l_H/R, nu): the finite sphere exactly where the scene needs it ------
def test_auto_picks_fem_where_the_finite_size_error_is_too_large():
    soft = dict(R=23.6e-3, E=10e3)  # l_H/R = 0.38, Fig S4's softest sphere
    # (at 1e-2 the linear sphere's finite-strain error, ~4 %, is too large: the neo-Hookean
    # sphere, test_auto_picks_the_neohookean_sphere_where_the_linear_one_is_off)
    s = solve(model="auto", accuracy=6e-2, **soft)
    assert s.rung == "fem" and s.model == "fem" and s.valid and not s.warnings
    s = solve(model="auto", accuracy=0.2, **soft)
    assert s.rung != "fem" and s.model != "fem"
    # the worked sphere at a loose target stays on the cheap half-space ladder
    assert solve(R=7e-3, E=50e3, model="auto", accuracy=3e-2).rung.startswith(("halfspace", "hertz"))


def test_finite_size_map_matches_the_reference_fem():
    """The map (measured with the corrected fem path, carried below l_H/R = 0.2 by its power
    law) against the half-space error measured with the reference path: the issue's
    0.06 % at (1e-4, 0.05) and 4.0-4.2 % at (1e-4, 0.38)."""
    assert auto.finite_size_error(1e-4, 0.05, 0.5) == pytest.approx(6e-4, rel=0.3)
    assert 0.040 <= auto.finite_size_error(1e-4, 0.38, 0.5) <= 0.055
    assert auto.finite_size_error(1e-4, 0.38, 0.3) > auto.finite_size_error(1e-4, 0.38, 0.5)


def test_auto_picks_the_neohookean_sphere_where_the_linear_one_is_off():
    """The measured finite-strain map decides: the linear rungs where their error with the
    finite strain meets the accuracy, the neo-Hookean sphere where it does not, always past
    the linear sphere's limit, and no model past the neo-Hookean range.  The map's error
    is first order in l_H/R (halved with l_H/R) and vanishes at small strain."""
    from leidensweep import regimes

    e1, e2 = (auto.finite_strain_error(1e-4, lr, 0.5)["h_center"] for lr in (0.05, 0.1))
    assert 0 < e1 < 0.01 and e2 / e1 == pytest.approx(2.0, rel=0.3)
    assert auto.choose(1e-4, 5e-2, 0.38, 0.5)[0] == "fem"
    rung, err, note = auto.choose(1e-4, 1e-2, 0.38, 0.5)
    assert rung.startswith("neohookean:") and err <= 1e-2 and "finite-strain error" in note
    assert auto.choose(1e-4, 0.5, 0.7, 0.5)[0].startswith("neohookean:")   # past the linear limit: always
    rung, _, note = auto.choose(1e-4, 1e-2, regimes.NH_MAX_LH_OVER_R * 1.05, 0.5, regimes.FEM_MAX_LH_OVER_R,
                                regimes.NH_MAX_LH_OVER_R)
    assert "no model is valid here" in note
    # a lambda sweep (no l_H/R) never needs it
    assert not auto.choose(1e-4, 1e-3)[0].startswith("neohookean")


def test_no_valid_model_is_said_not_recommended():
    s = solve(R=40e-3, E=0.8e3, model="auto", preset="fast")  # l_H/R = 1.05, past every model
    assert not s.valid and "no model is valid here" in s.message
    assert not any("use model = fem" in w for w in s.warnings)


@pytest.mark.slow  # 10 s of refine-6 solves: the table itself is measured by scripts/accuracy_table.py (make bench)
def test_results_carry_their_measured_accuracy():
    """Every halfspace result says its measured error per quantity (the shipped table, from
    scripts/accuracy_table.py); checked here against an independent refine-6 solve where p_max
    is hardest (lambda = 0.021, 2.7 and 880): the default meets 1e-4 there, and the claim
    covers the actual error of each quantity."""
    from dataclasses import replace as dreplace

    from leidensweep.settings import PRESETS, SolverSettings

    for lam in (0.021, 2.7, 880.0):
        s = solve(lam, model="halfspace")
        ref = solve(lam, model="halfspace", settings=SolverSettings(mesh=dreplace(PRESETS["default"], refine=6.0)))
        for q in ("h_center", "h_neck", "p_max"):
            err = abs(getattr(s, q) / getattr(ref, q) - 1)
            assert err <= s.accuracy[q] and err < 1e-4, (lam, q, err, s.accuracy[q])
        assert s.summary()["accuracy"] == s.accuracy


def test_auto_says_when_no_rung_meets_the_accuracy():
    """R 18.46 mm, E 22.7 kPa, nu 0.35 at accuracy 1e-4: the linear spheres' errors there
    (the finite sphere's own 3.4e-4, measured against a 1.5x finer reference, plus the
    finite strain) and the neo-Hookean sphere's own 3e-4 exceed it; auto says so instead of
    claiming the accuracy, and takes the most accurate."""
    from leidensweep.models import registry

    pt = registry.AUTO.point(material=dict(R=18.46e-3, E=22.7e3, nu=0.35))
    rung, err, note = auto.choose(pt.lam, 1e-4, pt.lH_over_R, 0.35)
    assert rung == "neohookean:fine" and err > 1e-4
    assert "no rung reaches 0.0001" in note and "most accurate" in note
    loose = solve(model="auto", accuracy=0.2, R=18.46e-3, E=22.7e3, nu=0.35)
    assert "no rung reaches" not in loose.message


def test_auto_takes_the_cheapest_neohookean_mesh_that_meets_the_accuracy():
    """The neo-Hookean presets' own errors (the mesh study) pick the mesh: at l_H/R = 0.7 the
    fast mesh meets 1e-3, at 0.975 only default and fine do, and at 1e-4 none does (the finest
    is taken, and said).  The chosen preset is what the point is solved, costed and labelled
    with."""
    from leidensweep.models import registry
    from leidensweep.scene import Scene
    from leidensweep.settings import SolverSettings

    for lr, acc, want in ((0.7, 1e-3, "fast"), (0.975, 1e-3, "default"), (0.975, 1e-4, "fine")):
        rung, err, note = auto.choose(1e-4, acc, lr, 0.5)
        errs = {p: auto.neohookean_error(lr, p, 1e-4) for p in auto.NEOHOOKEAN_PRESETS}
        assert rung == f"neohookean:{want}" and err == errs[want], (lr, acc, rung, errs)
        assert err <= acc or err == min(errs.values())
        cheaper = auto.NEOHOOKEAN_PRESETS[: auto.NEOHOOKEAN_PRESETS.index(want)]
        assert all(errs[p] > acc for p in cheaper)
    pt = registry.AUTO.point(lam=1e-4, params=dict(lH_over_R=0.5))   # the linear sphere 5 % off
    scene = Scene(model="auto", accuracy=1e-3)
    res = registry.AUTO.resolve(pt, scene, SolverSettings())
    assert res.preset == "fast" and res.scene_for(scene).preset == "fast"
    assert res.settings.mesh == SolverSettings().mesh                 # the film mesh is not the choice
    label, seconds, *_ = registry.AUTO.cost(pt, scene, SolverSettings())
    assert label == "neohookean:fast"
    assert seconds == registry.NEOHOOKEAN.cost(pt, res.scene_for(scene), res.settings)[1]
    assert seconds < registry.NEOHOOKEAN.cost(pt, Scene(model="neohookean"), res.settings)[1]


def test_the_neohookean_error_grows_where_the_coarse_meshes_lose_the_neck():
    """The claim is at least each preset's measured distance from the fine preset (the
    speed-accuracy table, read here straight from its rows; at lambda >= 1e-4 its 1e-4 row),
    and auto then leaves the fast mesh: at lambda 4.7e-11, l_H/R 0.975 the fast mesh is
    3.7e-2 off in h_neck, so 1e-3 takes the default mesh (6e-4).  At l_H/R 0.9 both coarse
    meshes are 4.4e-2 off in h_neck, and the claim interpolated to 0.974 (Fig 2b's E = 1 kPa)
    is 1.01e-3: no coarse mesh meets 1e-3 there, so the finest is taken."""
    import json
    from importlib import resources

    rows = json.loads(resources.files("leidensweep").joinpath("data/neohookean_pareto.json").read_text())["rows"]
    fine = {(r["lH_over_R"], r["lam"]): r for r in rows if r["preset"] == "fine"}
    checked = 0
    for r in rows:
        f = fine.get((r["lH_over_R"], r["lam"]))
        if r["preset"] == "fine" or not (r["converged"] and f and f["converged"]):
            continue
        dist = max(abs(r[q] / f[q] - 1) for q in ("h_center", "h_neck"))
        assert auto.neohookean_error(r["lH_over_R"], r["preset"], r["lam"]) >= dist * (1 - 1e-12), r
        checked += 1
    assert checked >= 10
    assert auto.neohookean_error(0.5, "fast", 4.7e-11) > 10 * auto.neohookean_error(0.5, "fast", 1e-4)
    assert auto.neohookean_error(0.5, "fast", 1e-3) == auto.neohookean_error(0.5, "fast")
    assert auto.neohookean_rung(0.975, 1e-3, 4.7e-11)[0] == "neohookean:default"
    assert auto.neohookean_rung(0.974, 1e-3, 4.7e-11)[0] == "neohookean:fine"
    assert auto.neohookean_rung(0.9, 1e-3, 4.7e-11)[0] == "neohookean:fine"
    assert auto.neohookean_rung(0.7, 1e-3, 1e-4)[0] == "neohookean:fast"


def test_the_fem_claim_grows_below_the_benchmark_lambdas():
    """The finite sphere's stated error: as its benchmark scenes' (lambda 1.6e-5 to 1e-8) at
    and above their smallest lambda; below it, at least the small-lambda scenes' measured
    error from the nearest one at or below lambda (the corrected path's error grows there:
    4e-3 in h_center at lambda 1e-10), never less as lambda falls."""
    t = auto.accuracy_table()
    base = auto.fem_errors()
    assert auto.fem_errors(lam=1e-4) == base and auto.fem_errors(lam=1e-8) == base
    claims = [auto.fem_errors(lam=x)["h_center"] for x in (1e-8, 1e-9, 1e-10, 1e-11, 1e-13)]
    assert all(a <= b for a, b in zip(claims, claims[1:]))
    for row in t["fem_small_lambda"]:
        own = auto.fem_errors(lam=row["lam"])
        assert all(own[k] >= row["default"][k] for k in auto.QUANTITIES)
    assert auto.fem_errors(lam=1e-10)["h_center"] > 5 * base["h_center"]


@pytest.mark.slow  # two finite-sphere solves, the reference path's ~10 s
def test_the_fem_claim_covers_a_small_lambda_scene():
    """At lambda 3e-10, l_H/R 0.1 (between the small-lambda scenes, not one of them), the
    default path's h_center and h_neck against the reference path's are within what the
    result states."""
    from leidensweep.coupling import condensed, steady
    from leidensweep.halfspace import solve_halfspace

    lam, rc = 3e-10, 0.1
    hs = solve_halfspace(lam)
    ref = steady.solve_fem(lam, rc, 0.5, spec=condensed.REFERENCE, start=hs)
    got = steady.solve_fem(lam, rc, 0.5, start=hs)
    claim = auto.fem_errors(lam=lam)
    for q in ("h_center", "h_neck"):
        assert abs(getattr(got, q) / getattr(ref, q) - 1) <= claim[q], q
