"""The neo-Hookean sphere on its film (`model = "neohookean"`, docs/neohookean.md): Newton on
the film with the sphere's *tangent* surface compliance, and its two continuations (in l_H/R
from CONTINUE_FROM, then in lambda from LAM_CONTINUE).

Each coupling pass (:meth:`Coupling.couple`) has three named parts: the sphere under the film's
pressure (:meth:`Coupling.sphere`), the tangent compliance at that state
(:meth:`Coupling.tangent`), and the film with the linearised sphere (:meth:`Coupling.film`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import LinAlgWarning

from ..film import FilmProblem, SolveResult, State, newton
from ..geometry import SPHERE
from ..halfspace import solve_halfspace
from ..kernels import DeadlineExceeded
from ..settings import Preset, SolverSettings
from ..solid.material import check_nu, hertzian_factors
from ..solid.neohookean import NeoHookeanBody, principal_stretches
from ..solid.sparse import block, solve_parts
from ..solid.sparse import lu as sparse_lu
from .condensed import FemProblem, FemSolution, FemSpec
from .steady import capped
from .surface import TRANSFER_TOL, FilmLoad, hermite_matrix, loaded_slope, transfer_error

#: l_H/R above which the coupled solve is continued in l_H/R from this value, in steps of
#: CONTINUE_STEP (a failed step halved).  At l_H/R 0.975, lambda 1e-4, fast mesh: steps of 0.1
#: took 40.5 s, of 0.25 10.2 s, one step of 0.475 61 s (its sphere Newton took 254
#: iterations); the same state to 1e-11 each way
CONTINUE_FROM, CONTINUE_STEP = 0.5, 0.25
#: Below this lambda that continuation runs at it, then lambda is continued down at the target
#: l_H/R: in one step, halved in log lambda when a step fails (and kept at the size that converged)
LAM_CONTINUE = 1e-4
#: The coupling's passes reuse the last tangent compliance while each pass reduces the gap
#: mismatch by at least this factor (a chord); otherwise the tangent is formed afresh
CHORD_RATIO = 0.1
#: The sphere's FE Newton residual (relative to the loads) in a pass: SPHERE_RATIO times the
#: last pass's gap mismatch, between SPHERE_TOL (the converged state's) and SPHERE_LOOSE
SPHERE_TOL, SPHERE_RATIO, SPHERE_LOOSE = 1e-10, 1e-3, 1e-6
#: Largest FE Newton residual (relative to the loads) of the sphere at the returned state
#: under the film's returned pressure: the sphere's own equilibrium, evaluated afresh.
EQUILIBRIUM_TOL = 1e-6


@dataclass(frozen=True)
class NeoHookeanSpec:
    """FE mesh and coupling settings of `model = "neohookean"` (sizes as :class:`fem.FemSpec`:
    elements per contact radius l_H/R, per neck width; the film truncated at reference radius
    film_max R, which must reach past the flattened contact at large l_H/R)."""

    n_contact: float = 8.0
    n_neck: float = 6.0
    grading: float = 0.25
    film_max: float = 0.97
    tol: float = 1e-8          # outer convergence: max |gap - h0 - deformed surface| / gap
    max_outer: int = 30

    def fem_spec(self) -> FemSpec:
        return FemSpec(n_contact=self.n_contact, n_neck=self.n_neck, grading=self.grading,
                       film_max=self.film_max, mixed=True, neck=True)


DEFAULT = NeoHookeanSpec()
#: the FE mesh of each accuracy preset (the mesh study of docs/neohookean.md)
PRESET_MESHES = {Preset.FAST: NeoHookeanSpec(n_contact=6.0, n_neck=4.5), Preset.DEFAULT: DEFAULT,
                 Preset.FINE: NeoHookeanSpec(n_contact=12.0, n_neck=9.0)}


def _quiet_newton(prob, state, lam, st, t_end):
    """The film's Newton on a blended trial problem: a trial that fails is halved by the
    caller and reported if it stays failed, so its singular-matrix and overflow warnings on
    the way are not the user's."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", LinAlgWarning)
        return newton(prob, state, lam, st, t_end)


def _guess(state: SolveResult, P, h, h0) -> SolveResult:
    """A film state as a start (not itself a solve)."""
    return type(state)(state=State(P=P, h=h, h0=h0), iterations=0, residual=np.nan, converged=True, message="")


