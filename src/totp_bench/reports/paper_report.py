"""The paper's Tables 1-4 from our runs, printed beside the published numbers.

Ours are means over the repeats (seeds); "converged" is the fraction of runs that converged.
Returns are not comparable in absolute value (a different robot model), percentages are.
Tables 1 and 3 add, for the learners (IQL, IAVRL), ours/paper ratios of the first successful
episode, the convergence episode and the computation time: the "ours" cell over the "paper" cell.
The tables list the grids of the runs: a grid other than the paper's (527 selective points x
500/1000/1500/2000 levels, e.g. `reproduce --points 40 --levels 60`) keeps its rows of ours with
"-" for the paper's columns and the ratios."""

import numpy as np
import pandas as pd

from ..experiments.paper import published
from ..problem.scenario import PAPER_POINTS
from .findings import findings
from .markdown import header, table
from .report import limitations
from .tables import cell_mean, prepare, scenario_tables, with_prior

COLS = ["first_success_episode", "convergence_episode", "computation_time", "return", "execution_time"]
LEARNERS = ("iql", "iavrl")
NA = "-"    # no figure on one side: the paper's grid was not run, or the paper gives none
# Table 1/3 columns: (key, label, with an ours/paper ratio column)
MAIN_COLS = (("first_success_episode", "first success", True), ("convergence_episode", "convergence ep.", True),
             ("computation_time", "comp. time [s]", True), ("return", "return", False),
             ("execution_time", "exec. time [s]", False))


def ratio_label(label: str) -> str:
    """'comp. time [s]' -> 'comp. time ours/paper' (a ratio has no unit)."""
    return label.split(" [")[0] + " ours/paper"


def ratio(ours, paper) -> str:
    """ours / paper to 3 significant digits (0.00412, 1.13, 11.7), "-" where either side is missing."""
    a = pd.to_numeric(pd.Series([ours, paper]), errors="coerce").to_numpy(dtype=float)
    if not np.isfinite(a).all() or a[1] == 0:
        return NA
    return f"{a[0] / a[1]:.3g}"


def _ours(df, solver, M=None, prior=None, points=None):
    sel = df[df.solver == solver]
    if points is not None:
        sel = sel[sel.points == points]
    if M is not None and solver != "ni-like":
        sel = sel[sel.grid_m == M]
    if prior is not None:
        sel = with_prior(sel, prior)
    ok = sel[sel.ok]
    out = {c: cell_mean(sel, c) for c in COLS}   # tables.cell_mean: the population rule of every table
    bad = sel[~sel.ok]
    out["computation_time_failed"] = bad.computation_time.mean() if len(bad) else np.nan
    conv = sel.converged.astype(str).str.lower() if "converged" in sel else pd.Series(dtype=str)
    out["converged"] = f"{(conv == 'true').sum()}/{len(sel)}" if len(sel) and solver in ("iql", "iavrl", "q-learning") else ""
    out["runs"] = f"{len(ok)}/{len(sel)}" + (" (partly failed)" if 0 < len(ok) < len(sel) else "")
    return out


def _grids(df, spec):
    """The grids of the runs, in order, each {"label", "points", "M", "paper"}: "paper" is the
    paper's block for that grid ({"levels", "rows"}), or None where the grid is not the paper's
    (other points, a uniform discretisation, other levels). "rows" of a block of ours alone are
    the paper's rows without their numbers (the solvers, and prior for Table 3)."""
    by_levels = {b["levels"]: b for b in spec}
    template = [{k: p[k] for k in ("solver", "prior") if k in p} for p in spec[0]["rows"]]
    on_grid = df[df.grid_m.notna()]
    pairs = sorted({(int(n), int(m)) for n, m in zip(on_grid.points, on_grid.grid_m) if n == n})
    if not pairs:    # no grid run at all (e.g. only ni-like rows): the paper's grids at our points
        pts = df.points.dropna()
        n = int(pts.mode().iloc[0]) if len(pts) else PAPER_POINTS
        pairs = [(n, b["levels"]) for b in spec]
    out = []
    for n, M in pairs:
        rows = df[df.points == n]
        disc = rows.discretisation.dropna().astype(str) if "discretisation" in rows else pd.Series(dtype=str)
        paper_disc = disc.eq("selective").all()
        paper = by_levels.get(M) if n == PAPER_POINTS and paper_disc else None
        out.append({"label": f"{n} x {M}", "points": n, "M": M, "paper": paper,
                    "rows": paper["rows"] if paper else template})
    return out


def _side(ours, paper, key):
    return ours.get(key, np.nan), paper.get(key, np.nan)


def _main_table(df, spec, with_prior):
    rows = []
    for g in _grids(df, spec):
        for p in g["rows"]:
            o = _ours(df, p["solver"], g["M"], p.get("prior") if with_prior else None, g["points"])
            learner = p["solver"] in LEARNERS
            r = {"grid": g["label"], "algorithm": p["solver"]}
            if with_prior:
                r["prior"] = "yes" if p["prior"] else "no"
            r["runs ok"] = o["runs"]
            for key, label, with_ratio in MAIN_COLS:
                a, b = _side(o, p, key)
                r[f"{label} ours"] = a
                r[f"{label} paper"] = b if g["paper"] else NA
                if with_ratio:
                    r[ratio_label(label)] = (ratio(a, b) if g["paper"] else NA) if learner else ""
                if key == "computation_time":   # "ours" above: the ok runs
                    r[f"{label} failed runs ours"] = o["computation_time_failed"]
            r["converged ours"] = o["converged"]
            r["converged paper"] = {True: "yes", False: "no"}.get(p.get("converged"), "") if g["paper"] else NA
            rows.append(r)
    return pd.DataFrame(rows)


