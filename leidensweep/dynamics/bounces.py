"""A drop's bounces, read off its history (docs/dynamics.md, "Bounces"): one entry per interval
between rebound apexes (the first from the release), in SI units.

Each bounce gives the impact and rebound speeds (the largest downward and upward speeds of the
rigid motion in it: the free-flight speeds on either side of the compression, where the load
balances the weight), their ratio the restitution, the contact time (the time with the minimum
gap below the contact height) and whether the sphere touched or was carried by vapour alone,
the maximum compression (the bottom pole's elastic displacement against the rigid position),
the minimum gap, the apex height reached at its end, the peak strain (the contact radius over
R, the Hertz strain scale; the linear sphere holds below FEM_MAX_LH_OVER_R) and the dominant
frequency of the gap's oscillation during the compression (the largest peak of the spectrum of
h(0, t), uniformly resampled, its cubic envelope removed, windowed and zero-padded, at three or
more cycles per duration, refined between its samples).  A
run that stopped inside a compression gives no rebound speed, restitution or contact time for
that bounce (NaN: null in JSON).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.fft import rfft, rfftfreq


def _contact_time(t: np.ndarray, g: np.ndarray, hc: float) -> float:
    """Time with g < hc, the crossings interpolated linearly."""
    total = 0.0
    for k in range(t.size - 1):
        a, b = g[k] - hc, g[k + 1] - hc
        dt = t[k + 1] - t[k]
        if a < 0 and b < 0:
            total += dt
        elif a < 0 <= b or b < 0 <= a:
            total += dt * (-a if a < 0 else -b) / (abs(a) + abs(b))
    return total


def gap_spectrum(t: np.ndarray, x: np.ndarray, pad: int = 8) -> tuple[np.ndarray, np.ndarray, float]:
    """The power spectrum of x(t) over its duration: x resampled uniformly, its cubic trend
    (the compression's own slow envelope) removed, a Hann window (its side lobes fall off,
    so that the envelope's leakage does not pass for a peak), zero-padded `pad`-fold (the
    spectrum sampled `pad` times finer than its resolution 1 / duration).  Returns the
    frequencies [1 / unit of t], the power and the duration.  scipy.fft, not scipy.signal:
    the latter's import would add 0.4 s to every command."""
    n = int(min(4096, max(64, 4 * t.size)))
    tu = np.linspace(t[0], t[-1], n)
    xu = np.interp(tu, t, x)
    s = (tu - tu[0]) / (tu[-1] - tu[0])
    xu = xu - np.polyval(np.polyfit(s, xu, 3), s)
    power = np.abs(rfft(xu * np.hanning(n), pad * n)) ** 2
    return rfftfreq(pad * n, d=(tu[-1] - tu[0]) / (n - 1)), power, float(tu[-1] - tu[0])


def dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """The largest peak of :func:`gap_spectrum` at three or more cycles per duration (below,
    the envelope's own 1-2 cycles), refined by a parabola through the log power of its three
    samples [1 / unit of t] (NaN if too short or flat).  A tone is found to a small fraction
    of the resolution 1 / duration (tests/test_bounces.py)."""
    if t.size < 8 or t[-1] <= t[0]:
        return math.nan
    f, power, duration = gap_spectrum(t, x)
    k0 = int(np.searchsorted(f, 3.0 / duration))
    if k0 >= f.size - 1:
        return math.nan
    k = k0 + int(np.argmax(power[k0:-1]))
    if not power[k] > 0:
        return math.nan
    if k == k0 or power[k - 1] <= 0 or power[k + 1] <= 0:
        return float(f[k])
    a, b, c = np.log(power[k - 1 : k + 2])
    denom = a - 2.0 * b + c
    shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
    return float(f[k] + shift * (f[1] - f[0]))


def bounce_table(H, t_apex: tuple, units, t_start: float, contact_height: float, lH_over_R: float) -> list[dict]:
    """The bounces of a history H (integrator.DropHistory, Hertzian units) with the apex times
    t_apex [T]; see the module docstring.  Times are seconds since release."""
    dH, T = units.scales.delta_H, units.T
    vel = dH / T
    edges = [H.t[0], *t_apex]
    if H.t[-1] > edges[-1]:
        edges.append(H.t[-1])        # the last, unfinished bounce
    out = []
    for k in range(len(edges) - 1):
        sel = (H.t >= edges[k]) & (H.t <= edges[k + 1])
        if np.count_nonzero(sel) < 2:
            continue
        t, V, g = H.t[sel], H.V[sel], H.min_gap[sel]
        down, up = float(np.max(-V)), float(np.max(V))
        touched = bool(np.min(g) < contact_height)
        busy = g < contact_height if touched else H.force[sel] > 1.0
        tb = t[busy] if np.any(busy) else t
        seg = (t >= tb[0]) & (t <= tb[-1])
        finished = k < len(t_apex)
        # a run that stopped inside the compression (it failed there, or hit t_end) has not
        # rebounded: no rebound speed, restitution or contact time to give
        over = finished or not busy[-1]
        out.append({
            "bounce": k + 1,
            "t_impact": float((t[int(np.argmax(-V))] + t_start) * T),
            "impact_velocity": down * vel,
            "rebound_velocity": max(up, 0.0) * vel if over else math.nan,
            "restitution": max(up, 0.0) / down if over and down > 0 else math.nan,
            "touched": touched,
            "contact_time": _contact_time(t, g, contact_height) * T if over else math.nan,
            "max_compression_m": float(np.max(H.h_center[sel] - H.h0[sel])) * dH,
            "min_gap_m": float(np.min(g)) * dH,
            "apex_height_m": float(np.interp(t_apex[k], H.t, H.h0)) * dH if finished else math.nan,
            "peak_strain": float(np.max(np.maximum(H.r_neck[sel], H.r_contact[sel]))) * lH_over_R,
            "frequency_hz": dominant_frequency(t[seg], H.h_center[sel][seg]) / T,
            "complete": finished,
        })
    return out
