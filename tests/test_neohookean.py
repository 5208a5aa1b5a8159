"""The neo-Hookean FE core (leidensweep/models/neohookean.py) against independent references:
a manufactured finite-strain solution (its body force and traction derived symbolically with
sympy) converging at the element's order, the exactness of the Newton tangent, and the
small-strain limit, where the linear elasticity of models/fem.py must be recovered with a
difference of second order in the load."""

import numpy as np
import pytest
import sympy as s
from scipy.integrate import trapezoid

from leidensweep.models.neohookean import NeoHookeanBody, lame

A, B = 0.25, 0.2  # strains of order 25 %


def _manufactured(nu):
    """u* = (A r cos z, B sin(r^2) (1 + z)) on the reference square [0, 1]^2: the body force
    per reference volume and the first Piola stress it implies (axisymmetric)."""
    r, z = s.symbols("r z", positive=True)
    ur, uz = A * r * s.cos(z), B * s.sin(r**2) * (1 + z)
    F = s.Matrix([[1 + s.diff(ur, r), s.diff(ur, z), 0], [s.diff(uz, r), 1 + s.diff(uz, z), 0], [0, 0, 1 + ur / r]])
    mu, lam_L = lame(nu)
    J = F.det()
    Finv_T = F.inv().T
    S = mu * F + (lam_L * s.log(J) - mu) * Finv_T
    b_r = -(s.diff(S[0, 0], r) + s.diff(S[0, 1], z) + (S[0, 0] - S[2, 2]) / r)
    b_z = -(s.diff(S[1, 0], r) + s.diff(S[1, 1], z) + S[1, 0] / r)
    f = lambda e: s.lambdify((r, z), e, "numpy")  # noqa: E731
    return {"u": (f(ur), f(uz)), "b": (f(b_r), f(b_z)), "t_top": (f(S[0, 1]), f(S[1, 1])),
            "p": f(lam_L * s.log(J))}


