"""`model = "auto"`: the cheapest rung whose measured error meets the tolerance."""

import pytest

from leidensweep import solve
from leidensweep.models import auto


# 3.3e-5 and 4.4e2 lie between the table's grid points: the conservative rule must hold there too
@pytest.mark.parametrize("lam", [1e-11, 1e-6, 3.3e-5, 1e-2, 1.0, 4.4e2, 1e3, 1e5])
@pytest.mark.parametrize("acc", [1e-2, 1e-3, 2e-4])
def test_auto_meets_requested_accuracy(lam, acc):
    s = solve(lam=lam, model="auto", accuracy=acc)
    ref = solve(lam=lam, preset="fine", settings=None)
    err = max(abs(s.h_center / ref.h_center - 1), abs(s.h_neck / ref.h_neck - 1))
    # measured against 'fine' (itself ~1e-5 off the converged answer)
    assert err <= acc + 3e-5, (s.rung, err)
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
    s = solve(model="auto", accuracy=1e-2, **soft)
    assert s.rung == "fem" and s.model == "fem" and s.valid and not s.warnings
    s = solve(model="auto", accuracy=0.2, **soft)
    assert s.rung != "fem" and s.model != "fem"
    # the worked sphere at a loose target stays on the cheap half-space ladder
    assert solve(R=7e-3, E=50e3, model="auto", accuracy=2e-2).rung.startswith(("halfspace", "hertz"))


def test_finite_size_map_matches_the_reference_fem():
    """The map (measured with the corrected fem path, carried below l_H/R = 0.2 by its power
    law) against the half-space error measured with the reference path: the issue's
    0.06 % at (1e-4, 0.05) and 4.0-4.2 % at (1e-4, 0.38)."""
    assert auto.finite_size_error(1e-4, 0.05, 0.5) == pytest.approx(6e-4, rel=0.3)
    assert 0.040 <= auto.finite_size_error(1e-4, 0.38, 0.5) <= 0.055
    assert auto.finite_size_error(1e-4, 0.38, 0.3) > auto.finite_size_error(1e-4, 0.38, 0.5)


def test_no_valid_model_is_said_not_recommended():
    s = solve(R=40e-3, E=1e3, model="auto", preset="fast")  # l_H/R = 0.97
    assert not s.valid and "no model is valid here" in s.message
    assert not any("use model = fem" in w for w in s.warnings)