@dataclass
class Chord:
    """The tangent compliance G (plate nodes x plate pressure hats, Hertzian units) the passes
    reuse at l_H/R lr, and the sphere's response it came from: the free dofs' change per
    plate pressure hat, y - z c^T (the Sherman-Morrison term kept apart; z, c None without)."""

    lr: float
    G: np.ndarray | None
    free: np.ndarray
    y: np.ndarray
    z: np.ndarray | None
    c: np.ndarray | None

    def rows(self, dofs: np.ndarray) -> np.ndarray:
        """The response at these dofs (0 at a constrained one)."""
        pos = np.minimum(np.searchsorted(self.free, dofs), self.free.size - 1)
        ok = self.free[pos] == dofs
        out = np.zeros((dofs.size, self.y.shape[1]))
        out[ok] = self.y[pos[ok]]
        if self.z is not None:
            out[ok] -= np.multiply.outer(self.z[pos[ok]], self.c)
        return out

    def response(self, dP: np.ndarray) -> np.ndarray:
        """The free dofs' first-order change under a plate pressure change dP."""
        out = self.y @ dP
        if self.z is not None:
            out -= self.z * float(self.c @ dP)
        return out


@dataclass
class Pass:
    """What a run of coupling passes reached: the film result, the sphere's dofs, the passes,
    FE Newton iterations, the last gap mismatch and why it stopped ('' when converged)."""

    res: SolveResult
    X: np.ndarray | None
    passes: int
    iterations: int
    err: float
    message: str


