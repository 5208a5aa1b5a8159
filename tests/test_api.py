"""The API layer: one registry refuses unknown names, one scene schema, validity warnings."""

import pytest

from leidensweep import ParameterError, Scene, solve
from leidensweep.geometry import get


@pytest.mark.parametrize("bad", ["cylindre", "Sphere", "", None, 3])
def test_unknown_geometry_is_refused_in_one_place(bad):
    with pytest.raises(ParameterError, match="geometry"):
        get(bad)
    with pytest.raises(ParameterError, match="geometry"):
        solve(lam=1.0, geometry=bad)


@pytest.mark.parametrize("kw,field", [({"model": "fem", "geometry": "cylinder"}, "model"),
                                      ({"model": "auto", "geometry": "cylinder"}, "model"),
                                      ({"relax": 0.3}, "relax"), ({"refine": 100}, "refine"),
                                      ({"tol": 2.0}, "tol"), ({"accuracy": 0}, "accuracy"),
                                      ({"preset": "turbo"}, "preset"), ({"max_iter": 1.5}, "max_iter")])
def test_scene_validation(kw, field):
    with pytest.raises(ParameterError) as e:
        Scene(**kw)
    assert e.value.field == field


def test_scene_settings_apply_overrides():
    st = Scene(preset="fast", refine=2.0, tol=1e-10, max_iter=7).settings()
    fast = Scene(preset="fast").settings()
    assert st.mesh.refine == 2 * fast.mesh.refine and st.tol == 1e-10 and st.max_iter == 7


def test_validity_warnings_follow_the_physics():
    # the worked sphere: l_H/R = 0.15, a thin film: nothing to warn about
    s = solve(R=7e-3, E=50e3)
    assert s.warnings == () and s.valid
    # R = 40 mm, E = 1 kPa: l_H/R ~ 0.97, past the linear spheres: only the neo-Hookean one
    w = solve(R=40e-3, E=1e3, preset="fast").warnings
    assert any("l_H/R" in x and "use model = neohookean" in x for x in w)
    # E = 0.8 kPa: l_H/R ~ 1.05, past what any model here is built for
    w = solve(R=40e-3, E=0.8e3, preset="fast").warnings
    assert any("l_H/R" in x and "nor is any model" in x for x in w)
    # l_H/R ~ 0.38 (Fig S4's softest sphere): the half-space model warns and points to fem
    w = solve(R=23.6e-3, E=10e3, preset="fast").warnings
    assert any("use model = fem" in x for x in w)
    # a tiny stiff sphere floats high: the film is not thin against its lateral scale
    w = solve(R=1e-5, E=1e11, preset="fast").warnings
    assert any("film is not thin" in x for x in w)


def test_cylinder_rungs_come_from_the_registry():
    """The cylinder's rigid rung is its own (not the sphere's): it approaches the cylinder's
    halfspace solve as lambda grows (0.8 % at 1e3, 0.04 % at 1e6, measured)."""
    err = {lam: abs(solve(lam=lam, model="rigid", geometry="cylinder").h_center
                    / solve(lam=lam, geometry="cylinder").h_center - 1) for lam in (1e3, 1e6)}
    assert err[1e6] < 1e-3 and err[1e6] < err[1e3] / 5
    assert solve(lam=1e3, model="rigid", geometry="cylinder").geometry == "cylinder"
