"""The free sphere's axisymmetric modes (solid/modes.py) against Lamb (1882): his frequency
equation solved by a root finder reproduces the published table, and the FE eigenproblem
K phi = omega^2 M phi of the linear sphere meets those roots to 1e-3 on the default mesh,
converging at second order (the polygonal boundary's error), with no locking at nu -> 0.5."""

import numpy as np
import pytest

from leidensweep.solid.linear import SphereElasticity
from leidensweep.solid.meshes import uniform_sphere_mesh
from leidensweep.solid.modes import free_modes, lamb_roots

#: omega R / c_s of the lowest axisymmetric spheroidal modes (n = 2, n = 1 -- its first non-zero
#: one: n = 1 also has the rigid translation at zero --, n = 0 the breathing mode), typed from
#: the table they were computed for; n = 2 and n = 0 at nu = 0.25 are Lamb's published roots
TABLE = {0.25: {2: "2.6399", 1: "3.4245", 0: "4.4400"}, 0.45: {2: "2.6615", 1: "3.7975", 0: "10.005"},
         0.4999: {2: "2.6656"}}
#: the default mesh of the free sphere's modes (element size, units of R; 0.1 in docs/dynamics.md's
#: table too)
DEFAULT_SIZE = 0.2


def _lowest(modes, n):
    return next(m for m in modes if m.degree == n)


def test_lambs_equation_gives_the_table():
    """Each root to half a unit of the table's last printed digit."""
    for nu, row in TABLE.items():
        for n, eta in row.items():
            got = lamb_roots(n, nu)[0]
            half_unit = 0.5 * 10.0 ** -len(eta.split(".")[1])
            assert abs(got - float(eta)) <= 1.01 * half_unit, (nu, n, got)


@pytest.fixture(scope="module")
def modes():
    return {nu: free_modes(SphereElasticity(uniform_sphere_mesh(DEFAULT_SIZE), nu), 16) for nu in TABLE}


def test_fe_modes_meet_lambs_roots_on_the_default_mesh(modes):
    for nu, row in TABLE.items():
        for n in row:
            m = _lowest(modes[nu], n)
            assert m.purity > 0.99, (nu, n, m.purity)    # one Legendre degree: the identification holds
            assert m.eta / lamb_roots(n, nu)[0] - 1 == pytest.approx(0.0, abs=1e-3), (nu, n, m.eta)


def test_the_modes_converge_at_second_order_in_the_element_size():
    nu, n = 0.25, 2
    ref = lamb_roots(n, nu)[0]
    err = [abs(_lowest(free_modes(SphereElasticity(uniform_sphere_mesh(h), nu), 4), n).eta / ref - 1)
           for h in (2 * DEFAULT_SIZE, DEFAULT_SIZE)]
    order = np.log2(err[0] / err[1])
    assert 1.7 < order < 2.5, (err, order)        # measured 2.01


def test_the_free_sphere_has_its_rigid_translation_and_the_mass_is_the_sphere_s():
    """u_z = 1 everywhere: M-norm 2/3 (int r dr dz over the unit half disk, to the polygon's
    error), and K maps it to zero (a free body's rigid translation)."""
    el = SphereElasticity(uniform_sphere_mesh(0.2), 0.45)
    u = np.zeros(el.n)
    u[el.ub.nodal_dofs[1]] = 1.0
    u[el.ub.facet_dofs[1]] = 1.0
    assert float(u @ (el.M @ u)) == pytest.approx(2.0 / 3.0, rel=5e-3)
    assert np.linalg.norm(el.K @ u) < 1e-12 * np.linalg.norm(el.K.data)


def test_a_shifted_factorisation_is_its_own():
    """factor(shift) solves (K + shift M) x = f, and is never the unshifted one."""
    el = SphereElasticity(uniform_sphere_mesh(0.25), 0.3)
    f = el.gravity_load(1.0)
    a, b = el.factor(0.0), el.factor(0.7)
    assert a is not b and el.factor(0.7) is b
    x = b.solve(f)[:, 0]
    A = (el.K + 0.7 * el.M).tocsr()
    free = b.free
    assert np.linalg.norm((A @ x - f)[free]) < 1e-10 * np.linalg.norm(f)


def test_the_modes_are_reproducible_to_the_bit():
    """Solved twice, the same modes, bit for bit: ARPACK's default start vector is random, and
    with it the modes (and every ringing drop, by 1e-12 m in its apexes) differed from run to
    run at round-off; each mode's sign is fixed too (its largest entry positive)."""
    el = SphereElasticity(uniform_sphere_mesh(2 * DEFAULT_SIZE), 0.45)
    a, b = free_modes(el, 4), free_modes(el, 4)
    assert [m.eta for m in a] == [m.eta for m in b]
    for ma, mb in zip(a, b):
        assert np.array_equal(ma.vector, mb.vector)
        assert ma.vector[np.argmax(np.abs(ma.vector))] > 0
