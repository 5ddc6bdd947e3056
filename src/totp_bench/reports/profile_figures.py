"""Dolan & More performance profiles of a benchmark (experiments/scoring.py): one figure per metric
(time, gap), one panel per settings; each solver in its own style (figures.solver_style), the
ratio tau on a log axis, the legend outside the data. Drawn for print: black on white, lines at
least 1.4 pt, a marker on every solver where styles would repeat."""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..experiments.scoring import metric_table, performance_ratios, profile  # noqa: E402
from .figures import _save, legend_outside, solver_style  # noqa: E402

MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*", "<", ">", "h", "p")
TITLES = {"time": "computation time", "gap": "gap T / reference - 1 (+ shift)"}


def profile_curves(ratios) -> dict:
    """{solver: (tau, rho)} step points of each solver's profile, from tau = 1 to the largest
    finite ratio of the table (times 1.5, so the last step shows)."""
    finite = ratios.to_numpy(dtype=float)
    finite = finite[np.isfinite(finite)]
    top = max(float(finite.max()) * 1.5 if finite.size else 2.0, 2.0)
    out = {}
    for solver in ratios.columns:
        r = np.sort(ratios[solver].to_numpy(dtype=float))
        r = r[np.isfinite(r)]
        taus = np.concatenate([[1.0], r, [top]])
        out[solver] = (taus, profile(ratios[solver], taus))
    return out


def profile_figure(scored, metric: str, settings_list, title: str):
    fig, axes = plt.subplots(1, len(settings_list), figsize=(4.6 * len(settings_list), 3.4), squeeze=False,
                             constrained_layout=True)
    for ax, st in zip(axes[0], settings_list):
        ratios = performance_ratios(metric_table(scored, st, metric))
        for i, (solver, (tau, rho)) in enumerate(profile_curves(ratios).items()):
            kw = solver_style(solver)
            kw["linewidth"] = max(kw.get("linewidth", 1.4), 1.4)
            ax.step(tau, rho, where="post", label=solver, marker=MARKERS[i % len(MARKERS)], markersize=3.5,
                    markevery=max(len(tau) // 8, 1), **kw)
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(r"$\tau$ (ratio to the best solver of each instance)")
        ax.set_ylabel(r"share of instances within $\tau$")
        ax.set_title(f"{st} settings, {ratios.shape[0]} instances", fontsize=9)
        ax.grid(True, which="major", color="0.85", linewidth=0.6)
    legend_outside(axes[0][-1], fontsize=8)
    fig.suptitle(f"{title}: performance profile of {TITLES[metric]}", fontsize=10)
    return fig


PALETTE = 64   # colours of a PNG profile: a few solver colours on white, 3x smaller than RGBA, the same picture


def _palette_png(path):
    """The PNG at `path` as a palette PNG of PALETTE colours (Pillow's median cut: deterministic),
    replaced whole: a committed benchmark run keeps its figures small."""
    from PIL import Image
    tmp = path.with_name(f".{path.name}.{os.getpid()}.palette.png")
    try:
        with Image.open(path) as im:
            im.convert("RGB").quantize(colors=PALETTE, method=Image.Quantize.MEDIANCUT).save(tmp, optimize=True)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def profile_figures(scored, outdir, settings_list, title: str, figure_format="png") -> list:
    """profile_time.<fmt> and profile_gap.<fmt> in outdir (the gap only if an instance is solvable)."""
    paths = []
    for metric in ("time", "gap"):
        if metric == "gap" and not (scored["expect"] != "infeasible").any():
            continue
        fig = profile_figure(scored, metric, settings_list, title)
        path = _save(fig, outdir / f"profile_{metric}", figure_format)
        if path.suffix == ".png":
            _palette_png(path)
        paths.append(path)
    return paths
