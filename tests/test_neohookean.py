"""The neo-Hookean sphere (leidensweep/solid/neohookean.py, leidensweep/coupling/tangent.py) against independent references:
a manufactured finite-strain solution (its body force and traction derived symbolically with
sympy) converging at the element's order, the exactness of the Newton tangent and of the
film's follower load, the small-strain limit (the linear elasticity of solid/linear.py, without
and with the film), Hertz between plates, and the registered model's bad input and evidence."""

from dataclasses import replace

import math

import numpy as np
import pytest
import sympy as s
from scipy.integrate import trapezoid

from leidensweep.coupling.condensed import FemSpec, fe_mesh
from leidensweep.coupling.surface import FilmLoad, hermite, hermite_matrix, transfer_error
from leidensweep.coupling.tangent import DEFAULT, Coupling, NeoHookeanSpec, solve_neohookean
from leidensweep.settings import SolverSettings
from leidensweep.solid import material
from leidensweep.solid.contact import compress_between_plates, extended_hertz_plate_force
from leidensweep.solid.linear import SphereElasticity
from leidensweep.solid.neohookean import NeoHookeanBody, principal_stretches

A, B = 0.25, 0.2  # strains of order 25 %


def _manufactured(nu):
    """u* = (A r cos z, B sin(r^2) (1 + z)) on the reference square [0, 1]^2: the body force
    per reference volume and the first Piola stress it implies (axisymmetric)."""
    r, z = s.symbols("r z", positive=True)
    ur, uz = A * r * s.cos(z), B * s.sin(r**2) * (1 + z)
    F = s.Matrix([[1 + s.diff(ur, r), s.diff(ur, z), 0], [s.diff(uz, r), 1 + s.diff(uz, z), 0], [0, 0, 1 + ur / r]])
    # typed here, not taken from the code under test: E = 1
    mu, lam_L = 1.0 / (2.0 * (1.0 + nu)), nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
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
    linear finite sphere's (solid/linear.py, an independent assembly) with a difference
    proportional to the load."""

    mesh = fe_mesh(0.3, 1e-4, FemSpec(n_contact=4, n_neck=1, neck=False))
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


def test_extended_hertz_reference_has_its_small_load_limit():
    """The plates' reference (extended_hertz_plate_force) at small loads: Hertz's force times
    1 + (3 - 2 nu) a / (4 pi (1 - nu)), the first-order term expanded by hand from Boussinesq's
    point-load displacement at depth 2R (independent of the root finding); bad input raises."""

    for nu in (0.5, 0.3, 0.0):
        es = 1.0 / (1.0 - nu**2)
        for delta in (1e-6, 1e-4):
            f = extended_hertz_plate_force(delta, nu)
            a = (3.0 * f / (4.0 * es)) ** (1.0 / 3.0)
            excess = f / (4.0 / 3.0 * es * delta**1.5) - 1.0
            assert excess / ((3.0 - 2.0 * nu) * a / (4.0 * np.pi * (1.0 - nu))) == pytest.approx(1.0, abs=0.01)
    for delta, nu in ((0.0, 0.5), (1.0, 0.5), (0.1, 0.6)):
        with pytest.raises(ValueError, match="delta must be in"):
            extended_hertz_plate_force(delta, nu)


@pytest.mark.slow  # 12 s: two contact solves
def test_plate_compression_follows_extended_hertz_to_moderate_loads():
    """Past Hertz's range (a/R = 0.1 and 0.2, where F exceeds Hertz's by 3 and 7 %), the
    neo-Hookean sphere between plates against the extended Hertz theory (Hertz's with the
    finite sphere's term, as in Tatara's theory of rubber spheres), within 1 %: the
    finite-strain difference is second order in the strain there (docs/neohookean.md)."""

    for delta in (0.01, 0.04):
        pc = compress_between_plates(delta, 0.5, n_contact=8, steps=max(1, int(delta / 0.01)))
        assert pc.report.converged, pc
        assert pc.force / extended_hertz_plate_force(delta, 0.5) == pytest.approx(1.0, abs=0.01)


def _coarse_film_sphere(rho_c=0.5):
    """A coarse FE sphere with its film vertices and load matrices (a second to build)."""
    spec = replace(DEFAULT, n_contact=3.0, n_neck=2.0).fem_spec()
    el = SphereElasticity(fe_mesh(rho_c, 1e-2, spec), 0.5, True)
    keep = el.film_r <= spec.film_max
    rv = el.film_r[keep]
    body = NeoHookeanBody(el.mesh, 0.5)
    return el, body, FilmLoad.on(el, keep, rv, 1e-7), rv


def test_film_load_is_the_plate_pressure_and_its_tangent_is_exact():
    """The follower load of the film (FilmLoad): on the undeformed sphere its vertical total is
    the film force 2 pi int P rho d rho (an independent quadrature), and the derivative the FE
    Newton uses matches central differences of the load in the surface displacements."""
    el, body, load, rv = _coarse_film_sphere()
    P = np.where(rv < 0.6, 1.0 - (rv / 0.6) ** 2, 0.0)
    f = load.follower(P)
    X = np.zeros(body.n)
    F, D = f(X, True)
    rr = np.linspace(0, 0.6, 20001)
    exact = trapezoid(np.interp(rr, rv, P) * rr, rr)   # the hats the film's nodal P stands for
    assert np.isclose(np.sum(F[body.ub.nodal_dofs[1]]) + np.sum(F[body.ub.facet_dofs[1]]), exact, rtol=2e-2)
    rng = np.random.default_rng(3)
    X = np.zeros(body.n)
    X[load.iz] = 0.05 * rv**2          # a smooth finite deformation of the surface
    X[load.ir] = 0.02 * rv * (1 - rv)
    _, D = f(X, True)
    d = np.zeros(body.n)
    d[load.iz] = rng.standard_normal(rv.size)
    d[load.ir[rv > 1e-12]] = rng.standard_normal(int(np.sum(rv > 1e-12)))   # u_r = 0 on the axis
    h = 1e-6
    fd = (f(X + h * d, False)[0] - f(X - h * d, False)[0]) / (2 * h)
    assert np.linalg.norm(fd - D @ d) < 1e-6 * np.linalg.norm(fd)


def test_the_balanced_loads_derivatives_include_its_scale():
    """The load balanced to a weight 1.3 times what the surface receives: its derivatives in the
    surface displacements (the FE Newton's follower stiffness) and in the plate pressure (the
    coupling's G_T) match central differences of the balanced load itself.  Without the scale's
    own derivative (the rank-one term) both are off by about the 30 % imbalance."""
    el, body, load, rv = _coarse_film_sphere()
    P = np.where(rv < 0.6, 1.0 - (rv / 0.6) ** 2, 0.0)
    X = np.zeros(body.n)
    X[load.iz] = 0.05 * rv**2
    X[load.ir] = 0.02 * rv * (1 - rv)
    weight = 1.3 * load.transfer(X, P, 1.0)
    f = load.follower(P, weight)
    rng = np.random.default_rng(5)
    d = np.zeros(body.n)
    d[load.iz] = rng.standard_normal(rv.size)
    d[load.ir[rv > 1e-12]] = rng.standard_normal(int(np.sum(rv > 1e-12)))
    h = 1e-6
    fd = (f(X + h * d, False)[0] - f(X - h * d, False)[0]) / (2 * h)
    assert np.linalg.norm(fd - f(X, True)[1] @ d) < 1e-6 * np.linalg.norm(fd)
    dP = rng.standard_normal(rv.size) * (rv < 0.7)
    fd = (load.follower(P + h * dP, weight)(X, False)[0] - load.follower(P - h * dP, weight)(X, False)[0]) / (2 * h)
    assert np.linalg.norm(fd - load.per_pressure(X, P, weight) @ dP) < 1e-6 * np.linalg.norm(fd)
    # the direction of P itself only rescales what is then balanced: no change
    assert np.linalg.norm(load.per_pressure(X, P, weight) @ P) < 1e-10 * np.linalg.norm(load.per_pressure(X) @ P)


def test_film_load_radial_total_is_minus_P_times_the_deformed_slope():
    """On a prescribed deformed surface (u_z = 0.05 r^2, u_r = 0.02 r (1 - r)) the film's radial
    load totals int -P(rho) Z'(rho) rho d rho over the plate (F_r = -P Z' per unit plate area),
    by an independent quadrature on the analytic surface; its vertical total is int P rho d rho.
    The sign of the slope term is what the inward push of the flattened contact depends on."""
    el, body, load, rv = _coarse_film_sphere()
    a, b = 0.05, 0.02
    X = np.zeros(body.n)
    X[load.iz] = a * rv**2
    X[load.ir] = b * rv * (1 - rv)

    def pressure(rho):
        return np.where(rho < 0.6, 1.0 - (rho / 0.6) ** 2, 0.0)

    F, _ = load.follower(pressure(rv))(X, False)      # the plate nodes are at rv (the fixture)
    ur_dofs = np.r_[body.ub.nodal_dofs[0], body.ub.facet_dofs[0]]
    uz_dofs = np.r_[body.ub.nodal_dofs[1], body.ub.facet_dofs[1]]
    r = np.linspace(0.0, 0.97, 200001)
    rho = r + b * r * (1 - r)                          # where the reference point r sits
    dZ = r / np.sqrt(1.0 - r**2) + 2 * a * r           # dZ/dr of z(r) = 1 - sqrt(1 - r^2) plus u_z
    drho = 1.0 + b * (1 - 2 * r)
    P = pressure(rho)
    radial = trapezoid(-P * (dZ / drho) * rho * drho, r)     # d rho = drho/dr dr
    vertical = trapezoid(P * rho * drho, r)
    assert radial < 0 < vertical                       # the film pushes the slope inwards and up
    assert np.sum(F[ur_dofs]) == pytest.approx(radial, rel=3e-2)
    assert np.sum(F[uz_dofs]) == pytest.approx(vertical, rel=3e-2)


def test_the_balanced_load_carries_the_weight_and_the_transfer_error_what_was_missing():
    """A film pressure whose vertical load is half the weight: balanced (scaled to the weight,
    as the solve applies it) its vertical total is the weight, and the transfer error is the
    half that was missing."""
    el, body, load, rv = _coarse_film_sphere()
    lr, nu = 0.5, 0.5
    X = np.zeros(body.n)
    f = material.hertzian_factors(lr, nu)
    z = np.r_[body.ub.nodal_dofs[1], body.ub.facet_dofs[1].ravel()]
    shape = np.where(rv < 0.6, 1.0 - (rv / 0.6) ** 2, 0.0)
    unit = np.sum(load.follower(shape * f["PH"])(X, False)[0][z])
    weight = -np.sum(el.gravity_load(f["grav"])[z])
    assert unit > 0 and weight > 0   # the film pushes up, gravity pulls down
    half = shape * 0.5 * weight / unit
    assert np.sum(load.follower(half * f["PH"], weight)(X, False)[0][z]) == pytest.approx(weight, rel=1e-12)
    assert transfer_error(load, X, half * f["PH"], weight) == pytest.approx(0.5, abs=1e-12)


def test_the_equilibrium_residual_tells_an_unsolved_sphere_from_a_solved_one():
    """Coupling.equilibrium_residual at rest under the film's balanced load and gravity is of
    order one (nothing balances them); after the FE Newton under the same loads it is at the
    Newton's tolerance.  (pin_load, which it replaces, read round-off on both.)"""
    st = SolverSettings()
    c = Coupling(1e-2, 0.5, 0.5, NeoHookeanSpec(n_contact=3.0, n_neck=2.0), st, math.inf)
    f, Fg, weight = c.loads(0.5)
    rho = c.rho_n
    P = np.where(rho < 0.6, 1.0 - (rho / 0.6) ** 2, 0.0)
    P = P * weight / np.sum(c.load.follower(P * f["PH"])(np.zeros(c.body.n), False)[0][c.load.zdofs])
    assert c.equilibrium_residual(np.zeros(c.body.n), P) > 0.1
    X, rep = c.body.solve(Fg, c.el.fixed, steps=2, follower=c.load.follower(P * f["PH"], weight))
    assert rep.converged
    assert c.equilibrium_residual(X, P) < 1e-8


