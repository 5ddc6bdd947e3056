"""The paper's findings (sections 6.2-7), each held against our runs of its tables: one line a
claim, with the paper's numbers, ours, and a verdict computed by a stated rule: "held", "refuted"
or "partly" (some cells or parts hold, others do not), "not comparable" where our runs cannot
decide it (failed runs on one side, say).

Ours are means over the seeds of a cell (10 in the reference run); a mean over a cell with failed
runs is over its ok runs and the line says so. The verdicts are about the paper's claims on OUR
model of the robot (a GSK-RB03A1-class arm, reports/report.GSK_NOTE) under our readings of the
text (docs/rl-readings.md); docs/rl-readings.md also gives, per claim, the reading closest to it."""

import numpy as np
import pandas as pd

from ..evaluation.checker import EXECUTABLE_TOL_PCT
from ..experiments.paper import GRIDS, published
from ..problem.scenario import PAPER_POINTS
from .tables import cell_mean, prepare, with_prior

LEARNERS = ("iql", "iavrl")
COLUMNS = ["claim", "paper", "ours", "verdict", "how decided"]


def _cells(df, tag, solver, prior=None):
    """{M: rows of that cell} for one solver of one table (527 selective points only)."""
    sel = df[(df.tag == tag) & (df.solver == solver) & (df.points == PAPER_POINTS)
             & (df.discretisation.astype(str) == "selective")]
    if solver != "ni-like":
        sel = sel[sel.grid_m.isin(GRIDS)]
    if prior is not None:
        sel = with_prior(sel, prior)
    return {int(M): g for M, g in sel.groupby("grid_m")} if solver != "ni-like" else {0: sel}


def _conv(rows):
    return int((rows.converged.astype(str).str.lower() == "true").sum()), len(rows)


def _span(values, fmt="{:.1f}"):
    v = [x for x in values if np.isfinite(x)]
    if not v:
        return "-"
    lo, hi = min(v), max(v)
    return fmt.format(lo) if np.isclose(lo, hi) else f"{fmt.format(lo)} to {fmt.format(hi)}"


def _paper(pub, table, solver, prior=None):
    """{M: the paper's row} for one solver of a published table and one prior (Table 3 has a
    row with and one without prior knowledge per grid: give `prior` there)."""
    out = {}
    for block in pub[table]:
        for r in block["rows"]:
            if r["solver"] == solver and r.get("prior", False) == bool(prior):
                out[block["levels"]] = r
    return out


def _paper_cells(pub, solver):
    """[(table, M, prior, the paper's row)] of every cell of Tables 1 and 3 for one learner."""
    return [(tag, M, prior, r) for tag, priors in (("table1", (False,)), ("table3", (True, False)))
            for prior in priors for M, r in _paper(pub, tag, solver, prior).items()]


def _failed_note(cells):
    bad = [f"{M}: {int((~g.ok).sum())}/{len(g)} failed" for M, g in cells.items() if (~g.ok).any()]
    return f" (means over ok runs; {', '.join(bad)})" if bad else ""


def _pct_of_nilike(df, pub, tag, solver):
    ni = _cells(df, tag, "ni-like")[0]
    ni_ret = cell_mean(ni, "return")
    ours = {M: 100 * cell_mean(g, "return") / ni_ret for M, g in _cells(df, tag, solver).items()}
    pni = _paper(pub, "table1", "ni-like")
    paper = {M: 100 * r["return"] / pni[M]["return"] for M, r in _paper(pub, "table1", solver).items()}
    return ours, paper


def _claim_convergence(df, pub):
    """Per paper cell: does ours converge as the paper's does (a cell converges when most of its
    runs do)? held: every cell agrees; refuted: none; partly: some."""
    lines = []
    for solver in ("iavrl", "iql"):
        cells = _paper_cells(pub, solver)
        agree, done, runs = 0, 0, 0
        for tag, M, prior, r in cells:
            g = _cells(df, tag, solver, prior if tag == "table3" else None).get(M)
            c, n = _conv(g) if g is not None else (0, 0)
            done, runs = done + c, runs + n
            agree += n > 0 and (c > n / 2) == bool(r.get("converged"))
        p_yes = sum(1 for *_, r in cells if r.get("converged"))
        verdict = "held" if agree == len(cells) else ("refuted" if agree == 0 else "partly")
        claim = ("IAVRL converges within 500,000 episodes (Tables 1, 3)" if solver == "iavrl" else
                 "IQL does not converge within 500,000 episodes, but for Table 3 at 527 x 500 with prior (Tables 1, 3)")
        how = f"ours agrees with the paper's converged / not in {agree} of {len(cells)} cells"
        if solver == "iql":
            how += "; our IQL stops when its exploitation return is unchanged for 1000 exploitations"
        lines.append((claim, f"{p_yes} of {len(cells)} cells converge", f"{done} of {runs} runs converge",
                      verdict, how))
    return lines


