"""Experiment design (Fig S2): how many spheres at what height noise tell R^(43/96) from R^(7/12).

Ground truth: the neck height h_neck(R) of a halfspace sweep over R in [2, 20] mm (Table S2
otherwise; configs/figS2.toml), interpolated log-log.  For each (n, sigma) we draw `n_sims`
synthetic datasets of n radii (log-uniformly spaced over the range) with Gaussian height
noise of standard deviation sigma [m], fit the log-log slope theta of each by least squares
(vectorised over all datasets at once), and report

    Sigma = |mean(theta) - 7/12| / std(theta),

how many standard deviations of the slope distribution separate the contact law from it.
Datasets with a non-positive noisy height cannot be fitted in log-log and are dropped (their
fraction is reported).  The ground truth must cover the design range (no extrapolation).
Computation only, except :func:`figure`, which draws and saves Fig S2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .plotting import save, subplots
from .laws import exponents

CONTACT = exponents.CONTACT_R
NECK = exponents.NECK_R


@dataclass
class PowerResult:
    ns: np.ndarray          # dataset sizes
    sigmas: np.ndarray      # noise levels [m]
    Sigma: np.ndarray       # (len(ns), len(sigmas))
    mean: np.ndarray        # mean fitted slope
    std: np.ndarray         # std of fitted slope
    dropped: np.ndarray     # fraction of datasets dropped (non-positive heights)
    truth_slope: float      # log-log slope of the ground truth over the range
    n_sims: int

    def n_needed(self, sigma: float, level: float = 3.0) -> int | None:
        """Smallest n on the grid reaching `level` Sigma at the noise closest to sigma."""
        j = int(np.argmin(np.abs(self.sigmas - sigma)))
        hit = np.nonzero(self.Sigma[:, j] >= level)[0]
        return int(self.ns[hit[0]]) if hit.size else None


def truth_from_dataset(ds):
    """(R [m], h_neck [m]) of converged points of a 1-D R sweep."""
    ok = ds.converged.values.astype(bool)
    return np.asarray(ds.R.values)[ok], np.asarray(ds.h_neck_m.values)[ok]


#: The design range of Fig S2 [m].
DESIGN_RANGE = (2e-3, 20e-3)


def check_coverage(R_truth, R_range=DESIGN_RANGE) -> None:
    """Refuse ground truth that does not span the design range (no extrapolation)."""
    R = np.asarray(R_truth, float)
    lo, hi = R_range
    if R.size < 4 or R.min() > lo * 1.001 or R.max() < hi * 0.999:
        got = f"{R.size} converged radii" + (f" over {R.min() * 1e3:.3g}-{R.max() * 1e3:.3g} mm" if R.size else "")
        raise ParameterError("DATA", got, f">= 4 converged radii covering R = {lo * 1e3:g}-{hi * 1e3:g} mm"
                             " (the design range; configs/figS2.toml)")


def slopes(R_truth, h_truth, n, sigma, n_sims, rng, R_range=DESIGN_RANGE):
    """Fitted log-log slopes of n_sims synthetic datasets of size n (vectorised)."""
    R = np.geomspace(R_range[0], R_range[1], n)
    h = np.exp(np.interp(np.log(R), np.log(R_truth), np.log(h_truth)))
    y = h[None, :] + sigma * rng.standard_normal((n_sims, n))
    good = np.all(y > 0, axis=1)
    ly = np.log(np.where(y > 0, y, 1.0))
    x = np.log(R) - np.log(R).mean()
    theta = (ly - ly.mean(axis=1, keepdims=True)) @ x / (x @ x)
    return theta[good], 1.0 - good.mean()


def power_grid(R_truth, h_truth, ns, sigmas, n_sims=20000, seed=0) -> PowerResult:
    rng = np.random.default_rng(seed)
    shape = (len(ns), len(sigmas))
    S, M, SD, D = (np.full(shape, np.nan) for _ in range(4))
    for i, n in enumerate(ns):
        for j, s in enumerate(sigmas):
            th, drop = slopes(R_truth, h_truth, int(n), float(s), n_sims, rng)
            D[i, j] = drop
            if th.size > 10:
                M[i, j], SD[i, j] = th.mean(), th.std(ddof=1)
                S[i, j] = abs(M[i, j] - CONTACT) / SD[i, j]
    sel = (R_truth >= 2e-3 * 0.999) & (R_truth <= 20e-3 * 1.001)
    tslope = float(np.polyfit(np.log(R_truth[sel]), np.log(h_truth[sel]), 1)[0])
    return PowerResult(np.asarray(ns), np.asarray(sigmas), S, M, SD, D, tslope, n_sims)


def figure(res: PowerResult, R_truth, h_truth, outdir, seed=1):
    """The three panels of Fig S2."""

    rng = np.random.default_rng(seed)
    fig, axs = subplots(1, 3, figsize=(14, 4))
    n_ex, s_ex = 20, 1e-6
    R = np.geomspace(2e-3, 20e-3, n_ex)
    h = np.exp(np.interp(np.log(R), np.log(R_truth), np.log(h_truth)))
    y = h + s_ex * rng.standard_normal(n_ex)
    sel = (R_truth >= 2e-3 * 0.999) & (R_truth <= 20e-3 * 1.001)
    axs[0].plot(R_truth[sel] * 1e3, h_truth[sel] * 1e6, "k-", lw=1, label="ground truth (halfspace neck)")
    axs[0].errorbar(R * 1e3, y * 1e6, yerr=s_ex * 1e6, fmt="o", ms=3, color="tab:orange",
                    label=rf"synthetic, n = {n_ex}, $\sigma$ = 1 $\mu$m")
    axs[0].set(xscale="log", yscale="log", xlabel="R [mm]", ylabel=r"neck height [$\mu$m]",
               title="(a) example synthetic dataset")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for axis in (axs[0].xaxis, axs[0].yaxis):
        axis.set_major_formatter(ScalarFormatter())
        axis.set_minor_formatter(NullFormatter())
    axs[0].set_xticks([2, 3, 5, 10, 20])
    axs[0].set_yticks([5, 10, 20])
    axs[0].legend(fontsize=7)
    for n, s in ((10, 1e-6), (20, 1e-6), (40, 1e-6), (20, 0.5e-6)):
        th, _ = slopes(R_truth, h_truth, n, s, res.n_sims, rng)
        axs[1].hist(th, bins=120, density=True, histtype="step", label=rf"n={n}, $\sigma$={s * 1e6:g} $\mu$m")
    axs[1].axvline(CONTACT, color="tab:purple", ls="--", label="contact slope 7/12")
    axs[1].axvline(NECK, color="k", ls=":", label=r"neck law 43/96 ($\lambda \to 0$)")
    axs[1].axvline(res.truth_slope, color="0.25", ls="-.", lw=1.2,
                   label=f"ground truth over 2-20 mm: {res.truth_slope:.4f}\n(pre-asymptotic: not yet 43/96)")
    axs[1].set(xlabel=r"fitted slope $\theta$", ylabel=r"$P(\theta\,|\,$neck data$)$", title="(b) slope distributions")
    axs[1].legend(fontsize=7)
    Nn, Ss = np.meshgrid(res.ns, res.sigmas * 1e6, indexing="ij")
    cs = axs[2].contourf(Nn, Ss, res.Sigma, levels=[0, 1, 2, 3, 4, 5, 7, 10, 15, 20, 30], cmap="viridis")
    c3 = axs[2].contour(Nn, Ss, res.Sigma, levels=[3], colors="w", linewidths=1.5)
    axs[2].clabel(c3, fmt={3: r"3$\Sigma$"}, fontsize=8)
    fig.colorbar(cs, ax=axs[2], label=r"$\Sigma$")
    axs[2].set(xlabel="n (data points)", ylabel=r"$\sigma$ [$\mu$m]", title=r"(c) statistical power $\Sigma$")
    fig.tight_layout()
    return save(fig, outdir, "figS2")