def _film_result(P):
    from leidensweep.film import SolveResult, State

    return SolveResult(state=State(P=P, h=np.ones_like(P), h0=0.0), iterations=0, residual=0.0, converged=True,
                       message="")


def test_the_chords_response_predicts_the_sphere_at_second_order():
    """The chord's response (the sphere's dofs per plate pressure, Sherman-Morrison term kept
    apart) is the exact derivative of the sphere's equilibrium: X(P) + response(eps dP) misses
    the solved X(P + eps dP) by O(eps^2), so relative to the change itself by O(eps), halving
    with eps (a wrong or missing rank-one term leaves an O(1) relative error)."""
    c = Coupling(1e-2, 0.5, 0.5, NeoHookeanSpec(n_contact=3.0, n_neck=2.0), SolverSettings(), math.inf)
    f, Fg, weight = c.loads(0.5)
    rho = c.rho_n
    P = np.where(rho < 0.6, 1.0 - (rho / 0.6) ** 2, 0.0)
    P = P * weight / np.sum(c.load.follower(P * f["PH"])(np.zeros(c.body.n), False)[0][c.load.zdofs])
    X, rep, follower = c.sphere(_film_result(P), None, 0.5)
    assert rep.converged
    chord = c.tangent(X, _film_result(P), 0.5, follower, hermite_matrix(c.rho_n, c.load.surface(X)[0]))
    dP = P * np.cos(3.0 * rho)          # moves load inwards and outwards, and its total
    rel = []
    for eps in (0.08, 0.04, 0.02):
        Xe, rep, _ = c.sphere(_film_result(P + eps * dP), X, 0.5)
        assert rep.converged
        pred = X.copy()
        pred[c.el.free] += chord.response(eps * dP)
        rel.append(np.linalg.norm(Xe - pred) / np.linalg.norm(Xe - X))
    assert rel[-1] < 0.02
    assert 1.6 < rel[0] / rel[1] < 2.5 and 1.6 < rel[1] / rel[2] < 2.5, rel


