"""The diagnostic figures of `leidensweep fit` (each quantity against its axis with the fitted
windows) and `leidensweep infer` (data, model and residuals)."""

from __future__ import annotations

import numpy as np

from .fit import quantities
from .plotting import C_CONTACT, C_NECK, colormap, save, subplots
from .scales import UNITS


def fit_overview(ds, rows, outdir, name):
    """Diagnostic for `leidensweep fit`: each quantity vs the axis, fitted windows marked."""

    from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter

    axis = ds.h_center.dims[0]
    x = ds[axis].values
    qs = quantities(ds, "delta_H" in ds)
    names = [q for q in qs if any(r.quantity == q for r in rows)]
    ncol = min(3, max(1, len(names)))
    nrow = -(-max(1, len(names)) // ncol)
    fig, axs = subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    for ax in axs.ravel()[len(names):]:
        ax.set_visible(False)
    unit = UNITS.get(axis, "1")
    for ax, q in zip(axs.ravel(), names):
        ax.plot(x, qs[q], "o", ms=3, color="0.4")
        for r in rows:
            if r.quantity == q and r.fit == "line":
                lo, hi = (float(v) for v in r.window.split(".."))
                xx = np.geomspace(lo, hi, 20)
                ax.plot(xx, r.prefactor * xx**r.exponent, "-", lw=1.5,
                        label=f"{r.regime}: {r.exponent:.4f}±{r.stderr:.4f} (th. {r.theory:.4f})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        # minor-tick labels of a log axis collide: on a short one (< 2 decades) label only
        # 2 and 5 of each decade, on a long one the decades alone
        ax.xaxis.set_minor_formatter(NullFormatter())
        lo_y, hi_y = ax.get_ylim()
        if np.log10(hi_y / lo_y) < 2:
            ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
            ax.yaxis.set_minor_formatter(LogFormatterSciNotation(labelOnlyBase=False))
        else:
            ax.yaxis.set_minor_formatter(NullFormatter())
        ax.tick_params(axis="y", which="minor", labelsize=7)
        ax.set_xlabel(f"{axis} [{unit}]" if unit != "1" else axis)
        ax.set_ylabel(q + (" [m]" if q.endswith("_m") else " [1, Hertzian units]"), fontsize=8)
        ax.set_title(q, fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    return save(fig, outdir, name)


def infer_figure(obs, inf, outdir, name="infer"):
    """Data against the fitted model (`leidensweep infer`), with the normalised residuals
    (y - m)/sigma below: heights against R, or each profile against r."""
    fig, (a, b) = subplots(2, 1, figsize=(7.5, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    res = (obs.y - inf.predicted) / obs.sigma if inf.predicted is not None else np.full(obs.n, np.nan)
    c = inf.curves or {}
    if obs.kind == "heights":
        for q, color, label in (("h_center", C_CONTACT, "contact $h(0)$"), ("h_neck", C_NECK, r"neck $h_{min}$")):
            m = obs.quantity == q
            if not m.any():
                continue
            R = obs.R[obs.sphere[m]] * 1e3
            a.errorbar(R, obs.y[m] * 1e6, yerr=obs.sigma[m] * 1e6, fmt="o", ms=3.5, color=color, capsize=2,
                       label=f"{label}, data")
            if q in c:
                a.plot(c["R"] * 1e3, c[q] * 1e6, "-", color=color, lw=1.2, label=f"{label}, fitted model")
            b.plot(R, res[m], "o", ms=3.5, color=color)
        a.set(xscale="log", yscale="log", ylabel=r"gap [$\mu$m]")
        b.set(xscale="log", xlabel="R [mm]")
    else:
        cmap = colormap("viridis")
        ns = obs.R.size
        for j in range(ns):
            m = obs.sphere == j
            color = cmap(0.9 * j / max(1, ns - 1))
            a.errorbar(obs.r[m] * 1e3, obs.y[m] * 1e6, yerr=obs.sigma[m] * 1e6, fmt="o", ms=2, color=color,
                       elinewidth=0.6, label=obs.label[j] if ns <= 8 else None)
            if c.get("r"):
                a.plot(c["r"][j] * 1e3, c["h"][j] * 1e6, "-", color=color, lw=1)
            b.plot(obs.r[m] * 1e3, res[m], "o", ms=2, color=color)
        if ns > 8:  # the colour runs over the spheres: name its two ends
            for j in (0, ns - 1):
                a.plot([], [], "o", ms=3, color=cmap(0.9 * j / (ns - 1)), label=f"{obs.label[j]} (R = {obs.R[j] * 1e3:.3g} mm)")
        a.plot([], [], "k-", lw=1, label="fitted model")
        a.set(yscale="log", ylabel=r"gap $h(r)$ [$\mu$m]")
        b.set(xlabel="r [mm]")
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")  # "20", not "2 x 10^1" (matplotlib labels minor ticks)
    from matplotlib.ticker import LogLocator, NullFormatter

    for axis in (a.yaxis, b.xaxis):
        if axis.get_scale() == "log":  # ticks at 1, 2, 5 x 10^k, labelled plainly
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(NullFormatter())
    b.axhline(0, color="k", lw=0.8)
    for s in (-2, 2):
        b.axhline(s, color="0.6", lw=0.6, ls=":")
    b.set(ylabel=r"$(y - m)/\sigma$")
    fitted = ", ".join(f"{k} = {p.value:.4g}" for k, p in inf.parameters.items())
    a.set_title(f"fit: {fitted};  $\\chi^2$/dof = {inf.chi2:.1f}/{inf.dof}", fontsize=9)
    a.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return save(fig, outdir, name)
