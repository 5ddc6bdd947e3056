"""Figures (PNG, matplotlib, no display needed) from saved sweep results; nothing is re-solved.

- phase_plane_*.png: s-sd with the MVC and every solver's profile (paper Fig. 10);
- torques_*.png: joint torques against their limits at the actual joint speed, one panel per
  joint (Figs. 9 and 14), for one chosen run;
- learning_curves_*.png: return of each exploitation against episode, with and without prior
  knowledge (Figs. 11-13);
- compute_time.png: computation time against N per solver, log-log."""

import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .tables import prepare  # noqa: E402


def _save(fig, path):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path


def _slug(*parts):
    """A file-name part: letters, digits and '-' only."""
    text = "_".join(str(p) for p in parts if p not in ("", None))
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")


def phase_plane(df, store, outdir, torque, M):
    sel = df[(df.torque == torque) & df.ok & ((df.grid_m == M) | df.grid_m.isna())]
    if not len(sel):
        return None
    fig, ax = plt.subplots(figsize=(9, 4.5))
    mvc_done = False
    for label, g in sel.groupby("variant", sort=False):
        arr = store.arrays(g.iloc[0]["key"])
        if "sd" not in arr:
            continue
        if not mvc_done and "mvc" in arr:
            ax.plot(arr["s"], arr["mvc"], color="k", lw=1.2, label="MVC")
            mvc_done = True
        ax.plot(arr["s"], arr["sd"], lw=0.9, label=label)
    ax.set_xlabel("s"); ax.set_ylabel("pseudo-velocity sd [1/s]")
    ax.set_title(f"Phase plane, torque {torque}" + (f", grid M = {int(M)}" if M == M and M is not None else ""))
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, Path(outdir) / f"phase_plane_{_slug(torque, f'M{int(M)}' if M == M else '')}.png")


def torques(problem, s, sd, outdir, label):
    """Torques at the grid points and at 1 kHz between them, against the limit at that speed."""
    from ..evaluation.checker import joint_states, sample_times, state_at
    robot, path = problem.robot, problem.path
    k, tau_t, grid, t_grid = sample_times(s, sd, 1000.0)
    s_t, sd_t, sdd_t = state_at(s, sd, k, tau_t)
    s_t[grid] = s[k[grid]]
    t = t_grid[k] + tau_t
    order = np.argsort(t, kind="stable")
    q, qp, _, qd, qdd = joint_states(path, s_t, sd_t, sdd_t)
    tq = np.array([robot.inverse_dynamics(q[i], qd[i], qdd[i], problem.friction, direction=qp[i]) for i in range(len(t))])
    lim = robot.torque_limits(qd, problem.torque)
    n = robot.nq
    fig, axes = plt.subplots(int(np.ceil(n / 2)), 2, figsize=(10, 2.3 * np.ceil(n / 2)), sharex=True)
    for j, ax in enumerate(np.ravel(axes)[:n]):
        ax.plot(t[order], tq[order, j], lw=0.8, label="torque")
        ax.plot(t[order], lim[order, j], "r--", lw=0.8, label=f"limit ({problem.torque})")
        ax.plot(t[order], -lim[order, j], "r--", lw=0.8)
        ax.plot(t[grid], tq[grid, j], ".", ms=2, color="k", label="grid points")
        ax.set_ylabel(f"joint {j + 1} [N m]")
    for ax in np.ravel(axes)[n:]:
        ax.set_visible(False)                     # an odd number of joints leaves one panel empty
    for ax in np.ravel(axes)[max(0, n - 2):n]:
        ax.set_xlabel("t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    np.ravel(axes)[0].legend(fontsize=7)
    fig.suptitle(f"Joint torques of {label}")
    return _save(fig, Path(outdir) / f"torques_{_slug(label)}.png")


def learning_curves(df, store, outdir, torque):
    sel = df[(df.torque == torque) & df.solver.isin(["iql", "iavrl", "q-learning"])]
    if not len(sel):
        return None
    grids = sorted(sel.grid_m.dropna().unique())
    fig, axes = plt.subplots(1, len(grids), figsize=(4.5 * len(grids), 3.5), squeeze=False)
    drawn = False
    for ax, M in zip(axes[0], grids):
        for label, g in sel[sel.grid_m == M].groupby("variant", sort=False):
            arr = store.arrays(g.iloc[0]["key"])
            if "curve_episode" in arr and len(arr["curve_episode"]):
                # stored as change points (experiments.jobs.change_points): a step curve
                ax.step(arr["curve_episode"], arr["curve_return"], where="post", lw=0.8, label=label)
                drawn = True
        ax.set_title(f"M = {int(M)}"); ax.set_xlabel("episode"); ax.set_ylabel("return of the exploitation")
        if ax.lines:
            ax.legend(fontsize=6)
    if not drawn:
        plt.close(fig)
        return None
    fig.suptitle(f"Learning curves, torque {torque}")
    return _save(fig, Path(outdir) / f"learning_curves_{_slug(torque)}.png")


def compute_time(df, outdir):
    sel = df[df.ok & df.points.notna()]
    if sel.points.nunique() < 2:
        return None
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, g in sel.groupby("variant", sort=False):
        med = g.groupby("points").computation_time.median()
        if len(med) >= 2:
            ax.loglog(med.index, med.values, "o-", label=label)
    ax.set_xlabel("N (points)"); ax.set_ylabel("computation time [s]"); ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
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
                                    f"{pick['variant']} {pick['torque']}" + (f" M{int(pick['grid_m'])}" if pick["grid_m"] == pick["grid_m"] else "")))
    return [m for m in made if m is not None]


def _pick_torque_run(df):
    """The paper's Fig. 14 run if present (IAVRL with prior, speed-dependent, largest grid), else
    the first successful speed-dependent run, else any successful run."""
    ok = df[df.ok]
    for cond in (lambda d: (d.solver == "iavrl") & (d.torque == "speed-dependent") & d.variant.str.contains("prior=true"),
                 lambda d: (d.solver == "iavrl") & (d.torque == "speed-dependent"),
                 lambda d: d.torque == "speed-dependent", lambda d: d.solver == d.solver):
        c = ok[cond(ok)]
        if len(c):
            return c.sort_values("grid_m", na_position="first").iloc[-1]
    return None


def job_problem(job_json):
    from ..experiments.jobs import Job, problem_for
    d = json.loads(job_json)
    d["overrides"] = tuple(sorted(json.loads(d.get("overrides") or "{}").items()))
    return problem_for(Job(**d))