def test_passes_on_a_loosely_solved_sphere_reach_the_state_of_exact_ones(monkeypatch):
    """The passes solve the sphere to SPHERE_RATIO times the last gap mismatch (not past
    SPHERE_LOOSE) and confirm a converged pass at SPHERE_TOL: the same state as every pass at
    SPHERE_TOL, to the coupling's tolerance, with fewer FE Newton iterations, and the sphere in
    equilibrium at SPHERE_TOL either way."""
    from leidensweep.coupling import tangent

    spec = NeoHookeanSpec(n_contact=3.0, n_neck=2.25)
    out = {}
    for loose in (tangent.SPHERE_TOL, tangent.SPHERE_LOOSE):
        monkeypatch.setattr(tangent, "SPHERE_LOOSE", loose)
        s = solve_neohookean(1e-4, 0.3, spec=spec)
        assert s.converged, s.message
        assert s.extras["equilibrium_residual"] < 10 * tangent.SPHERE_TOL
        out[loose] = s
    exact, loose = out[tangent.SPHERE_TOL], out[tangent.SPHERE_LOOSE]
    assert loose.extras["neohookean_iterations"] < exact.extras["neohookean_iterations"]
    for q in ("h_center", "h_neck", "r_neck", "p_max"):
        assert getattr(loose, q) == pytest.approx(getattr(exact, q), rel=1e-7), q


