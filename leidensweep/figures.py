"""Figures of the paper, drawn from sweep datasets only (no solving in here).

Each function takes opened xarray datasets and an output directory and writes NAME.png and
NAME.pdf.  Theory lines come from the theory formulas (laws.rigid, laws.hertz)
evaluated on the dataset's own lambda and delta_H; regimes are shaded by lambda
(:mod:`leidensweep.regimes`: Hertzian lam < 1e-3, transition 1e-3..10, rigid lam > 10).

Figures are drawn on :class:`matplotlib.figure.Figure` objects, never through pyplot's
global state, so importing this module leaves the caller's backend (a notebook's) alone.
"""

from __future__ import annotations

import numpy as np

from . import regimes
from .regimes import FitRegime
from .fit import chain_factor, quantities
from .geometry import get as get_geometry
from .laws import exponents, hertz, rigid
from .plotting import C_CONTACT, C_NECK, C_RIGID, colormap, save, shade_regimes, subplots, valid_masks


def _laws(ds):
    """The geometry's rigid, contact and neck asymptotes in metres, with their labels."""
    g = get_geometry(ds.attrs.get("geometry", "sphere"))
    lam, dH = np.asarray(ds.lam.values, float), ds.delta_H.values
    laws = {k: v * dH for k, v in g.asymptotes(lam).items()}
    laws["labels"] = g.law_labels
    return laws


def _finite_sphere_markers(ax, ds, x, good, bad, fem, nh, axis, xscale):
    """The finite sphere's markers (and the neo-Hookean sphere's past it) over the halfspace
    lines; returns (halfspace points still to mark, the invalid point sets)."""
    ok = ds.converged.values.astype(bool)
    xf = fem[axis].values * xscale
    fgood, fbad = valid_masks(fem, fem.converged.values.astype(bool))
    ax.plot(x[ok], ds.h_center_m.values[ok] * 1e6, "-", color=C_CONTACT, lw=0.7, alpha=0.8,
            label="halfspace solution")
    ax.plot(x[ok], ds.h_neck_m.values[ok] * 1e6, "-", color=C_NECK, lw=0.7, alpha=0.8)
    ax.plot(xf[fgood], fem.h_center_m.values[fgood] * 1e6, "o", color=C_CONTACT, ms=4,
            label="contact $h(0)$, finite sphere (fem)")
    ax.plot(xf[fgood], fem.h_neck_m.values[fgood] * 1e6, "^", color=C_NECK, ms=4,
            label="neck $h_{min}$, finite sphere (fem)")
    # halfspace markers only beyond the fem sweep, in the rigid regime
    beyond = ((x > xf.max() * (1 + 1e-9)) | (x < xf.min() * (1 - 1e-9))) & (ds.lam.values > regimes.RIGID)
    if nh is None:
        return good & beyond, [(xf, fem, fbad), (x, ds, bad & beyond)]
    xn = nh[axis].values * xscale
    ngood, nbad = valid_masks(nh, nh.converged.values.astype(bool))
    fem_valid_x = xf[fgood]
    past = ~np.isin(np.round(xn, 12), np.round(fem_valid_x, 12)) if fem_valid_x.size else np.ones(xn.size, bool)
    show = ngood & past
    ax.plot(xn[show], nh.h_center_m.values[show] * 1e6, "D", color=C_CONTACT, ms=4, mfc="w",
            label="contact $h(0)$, neo-Hookean sphere")
    ax.plot(xn[show], nh.h_neck_m.values[show] * 1e6, "d", color=C_NECK, ms=5, mfc="w",
            label="neck $h_{min}$, neo-Hookean sphere")
    # the linear sphere's points the neo-Hookean one replaces are not drawn as invalid
    covered = np.isin(np.round(xf, 12), np.round(xn[show], 12))
    return good & beyond, [(xf, fem, fbad & ~covered), (x, ds, bad & beyond), (xn, nh, nbad & past)]


