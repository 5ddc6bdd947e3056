"""The files of a closed-loop execution (`totp-bench execute`, `run --execute`; docs/execution.md,
"From the command line"), written into one folder all or nothing (atomic.together):

- execution.csv: the nominal plant's time series (execution.Execution.dataframe: t, q, qd,
  tau_cmd, tau_applied, path_error_mm, saturated_j), after a '#' header naming the plant, robot,
  path and settings; execution_<slug>.csv: the same for each plant of the model set;
- execution.json: the settings, the reference, every plant with its metrics (or why it failed),
  the worst plant, the summary columns, the versions;
- execution.png: the path error [mm] along s per plant; the nominal plant's saturated stretches
  (a drive clipped on some sub-step of the period) shaded, and every plant's in a strip below;
- execution_path.png, for a planar path (the reference stadium): the executed tool paths over the
  planned one in the path's plane, the deviation from the path magnified by the factor in the title.

Execution files of an earlier execution in the folder that this one does not write (a plant no
longer in the set, a figure of a path that is not planar) are removed with the same commit."""

import io
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import __version__  # noqa: E402
from ..atomic import atomic_open, discard, together, write_frame, write_text  # noqa: E402
from ..provenance import provenance  # noqa: E402

PLANAR_TOL = 1e-7        # [m] the planned tool path within this of its best-fit plane counts as planar
SHOWN_DEVIATION = 0.1    # the magnified worst deviation is at most this share of the path's extent
PLANE_SAMPLES = 2001     # planned tool points (planarity, the planned curve)
COLORS = ("#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#882255", "#999933")
SERIES_UNITS = ("t s; revolute joints: q rad, qd rad/s, tau_cmd and tau_applied N m (prismatic: m, m/s, N); "
                "path_error_mm mm; saturated_j 1 if the drive clipped on some sub-step of the period")


def stale_names(outdir) -> list:
    """The execution files in outdir (any earlier execution's)."""
    outdir = Path(outdir)
    names = [p.name for p in outdir.glob("execution_*.csv")]
    return names + [n for n in ("execution.csv", "execution.json", "execution.png", "execution_path.png")
                    if (outdir / n).exists()]


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return _jsonable(x.item())
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    return x


def series_header(exset, run, info: dict) -> list:
    st = exset.settings
    return ["totp-bench execution", f"plant: {run.name} ({run.summary})",
            f"robot: {info.get('robot', '')}", f"path: {info.get('path', '')}",
            f"reference: {info.get('reference', '')}",
            f"settings: mode {st.mode}, bandwidth {st.bandwidth:g} Hz, damping {st.damping:g}, setpoints "
            f"{st.setpoints}, {st.substeps} substeps, torque_rate {st.torque_rate}, rate {exset.reference.rate:g} Hz",
            f"units: {SERIES_UNITS}", f"version: totp-bench {__version__}"]


def execution_document(exset, info: dict) -> dict:
    """execution.json: what was executed (info: the source, robot, path), the set, provenance."""
    prov = provenance()
    return _jsonable({"source": info, **exset.as_dict(), "versions": prov["versions"],
                      "provenance": {k: v for k, v in prov.items() if k != "versions"}})


# --- figures ------------------------------------------------------------------------------------
def _stretches(s, flags):
    """(start, width) in s of the runs of True in flags; a tick's stretch runs to the next tick's s."""
    s = np.asarray(s, float)
    nxt = np.r_[s[1:], s[-1]] if s.size else s
    out, i, n = [], 0, len(flags)
    while i < n:
        if flags[i]:
            j = i
            while j + 1 < n and flags[j + 1]:
                j += 1
            out.append((float(s[i]), float(max(nxt[j] - s[i], 0.0))))
            i = j + 1
        else:
            i += 1
    return out


def _png(fig) -> bytes:
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    return buf.getvalue()


def error_figure(exset, title: str) -> bytes:
    """execution.png (module docstring)."""
    done = exset.executed
    fig, (ax, strip) = plt.subplots(2, 1, figsize=(9, 4.6 + 0.25 * len(done)), sharex=True,
                                    gridspec_kw={"height_ratios": [4, 0.6 + 0.3 * len(done)]})
    for i, run in enumerate(done):
        rec, ex = run.execution.record, run.execution
        mo = rec.motion
        s, err = rec.s_ref[mo], ex.path_error_mm[mo]
        color = COLORS[i % len(COLORS)]
        ax.plot(s, err, color=color, lw=1.4 if i == 0 else 1.0,
                label=f"{run.name}: max {run.metrics['path_error_max_mm']:.3g} mm, RMS "
                      f"{run.metrics['path_error_rms_mm']:.3g} mm")
        sat = rec.saturated[mo].any(axis=1)
        spans = _stretches(s, sat)
        if i == 0:
            for k, (a, w) in enumerate(spans):
                ax.axvspan(a, a + w, color="0.85", lw=0, zorder=0,
                           label="nominal: a drive clipped" if k == 0 else None)
        strip.broken_barh(spans, (len(done) - 1 - i - 0.35, 0.7), facecolors=color)
    ax.set_ylabel("path error [mm]")
    ax.set_title(title, fontsize=10)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    strip.set_yticks(range(len(done)))
    strip.set_yticklabels([r.name for r in reversed(done)], fontsize=8)
    strip.set_ylim(-0.6, len(done) - 0.4)
    strip.set_xlim(0, 1)
    strip.set_xlabel("s (the reference's path position at the tick)")
    strip.set_title("saturated: a drive clipped on some sub-step of the period", fontsize=8)
    return _png(fig)