def test_an_element_inverted_in_its_plane_and_through_the_axis_is_not_a_state():
    """u_r = -2 r, u_z = z: the in-plane block diag(-1, 2) and the hoop stretch -1 are both
    inverted, yet J = 2 > 0.  The residual must be undefined there (Newton backs off), and the
    smallest principal stretch negative; the mirror image (u_r = r / 2) is an ordinary state."""

    el, body, load, rv = _coarse_film_sphere()
    loc = body.ub.doflocs
    ur = np.r_[body.ub.nodal_dofs[0], body.ub.facet_dofs[0].ravel()]
    uz = np.r_[body.ub.nodal_dofs[1], body.ub.facet_dofs[1].ravel()]
    for a, admissible in ((-2.0, False), (0.5, True)):
        X = np.zeros(body.n)
        X[ur], X[uz] = a * loc[0, ur], loc[1, uz]
        R, _ = body.internal(X, tangent=False)
        assert np.isfinite(R).all() == admissible
        lo = principal_stretches(body, X)[1]
        assert (lo > 0) == admissible and lo == pytest.approx(1.0 + a if admissible else -1.0, rel=1e-9)


def test_hermite_weights_reproduce_the_interpolant():
    """hermite_matrix is the linear map of hermite (C1 cubic, slopes by np.gradient): it
    reproduces a cubic's values to its interpolation error and extends by the `outside` value."""

    x = np.sort(np.r_[0.0, np.random.default_rng(0).uniform(0, 1, 30), 1.0])
    y = np.sin(3 * x)
    xn = np.linspace(-0.1, 1.2, 57)
    A = hermite_matrix(xn, x, 0.0)
    assert np.allclose(A @ y, hermite(xn, x, y, 0.0), atol=1e-13)
    inside = (xn >= 0) & (xn <= 1)
    assert np.max(np.abs((A @ y)[inside] - np.sin(3 * xn[inside]))) < 2e-3
    assert np.all((A @ y)[~inside] == 0.0)


