"""The result type is frozen all the way down: fields, arrays and mappings (extras, settings,
accuracy), and it stays a plain dict to JSON and picklable to a pool's other processes."""

import copy
import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

from leidensweep.solution import FrozenDict, Solution


def _sol():
    return Solution(lam=1e-3, r=[0.0, 1.0], h=[1.0, 2.0], p=[1.0, 0.0], h0=0.5, model="halfspace",
                    settings={"tol": 1e-9, "mesh": {"n_core": 80.0}}, extras={"a": 1.0, "list": [1, 2]},
                    accuracy={"h_center": 1e-4})


def test_mappings_are_read_only_all_the_way_down():
    s = _sol()
    for m in (s.extras, s.settings, s.accuracy, s.settings["mesh"]):
        with pytest.raises(TypeError):
            m["a"] = 2
        with pytest.raises(TypeError):
            m.update(b=3)
        with pytest.raises(TypeError):
            m.pop("a", None)
    assert s.extras["list"] == (1, 2)            # lists become tuples
    with pytest.raises(ValueError):
        s.h[0] = 3.0                             # arrays are read-only


def test_a_frozen_result_is_still_data():
    s = _sol()
    assert json.loads(json.dumps(s.settings)) == {"tol": 1e-9, "mesh": {"n_core": 80.0}}
    back = pickle.loads(pickle.dumps(s))
    assert isinstance(back.extras, FrozenDict) and back.extras == s.extras
    assert copy.deepcopy(s).settings == s.settings
    t = replace(s, extras={**s.extras, "b": 2.0})   # a new result, not an edit
    assert "b" in t.extras and "b" not in s.extras
    assert np.array_equal(t.h, s.h)


def test_a_finite_sphere_field_is_read_only():
    from leidensweep.solid.linear import FemField

    f = FemField(r=np.zeros(3), z=np.zeros(3), u_r=np.zeros(3), u_z=np.zeros(3),
                 triangles=np.zeros((1, 3), int), lH_over_R=0.1, nu=0.5)
    with pytest.raises(ValueError):
        f.u_z[0] = 1.0


def test_the_neck_refinement_never_reports_a_negative_gap():
    """A touchdown's V-shaped minimum: the parabola through its three nodes dips below zero
    (to -0.008 here); the nodal minimum is reported instead.  A smooth minimum is refined."""
    from leidensweep.solution import neck_of

    assert neck_of(np.array([0.0, 1.0, 1.1, 2.0]), np.array([10.0, 0.01, 0.02, 5.0])) == (0.01, 1.0)
    r = np.linspace(0.0, 2.0, 21)
    h, r0 = neck_of(r, 1.0 + (r - 1.234) ** 2)
    assert h == pytest.approx(1.0, abs=1e-12) and r0 == pytest.approx(1.234, abs=1e-12)
