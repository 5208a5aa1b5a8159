import math

import pytest

from leidensweep.errors import ParameterError
from leidensweep.scales import Material, check_lambda, scales


def test_lambda_three_ways():
    """Eq. 4 against Eq. S13 (Pi0 l_H^2 / (P_H delta_H^4)) and Eq. S15 (2pi/3 (l_S/l_H)^4)."""
    for kw in ({}, {"R": 2e-2, "E": 1e4, "nu": 0.3}, {"R": 1e-4, "E": 1e9, "nu": -0.5, "delta_T": 3.0}):
        m = Material(**kw)
        s = scales(m)
        eq_s13 = s.Pi0 * s.l_H**2 / (s.P_H * s.delta_H**4)
        l_S = (s.Pi0 / s.F) ** 0.25 * m.R
        eq_s15 = 2 * math.pi / 3 * (l_S / s.l_H) ** 4
        assert s.lam == pytest.approx(eq_s13, rel=1e-12)
        assert s.lam == pytest.approx(eq_s15, rel=1e-12)
        assert s.lH_over_R == pytest.approx(s.l_H / m.R, rel=1e-14)


def test_table_s1_scales_obey_hertz_contact_mechanics():
    """Not Table S1 retyped: the scales must satisfy Hertz's laws, each an independent
    relation -- the weight of the sphere, the force-indentation law F = (4/3) E* R^(1/2)
    d^(3/2) with d = delta_H and E* = E/(1-nu^2), and the semi-elliptic pressure of peak P_H
    carrying F over the disk of radius l_H."""
    for kw in ({}, {"R": 2e-2, "E": 1e4, "nu": 0.3}, {"R": 1e-4, "E": 1e9, "nu": -0.5}):
        m = Material(**kw)
        s = scales(m)
        assert s.F == pytest.approx(m.rho_solid * m.g * 4 / 3 * math.pi * m.R**3, rel=1e-14)
        E_star = m.E / (1 - m.nu**2)
        assert 4 / 3 * E_star * math.sqrt(m.R) * s.delta_H**1.5 == pytest.approx(s.F, rel=1e-12)
        assert s.delta_H == pytest.approx(s.l_H**2 / m.R, rel=1e-14)
        assert s.P_H * 2 * math.pi * s.l_H**2 / 3 == pytest.approx(s.F, rel=1e-12)


def test_paper_lambda_of_worked_example():
    lam = scales(Material()).lam
    assert 1e-5 <= lam <= 3e-5  # "lambda ~ 1e-5"


def test_scaling_exponents_of_lambda():
    """lambda ~ E^(4/3) R^(8/3) F^(-7/3) ~ E^(4/3) R^(-13/3) at fixed density."""
    a, b = scales(Material(E=1e4)).lam, scales(Material(E=2e4)).lam
    assert math.log(b / a) / math.log(2) == pytest.approx(4 / 3)
    a, b = scales(Material(R=1e-3)).lam, scales(Material(R=2e-3)).lam
    assert math.log(b / a) / math.log(2) == pytest.approx(8 / 3 - 7)


@pytest.mark.parametrize(
    "kw,field",
    [({"E": -1.0}, "E"), ({"R": 0.0}, "R"), ({"nu": 0.6}, "nu"), ({"nu": -1.0}, "nu"),
     ({"delta_T": -3}, "delta_T"), ({"eta": float("nan")}, "eta"), ({"kappa": "x"}, "kappa")],
)
def test_validation(kw, field):
    with pytest.raises(ParameterError) as e:
        Material(**kw)
    assert e.value.field == field
    assert field in str(e.value) and "allowed" in str(e.value)


def test_nu_half_allowed_and_lambda_check():
    Material(nu=0.5)
    with pytest.raises(ParameterError, match="lambda"):
        check_lambda(0.0)
    with pytest.raises(ParameterError, match="lambda"):
        check_lambda(float("inf"))
