"""The files of one `totp-bench run`: summary.csv (one row), trajectory.csv (one row per grid
point), trajectory_<rate>hz.csv (one row per controller sample: the file a drive is given; both
trajectory files start with the '#' header of evaluation/trajectory.py),
summary.md, learning_curve.csv (learners), run.json (settings, seeds, versions, check,
certification rounds); with --execute the execution files (execution_files.py).

Everything is rendered in memory first, then each file is written atomically, so an interrupted
or failed run leaves complete files or none."""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import TotpError
from ..evaluation.check_setup import DEFAULT_RATE, rate_problem
from ..evaluation.checker import EXECUTABLE_TOL_PCT
from ..evaluation.run import EXECUTION_COLUMNS, SUMMARY_COLUMNS
from ..evaluation.trajectory import (UNITS, controller_name, controller_samples, controller_table, exact_columns,
                                     header_lines, joint_types, trajectory, trajectory_columns, trajectory_table)
from ..model.path_file import find_path_file
from ..provenance import provenance
from ..atomic import discard, together, write_frame, write_text
from .export import SUFFIXES, check_format, export_name, export_text
from .markdown import markdown_table

BUILT_IN_PYTHON = "(built in Python)"   # api.path_source's record of a path given as an object


def summary_markdown(row: dict, result, prov: dict) -> str:
    pr = result.problem
    lines = [f"# totp-bench run: {row['solver']} on {row['robot']} / {row['path']}", ""]
    executed = row.get("exec_plants", "") != ""
    lines.append(markdown_table(["field", "value"], [(key, row.get(key, "")) for key in SUMMARY_COLUMNS
                                                     if executed or key not in EXECUTION_COLUMNS]))
    lines += ["", "## Discretisation", "",
              f"{pr.disc.kind}, {pr.N} points"
              + (f", epsilon = {pr.disc.epsilon:.4g}, sigma = {pr.disc.sigma:.4g} (paper thresholds x {pr.disc.scale:.4g})"
                 if pr.disc.kind == "selective" else ""), ""]
    if result.check is not None:
        c = result.check
        lines += ["## Independent torque check (% of the limit at the actual joint speed)", "",
                  markdown_table(["joint", "at grid points", "between points"],
                                 [(j + 1, f"{c.grid_torque_pct[j]:.3g}", f"{c.between_torque_pct[j]:.3g}")
                                  for j in range(len(c.grid_torque_pct))])]
        lines += ["", f"{c.samples} samples ({c.rate:g} Hz, both ends of every segment). Scheme {c.scheme}: "
                  + ("the limits are imposed at each segment's start, so between points collocation has an O(Delta) "
                     "error by construction" if c.scheme == "collocation" else
                     "the limits are imposed at both ends of every segment (O(Delta^2) error between points)")
                  + "; at grid points a correct solver shows ~0.", "", c.verdict(row.get("certify_tolerance_pct") or None), ""]
    cert = result.certification
    if cert is not None:
        lines += ["## Certified refinement", "", f"tolerance {cert.tolerance_pct:g} % at {cert.rate:g} Hz, "
                  f"{'certified' if cert.certified else 'not certified'}" + (f": {cert.reason}" if cert.reason else ""), "",
                  markdown_table(["round", "points", "status", "T [s]", "worst violation [%]"],
                                 [(rd["round"], rd["points"], rd["status"], rd.get("T", ""), rd.get("max_pct", ""))
                                  for rd in cert.rounds]), ""]
    lines += ["## Settings", "", "```json", json.dumps(result.settings, indent=1, default=str), "```", "",
              "## Provenance", "",
              markdown_table(["", ""], [("date (UTC)", prov["date_utc"]), ("CPU", prov["cpu"]),
                                        *prov["versions"].items()])]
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


def recorded_path_file(result, scenario: dict | None):
    """The path file a run used, as its trajectory files record it: the scenario's path (api.solve
    records the file it resolved, or "NAME (built in Python)"), else the robot's default path."""
    given = (scenario or {}).get("path")
    if given is None:
        return result.problem.robot.default_path
    if str(given).endswith(BUILT_IN_PYTHON):
        return given
    return find_path_file(given).resolve()


def header_fields(result, scenario: dict | None, kind: str, rows: int, rate: float | None = None) -> dict:
    """The header fields of a trajectory file of this run (evaluation/trajectory.py: HEADER_KEYS);
    kind "grid" (trajectory.csv) or "samples" (a controller-rate file; `rate` its sample rate when
    it is not the check's: an export at --export-rate, whose check_rate_hz then names the rate the
    check ran at)."""
    row, sol, pr, cert = result.row, result.solution, result.problem, result.certification
    fields = {"kind": kind, "robot": pr.robot.name, "robot_folder": pr.robot.folder, "path": pr.path.name,
              "path_file": recorded_path_file(result, scenario), "torque": pr.torque, "friction": pr.friction,
              "scheme": pr.scheme, "discretisation": pr.disc.kind, "points": pr.N,
              "initial_points": row.get("initial_points", pr.N), "solver": row["solver"], "status": sol.status}
    check_rate = result.check.rate if result.check is not None else None
    if kind == "samples" and rate is not None and rate != check_rate:
        fields["rate_hz"] = f"{rate:g}"
        fields["check_rate_hz"] = f"{check_rate:g}" if check_rate is not None else "no check"
    elif check_rate is not None:
        fields["rate_hz"] = f"{check_rate:g}"
    if check_rate is not None:
        fields["tolerance_pct"] = f"{cert.tolerance_pct if cert else EXECUTABLE_TOL_PCT:g}"
    fields["certified"] = ("yes" if cert.certified else "no") if cert else "not asked"
    fields.update(rows=rows, joints=", ".join(pr.robot.joint_names), joint_types=", ".join(joint_types(pr.robot)),
                  units=UNITS, version=f"totp-bench {__version__}")
    return {k: v for k, v in fields.items() if v is not None}


