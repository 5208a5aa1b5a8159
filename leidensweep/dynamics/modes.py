"""The float's own mode: the drop system linearised about a steady float, on a quasi-static
sphere or on one that rings (docs/dynamics.md)."""

from __future__ import annotations

import math
from typing import Callable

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
    G = gap.derivative()
    return _float_mode(gap.problem, lambda mu: G, G, lam, Gamma, P, h0)


def ringing_mode(gap: ModalGap, zeta: float, lam: float, Gamma: float, P: np.ndarray, h0: float) -> complex:
    """The float's mode mu on a sphere that rings: as :func:`sphere_mode`, with the sphere's
    compliance the modes' dynamic one at mu (each mode y'' + 2 zeta Omega y' + Omega^2 y = B p,
    docs/dynamics.md),

        G(mu) = G_res + A diag(1 / (Omega^2 + 2 zeta Omega mu + mu^2)) B,

    G(0) the slow limit, gap.quasi_static().  (P, h0): the steady float on G(0).  The kept
    modes' inertia and damping enter; the modes themselves are not roots sought here (the
    secant starts at the float's quasi-static oscillator)."""
    A, B, Om = gap.A, gap.B, gap.Omega

    def G(mu):
        return gap.G_res + A @ (B / (Om * Om + 2.0 * zeta * Om * mu + mu * mu)[:, None])

    return _float_mode(gap.problem, G, gap.quasi_static(), lam, Gamma, P, h0)


def _float_mode(prob: FilmProblem, G_at: Callable, G0: np.ndarray, lam: float, Gamma: float, P: np.ndarray,
                h0: float) -> complex:
    """mu^2 = Gamma K(mu) (see sphere_mode) with the compliance G_at(mu); G0 = G_at(0) gives
    the steady gap."""
    m = prob.m
    h = h0 + prob.base + G0 @ P
    (pl, pd, pu), (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
    T = np.zeros((m, prob.n))  # dR/dh (tridiagonal, rows 0..m-1)
    idx = np.arange(m)
    T[idx, idx] = hd
    T[idx[1:], idx[1:] - 1] = hl[1:]
    T[idx, idx + 1] = hu
    Jh = T.sum(axis=1)
    Sh = h[:m] / lam
    wt = prob.w[:m] / prob.target

    def K(mu):
        G = G_at(mu)
        JP = (T @ G[:, :m]).astype(complex)
        JP[idx, idx] += pd
        JP[idx[1:], idx[:-1]] += pl[1:]
        JP[idx[:-1], idx[1:]] += pu[:-1]
        SP = Sh[:, None] * G[:m, :m]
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
