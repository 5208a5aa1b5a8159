"""One contract test over every registered model x geometry (as py-pde runs one
consistency test over every PDE class): the result is frozen and complete, carries the
load, names a registered rung, judges its own validity domain, reduces to its neighbour
rung at the edge of its domain, and (numerical models) its Newton direction is the
Jacobian's, checked against finite differences of the residual."""

import dataclasses
import math

import numpy as np
import pytest

from leidensweep import ParameterError, Scene, solve
from leidensweep.film import State
from leidensweep.geometry import get as get_geometry
from leidensweep.models import registry

#: a scene point inside each model's domain (lambda, point parameters)
INSIDE = {"rigid": (1e3, {}), "hertz": (1e-10, {}), "halfspace": (1e-3, {}), "auto": (1e-4, {}),
          "fem": (1e-4, {"lH_over_R": 0.1}), "neohookean": (1e-4, {"lH_over_R": 0.1}),
          # a time-dependent scene: dimensional; its result is the final state of a run
          "drop": (None, {"R": 7e-3, "E": 50e3, "height": 50e-6, "string_speed": 1e-3, "string_stiffness": 50.0,
                          "t_end": 1.0})}
CASES = [(m, g) for m, model in registry.REGISTRY.items() for g in model.geometries]
#: the neo-Hookean sphere's contract case costs ~10 s (tests/test_neohookean.py covers it fast)
SOLVE_CASES = [pytest.param(m, g, marks=pytest.mark.slow) if m == "neohookean" else (m, g) for m, g in CASES]


def test_every_model_has_a_case():
    assert set(INSIDE) == set(registry.NAMES)


@pytest.mark.parametrize("name,geometry", SOLVE_CASES)
def test_result_is_frozen_complete_and_balanced(name, geometry):
    lam, params = INSIDE[name]
    sol = solve(lam, model=name, geometry=geometry, preset="fast", **params)
    assert sol.converged and np.all(sol.h > 0)
    if name == "drop":
        assert sol.extras["outcome"] == "float"  # the lowered sphere settled: its film carries it
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.h0 = 0.0
    assert not sol.h.flags.writeable and not sol.p.flags.writeable
    # the rung is a registered model that supports this geometry
    rung = registry.family(sol.rung)
    assert rung.name == sol.model and geometry in rung.geometries
    # force balance from the profile: the geometry's exact weights of int (r) P dr
    g = get_geometry(geometry)
    if sol.p.size > 2:
        load = g.force_weights(sol.r) @ sol.p / g.force_target
        assert load == pytest.approx(1.0, abs=2e-3 if name in ("rigid", "hertz") else 1e-8)


@pytest.mark.parametrize("name,geometry", CASES)
def test_validity_domain(name, geometry):
    """A dimensional scene inside the model's domain is valid; one past its l_H/R limit is
    flagged, with the limit named (l_H/R past the largest any model handles)."""
    from leidensweep import regimes

    model = registry.get(name)
    assert model.validity(0.05, 1e-3) == []
    past = model.validity(regimes.NH_MAX_LH_OVER_R * 1.05, 1e-3)
    assert past and "l_H/R" in past[0]
    assert any("film is not thin" in w for w in model.validity(0.05, 0.5))


@pytest.mark.parametrize("name,lam,neighbour,tol", [
    ("rigid", 1e6, "halfspace", 1e-3),   # lambda -> infinity: the film carries an undeformed solid
    ("hertz", 1e-12, "halfspace", 1e-3),  # lambda -> 0: the Hertzian contact
])
@pytest.mark.parametrize("geometry", ["sphere", "cylinder"])
def test_reduction_to_the_neighbour_rung(name, lam, neighbour, tol, geometry):
    a = solve(lam, model=name, geometry=geometry)
    b = solve(lam, model=neighbour, geometry=geometry)
    assert a.h_center / b.h_center - 1 == pytest.approx(0.0, abs=tol)


