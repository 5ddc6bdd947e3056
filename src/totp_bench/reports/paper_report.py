"""The paper's Tables 1-4 from our runs, printed beside the published numbers.

Ours are means over the repeats (seeds); "converged" is the fraction of runs that converged.
Returns are not comparable in absolute value (a different robot model), percentages are."""

import numpy as np
import pandas as pd

from ..experiments.paper import published
from .markdown import header, table
from .report import limitations
from .tables import prepare, scenario_tables

COLS = ["first_success_episode", "convergence_episode", "computation_time", "return", "execution_time"]


def _ours(df, solver, M=None, prior=None):
    sel = df[df.solver == solver]
    if M is not None and solver != "ni-like":
        sel = sel[sel.grid_m == M]
    if prior is not None:
        sel = sel[sel.variant.str.contains(f"prior={str(prior).lower()}")]
    ok = sel[sel.ok]
    out = {c: (ok[c].mean() if len(ok) else np.nan) for c in COLS}
    out["computation_time"] = sel.computation_time.mean() if len(sel) else np.nan
    conv = sel.converged.astype(str).str.lower() if "converged" in sel else pd.Series(dtype=str)
    out["converged"] = f"{(conv == 'true').sum()}/{len(sel)}" if len(sel) and solver in ("iql", "iavrl", "q-learning") else ""
    out["runs"] = f"{len(ok)}/{len(sel)}"
    return out


def _side(ours, paper, key):
    return ours.get(key, np.nan), paper.get(key, np.nan)


def _main_table(df, spec, with_prior):
    rows = []
    for block in spec:
        M = block["levels"]
        for p in block["rows"]:
            o = _ours(df, p["solver"], M, p.get("prior") if with_prior else None)
            r = {"grid": f"527 x {M}", "algorithm": p["solver"]}
            if with_prior:
                r["prior"] = "yes" if p["prior"] else "no"
            r["runs ok"] = o["runs"]
            for key, label in (("first_success_episode", "first success"), ("convergence_episode", "convergence ep."),
                               ("computation_time", "comp. time [s]"), ("return", "return"),
                               ("execution_time", "exec. time [s]")):
                a, b = _side(o, p, key)
                r[f"{label} ours"], r[f"{label} paper"] = a, b
            r["converged ours"] = o["converged"]
            r["converged paper"] = {True: "yes", False: "no"}.get(p.get("converged"), "")
            rows.append(r)
    return pd.DataFrame(rows)


def _pct_table(df, spec):
    rows = []
    for block in spec:
        M = block["levels"]
        paper = {p["solver"]: p for p in block["rows"]}
        ni, nigm = _ours(df, "ni-like"), _ours(df, "nigm", M)
        for alg in ("iql", "iavrl"):
            o, p = _ours(df, alg, M), paper[alg]
            r = {"grid": f"527 x {M}", "algorithm": alg}
            for ref, oref, pref in (("NI-like", ni, paper["ni-like"]), ("NIGM", nigm, paper["nigm"])):
                r[f"return % of {ref} ours"] = 100 * o["return"] / oref["return"]
                r[f"return % of {ref} paper"] = 100 * p["return"] / pref["return"]
            for ref, oref, pref in (("NI-like", ni, paper["ni-like"]), ("NIGM", nigm, paper["nigm"])):
                r[f"exec. time % of {ref} ours"] = 100 * o["execution_time"] / oref["execution_time"]
                r[f"exec. time % of {ref} paper"] = 100 * p["execution_time"] / pref["execution_time"]
            rows.append(r)
    return pd.DataFrame(rows)


def _prior_table(df, spec):
    rows = []
    for block in spec:
        M = block["levels"]
        paper = {(p["solver"], p["prior"]): p for p in block["rows"]}
        for alg in ("iql", "iavrl"):
            y, n = _ours(df, alg, M, True), _ours(df, alg, M, False)
            py, pn = paper[(alg, True)], paper[(alg, False)]
            def imp(a, b, key, sign):
                return sign * 100 * (a[key] - b[key]) / b[key]
            rows.append({"grid": f"527 x {M}", "algorithm": alg,
                         "comp. time reduce % ours": imp(y, n, "computation_time", -1),
                         "comp. time reduce % paper": imp(py, pn, "computation_time", -1),
                         "return increase % ours": imp(y, n, "return", 1),
                         "return increase % paper": imp(py, pn, "return", 1),
                         "exec. time reduce % ours": imp(y, n, "execution_time", -1),
                         "exec. time reduce % paper": imp(py, pn, "execution_time", -1)})
    return pd.DataFrame(rows)


def _subset_levels(spec, df):
    have = set(df.grid_m.dropna().astype(int))
    return [b for b in spec if b["levels"] in have] or spec


def reproduce_report(frame, which="all") -> str:
    df = prepare(frame)
    pub = published()
    want = {"table1", "table2", "table3", "table4"} if which == "all" else {which}
    parts = [header("totp-bench: the paper's Tables 1-4 reproduced")]
    t1 = df[df.tag == "table1"]
    t3 = df[df.tag == "table3"]
    if want & {"table1"} and len(t1):
        parts.append("## Table 1: conservative (constant) torque limits, no prior knowledge\n\n"
                     + table(_main_table(t1, _subset_levels(pub["table1"], t1), False)) + "\n")
    if want & {"table1", "table2"} and len(t1):
        parts.append("## Table 2: IQL and IAVRL as % of NI-like and NIGM (conservative limits)\n\n"
                     + table(_pct_table(t1, _subset_levels(pub["table1"], t1))) + "\n")
    if want & {"table3"} and len(t3):
        parts.append("## Table 3: speed-dependent torque limits, with and without prior knowledge\n\n"
                     + table(_main_table(t3, _subset_levels(pub["table3"], t3), True)) + "\n")
    if want & {"table3", "table4"} and len(t3):
        parts.append("## Table 4: improvement by prior knowledge (speed-dependent limits)\n\n"
                     + table(_prior_table(t3, _subset_levels(pub["table3"], t3))) + "\n")
    parts.append("## All runs, per scenario and grid (our extra rows included)\n")
    for sub, tab in scenario_tables(frame):
        parts.append(f"### {sub}\n\n{table(tab)}\n")
    parts.append(limitations(frame))
    return "\n".join(parts)
