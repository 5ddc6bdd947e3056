"""Figures (matplotlib, no display needed) from saved sweep results; nothing is re-solved. Each is
written as PNG (the default), PDF or SVG (FIGURE_FORMATS; the vector files without a creation date
and with fixed SVG ids, so that a redraw of the same results gives the same bytes), its title
naming the robot, path, N, scheme, torque and friction modes of the runs drawn (scenario_text).
The phase planes and learning curves are drawn per scenario (scenarios: a sweep over two friction
modes gets two of each, the varying part in the file name), never mixing two in one figure:

- phase_plane_*: s-sd with the MVC and every solver's profile (paper Fig. 10), at the largest N
  and grid M of the torque mode; with two solvers or more a panel below with each one's difference
  to the best (sd - sd_best on the best's s, the best: the least execution time), on a symmetric
  log scale when the differences span decades, so that the exact solvers, which coincide above,
  are told apart;
- torques_*: joint torques against their limits at the actual joint speed, one panel per joint
  (Figs. 9 and 14), one figure per solver (or per chosen solver: torque_solvers) for that solver's
  preferred run (torque_candidates): the checker's own samples (checker.evaluate_samples), the
  controller-rate ones as the curve and the grid points as dots;
- learning_curves_*: return of each exploitation against episode, with and without prior
  knowledge (Figs. 11-13), one panel per grid M (its largest N), episodes written 50k, 1.5M;
- compute_time: median computation time against N per solver, log-log.

Every figure with one curve per solver draws each solver in its own style (SOLVER_STYLES: a fixed
colour and line style per solver, the learners thin, the exact solvers dashed; solver_style for
one not in the table), a second variant of a solver (other settings) in the same style with
markers, and the legend outside the axes, right of the plot. The panels are laid out by
matplotlib's constrained layout (titles, labels and panels never overlap); the legends are left
out of it and the file grows to hold them (legend_outside, crop_artists)."""

import json
import os
import re
import zlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import EngFormatter, FixedLocator, FuncFormatter, MaxNLocator, NullLocator  # noqa: E402

from ..errors import TotpError  # noqa: E402
from .tables import prepare  # noqa: E402

FIGURE_FORMATS = ("png", "pdf", "svg")
DPI = 120                        # PNG resolution (the vector formats: their bitmaps, if any)
# No date in the vector files, a fixed seed for the SVG's element ids: the same results give the
# same bytes (a redraw does not churn git). PNG (Agg) is reproducible as it is.
SAVE_METADATA = {"png": {}, "pdf": {"CreationDate": None, "ModDate": None}, "svg": {"Date": None}}
SVG_HASH_SALT = "totp-bench"

LEARNERS = ("q-learning", "iql", "iavrl", "iavrl-plus")
EXACT = ("reachability", "grid-dp", "casadi", "scp")
THIN, NORMAL = 0.8, 1.5          # line widths [pt]: the learners, every other solver
# One style per registered solver: colours from the colour-blind-safe Okabe-Ito palette and Paul
# Tol's "muted" one (black is the MVC's), no two solvers the same colour; the exact solvers dashed,
# the learners thin and solid, the heuristics solid, the convex approximations dash-dot.
SOLVER_STYLES = {
    "reachability": {"color": "#0072B2", "linestyle": "--", "linewidth": NORMAL},  # blue
    "grid-dp": {"color": "#D55E00", "linestyle": "--", "linewidth": NORMAL},       # vermillion
    "casadi": {"color": "#009E73", "linestyle": "--", "linewidth": NORMAL},        # bluish green
    "scp": {"color": "#CC79A7", "linestyle": "--", "linewidth": NORMAL},           # reddish purple
    "q-learning": {"color": "#999933", "linestyle": "-", "linewidth": THIN},       # olive
    "iql": {"color": "#56B4E9", "linestyle": "-", "linewidth": THIN},              # sky blue
    "iavrl": {"color": "#E69F00", "linestyle": "-", "linewidth": THIN},            # orange
    "iavrl-plus": {"color": "#882255", "linestyle": "-", "linewidth": THIN},       # wine
    "ni-like": {"color": "#332288", "linestyle": "-", "linewidth": NORMAL},        # indigo
    "nigm": {"color": "#44AA99", "linestyle": "-", "linewidth": NORMAL},           # teal
    "socp": {"color": "#777777", "linestyle": "-.", "linewidth": NORMAL},          # grey
    "toppra": {"color": "#8C510A", "linestyle": "-.", "linewidth": NORMAL},        # brown
}
# A solver not in the table: a colour none of the table's has, in a line style none of it uses
# (dotted, or dash-dot-dot), picked by a hash of its name (the same on every run and machine).
FALLBACK_COLORS = ("#CC6677", "#88CCEE", "#117733", "#AA4499", "#661100", "#6699CC", "#DDCC77")
FALLBACK_LINESTYLES = (":", (0, (5, 1.5, 1, 1.5, 1, 1.5)))
VARIANT_MARKERS = ("o", "s", "^", "v", "D", "P", "X")
MVC_STYLE = {"color": "k", "linestyle": "-", "linewidth": 1.2}


