"""The finite-sphere model: the axisymmetric operator, the dry Hertz check, the coupled solve."""

import numpy as np
import pytest

sympy = pytest.importorskip("sympy")
skfem = pytest.importorskip("skfem")

from leidensweep.laws import hertz  # noqa: E402
from leidensweep import store  # noqa: E402
from leidensweep.coupling import condensed, steady  # noqa: E402
from leidensweep.solid import material  # noqa: E402
from leidensweep.solid.linear import _forms  # noqa: E402
from leidensweep.halfspace import solve_halfspace  # noqa: E402
from leidensweep.settings import SolverSettings  # noqa: E402


def manufactured(nu):
    """u = (r cos(r) sin(z) / 2, cos(r) sin(2 z) / 3) on (0,1)^2 and its body force (sympy)."""
    r, z = sympy.symbols("r z", positive=True)
    mu = 1 / (2 * (1 + nu))
    lam = nu / ((1 + nu) * (1 - 2 * nu))
    ur = r * sympy.cos(r) * sympy.sin(z) / 2
    uz = sympy.cos(r) * sympy.sin(2 * z) / 3
    err, ezz, ett = sympy.diff(ur, r), sympy.diff(uz, z), ur / r
    erz = (sympy.diff(ur, z) + sympy.diff(uz, r)) / 2
    tr = err + ezz + ett
    srr, szz, stt, srz = lam * tr + 2 * mu * err, lam * tr + 2 * mu * ezz, lam * tr + 2 * mu * ett, 2 * mu * erz
    fr = -(sympy.diff(srr, r) + sympy.diff(srz, z) + (srr - stt) / r)
    fz = -(sympy.diff(srz, r) + sympy.diff(szz, z) + srz / r)
    f = [sympy.lambdify((r, z), sympy.simplify(e), "numpy") for e in (ur, uz, fr, fz)]
    return f


