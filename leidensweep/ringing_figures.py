"""The figures of the ringing sphere (`drop --elasticity dynamic`, docs/dynamics.md): the
bounce-to-float phase diagram coloured by restitution, the apex height against bounce number
on a hot and a cold plate, and the gap h(r, t) through one impact with its spectrum."""

from __future__ import annotations

import json

import numpy as np

from .dynamics.bounces import gap_spectrum
from .plotting import colormap, save, subplots


def phase_restitution(ds, outdir, name="drop_phase_dynamic"):
    """(a) The phase diagram of the ringing sphere over (approach velocity, superheat): each
    drop's first-bounce restitution in colour, circles for a vapour-carried bounce and
    squares for one that touched; invalid points (past the linear sphere's strain, a contact
    beyond the film's core) hollow in grey, failed or unfinished ones as black crosses."""
    V, dT = ds.velocity.values, ds.delta_T.values
    VV, TT = np.meshgrid(V, dT, indexing="ij")
    e = np.asarray(ds.restitution.values, float)
    out = np.asarray(ds.outcome.values).astype(str)
    valid = np.asarray(ds.valid.values).astype(bool) & np.isfinite(e)
    fig, ax = subplots(figsize=(5.8, 4.2))
    lo, hi = (float(np.nanmin(e[valid])), float(np.nanmax(e[valid]))) if valid.any() else (0.0, 1.0)
    sc = None
    for kind, mk in (("float", "o"), ("touch", "s")):
        m = valid & (out == kind)
        if m.any():
            sc = ax.scatter(VV[m], TT[m], c=e[m], cmap=colormap("viridis"), vmin=lo, vmax=hi, marker=mk, s=46,
                            edgecolors="k", linewidths=0.4,
                            label="carried by vapour" if kind == "float" else "touched and rebounded")
    bad = ~valid & np.isfinite(e)
    if bad.any():
        ax.scatter(VV[bad], TT[bad], facecolors="none", edgecolors="0.55", marker="o", s=46,
                   label="outside the model's validity")
    undone = ~np.isfinite(e)
    if undone.any():
        ax.scatter(VV[undone], TT[undone], c="k", marker="x", s=30, label="failed or unfinished")
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="restitution (first bounce)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.minorticks_off()
    for axis, ticks, lim in ((ax.xaxis, (0.01, 0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.6, 1, 2, 3), V),
                             (ax.yaxis, (5, 10, 20, 50, 100, 200, 300), dT)):
        shown = [t for t in ticks if lim.min() * 0.99 <= t <= lim.max() * 1.01]
        axis.set_ticks(shown, labels=[f"{t:g}" for t in shown])
    ax.set_xlabel("approach velocity V at release [m/s]")
    ax.set_ylabel(r"superheat $\Delta T$ [K]")
    ax.set_title("the ringing sphere (R = 7 mm, E = 50 kPa) dropped from 1 mm", fontsize=8)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    return save(fig, outdir, name)


def _bounces(ds) -> list[dict]:
    return [b for b in json.loads(ds.attrs["summary"])["bounces"] if b["complete"]]


def bounce_heights(runs: dict, outdir, name="bounce_heights"):
    """(b) The apex height after each bounce, from two release heights, on the hot plate
    (evaporation) and on a cold one (the squeeze film alone): runs maps a label to
    (dataset, hot)."""
    fig, ax = subplots(figsize=(5.6, 4.0))
    for n, (label, (ds, hot)) in enumerate(runs.items()):
        b = _bounces(ds)
        H0 = float(json.loads(ds.attrs["scene"])["height"])
        k = np.arange(0, len(b) + 1)
        apex = np.r_[H0, [x["apex_height_m"] for x in b]] * 1e3
        ax.plot(k, apex, "-o" if hot else "--s", color="tab:red" if hot else "tab:blue", ms=4, lw=1.2,
                mfc="none" if n >= 2 else None, label=label)
    ax.set_yscale("log")
    ax.minorticks_off()
    ticks = [1, 2, 3, 5, 10, 15, 20, 30, 50, 100]
    lo, hi = ax.get_ylim()
    shown = [t for t in ticks if lo <= t <= hi]
    ax.set_yticks(shown, labels=[f"{t:g}" for t in shown])
    ax.set_xlabel("bounce number")
    ax.set_ylabel("apex height of the lowest point [mm]")
    ax.set_title("the ringing worked sphere: the apex after each bounce, hot plate (red) and cold (blue)",
                 fontsize=8)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return save(fig, outdir, name)


def impact_spacetime(ds, outdir, name="impact_spacetime"):
    """(c) The gap h(r, t) through one impact (the frames stored at every step of the
    compression) and the spectrum of the gap at the centre over it."""
    t = ds.frame_time.values
    h = ds.h.values
    busy = np.nonzero(np.interp(t, ds.time.values, ds.force.values) > 1.0)[0]
    if busy.size < 4:
        busy = np.arange(t.size)
    sel = slice(busy[0], busy[-1] + 1)
    r = ds.r.values * 1e3
    keep = r <= 1.6 * float(np.max(ds.r_neck.values)) * 1e3 if np.max(ds.r_neck.values) > 0 else r <= r[-1]
    fig, (a, b) = subplots(1, 2, figsize=(11, 4))
    fig.subplots_adjust(wspace=0.5)
    im = a.pcolormesh(r[keep], (t[sel] - t[sel][0]) * 1e3, np.log10(h[sel][:, keep] * 1e6), shading="auto",
                      cmap=colormap("magma"))
    fig.colorbar(im, ax=a, label=r"log$_{10}$ gap [$\mu$m]")
    a.set_xlabel("r [mm]")
    a.set_ylabel("time into the compression [ms]")
    a.set_title("(a) the gap through one impact", fontsize=9)
    tc, hc = t[sel], h[sel][:, 0]
    if tc.size >= 8:
        f, p, _ = gap_spectrum(tc, hc)    # the spectrum the bounce's frequency is read from
        b.semilogy(f[1:], p[1:] / p[1:].max(), "-", color="k", lw=1.0)
        b.set_xlim(0, min(f[-1], 5e3))
    summary = json.loads(ds.attrs["summary"])
    modes = summary.get("ringing", {}).get("lowest_mode_hz")
    if modes:
        b.axvline(modes, color="tab:red", lw=0.8, ls="--", label=f"lowest mode {modes:.0f} Hz")
    gap_hz = next((x["frequency_hz"] for x in summary.get("bounces", []) if x.get("frequency_hz")), None)
    if gap_hz:
        b.axvline(gap_hz, color="tab:blue", lw=0.8, ls=":", label=f"the bounce's gap frequency {gap_hz:.0f} Hz")
    if modes or gap_hz:
        b.legend(fontsize=7)
    b.set_xlabel("frequency [Hz]")
    b.set_ylabel("power of h(0, t), envelope removed (normalised)")
    b.set_title("(b) the spectrum of h(0, t) over the compression", fontsize=9)
    return save(fig, outdir, name)