def _claim_iavrl_better(df, pub):
    ret = {s: _pct_of_nilike(df, pub, "table1", s) for s in LEARNERS}
    conv = {s: {M: cell_mean(g, "convergence_episode") for M, g in _cells(df, "table1", s).items()} for s in LEARNERS}
    grids = sorted(ret["iavrl"][0])
    ret_better = all(ret["iavrl"][0][M] > ret["iql"][0][M] for M in grids)
    # sooner: IAVRL converged in the cell and IQL later or never
    conv_better = all(np.isfinite(conv["iavrl"][M]) and not conv["iavrl"][M] >= conv["iql"][M] for M in grids)
    verdict = "held" if ret_better and conv_better else ("partly" if ret_better or conv_better else "refuted")
    ours = (f"return % of NI-like: IAVRL {_span(ret['iavrl'][0].values())}, IQL {_span(ret['iql'][0].values())}; "
            f"convergence episode: IAVRL {_span(conv['iavrl'].values(), '{:,.0f}')}, "
            f"IQL {_span(conv['iql'].values(), '{:,.0f}')}")
    paper = (f"return % of NI-like: IAVRL {_span(ret['iavrl'][1].values())}, IQL {_span(ret['iql'][1].values())}; "
             "IQL never converges")
    return [("IAVRL performs better than IQL, in return and in convergence rate (6.2.2, Tables 1-2)", paper, ours,
             verdict, f"IAVRL converges sooner: {'yes' if conv_better else 'no'}; "
                      f"its return is higher: {'yes' if ret_better else 'no'}")]


def _claim_grid_and_level(df, pub):
    lines = []
    grow, span_ours, span_paper = {}, [], []
    for s in LEARNERS:
        ours, paper = _pct_of_nilike(df, pub, "table1", s)
        grids = sorted(ours)
        grow[s] = all(ours[b] >= ours[a] for a, b in zip(grids, grids[1:]))
        span_ours.append(f"{s.upper()} {' -> '.join(f'{ours[M]:.2f}' for M in grids)}")
        span_paper.append(f"{s.upper()} {' -> '.join(f'{paper[M]:.2f}' for M in sorted(paper))}")
    verdict = "held" if all(grow.values()) else ("partly" if any(grow.values()) else "refuted")
    lines.append(("The learners come closer to the optimum as the grid grows (M = 500 -> 2000; 6.2.2, Table 2)",
                  "return % of NI-like: " + "; ".join(span_paper), "return % of NI-like: " + "; ".join(span_ours),
                  verdict, ""))
    vals = {s: _pct_of_nilike(df, pub, "table1", s) for s in LEARNERS}
    all_ours = [v for s in LEARNERS for v in vals[s][0].values()]
    n_in = sum(93.0 <= v <= 100.0 for v in all_ours)
    lines.append(("The learners' returns reach 93-98 % of NI-like's (Table 2; 7: IQL 96.9 %, IAVRL 98.2 % at 2000)",
                  "; ".join(f"{s.upper()} {_span(vals[s][1].values())} %" for s in LEARNERS),
                  "; ".join(f"{s.upper()} {_span(vals[s][0].values())} %" for s in LEARNERS),
                  "held" if n_in == len(all_ours) else ("refuted" if n_in == 0 else "partly"),
                  f"within 93-100 % in {n_in} of {len(all_ours)} cells"))
    return lines


def _claim_slower(df, pub):
    """Per grid of Table 1: each learner's computation time (ok runs) above NI-like's and NIGM's."""
    ni = cell_mean(_cells(df, "table1", "ni-like")[0], "computation_time")
    nigm = {M: cell_mean(g, "computation_time") for M, g in _cells(df, "table1", "nigm").items()}
    t = {s: {M: cell_mean(g, "computation_time") for M, g in _cells(df, "table1", s).items()} for s in LEARNERS}
    checks = [t[s][M] > max(ni, nigm.get(M, np.nan)) for s in LEARNERS for M in t[s]]
    p = {s: [r["computation_time"] for r in _paper(pub, "table1", s).values()] for s in ("ni-like", "nigm", *LEARNERS)}
    fmt = "{:.3g}"
    return [("The learners take more computation time than the direct planners NI-like and NIGM (6.2.2)",
             "; ".join(f"{s.upper() if s in LEARNERS else s} {_span(p[s], fmt)} s" for s in p),
             f"ni-like {ni:.3g} s; nigm {_span(nigm.values(), fmt)} s; "
             + "; ".join(f"{s.upper()} {_span(t[s].values(), fmt)} s" for s in LEARNERS),
             "held" if all(checks) else ("refuted" if not any(checks) else "partly"),
             f"slower than both in {sum(checks)} of {len(checks)} learner cells (ok runs)")]