class Coupling:
    """The neo-Hookean sphere and its film on one FE mesh (the target's), at any l_H/R."""

    def __init__(self, lam, lH_over_R, nu, spec: NeoHookeanSpec, st: SolverSettings, t_end: float):
        self.fp = FemProblem(lam, lH_over_R, nu, spec.fem_spec(), t_end)
        self.prob0, self.el = self.fp.prob, self.fp.el
        self.lH_over_R, self.nu, self.spec, self.st, self.t_end = lH_over_R, nu, spec, st, t_end
        self.rho_n = self.prob0.r * lH_over_R                     # the plate nodes [R]
        self.load = FilmLoad.on(self.el, self.fp.keep, self.rho_n, fd_step=1e-6 * lH_over_R**2)
        self.body = NeoHookeanBody(self.el.mesh, nu, mixed=self.el.mixed)
        sv = self.load.sv
        # gravity sag per (l_H/R)^3, in R, / l_H/R^2
        self.ug1 = (self.prob0.base - sv / lH_over_R**2) / lH_over_R
        self._loads: dict = {}
        self._chord: Chord | None = None   # the tangent the passes reuse

    def linear_problem(self, lr: float) -> FilmProblem:
        """The linear finite sphere on this mesh at l_H/R = lr (its compliance and sag rescaled)."""
        return FilmProblem(self.rho_n / lr, self.prob0.G * (self.lH_over_R / lr),
                           self.load.sv / lr**2 + self.ug1 * lr, SPHERE)

    def loads(self, lr: float):
        """(Hertzian factors, gravity load, weight) at l_H/R = lr, assembled once per lr."""
        if lr not in self._loads:
            f = hertzian_factors(lr, self.nu)
            Fg = self.el.gravity_load(f["grav"])
            self._loads[lr] = (f, Fg, self.load.weight(Fg))
        return self._loads[lr]

    def linear_start(self, P, lr) -> np.ndarray:
        """The linear sphere's dofs under the film pressure P at l_H/R = lr, in the neo-Hookean
        layout: its solid pressure p = lam_L ln J is minus the linear form's multiplier
        (solid/linear.py: p = -lam_L div u).  The first pass's Newton starts here."""
        f, f_mesh = hertzian_factors(lr, self.nu), hertzian_factors(self.lH_over_R, self.nu)
        X = self.fp.X_unit @ (P * f["PH"]) + self.fp.Xg * (f["grav"] / f_mesh["grav"])
        X[self.body.nu_dofs:] *= -1.0
        return X

    def sphere(self, res, X, lr, tol: float = SPHERE_TOL, X0=None):
        """(1) the sphere under the film's pressure, the load following the deformed surface
        and scaled to the weight, to FE residual tol: (dofs, report, follower).  Newton starts
        at X0 (the chord's prediction) or at X (the last pass's); the first pass (X None) from
        the linear sphere under the same pressure, in one load step (from rest it took four).
        A prediction that does not converge is retried from X."""
        f, Fg, weight = self.loads(lr)
        follower = self.load.follower(res.state.P * f["PH"], weight)
        start = self.linear_start(res.state.P, lr) if X is None else X
        X1, rep = self.body.solve(Fg, self.el.fixed, X0=start if X0 is None else X0, steps=1, tol=tol,
                                  follower=follower)
        if not rep.converged and X0 is not None:
            X1, rep = self.body.solve(Fg, self.el.fixed, X0=start, steps=1, tol=tol, follower=follower)
        if not rep.converged and X is None:   # the linear start too far off: from rest
            X1, rep = self.body.solve(Fg, self.el.fixed, X0=None, steps=4, tol=tol, follower=follower)
        return X1, rep, follower

    def tangent(self, X, res, lr, follower, B, lu=None) -> Chord:
        """(2) the tangent surface compliance at this state, G_T = d h(rho) / d P: follower
        stiffness included, so it is the exact derivative of the deformed gap in the plate
        pressure of the load balanced to the weight (its scale's derivative included, as in
        the FE tangent: a rank-one term, by Sherman-Morrison on the sparse LU).  B: this
        state's surface map, hermite_matrix(rho_n, rho) (the pass built it for the deformed
        gap).  lu: a factorisation of the sphere's tangent at an iterate of this pass's Newton
        (the same pressure, a state near X) to use instead of factorising at X: a chord's
        derivative, not the exact one.  Returned with the sphere's response (:class:`Chord`)."""
        f, Fg, weight = self.loads(lr)
        free, body, load = self.el.free, self.body, self.load
        if lu is None:
            K = body.equations(X, Fg, True, follower)[1]
            lu = sparse_lu(block(K, free, free))
            # the next pass's sphere Newton starts from this state: its first matrix differs from
            # this one only by the follower stiffness of the new pressure, so its modified Newton
            # starts on this factorisation (and refactorises if it stops contracting)
            body.kept.adopt(lu, self.el.fixed, True)
        L = load.per_pressure(X, res.state.P * f["PH"], weight, rows=free) * f["PH"]
        chord = Chord(lr, None, free, *solve_parts(lu, L))
        rho_v, z_v = load.surface(X)
        slope = np.gradient(z_v, rho_v)
        chord.G = B @ (chord.rows(load.iz) - slope[:, None] * chord.rows(load.ir)) / f["deltaH"]
        return chord

    def film(self, res, h_def, G_T, lr, lam_k):
        """(3) the film with the linearised sphere about this state.  The new deformed surface
        is blended in, gap = (h - h0) + w (h_def - h + h0) + G_T (P - P_now), w up to 1 in
        halved steps when a full one fails: at small lambda the surface moves by more than the
        gap (from the linear sphere's to the neo-Hookean's)."""
        s = res.state
        done_w, dw, gap_now = 0.0, 1.0, s.h - s.h0
        while done_w < 1.0:
            w = min(1.0, done_w + dw)
            prob = FilmProblem(self.rho_n / lr, G_T, gap_now + w * (h_def - gap_now) - G_T @ s.P, SPHERE)
            s1 = res.state
            # started on the consistent gap: the film's Newton tests Reynolds and the force only
            trial = _quiet_newton(prob, State(P=s1.P, h=np.maximum(prob.gap(s1.P, s1.h0), 1e-300), h0=s1.h0),
                                  lam_k, self.st, self.t_end)
            if trial.converged:
                res, done_w = trial, w
            elif dw < 1.0 / 64 or time.perf_counter() > self.t_end:
                return trial
            else:
                dw *= 0.5
        return res

    def mismatch(self, res, X, lr):
        """(B, h_def, err): the surface map of dofs X, the deformed gap it gives, and its largest
        mismatch with the film's gap relative to it; None where the lower surface folds over."""
        rho_v, z_v = self.load.surface(X)
        if np.any(np.diff(rho_v) <= 0):
            return None
        B = hermite_matrix(self.rho_n, rho_v)   # the surface map of this pass (the gap and G_T)
        h_def = B @ z_v / hertzian_factors(lr, self.nu)["deltaH"]
        s = res.state
        return B, h_def, float(np.max(np.abs(s.h0 + h_def - s.h) / s.h))

    def couple(self, lr, state, X, lam_k) -> Pass:
        """The coupled passes at (lam_k, l_H/R = lr) from a film state and sphere dofs (None: at
        rest).  A chord on the tangent: the last G_T (of this l_H/R, from an earlier pass or
        continuation step) is reused while the gap mismatch falls by CHORD_RATIO a pass, and
        formed afresh otherwise, or when the film fails to converge on a reused one.  Each
        pass's sphere Newton starts from the chord's prediction of its response to the film's
        new pressure, and is solved to SPHERE_RATIO times the last mismatch (at least to
        SPHERE_TOL, at most to SPHERE_LOOSE): a pass that converges on a looser sphere is
        confirmed with the sphere at SPHERE_TOL."""
        res, passes, its, err, P_solved = state, 0, 0, np.inf, None
        while res.converged:
            err_prev = err
            tol = min(max(SPHERE_RATIO * err_prev, SPHERE_TOL), SPHERE_LOOSE)
            X0 = None
            if P_solved is not None and self._chord is not None and self._chord.lr == lr:
                X0 = X.copy()
                X0[self.el.free] += self._chord.response(res.state.P - P_solved)
            made = self.body.kept.made
            X1, rep, follower = self.sphere(res, X, lr, tol, X0)
            its += rep.iterations
            if not rep.converged:
                return Pass(res, X, passes, its, err, f"neo-Hookean sphere: {rep.message}")
            X, P_solved = X1, res.state.P
            passes += 1
            m = self.mismatch(res, X, lr)
            if m is not None and m[2] < self.spec.tol and tol > SPHERE_TOL:
                X1, rep, follower = self.sphere(res, X, lr)
                its += rep.iterations
                if not rep.converged:
                    return Pass(res, X, passes, its, err, f"neo-Hookean sphere: {rep.message}")
                X = X1
                m = self.mismatch(res, X, lr)
            if m is None:
                return Pass(res, X, passes, its, err, "the deformed lower surface folds over (rho not increasing with r)")
            B, h_def, err = m
            if err < self.spec.tol:
                return Pass(res, X, passes, its, err, "")
            if passes >= self.spec.max_outer or time.perf_counter() > self.t_end:
                return Pass(res, X, passes, its, err, f"coupling not converged after {passes} passes (gap mismatch {err:.1e})")
            # a chord for a new l_H/R (or the first) on this pass's own factorisation, where its
            # Newton made one; formed exactly at X when a chord stopped contracting or the film
            # failed on it
            new_lr = self._chord is None or self._chord.lr != lr
            exact = False
            if new_lr or err > CHORD_RATIO * err_prev:
                own = self.body.kept.lu if new_lr and self.body.kept.made > made else None
                self._chord, exact = self.tangent(X, res, lr, follower, B, own), own is None
            trial = self.film(res, h_def, self._chord.G, lr, lam_k)
            if not trial.converged and not exact:
                self._chord = self.tangent(X, res, lr, follower, B)
                trial = self.film(res, h_def, self._chord.G, lr, lam_k)
            res = trial
        return Pass(res, X, passes, its, err, res.message)

    def equilibrium_residual(self, X, P) -> float:
        """The sphere's FE residual at dofs X under the film pressure P (Hertzian units) and
        gravity, relative to the loads: its own equilibrium, evaluated afresh."""
        f, Fg, weight = self.loads(self.lH_over_R)
        follower = self.load.follower(P * f["PH"], weight)
        R, _ = self.body.equations(X, Fg, False, follower)
        free = self.el.free
        return float(np.linalg.norm(R[free]) / max(np.hypot(np.linalg.norm(Fg[free]),
                                                            np.linalg.norm(follower(X, False)[0][free])), 1e-300))