def fe_error(nu, mixed, n):
    from scipy.sparse import bmat
    from skfem import (Basis, ElementTriP1, ElementTriP2, ElementVector, LinearForm, MeshTri, asm,
                       condense, solve)

    ur, uz, fr, fz = manufactured(nu)
    m = MeshTri.init_tensor(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    ub = Basis(m, ElementVector(ElementTriP2()), intorder=6)
    a, b, c = _forms(nu, mixed)

    @LinearForm
    def load(v, w):
        return (fr(w.x[0], w.x[1]) * v[0] + fz(w.x[0], w.x[1]) * v[1]) * w.x[0]

    K = asm(a, ub)
    F = asm(load, ub)
    exact = np.zeros(ub.N)
    exact[ub.nodal_dofs[0]] = ur(np.maximum(m.p[0], 1e-300), m.p[1])
    exact[ub.nodal_dofs[1]] = uz(m.p[0], m.p[1])
    mid = m.p[:, m.facets].mean(axis=1)
    exact[ub.facet_dofs[0]] = ur(np.maximum(mid[0], 1e-300), mid[1])
    exact[ub.facet_dofs[1]] = uz(mid[0], mid[1])
    D = ub.get_dofs().flatten()
    x = exact.copy()
    if mixed:
        pb = Basis(m, ElementTriP1(), intorder=6)
        A = bmat([[K, asm(b, ub, pb).T], [asm(b, ub, pb), asm(c, pb)]], format="csr")
        F = np.concatenate([F, np.zeros(pb.N)])
        x = np.concatenate([x, np.zeros(pb.N)])
        sol = solve(*condense(A, F, x=x, D=D))
        u = sol[: ub.N]
    else:
        u = solve(*condense(K, F, x=x, D=D))
    return np.max(np.abs(u - exact))


@pytest.mark.parametrize("mixed", [False, True])
def test_manufactured_solution_convergence(mixed):
    errs = [fe_error(0.3, mixed, n) for n in (4, 8, 16)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print("manufactured max nodal error", "mixed" if mixed else "displacement", errs, "orders", orders)
    assert errs[-1] < 1e-5
    assert np.all(orders > 2.5)  # P2: third order at the nodes


@pytest.fixture(scope="module")
def problems():
    return {rc: condensed.FemProblem(1e-4, rc, 0.5) for rc in (0.38, 0.26, 0.13)}


@pytest.mark.slow  # 37 s of FE assembly on 2 cores: make test-all / make bench
def test_dry_hertz_approaches_halfspace(problems):
    """Hertz pressure on the sphere (weight balancing it): the gap inside the contact,
    s + u_g + u - (same at r = 0), tends to the half-space value 0 as l_H/R -> 0."""
    dev = {}
    for rc, fp in problems.items():
        p = fp.prob
        P = hertz.pressure(p.r)
        P[-1] = 0.0
        h = p.base + p.G @ P
        inside = p.r < 0.9
        dev[rc] = float(np.max(np.abs(h[inside] - h[0])))
    print("dry Hertz deviation from the half-space gap (units delta_H):", dev)
    assert dev[0.38] > dev[0.26] > dev[0.13]
    assert dev[0.13] < 0.3 * dev[0.38]


@pytest.mark.slow  # 7 s: test_fast_converges_to_halfspace_at_second_order (below) runs in make test
def test_coupled_converges_to_halfspace():
    lam = 1e-4
    hs = solve_halfspace(lam)
    dc, dn = {}, {}
    for rc in (0.38, 0.13):
        s = steady.solve_fem(lam, rc, 0.5, start=hs)
        assert s.converged and s.force_error < 1e-8 and np.all(s.h > 0)
        dc[rc] = abs(s.h_center / hs.h_center - 1)
        dn[rc] = abs(s.h_neck / hs.h_neck - 1)
    print("fem vs halfspace at lam = 1e-4: h_center", dc, "h_neck", dn)
    assert dc[0.13] < dc[0.38] and dn[0.13] < dn[0.38]
    assert dc[0.38] < 0.05 and dn[0.38] < 0.05  # "within a few per cent" at l_H/R = 0.38
    assert dc[0.13] < 0.01


@pytest.mark.slow  # 15 s: make test-all / make bench
def test_mixed_matches_displacement_at_nu_03():
    a = condensed.FemProblem(1e-4, 0.2, 0.3, condensed.FemSpec(mixed=True)).prob
    b = condensed.FemProblem(1e-4, 0.2, 0.3, condensed.FemSpec(mixed=False)).prob
    P = hertz.pressure(a.r)
    P[-1] = 0
    ua, ub = a.G @ P, b.G @ P
    assert np.max(np.abs((ua - ua[0]) - (ub - ub[0]))) < 1e-3 * np.max(np.abs(ua - ua[0]))


@pytest.mark.slow
@pytest.mark.parametrize("lam", [1e-5, 1e-8])
def test_fem_mesh_convergence(lam):
    """The 2x mesh has 290,817 dofs: its build took 56 s alone on one core, past the default
    60 s cap on a shared one, so these measurement solves get a cap of their own."""
    hs = solve_halfspace(lam)
    out = {}
    for k in (1.0, 1.5, 2.0):
        spec = condensed.FemSpec(n_contact=16 * k, n_neck=10 * k, grading=0.25 / k)
        s = steady.solve_fem(lam, 0.26, 0.5, spec=spec, start=hs, settings=SolverSettings(max_time_s=900))
        assert s.converged, (k, s.message)
        out[k] = (s.h_center, s.h_neck)
    for i, q in enumerate(("h_center", "h_neck")):
        d1 = abs(out[1.0][i] / out[2.0][i] - 1)
        d2 = abs(out[1.5][i] / out[2.0][i] - 1)
        print(f"lam={lam:g} {q}: default vs 2x {d1:.2e}, 1.5x vs 2x {d2:.2e}")
        assert d1 < 2e-3 and d2 < d1


# -- the corrected (fast) path against the reference path ---------------------------------
def _profile_error(fast, ref):
    m = ref.r < 2.0
    return float(np.max(np.abs(np.interp(ref.r[m], fast.r, fast.h) / ref.h[m] - 1)))


def _fast_vs_reference(lam, rc):
    hs = solve_halfspace(lam)
    ref = steady.solve_fem(lam, rc, 0.5, spec=condensed.REFERENCE, start=hs)
    fast = steady.solve_fem(lam, rc, 0.5, start=hs)
    assert ref.converged and fast.converged
    errs = {"h_center": abs(fast.h_center / ref.h_center - 1), "h_neck": abs(fast.h_neck / ref.h_neck - 1),
            "r_neck": abs(fast.r_neck / ref.r_neck - 1), "profile": _profile_error(fast, ref)}
    print(f"fast vs reference fem at lam={lam:g}, l_H/R={rc}:", errs)
    # and the finite-size effect itself is resolved: halfspace is further off than 1e-3
    return errs, abs(hs.h_neck / ref.h_neck - 1)


@pytest.mark.slow  # 14 s (the reference solve): make test-all / make bench
def test_fast_matches_reference_worked_sphere():
    errs, hs_dev = _fast_vs_reference(1.648e-5, 0.148)
    assert max(errs.values()) < 1e-3 and hs_dev > 3e-3


@pytest.mark.slow
@pytest.mark.parametrize("lam,rc", [(1e-4, 0.38), (1e-8, 0.26)])
def test_fast_matches_reference(lam, rc):
    errs, hs_dev = _fast_vs_reference(lam, rc)
    assert max(errs.values()) < 1e-3 and hs_dev > 1e-2


@pytest.mark.slow  # 6 s, a convergence order (test_coupled_converges_to_halfspace stays in make test)
def test_fast_converges_to_halfspace_at_second_order():
    lam = 1e-4
    hs = solve_halfspace(lam)
    dev = {rc: abs(steady.solve_fem(lam, rc, 0.5, start=hs).h_neck / hs.h_neck - 1) for rc in (0.1, 0.2, 0.4)}
    orders = [np.log(dev[0.2] / dev[0.1]) / np.log(2), np.log(dev[0.4] / dev[0.2]) / np.log(2)]
    print("fast fem vs halfspace, h_neck deviation:", dev, "orders", orders)
    assert all(1.5 < p < 2.6 for p in orders)


def test_correction_is_shared_within_a_band():
    coarse = condensed.CorrectionSpec(n_contact=4.0, n_neck=0.0)   # the cache, not the correction, is tested
    a = condensed.correction_for(1.1e-6, 0.2, 0.5, coarse)
    b = condensed.correction_for(2.9e-6, 0.2, 0.5, coarse)   # the same half-decade band
    c = condensed.correction_for(2.9e-6, 0.21, 0.5, coarse)  # another l_H/R
    assert a is b and c is not a


def test_displacement_file_against_a_manufactured_load():
    """The u_z that `solve --model fem --save` writes, for a manufactured film pressure
    P~ = 1 - r~^2 (and gravity), equals the surface displacement the film problem uses:
    its condensed compliance times P plus the gravity sag, extracted by a different path."""
    fp = condensed.FemProblem(1e-4, 0.2, 0.5, condensed.FemSpec(n_contact=4, n_neck=2, neck=False))
    r = fp.prob.r
    P = np.clip(1 - r**2, 0, None)
    P[-1] = 0.0
    sol = condensed.FemSolution(lam=1e-4, r=r, h=np.ones_like(r), p=P, h0=0.0, model="fem", field=fp.field(P))
    ds = store.displacement_dataset(sol)
    f = material.hertzian_factors(0.2, 0.5)
    rho = r * 0.2
    expected = (fp.prob.G @ P) * f["deltaH"] + fp.prob.base * f["deltaH"] - (1 - np.sqrt(1 - rho**2))
    rr, zz = ds.r.values, ds.z.values
    lower = np.isclose(zz, -np.sqrt(np.clip(1 - rr**2, 0, None)), atol=1e-9)
    idx = [int(np.flatnonzero(lower)[np.argmin(np.abs(rr[lower] - x))]) for x in rho]
    assert np.max(np.abs(rr[idx] - rho)) < 1e-12
    np.testing.assert_allclose(ds.u_z.values[idx], expected, atol=1e-12 * np.max(np.abs(expected)))
    assert ds.u_z.attrs["units"] == "R" and np.max(np.abs(expected)) > 0.05


def test_nu_zero_is_solved_and_continuous():
    """nu = 0 is accepted (-1 < nu <= 0.5): the finite sphere solves it (the mixed form's
    1/lam_L is singular there; the displacement form is used at nu <= MIXED_NU_MIN) and the
    result is continuous with a small positive nu."""
    from leidensweep import solve

    a = solve(R=7e-3, E=50e3, nu=0.0, model="fem")
    b = solve(R=7e-3, E=50e3, nu=1e-6, model="fem")
    assert a.converged and a.valid
    assert a.h_center_m == pytest.approx(b.h_center_m, rel=1e-6)


def _pin_reaction(spec):
    """The top pole's reaction at the coupled solution (reference path), relative to the
    weight, and the solver's deflection h_center - h0 [delta_H]."""
    from leidensweep.film import newton
    from leidensweep.settings import SolverSettings

    lam, rc, nu = 1.648e-5, 0.148, 0.5
    fp = condensed.FemProblem(lam, rc, nu, spec)   # one FE build: the solve below uses its problem
    st = SolverSettings()
    res = newton(fp.prob, fp.prob.from_solution(solve_halfspace(lam)), lam, st, float("inf"))
    sol = fp.prob.solution(res, lam, 0.0, {}, "fem", cls=condensed.FemSolution, field=fp.field(res.state.P))
    f = material.hertzian_factors(rc, nu)
    el = fp.el
    F = el.traction_loads(el.film_r[fp.keep]) @ (sol.p * f["PH"]) + el.gravity_load(f["grav"])
    X = fp.displacement(sol.p)
    top = el.ub.nodal_dofs[1, int(np.argmin(np.hypot(el.mesh.p[0], el.mesh.p[1] - 1.0)))]
    reaction = (el.K @ X - F)[top]
    weight = (2.0 / 3.0) * f["grav"]          # int r dr dz of the unit half-disk times the density
    ib = int(np.argmin(np.hypot(sol.field.r, sol.field.z + 1.0)))
    return abs(reaction) / weight, sol.h_center - sol.h0, sol.field.u_z[ib] / rc**2, el.volume


@pytest.mark.slow  # 8 s, two FE meshes: make test-all / make bench
def test_load_is_balanced_on_the_discrete_mesh():
    """The straight-sided mesh is short of the sphere's volume, yet the film force balances
    the body force on it: the pinned top pole carries no reaction (it carried the volume
    deficit, 3.7e-4 of the weight, before the gravity load was made exact), so the deflection
    in the top-pole gauge does not depend on the mesh at the top.  Two FE meshes (the coarse
    one 3x the volume error of the other) give the same h_center - h0, and the exported
    u_z at the bottom pole is that deflection."""
    coarse = condensed.FemSpec(n_contact=6, n_neck=4, grading=0.5)
    finer = condensed.FemSpec(n_contact=10, n_neck=6, grading=0.25)
    rc_, dc, uc, vc = _pin_reaction(coarse)
    rf, df, uf, vf = _pin_reaction(finer)
    print("pin reaction / weight", rc_, rf, "deflection", dc, df, "volume deficits", 2 / 3 - vc, 2 / 3 - vf)
    assert rc_ < 1e-9 and rf < 1e-9
    assert 2 / 3 - vc > 1e-5                     # the meshes do miss volume: the test can fail
    assert abs(dc - df) < 1e-4
    assert uc == pytest.approx(dc, abs=1e-10) and uf == pytest.approx(df, abs=1e-10)


def test_worked_sphere_deflection_against_an_independent_fe():
    """h_center - h0 at the worked sphere (lambda 1.648e-5, l_H/R 0.148, nu 0.5) at the
    default preset against 0.970890 delta_H, from an independent curved (isoparametric)
    Taylor-Hood FE sphere; the pinned-gauge offset it replaced was 3.4e-3."""
    s = steady.solve_fem(1.648e-5, 0.148, 0.5)
    assert s.h_center - s.h0 == pytest.approx(0.970890, abs=2e-4)


def test_time_cap_covers_the_fe_build():
    """max_time_s bounds the whole solve, FE build included: a cap far below the build's cost
    stops at a stage boundary (mesh, assembly, before the factorisation it could not
    finish), says where, and is reported as not converged."""
    from leidensweep.cache import clear_all
    from leidensweep.settings import SolverSettings

    clear_all()
    s = steady.solve_fem(1e-6, 0.3, 0.5, condensed.REFERENCE, settings=SolverSettings(max_time_s=0.05))
    assert not s.converged and "time cap of 0.05 s" in s.message and "stopped" in s.message
    assert np.all(np.isnan(s.h))


def _lateral_effect(nu, ratios=(0.05, 0.1)):
    """|h_center change| when the film acts on the deformed surface, at each l_H/R (one
    coarse FE mesh), with the fixed point's convergence checked."""
    spec = condensed.FemSpec(n_contact=6, n_neck=4, grading=0.4)
    lam, out = 1.648e-5, {}
    for rc in ratios:
        a = steady.solve_fem(lam, rc, nu, spec)
        b, info = steady.solve_fem_deformed(lam, rc, nu, spec)
        assert b.converged and info["change"] < 1e-10, info
        out[rc] = abs(b.h_center / a.h_center - 1)
    return out


def test_deformed_surface_coupling_converges_and_matters_at_nu_03():
    """The film on the deformed surface (preset `deformed`): its fixed point converges, and at
    l_H/R = 0.1, nu = 0.3 it moves h_center by more than 2 % (the order in l_H/R is the slow
    test below)."""
    assert _lateral_effect(0.3, ratios=(0.1,))[0.1] > 0.02


@pytest.mark.slow  # 10 s: make test-all / make bench
def test_deformed_surface_coupling_is_first_order_at_nu_03():
    """The film on the deformed surface (preset `deformed`): its fixed point converges, and
    its change against the undeformed-radius model grows like l_H/R at nu = 0.3 (the lateral
    surface displacement, (1 - 2 nu) l_H^2 / R, couples at first order)."""
    eff = _lateral_effect(0.3)
    p = np.log2(eff[0.1] / eff[0.05])
    print("lateral-coupling effect on h_center at nu = 0.3", eff, "order", p)
    assert 0.8 < p < 1.3 and eff[0.1] > 0.02


@pytest.mark.slow  # 10 s: make test-all / make bench
def test_deformed_surface_coupling_is_second_order_at_nu_05():
    """At nu = 0.5 the half-space's lateral displacement vanishes: the effect is second order
    in l_H/R, and far smaller than at nu = 0.3."""
    eff = _lateral_effect(0.5)
    p = np.log2(eff[0.1] / eff[0.05])
    print("lateral-coupling effect on h_center at nu = 0.5", eff, "order", p)
    assert 1.7 < p < 2.4 and eff[0.1] < 0.01


def test_smallest_lH_over_R_is_refused_in_one_line():
    from leidensweep import solve
    from leidensweep.errors import ParameterError

    with pytest.raises(ParameterError, match="0.0001 <= l_H/R"):
        solve(1e-4, model="fem", lH_over_R=1e-30)


def test_film_spread_over_the_flank_is_invalid():
    """lambda = 1e4 on l_H/R = 0.3: the rigid film's lateral scale is 6 R; the finite sphere's
    film (cut at 0.9 R) cannot hold it, and the result says so (it was valid: true, 1e4 off)."""
    from leidensweep import solve

    s = solve(1e4, model="fem", lH_over_R=0.3, preset="fast")   # the rule reads the scene, not the mesh
    assert not s.valid and any("flank" in w for w in s.warnings)
    assert solve(1e-4, model="fem", lH_over_R=0.1, preset="fast").valid


def test_picard_is_refused_for_the_finite_spheres_not_replaced():
    from leidensweep.errors import ParameterError
    from leidensweep.scene import Scene

    for model in ("fem", "neohookean"):
        with pytest.raises(ParameterError, match="newton for model"):
            Scene(model=model, method="picard")


def test_traction_loads_are_the_per_node_hat_assemblies():
    """The film's unit hat loads, assembled at once from the P1 vertex hats, against one
    assembly per node of the np.interp hat itself (the definition), for all film vertices up
    to film_max and for every fourth of them (the corrected path's load modes)."""
    from skfem import FacetBasis, LinearForm, asm
    from skfem.helpers import dot

    from leidensweep.solid.linear import SphereElasticity

    spec = condensed.FemSpec(n_contact=4, n_neck=3, grading=0.4)
    el = SphereElasticity(condensed.fe_mesh(0.3, 1e-4, spec), 0.5, True)
    keep = el.film_r <= spec.film_max
    fb = FacetBasis(el.mesh, el.ub.elem, facets=el.film_facets(), intorder=6)
    for r_nodes in (el.film_r[keep], el.film_r[keep][np.r_[0:keep.sum():4, keep.sum() - 1]]):
        cols = []
        for e in np.eye(r_nodes.size):
            @LinearForm
            def trac(v, w, e=e):
                return -np.interp(w.x[0], r_nodes, e, right=0.0) * dot(w.n, v) * w.x[0]
            cols.append(el.pad(asm(trac, fb)))
        ref = np.array(cols).T
        assert np.max(np.abs(el.traction_loads(r_nodes) - ref)) <= 1e-13 * np.max(np.abs(ref))