def _claim_prior(df, pub):
    lines = []
    for s in LEARNERS:
        yes, no = _cells(df, "table3", s, True), _cells(df, "table3", s, False)
        pyes, pno = _paper(pub, "table3", s, True), _paper(pub, "table3", s, False)
        grids = sorted(set(yes) & set(no) & set(pyes) & set(pno))
        # computation time: over the ok runs of both sides; a cell with no ok run on a side cannot decide
        cut, cut_p, undecided = {}, {}, []
        for M in grids:
            a, b = cell_mean(yes[M], "computation_time"), cell_mean(no[M], "computation_time")
            if np.isfinite(a) and np.isfinite(b):
                cut[M] = 100 * (b - a) / b
            else:
                undecided.append(M)
            cut_p[M] = 100 * (pno[M]["computation_time"] - pyes[M]["computation_time"]) / pno[M]["computation_time"]
        note = _failed_note({**{f"{M} prior": g for M, g in yes.items()}, **{f"{M} no prior": g for M, g in no.items()}})
        reduced = [M for M in cut if cut[M] > 0]
        verdict = ("not comparable" if not cut else "held" if len(reduced) == len(grids)
                   else "refuted" if not reduced else "partly")
        paper_span = _span(cut_p.values())
        lines.append((f"Prior knowledge cuts {s.upper()}'s computation time (Table 4; 7: by "
                      f"{'77.5' if s == 'iql' else '37.9'} % at 527 x 500)",
                      f"{paper_span} % less", f"{_span(cut.values())} % less (negative: more){note}", verdict,
                      (f"no ok run on one side at M = {', '.join(map(str, undecided))}; " if undecided else "")
                      + "over ok runs of both sides"))
        conv = {M: (cell_mean(yes[M], "convergence_episode"), cell_mean(no[M], "convergence_episode")) for M in grids}
        dec = {M: a < b for M, (a, b) in conv.items() if np.isfinite(a) and np.isfinite(b)}
        earlier = sum(dec.values())
        verdict = "not comparable" if not dec else ("held" if earlier == len(dec) else "refuted" if not earlier
                                                    else "partly")
        lines.append((f"Prior knowledge raises {s.upper()}'s convergence rate (6.2.2 on Tables 3-4)",
                      "converges sooner with the prior", "convergence episode with / without: " + "; ".join(
                          f"{M}: {a:,.0f} / {b:,.0f}" for M, (a, b) in conv.items() if np.isfinite(a) and np.isfinite(b))
                      or "-", verdict, f"sooner in {earlier} of {len(dec)} comparable grids"))
        gain = {M: 100 * (cell_mean(yes[M], "return") / cell_mean(no[M], "return") - 1) for M in grids}
        gain = {M: v for M, v in gain.items() if np.isfinite(v)}
        gain_p = {M: 100 * (pyes[M]["return"] / pno[M]["return"] - 1) for M in grids}
        claim_up = s == "iql"   # 6.2.2: for IAVRL "the ... execution time did not improve"
        up = sum(v > 0 for v in gain.values())
        verdict = ("not comparable" if not gain else
                   ("held" if up == len(gain) else "refuted" if not up else "partly") if claim_up else
                   ("held" if not up else "refuted" if up == len(gain) else "partly"))
        lines.append((f"Prior knowledge {'raises' if claim_up else 'does not raise'} {s.upper()}'s return (Table 4)",
                      f"{_span(gain_p.values(), '{:+.2f}')} %", f"{_span(gain.values(), '{:+.2f}')} %{note}",
                      verdict, f"higher in {up} of {len(gain)} comparable grids"))
    return lines


def _claim_torques(df):
    g = _cells(df, "table3", "iavrl", True).get(2000)
    rows = g[g.ok] if g is not None else df.iloc[:0]
    at = float(rows.max_grid_violation_pct.max()) if len(rows) else float("nan")
    anywhere = float(rows.max_violation_pct.max()) if len(rows) else float("nan")
    tol = EXECUTABLE_TOL_PCT
    points_ok, between_ok = at <= 1e-6, anywhere <= tol
    verdict = ("not comparable" if not len(rows) else "held" if points_ok and between_ok
               else "partly" if points_ok else "refuted")
    how = (f"at the grid points (the paper's check): {'within' if points_ok else 'over'}; anywhere at 1 kHz, "
           f"where the drive runs: {'within' if between_ok else 'over'} {tol:g} %")
    return [("The torques of IAVRL's trajectory (prior, 527 x 2000) stay within the speed-dependent limits (Fig. 14)",
             "within the limits (the torques at the grid points)",
             f"worst over the runs: {at:.3g} % over at the grid points, {anywhere:.3g} % over anywhere at 1 kHz",
             verdict, how)]


def findings(frame) -> pd.DataFrame:
    """The findings table from the rows of a reproduce run (all four tables)."""
    df = prepare(frame)
    pub = published()
    for tag, solvers in (("table1", ("ni-like", "iql", "iavrl")), ("table3", LEARNERS)):
        for s in solvers:
            cells = _cells(df, tag, s, None)
            if not cells or any(len(g) == 0 for g in cells.values()) or (s != "ni-like" and len(cells) < len(GRIDS)):
                return pd.DataFrame(columns=COLUMNS)   # not a run of the paper's grids: nothing to decide
    lines = (_claim_convergence(df, pub) + _claim_iavrl_better(df, pub) + _claim_grid_and_level(df, pub)
             + _claim_slower(df, pub) + _claim_prior(df, pub) + _claim_torques(df))
    return pd.DataFrame(lines, columns=COLUMNS)
