"""The figures of the sphere in time: the bounce-to-float phase diagram, the slow deposition
with and without ablation, and the string hand-over (from `drop` datasets)."""

from __future__ import annotations

import numpy as np

from .plotting import colormap, save, subplots


def drop_phase(ds, outdir, name="drop_phase"):
    """(a) Bounce-to-float phase diagram: the outcome of a drop from rest-to-velocity V at the
    release height over (approach velocity, superheat), with the transition line between the
    fastest float and the slowest touchdown at each superheat."""
    V = ds.velocity.values
    dT = ds.delta_T.values
    out = np.asarray(ds.outcome.values).astype(str)
    fig, ax = subplots(figsize=(5.6, 4.2))
    VV, TT = np.meshgrid(V, dT, indexing="ij")
    for kind, mk, col, lab in (("float", "o", "tab:blue", "floats (no contact)"),
                               ("touch", "x", "tab:red", "touches down (gap < contact height)"),
                               ("running", "s", "0.6", "undecided at t_end"),
                               ("stopped", "s", "0.3", "stopped at a cap"), ("failed", "d", "k", "failed")):
        m = out == kind
        if m.any():
            ax.plot(VV[m], TT[m], mk, color=col, ms=5, mfc="none" if mk in "os" else None, label=lab)
    line = []
    for j, t in enumerate(dT):
        f, k = np.where(out[:, j] == "float")[0], np.where(out[:, j] == "touch")[0]
        if f.size and k.size and f.max() < k.min():
            line.append((float(np.sqrt(V[f.max()] * V[k.min()])), t))
    if line:
        lv, lt = zip(*line)
        ax.plot(lv, lt, "-", color="k", lw=1.2, label="transition")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("approach velocity V [m/s]")
    ax.set_ylabel(r"superheat $\Delta T$ [K]")
    R, E = float(ds.R.values) if "R" in ds else float("nan"), float(ds.E.values) if "E" in ds else float("nan")
    qs = np.asarray(ds.quasi_static_ratio.values, float)
    ax.set_title(f"drops of the R = {R * 1e3:.3g} mm, E = {E / 1e3:.3g} kPa sphere from"
                 f" {float(ds.attrs.get('height', 1e-3)) * 1e3:.3g} mm\nfilm time / elastic transit"
                 f" {np.nanmin(qs):.2g}-{np.nanmax(qs):.2g}: below 10, quasi-static elasticity is stretched",
                 fontsize=8)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return save(fig, outdir, name)


def deposition(plain, ablating, outdir, name="deposition"):
    """(b) A slow deposition on a string: the gap h(r) at several times, and the neck depth
    h(0) - h_min against time, with and without ablation of the underbelly."""
    fig, (a, b) = subplots(1, 2, figsize=(10, 4))
    cmap = colormap("viridis")
    r = ablating.r.values * 1e3
    times = ablating.frame_time.values
    # the frames after the film took a tenth of the weight: the neck forms, then fills in
    t_on = float(ablating.time.values[np.argmax(ablating.force.values > 0.1)])
    late = np.nonzero(times >= t_on)[0]
    show = late[np.unique(np.linspace(0, late.size - 1, 6).astype(int))]
    keep = r <= 2.0 * float(ablating.attrs["l_H"]) * 1e3  # the underbelly: two contact radii
    for n, i in enumerate(show):
        c = cmap(n / max(len(show) - 1, 1))
        a.plot(r[keep], ablating.h.values[i, keep] * 1e6, "-", color=c, lw=1.2, label=f"t = {times[i] * 1e3:.0f} ms")
    a.plot(r[keep], plain.h.values[-1, keep] * 1e6, "--", color="tab:orange", lw=1.0,
           label=f"no ablation, t = {plain.frame_time.values[-1] * 1e3:.0f} ms")
    a.set_xlabel("r [mm]")
    a.set_ylabel(r"gap h [$\mu$m]")
    a.set_ylim(0, 3.0 * float(plain.h_center.values[-1]) * 1e6)
    a.set_title("(a) with ablation: the neck appears, then evaporation fills it", fontsize=9)
    a.legend(fontsize=6.5, loc="lower right", ncol=2)
    for ds, col, lab in ((plain, "tab:orange", "no ablation"), (ablating, "tab:green", "with ablation")):
        t = ds.time.values * 1e3
        depth = (ds.h_center.values - ds.h_neck.values) * 1e6
        b.plot(t, depth, "-", color=col, lw=1.4, label=lab)
    b.set_xlabel("time since release [ms]")
    b.set_ylabel(r"neck depth h(0) - h$_{min}$ [$\mu$m]")
    b.set_title("(b) curvature inversion (> 0: a neck)", fontsize=9)
    b.legend(fontsize=8, loc="upper left")
    return save(fig, outdir, name)


def string_approach(plain, ablating, outdir, name="string_approach"):
    """(c) A sphere lowered on a string: the height D(t) of its undeformed lowest point and
    the share of its weight carried by the vapour film (the weight sensor's reading)."""
    fig, (a, b) = subplots(2, 1, figsize=(6, 5.4), sharex=True)
    for ds, col, lab in ((plain, "tab:orange", "no ablation"), (ablating, "tab:green", "with ablation")):
        t = ds.time.values * 1e3
        a.plot(t, ds.D.values * 1e6, "-", color=col, lw=1.3, label=lab)
        a.plot(t, ds.h_center.values * 1e6, ":", color=col, lw=1.0)
        b.plot(t, ds.force.values, "-", color=col, lw=1.3, label=f"film, {lab}")
        b.plot(t, ds.support.values, "--", color=col, lw=1.0, label=f"string, {lab}")
    a.set_ylabel(r"D (solid), h(0) (dotted) [$\mu$m]")
    a.axhline(0.0, color="0.6", lw=0.6)
    a.legend(fontsize=7, loc="upper right")
    a.set_title("lowered on a string: approach and hand-over of the weight", fontsize=9)
    b.set_xlabel("time since release [ms]")
    b.set_ylabel("share of the weight")
    b.set_ylim(-0.05, 1.1)
    b.legend(fontsize=7, loc="center right")
    return save(fig, outdir, name)