def height_vs_axis(ds, outdir, name, axis, xlabel, xscale=1.0, title="", extra=None, fem=None,
                   legend_loc="best", rigid_from=0.0, nh=None):
    """Fig 2b / 2c (and the cylinder figure): contact and neck heights vs a dimensional axis
    with the rigid and Hertz laws; `extra(ax, x)` may draw more (slopes, fits).

    With `fem` (a finite-sphere sweep over the valid part of the axis), the paper's layout:
    finite-sphere markers, the halfspace solution as thin lines, halfspace markers only
    where the fem sweep does not reach (the rigid regime); points outside their model's
    validity are hollow and grey.  With `nh` (a neo-Hookean sweep), its markers where the
    linear sphere is past its validity or its sweep (the softest points)."""
    x = ds[axis].values * xscale
    ok = ds.converged.values.astype(bool)
    laws = _laws(ds)
    fig, ax = subplots(figsize=(5.2, 4))
    shade_regimes(ax, x, ds.lam.values)
    lab = laws["labels"]
    rig = np.asarray(ds.lam.values) >= rigid_from  # the rigid law only where it can apply
    ax.plot(x[rig], laws["rigid"][rig] * 1e6, "-", color=C_RIGID, lw=1.2, label=lab[0])
    ax.plot(x, laws["contact"] * 1e6, "--", color=C_CONTACT, lw=1.2, label=lab[1])
    ax.plot(x, laws["neck"] * 1e6, ":", color=C_NECK, lw=1.5, label=lab[2])
    good, bad = valid_masks(ds, ok)
    if fem is not None:
        marked, bad_sets = _finite_sphere_markers(ax, ds, x, good, bad, fem, nh, axis, xscale)
        suffix = " (halfspace, rigid regime)"
    else:
        marked, bad_sets, suffix = good.copy(), [(x, ds, bad)], " (halfspace)"
    if marked.any():
        ax.plot(x[marked], ds.h_center_m.values[marked] * 1e6, "s" if fem is not None else "o", color=C_CONTACT,
                ms=3.5 if fem is not None else 4, label="contact $h(0)$" + suffix)
        ax.plot(x[marked], ds.h_neck_m.values[marked] * 1e6, "v" if fem is not None else "^", color=C_NECK,
                ms=3.5 if fem is not None else 4, label="neck $h_{min}$" + suffix)
    _invalid_markers(ax, bad_sets)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"gap height [$\mu$m]")
    yv = np.concatenate([ds.h_center_m.values[ok], ds.h_neck_m.values[ok]]) * 1e6
    ax.set_ylim(yv.min() / 3, yv.max() * 3)
    ax.set_title(title, fontsize=10)
    if extra is not None:
        extra(ax, x)
    if legend_loc == "outside":  # beside the axes: no marker or line hidden under it
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    else:
        ax.legend(fontsize=7, loc=legend_loc)
    return save(fig, outdir, name)