def test_neohookean_bad_input_is_one_line_naming_the_limit(capsys):
    """nu outside (-1, 0.5], l_H/R outside the model's range, or no l_H/R: exit 2, one line on
    stderr naming the field and the allowed range."""
    from leidensweep import regimes
    from leidensweep.cli import main

    past = f"{regimes.NH_MAX_LH_OVER_R * 1.05:g}"
    for args, field, allowed in ((["--lH-over-R", past], "lH_over_R", f"<= {regimes.NH_MAX_LH_OVER_R:g}"),
                                 (["--lH-over-R", "0.005"], "lH_over_R", f"{regimes.NH_MIN_LH_OVER_R:g} <="),
                                 # 0.01: measured to fail (406 s, load continuation), so refused
                                 (["--lH-over-R", "0.01"], "lH_over_R", "0.05 <= l_H/R"),
                                 (["--lH-over-R", "0.3", "--nu", "0.6"], "nu", "-1 < nu <= 0.5"),
                                 (["--lH-over-R", "0.3", "--nu", "-1"], "nu", "-1 < nu <= 0.5"),
                                 ([], "lH_over_R", "neo-Hookean")):
        assert main(["solve", "--lambda", "1e-4", "--model", "neohookean", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and field in err and allowed in err, err


def test_neohookean_time_cap_is_reported_not_a_number():
    """A solve stopped by its wall-time cap says so and carries no heights."""

    s = solve_neohookean(1e-4, 0.3, settings=SolverSettings(max_time_s=0.05))
    assert not s.converged and "time cap" in s.message and np.isnan(s.h_center)


def test_neohookean_is_registered_with_its_validity():
    """The registry knows the model; its range and the other models' warnings point at it."""
    from leidensweep import regimes, validity
    from leidensweep.models import registry

    m = registry.get("neohookean")
    assert m.takes("lH_over_R") and m.takes("nu") and m.requires("sphere") == ("lH_over_R",)
    past = regimes.NH_MAX_LH_OVER_R * 1.05
    assert m.validity(0.8) == [] and m.validity(regimes.NH_MAX_LH_OVER_R) == [] and m.validity(past)
    assert "neohookean" in validity.fem_warnings(0.7)[0]
    assert "no model" in validity.fem_warnings(past)[0]
    assert validity.loaded_slope_warnings(regimes.MAX_LOADED_SLOPE * 1.1)
    assert not validity.loaded_slope_warnings(regimes.MAX_LOADED_SLOPE * 0.9)


@pytest.mark.slow  # 30 s: two neo-Hookean solves (each with the linear sphere on its mesh)
def test_neohookean_approaches_the_linear_sphere_at_first_order_in_lH_over_R():
    """Small-strain limit: the strains are of order l_H/R, so the neo-Hookean heights differ
    from the linear finite sphere's (same FE mesh) by O(l_H/R): halving l_H/R halves the
    difference in h_center (measured order 1 +- 0.3), and at l_H/R = 0.05 it is below 1 %.  Each coupled
    solve converges in a few passes to a gap mismatch of 1e-8."""

    d = {}
    for lr in (0.05, 0.1):
        s = solve_neohookean(1e-4, lr)
        assert s.converged and s.extras["outer_passes"] <= 6 and s.extras["coupling_error"] < 1e-8
        # the sphere is in equilibrium under the film's final pressure; what the FE surface
        # received before the balance is the weight to within the transfer's discretisation error
        assert s.extras["equilibrium_residual"] < 1e-8 and 0 < s.extras["transfer_error"] < 1e-3
        d[lr] = {q: getattr(s, q) / s.extras[f"linear_{q}"] - 1.0 for q in ("h_center", "h_neck")}
    # h_center: first order (the material's stiffening); h_neck mixes that with the lateral
    # coupling, second order at nu = 0.5 (docs/fem.md): measured 1.29 here, 1.73 at 1e-8
    for q, (lo, hi) in (("h_center", (0.7, 1.3)), ("h_neck", (0.7, 2.2))):
        order = np.log(d[0.1][q] / d[0.05][q]) / np.log(2.0)
        assert lo < order < hi, (q, d, order)
        assert 0 < d[0.05][q] < 0.01


@pytest.mark.slow  # 40 s: a dimensional sweep of two neo-Hookean points, through the CLI
def test_neohookean_sweep_stores_its_evidence(tmp_path):
    """`run` with model = "neohookean": every point converged, valid, with its strain
    measures and the linear sphere's heights as dataset variables (units and long names)."""
    import xarray as xr

    from leidensweep.cli import main

    cfg = tmp_path / "nh.toml"
    cfg.write_text('[scene]\nmodel = "neohookean"\npreset = "fast"\n[material]\nR = "40 mm"\n'
                   '[grid]\nE = { log = ["30 kPa", "40 kPa"], num = 2 }\n')
    assert main(["run", str(cfg), "-o", str(tmp_path / "nh.nc"), "--quiet"]) == 0
    with xr.open_dataset(tmp_path / "nh.nc") as ds:
        assert ds.converged.all() and ds.valid.all()
        assert np.all(ds.max_stretch > 1.0) and np.all(ds.min_stretch < 1.0)
        assert np.all(ds.h_center > ds.linear_h_center)   # the stiffer large-strain sphere floats higher
        assert ds.max_stretch.attrs["long_name"].startswith("neohookean")
        # loaded_slope is the deformed surface's slope over the plate, so (the plate flat) the
        # gap's: l_H/R max |dh~/dr~| inside the radius carrying 99 % of the film force,
        # computed here from the stored profile instead of the FE surface
        for i in range(ds.sizes["E"]):
            d = ds.isel(E=i)
            ok = np.isfinite(d.r.values)
            r, h, p = d.r.values[ok], d.h.values[ok], d.p.values[ok]
            force = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] * r[1:] + p[:-1] * r[:-1]) * np.diff(r))])
            k = np.searchsorted(force, 0.99 * force[-1])
            gap_slope = float(d.lH_over_R) * np.abs(np.gradient(h, r))[: k + 1].max()
            assert float(d.loaded_slope) == pytest.approx(gap_slope, rel=0.05)