@dataclass
class Track:
    """The continuation's record: the last accepted state and dofs, the last pass's result,
    the l_H/R and lambda steps accepted, and the totals."""

    state: SolveResult
    res: SolveResult
    X: np.ndarray | None = None
    err: float = np.inf
    message: str = ""
    passes: int = 0
    iterations: int = 0
    steps: list = None
    lam_steps: list = None

    def add(self, p: Pass) -> None:
        self.res, self.err = p.res, p.err
        self.passes, self.iterations = self.passes + p.passes, self.iterations + p.iterations


def continue_in_lH(c: Coupling, tr: Track, lr: float, lam_c: float) -> Track:
    """Continuation in l_H/R on the target's mesh from lr up to the target: each step starts
    from the last (the film state in Hertzian units at the same plate radius), halved when it
    fails, down to CONTINUE_STEP / 16."""
    target, step, rho_n = c.lH_over_R, CONTINUE_STEP, c.rho_n
    tr.steps, prev = [], lr
    while True:
        p = c.couple(lr, tr.state, tr.X, lam_c)
        tr.add(p)
        tr.message = p.message
        if not p.message and p.err < c.spec.tol:
            tr.steps.append(lr)
            tr.X, tr.state = p.X, p.res
            if lr >= target:
                return tr
            prev, lr = lr, min(target, lr + step)
        else:
            if not tr.steps or step < CONTINUE_STEP / 16 or time.perf_counter() > c.t_end:
                tr.X = p.X if tr.X is None else tr.X
                return tr
            step *= 0.5
            lr, prev = tr.steps[-1] + step, tr.steps[-1]
        s = tr.state.state
        P = np.interp(rho_n / lr, rho_n / prev, s.P, right=0.0)
        h = np.interp(rho_n / lr, rho_n / prev, s.h)
        tr.state = _guess(tr.state, c.linear_problem(lr).balanced(P), h, s.h0)


