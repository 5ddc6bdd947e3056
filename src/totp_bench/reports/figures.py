"""Figures (PNG, matplotlib, no display needed) from saved sweep results; nothing is re-solved.

- phase_plane_*.png: s-sd with the MVC and every solver's profile (paper Fig. 10);
- torques_*.png: joint torques against their limits at the actual joint speed, one panel per
  joint (Figs. 9 and 14), for one chosen run: the checker's own samples (checker.evaluate_samples),
  the controller-rate ones as the curve and the grid points as dots;
- learning_curves_*.png: return of each exploitation against episode, with and without prior
  knowledge (Figs. 11-13);
- compute_time.png: computation time against N per solver, log-log.

Every figure with one curve per solver draws each solver in its own style (SOLVER_STYLES: a fixed
colour and line style per solver, the learners thin, the exact solvers dashed; solver_style for
one not in the table), a second variant of a solver (other settings) in the same style with
markers, and the legend outside the axes, right of the plot."""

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

from .tables import prepare  # noqa: E402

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


def legend_outside(ax, handles=None, labels=None, fontsize=7):
    """The legend right of the axes, top-aligned with them (the figure is saved with
    bbox_inches='tight', which makes room for it)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                     fontsize=fontsize, ncol=1 if len(handles) <= 20 else 2, frameon=False)


def _save(fig, path):
    """The figure as PNG, written whole (a temporary file of this process, then renamed: two sweeps
    drawing into one folder do not collide)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return path


def _slug(*parts):
    """A file-name part: letters, digits and '-' only."""
    text = "_".join(str(p) for p in parts if p not in ("", None))
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")


def first_seed(g):
    """The row of a group of runs with the lowest seed (the one whose profile a committed store
    keeps when it keeps one per variant: results/README.md)."""
    if "seed" not in g:
        return g.iloc[0]
    return g.iloc[int(np.argmin(pd.to_numeric(g["seed"], errors="coerce").fillna(-1).to_numpy()))]


def phase_plane_figure(df, store, torque, M):
    """The phase-plane figure (not saved), or None without a successful run to draw."""
    sel = df[(df.torque == torque) & df.ok & ((df.grid_m == M) | df.grid_m.isna())]
    if not len(sel):
        return None
    fig, ax = plt.subplots(figsize=(9, 4.5))
    styles = variant_styles(_variants(sel))
    mvc_done = False
    for label, g in sel.groupby("variant", sort=False):
        arr = store.arrays(first_seed(g)["key"])
        if "sd" not in arr:
            continue
        if not mvc_done and "mvc" in arr:
            ax.plot(arr["s"], arr["mvc"], label="MVC", **MVC_STYLE)
            mvc_done = True
        ax.plot(arr["s"], arr["sd"], label=label, **styles[label])
    ax.set_xlabel("s"); ax.set_ylabel("pseudo-velocity sd [1/s]")
    ax.set_title(f"Phase plane, torque {torque}" + (f", grid M = {int(M)}" if M == M and M is not None else ""))
    legend_outside(ax)
    return fig


def phase_plane(df, store, outdir, torque, M):
    fig = phase_plane_figure(df, store, torque, M)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / f"phase_plane_{_slug(torque, f'M{int(M)}' if M == M else '')}.png")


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


def torque_figure(problem, s, sd, label, rate=1000.0):
    """The torque figure (not saved): per joint the torque at the controller-rate samples and at
    the grid points, against the limit at the actual speed (torque_samples)."""
    ctrl, grid = torque_samples(problem, s, sd, rate)
    n = problem.robot.nq
    rows = int(np.ceil(n / 2))
    fig, axes = plt.subplots(rows, 2, figsize=(10, 2.3 * rows), sharex=True, squeeze=False)
    hz = f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"
    for j, ax in enumerate(np.ravel(axes)[:n]):
        ax.plot(ctrl.t, ctrl.tau[:, j], lw=0.8, label=f"torque at {hz}", gid="torque")
        ax.plot(ctrl.t, ctrl.tau_max[:, j], "r--", lw=0.8, label=f"limit ({problem.torque})", gid="limit")
        ax.plot(ctrl.t, -ctrl.tau_max[:, j], "r--", lw=0.8, gid="-limit")
        ax.plot(grid.t, grid.tau[:, j], ".", ms=2, color="k", label="grid points", gid="grid")
        ax.set_ylabel(f"joint {j + 1} [N m]")
    for ax in np.ravel(axes)[n:]:
        ax.set_visible(False)                     # an odd number of joints leaves one panel empty
    for ax in np.ravel(axes)[max(0, n - 2):n]:
        ax.set_xlabel("t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    np.ravel(axes)[0].legend(fontsize=7)
    fig.suptitle(f"Joint torques of {label}")
    return fig


def torques(problem, s, sd, outdir, label, rate=1000.0):
    """Torques at the controller rate and at the grid points, against the limit at that speed."""
    return _save(torque_figure(problem, s, sd, label, rate), Path(outdir) / f"torques_{_slug(label)}.png")


def learning_curves_figure(df, store, torque):
    """The learning-curve figure (not saved), or None without a learning curve to draw."""
    sel = df[(df.torque == torque) & df.solver.isin(["iql", "iavrl", "q-learning"])]
    if not len(sel):
        return None
    grids = sorted(sel.grid_m.dropna().unique())
    if not grids:
        return None
    fig, axes = plt.subplots(1, len(grids), figsize=(4.5 * len(grids), 3.5), squeeze=False)
    styles = variant_styles(_variants(sel))
    legend = {}
    for ax, M in zip(axes[0], grids):
        for label, g in sel[sel.grid_m == M].groupby("variant", sort=False):
            arr = store.arrays(first_seed(g)["key"])
            if "curve_episode" in arr and np.isfinite(arr["curve_return"]).any():   # not a run that never exploited
                                                                                    # feasibly (nothing to draw)
                # stored as change points (experiments.jobs.change_points): a step curve
                (line,) = ax.step(arr["curve_episode"], arr["curve_return"], where="post", label=label,
                                  **styles[label])
                legend.setdefault(label, line)
        ax.set_title(f"M = {int(M)}"); ax.set_xlabel("episode"); ax.set_ylabel("return of the exploitation")
    if not legend:
        plt.close(fig)
        return None
    legend_outside(axes[0][-1], list(legend.values()), list(legend))  # one legend for every panel
    fig.suptitle(f"Learning curves, torque {torque}")
    return fig


def learning_curves(df, store, outdir, torque):
    fig = learning_curves_figure(df, store, torque)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / f"learning_curves_{_slug(torque)}.png")


