"""The files of one `totp-bench run`: summary.csv (one row), trajectory.csv (one row per grid
point), trajectory_<rate>hz.csv (one row per controller sample: the file a drive is given),
summary.md, learning_curve.csv (learners), run.json (settings, seeds, versions, check,
certification rounds).

Everything is rendered in memory first, then each file is written atomically, so an interrupted
or failed run leaves complete files or none."""

import json

import numpy as np
import pandas as pd

from ..evaluation.run import SUMMARY_COLUMNS
from ..evaluation.trajectory import (controller_name, controller_table, trajectory, trajectory_columns,
                                     trajectory_table)
from ..provenance import provenance
from ..atomic import write_frame, write_text
from .markdown import fmt


def summary_markdown(row: dict, result, prov: dict) -> str:
    pr = result.problem
    lines = [f"# totp-bench run: {row['solver']} on {row['robot']} / {row['path']}", ""]
    lines += ["| field | value |", "|---|---|"]
    for key in SUMMARY_COLUMNS:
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


def write_run(outdir, result, scenario: dict | None = None):
    """Write every file of one run into outdir; returns the list of paths written."""
    from pathlib import Path
    outdir = Path(outdir)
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
            (outdir / stale).unlink()
    written = []
    for name, frame in files.items():
        write_frame(outdir / name, frame, exact_columns=("t", "s", "sd") if name.startswith("trajectory") else ())
        written.append(outdir / name)
    for name, text in texts.items():
        write_text(outdir / name, text)
        written.append(outdir / name)
    return written
