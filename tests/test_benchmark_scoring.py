"""Benchmark scoring (experiments/scoring.py) against hand-computed values: the shifted geometric
mean, Dolan & More's profiles on a 3-solver, 4-instance table, and the correct verdict of an
instance expected to be infeasible."""

import math

import numpy as np
import pandas as pd
import pytest

from totp_bench.experiments import scoring

INF = np.inf
# computation times [s] of solvers A, B, C on instances p1..p4; inf: the run failed
TIMES = {"p1": (1.0, 2.0, 4.0), "p2": (3.0, 1.0, INF), "p3": (2.0, 2.0, 1.0), "p4": (INF, 5.0, 10.0)}


def _scored(times=TIMES, limit=10.0):
    rows = []
    for inst, vals in times.items():
        for solver, t in zip("ABC", vals):
            ok = np.isfinite(t)
            rows.append({"instance": inst, "settings": "default", "solver": solver, "expect": "solvable",
                         "status": "optimal" if ok else "failed", "success": ok, "correct": ok,
                         "executable": False, "time": t if ok else np.nan, "score_time": t if ok else limit,
                         "gap": 0.0 if ok else 1.0, "path_error_mm": np.nan})
    return pd.DataFrame(rows)


def test_shifted_geometric_mean_by_hand():
    # exp(mean(log([2, 3, 5]))) - 1 = 30 ** (1/3) - 1
    assert scoring.shifted_geometric_mean([1.0, 2.0, 4.0], 1.0) == pytest.approx(30 ** (1 / 3) - 1, rel=1e-14)
    assert scoring.shifted_geometric_mean([0.0, 0.0], 1e-6) == 0.0
    assert scoring.shifted_geometric_mean([5.0], 10.0) == pytest.approx(5.0, rel=1e-14)
    with pytest.raises(ValueError):
        scoring.shifted_geometric_mean([-1.0], 1.0)
    with pytest.raises(ValueError):
        scoring.shifted_geometric_mean([1.0, INF], 1.0)


def test_summary_slowdown_counts_a_failure_as_the_time_limit():
    s = scoring.summary(_scored(), time_shift=1.0).set_index("solver")
    # A: [1, 3, 2, 10] -> (2 * 4 * 3 * 11) ** 0.25 - 1; B: [2, 1, 2, 5] -> 108 ** 0.25 - 1; C: [4, 10, 1, 10]
    a, b, c = 264 ** 0.25 - 1, 108 ** 0.25 - 1, 1210 ** 0.25 - 1
    assert s.loc["A", "time_shgeom_s"] == pytest.approx(a, rel=1e-12)
    assert s.loc["B", "time_shgeom_s"] == pytest.approx(b, rel=1e-12)
    assert s.loc["C", "time_shgeom_s"] == pytest.approx(c, rel=1e-12)
    assert s.loc["B", "time_slowdown"] == 1.0
    assert s.loc["A", "time_slowdown"] == pytest.approx(a / b, rel=1e-12)
    assert s.loc["C", "time_slowdown"] == pytest.approx(c / b, rel=1e-12)
    assert list(s["success_pct"]) == [75.0, 100.0, 75.0]
    # the gap: A and C fail once (gap 1), B never: exp(mean(log([1e-6] * 3 + [1 + 1e-6]))) - 1e-6
    g = math.exp((3 * math.log(1e-6) + math.log(1 + 1e-6)) / 4) - 1e-6
    assert s.loc["A", "gap_shgeom"] == pytest.approx(g, rel=1e-12)
    assert s.loc["B", "gap_shgeom"] == 0.0


def test_performance_profile_by_hand():
    table = scoring.metric_table(_scored(), "default", "time")
    r = scoring.performance_ratios(table)
    expected = {"A": [1.0, 3.0, 2.0, INF], "B": [2.0, 1.0, 2.0, 1.0], "C": [4.0, INF, 1.0, 2.0]}
    for solver, want in expected.items():
        assert list(r.loc[["p1", "p2", "p3", "p4"], solver]) == want
    taus = [1.0, 1.5, 2.0, 3.0, 4.0, 1e9]
    assert list(scoring.profile(r["A"], taus)) == [0.25, 0.25, 0.5, 0.75, 0.75, 0.75]
    assert list(scoring.profile(r["B"], taus)) == [0.5, 0.5, 1.0, 1.0, 1.0, 1.0]
    assert list(scoring.profile(r["C"], taus)) == [0.25, 0.25, 0.5, 0.5, 0.75, 0.75]


def test_an_instance_no_solver_solves_counts_for_none():
    r = scoring.performance_ratios(pd.DataFrame({"A": [1.0, INF], "B": [2.0, INF]}, index=["p1", "p2"]))
    assert list(scoring.profile(r["A"], [1.0, 1e9])) == [0.5, 0.5]
    assert np.isinf(r.loc["p2"]).all()


def _infeasible_table(status, reason, T=np.nan):
    return pd.DataFrame([{"instance": "stop", "settings": "default", "solver": "X", "key": "k", "expect": "infeasible",
                          "infeasible_at": 0.4, "status": status, "T": T, "time": 0.01, "grid_violation_pct": 0.0,
                          "violation_pct": 0.0, "executable_check": False, "certified": False, "reason": reason,
                          "path_error_mm": np.nan}])