def solver_style(solver) -> dict:
    """color, linestyle, linewidth of a solver's curves (a copy: matplotlib keyword arguments)."""
    name = str(solver)
    if name in SOLVER_STYLES:
        return dict(SOLVER_STYLES[name])
    i = zlib.crc32(name.encode())
    return {"color": FALLBACK_COLORS[i % len(FALLBACK_COLORS)],
            "linestyle": FALLBACK_LINESTYLES[(i // len(FALLBACK_COLORS)) % len(FALLBACK_LINESTYLES)],
            "linewidth": NORMAL}


def variant_styles(variants, markers=False) -> dict:
    """{label: plot keyword arguments} for (label, solver) pairs: every variant of a solver in the
    solver's style; the variants of one solver ranked by label (its plain label first) and all but
    the first marked (markers=True: every one, the first with 'o')."""
    by_solver = {}
    for label, solver in variants:
        by_solver.setdefault(str(solver), set()).add(label)
    out = {}
    for solver, labels in by_solver.items():
        for rank, label in enumerate(sorted(labels)):
            kw = solver_style(solver)
            m = rank if markers else rank - 1
            if m >= 0:
                kw.update(marker=VARIANT_MARKERS[m % len(VARIANT_MARKERS)], markersize=3.5)
                if not markers:
                    kw["markevery"] = 0.08   # spaced along the curve, not one per point
            out[label] = kw
    return out


def _variants(frame):
    """(label, solver) of each variant of a results frame, in frame order."""
    return [(label, g.iloc[0]["solver"]) for label, g in frame.groupby("variant", sort=False)]


def legend_outside(ax, handles=None, labels=None, fontsize=7, **kw):
    """The legend right of the axes, top-aligned with them; kw: more ax.legend arguments. Left out
    of the layout (constrained layout would narrow the data to fit long variant labels into the
    figure's width): the file grows instead, save_figure cropping to the figure and its legends."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    leg = ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                    fontsize=fontsize, ncol=1 if len(handles) <= 20 else 2, frameon=False, **kw)
    leg.set_in_layout(False)
    return leg


def crop_artists(fig) -> list:
    """What a saved figure is cropped to besides its axes (savefig's bbox_extra_artists): every
    legend, in the layout or not, and the figure's own texts (suptitle, labels). Not every artist
    (get_default_bbox_extra_artists): each axes already bounds its own (its ticks, titles and
    lines), and handing them in again made matplotlib lay out every tick once per artist, 40 % of
    a 7-panel torque figure's save, for the same pixels."""
    legends = [leg for ax in fig.axes if (leg := ax.get_legend()) is not None] + list(fig.legends)
    texts = [x for x in (fig._suptitle, fig._supxlabel, fig._supylabel) if x is not None] + list(fig.texts)
    return [*legends, *texts]


def check_format(figure_format) -> str:
    """The figure format, one of FIGURE_FORMATS (any case); else a TotpError naming it."""
    fmt = str(figure_format).strip().lower()
    if fmt not in FIGURE_FORMATS:
        raise TotpError(f"figure format {figure_format!r}: expected one of {', '.join(FIGURE_FORMATS)}")
    return fmt


def save_options(figure_format="png") -> dict:
    """The savefig arguments of a figure file in that format (the same for every writer)."""
    fmt = check_format(figure_format)
    return {"format": fmt, "dpi": DPI, "bbox_inches": "tight", "metadata": dict(SAVE_METADATA[fmt])}


def save_figure(fig, target, figure_format="png"):
    """fig.savefig(target) in that format, reproducibly (SAVE_METADATA, SVG_HASH_SALT), cropped to
    the figure and its legends (legend_outside keeps them out of the layout); closes fig."""
    opts = save_options(figure_format)
    try:
        with matplotlib.rc_context({"svg.hashsalt": SVG_HASH_SALT}):
            fig.savefig(target, bbox_extra_artists=crop_artists(fig), **opts)
    finally:
        plt.close(fig)


def _save(fig, path, figure_format="png"):
    """The figure at path with the format's suffix (a .png/.pdf/.svg suffix of path replaced),
    written whole (a temporary file of this process, then renamed: two sweeps drawing into one
    folder do not collide); closes fig."""
    fmt = check_format(figure_format)
    path = Path(path)
    if path.suffix.lower() in {f".{f}" for f in FIGURE_FORMATS}:
        path = path.with_suffix("")
    path = path.with_name(f"{path.name}.{fmt}")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.{fmt}")
    try:
        save_figure(fig, tmp, fmt)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _slug(*parts):
    """A file-name part: letters, digits and '-' only."""
    text = "_".join(str(p) for p in parts if p not in ("", None))
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")


def _grid_tag(M):
    """'M200' of a grid, '' of the grid-less (NaN or None)."""
    return f"M{int(M)}" if M is not None and M == M else ""


def first_seed(g):
    """The row of a group of runs with the lowest seed (the one whose profile a committed store
    keeps when it keeps one per variant: results/README.md)."""
    if "seed" not in g:
        return g.iloc[0]
    return g.iloc[int(np.argmin(pd.to_numeric(g["seed"], errors="coerce").fillna(-1).to_numpy()))]


# --- titles: the scenario of the runs drawn ----------------------------------------------------

# (column, how the title writes it), in title order; tables.SCENARIO_KEYS are the same columns.
TITLE_FIELDS = (("robot", "{}"), ("path", "path {}"), ("points", "N = {}"), ("discretisation", "{}"),
                ("scheme", "{}"), ("torque", "torque {}"), ("friction", "friction {}"))


def _distinct(sel, col):
    """The distinct values of a column of the runs as text: N as integers in increasing order (a
    range past four of them), the others in order of appearance."""
    if col not in sel:
        return []
    vals = sel[col].dropna()
    if col == "points":
        ns = sorted({int(v) for v in vals})
        return [f"{ns[0]}-{ns[-1]}"] if len(ns) > 4 else [str(n) for n in ns]
    return [str(v) for v in pd.unique(vals) if str(v) != ""]


def scenario_text(sel) -> str:
    """The robot, path, N (and its discretisation), scheme, torque and friction modes of the runs
    `sel`, e.g. 'gsk_rb03a1, path stadium-100x200, N = 527, selective, collocation, torque
    constant, friction full'; a column with several values lists them ('torque
    constant/speed-dependent'), one without any is left out."""
    parts = [fmt.format("/".join(vals)) for col, fmt in TITLE_FIELDS if (vals := _distinct(sel, col))]
    return ", ".join(parts)


def _suptitle(fig, what, sel):
    """The figure's title: what it shows, and below it the scenario of the runs drawn."""
    fig.suptitle(f"{what}\n{scenario_text(sel)}", fontsize=10)


# --- phase plane -------------------------------------------------------------------------------

DIFF_DECADES = 2   # symlog when the differences span 2 decades or more
DIFF_FLOOR_PCT = 10  # the small end of that span: this percentile of the differences (not one outlier)
ROUNDING = 1e-12   # differences below this fraction of the largest sd: rounding, not a difference


def phase_plane_runs(df, torque, M):
    """The runs a phase plane draws: the successful ones of the torque mode on grid M and the
    grid-less ones, at the largest N among them (a profile per variant: the lowest seed's)."""
    sel = df[(df.torque == torque) & df.ok & ((df.grid_m == M) | df.grid_m.isna())]
    if len(sel) and "points" in sel and sel.points.notna().any():
        sel = sel[sel.points == sel.points.max()]
    return sel


def _profiles(sel, store):
    """[(label, row, arrays)]: each variant's drawn run (first_seed) with its profile, in frame
    order; a variant without a stored profile is left out."""
    out = []
    for label, g in sel.groupby("variant", sort=False):
        row = first_seed(g)
        arr = store.arrays(row["key"])
        if "sd" in arr:
            out.append((label, row, arr))
    return out


def best_profile(drawn) -> int:
    """The index in `drawn` of the profile of least execution time (a run without one: last)."""
    T = [pd.to_numeric(row.get("execution_time"), errors="coerce") for _, row, _ in drawn]
    return int(np.argmin([t if t == t else np.inf for t in T]))


def profile_differences(drawn, best) -> dict:
    """{label: sd - sd_best} of every other profile, on the best's s (linear interpolation: the
    profiles of one N share the points, then it is the plain difference)."""
    s_b, sd_b = np.asarray(drawn[best][2]["s"], float), np.asarray(drawn[best][2]["sd"], float)
    return {label: np.interp(s_b, np.asarray(arr["s"], float), np.asarray(arr["sd"], float)) - sd_b
            for i, (label, _, arr) in enumerate(drawn) if i != best}


def difference_linthresh(diffs, sd_scale):
    """The linear threshold of a symlog difference axis, or None for a linear one. Symlog when the
    differences (all solvers' together, rounding left out) span DIFF_DECADES decades or more: the
    exact solvers 1e-9 apart beside a grid solver 1e-2 off, which a linear axis draws as one line
    at zero. The threshold: the power of ten at or below the DIFF_FLOOR_PCT percentile of them, so
    that the small differences reach the logarithmic part and a few rounding-size ones do not
    stretch the axis over decades of nothing."""
    mags = np.abs(np.concatenate([np.ravel(d) for d in diffs.values()] or [np.zeros(0)]))
    mags = mags[np.isfinite(mags) & (mags > ROUNDING * sd_scale)]
    if not mags.size:
        return None
    floor = float(np.percentile(mags, DIFF_FLOOR_PCT))
    if mags.max() < 10 ** DIFF_DECADES * floor:
        return None
    return 10.0 ** np.floor(np.log10(floor))


def symlog_ticks(linthresh, top):
    """0 and +-10**k from 10 linthresh up to top, every decade, or every second one past five
    decades: the labels of a symlog axis without the ones crowding each other near zero."""
    lo, hi = np.log10(linthresh), np.ceil(np.log10(max(top, 10 * linthresh)))
    step = 1 if hi - lo <= 5 else 2
    k = np.arange(lo + step, hi + 1, step)
    return [0.0, *(10.0 ** k), *(-(10.0 ** k))]


def _difference_panel(ax, drawn, styles):
    """Each profile's sd - sd_best (the best in its own style on the zero line)."""
    best = best_profile(drawn)
    label_b, row_b, arr_b = drawn[best]
    diffs = profile_differences(drawn, best)
    s_b = np.asarray(arr_b["s"], float)
    ax.plot(s_b, np.zeros_like(s_b), **styles[label_b], gid="best")
    for label, d in diffs.items():
        ax.plot(s_b, d, label=label, **styles[label])
    lt = difference_linthresh(diffs, float(np.nanmax(np.abs(arr_b["sd"]))))
    if lt is not None:
        ax.set_yscale("symlog", linthresh=lt, linscale=1.0)
        top = max(float(np.nanmax(np.abs(d))) for d in diffs.values())
        ax.yaxis.set_major_locator(FixedLocator(symlog_ticks(lt, top)))
        ax.yaxis.set_minor_locator(NullLocator())
    T = pd.to_numeric(row_b.get("execution_time"), errors="coerce")
    ax.set_title(f"difference to the best, {label_b}" + (f" (T = {T:.6g} s)" if T == T else "")
                 + (f"; symlog, linear within ±{lt:.0e}" if lt is not None else ""), fontsize=9)
    ax.set_ylabel("sd - sd_best [1/s]")
    ax.grid(True, alpha=0.3)


def phase_plane_figure(df, store, torque, M):
    """The phase-plane figure (not saved), or None without a successful run to draw: the MVC and
    every variant's profile; with two or more, a panel below of each one's difference to the best."""
    sel = phase_plane_runs(df, torque, M)
    drawn = _profiles(sel, store)
    if not drawn:
        return None
    two = len(drawn) >= 2
    fig, axes = plt.subplots(2 if two else 1, 1, figsize=(9, 7 if two else 4.5), sharex=True, squeeze=False,
                             height_ratios=[3, 2] if two else None, layout="constrained")
    ax = axes[0, 0]
    styles = variant_styles([(label, row["solver"]) for label, row, _ in drawn])
    mvc = next((arr for _, _, arr in drawn if "mvc" in arr), None)
    if mvc is not None:
        ax.plot(mvc["s"], mvc["mvc"], label="MVC", **MVC_STYLE)
    for label, _, arr in drawn:
        ax.plot(arr["s"], arr["sd"], label=label, **styles[label])
    ax.set_ylabel("pseudo-velocity sd [1/s]")
    legend_outside(ax)           # one legend: the panel below draws the same variants in the same styles
    if two:
        _difference_panel(axes[1, 0], drawn, styles)
    axes[-1, 0].set_xlabel("s")
    grid = f", grid M = {int(M)}" if _grid_tag(M) else ""
    _suptitle(fig, f"Phase plane{grid}", sel[sel.variant.isin([label for label, _, _ in drawn])])
    return fig


def phase_plane(df, store, outdir, torque, M, figure_format="png", tag=()):
    """phase_plane_[TAG_]TORQUE[_M].FORMAT (tag: the scenario parts that tell this sweep's phase
    planes apart, all_figures), or None."""
    fig = phase_plane_figure(df, store, torque, M)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / f"phase_plane_{_slug(*tag, torque, _grid_tag(M))}", figure_format)


# --- torques -----------------------------------------------------------------------------------

def torque_samples(problem, s, sd, rate=1000.0):
    """The checker's samples of the profile (s, sd) on its problem (checker.evaluate_samples with
    the grid states check_solution gives it): (controller, grid). controller: the samples at the
    controller rate, in time order (what check_solution(..., keep_samples=True) keeps in
    report.controller, the rows of trajectory_<rate>hz.csv); grid: the samples where the scheme
    imposes the limits (segment starts; under interpolation segment ends too)."""
    from ..evaluation.checker import END, INNER, START, evaluate_samples, known_grid_states
    s, sd = np.asarray(s, float), np.asarray(sd, float)
    smp = evaluate_samples(problem.robot, problem.path, s, sd, problem.torque, problem.friction, rate,
                           grid_states=known_grid_states(problem, s))
    ctrl = smp.select(smp.kind == INNER)
    ctrl = ctrl.select(np.argsort(ctrl.t, kind="stable"))
    grid_kinds = (START, END) if problem.interpolation else (START,)
    return ctrl, smp.select(np.isin(smp.kind, grid_kinds))


def torque_figure(problem, s, sd, label, rate=1000.0, subtitle=None):
    """The torque figure (not saved): per joint the torque at the controller-rate samples and at
    the grid points, against the limit at the actual speed (torque_samples); the title: 'Joint
    torques of LABEL' and, below it, subtitle (torque_figures: the run's scenario_text)."""
    ctrl, grid = torque_samples(problem, s, sd, rate)
    n = problem.robot.nq
    rows = int(np.ceil(n / 2))
    fig, axes = plt.subplots(rows, 2, figsize=(10, 1.2 + 2.1 * rows), sharex=True, squeeze=False,
                             layout="constrained")
    panels = np.ravel(axes)
    hz = f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"
    for j, ax in enumerate(panels[:n]):
        ax.plot(ctrl.t, ctrl.tau[:, j], lw=0.8, label=f"torque at {hz}", gid="torque")
        ax.plot(ctrl.t, ctrl.tau_max[:, j], "r--", lw=0.8, label=f"limit ({problem.torque})", gid="limit")
        ax.plot(ctrl.t, -ctrl.tau_max[:, j], "r--", lw=0.8, gid="-limit")
        ax.plot(grid.t, grid.tau[:, j], ".", ms=2, color="k", label="grid points", gid="grid")
        ax.set_ylabel(f"joint {j + 1} [N m]")
    for ax in panels[n:]:
        ax.set_visible(False)                     # an odd number of joints leaves one panel empty
    for ax in panels[max(0, n - 2):n]:
        ax.set_xlabel("t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    legend_outside(panels[min(1, n - 1)])         # right of the top-right panel, off the data
    fig.suptitle(f"Joint torques of {label}" + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    return fig


def torques(problem, s, sd, outdir, label, rate=1000.0, figure_format="png", subtitle=None, name=None):
    """torques_NAME.FORMAT (name: label): torques at the controller rate and at the grid points,
    against the limit at that speed (torque_figure)."""
    return _save(torque_figure(problem, s, sd, label, rate, subtitle),
                 Path(outdir) / f"torques_{_slug(name or label)}", figure_format)


def torque_candidates(runs) -> pd.DataFrame:
    """A solver's successful runs in the order its torque figure prefers them: the paper's Fig. 14
    choice where it applies (prior knowledge on, speed-dependent limits), then the other
    speed-dependent runs, then the rest; within each, the largest grid M, the largest N, the
    lowest seed."""
    ok = runs[runs.ok]
    speed = (ok.torque == "speed-dependent").to_numpy()
    prior = ok.variant.str.contains("prior=true", regex=False).to_numpy()
    num = lambda col: pd.to_numeric(ok[col], errors="coerce") if col in ok else pd.Series(np.nan, ok.index)  # noqa: E731
    keys = pd.DataFrame({"tier": np.where(speed & prior, 0, np.where(speed, 1, 2)),
                         "m": -num("grid_m").fillna(-1.0), "n": -num("points").fillna(-1.0),
                         "seed": num("seed").fillna(-1.0)}, index=ok.index)
    return ok.loc[keys.sort_values(["tier", "m", "n", "seed"], kind="stable").index]


def torque_runs(df, store, torque_solvers=None) -> list:
    """(row, arrays) of each solver's torque figure: its first torque_candidates run with a stored
    profile (a committed store keeps only some: results/README.md), solvers in frame order or
    those of torque_solvers (a name not in the results: TotpError naming it); a solver without
    a successful run with a profile has none."""
    names = list(pd.unique(df.solver.dropna())) if torque_solvers is None else list(torque_solvers)
    unknown = [n for n in names if n not in set(df.solver)]
    if unknown:
        raise TotpError(f"torque figures of {', '.join(map(str, unknown))}: no such solver in the results "
                        f"(they have {', '.join(map(str, pd.unique(df.solver.dropna())))})")
    out = []
    for name in names:
        for _, row in torque_candidates(df[df.solver == name]).iterrows():
            arr = store.arrays(row["key"])
            if "sd" in arr:
                out.append((row, arr))
                break
    return out


def torque_name(row) -> str:
    """'VARIANT TORQUE[ M<grid>]': the file name of a run's torque figure (torques_NAME)."""
    return " ".join(x for x in (row["variant"], row["torque"], _grid_tag(row.get("grid_m"))) if x)


def torque_title(row) -> str:
    """'VARIANT[, grid M = <grid>]': what the torque figure's title says of its run (the scenario,
    the torque mode among it, in the line below)."""
    return row["variant"] + (f", grid M = {int(row['grid_m'])}" if _grid_tag(row.get("grid_m")) else "")


def torque_figures(df, store, outdir, torque_problem, torque_solvers=None, figure_format="png") -> list:
    """One torque figure per solver (torque_runs); `torque_problem(job_json) -> problem` rebuilds
    the problem of each chosen run (IK only, no solve)."""
    return [torques(torque_problem(row["job"]), arr["s"], arr["sd"], outdir, torque_title(row),
                    rate=_job_rate(row["job"]), figure_format=figure_format,
                    subtitle=scenario_text(row.to_frame().T), name=torque_name(row))
            for row, arr in torque_runs(df, store, torque_solvers)]


# --- learning curves ---------------------------------------------------------------------------

def _episode_axis(ax):
    """A readable episode axis: at most five ticks, written 50k, 1.5M (EngFormatter without the
    space), so that neighbouring labels of six-digit episodes never run into each other."""
    ax.xaxis.set_major_locator(MaxNLocator(nbins=4, integer=True, min_n_ticks=3))
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))


def learning_curves_figure(df, store, torque):
    """The learning-curve figure (not saved), or None without a learning curve to draw: one panel
    per grid M, the runs at its largest N (constrained layout: titles, labels and the legend never
    overlap)."""
    sel = df[(df.torque == torque) & df.solver.isin(LEARNERS)]
    grids = sorted(sel.grid_m.dropna().unique())
    if not grids:
        return None
    several_n = sel.groupby("grid_m").points.max().nunique() > 1   # --grid NxM: each panel says its N
    fig, axes = plt.subplots(1, len(grids), figsize=(0.8 + 3.8 * len(grids), 3.6), squeeze=False,
                             layout="constrained")
    styles = variant_styles(_variants(sel))
    legend, drawn = {}, []
    for ax, M in zip(axes[0], grids):
        panel = sel[sel.grid_m == M]
        panel = panel[panel.points == panel.points.max()] if panel.points.notna().any() else panel  # its largest N
        for label, g in panel.groupby("variant", sort=False):
            row = first_seed(g)
            arr = store.arrays(row["key"])
            if "curve_episode" not in arr or not np.isfinite(arr["curve_return"]).any():
                continue    # no curve, or a run that never exploited feasibly: nothing to draw
            # stored as change points (experiments.jobs.change_points): a step curve
            (line,) = ax.step(arr["curve_episode"], arr["curve_return"], where="post", label=label, **styles[label])
            legend.setdefault(label, line)
            drawn.append(row)
        n = f"N = {', '.join(_distinct(panel, 'points'))}, " if several_n else ""
        ax.set_title(f"{n}M = {int(M)}", fontsize=9)
        ax.set_xlabel("episode")
        _episode_axis(ax)
    if not legend:
        plt.close(fig)
        return None
    axes[0, 0].set_ylabel("return of the exploitation")      # the same quantity in every panel
    legend_outside(axes[0, -1], list(legend.values()), list(legend))  # one legend for every panel
    _suptitle(fig, "Learning curves", pd.DataFrame(drawn))
    return fig


def learning_curves(df, store, outdir, torque, figure_format="png", tag=()):
    """learning_curves_[TAG_]TORQUE.FORMAT, or None."""
    fig = learning_curves_figure(df, store, torque)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / f"learning_curves_{_slug(*tag, torque)}", figure_format)


# --- computation time --------------------------------------------------------------------------

def compute_time_figure(df):
    """The computation-time figure (not saved), or None with fewer than two values of N."""
    sel = df[df.ok & df.points.notna()]
    if sel.points.nunique() < 2:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.8), layout="constrained")
    styles = variant_styles(_variants(sel), markers=True)
    for label, g in sel.groupby("variant", sort=False):
        med = g.groupby("points").computation_time.median()
        if len(med) >= 2:
            ax.loglog(med.index, med.values, label=label, **styles[label])
    ns = sorted(sel.points.unique())
    if len(ns) <= 8:             # the swept N as plain numbers, not 6x10^1 of the log axis' own
        ax.xaxis.set_major_locator(FixedLocator(ns))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xlabel("N (points)"); ax.set_ylabel("median computation time [s]"); ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax)
    _suptitle(fig, "Computation time against N", sel)
    return fig