def path_points(path, robot, s):
    """The planned tool points at s (the geometry's, or FK of q(s) for a joint-space path)."""
    from ..execution.path_error import tool_poses
    s = np.clip(np.asarray(s, float), 0.0, 1.0)
    geometry = getattr(path, "geometry", None)
    if geometry is not None:
        return np.asarray(geometry.evaluate(s)[0], float)
    return tool_poses(robot, path.evaluate(s)[0])[0]


def plane_of(points):
    """(centre, 2 x 3 in-plane axes) of points within PLANAR_TOL of a plane, else None."""
    c = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - c, full_matrices=False)
    off = np.abs((points - c) @ vt[2]).max()
    return (c, vt[:2]) if off <= PLANAR_TOL and sv[1] > 0 else None


def magnification(extent_m: float, worst_m: float) -> float:
    """A round factor (1, 2, 5 x 10^k, at least 1) that shows the worst deviation as about
    SHOWN_DEVIATION of the path's extent."""
    if worst_m <= 0 or extent_m <= 0:
        return 1.0
    want = SHOWN_DEVIATION * extent_m / worst_m
    if want <= 1:
        return 1.0
    k = 10 ** math.floor(math.log10(want))
    return float(max(m * k for m in (1, 2, 5) if m * k <= want))


def path_figure(exset, path, robot, title: str):
    """execution_path.png (module docstring) as PNG bytes, or None when the path is not planar."""
    planned = path_points(path, robot, np.linspace(0.0, 1.0, PLANE_SAMPLES))
    plane = plane_of(planned)
    done = exset.executed
    if plane is None or not done:
        return None
    c, axes = plane
    extent = float(np.ptp(planned @ axes.T, axis=0).max())
    worst = max(float(np.max(r.execution.path_error_mm)) for r in done) * 1e-3
    k = magnification(extent, worst)
    fig, ax = plt.subplots(figsize=(7, 6))
    xy = (planned - c) @ axes.T * 1e3
    ax.plot(xy[:, 0], xy[:, 1], color="0.5", lw=3.0, alpha=0.5, label="planned")
    for i, run in enumerate(done):
        ex = run.execution
        near = path_points(path, robot, ex.path_s)
        shown = near + k * (ex.tool - near)
        pxy = (shown - c) @ axes.T * 1e3
        ax.plot(pxy[:, 0], pxy[:, 1], color=COLORS[i % len(COLORS)], lw=1.2 if i == 0 else 0.9,
                label=f"{run.name} (max {run.metrics['path_error_max_mm']:.3g} mm)")
    ax.plot(*xy[0], "o", color="k", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("in the path's plane [mm]")
    ax.set_ylabel("in the path's plane [mm]")
    ax.set_title(f"{title}\nexecuted tool path, deviation from the path magnified x {k:g}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _png(fig)


def figure_title(exset, info: dict) -> str:
    st = exset.settings
    return (f"{info.get('robot', '')} / {info.get('path', '')}: {st.mode}, {st.bandwidth:g} Hz loop, {st.setpoints}, "
            f"{exset.reference.rate:g} Hz")


# --- writing ------------------------------------------------------------------------------------
def write_execution_files(outdir, exset, info: dict, path, robot) -> list:
    """Every file of the execution into outdir, all or nothing (within an enclosing together(),
    part of it); `info` describes the source (execution.json's "source"); returns the paths."""
    outdir = Path(outdir)
    with together(outdir):
        return _write(outdir, exset, info, path, robot)


def _write(outdir, exset, info, path, robot):
    title = figure_title(exset, info)
    written = []
    for run in exset.executed:
        write_frame(outdir / run.file_name, run.execution.dataframe(), exact_columns=("t",),
                    comments=series_header(exset, run, info))
        written.append(outdir / run.file_name)
    write_text(outdir / "execution.json", json.dumps(execution_document(exset, info), indent=1, default=str) + "\n")
    written.append(outdir / "execution.json")
    figures = {"execution.png": error_figure(exset, title) if exset.executed else None,
               "execution_path.png": path_figure(exset, path, robot, title)}
    for name, png in figures.items():
        if png is None:
            continue
        with atomic_open(outdir / name, "wb") as fh:
            fh.write(png)
        written.append(outdir / name)
    names = {p.name for p in written}
    for stale in stale_names(outdir):
        if stale not in names:
            discard(outdir / stale)
    return written


def discard_execution_files(outdir):
    """Remove an earlier execution's files (a run without --execute in that folder; within
    together(), with its commit)."""
    for name in stale_names(outdir):
        discard(Path(outdir) / name)
