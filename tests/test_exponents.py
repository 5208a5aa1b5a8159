"""The theory exponents: the dimensional laws follow from the lambda laws by the chain rule
through the scales, measured on the scales themselves (not restated)."""

import math

import pytest

from leidensweep.laws import exponents as ex
from leidensweep.scales import Material, scales


def _dln(name, axis, lo, hi):
    a, b = scales(Material(**{axis: lo})), scales(Material(**{axis: hi}))
    return math.log(getattr(b, name) / getattr(a, name)) / math.log(hi / lo)


def test_sphere_chain_factors_are_those_of_the_scales():
    assert _dln("lam", "R", 1e-3, 2e-3) == pytest.approx(ex.SPHERE_DLAM_DR, rel=1e-12)
    assert _dln("delta_H", "R", 1e-3, 2e-3) == pytest.approx(ex.SPHERE_DDELTA_DR, rel=1e-12)


def test_dimensional_laws_follow_from_the_lambda_laws():
    dlam, ddel = _dln("lam", "R", 1e-3, 2e-3), _dln("delta_H", "R", 1e-3, 2e-3)
    assert ex.chain(ex.CONTACT, dlam, ddel) == pytest.approx(ex.CONTACT_R, abs=1e-12)
    assert ex.chain(ex.NECK, dlam, ddel) == pytest.approx(ex.NECK_R, abs=1e-12)
    assert ex.chain(ex.LAMBDA[("h_center", "rigid")], dlam, ddel) == pytest.approx(ex.RIGID_R, abs=1e-12)
    # in E at fixed R: -1/3 (contact), -7/24 (neck), 0 (rigid)
    dlam, ddel = _dln("lam", "E", 1e4, 2e4), _dln("delta_H", "E", 1e4, 2e4)
    for a, want in ((ex.CONTACT, -1 / 3), (ex.NECK, -7 / 24), (1 / 2, 0.0)):
        assert ex.chain(a, dlam, ddel) == pytest.approx(want, abs=1e-12)