def compute_time_figure(df):
    """The computation-time figure (not saved), or None with fewer than two values of N."""
    sel = df[df.ok & df.points.notna()]
    if sel.points.nunique() < 2:
        return None
    fig, ax = plt.subplots(figsize=(6, 4.5))
    styles = variant_styles(_variants(sel), markers=True)
    for label, g in sel.groupby("variant", sort=False):
        med = g.groupby("points").computation_time.median()
        if len(med) >= 2:
            ax.loglog(med.index, med.values, label=label, **styles[label])
    ax.set_xlabel("N (points)"); ax.set_ylabel("computation time [s]"); ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax)
    return fig


def compute_time(df, outdir):
    fig = compute_time_figure(df)
    if fig is None:
        return None
    return _save(fig, Path(outdir) / "compute_time.png")


def all_figures(store, outdir=None, torque_problem=None):
    """Every figure the saved results support. `torque_problem(job_json) -> problem` rebuilds the
    problem of the chosen run for the torque figure (IK only, no solve)."""
    outdir = Path(outdir or store.outdir / "figures")
    outdir.mkdir(parents=True, exist_ok=True)
    df = prepare(store.frame)
    made = []
    for torque in df.torque.dropna().unique():
        sub = df[df.torque == torque]
        Ms = sorted(sub.grid_m.dropna().unique())
        made.append(phase_plane(df, store, outdir, torque, Ms[-1] if Ms else float("nan")))
        made.append(learning_curves(df, store, outdir, torque))
    made.append(compute_time(df, outdir))
    if torque_problem is not None:
        pick = _pick_torque_run(df)
        if pick is not None:
            arr = store.arrays(pick["key"])
            if "sd" in arr:
                made.append(torques(torque_problem(pick["job"]), arr["s"], arr["sd"], outdir,
                                    f"{pick['variant']} {pick['torque']}" + (f" M{int(pick['grid_m'])}" if pick["grid_m"] == pick["grid_m"] else ""),
                                    rate=_job_rate(pick["job"])))
    return [m for m in made if m is not None]


def _job_rate(job_json, default=1000.0) -> float:
    """The controller rate the run was checked at (results from before the rate field: 1 kHz)."""
    try:
        return float(json.loads(job_json).get("rate") or default)
    except (TypeError, ValueError, AttributeError):
        return default


def _pick_torque_run(df):
    """The paper's Fig. 14 run if present (IAVRL with prior, speed-dependent, largest grid), else
    the first successful speed-dependent run, else any successful run."""
    ok = df[df.ok]
    for cond in (lambda d: (d.solver == "iavrl") & (d.torque == "speed-dependent") & d.variant.str.contains("prior=true"),
                 lambda d: (d.solver == "iavrl") & (d.torque == "speed-dependent"),
                 lambda d: d.torque == "speed-dependent", lambda d: d.solver == d.solver):
        c = ok[cond(ok)]
        if len(c):
            return first_seed(c[c.grid_m == c.grid_m.max()] if c.grid_m.notna().any() else c)
    return None


def job_problem(job_json):
    from ..experiments.jobs import Job, problem_for
    d = json.loads(job_json)
    d["overrides"] = tuple(sorted(json.loads(d.get("overrides") or "{}").items()))
    d["headroom"] = tuple(d.get("headroom") or (0.0, 0.0))
    d["execute"] = tuple(tuple(kv) for kv in d.get("execute") or ())
    return problem_for(Job(**d))