@pytest.mark.parametrize("status, reason, success, correct", [
    ("infeasible", "the path cannot be held at rest at s = 0.403100 (joint 2 torque)", True, True),
    ("infeasible", "infeasible at s = 0.6", True, False),              # the wrong place
    ("infeasible", "Clarabel: PrimalInfeasible", True, False),         # right verdict, no s named
    ("failed", "at s = 0.4031: IPOPT stopped", False, False),          # a failure is no verdict
    ("feasible", "", False, False),                                    # a trajectory on an infeasible path
])
def test_an_expected_infeasible_instance_is_correct_only_with_the_right_verdict(status, reason, success, correct):
    refs = pd.DataFrame({"reference_T": [np.nan], "proven": [False]}, index=pd.Index(["stop"], name="instance"))
    T = 1.0 if status == "feasible" else np.nan
    t = scoring.score(_infeasible_table(status, reason, T), refs, time_limit=60.0)
    assert bool(t["success"].iloc[0]) is success
    assert bool(t["correct"].iloc[0]) is correct
    assert np.isnan(t["gap"].iloc[0])                      # no gap on an infeasible instance
    assert t["score_time"].iloc[0] == (0.01 if success else 60.0)


def test_correct_needs_the_reference_within_the_tolerance():
    refs = pd.DataFrame({"reference_T": [2.0], "proven": [True]}, index=pd.Index(["p"], name="instance"))
    rows = []
    for T, viol in ((2.0001, 0.0), (2.001, 0.0), (1.9, 5.0)):   # within 1e-4 relative (0.5e-4); 5e-4; a violation
        rows.append({"instance": "p", "settings": "default", "solver": f"T{T}", "key": "k", "expect": "solvable",
                     "infeasible_at": None, "status": "feasible", "T": T, "time": 0.1, "grid_violation_pct": viol,
                     "violation_pct": viol, "executable_check": True, "certified": False, "reason": "",
                     "path_error_mm": np.nan})
    t = scoring.score(pd.DataFrame(rows), refs, time_limit=60.0).set_index("solver")
    assert t.loc["T2.0001", "correct"] and t.loc["T2.0001", "gap"] == pytest.approx(5e-5, rel=1e-9)
    assert t.loc["T2.001", "success"] and not t.loc["T2.001", "correct"]
    assert not t.loc["T1.9", "success"] and t.loc["T1.9", "gap"] == scoring.FAIL_GAP    # the check fails at a grid point


def test_reported_s():
    assert scoring.reported_s("x at s = 0.125000 (joint 3)") == 0.125
    assert scoring.reported_s("at s = 1e-3") == 1e-3
    assert math.isnan(scoring.reported_s("no place named"))


def test_a_run_over_the_time_limit_did_not_succeed():
    refs = pd.DataFrame({"reference_T": [2.0], "proven": [True]}, index=pd.Index(["p"], name="instance"))
    row = {"instance": "p", "settings": "default", "solver": "slow", "key": "k", "expect": "solvable",
           "infeasible_at": None, "status": "optimal", "T": 2.0, "time": 61.0, "grid_violation_pct": 0.0,
           "violation_pct": 0.0, "executable_check": True, "certified": False, "reason": "", "path_error_mm": np.nan}
    t = scoring.score(pd.DataFrame([row]), refs, time_limit=60.0)
    assert not t["success"].iloc[0] and not t["correct"].iloc[0] and t["score_time"].iloc[0] == 60.0


def test_a_failure_never_scores_a_smaller_gap_than_a_success():
    refs = pd.DataFrame({"reference_T": [1.0], "proven": [True]}, index=pd.Index(["p"], name="instance"))
    base = {"instance": "p", "settings": "default", "key": "k", "expect": "solvable", "infeasible_at": None,
            "time": 0.1, "grid_violation_pct": 0.0, "violation_pct": 0.0, "executable_check": False,
            "certified": False, "reason": "", "path_error_mm": np.nan}
    rows = [{**base, "solver": "coarse", "status": "feasible", "T": 2.5},        # gap 1.5 (a coarse grid)
            {**base, "solver": "broken", "status": "failed", "T": np.nan}]
    t = scoring.score(pd.DataFrame(rows), refs, time_limit=60.0).set_index("solver")
    assert t.loc["coarse", "gap"] == pytest.approx(1.5) and t.loc["broken", "gap"] == pytest.approx(1.5)
    s = scoring.summary(t.reset_index()).set_index("solver")
    assert s.loc["broken", "gap_shgeom"] >= s.loc["coarse", "gap_shgeom"]
    assert np.isnan(scoring.summary(_infeasible_scored())["executable_pct"].iloc[0])   # no solvable instance


def _infeasible_scored():
    refs = pd.DataFrame({"reference_T": [np.nan], "proven": [False]}, index=pd.Index(["stop"], name="instance"))
    return scoring.score(_infeasible_table("infeasible", "at s = 0.4"), refs, time_limit=60.0)
