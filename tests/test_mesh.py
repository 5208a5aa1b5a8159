"""Meshes: layout rules of leidensweep.mesh checked on the nodes themselves."""

import numpy as np
import pytest

from leidensweep.geometry import CYLINDER, SPHERE
from leidensweep.mesh import MeshSpec, band, make_mesh, neck_width


@pytest.mark.parametrize("lam", [1e-12, 1e-6, 1e-2, 1e3])
@pytest.mark.parametrize("g", [SPHERE, CYLINDER])
def test_nodes_start_at_zero_and_end_at_the_truncation_radius(lam, g):
    spec = MeshSpec()
    r = make_mesh(lam, spec, g)
    lo, hi = band(lam, spec.band_decades)
    assert r[0] == 0.0 and np.all(np.diff(r) > 0)
    assert r[-1] == pytest.approx(spec.trunc * g.lateral_scale(hi), rel=1e-12)
    assert not r.flags.writeable


def test_neck_zone_spacing_and_smooth_grading():
    lam = 1e-10
    spec = MeshSpec()
    r = make_mesh(lam, spec)
    lo, hi = band(lam, spec.band_decades)
    d = neck_width(lo)
    dr = np.diff(r)
    zone = (r[:-1] > 1 - spec.zone_in * neck_width(hi)) & (r[1:] < 1 + spec.zone_out * neck_width(hi))
    assert zone.sum() > 100
    assert np.max(dr[zone]) <= d / spec.n_neck * (1 + 1e-9)
    growth = dr[1:] / dr[:-1]
    assert np.max(growth[:-2]) < 1 + 2 * max(spec.grading, spec.far_growth)  # no jumps (last element closes on r_max)


def test_refine_divides_the_spacing():
    a = make_mesh(1e-6, MeshSpec())
    b = make_mesh(1e-6, MeshSpec(refine=2.0))
    assert b.size == pytest.approx(2 * a.size, rel=0.02)
    assert np.median(np.diff(b)) == pytest.approx(np.median(np.diff(a)) / 2, rel=0.05)


def test_lambdas_of_one_band_share_one_mesh():
    assert make_mesh(2e-7) is make_mesh(2.9e-7)            # [1e-7, 10^-6.5): one band
    assert make_mesh(2e-7) is not make_mesh(4e-7)          # the next band
    lo, hi = band(2e-7, 0.5)
    assert lo <= 2e-7 < hi and hi / lo == pytest.approx(10**0.5)