def continue_in_lambda(c: Coupling, tr: Track, lam_k: float, lam: float) -> float:
    """Continuation in lambda at the target l_H/R from lam_k down to lam: the whole way in one
    step, a failed step halved in log lambda (down to 1/8 of a decade) and the steps after it
    kept at the size that converged, each start scaled by the contact gap's Hertzian law
    h ~ lambda^(1/4).
    (By decades, Fig 2b's E = 1 kPa took 7 steps of 7-9 passes each; in one, 10 passes, and
    the same state to 1e-8.)  Returns the lambda reached."""
    decades, tr.lam_steps, failed = np.log10(lam_k / lam), [], False
    while tr.steps and tr.steps[-1] == c.lH_over_R and not tr.message and lam_k > lam:
        nxt = max(lam, lam_k * 10.0 ** -decades)
        g = (nxt / lam_k) ** 0.25
        s = tr.state.state
        p = c.couple(c.lH_over_R, _guess(tr.state, s.P, s.h * g, s.h0 + (g - 1.0) * s.h[0]), tr.X, nxt)
        tr.add(p)
        if not p.message and p.err < c.spec.tol:
            tr.X, tr.state, lam_k = p.X, p.res, nxt
            tr.lam_steps.append(nxt)
            # doubled while no step has failed: past a failure the next doubling would fail
            # again, every other step (a failed step costs up to max_outer passes)
            decades *= 1.0 if failed else 2.0
        elif decades < 1.0 / 8 or time.perf_counter() > c.t_end:
            tr.message = f"{p.message or p.res.message} (continuation in lambda stopped at {lam_k:.3g})"
            break
        else:
            decades, failed = decades * 0.5, True
    return lam_k


