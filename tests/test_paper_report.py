"""The reproduce report (reports/paper_report.py) on synthetic results tables, no solver run:
the ours/paper ratio columns of Tables 1 and 3 (each learner cell its own ratio, ours over the
paper's, the mean over the seeds), and grids other than the paper's shown as run, with "-" for
the paper's side."""

import itertools
import json

import numpy as np
import pandas as pd
import pytest

from totp_bench.experiments.paper import GRIDS, published
from totp_bench.reports.markdown import fmt
from totp_bench.reports.paper_report import ratio, reproduce_report

T1 = "## Table 1: conservative (constant) torque limits, no prior knowledge"
T2 = "## Table 2: IQL and IAVRL as % of NI-like and NIGM (conservative limits)"
T3 = "## Table 3: speed-dependent torque limits, with and without prior knowledge"
T4 = "## Table 4: improvement by prior knowledge (speed-dependent limits)"
RATIOS = {"first_success_episode": "first success ours/paper", "convergence_episode": "convergence ep. ours/paper",
          "computation_time": "comp. time ours/paper"}
SEED_SPREAD = (0.5, 0.7, 1.8)   # x the cell's mean: mean 1, median 0.7, first 0.5


def _md_table(report, heading):
    """The markdown table right below `heading` as a list of {column: cell} (cells as printed)."""
    lines = report.split(heading + "\n", 1)[1].lstrip("\n").splitlines()
    lines = itertools.takewhile(lambda ln: ln.startswith("|"), lines)
    rows = [[c.strip() for c in ln.strip()[1:-1].split("|")] for ln in lines]
    return [dict(zip(rows[0], r)) for r in rows[2:]]


def _row(tag, solver, points, M=None, seed=None, prior=None, disc="selective", **values):
    overrides = json.dumps({"prior": prior}) if prior is not None else "{}"
    job = {"solver": solver, "tag": tag, "levels": M, "points": points, "seed": seed, "overrides": overrides}
    row = {"solver": solver, "robot": "gsk_rb03a1", "path": "stadium-100x200",
           "torque": "constant" if tag == "table1" else "speed-dependent", "friction": "full",
           "discretisation": disc, "points": points, "grid_m": "" if M is None else M,
           "seed": "" if seed is None else seed, "status": "feasible", "execution_time": 0.5, "return": 1000.0,
           "computation_time": 1.0, "first_success_episode": "", "converged": "", "convergence_episode": "",
           "max_violation_pct": 0.0, "max_grid_violation_pct": 0.0, "exact": True, "reason": "", "tag": tag,
           "job": json.dumps(job), "settings": "{}"}
    row.update(values)
    return row


def _learner_runs(tag, solver, points, M, prior, means, disc="selective"):
    """Three seeds whose episode and time means are `means` (NaN: that column left empty)."""
    rows = []
    for seed, k in enumerate(SEED_SPREAD):
        v = {c: ("" if np.isnan(m) else m * k) for c, m in means.items()}
        rows.append(_row(tag, solver, points, M, seed, prior, disc,
                         converged=not np.isnan(means["convergence_episode"]),
                         **{"return": 990.0 - seed, "execution_time": 0.51 + 0.001 * seed}, **v))
    return rows


def _factors():
    """A distinct ours/paper factor per (table, grid, solver, prior, column): never 1, so an
    inverted ratio (1/f) or one read from another cell prints another number."""
    return (0.11 + 0.03 * k for k in itertools.count())


def _synthetic_paper_grids():
    """Runs on the paper's 527 x {500..2000} grids whose learner means are the paper's figures
    times a known factor; returns (frame, {(tag, grid, solver, prior): {column: factor}})."""
    pub, fac, want, rows = published(), _factors(), {}, []
    for tag in ("table1", "table3"):
        rows.append(_row(tag, "ni-like", 527, execution_time=0.42, **{"return": 1180.0}))
        for block in pub[tag]:
            M = block["levels"]
            rows.append(_row(tag, "nigm", 527, M, execution_time=0.43, **{"return": 1170.0}))
            for p in block["rows"]:
                if p["solver"] not in ("iql", "iavrl"):
                    continue
                prior = p.get("prior", False)
                f = {c: next(fac) for c in RATIOS}
                # where the paper has no convergence episode, ours still has one: the ratio is "-"
                means = {c: p.get(c, 5000.0) * f[c] for c in RATIOS}
                rows += _learner_runs(tag, p["solver"], 527, M, prior, means)
                want[(tag, M, p["solver"], prior)] = {c: (f[c] if c in p else None) for c in RATIOS}
    return pd.DataFrame(rows), want


