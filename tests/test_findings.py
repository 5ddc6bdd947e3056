"""The findings table (reports/findings.py) on synthetic runs of the paper's grids whose verdicts
are known by construction: each rule can give each of its verdicts."""

import json

import pandas as pd

from totp_bench.experiments.paper import GRIDS
from totp_bench.reports.findings import findings
from totp_bench.reports.paper_report import reproduce_report


def _row(tag, solver, M=None, seed=0, prior=None, **values):
    job = {"solver": solver, "tag": tag, "levels": M, "points": 527, "seed": seed,
           "overrides": json.dumps({"prior": prior}) if prior is not None else "{}"}
    row = {"solver": solver, "robot": "gsk_rb03a1", "path": "stadium-100x200",
           "torque": "constant" if tag == "table1" else "speed-dependent", "friction": "full",
           "discretisation": "selective", "points": 527, "grid_m": "" if M is None else M, "seed": seed,
           "status": "feasible", "execution_time": 0.5, "return": 1000.0, "computation_time": 1.0,
           "first_success_episode": "", "converged": "", "convergence_episode": "", "max_violation_pct": 0.0,
           "max_grid_violation_pct": 0.0, "exact": True, "reason": "", "tag": tag, "job": json.dumps(job),
           "settings": "{}"}
    row.update(values)
    return row


def _frame(iavrl_prior_time=2.0, iql_prior_fails_at=2000, iavrl_between_pct=60.0, iavrl_prior_return=1001.0):
    rows = [_row("table1", "ni-like", computation_time=0.01, **{"return": 1000.0})]
    for i, M in enumerate(GRIDS):
        rows.append(_row("table1", "nigm", M, computation_time=0.02, **{"return": 995.0}))
        for seed in range(2):
            # IAVRL: converges sooner but returns less than IQL, and IQL's return falls with M
            rows.append(_row("table1", "iavrl", M, seed, False, converged=True, convergence_episode=1000,
                             **{"return": 950.0 + i}))
            rows.append(_row("table1", "iql", M, seed, False, converged=True, convergence_episode=90000,
                             **{"return": 985.0 - i}))
    for M in GRIDS:
        rows.append(_row("table3", "ni-like"))
        for seed in range(2):
            rows.append(_row("table3", "iavrl", M, seed, True, converged=True, convergence_episode=3000,
                             computation_time=iavrl_prior_time, max_violation_pct=iavrl_between_pct,
                             **{"return": iavrl_prior_return}))
            rows.append(_row("table3", "iavrl", M, seed, False, converged=True, convergence_episode=2000,
                             computation_time=1.0, **{"return": 1000.0}))
            failed = M == iql_prior_fails_at
            rows.append(_row("table3", "iql", M, seed, True, converged=not failed, computation_time=5.0,
                             status="failed" if failed else "feasible", convergence_episode="" if failed else 50000,
                             **{"return": "" if failed else 1002.0}))
            rows.append(_row("table3", "iql", M, seed, False, converged=True, convergence_episode=60000,
                             computation_time=10.0, **{"return": 1000.0}))
    return pd.DataFrame(rows)


def _verdicts(frame):
    f = findings(frame)
    return {claim: verdict for claim, verdict in zip(f.claim, f.verdict)}, f


def _one(verdicts, start):
    (v,) = [v for c, v in verdicts.items() if c.startswith(start)]
    return v


def test_each_rule_gives_the_verdict_its_runs_imply():
    v, f = _verdicts(_frame())
    assert len(f) == 13 and set(f.verdict) <= {"held", "refuted", "partly", "not comparable"}
    assert _one(v, "IAVRL converges") == "held"
    assert _one(v, "IQL does not converge") == "partly"   # agrees only where the paper's converges (500, prior)
    assert _one(v, "IAVRL performs better") == "partly"          # sooner, but a lower return
    assert _one(v, "The learners come closer") == "partly"       # IAVRL rises, IQL falls
    assert _one(v, "The learners take more") == "held"
    assert _one(v, "Prior knowledge cuts IAVRL") == "refuted"    # 2 s with, 1 s without
    assert _one(v, "Prior knowledge raises IAVRL") == "refuted"  # converges later with it
    assert _one(v, "Prior knowledge cuts IQL") == "partly"       # 5 s against 10 s, but M = 2000 undecided
    iql_cut = f[f.claim.str.startswith("Prior knowledge cuts IQL")].iloc[0]
    assert "2000 prior: 2/2 failed" in iql_cut.ours and "no ok run on one side at M = 2000" in iql_cut["how decided"]
    assert _one(v, "The torques") == "partly"                    # 0 at the points, 60 % between
    assert _one(v, "Prior knowledge does not raise IAVRL") == "refuted"   # 1001 with it, 1000 without


def test_the_verdicts_turn_with_the_runs():
    v, _ = _verdicts(_frame(iavrl_prior_time=0.5, iavrl_between_pct=0.1, iavrl_prior_return=999.0))
    assert _one(v, "Prior knowledge cuts IAVRL") == "held"
    assert _one(v, "The torques") == "held"
    assert _one(v, "Prior knowledge does not raise IAVRL") == "held"


def test_the_report_carries_the_findings_and_a_non_paper_run_has_none():
    report = reproduce_report(_frame())
    assert "## Findings: the paper's claims" in report and "| refuted |" in report
    small = _frame()
    small["grid_m"] = small["grid_m"].replace({500: 60, 1000: 60, 1500: 60, 2000: 60})
    assert len(findings(small)) == 0 and "## Findings" not in reproduce_report(small)