def solve_neohookean(lam: float, lH_over_R: float, nu: float = 0.5, spec: NeoHookeanSpec = DEFAULT,
                     settings=None, deadline: float | None = None, start=None) -> FemSolution:
    """Steady floating state of the neo-Hookean sphere at (lambda, l_H/R, nu); returns a
    :class:`leidensweep.coupling.condensed.FemSolution` whose ``extras`` carry the evidence of the
    coupling and the strain measures (docs/neohookean.md).

    The film equation (Reynolds, Eq. 2) is solved on the plate's coordinate rho, on the
    reference radii of the FE film vertices read as plate radii.  The gap at rho is the
    height above the plate of the deformed surface point that sits at rho:

        h(rho) = h0 + z(r) + u_z(r)   where   r + u_r(r) = rho   (z the undeformed height),

    and the film's force on the material point of reference radius r is the pressure at its
    current rho acting on the deformed surface: per unit plate area (F_r, F_z) = (-P Z', P),
    Z'(rho) the deformed slope, carried to reference area by (rho / r) d rho / d r.

    Coupling: Newton on the film with the sphere's *tangent* surface compliance.  Each pass
    (1) solves the neo-Hookean sphere under the film's current pressure, the load following
    the surface (Newton from the last pass's state moved by the chord's predicted response,
    the follower load's stiffness in its tangent, to a residual that follows the gap mismatch);
    (2) on a factorisation of that tangent (the first at an l_H/R: the one the pass's Newton
    made) solves for the Eulerian gap change per plate pressure hat,
    G_T = d h(rho) / d P = B (du_z - Z' du_r), reused by the next passes while they contract
    the mismatch by CHORD_RATIO (a chord); (3) solves the film problem
    h = h0 + h_def + G_T (P - P_now) by the film's Newton (the new surface blended in by
    halved steps when a full one fails).  G_T is the exact derivative of the deformed gap, so
    fresh at each pass the passes converge quadratically (3-5 passes to a gap mismatch of
    1e-8); the chord takes a pass or two more and a third of the tangents.  Started from the
    linear finite sphere on the same mesh, whose solution is returned alongside (extras:
    linear_h_center, linear_h_neck); above l_H/R = CONTINUE_FROM continued in l_H/R on this
    mesh from CONTINUE_FROM in steps of CONTINUE_STEP (halved when one fails), at
    max(lambda, LAM_CONTINUE), then in lambda down to the target.

    start: a neighbour's converged result (a sweep's continuation).  Its film, in Hertzian
    units and the gap scaled by the contact's law h ~ lambda^(1/4), is the first pass's
    state at the target itself (no continuation), the sphere from the linear one under that
    pressure; when that does not converge the point is solved cold (extras: warm_start 1 or
    0, -1 when not tried).

    Not converged (time cap, a failed FE Newton, a folded surface, the pass cap): returned
    with converged = False and the reason in ``message``.
    """

    check_nu(nu)
    st = settings or SolverSettings()
    t0 = time.perf_counter()
    t_end = deadline if deadline is not None else t0 + st.max_time_s
    try:
        return _solve(lam, lH_over_R, nu, spec, st, t0, t_end, start)
    except DeadlineExceeded as e:   # the FE build or a pre-solve ran past the cap
        return capped("neohookean", lam, st, t0, e)


def _start(c: Coupling, lam: float, hs, lr: float, lam_c: float) -> SolveResult:
    """The linear finite sphere's film state at (lam_c, lr < the target), where the
    continuation starts."""
    hs_c = hs if lam_c == lam else solve_halfspace(lam_c, replace(c.st, max_time_s=max(c.t_end - time.perf_counter(), 1e-3)))
    pr = c.linear_problem(lr)
    return newton(pr, pr.from_solution(hs_c), lam_c, c.st, c.t_end)


def _warm(c: Coupling, lin: SolveResult, lam: float, start) -> Track | None:
    """The coupled passes at the target from a neighbour's film (None: they did not converge)."""
    g = (lam / start.lam) ** 0.25
    r = c.prob0.r
    P = c.prob0.balanced(np.interp(r, start.r, start.p, right=0.0))
    h = np.interp(r, start.r, start.h) * g
    h0 = start.h0 + (g - 1.0) * start.h[0]
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(h)) and np.isfinite(h0)):
        return None
    try:
        p = c.couple(c.lH_over_R, _guess(lin, P, h, h0), None, lam)
    except (ValueError, RuntimeError, np.linalg.LinAlgError):   # a start the passes cannot take
        return None
    if p.message or not (p.err < c.spec.tol and p.res.converged):
        return None
    tr = Track(state=p.res, res=p.res, X=p.X, steps=[c.lH_over_R], lam_steps=[])
    tr.add(p)
    return tr