def compute_time(df, outdir, figure_format="png"):
    """compute_time.FORMAT, or None."""
    fig = compute_time_figure(df)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / "compute_time", figure_format)


# --- every figure of a sweep -------------------------------------------------------------------

SPLIT_KEYS = ("robot", "path", "friction", "scheme", "discretisation")   # with torque: one scenario


def scenarios(df):
    """(tag, runs) per scenario of the results (SPLIT_KEYS and the torque mode): the phase planes
    and learning curves are drawn per scenario, never mixing two; tag: the values of the keys that
    vary across the results (none for a sweep of one scenario: the file names stay
    phase_plane_TORQUE_M...)."""
    keys = [k for k in SPLIT_KEYS if k in df and df[k].nunique(dropna=False) > 1]
    if not keys:
        yield (), df
        return
    for values, sub in df.groupby(keys, sort=False, dropna=False):
        yield tuple(str(v) for v in np.atleast_1d(values) if v == v), sub


def all_figures(store, outdir=None, torque_problem=None, figure_format="png", torque_solvers=None):
    """Every figure the saved results support, in figure_format (FIGURE_FORMATS); their paths.
    `torque_problem(job_json) -> problem` rebuilds the problems of the torque figures (IK only, no
    solve; None: no torque figure); torque_solvers: the solvers with a torque figure (None: every
    one of the results)."""
    figure_format = check_format(figure_format)   # a bad format fails before anything is drawn
    outdir = Path(outdir or store.outdir / "figures")
    outdir.mkdir(parents=True, exist_ok=True)
    df = prepare(store.frame)
    made = []
    for tag, sc in scenarios(df):
        for torque in sc.torque.dropna().unique():
            Ms = sorted(sc[sc.torque == torque].grid_m.dropna().unique())
            made.append(phase_plane(sc, store, outdir, torque, Ms[-1] if Ms else float("nan"), figure_format, tag))
            made.append(learning_curves(sc, store, outdir, torque, figure_format, tag))
    made.append(compute_time(df, outdir, figure_format))
    if torque_problem is not None:
        made += torque_figures(df, store, outdir, torque_problem, torque_solvers, figure_format)
    return [m for m in made if m is not None]


def _job_rate(job_json, default=1000.0) -> float:
    """The controller rate the run was checked at (results from before the rate field: 1 kHz)."""
    try:
        return float(json.loads(job_json).get("rate") or default)
    except (TypeError, ValueError, AttributeError):
        return default


def job_problem(job_json):
    from ..experiments.jobs import Job, problem_for
    d = json.loads(job_json)
    d["overrides"] = tuple(sorted(json.loads(d.get("overrides") or "{}").items()))
    d["headroom"] = tuple(d.get("headroom") or (0.0, 0.0))
    d["execute"] = tuple(tuple(kv) for kv in d.get("execute") or ())
    return problem_for(Job(**d))
