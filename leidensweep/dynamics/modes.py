"""The float's own mode: the drop system linearised about a steady float (docs/dynamics.md)."""

from __future__ import annotations

import math

import numpy as np

from ..coupling.compliance import Gap


def sphere_mode(gap: Gap, lam: float, Gamma: float, P: np.ndarray, h0: float) -> complex:
    """The sphere's mode mu (in 1/T; delta y ~ exp(mu t)) of the drop system linearised about
    a steady float (P, h0): the film as a frequency-dependent spring and dashpot.

    Linearised film rows (the steady problem's Jacobian J through the elastic gap, against
    the storage (h/lam)(G dP + dh0)):  (J_P - mu S_P) dP = -(J_h0 - mu S_h0) dh0, so the film
    force answers  df(mu) = K(mu) dh0,  K(mu) = w.dP/target; the sphere,
    mu^2 dh0 = Gamma df, gives the characteristic equation  mu^2 = Gamma K(mu), solved by the
    secant method from the quasi-static oscillator mu = i sqrt(-Gamma K(0)).  Re mu > 0: the
    float is unstable (a self-excited oscillation)."""
    prob = gap.problem
    m = prob.m
    G = gap.derivative()
    h = h0 + prob.base + G @ P
    (pl, pd, pu), (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
    T = np.zeros((m, prob.n))  # dR/dh (tridiagonal, rows 0..m-1)
    idx = np.arange(m)
    T[idx, idx] = hd
    T[idx[1:], idx[1:] - 1] = hl[1:]
    T[idx, idx + 1] = hu
    JP = T @ G[:, :m]
    JP[idx, idx] += pd
    JP[idx[1:], idx[:-1]] += pl[1:]
    JP[idx[:-1], idx[1:]] += pu[:-1]
    Jh = T.sum(axis=1)
    SP = (h[:m] / lam)[:, None] * G[:m, :m]
    Sh = h[:m] / lam
    wt = prob.w[:m] / prob.target

    def K(mu):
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