def _solve(lam, lH_over_R, nu, spec, st, t0, t_end, start=None):
    c = Coupling(lam, lH_over_R, nu, spec, st, t_end)
    hs = solve_halfspace(lam, replace(st, max_time_s=max(t_end - time.perf_counter(), 1e-3)))
    lin = newton(c.prob0, c.prob0.from_solution(hs), lam, st, t_end)
    lin_sol = c.prob0.solution(lin, lam, t0, {}, "fem")
    if start is not None:
        tr = _warm(c, lin, lam, start)
        if tr is not None:
            return _finish(c, tr, True, lin_sol, lam, t0, warm=1)
    # past CONTINUE_FROM, at small lambda, the l_H/R continuation runs at LAM_CONTINUE: the
    # intermediate necks sit where this mesh (refined at the target's rim) is coarse, and
    # there only a wide neck is resolved; lambda is then continued down at the target l_H/R
    lr = min(lH_over_R, CONTINUE_FROM)
    lam_c = lam if (lr == lH_over_R or lam >= LAM_CONTINUE) else LAM_CONTINUE
    state = lin if lr == lH_over_R else _start(c, lam, hs, lr, lam_c)
    tr = continue_in_lH(c, Track(state=state, res=state), lr, lam_c)
    lam_k = continue_in_lambda(c, tr, lam_c, lam)
    ok = bool(tr.res.converged and tr.err < spec.tol and not tr.message and tr.steps
              and tr.steps[-1] == lH_over_R and lam_k <= lam)
    return _finish(c, tr, ok, lin_sol, lam, t0, warm=-1 if start is None else 0)


def _evidence(c: Coupling, tr: Track, P) -> dict:
    """The strain measures and the load transfer's and the sphere's own equilibrium errors."""
    X = tr.X
    if X is None:
        return {"max_stretch": np.nan, "min_stretch": np.nan, "loaded_slope": np.nan, "transfer_error": np.nan,
                "equilibrium_residual": np.nan}
    f, _, weight = c.loads(c.lH_over_R)
    hi, lo = principal_stretches(c.body, X)
    return {"max_stretch": hi, "min_stretch": lo, "loaded_slope": loaded_slope(c.load, X, P),
            "transfer_error": transfer_error(c.load, X, P * f["PH"], weight),
            "equilibrium_residual": c.equilibrium_residual(X, P)}


def _verdict(ok: bool, message: str, ev: dict) -> tuple[bool, str]:
    if ok and not (ev["min_stretch"] > 0.0):
        return False, "an element is inverted (a principal stretch <= 0)"
    if ok and not (ev["transfer_error"] <= TRANSFER_TOL):
        return False, (f"the FE surface receives the film's load with an error of {ev['transfer_error']:.1e} of the"
                       f" weight (allowed {TRANSFER_TOL:g}): film past the FE film's end?")
    if ok and not (ev["equilibrium_residual"] <= EQUILIBRIUM_TOL):
        return False, (f"the sphere is not in equilibrium under the film's pressure (FE residual"
                       f" {ev['equilibrium_residual']:.1e}, allowed {EQUILIBRIUM_TOL:g})")
    return ok, message


def _finish(c: Coupling, tr: Track, ok: bool, lin_sol, lam, t0, warm: int = -1) -> FemSolution:
    res, lH_over_R = tr.res, c.lH_over_R
    message = tr.message or (res.message if not res.converged else "converged")
    if tr.steps and tr.steps[-1] < lH_over_R:
        message += f" (continuation in l_H/R stopped: converged up to {tr.steps[-1]:.3g})"
    fin = res.state
    prob = FilmProblem(c.prob0.r, c.prob0.G, fin.h - fin.h0 - c.prob0.G @ fin.P, SPHERE)
    ev = _evidence(c, tr, fin.P)
    ok, message = _verdict(ok, message, ev)
    extras = {"outer_passes": tr.passes, "continuation_steps": len(tr.steps) + len(tr.lam_steps or []),
              "neohookean_iterations": tr.iterations, "coupling_error": tr.err, **ev,
              "linear_h_center": lin_sol.h_center, "linear_h_neck": lin_sol.h_neck,
              "fe_dofs": int(c.body.n), "film_nodes": int(c.prob0.n), "warm_start": warm}
    msg = (f"{message} (neo-Hookean sphere: {tr.passes} coupling passes, gap mismatch {tr.err:.1e},"
           f" {tr.iterations} FE Newton iterations, {c.body.n} FE dofs, stretches"
           f" {ev['min_stretch']:.3f}..{ev['max_stretch']:.3f})")
    out = type(res)(state=fin, iterations=res.iterations, residual=res.residual, converged=ok, message=msg)
    field = c.el.field(tr.X, lH_over_R, c.nu) if tr.X is not None else None
    return prob.solution(out, lam, t0, {"neohookean": dict(c.spec.__dict__), **c.st.asdict()}, "neohookean",
                         message=msg, cls=FemSolution, field=field, extras=extras)