def _pct_table(df, spec):
    rows = []
    for g in _grids(df, spec):
        M, n = g["M"], g["points"]
        paper = {p["solver"]: p for p in g["paper"]["rows"]} if g["paper"] else None
        ni, nigm = _ours(df, "ni-like", points=n), _ours(df, "nigm", M, points=n)
        for alg in LEARNERS:
            o = _ours(df, alg, M, points=n)
            r = {"grid": g["label"], "algorithm": alg}
            for what, key in (("return", "return"), ("exec. time", "execution_time")):
                for ref, oref, pref in (("NI-like", ni, "ni-like"), ("NIGM", nigm, "nigm")):
                    r[f"{what} % of {ref} ours"] = 100 * o[key] / oref[key]
                    r[f"{what} % of {ref} paper"] = 100 * paper[alg][key] / paper[pref][key] if paper else NA
            rows.append(r)
    return pd.DataFrame(rows)


def _prior_table(df, spec):
    def imp(a, b, key, sign):
        return sign * 100 * (a[key] - b[key]) / b[key]
    rows = []
    for g in _grids(df, spec):
        M, n = g["M"], g["points"]
        paper = {(p["solver"], p["prior"]): p for p in g["paper"]["rows"]} if g["paper"] else None
        for alg in LEARNERS:
            y, no = _ours(df, alg, M, True, n), _ours(df, alg, M, False, n)
            r = {"grid": g["label"], "algorithm": alg}
            for key, label, sign in (("computation_time", "comp. time reduce %", -1),
                                     ("return", "return increase %", 1),
                                     ("execution_time", "exec. time reduce %", -1)):
                r[f"{label} ours"] = imp(y, no, key, sign)
                r[f"{label} paper"] = imp(paper[(alg, True)], paper[(alg, False)], key, sign) if paper else NA
            rows.append(r)
    return pd.DataFrame(rows)


def _notes(df, spec):
    """The lines under Table 1/3: what a ratio is, and which grids are not the paper's."""
    lines = ['"ours": the mean over the seeds of the cell: episodes over every run that has one (a run whose final '
             'exploitation is infeasible still had its first success), return, execution time and computation '
             'time over the ok runs (the computation time of the failed runs in its own column, "failed runs"); "(partly failed)" '
             'marks a cell whose means leave failed runs out. "ours/paper": the ours cell over the paper\'s, for '
             'IQL and IAVRL (computation time: the ok runs\'); "-" where either is missing.']
    other = [g["label"] for g in _grids(df, spec) if not g["paper"]]
    if other:
        lines.append(f"Not the paper's grid ({PAPER_POINTS} selective points x "
                     f"{'/'.join(str(b['levels']) for b in spec)} levels): {', '.join(other)}; "
                     "its columns there are \"-\".")
    return "\n\n".join(lines)


FINDINGS_NOTE = ("Each verdict comes from the rule in its last column, on the runs below (reports/findings.py); "
                 "held / refuted / partly are about our model of the robot under our readings of the text "
                 "(docs/rl-readings.md gives, per claim, the reading that comes closest to the paper).")


def reproduce_report(frame, which="all", meta=None) -> str:
    df = prepare(frame)
    pub = published()
    want = {"table1", "table2", "table3", "table4"} if which == "all" else {which}
    parts = [header("totp-bench: the paper's Tables 1-4 reproduced", meta=meta)]
    found = findings(frame) if which == "all" else None
    if found is not None and len(found):
        parts.append("## Findings: the paper's claims (sections 6.2-7) against our runs\n\n"
                     + table(found) + "\n\n" + FINDINGS_NOTE + "\n")
    t1 = df[df.tag == "table1"]
    t3 = df[df.tag == "table3"]
    if want & {"table1"} and len(t1):
        parts.append("## Table 1: conservative (constant) torque limits, no prior knowledge\n\n"
                     + table(_main_table(t1, pub["table1"], False)) + "\n\n" + _notes(t1, pub["table1"]) + "\n")
    if want & {"table1", "table2"} and len(t1):
        parts.append("## Table 2: IQL and IAVRL as % of NI-like and NIGM (conservative limits)\n\n"
                     + table(_pct_table(t1, pub["table1"])) + "\n")
    if want & {"table3"} and len(t3):
        parts.append("## Table 3: speed-dependent torque limits, with and without prior knowledge\n\n"
                     + table(_main_table(t3, pub["table3"], True)) + "\n\n" + _notes(t3, pub["table3"]) + "\n")
    if want & {"table3", "table4"} and len(t3):
        parts.append("## Table 4: improvement by prior knowledge (speed-dependent limits)\n\n"
                     + table(_prior_table(t3, pub["table3"])) + "\n")
    parts.append("## All runs, per scenario and grid (our extra rows included)\n")
    for sub, tab in scenario_tables(frame):
        parts.append(f"### {sub}\n\n{table(tab)}\n")
    parts.append(limitations(frame))
    return "\n".join(parts)