def test_neohookean_failure_is_stored_as_failed_not_as_a_number(tmp_path):
    """A sweep point the neo-Hookean sphere does not solve (here: its time cap) is stored with
    converged = 0, NaN heights and the reason; the run exits 3 and keeps the dataset."""
    import xarray as xr

    from leidensweep.cli import main

    cfg = tmp_path / "nh.toml"
    cfg.write_text('[scene]\nmodel = "neohookean"\nmax_time_s = 0.05\n[material]\nR = "40 mm"\n'
                   '[grid]\nE = ["30 kPa"]\n')
    assert main(["run", str(cfg), "-o", str(tmp_path / "nh.nc"), "--quiet"]) == 3
    with xr.open_dataset(tmp_path / "nh.nc") as ds:
        assert int(ds.converged.values[0]) == 0 and np.isnan(ds.h_center.values[0])
        assert "time cap" in str(ds.message.values[0])


def test_the_chord_on_the_tangent_reaches_the_newton_state_with_fewer_tangents(monkeypatch):
    """The passes reuse the last tangent compliance while the gap mismatch contracts
    (CHORD_RATIO): the same state as forming it afresh at every pass (CHORD_RATIO = 0, Newton),
    to the coupling's tolerance, with fewer tangents (one instead of three).  A coarse mesh;
    make figures' Fig 2b sweep reuses it across continuation steps as well."""
    from leidensweep.coupling import tangent

    formed = []
    fresh_tangent = tangent.Coupling.tangent

    def counted(self, *a):
        formed.append(1)
        return fresh_tangent(self, *a)

    monkeypatch.setattr(tangent.Coupling, "tangent", counted)
    spec = NeoHookeanSpec(n_contact=3.0, n_neck=2.25)
    out = {}
    for ratio in (0.0, tangent.CHORD_RATIO):
        monkeypatch.setattr(tangent, "CHORD_RATIO", ratio)
        formed.clear()
        s = solve_neohookean(1e-4, 0.3, spec=spec)
        assert s.converged, s.message
        out[ratio] = (s, len(formed))
    (newton_s, n_newton), (chord_s, n_chord) = out[0.0], out[tangent.CHORD_RATIO]
    assert n_chord < n_newton
    for q in ("h_center", "h_neck", "r_neck", "p_max"):
        assert getattr(chord_s, q) == pytest.approx(getattr(newton_s, q), rel=1e-7), q