def test_ratio_format():
    assert ratio(84.0, 100.0) == "0.84" and ratio(3.0, 1.5) == "2" and ratio(1.0, 243.0) == "0.00412"
    for a, b in ((np.nan, 1.0), (1.0, np.nan), (1.0, None), ("", 2.0), (1.0, 0.0)):
        assert ratio(a, b) == "-"


def test_ratio_columns_per_learner_cell_on_the_paper_grids():
    """Each learner row of Tables 1 and 3 has its own three ratios, ours (the mean of 3 seeds, not
    the first nor the median) over the paper's figure of that grid, algorithm and prior; "-" where
    the paper has none (IQL's convergence episode); blank for NI-like and NIGM. The existing
    columns keep ours and the published numbers."""
    frame, want = _synthetic_paper_grids()
    report = reproduce_report(frame)
    pub = published()
    t1, t3 = _md_table(report, T1), _md_table(report, T3)
    assert [(r["grid"], r["algorithm"]) for r in t1] == [(f"527 x {M}", a) for M in GRIDS
                                                         for a in ("ni-like", "nigm", "iql", "iavrl")]
    assert [(r["grid"], r["algorithm"], r["prior"]) for r in t3] == [
        (f"527 x {M}", a, p) for M in GRIDS for a in ("iql", "iavrl") for p in ("yes", "no")]
    assert list(RATIOS.values()) == [c for c in t1[0] if c.endswith("ours/paper")]
    cols = list(t1[0])
    for label in ("first success", "convergence ep.", "comp. time"):   # each beside its pair
        i = cols.index(f"{label} ours/paper")
        assert cols[i - 2].startswith(f"{label} ") and cols[i - 2].endswith(" ours") and cols[i - 1].endswith(" paper")
    checked = 0
    for tag, rows in (("table1", t1), ("table3", t3)):
        paper = {(b["levels"], p["solver"], p.get("prior", False)): p for b in pub[tag] for p in b["rows"]}
        for r in rows:
            M = int(r["grid"].split(" x ")[1])
            prior = r.get("prior", "no") == "yes"
            if r["algorithm"] not in ("iql", "iavrl"):
                assert all(r[c] == "" for c in RATIOS.values()), r
                continue
            f = want[(tag, M, r["algorithm"], prior)]
            p = paper[(M, r["algorithm"], prior)]
            for c, col in RATIOS.items():
                assert r[col] == (f"{f[c]:.3g}" if f[c] is not None else "-"), (tag, M, r["algorithm"], prior, col)
                checked += f[c] is not None
            assert r["comp. time [s] paper"] == fmt(p["computation_time"])
            assert r["first success paper"] == fmt(p["first_success_episode"])
            assert r["comp. time [s] ours"] == fmt(p["computation_time"] * f["computation_time"])
    # 72 learner cells x column; the paper has no IQL convergence episode but in Table 3 at 500 with prior
    assert checked == 72 - 4 - 7


def test_ratio_dash_where_ours_is_missing():
    """An IAVRL cell whose runs never converged (no convergence episode of ours) gets "-" there,
    its other ratios stay."""
    frame, want = _synthetic_paper_grids()
    sel = (frame.tag == "table1") & (frame.solver == "iavrl") & (frame.grid_m == 1000)
    frame.loc[sel, "convergence_episode"] = ""
    r = next(r for r in _md_table(reproduce_report(frame, "table1"), T1)
             if (r["grid"], r["algorithm"]) == ("527 x 1000", "iavrl"))
    f = want[("table1", 1000, "iavrl", False)]
    assert r["convergence ep. ours/paper"] == "-" and r["convergence ep. ours"] == ""
    assert r["first success ours/paper"] == f"{f['first_success_episode']:.3g}"
    assert r["comp. time ours/paper"] == f"{f['computation_time']:.3g}"


def _small_runs(tag, points, grids, disc):
    rows = [_row(tag, "ni-like", points, disc=disc, execution_time=0.40, **{"return": 1200.0})]
    for M in grids:
        rows.append(_row(tag, "nigm", points, M, disc=disc, execution_time=0.44, **{"return": 1100.0}))
        for alg, prior in itertools.product(("iql", "iavrl"), (False, True) if tag == "table3" else (False,)):
            means = {"first_success_episode": 100.0, "convergence_episode": 300.0,
                     "computation_time": 2.0 if prior else 4.0}
            rows += _learner_runs(tag, alg, points, M, prior, means, disc)
    return rows


