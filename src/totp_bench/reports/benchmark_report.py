"""The report of `totp-bench benchmark SET` (report.md), in qpbenchmark's layout: a header table,
description, solvers and versions, settings, CPU, known limitations, then the results by
settings and by metric, the per-instance table and the performance profiles."""

import json

import numpy as np
import pandas as pd

from ..experiments import scoring
from ..experiments.benchmark import REFERENCE_SOLVER, settings_profiles
from .markdown import fmt, markdown_table

# the library each solver's numbers come from (its version is in the Solvers table)
BACKENDS = {"toppra": "toppra", "socp": "clarabel", "scp": "clarabel", "casadi": "casadi",
            "reachability": "numba", "grid-dp": "numba", "nigm": "numba", "ni-like": "numba",
            "iql": "numba", "iavrl": "numba", "iavrl-plus": "numba", "q-learning": "numba"}
LIMITATIONS = (
    "Times are measured on a shared 2-core machine (one run per core with --jobs 2): within a factor of "
    "about 1.3 between repeats. The time limit stops a run; a stopped run is a failure.",
    "The grid solvers (ni-like aside) solve the problem restricted to M speed levels: their gap includes the "
    "grid's own floor, so they are never `correct` at the default tolerance; grid-dp's gap is that floor.",
    "`correct` needs a reference T: reachability's certified optimum where its certificate holds, else the best "
    "T any solver reached, marked not proven in the per-instance table.",
    "An infeasible verdict is `correct` only where the solver names an s (`s = ...` in its reason) within "
    f"{scoring.S_TOL} of the expected one; a right verdict without an s counts as a success, not as correct.",
    "qpbenchmark's `correct` (an honest return code) is not ours: ours is the issue's, a run within a tolerance of "
    "the reference.",
)


def _formatted(spec: str):
    """A cell renderer: the number at the format spec, blank for None or NaN."""
    return lambda v: "" if v is None or pd.isna(v) else format(v, spec)


_pct, _factor, _sci = _formatted(".0f"), _formatted(".1f"), _formatted(".2e")


def _prov(meta) -> dict:
    """sweep.json's provenance (commit, CPU, platform, versions), {} where absent."""
    return (meta or {}).get("provenance") or {}


def _versions(meta) -> dict:
    return _prov(meta).get("versions") or {}


def header(test_set, meta, plan) -> str:
    prov = _prov(meta)
    rows = [["Number of instances", len(test_set)], ["Solvers", len(plan.solvers)],
            ["Settings", ", ".join(plan.settings)], ["Time limit", f"{meta.get('time_limit', test_set.time_limit):g} s"],
            ["totp-bench version", _versions(meta).get("totp-bench", "")], ["Commit", prov.get("commit", "")],
            ["Date (UTC)", meta.get("end_utc") or prov.get("date_utc", "")], ["CPU", "[" + (prov.get("cpu") or "") + "](#cpu-info)"]]
    return markdown_table(["", ""], rows)


def solvers_section(plan, meta) -> str:
    v = _versions(meta)
    rows = []
    for name in plan.solvers:
        lib = BACKENDS.get(name, "")
        rows.append([name, lib, v.get(lib, "") if lib else "", v.get("totp-bench", "")])
    return markdown_table(["solver", "backend", "backend version", "totp-bench"], rows)


