"""The files of one `totp-bench run`: summary.csv (one row), trajectory.csv (one row per grid
point), trajectory_<rate>hz.csv (one row per controller sample: the file a drive is given; both
trajectory files start with the '#' header of evaluation/trajectory.py),
summary.md, learning_curve.csv (learners), run.json (settings, seeds, versions, check,
certification rounds); with --execute the execution files (execution_files.py).

Everything is rendered in memory first, then each file is written atomically, so an interrupted
or failed run leaves complete files or none."""

import json

import numpy as np
import pandas as pd

from .. import __version__
from ..evaluation.checker import EXECUTABLE_TOL_PCT
from ..evaluation.run import EXECUTION_COLUMNS, SUMMARY_COLUMNS
from ..evaluation.trajectory import (EXACT_COLUMNS, UNITS, controller_name, controller_table, header_lines, joint_types,
                                     trajectory, trajectory_columns, trajectory_table)
from ..model.path_file import find_path_file
from ..provenance import provenance
from ..atomic import discard, together, write_frame, write_text
from .markdown import fmt


def summary_markdown(row: dict, result, prov: dict) -> str:
    pr = result.problem
    lines = [f"# totp-bench run: {row['solver']} on {row['robot']} / {row['path']}", ""]
    lines += ["| field | value |", "|---|---|"]
    executed = row.get("exec_plants", "") != ""
    for key in SUMMARY_COLUMNS:
        if key in EXECUTION_COLUMNS and not executed:
            continue
        lines.append(f"| {key} | {fmt(row.get(key, ''))} |")
    lines += ["", "## Discretisation", "",
              f"{pr.disc.kind}, {pr.N} points"
              + (f", epsilon = {pr.disc.epsilon:.4g}, sigma = {pr.disc.sigma:.4g} (paper thresholds x {pr.disc.scale:.4g})"
                 if pr.disc.kind == "selective" else ""), ""]
    if result.check is not None:
        c = result.check
        lines += ["## Independent torque check (% of the limit at the actual joint speed)", "",
                  "| joint | at grid points | between points |", "|---|---|---|"]
        for j in range(len(c.grid_torque_pct)):
            lines.append(f"| {j + 1} | {c.grid_torque_pct[j]:.3g} | {c.between_torque_pct[j]:.3g} |")
        lines += ["", f"{c.samples} samples ({c.rate:g} Hz, both ends of every segment). Scheme {c.scheme}: "
                  + ("the limits are imposed at each segment's start, so between points collocation has an O(Delta) "
                     "error by construction" if c.scheme == "collocation" else
                     "the limits are imposed at both ends of every segment (O(Delta^2) error between points)")
                  + "; at grid points a correct solver shows ~0.", "", c.verdict(row.get("certify_tolerance_pct") or None), ""]
    cert = result.certification
    if cert is not None:
        lines += ["## Certified refinement", "", f"tolerance {cert.tolerance_pct:g} % at {cert.rate:g} Hz, "
                  f"{'certified' if cert.certified else 'not certified'}" + (f": {cert.reason}" if cert.reason else ""), "",
                  "| round | points | status | T [s] | worst violation [%] |", "|---|---|---|---|---|"]
        for rd in cert.rounds:
            lines.append(f"| {rd['round']} | {rd['points']} | {rd['status']} | {fmt(rd.get('T', ''))} | "
                         f"{fmt(rd.get('max_pct', ''))} |")
        lines.append("")
    lines += ["## Settings", "", "```json", json.dumps(result.settings, indent=1, default=str), "```", "",
              "## Provenance", "", "| | |", "|---|---|",
              f"| date (UTC) | {prov['date_utc']} |", f"| CPU | {prov['cpu']} |"]
    lines += [f"| {k} | {v} |" for k, v in prov["versions"].items()]
    return "\n".join(lines) + "\n"


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist() if x.size <= 10000 else f"<array {x.shape}>"
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def trajectory_header(result, scenario: dict | None, kind: str, rows: int):
    """The header lines of a trajectory file of this run (evaluation/trajectory.py: HEADER_KEYS);
    kind "grid" (trajectory.csv) or "samples" (trajectory_<rate>hz.csv)."""
    row, sol, pr, cert = result.row, result.solution, result.problem, result.certification
    given = (scenario or {}).get("path")
    path_file = find_path_file(given).resolve() if given is not None else pr.robot.default_path
    fields = {"kind": kind, "robot": pr.robot.name, "robot_folder": pr.robot.folder, "path": pr.path.name,
              "path_file": path_file, "torque": pr.torque, "friction": pr.friction, "scheme": pr.scheme,
              "discretisation": pr.disc.kind, "points": pr.N, "initial_points": row.get("initial_points", pr.N),
              "solver": row["solver"], "status": sol.status}
    if result.check is not None:
        fields["rate_hz"] = f"{result.check.rate:g}"
        fields["tolerance_pct"] = f"{cert.tolerance_pct if cert else EXECUTABLE_TOL_PCT:g}"
    fields["certified"] = ("yes" if cert.certified else "no") if cert else "not asked"
    fields.update(rows=rows, joints=", ".join(pr.robot.joint_names), joint_types=", ".join(joint_types(pr.robot)),
                  units=UNITS, version=f"totp-bench {__version__}")
    return header_lines({k: v for k, v in fields.items() if v is not None})