def _fake_continuation(max_decades):
    """A coupling whose passes converge only for lambda steps of at most max_decades, and the
    track of a state solved at the target l_H/R (for the continuation's control alone)."""
    from types import SimpleNamespace

    from leidensweep.coupling.tangent import Pass, Track
    from leidensweep.film import SolveResult, State

    def result(h):
        return SolveResult(state=State(P=np.ones(3), h=np.full(3, h), h0=0.0), iterations=1, residual=0.0,
                           converged=True, message="")

    tried = []

    def couple(lr, guess, X, lam):
        prev = next((b for _, b, ok in reversed(tried) if ok), 1e-4)   # the last accepted lambda
        ok = abs(math.log10(prev / lam)) <= max_decades + 1e-9
        tried.append((prev, lam, ok))
        return Pass(result(1.0), X, 1, 1, 0.0 if ok else 1.0, "" if ok else "step too long")

    c = SimpleNamespace(lH_over_R=0.9, spec=SimpleNamespace(tol=1e-8), t_end=math.inf, couple=couple)
    tr = Track(state=result(1.0), res=result(1.0), X=np.zeros(2), steps=[0.9])
    return c, tr, tried


@pytest.mark.parametrize("max_decades", [10.0, 2.0, 0.3])
def test_the_lambda_continuation_takes_one_step_and_halves_a_failed_one(max_decades):
    """From 1e-4 to 1e-10: in one step where that converges, else halved (in log lambda) until
    a step converges, then kept at that size: every accepted step within what converges, each
    failure only on the way down (no step fails after the first success), the target reached."""
    from leidensweep.coupling.tangent import continue_in_lambda

    c, tr, tried = _fake_continuation(max_decades)
    assert continue_in_lambda(c, tr, 1e-4, 1e-10) == pytest.approx(1e-10)
    accepted = [(a, b) for a, b, ok in tried if ok]
    assert accepted[-1][1] == pytest.approx(1e-10) and not tr.message
    assert all(math.log10(a / b) <= max_decades + 1e-9 for a, b in accepted)
    first_ok = next(i for i, (*_, ok) in enumerate(tried) if ok)
    assert all(ok for *_, ok in tried[first_ok:])
    if max_decades >= 6:
        assert len(tried) == 1                          # the whole way at once
    else:
        assert len(accepted) <= 6 / (0.5 * max_decades) + 1   # at the largest halving that converges