@pytest.mark.slow  # 4.4 s: the same limit, with its order, runs fast in tests/test_fem.py::test_fast_converges_to_halfspace_at_second_order
def test_fem_reduces_to_halfspace_as_the_sphere_grows():
    """l_H/R -> 0: the finite sphere's contact height approaches the half-space one."""
    err = [abs(solve(1e-4, model="fem", lH_over_R=x, preset="fast").h_center
               / solve(1e-4, preset="fast").h_center - 1) for x in (0.2, 0.05)]
    assert err[1] < err[0] and err[1] < 5e-3


@pytest.mark.parametrize("name", [n for n, m in registry.REGISTRY.items() if n in ("halfspace", "fem")])
def test_newton_direction_matches_finite_differences(name):
    """For a state whose gap is consistent with its pressure, the Newton correction d solves
    J d = -R, so R(s + eps d) = (1 - eps) R(s) + O(eps^2): a finite-difference check of the
    exact Jacobian through the model's own film problem."""
    model = registry.get(name)
    lam, params = INSIDE[name]
    scene = Scene(model=name, preset="fast")
    pt = model.point(lam, params)
    prob = model.problem(pt, scene, scene.settings())
    s0 = prob.guess(lam)
    s0 = State(P=s0.P, h=prob.gap(s0.P, s0.h0), h0=s0.h0)
    R0 = prob.residual(s0, lam)
    dP, dh0, dh = prob.newton_step(s0, lam, R0)
    errs = []
    for eps in (1e-4, 1e-5):
        s = State(P=s0.P + eps * dP, h=s0.h + eps * dh, h0=s0.h0 + eps * dh0)
        errs.append(np.max(np.abs(prob.residual(s, lam) - (1 - eps) * R0)) / (eps * np.max(np.abs(R0))))
    assert errs[1] < 1e-3 and errs[1] < 0.2 * errs[0]  # first-order remainder: O(eps)


def test_one_point_rule_for_api_cli_and_configs():
    # a point parameter the model does not take is refused, naming the models that do
    with pytest.raises(ParameterError, match=r"only with model auto \| fem \| neohookean"):
        solve(1e-4, model="halfspace", lH_over_R=0.2)
    # lambda with the finite sphere's parameters: accepted for fem and auto alike (at an
    # accuracy the linear sphere meets and the half-space one does not: at l_H/R = 0.2,
    # nu = 0.3 their finite-strain error is 5.5 %, the half-space's finite size 3.9 % more)
    a = solve(1e-4, model="auto", nu=0.3, lH_over_R=0.2, accuracy=7e-2)
    assert registry.family(a.rung) is registry.FEM
    with pytest.raises(ParameterError, match="either lambda or dimensional"):
        solve(1e-4, model="fem", E=1e4)
    with pytest.raises(ParameterError, match="lH_over_R"):
        solve(1e-4, model="fem")


def test_sweep_keys_are_named_by_the_model():
    sphere = get_geometry("sphere")
    assert registry.HALFSPACE.key_names(sphere) == ("lam",)
    assert registry.FEM.key_names(sphere) == ("lam", "lH_over_R", "nu")
    pt = registry.FEM.point(1e-4, {"lH_over_R": 0.2})
    back = registry.FEM.point_of_key(registry.FEM.key(pt), sphere)
    assert back.lam == pt.lam and back.params == pt.params
    assert math.isclose(registry.AUTO.point(material={"R": 7e-3}).lH_over_R, 0.148, rel_tol=1e-2)


def test_cli_accepts_what_the_api_accepts():
    """The scene the issue found refused by the CLI and solved by the API: now one rule."""
    import json

    from click.testing import CliRunner

    from leidensweep.cli import cli

    # (accuracy 7e-2: the linear finite sphere's scene, as in test_one_point_rule_for_api_cli_and_configs)
    out = CliRunner().invoke(cli, ["solve", "--lambda", "1e-4", "--model", "auto", "--nu", "0.3",
                                   "--lH-over-R", "0.2", "--accuracy", "7e-2", "--format", "json"])
    assert out.exit_code == 0, out.output
    api = solve(1e-4, model="auto", nu=0.3, lH_over_R=0.2, accuracy=7e-2)
    assert registry.family(api.rung) is registry.FEM
    assert json.loads(out.output)["h_center"] == pytest.approx(api.h_center, rel=1e-12)
