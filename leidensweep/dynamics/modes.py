"""The float's own mode: the drop system linearised about a steady float, on a quasi-static
sphere or on one that rings (docs/dynamics.md)."""

from __future__ import annotations

import math

import numpy as np

from ..coupling.compliance import Gap
from ..coupling.modal import ModalGap
from ..film import FilmProblem


def sphere_mode(gap: Gap, lam: float, Gamma: float, P: np.ndarray, h0: float) -> complex:
    """The sphere's mode mu (in 1/T; delta y ~ exp(mu t)) of the drop system linearised about
    a steady float (P, h0) on a quasi-static compliance G: the film as a frequency-dependent
    spring and dashpot.

    Linearised film rows (the steady problem's Jacobian J through the elastic gap, against
    the storage (h/lam)(G dP + dh0)):  (J_P - mu S_P) dP = -(J_h0 - mu S_h0) dh0, so the film
    force answers  df(mu) = K(mu) dh0,  K(mu) = w.dP/target; the sphere,
    mu^2 dh0 = Gamma df, gives the characteristic equation  mu^2 = Gamma K(mu), solved by the
    secant method from the quasi-static oscillator mu = i sqrt(-Gamma K(0)).  Re mu > 0: the
    float is unstable (a self-excited oscillation)."""
    return _float_mode(gap.problem, gap.derivative(), lam, Gamma, P, h0)


def ringing_mode(gap: ModalGap, zeta: float, lam: float, Gamma: float, P: np.ndarray, h0: float) -> complex:
    """The float's mode mu on a sphere that rings: as :func:`sphere_mode`, with the sphere's
    compliance the modes' dynamic one at mu (each mode y'' + 2 zeta Omega y' + Omega^2 y = B p,
    docs/dynamics.md),

        G(mu) = G_res + A diag(1 / (Omega^2 + 2 zeta Omega mu + mu^2)) B,

    G(0) the slow limit, gap.quasi_static().  (P, h0): the steady float on G(0).  The kept
    modes' inertia and damping enter; the modes themselves are not roots sought here (the
    secant starts at the float's quasi-static oscillator)."""
    Om = gap.Omega
    return _float_mode(gap.problem, gap.G_res, lam, Gamma, P, h0,
                       (gap.A, gap.B, lambda mu: 1.0 / (Om * Om + 2.0 * zeta * Om * mu + mu * mu)))


def _float_mode(prob: FilmProblem, G: np.ndarray, lam: float, Gamma: float, P: np.ndarray, h0: float,
                modal: tuple | None = None) -> complex:
    """mu^2 = Gamma K(mu) (see sphere_mode) on the compliance G + A diag(d(mu)) B, modal =
    (A, B, d) (none: G alone).  The fixed part of the linearised rows is formed once; each mu
    adds the modes' rank-N part."""
    m = prob.m
    A, B, d = modal if modal is not None else (np.zeros((prob.n, 0)), np.zeros((0, prob.n)), lambda mu: 0.0)
    h = h0 + prob.base + G @ P + A @ (d(0.0) * (B @ P))   # the steady gap, on G(0)
    (pl, pd, pu), (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
    T = np.zeros((m, prob.n))  # dR/dh (tridiagonal, rows 0..m-1)
    idx = np.arange(m)
    T[idx, idx] = hd
    T[idx[1:], idx[1:] - 1] = hl[1:]
    T[idx, idx + 1] = hu
    JP0 = T @ G[:, :m]
    JP0[idx, idx] += pd
    JP0[idx[1:], idx[:-1]] += pl[1:]
    JP0[idx[:-1], idx[1:]] += pu[:-1]
    Jh = T.sum(axis=1)
    Sh = h[:m] / lam
    SP0 = Sh[:, None] * G[:m, :m]
    TA, Am, Bm = T @ A, Sh[:, None] * A[:m], B[:, :m]
    wt = prob.w[:m] / prob.target

    def K(mu):
        D = d(mu)
        JP, SP = JP0 + (TA * D) @ Bm, SP0 + (Am * D) @ Bm
        return complex(wt @ np.linalg.solve(JP - mu * SP, -(Jh - mu * Sh)))

    def F(mu):
        return mu * mu - Gamma * K(mu)

    k0 = K(0.0).real
    mu0 = 1j * math.sqrt(-Gamma * k0) if k0 < 0 else math.sqrt(Gamma * k0)
    mu1 = mu0 * (1.0 + 1e-3)
    f0, f1 = F(mu0), F(mu1)
    for _ in range(50):
        if f1 == f0:
            break
        mu2 = mu1 - f1 * (mu1 - mu0) / (f1 - f0)
        mu0, f0, mu1, f1 = mu1, f1, mu2, F(mu2)
        if abs(mu1 - mu0) <= 1e-13 * abs(mu1):
            break
    return complex(mu1)
