"""The plotting toolkit of every figure: figures without pyplot's global state, the layout
checks (what a legend, a text box or an inset hides), saving as PNG and PDF, the regime
shading and the validity masks.  Importing it loads no matplotlib: a figure does."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import regimes

C_CONTACT, C_NECK, C_RIGID = "#6a3d9a", "#ff7f00", "black"
REGIME_EDGES = (regimes.HERTZIAN, regimes.RIGID)


def colormap(name: str):
    from matplotlib import colormaps

    return colormaps[name]


def subplots(nrows=1, ncols=1, *, figsize, **kw):
    """(Figure, axes) like pyplot.subplots, without pyplot (see the module docstring)."""
    from matplotlib.figure import Figure  # matplotlib (~1 s) only when a figure is drawn

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


#: Layout checks of the figures drawn in this process: name -> {check: count}.
CHECKS: dict[str, dict[str, int]] = {}


def _laid_out(fig, dpi=None):
    """The Agg renderer of fig after a layout pass (no pixels) at dpi (None: the figure's)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    if dpi is not None:
        fig.set_dpi(dpi)
    fig.draw_without_rendering()   # the layout only: the extents need no pixels
    return fig.canvas.get_renderer()


def layout_problems(fig, renderer=None) -> dict[str, int]:
    """Count what a reader cannot see: data points and curve vertices (inside the axes)
    hidden under a legend, a text box or an inset, and pairs of overlapping boxes.
    renderer: one that has laid fig out (default: a layout pass of its own)."""
    r = renderer or _laid_out(fig)
    out = {"under_legend": 0, "under_text": 0, "boxes_overlap": 0, "under_inset": 0}
    for ax in fig.axes:
        boxes = [("under_inset", c.get_window_extent(r)) for c in getattr(ax, "child_axes", [])]
        leg = ax.get_legend()
        if leg is not None:
            boxes.append(("under_legend", leg.get_window_extent(r)))
        for t in ax.texts:
            if t.get_text().strip():
                boxes.append(("under_text", t.get_window_extent(r)))
        if not boxes:
            continue
        axbox = ax.get_window_extent(r)
        for line in ax.lines:
            xy = np.asarray(line.get_xydata(), float)
            if xy.size == 0:
                continue
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if xy.size == 0:
                continue
            d = ax.transData.transform(xy)
            inside_ax = (d[:, 0] >= axbox.x0) & (d[:, 0] <= axbox.x1) & (d[:, 1] >= axbox.y0) & (d[:, 1] <= axbox.y1)
            for kind, b in boxes:
                hit = inside_ax & (d[:, 0] > b.x0) & (d[:, 0] < b.x1) & (d[:, 1] > b.y0) & (d[:, 1] < b.y1)
                out[kind] += int(hit.sum())
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                if boxes[i][1].overlaps(boxes[j][1]):
                    out["boxes_overlap"] += 1
    return out


#: Resolution of the PNG files [dots per inch].
PNG_DPI = 150


def save(fig, outdir, name) -> list[Path]:
    """fig as name.png (PNG_DPI) and name.pdf in outdir, cropped to its tight bounding box;
    its layout checks into CHECKS.  One layout pass at the PNG's resolution gives the checks
    and the crop, where savefig's "tight" lays the figure out again for each file: the PNG
    files are the same to the byte, and the catalogue of `leidensweep figures` took 17.3 and
    19.7 s instead of 20.9 and 27.1 s (one process, runs interleaved)."""
    from matplotlib import rcParams

    r = _laid_out(fig, PNG_DPI)
    CHECKS[name] = layout_problems(fig, r)
    # savefig's own "tight" box: the figure's tight box (inches) at the PNG's dpi, padded
    crop = fig.get_tightbbox(r).padded(rcParams["savefig.pad_inches"])
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = [outdir / f"{name}.png", outdir / f"{name}.pdf"]
    fig.savefig(paths[0], dpi=PNG_DPI, bbox_inches=crop)
    fig.savefig(paths[1], bbox_inches=crop)
    return paths


def shade_regimes(ax, x, lam, label=True):
    """Shade the Hertzian / transition / rigid ranges of x (lam monotone in x)."""
    x, lam = np.asarray(x), np.asarray(lam)
    o = np.argsort(x)
    x, lam = x[o], lam[o]
    ll = np.log(lam)

    def x_at(l0):
        # lam is monotone in x: interpolate log x at log lam = log l0
        if ll[0] > ll[-1]:
            return float(np.exp(np.interp(np.log(l0), ll[::-1], np.log(x[::-1]))))
        return float(np.exp(np.interp(np.log(l0), ll, np.log(x))))

    a, b = x_at(REGIME_EDGES[0]), x_at(REGIME_EDGES[1])
    lo, hi = sorted((a, b))
    hz_side = (x[0], lo) if ll[0] < ll[-1] else (hi, x[-1])
    rg_side = (hi, x[-1]) if ll[0] < ll[-1] else (x[0], lo)
    ax.axvspan(*hz_side, color="#cfe2f3", alpha=0.5, lw=0, label="Hertzian" if label else None)
    ax.axvspan(lo, hi, color="#e6e6e6", alpha=0.6, lw=0, label="transition" if label else None)
    ax.axvspan(*rg_side, color="#fde9d9", alpha=0.6, lw=0, label="rigid" if label else None)


def valid_masks(ds, ok):
    """(converged and valid, converged but outside the model's validity) point masks."""
    valid = ds.valid.values.astype(bool) if "valid" in ds else np.ones_like(ok)
    return ok & valid, ok & ~valid