@pytest.mark.parametrize("points,grids,disc,ours_only", [
    (40, (60,), "uniform", ("40 x 60",)),                       # reproduce --points 40 --levels 60
    (40, (500,), "uniform", ("40 x 500",)),                     # a paper M on another discretisation
    (527, (60, 500), "selective", ("527 x 60",)),               # --levels 60,500
])
def test_grids_other_than_the_papers_are_shown_as_run(points, grids, disc, ours_only):
    """The tables list the grids of the runs, labelled as run; on a grid that is not the paper's
    our numbers stay and the paper's columns and the ratios are "-" (not the paper's grids with
    0/0 runs of ours)."""
    pub = published()
    frame = pd.DataFrame(_small_runs("table1", points, grids, disc) + _small_runs("table3", points, grids, disc))
    report = reproduce_report(frame)
    labels = [f"{points} x {M}" for M in sorted(grids)]
    t1, t2, t3, t4 = (_md_table(report, h) for h in (T1, T2, T3, T4))
    assert [r["grid"] for r in t1] == [g for g in labels for _ in range(4)]
    assert [r["grid"] for r in t2] == [r["grid"] for r in t4] == [g for g in labels for _ in range(2)]
    assert [r["grid"] for r in t3] == [g for g in labels for _ in range(4)]
    for r in t1 + t3:
        assert r["runs ok"] == ("3/3" if r["algorithm"] in ("iql", "iavrl") else "1/1"), r
    for r in t1 + t2 + t3 + t4:
        paper_cols = [c for c in r if c.endswith(" paper")]
        ratio_cols = [c for c in r if c.endswith(" ours/paper")]
        if r["grid"] in ours_only:
            assert all(r[c] == "-" for c in paper_cols), r
            assert all(r[c] == ("-" if r["algorithm"] in ("iql", "iavrl") else "") for c in ratio_cols), r
        else:
            assert not any(r[c] == "-" for c in paper_cols), r
    for r in t1:
        if r["grid"] in ours_only and r["algorithm"] == "iavrl":
            assert (r["first success ours"], r["convergence ep. ours"], r["comp. time [s] ours"]) == (fmt(100.0), fmt(300.0), fmt(4.0))
        if r["grid"] == "527 x 500" and r["algorithm"] == "iavrl":
            p = next(p for p in pub["table1"][0]["rows"] if p["solver"] == "iavrl")
            assert r["comp. time ours/paper"] == f"{4.0 / p['computation_time']:.3g}"
    for r in t2:   # the learners' mean return 989 (990, 989, 988) over NIGM's 1100 and NI-like's 1200
        assert (r["return % of NIGM ours"], r["return % of NI-like ours"]) == (fmt(100 * 989 / 1100),
                                                                               fmt(100 * 989 / 1200))
    for r in t4:   # prior halves our computation time: 50 % reduction, the paper's side "-" off its grids
        assert r["comp. time reduce % ours"] == "50.00"
    assert ("Not the paper's grid" in report) and all(g in report for g in ours_only)


def test_markdown_tables_keep_the_reports_bytes():
    """reports/markdown.markdown_table (tabulate, the GITHUB format) writes every table as the hand-
    written ones did, byte for byte (so a regenerated report or README block diffs only where a
    value changed): no padding, "|---|" a column, "| |" for an untitled column, "|  |" for an
    empty cell, fmt's fixed number formats, white space folded and "|" escaped in a cell."""
    from totp_bench.reports.markdown import header, markdown_table, table
    assert markdown_table(["", ""], [("a", None), ("b", float("nan")), ("c", "x  y\n|z"), ("d", 1e-5)]) == (
        "| | |\n|---|---|\n| a |  |\n| b |  |\n| c | x y \\|z |\n| d | 1.000e-05 |")
    assert markdown_table(["solver", "T [s]"], [("ni-like", 0.42132951), ("a much longer name", 12345.678)]) == (
        "| solver | T [s] |\n|---|---|\n| ni-like | 0.42133 |\n| a much longer name | 12346 |")
    assert markdown_table(["x"], [(0.5,)], floatfmt=".3f") == "| x |\n|---|\n| 0.500 |"
    assert markdown_table(["a", "b"], []) == "| a | b |\n|---|---|"
    with pytest.raises(ValueError, match="a row of 1 cells in a table of 2 columns"):
        markdown_table(["a", "b"], [("only",)])
    # a frame: each column its own values (an integer column stays integer beside float ones)
    assert table(pd.DataFrame({"points": [60, 527], "T [s]": [0.5, 12.25]})) == (
        "| points | T [s] |\n|---|---|\n| 60 | 0.5 |\n| 527 | 12.25 |")
    prov = {"commit": "abc", "date_utc": "2026-01-01T00:00:00Z", "cpu": "CPU", "versions": {"python": "3.11"}}
    head = header("Title", prov, {"calls": [{"argv": ["compare", "--set", "a=1|2"], "ran": 3}]}).splitlines()
    assert head[:5] == ["# Title", "", "| | |", "|---|---|", "| toolkit |  |"]
    assert head[-1] == "| call 1 | `totp-bench compare --set a=1\\|2`: ? to ?, 3 run(s) of ? (commit ?) |"