def _solve_manufactured(n, nu, mixed, ms, start_exact=False):
    from skfem import MeshTri

    m = MeshTri.init_tensor(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    body = NeoHookeanBody(m, nu, mixed=mixed)
    ub = body.ub
    full = lambda fn: (lambda x, y: np.broadcast_to(fn(x, y), np.shape(x)))  # noqa: E731
    load = body.body_load(lambda x, y: (full(ms["b"][0])(x, y), full(ms["b"][1])(x, y)))
    top = m.facets_satisfying(lambda x: np.isclose(x[1], 1.0), boundaries_only=True)
    load += body.traction_load(lambda x, y, nr, nz: (full(ms["t_top"][0])(x, y), full(ms["t_top"][1])(x, y)), top)
    side = m.facets_satisfying(lambda x: np.isclose(x[0], 1.0) | np.isclose(x[1], 0.0), boundaries_only=True)
    axis = m.facets_satisfying(lambda x: np.isclose(x[0], 0.0), boundaries_only=True)
    dd, da = ub.get_dofs(side), ub.get_dofs(axis)
    # prescribed values: the exact displacement projected on the dofs of the fixed facets
    Xstar = ub.project(lambda x: np.stack([full(ms["u"][0])(x[0], x[1]), full(ms["u"][1])(x[0], x[1])]))
    fixed = np.unique(np.concatenate([dd.all(), da.nodal["u^1"], da.facet["u^1"]]))
    X0 = None
    if start_exact:  # Newton from the interpolated solution (the discretisation is tested, not the path)
        X0 = np.zeros(body.n)
        X0[: body.nu_dofs] = Xstar
        if body.mixed:
            X0[body.nu_dofs:] = body.pb.project(lambda x: np.broadcast_to(ms["p"](x[0], x[1]), x[0].shape))
    X, rep = body.solve(load, fixed, values=Xstar[fixed], steps=1 if start_exact else 2, X0=X0)
    assert rep.converged, rep
    from skfem import Functional, asm

    @Functional
    def err2(w):
        e0 = w["uh"][0] - full(ms["u"][0])(w.x[0], w.x[1])
        e1 = w["uh"][1] - full(ms["u"][1])(w.x[0], w.x[1])
        return (e0**2 + e1**2) * w.x[0]

    return float(np.sqrt(asm(err2, ub, uh=ub.interpolate(X[: body.nu_dofs])))), rep


@pytest.mark.parametrize("nu,mixed,start_exact", [(0.3, False, False),
                                                   pytest.param(0.3, True, False, marks=pytest.mark.slow),
                                                   (0.45, True, True)])
def test_manufactured_finite_strain_solution_converges_at_third_order(nu, mixed, start_exact):
    """From rest (load and boundary displacement in two increments), or at nu = 0.45 from the
    interpolated solution: proportional loading of this manufactured field passes a limit
    point there near 40 % of the load."""
    ms = _manufactured(nu)
    errs = [_solve_manufactured(n, nu, mixed, ms, start_exact)[0] for n in (4, 8, 16)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # P2 displacement: L2 error O(h^3)
    assert errs[-1] < 1e-4, errs
    assert np.all(orders > 2.6) and np.all(orders < 3.5), orders


def test_newton_tangent_is_the_residual_derivative():
    """Finite differences of the residual in a random direction match the assembled tangent."""
    from skfem import MeshTri

    m = MeshTri.init_tensor(np.linspace(0, 1, 4), np.linspace(0, 1, 4))
    for nu, mixed in ((0.3, False), (0.4, True), (0.5, True)):
        body = NeoHookeanBody(m, nu, mixed=mixed)
        rng = np.random.default_rng(1)
        X = 0.01 * rng.standard_normal(body.n)
        axis = body.ub.get_dofs(m.facets_satisfying(lambda x: np.isclose(x[0], 0.0), boundaries_only=True))
        X[axis.nodal["u^1"]] = X[axis.facet["u^1"]] = 0.0  # u_r = 0 on the axis (u_r / r finite)
        d = rng.standard_normal(body.n)
        R0, K = body.internal(X)
        eps = 1e-6
        Rp, _ = body.internal(X + eps * d)
        Rm, _ = body.internal(X - eps * d)
        fd = (Rp - Rm) / (2 * eps)
        assert np.linalg.norm(fd - K @ d) < 1e-6 * np.linalg.norm(K @ d), (nu, mixed)


def test_small_strain_limit_is_the_linear_sphere_at_second_order():
    """The unit sphere under its own weight (top pole pinned, lower half pressed by a Hertz-like
    load that balances it): the neo-Hookean displacement divided by the load tends to the
    linear finite sphere's (models/fem.py, an independent assembly) with a difference
    proportional to the load."""
    from leidensweep.models.fem import FemSpec, SphereElasticity, sphere_mesh

    mesh = sphere_mesh(0.3, 1e-4, FemSpec(n_contact=4, n_neck=1, neck=False))
    lin = SphereElasticity(mesh, 0.45)
    body = NeoHookeanBody(mesh, 0.45)
    r_nodes = np.linspace(0, 0.3, 16)
    pressure = np.sqrt(np.clip(1 - (r_nodes / 0.3) ** 2, 0, None))
    F_lin = lin.traction_loads(r_nodes) @ pressure
    weight = 2 * np.pi * trapezoid(pressure * r_nodes, r_nodes)
    F_lin = F_lin + lin.gravity_load(weight / (4 * np.pi / 3))
    X_lin = lin.solve(F_lin)[:, 0]
    assert F_lin.size == body.n
    diffs = []
    for g in (1e-3, 2e-3, 4e-3):
        X, rep = body.solve(g * F_lin, lin.fixed)
        assert rep.converged, rep
        u = X[: body.nu_dofs] / g
        diffs.append(np.max(np.abs(u - X_lin[: body.nu_dofs])) / np.max(np.abs(X_lin[: body.nu_dofs])))
    order = np.log2(diffs[2] / diffs[1])
    assert diffs[0] < 0.05, diffs
    assert 0.8 < order < 1.2, (diffs, order)  # the relative difference is first order in the load


@pytest.mark.slow  # 70 s: three contact solves on meshes graded to a/R = 0.01-0.04
def test_plate_compression_reproduces_hertz_at_small_loads():
    """A neo-Hookean sphere (nu = 0.5) squeezed between frictionless rigid plates, each moved in
    by delta: the plate force against Hertz's F = (4/3) E* R^(1/2) delta^(3/2)
    (E* = E / (1 - nu^2)), and the contact radius against a = (3 F R / (4 E*))^(1/3).
    Within 1 % at a/R <= 0.02; the excess grows in proportion to a/R (the finite sphere's
    bulk compliance, absent from the half-space theory), doubling with each doubling of a."""
    from leidensweep.models.neohookean import compress_between_plates

    nu = 0.5
    Es = 1.0 / (1.0 - nu**2)
    dev, arat = [], []
    for delta in (1e-4, 4e-4, 1.6e-3):  # a/R = 0.01, 0.02, 0.04
        pc = compress_between_plates(delta, nu, n_contact=8)
        assert pc.report.converged, pc
        dev.append(pc.force / (4.0 / 3.0 * Es * delta**1.5) - 1.0)
        arat.append(pc.contact_radius / (3.0 * pc.force / (4.0 * Es)) ** (1.0 / 3.0))
    assert abs(dev[0]) < 0.01 and abs(dev[1]) < 0.01, dev
    assert np.all(np.abs(np.array(arat) - 1.0) < 0.01), arat
    ratios = np.array(dev[1:]) / np.array(dev[:-1])
    assert np.all((ratios > 1.7) & (ratios < 2.3)), (dev, ratios)


@pytest.mark.slow  # 40 s: a linear and a neo-Hookean deformed-surface solve
def test_film_coupled_neohookean_sphere_is_near_the_linear_one_at_small_strain():
    """The film on the neo-Hookean sphere (fem.solve_fem_deformed(neohookean=True)) converges
    to its fixed point and, at l_H/R = 0.05 (strains of ~5 %), differs from the linear sphere
    on the same mesh by less than the strain: heights within 1 %."""
    from leidensweep.models.fem import FemSpec, solve_fem_deformed

    spec = FemSpec(n_contact=8)
    lin, _ = solve_fem_deformed(1e-4, 0.05, 0.5, spec=spec)
    nh, info = solve_fem_deformed(1e-4, 0.05, 0.5, spec=spec, neohookean=True)
    assert lin.converged and nh.converged and info["change"] < 1e-10
    assert info["neohookean_iterations"] > 0
    for q in ("h_center", "h_neck", "r_neck"):
        d = getattr(nh, q) / getattr(lin, q) - 1.0
        assert 0 < abs(d) < 0.01, (q, d)
