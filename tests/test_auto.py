"""`model = "auto"`: the cheapest rung whose measured error meets the tolerance."""

import pytest

from leidensweep import solve
from leidensweep.models import auto


@pytest.mark.parametrize("lam", [1e-11, 1e-6, 1e-2, 1.0, 1e3, 1e5])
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


def test_table_is_conservative_between_grid_points():
    t = auto.table()
    lam = (t["lam"][3] * t["lam"][4]) ** 0.5
    e = auto.measured_error("hertz", lam)
    assert e == max(t["error"]["hertz"][3], t["error"]["hertz"][4])
