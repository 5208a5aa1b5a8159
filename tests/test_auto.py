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
    assert err <= acc + 3e-5, (s.settings["rung"], err)
    assert s.message.startswith("auto:")


def test_auto_prefers_cheap_rungs():
    assert solve(lam=1e5, model="auto", accuracy=1e-3).settings["rung"] == "rigid"
    assert solve(lam=1e-6, model="auto", accuracy=1e-3).settings["rung"] == "halfspace:fast"
    assert solve(lam=1e-6, model="auto", accuracy=1e-4).settings["rung"] == "halfspace:default"
    # unreachable accuracy: the most accurate rung, and the choice says so
    s = solve(lam=1e-6, model="auto", accuracy=1e-9)
    assert s.settings["rung"] == "halfspace:fine" and "no rung reaches" in s.message


def test_shipped_table_matches_the_presets():
    """The ladder was measured with the preset definitions in use (else: re-run
    scripts/bench_models.py, which stamps the digest)."""
    assert not auto.stale(), "ladder.json is stale: re-run scripts/bench_models.py"