def settings_section(plan, time_limit) -> str:
    profiles = settings_profiles()
    keys = sorted({(s, k) for st in plan.settings for s, kv in profiles[st].items() if s in plan.solvers for k in kv})
    over = {s: kv for s, kv in plan.overrides if kv}
    lines = [f"Every run has the time limit {time_limit:g} s. Success: a trajectory whose check finds no violation "
             f"above {scoring.GRID_TOL_PCT:g} % of a limit at its grid points. Correct: |T / reference - 1| at most "
             f"{scoring.CORRECT_RTOL:g}. Executable: "
             + (f"certified at {plan.rate:g} Hz within {plan.certify:g} % (--certify)." if plan.certify is not None
                else f"the check at {plan.rate:g} Hz within 0.5 % (no --certify: one solve, no refinement)."),
             "", "Solver settings each settings sets (qpbenchmark's four, benchmark_settings.toml; `-`: the "
             "solver's default):", ""]
    rows = [[f"{s}.{k}"] + [fmt(profiles[st].get(s, {}).get(k, "-")) if k in profiles[st].get(s, {}) else "-"
                           for st in plan.settings] for s, k in keys]
    lines.append(markdown_table(["setting", *plan.settings], rows) if rows else
                 "(none: every solver runs at its defaults)")
    if over:
        lines += ["", "Given with --set, over every settings: "
                  + "; ".join(f"{s}: {json.dumps(dict(kv))}" for s, kv in over.items())]
    return "\n".join(lines)


def by_settings(summary: pd.DataFrame, settings: str, executed: bool) -> str:
    g = summary[summary["settings"] == settings]
    head = ["solver", "success (%)", "correct (%)", "executable (%)", "time (shm, x best)", "time (shm, s)",
            "gap (shm)"] + (["path error (shm, mm)"] if executed else [])
    rows = [[r.solver, _pct(r.success_pct), _pct(r.correct_pct), _pct(r.executable_pct), _factor(r.time_slowdown),
             fmt(r.time_shgeom_s), _sci(r.gap_shgeom)] + ([fmt(r.path_error_shgeom_mm)] if executed else [])
            for r in g.itertuples()]
    return markdown_table(head, rows)


def by_metric(summary: pd.DataFrame, column: str, render) -> str:
    settings = list(dict.fromkeys(summary["settings"]))
    cells = {(r.solver, r.settings): getattr(r, column) for r in summary.itertuples()}
    rows = [[solver] + [render(cells[(solver, st)]) if (solver, st) in cells else "" for st in settings]
            for solver in dict.fromkeys(summary["solver"])]
    return markdown_table(["solver", *settings], rows)


def _cell(r) -> str:
    if r.status == "missing":
        return "(not run)"
    if r.expect == "infeasible":
        s = "" if np.isnan(r.s_reported) else f" s={r.s_reported:.4f}"
        return f"{r.status}{s}" + (" ✓" if r.correct else "")
    if not r.success:
        if r.status not in scoring.TRAJECTORY:
            return r.status
        over = np.isfinite(r.time) and r.time > r.score_time   # scored at the time limit: it ran longer
        return f"{r.status} ({'over the time limit' if over else 'check fails'})"
    mark = " ✓" if r.correct else ""
    return f"{r.T:.6g}{mark}"


def instance_table(scored: pd.DataFrame, refs: pd.DataFrame, settings: str, instances) -> str:
    g = scored[scored["settings"] == settings]
    solvers = list(dict.fromkeys(g["solver"]))
    cells = {(r.instance, r.solver): _cell(r) for r in g.itertuples()}
    rows = []
    for inst in instances:
        ref = refs.loc[inst.name]
        if inst.expect == "infeasible":
            rt = f"infeasible at s = {inst.infeasible_at:g}"
            if ref["reference_status"] in scoring.TRAJECTORY:   # the reference solver found a trajectory
                rt += f" (but {REFERENCE_SOLVER} is {ref['reference_status']}: the expectation is contradicted)"
        elif np.isfinite(ref["reference_T"]):
            rt = f"{ref['reference_T']:.6g}" + ("" if ref["proven"] else " (not proven)")
        else:
            rt = "none"
        rows.append([inst.name, rt] + [cells.get((inst.name, s), "") for s in solvers])
    return markdown_table(["instance", "reference T [s]", *solvers], rows)