def test_the_lambda_continuation_stops_and_says_where_when_no_step_converges():
    from leidensweep.coupling.tangent import continue_in_lambda

    c, tr, tried = _fake_continuation(0.01)            # below the smallest step tried (1/8 decade)
    assert continue_in_lambda(c, tr, 1e-4, 1e-10) == 1e-4
    assert "continuation in lambda stopped at 0.0001" in tr.message and not any(ok for *_, ok in tried)


@pytest.mark.slow  # 40-60 s: l_H/R 0.975 on the fast mesh in one continuation step
def test_a_failed_load_step_is_retried_with_a_fresh_factorisation(monkeypatch):
    """l_H/R 0.5 -> 0.975 in one step (lambda 1e-4, fast mesh) fails the sphere's first load
    step; its retries at a fraction of the load reused the factorisation made on the way to
    that failure, and each failed the same way (down to load fraction 0.016, not converged).
    Retried with a fresh one, it converges to the state of steps of 0.1 (the mesh study's
    h_center 0.1561664, h_neck 0.1063734)."""
    from leidensweep.coupling import tangent
    from leidensweep.settings import Preset

    monkeypatch.setattr(tangent, "CONTINUE_STEP", 0.475)
    s = solve_neohookean(1e-4, 0.975, spec=tangent.PRESET_MESHES[Preset.FAST],
                         settings=SolverSettings(max_time_s=900))
    assert s.converged, s.message
    assert s.h_center == pytest.approx(0.1561664, rel=1e-6) and s.h_neck == pytest.approx(0.1063734, rel=1e-6)


def test_a_warm_start_that_fails_is_solved_cold():
    """A neighbour's film that cannot start the passes (NaN pressure) costs the warm attempt
    only: the point is solved cold, says so (warm_start 0), and is the cold solve."""
    from dataclasses import replace as dc_replace

    spec = NeoHookeanSpec(n_contact=3.0, n_neck=2.0)
    cold = solve_neohookean(1e-3, 0.15, spec=spec)
    bad = dc_replace(cold, p=np.full_like(cold.p, np.nan))
    s = solve_neohookean(1e-3, 0.15, spec=spec, start=bad)
    assert cold.extras["warm_start"] == -1 and s.extras["warm_start"] == 0
    assert s.converged and s.h_center == pytest.approx(cold.h_center, rel=1e-12)