def trajectory_header(result, scenario: dict | None, kind: str, rows: int, rate: float | None = None):
    """The '#' lines of a trajectory file (header_fields as evaluation.trajectory.header_lines)."""
    return header_lines(header_fields(result, scenario, kind, rows, rate))


def check_run_folder(folder, overwrite=False):
    """Refuse a folder that holds a run already (its run.json) unless overwrite: a run never
    replaces another silently."""
    folder = Path(folder)
    if (folder / "run.json").exists() and not overwrite:
        raise TotpError(f"{folder}: holds a run already (run.json); write to another folder (--out), or replace it "
                        "(--overwrite; overwrite=True)")


def new_run_folder(base) -> Path:
    """`base` if it holds no run, else base-2, base-3, ...: the first free one (run's default out)."""
    base = Path(base)
    folder, k = base, 1
    while (folder / "run.json").exists():
        k += 1
        folder = base.with_name(f"{base.name}-{k}")
    return folder


def execution_info(result, outdir=None) -> dict:
    """execution.json's "source" for the execution of a run (run --execute)."""
    pr, row, cert = result.problem, result.row, result.certification
    name = controller_name(result.check.rate) if result.check is not None else ""
    return {"file": str(outdir / name) if outdir is not None and name else name, "made_by": row["solver"],
            "status": result.solution.status, "robot": pr.robot.name, "path": pr.path.name, "torque": pr.torque,
            "friction": pr.friction, "scheme": pr.scheme,
            "certified": ("yes" if cert.certified else "no") if cert else "not asked",
            "reference": f"{name} as written (run --execute)"}


def write_run(outdir, result, scenario: dict | None = None, execution=None, export_format="csv", export_rate=None):
    """Write every file of one run into outdir, all or nothing (atomic.together: a full disk leaves
    the folder as it was, and says so); with `execution` (execution.on_plants.ExecutionSet, run
    --execute) its files too (execution_files.py), else an earlier execution's files are removed.
    The controller-rate file trajectory_<rate>hz.csv at the check's rate is always written (the
    file the check passed, which `check` and `execute` read); with export_format json or ros-yaml,
    or an export_rate other than the check's, the export too (export.py: trajectory_<rate>hz.csv,
    .json or .yaml at export_rate, default the check's rate). Returns the list of paths written."""
    from .execution_files import discard_execution_files, write_execution_files
    outdir = Path(outdir)
    check_format(export_format)
    bad = rate_problem(export_rate, "export rate (--export-rate)") if export_rate is not None else ""
    if bad:
        raise TotpError(bad)
    with together(outdir):
        written = _write_run(outdir, result, scenario, export_format, export_rate)
        if execution is None:
            discard_execution_files(outdir)
        else:
            written += write_execution_files(outdir, execution, execution_info(result, outdir),
                                             result.problem.path, result.problem.robot)
        return written


def _export(result, export_format, export_rate):
    """(name, samples, rate) of the export asked for, or None (the check's own file is enough, or
    there is no trajectory). Its rate: export_rate, else the check's, else (a run without a check
    asked for json or yaml) DEFAULT_RATE."""
    check_rate = result.check.rate if result.check is not None else None
    rate = export_rate if export_rate is not None else check_rate
    if rate is None and export_format != "csv":
        rate = DEFAULT_RATE
    if not result.solution.ok or rate is None or (export_format == "csv" and rate == check_rate):
        return None
    if rate == check_rate:
        samples = controller_samples(result.check.controller)
    else:
        from ..evaluation.timed import TimedTrajectory
        sol = result.solution
        samples = TimedTrajectory.of_problem(result.problem, sol.s, sol.sd, name=sol.solver).sample(rate)
    return export_name(rate, export_format), samples, rate


def _write_run(outdir, result, scenario, export_format="csv", export_rate=None):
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
    export = _export(result, export_format, export_rate)
    if export is not None and export_format == "csv":
        files[export[0]] = pd.DataFrame(trajectory_table(export[1]), columns=trajectory_columns(pr.n))
    elif export is not None:
        fields = header_fields(result, scenario, "samples", len(export[1].t), export[2])
        texts[export[0]] = export_text(export[1], pr.robot.joint_names, fields, export_format)
    stale_files = ["trajectory.csv", "learning_curve.csv"] + [p.name for suffix in set(SUFFIXES.values())
                                                               for p in outdir.glob(f"trajectory_*hz{suffix}")]
    for stale in stale_files:  # no leftovers of an earlier run in outdir
        if stale not in files and stale not in texts and (outdir / stale).exists():
            discard(outdir / stale)
    written = []
    for name, frame in files.items():
        traj = name.startswith("trajectory")
        kind = "grid" if name == "trajectory.csv" else "samples"
        rate = export[2] if export is not None and name == export[0] else None
        head = trajectory_header(result, scenario, kind, len(frame), rate) if traj else ()
        write_frame(outdir / name, frame, exact_columns=exact_columns(pr.n, kind) if traj else (), comments=head)
        written.append(outdir / name)
    for name, text in texts.items():
        write_text(outdir / name, text)
        written.append(outdir / name)
    return written