def benchmark_report(test_set, plan, scored, refs, summary, meta, figures=()) -> str:
    time_limit = float(meta.get("time_limit", test_set.time_limit))
    executed = bool(plan.execute)
    settings = list(plan.settings)
    proven = int(refs["proven"].sum())
    solvable = sum(i.expect != "infeasible" for i in test_set.instances)
    lines = [f"# totp-bench benchmark: test set `{test_set.name}`", "", header(test_set, meta, plan), "",
             "## Description", "", test_set.description, "",
             f"{len(test_set)} instances ({solvable} solvable, {len(test_set) - solvable} expected infeasible), from "
             f"`{test_set.source}`. Reference T: {REFERENCE_SOLVER}'s certified optimum on {proven} of them"
             f" (the others: the best T of any solver, not proven). Scoring as qpbenchmark, in "
             "docs/benchmark.md; the command line of this run is in sweep.json.", "",
             "## Solvers", "", solvers_section(plan, meta), "",
             "## Settings", "", settings_section(plan, time_limit), "",
             "## CPU info", "", f"{_prov(meta).get('cpu') or ''}; {_prov(meta).get('platform') or ''}; "
             f"executor {meta.get('executor', '')}", "",
             "## Known limitations", ""] + [f"- {x}" for x in LIMITATIONS] + ["",
             "## Results by settings", "",
             "Solvers are compared over the whole test set by shifted geometric mean (shm): time as the "
             f"slowdown against the best solver (1.0 is the best; shift {scoring.TIME_SHIFT:g} s, a failure counts "
             f"as the time limit), gap T / reference - 1 as an absolute figure (shift {scoring.GAP_SHIFT:g}, a "
             f"failure counts as {scoring.FAIL_GAP:g} or the instance's worst successful gap, whichever is larger). "
             "Rates over all instances; executable over the solvable ones.",
             ""]
    for st in settings:
        lines += [f"### {st.capitalize()} settings", "", by_settings(summary, st, executed), ""]
    lines += ["## Results by metric", "", "### Success rate", "", "Percentage of instances each solver solves "
              "(a trajectory the check passes at its grid points, or the expected infeasible verdict):", "",
              by_metric(summary, "success_pct", _pct), "", "### Correct rate", "",
              f"Percentage of instances solved within {scoring.CORRECT_RTOL:g} of the reference T (or infeasible at "
              "the right s):", "", by_metric(summary, "correct_pct", _pct), "", "### Executable rate", "",
              by_metric(summary, "executable_pct", _pct), "", "### Computation time", "",
              "Shifted geometric mean of the computation time, as a slowdown against the best solver:", "",
              by_metric(summary, "time_slowdown", _factor), "", "### Gap", "",
              "Shifted geometric mean of T / reference - 1:", "", by_metric(summary, "gap_shgeom", _sci), ""]
    if executed:
        lines += ["### Path error", "", f"Shifted geometric mean (shift {scoring.PATH_ERROR_SHIFT:g} mm) of the "
                  "largest path error of the closed-loop execution [mm], over the successful runs:", "",
                  by_metric(summary, "path_error_shgeom_mm", fmt), ""]
    if figures:
        lines += ["### Performance profiles", "", "Dolan & More: the share of instances on which a solver is "
                  "within a factor tau of the best solver of that instance (a failure never is). Gap profile: "
                  f"of T / reference - 1 + {scoring.GAP_SHIFT:g}.", ""]
        lines += [f"![{p.stem}]({p.name})" for p in figures] + [""]
    lines += ["## Per-instance results", ""]
    for st in settings:
        lines += [f"### {st.capitalize()} settings", "",
                  "T [s] of each run; ✓ correct; a status where the run returned no trajectory that passes the "
                  "check.", "", instance_table(scored, refs, st, test_set.instances), ""]
    missing = int((scored["status"] == "missing").sum())
    if missing:
        lines += [f"**{missing} run(s) have no result yet** (interrupted): the same command runs them.", ""]
    return "\n".join(lines)