def finite_strain(table: dict, outdir, name="neohookean", nu=0.5):
    """The large-deformation sphere against the linear one: h_center and h_neck of the
    neo-Hookean sphere relative to the linear finite sphere (same FE mesh) against l_H/R at
    fixed lambda, from the measured map (scripts/neohookean_map.py), with the principal
    stretches on a second panel."""
    rows = [r for r in table["rows"] if r["nu"] == nu and r["converged"]]
    lams = sorted({r["lam"] for r in rows})
    fig, (ax, bx) = subplots(1, 2, figsize=(9.0, 3.8))
    styles = {lams[0]: "-", lams[-1]: "--"}
    for lam in lams:
        rr = sorted((r for r in rows if r["lam"] == lam), key=lambda r: r["lH_over_R"])
        x = np.array([r["lH_over_R"] for r in rr])
        lab = rf"$\lambda$ = {lam:.0e}".replace("e-0", "e-")
        ax.plot(x, [100 * r["effect_h_center"] for r in rr], styles.get(lam, "-") + "o", color=C_CONTACT, ms=4,
                label=f"contact $h(0)$, {lab}")
        ax.plot(x, [100 * r["effect_h_neck"] for r in rr], styles.get(lam, "-") + "^", color=C_NECK, ms=4,
                label=f"neck $h_{{min}}$, {lab}")
        if lam == lams[0]:
            bx.plot(x, [r["max_stretch"] for r in rr], "-o", color="0.2", ms=4, label="largest principal stretch")
            bx.plot(x, [r["min_stretch"] for r in rr], "-s", color="0.5", ms=4, label="smallest principal stretch")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.axvline(regimes.FEM_MAX_LH_OVER_R, color="0.6", lw=0.8, ls=":")
    ax.text(regimes.FEM_MAX_LH_OVER_R * 1.02, ax.get_ylim()[1] * 0.9, "linear sphere's\nlimit", fontsize=7,
            va="top", color="0.4")
    ax.set_xlabel(r"$l_H / R$")
    ax.set_ylabel("neo-Hookean / linear sphere - 1 [%]")
    ax.set_title(rf"$\nu$ = {nu:g}: the film on the large-deformation sphere", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    bx.axhline(1.0, color="0.6", lw=0.8)
    bx.set_xlabel(r"$l_H / R$")
    bx.set_ylabel("principal stretch")
    bx.set_title(rf"strains in the sphere ($\lambda$ = {lams[0]:.0e})".replace("e-0", "e-"), fontsize=10)
    bx.legend(fontsize=7, loc="lower left")
    return save(fig, outdir, name)


def _invalid_markers(ax, bad_sets) -> None:
    """Hollow grey markers for points outside their model's validity (one legend entry)."""
    first = True
    for xs, d, m in bad_sets:
        if m.any():
            for q, mk in (("h_center_m", "o"), ("h_neck_m", "^")):
                ax.plot(xs[m], d[q].values[m] * 1e6, mk, mfc="none", mec="0.55", ms=4,
                        label="outside the model's validity" if first else None)
                first = False


def fig2a(ds3, outdir):
    """Underbelly gap profiles h~(r~) approaching the Hertzian limit, with the neck marked."""
    fig, ax = subplots(figsize=(5.2, 4))
    lams = ds3.lam.values
    cmap = colormap("viridis")
    for i, lam in enumerate(lams):
        d = ds3.sel(lam=lam)
        if not int(d.converged):
            continue
        r, h = d.r.values, d.h.values
        m = np.isfinite(r) & (r <= 1.6)
        c = cmap(0.85 * i / max(1, len(lams) - 1))  # viridis without its pale yellow end
        ax.plot(r[m], h[m], color=c, lw=1.2, label=rf"$\lambda=10^{{{np.log10(lam):.0f}}}$")
        ax.plot([0], [float(d.h_center)], "o", color=c, ms=4)
        # a neck is an interior minimum below lambda_c; a dip of relative depth < 1e-3 is none
        depth = 1.0 - float(d.h_neck) / float(d.h_center)
        if float(d.r_neck) > 0 and lam < regimes.LAMBDA_NECK and depth > 1e-3:
            ax.plot([float(d.r_neck)], [float(d.h_neck)], "^", color=c, ms=5)
    rr = np.linspace(1.0, 1.6, 100)
    ax.plot(rr, hertz.h_outer(rr), "k--", lw=1, label="dry Hertz gap $h_o$")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\tilde r = r/l_H$")
    ax.set_ylabel(r"$\tilde h = h/\delta_H$")
    ax.set_ylim(3e-4, 1.0)
    ax.set_title("underbelly profiles: contact (o) and neck (^)", fontsize=10)
    ax.legend(fontsize=6, ncol=1, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return save(fig, outdir, "fig2a")


def _fig3_curves(ds3, fem, ax, gamma_max=6.0):
    """Draw the fig3 profiles and collapses into the axes of `ax` (keys h, p: profiles;
    hc: contact collapse; hn, pn: neck collapses; pd: pressure deviation, each optional)."""
    lams = ds3.lam.values
    cmap = colormap("viridis")
    for i, lam in enumerate(lams):
        d = ds3.sel(lam=lam)
        if not int(d.converged):
            continue
        c = cmap(0.9 * i / max(1, len(lams) - 1))  # stop short of viridis' pale yellow
        r, h, p = d.r.values, d.h.values, d.p.values
        m = np.isfinite(r) & (r <= 1.5)
        r, h, p = r[m], h[m], p[m]
        lab = rf"$10^{{{np.log10(lam):.0f}}}$"
        g = (r - 1) / lam ** exponents.NECK_OFFSET
        if fem is None:
            ax["h"].plot(r, h, color=c, lw=1, label=lab)
            ax["p"].plot(r, p, color=c, lw=1)
        else:
            ax["h"].plot(r, h, color=c, lw=0.9, ls="--")
            ax["p"].plot(r, p, color=c, lw=0.9, ls="--")
            j = int(np.argmin(np.abs(np.log(fem.lam.values / lam))))
            f = fem.isel({fem.lam.dims[0]: j})
            if int(f.converged) and abs(np.log(float(f.lam) / lam)) < 1e-3:
                fr, fh, fp = f.r.values, f.h.values, f.p.values
                fm = np.isfinite(fr) & (fr <= 1.5)
                ax["h"].plot(fr[fm], fh[fm], color=c, lw=1.1, label=lab)
                ax["p"].plot(fr[fm], fp[fm], color=c, lw=1.1)
        if "hc" in ax:
            ax["hc"].plot(r, h / lam**0.25, color=c, lw=1)
        if "pd" in ax:
            ax["pd"].plot(r, p - hertz.pressure(r), color=c, lw=1)
        gm = (g > -8) & (g < 6)
        ge = (g > -8) & (g < gamma_max)  # the outer law is approached only as gamma -> infinity
        if "hn" in ax:
            ax["hn"].plot(g[ge], h[ge] / lam ** exponents.NECK, color=c, lw=1)
        if "pn" in ax:
            ax["pn"].plot(g[gm], p[gm] / lam ** exponents.NECK_PRESSURE, color=c, lw=1)
    rr = np.linspace(0, 1.5, 400)
    ax["h"].plot(rr, np.where(rr < 1, 0, hertz.h_outer(rr)), "k--", lw=1, label="Hertz")
    ax["p"].plot(rr, hertz.pressure(rr), "k--", lw=1, label="Hertz")
    if "hc" in ax:
        rc = np.linspace(0, 0.999, 300)
        ax["hc"].plot(rc, hertz.h_contact(rc), "k--", lw=1, label=r"$h_c(\tilde r)$ (Eq. S18)")
    if "pn" in ax:
        gg = np.linspace(-8, 0, 100)
        ax["pn"].plot(gg, np.sqrt(-2 * gg), "k--", lw=1, label=r"contact edge $\sqrt{-2\gamma}$")
    if "hn" in ax and gamma_max >= 30:  # below that the outer law is still far from the data
        go = np.geomspace(0.3, gamma_max, 100)
        ax["hn"].plot(go, 8 * np.sqrt(2) / (3 * np.pi) * go**1.5, "k--", lw=1,
                      label=r"outer $\frac{8\sqrt{2}}{3\pi}\gamma^{3/2}$")
    if fem is not None:
        lr = float(np.nanmedian(fem.lH_over_R.values))
        ax["h"].plot([], [], "k-", lw=1.1, label=f"finite sphere, $l_H/R$ = {lr:.2f}")
        ax["h"].plot([], [], "--", color="0.5", lw=0.9, label="halfspace (same colour)")


def _lambda_legend(fig, ax):
    """One legend for the profile panels, above the figure: nothing under it."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, ncol=8, loc="lower center", bbox_to_anchor=(0.5, 1.0),
               title=r"$\lambda$", title_fontsize=7)


def fig3(ds3, outdir, fem=None):
    """The paper's Fig 3: (a) gap and (b) pressure profiles approaching Hertz as lambda -> 0,
    with the collapses as insets: the contact law h~/lambda^(1/4) (a, left), which fails in
    the neck, and the neck collapses over gamma = (r~ - 1)/lambda^(3/16), height by
    lambda^(9/32) (a, right) and pressure by lambda^(3/32) (b, right).

    With `fem` (finite-sphere profiles at fixed l_H/R, as the paper's are finite-element
    ones) the profiles are the finite sphere, solid, with the halfspace dashed; the collapses
    use the halfspace solution.  `fig3_detail` draws the collapses full size."""
    fig, (a, b) = subplots(1, 2, figsize=(12, 5.2))
    # the insets sit above the profiles: the gap panel's log axis leaves the top decades free
    ins = {"hc": a.inset_axes([0.07, 0.60, 0.36, 0.36]), "hn": a.inset_axes([0.60, 0.60, 0.36, 0.36]),
           "pn": b.inset_axes([0.60, 0.52, 0.37, 0.44])}
    _fig3_curves(ds3, fem, {"h": a, "p": b, **ins})
    a.set(xlabel=r"$\tilde r$", ylabel=r"$\tilde h$", yscale="log", ylim=(2e-4, 3e3), xlim=(0, 1.5),
          yticks=[1e-3, 1e-2, 1e-1, 1.0], title="(a) gap (log scale)")
    b.set(xlabel=r"$\tilde r$", ylabel=r"$\tilde P$", xlim=(0, 1.5), ylim=(0, 2.2), title="(b) pressure")
    ins["hc"].set(ylim=(0, 4), xlim=(0, 1.2))
    ins["hc"].set_title(r"$\tilde h/\lambda^{1/4}$ vs $\tilde r$: fails in the neck", fontsize=7)
    # linear gamma, as the pressure inset: a symlog axis kinks every curve at its linear-log seam
    ins["hn"].set(yscale="log", ylim=(0.8, 30), xlim=(-8, 6))
    ins["hn"].set_title(r"$\tilde h/\lambda^{9/32}$ vs $\gamma=(\tilde r-1)/\lambda^{3/16}$", fontsize=7)
    ins["pn"].set(xlim=(-8, 6))
    ins["pn"].set_title(r"$\tilde P/\lambda^{3/32}$ vs $\gamma$", fontsize=7)
    for i in ins.values():
        i.tick_params(labelsize=6)
    _lambda_legend(fig, a)
    fig.tight_layout()
    return save(fig, outdir, "fig3")


def fig3_detail(ds3, outdir, fem=None):
    """Fig 3's collapses full size: contact collapse, pressure deviation from Hertz, and the
    neck height collapse out to gamma = 60 on log axes, where the outer law
    (8 sqrt 2 / 3 pi) gamma^(3/2) is reached (it is only approached as gamma -> infinity)."""
    fig, axs = subplots(2, 3, figsize=(13, 7.5))
    _fig3_curves(ds3, fem, {"h": axs[0, 0], "p": axs[1, 0], "hc": axs[0, 1], "pd": axs[1, 1],
                            "hn": axs[0, 2], "pn": axs[1, 2]}, gamma_max=60.0)
    # log scale: the small-lambda profiles are orders of magnitude thinner than the first
    axs[0, 0].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde h$", yscale="log", ylim=(5e-4, 1.0), title="(a) gap")
    axs[1, 0].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde P$", title="(b) pressure")
    axs[0, 1].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde h/\lambda^{1/4}$", ylim=(0, 4),
                  title="(c) contact collapse (fails in the neck)")
    axs[1, 1].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde P - \sqrt{1-\tilde r^2}$", title="(d) pressure deviation from Hertz")
    # asinh: linear near 0, logarithmic far out, and smooth between (symlog kinks the curves)
    axs[0, 2].set(xlabel=r"$\gamma = (\tilde r - 1)/\lambda^{3/16}$ (asinh scale)", ylabel=r"$\tilde h/\lambda^{9/32}$",
                  xscale="asinh", yscale="log", ylim=(0.8, 400),
                  title="(e) neck height collapse; outer law as gamma -> infinity")
    from matplotlib.ticker import NullLocator

    ticks = [-8, -2, 0, 2, 10, 50]  # asinh's own ticks crowd around 0
    axs[0, 2].set_xticks(ticks, labels=[str(t) for t in ticks])
    axs[0, 2].xaxis.set_minor_locator(NullLocator())
    axs[1, 2].set(xlabel=r"$(\tilde r - 1)/\lambda^{3/16}$", ylabel=r"$\tilde P/\lambda^{3/32}$",
                  title="(f) neck pressure collapse")
    _lambda_legend(fig, axs[0, 0])
    for a, loc in ((axs[0, 1], "upper left"), (axs[0, 2], "upper left"), (axs[1, 2], "upper right")):
        a.legend(fontsize=7, loc=loc)
    fig.tight_layout()
    return save(fig, outdir, "fig3_detail")


def figS3(ds, outdir, fit_row=None):
    """Neck height vs R with both laws and the fitted slope (paper: 0.455 +- 0.005)."""
    R = ds.R.values * 1e3
    h = ds.h_neck_m.values * 1e6
    ok = ds.converged.values.astype(bool)
    fig, ax = subplots(figsize=(5.2, 4))
    inwin = np.zeros_like(ok)
    if fit_row is not None:
        lo, hi = (float(v) * 1e3 for v in fit_row.window.split(".."))
        inwin = ok & (R >= lo * (1 - 1e-9)) & (R <= hi * (1 + 1e-9))
    good, bad = valid_masks(ds, ok)
    ax.plot(R[good & ~inwin], h[good & ~inwin], "^", color="0.7", ms=5, label="neck (outside the fit window)")
    ax.plot(R[inwin], h[inwin], "^", color=C_NECK, ms=5, label="neck (halfspace, fitted)")
    if bad.any():
        ax.plot(R[bad], h[bad], "^", mfc="none", mec="0.55", ms=5, label="outside the model's validity")
    # the laws through the largest point inside the fit window (else the largest valid one):
    # never through a point outside the model's validity
    anchor = inwin if inwin.any() else (good if good.any() else ok)
    ref = int(np.argmax(np.where(anchor, R, -np.inf)))
    for expo, col, lab in ((exponents.CONTACT_R, C_CONTACT, r"contact law $R^{7/12}$"), (exponents.NECK_R, "k", r"neck law $R^{43/96}$")):
        ax.plot(R, h[ref] * (R / R[ref]) ** expo, "--", color=col, lw=1.2, label=lab)
    if fit_row is not None:
        Rw = R[inwin]
        C = fit_row.prefactor
        lo_mm, hi_mm = (float(v) * 1e3 for v in fit_row.window.split(".."))
        ax.plot(Rw, C * (Rw / 1e3) ** fit_row.exponent * 1e6, "-", color="k", lw=1.6, zorder=5,
                label=rf"fit: $R^{{{fit_row.exponent:.4f} \pm {fit_row.stderr:.4f}}}$ (R = {lo_mm:.3g}-{hi_mm:.3g} mm)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_yticks([3, 5, 10, 20, 40])
    ax.set_xlabel("R [mm]")
    ax.set_ylabel(r"neck height [$\mu$m]")
    ax.set_title("neck data vs both laws (E = 50 kPa)", fontsize=10)
    ax.legend(fontsize=7)
    return save(fig, outdir, "figS3")


def crossover(ds, outdir):
    """h~(0) and h~(0)/lam^(1/4) over the rigid -> Hertz crossover."""
    lam = ds.lam.values
    hc = ds.h_center.values
    ok = ds.converged.values.astype(bool)
    fig, axs = subplots(1, 2, figsize=(10, 4))
    for ax, y, r_as, h_as, ylab in (
        (axs[0], hc, rigid.h0_rigid_array(lam), (6 * lam) ** 0.25, r"$\tilde h(0)$"),
        (axs[1], hc / lam**0.25, rigid.h0_rigid_array(lam) / lam**0.25, np.full_like(lam, 6**0.25),
         r"$\tilde h(0)/\lambda^{1/4}$"),
    ):
        shade_regimes(ax, lam, lam, label=ax is axs[0])
        ax.plot(lam, r_as, "-", color=C_RIGID, lw=1.2, label=r"rigid $3\sqrt{\lambda/2}$")
        ax.plot(lam, h_as, "--", color=C_CONTACT, lw=1.2, label=r"Hertz $(6\lambda)^{1/4}$")
        ax.plot(lam[ok], y[ok], "o", ms=3, color="tab:blue", label="halfspace")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\lambda$")
        ax.set_ylabel(ylab)
    # log: the rigid end grows like lambda^(1/4) here, so a linear axis around the 6^(1/4)
    # plateau would clip it; every point stays inside
    top = float(np.nanmax(np.where(ok, hc / lam**0.25, np.nan))) if ok.any() else 2.2
    axs[1].set_ylim(1.2, 1.3 * top)
    axs[1].axhline(6**0.25, color=C_CONTACT, lw=0.5)
    axs[0].legend(fontsize=7, loc="upper left")
    axs[1].legend(fontsize=7, loc="upper left")
    axs[0].set_title("centre gap across the crossover", fontsize=10)
    axs[1].set_title(r"rescaled by the Hertz law $\lambda^{1/4}$", fontsize=10)
    fig.tight_layout()
    return save(fig, outdir, "crossover")


def cylinder(ds, outdir, rows):
    """Cylinder: contact and neck height vs R (E = 50 kPa) with the 5/8 law and fitted slopes."""
    fits = {(r.quantity, r.fit): r for r in rows if r.regime == FitRegime.HERTZ}

    def extra(ax, x):
        ok = ds.converged.values.astype(bool)
        i = int(np.argmax(x * ok))
        h_end = ds.h_center_m.values[i] * 1e6
        ax.plot(x, h_end * 3 * (x / x[i]) ** exponents.CYLINDER_CONTACT_R, "-", color="tab:green", lw=1.5,
                label=r"$R^{5/8}$ (SM, shifted up x3)")
        # the fitted slopes and the symbols go into the legend (beside the axes), not over the data;
        # the row to compare with theory is the extrapolated limit with its total error, and a
        # finite-window fit many sigma off its law is labelled as the pre-asymptotic bias it is
        for q, law, name in (("h_center_m", "5/8 = 0.625", "contact"), ("h_neck_m", "29/64 = 0.4531", "neck")):
            a = fits.get((q, "asymptotic"))
            if a is not None and np.isfinite(a.exponent):
                ax.plot([], [], " ", label=f"{name} slope, limit {a.exponent:.4f} ± {a.stderr:.4f} "
                                           f"({law}, {a.deviation_sigma:+.1f}σ)")
            w = fits.get((q, "corrected")) or fits.get((q, "line"))
            if w is not None and abs(w.deviation_sigma) > 3:
                ax.plot([], [], " ", label=f"  {w.fit} fit over R = {w.window} m: {w.exponent:.4f} ± {w.stderr:.4f}, "
                                           f"{w.deviation_sigma:+.0f}σ: pre-asymptotic")
        valid = ok & ds.valid.values.astype(bool)
        if valid.any() and not valid[np.argmax(x)]:
            j = int(np.argmax(x * valid))
            ax.plot([], [], " ", label=f"valid points end at R = {x[j]:.3g} mm ($l_H/R$ = {float(ds.lH_over_R.values[j]):.2f}):"
                                       " the window stops before the laws are reached")
        ax.plot([], [], " ", label=r"$\Lambda$: the cylinder's Leidenfrost number; $\delta_c = b^2/R$, $b$ the Hertz half-width")

    return height_vs_axis(ds, outdir, "cylinder", "R", "R [mm]", xscale=1e3,
                          title="cylinder on its side, E = 50 kPa", extra=extra, legend_loc="outside",
                          rigid_from=regimes.HERTZIAN)


def figS4(ds4, ds3, outdir):
    """Finite-size effects at lambda ~ 1e-8: sphere-model P~ and h~/lam^(1/4) profiles for
    three l_H/R against the halfspace solution (fig3 dataset, lambda = 1e-8) and the
    asymptotic contact solution."""
    fig, axs = subplots(1, 2, figsize=(11, 4))
    cmap = colormap("plasma")
    n = ds4.sizes["point"]
    for i in range(n):
        d = ds4.isel(point=i)
        if not int(d.converged):
            continue
        r, h, p = d.r.values, d.h.values, d.p.values
        m = np.isfinite(r) & (r <= 1.5)
        lam = float(d.lam)
        lab = rf"sphere, $l_H/R$ = {float(d.lH_over_R):.2f} (R = {float(d.R) * 1e3:.4g} mm, E = {float(d.E) / 1e3:g} kPa)"
        c = cmap(0.15 + 0.7 * i / max(1, n - 1))
        axs[0].plot(r[m], p[m], color=c, lw=1.3, label=lab)
        axs[1].plot(r[m], h[m] / lam**0.25, color=c, lw=1.3, label=lab)
    if ds3 is not None and 1e-8 in ds3.lam.values:
        d = ds3.sel(lam=1e-8)
        r, h, p = d.r.values, d.h.values, d.p.values
        m = np.isfinite(r) & (r <= 1.5)
        axs[0].plot(r[m], p[m], "-", color="0.35", lw=1.0, label=r"halfspace (Eq. S12), $\lambda = 10^{-8}$")
        axs[1].plot(r[m], h[m] / 1e-8**0.25, "-", color="0.35", lw=1.0, label=r"halfspace (Eq. S12), $\lambda = 10^{-8}$")
    rr = np.linspace(0, 0.999, 300)
    axs[0].plot(rr, hertz.pressure(rr), "k--", lw=1.2, label=r"Hertz $\sqrt{1-\tilde r^2}$")
    axs[1].plot(rr, hertz.h_contact(rr), "k--", lw=1.2, label=r"contact solution $h_c$ (Eq. S18)")
    axs[0].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde P$", xlim=(0, 1.12), title="(a) pressure")
    axs[1].set(xlabel=r"$\tilde r$", ylabel=r"$\tilde h/\lambda^{1/4}$", xlim=(0, 1.12), ylim=(0, 4),
               title="(b) rescaled gap")
    axs[0].legend(fontsize=6, loc="lower left")
    axs[1].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    return save(fig, outdir, "figS4")


def _local(x, y):
    """Midpoints and local exponents d ln y / d ln x of positive samples."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y) & (y > 0)
    x, y = x[m], y[m]
    o = np.argsort(x)
    x, y = x[o], y[o]
    return np.sqrt(x[1:] * x[:-1]), np.diff(np.log(y)) / np.diff(np.log(x))


def effective_exponents(ds_lam, rows_lam, outdir, ds_cyl=None, rows_cyl=None, ds_R=None, rows_R=None):
    """Local exponents d ln q / d ln lambda against lambda for the contact, neck, neck pressure
    and neck offset, with the theory values and the extrapolated limits (the `asymptotic`
    rows, with their total errors): why a finite window measures 0.455 for a 0.448 law.
    Sphere from a lambda sweep; the cylinder (optional) from its R sweep via the chain rule;
    `ds_R` (optional, an R sweep at fixed E) adds the dimensional slopes d ln h / d ln R of
    the heights in metres, which is what a regression of measured spheres sees."""
    panels = [("sphere", ds_lam, rows_lam, True)] + ([("cylinder", ds_cyl, rows_cyl, False)] if ds_cyl is not None else [])
    n = len(panels) + (ds_R is not None)
    fig, axs = subplots(1, n, figsize=(5.6 * n, 4.6), squeeze=False)
    styles = {"h_center": (C_CONTACT, "contact $h(0)$", exponents.CONTACT), "h_neck": (C_NECK, "neck $h_{min}$", exponents.NECK),
              "p_neck": ("tab:green", "neck pressure $P(r_{neck})$", exponents.NECK_PRESSURE),
              "neck_offset": ("tab:blue", r"neck offset $1 - r_{neck}$", exponents.NECK_OFFSET)}
    for k, (ax, (label, ds, rows, first)) in enumerate(zip(axs[0], panels)):
        axis = ds.h_center.dims[0]
        ok = ds.converged.values.astype(bool) & (ds.valid.values.astype(bool) if "valid" in ds else True)
        lam = np.asarray(ds.lam.values if "lam" in ds.variables else ds[axis].values, float)
        qs = quantities(ds.isel({axis: np.nonzero(ok)[0]}), False)
        lam = lam[ok]
        for q, (color, name, theory) in styles.items():
            y = np.asarray(qs[q], float)
            sel = (lam < 1e-2) if q != "h_center" else np.ones_like(lam, bool)
            lm, s = _local(lam[sel], y[sel])
            ax.plot(lm, s, "o-", ms=2.5, lw=0.8, color=color, label=name)
            ax.axhline(theory, color=color, ls=":", lw=1)
            r = next((r for r in rows or [] if r.quantity == q and r.fit == "asymptotic" and r.regime == FitRegime.HERTZ), None)
            if r is not None and np.isfinite(r.exponent):
                a = r.exponent if axis == "lam" else r.exponent / float(_dlog(ds, axis))
                e = r.stderr if axis == "lam" else r.stderr / abs(float(_dlog(ds, axis)))
                ax.errorbar([lm.min() / 3], [a], yerr=[e], fmt="s", ms=4, color=color, capsize=3)
        rig = get_geometry(ds.attrs.get("geometry", "sphere")).rigid_exponent
        ax.axhline(rig, color=C_RIGID, ls=":", lw=1, label=f"rigid law {rig:.3g}" if k == 0 else None)
        ax.set(xscale="log", xlabel=r"$\lambda$" if first else r"$\Lambda$ (cylinder)",
               ylabel=r"local exponent $d\ln q / d\ln\lambda$", ylim=(0.0, 0.6),
               title=f"({'abc'[k]}) {label}: dotted = theory,"
                     " squares = extrapolated limits")
        ax.title.set_fontsize(9)
    axs[0][len(panels) - 1].legend(fontsize=7, loc="best")
    if ds_R is not None:
        _dimensional_slopes(axs[0][-1], ds_R, rows_R, "abc"[len(panels)])
    fig.tight_layout()
    return save(fig, outdir, "exponents")


def _dimensional_slopes(ax, ds, rows, letter):
    """d ln h / d ln R of the heights in metres along an R sweep at fixed E, with the
    dimensional laws (7/12 contact, 43/96 neck, the rigid law) and the asymptotic rows."""
    ok, _ = valid_masks(ds, ds.converged.values.astype(bool))
    R = ds.R.values.astype(float)[ok]
    lam = ds.lam.values.astype(float)[ok]
    shade_regimes(ax, R * 1e3, lam)
    qs = quantities(ds.isel(R=np.nonzero(ok)[0]), True)
    E = float(np.atleast_1d(ds.E.values)[0]) if "E" in ds.variables else float("nan")
    for q, color, name in (("h_center_m", C_CONTACT, "contact $h(0)$"), ("h_neck_m", C_NECK, "neck $h_{min}$")):
        y = np.asarray(qs[q], float)
        sel = np.ones_like(R, bool) if q == "h_center_m" else lam < 1e-2
        rm, s = _local(R[sel] * 1e3, y[sel])
        ax.plot(rm, s, "o-", ms=2.5, lw=0.8, color=color, label=name)
        for r in rows or []:
            if r.quantity == q and r.fit == "asymptotic":
                ax.axhline(r.theory, color=color if r.regime == FitRegime.HERTZ else C_RIGID, ls=":", lw=1)
                if np.isfinite(r.exponent):
                    ax.errorbar([rm.max() * 1.6 if r.regime == FitRegime.HERTZ else rm.min() / 1.6], [r.exponent],
                                yerr=[r.stderr], fmt="s", ms=4, color=color, capsize=3)
    rig = get_geometry(ds.attrs.get("geometry", "sphere")).rigid_exponent
    # the rigid law in R at fixed E: h ~ lam^(1/2) delta_H, carried by the chain rule
    ax.axhline(rig * float(_dlog(ds, "R")) + float(np.polyfit(np.log(ds.R.values.astype(float)),
                                                              np.log(ds.delta_H.values.astype(float)), 1)[0]),
               color=C_RIGID, ls=":", lw=1, label="rigid law")
    ax.set(xscale="log", xlabel="R [mm]", ylabel=r"local slope $d\ln h / d\ln R$ (metres)",
           ylim=(-0.7, 0.8), title=f"({letter}) sphere at fixed E = {E / 1e3:.3g} kPa: dotted = 7/12, 43/96, -1/2")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, loc="best", ncol=2)  # the sweep decides where the curves run


def _dlog(ds, axis):
    """d ln lambda / d ln axis (:func:`leidensweep.fit.chain_factor`)."""
    return chain_factor(ds, axis, "lam")


# -- the sphere in time (leidensweep drop) ----------------------------------------------------