def execution_info(result, outdir=None) -> dict:
    """execution.json's "source" for the execution of a run (run --execute)."""
    pr, row, cert = result.problem, result.row, result.certification
    name = controller_name(result.check.rate) if result.check is not None else ""
    return {"file": str(outdir / name) if outdir is not None and name else name, "made_by": row["solver"],
            "status": result.solution.status, "robot": pr.robot.name, "path": pr.path.name, "torque": pr.torque,
            "friction": pr.friction, "scheme": pr.scheme,
            "certified": ("yes" if cert.certified else "no") if cert else "not asked",
            "reference": f"{name} as written (run --execute)"}


def write_run(outdir, result, scenario: dict | None = None, execution=None):
    """Write every file of one run into outdir, all or nothing (atomic.together: a full disk leaves
    the folder as it was, and says so); with `execution` (execution.on_plants.ExecutionSet, run
    --execute) its files too (execution_files.py), else an earlier execution's files are removed.
    Returns the list of paths written."""
    from pathlib import Path
    from .execution_files import discard_execution_files, write_execution_files
    outdir = Path(outdir)
    with together(outdir):
        written = _write_run(outdir, result, scenario)
        if execution is None:
            discard_execution_files(outdir)
        else:
            written += write_execution_files(outdir, execution, execution_info(result, outdir),
                                             result.problem.path, result.problem.robot)
        return written


def _write_run(outdir, result, scenario):
    row, sol, pr = result.row, result.solution, result.problem
    prov = provenance()
    files = {}
    files["summary.csv"] = pd.DataFrame([row], columns=SUMMARY_COLUMNS)
    if sol.ok:
        tr = trajectory(pr, sol.s, sol.sd)
        files["trajectory.csv"] = pd.DataFrame(trajectory_table(tr), columns=trajectory_columns(pr.n))
    ctrl = result.check.controller if (sol.ok and result.check is not None) else None
    if ctrl is not None:
        files[controller_name(result.check.rate)] = pd.DataFrame(controller_table(ctrl), columns=trajectory_columns(pr.n))
    curve = sol.extras.get("learning_curve")
    if curve is not None:
        ep, ret = curve
        files["learning_curve.csv"] = pd.DataFrame({"episode": np.asarray(ep), "return": np.asarray(ret)})
    meta = {"summary": row, "scenario": scenario or pr.describe(), "settings": result.settings,
            "check": result.check.as_dict() if result.check else None,
            "discretisation": {"kind": pr.disc.kind, "points": pr.N, "epsilon": pr.disc.epsilon,
                               "sigma": pr.disc.sigma, "scale": pr.disc.scale, **pr.disc.info},
            "extras": {k: v for k, v in sol.extras.items() if k != "learning_curve"},
            "provenance": prov}
    texts = {"summary.md": summary_markdown(row, result, prov),
             "run.json": json.dumps(_jsonable(meta), indent=1, default=str) + "\n"}
    stale_files = ["trajectory.csv", "learning_curve.csv"] + [p.name for p in outdir.glob("trajectory_*hz.csv")]
    for stale in stale_files:  # no leftovers of an earlier run in outdir
        if stale not in files and (outdir / stale).exists():
            discard(outdir / stale)
    written = []
    for name, frame in files.items():
        traj = name.startswith("trajectory")
        head = trajectory_header(result, scenario, "grid" if name == "trajectory.csv" else "samples", len(frame)) \
            if traj else ()
        write_frame(outdir / name, frame, exact_columns=EXACT_COLUMNS if traj else (), comments=head)
        written.append(outdir / name)
    for name, text in texts.items():
        write_text(outdir / name, text)
        written.append(outdir / name)
    return written
