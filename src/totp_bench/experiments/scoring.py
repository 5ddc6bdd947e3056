"""Scoring a benchmark the way qpbenchmark scores QP solvers, and where it differs, why.

Per run (instance x settings x solver):
- success: a trajectory (status optimal, feasible or uncertified) whose independent check finds no
  torque or speed violation above GRID_TOL_PCT at its grid points. On an instance expected to be
  infeasible: the verdict `infeasible` (a verdict, not a failure).
- correct: successful, and T within `rtol` (CORRECT_RTOL) of the instance's reference T; on an
  instance expected to be infeasible, the verdict infeasible at an s (the first `s = ...` of the
  reason) within S_TOL of the expected one. (qpbenchmark's "correct" is another thing: that a
  "solved" return code was honest.)
- executable: successful and, with --certify, certified; else the check at the controller rate
  found no violation above its tolerance (0.5 %).
- time: the computation time; a run that did not succeed counts as the time limit (qpbenchmark). A
  run over the time limit did not succeed (a worker process stops it there; --in-process, it is
  scored so).
- gap: T / reference - 1 (at least 0); a run that did not succeed counts as FAIL_GAP or, where a
  successful run of the instance (same settings) is further off, as that worst gap: a failure
  never scores better than a success. Instances expected to be infeasible have no gap.
Per (settings, solver): success, correct and executable rates [%], and the shifted geometric
means (shgeom) of time, reported as the slowdown against the best solver of that settings (1.0
is the best, as qpbenchmark), and of the gap (an absolute figure). qpbenchmark shifts by 10 s;
our solve times run from 1 ms to minutes, so the time shift is TIME_SHIFT (a 10 s shift would make
every solver of the paper or arms sets equal). Performance profiles (Dolan & More 2002): for
each instance the ratio of a solver's metric to the best solver's, rho(tau) = the share of
instances within tau of the best; a failure never is."""

import re

import numpy as np
import pandas as pd

GRID_TOL_PCT = 1e-3      # success: no violation above this at the grid points [% of the limit]
CORRECT_RTOL = 1e-4      # correct: |T / reference - 1| at most this
S_TOL = 0.01             # correct infeasible verdict: |s reported - s expected| at most this
TIME_SHIFT = 1e-3        # s, the shift of the time's shifted geometric mean
GAP_SHIFT = 1e-6         # the shift of the gap's (a gap below it counts as none)
FAIL_GAP = 1.0           # the gap of a run that did not succeed (T twice the reference), at least
PATH_ERROR_SHIFT = 0.01  # mm, the shift of the path error's
TRAJECTORY = ("optimal", "feasible", "uncertified")
_S_AT = re.compile(r"\bs = ([-+]?\d*\.?\d+(?:[eE][-+]?\d+)?)")


def shifted_geometric_mean(values, shift: float) -> float:
    """exp(mean(log(v + shift))) - shift, of values >= 0 (qpbenchmark's shgeom)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return float("nan")
    if (v < 0).any() or not np.isfinite(v).all():
        raise ValueError("the shifted geometric mean takes finite values >= 0")
    if not shift > 0:
        raise ValueError(f"shift {shift}: must be positive")
    mean = float(np.exp(np.mean(np.log(v + shift))) - shift)
    return 0.0 if abs(mean) <= 1e-12 * shift else mean   # all zeros: 0, not the round-off of exp(log(shift))


def performance_ratios(table: pd.DataFrame) -> pd.DataFrame:
    """Dolan & More's ratios r[p, s] = m[p, s] / min_s m[p, s] of a table of instances (rows) x
    solvers (columns) of a metric > 0, NaN or inf where the solver failed (its ratio is inf; an
    instance no solver solved has every ratio inf)."""
    m = table.astype(float).where(np.isfinite(table.astype(float)), np.inf)
    best = m.min(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = m.div(best.where(np.isfinite(best), np.nan), axis=0)
    return r.where(np.isfinite(r), np.inf)


def profile(ratios: pd.Series, taus) -> np.ndarray:
    """rho(tau) = the share of instances whose ratio is at most tau, at each tau."""
    r = np.sort(np.asarray(ratios, dtype=float))
    return np.searchsorted(r, np.asarray(taus, dtype=float), side="right") / max(r.size, 1)


def reported_s(reason: str) -> float:
    """The first `s = VALUE` of a solver's reason (where it says the problem fails), else NaN."""
    m = _S_AT.search(str(reason or ""))
    return float(m.group(1)) if m else float("nan")


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _by_key(frame: pd.DataFrame) -> dict:
    """results.csv's rows as {key: row dict}."""
    return dict(zip(frame["key"].astype(str), frame.to_dict("records"))) if len(frame) else {}


def _true(v) -> bool:
    return str(v).strip().lower() in ("true", "1", "1.0")


def run_table(runs, frame: pd.DataFrame) -> pd.DataFrame:
    """One row per benchmark run (benchmark.Run) with its result row's figures; a run without a
    result (not run yet, or interrupted) has status 'missing'."""
    rows = _by_key(frame)
    out = []
    for run in runs:
        res = rows.get(run.job.key(), {})
        inst = run.instance
        out.append({"instance": inst.name, "settings": run.settings, "solver": run.solver, "key": run.job.key(),
                    "expect": inst.expect, "infeasible_at": inst.infeasible_at,
                    "status": str(res.get("status", "missing")) if res else "missing",
                    "T": _num(res.get("execution_time")), "time": _num(res.get("computation_time")),
                    "grid_violation_pct": _num(res.get("max_grid_violation_pct")),
                    "violation_pct": _num(res.get("max_violation_pct")),
                    "executable_check": _true(res.get("executable")), "certified": _true(res.get("certified")),
                    "reason": str(res.get("reason", "") or ""),
                    "path_error_mm": _num(res.get("exec_path_error_max_mm"))})
    return pd.DataFrame(out)


def references(table: pd.DataFrame, frame: pd.DataFrame, reference_jobs: dict) -> pd.DataFrame:
    """The reference T of each instance of `table` (run_table's): the reference run's T where its
    status is optimal (proven), else the least T of any successful run of the instance (not
    proven); none for an instance expected to be infeasible. `reference_jobs`: instance name -> its
    reference Job, whose row is looked up in `frame` (results.csv)."""
    rows = _by_key(frame)
    ok = table[_trajectory_ok(table)]
    best = ok.groupby("instance")["T"].min() if len(ok) else pd.Series(dtype=float)
    out = []
    for name, expect in dict.fromkeys(zip(table["instance"], table["expect"])):
        ref = rows.get(reference_jobs[name].key(), {})
        status = str(ref.get("status", "missing")) if ref else "missing"
        if expect == "infeasible":
            out.append({"instance": name, "reference_T": np.nan, "proven": status == "infeasible",
                        "reference_status": status, "source": "expected infeasible"})
        elif status == "optimal" and np.isfinite(_num(ref.get("execution_time"))):
            out.append({"instance": name, "reference_T": _num(ref.get("execution_time")), "proven": True,
                        "reference_status": status, "source": "reachability, optimal (certificate)"})
        else:
            t = float(best.get(name, np.nan))
            out.append({"instance": name, "reference_T": t, "proven": False, "reference_status": status,
                        "source": "best feasible T (not proven)" if np.isfinite(t) else "none (no solver succeeded)"})
    return pd.DataFrame(out).set_index("instance")


def _trajectory_ok(t: pd.DataFrame) -> pd.Series:
    return (t["status"].isin(TRAJECTORY) & np.isfinite(t["T"]) & (t["T"] > 0)
            & (t["grid_violation_pct"].fillna(np.inf) <= GRID_TOL_PCT))


def score(table: pd.DataFrame, refs: pd.DataFrame, time_limit: float, certify: bool = False,
          rtol: float = CORRECT_RTOL, s_tol: float = S_TOL) -> pd.DataFrame:
    """run_table's rows with success, correct, executable, score_time and gap (module docstring)."""
    t = table.copy()
    infeasible = t["expect"] == "infeasible"
    traj = _trajectory_ok(t)
    in_time = t["time"].fillna(np.inf) <= time_limit     # a run over the limit (not stopped: --in-process) failed
    t["success"] = np.where(infeasible, t["status"] == "infeasible", traj) & in_time
    ref = t["instance"].map(refs["reference_T"]).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = t["T"] / ref - 1.0
    t["s_reported"] = [reported_s(r) if inf else np.nan for r, inf in zip(t["reason"], infeasible)]
    right_s = (t["s_reported"] - t["infeasible_at"].astype(float)).abs() <= s_tol
    t["correct"] = np.where(infeasible, t["success"] & right_s, t["success"] & (gap.abs() <= rtol))
    t["executable"] = t["success"] & ~infeasible & (t["certified"] if certify else t["executable_check"])
    t["score_time"] = np.where(t["success"] & np.isfinite(t["time"]), t["time"], time_limit)
    ok_gap = np.where(t["success"] & ~infeasible, np.maximum(gap, 0.0), np.nan)
    worst = pd.Series(ok_gap, index=t.index).groupby([t["instance"], t["settings"]]).transform("max")
    fail_gap = np.fmax(worst.to_numpy(dtype=float), FAIL_GAP)       # NaN (no success) -> FAIL_GAP
    t["gap"] = np.where(infeasible, np.nan, np.where(t["success"], ok_gap, fail_gap))
    return t


def summary(scored: pd.DataFrame, time_shift: float = TIME_SHIFT, gap_shift: float = GAP_SHIFT) -> pd.DataFrame:
    """Per (settings, solver): instances, success / correct / executable rates [%], the time's
    shifted geometric mean [s] and its slowdown against the best solver of the settings, the gap's
    shifted geometric mean, and the path error's where runs were executed."""
    out = []
    for (st, solver), g in scored.groupby(["settings", "solver"], sort=False):
        solvable = g[g["expect"] != "infeasible"]
        errors = g.loc[g["success"] & np.isfinite(g["path_error_mm"]), "path_error_mm"]
        out.append({"settings": st, "solver": solver, "instances": len(g),
                    "success_pct": 100.0 * g["success"].mean(), "correct_pct": 100.0 * g["correct"].mean(),
                    "executable_pct": 100.0 * g["executable"].sum() / len(solvable) if len(solvable) else np.nan,
                    "time_shgeom_s": shifted_geometric_mean(g["score_time"], time_shift),
                    "gap_shgeom": shifted_geometric_mean(solvable["gap"], gap_shift) if len(solvable) else np.nan,
                    "path_error_shgeom_mm": shifted_geometric_mean(errors, PATH_ERROR_SHIFT) if len(errors) else np.nan,
                    "missing": int((g["status"] == "missing").sum())})
    s = pd.DataFrame(out)
    if len(s):
        best = s.groupby("settings")["time_shgeom_s"].transform("min")
        s.insert(s.columns.get_loc("time_shgeom_s"), "time_slowdown", s["time_shgeom_s"] / best)
    return s


def metric_table(scored: pd.DataFrame, settings: str, metric: str, gap_shift: float = GAP_SHIFT) -> pd.DataFrame:
    """Instances x solvers of one settings for a performance profile: `time` (computation time) or
    `gap` (gap + gap_shift, so that the best has a ratio 1 and not 0/0); inf where the run did not
    succeed. Only solvable instances for the gap."""
    g = scored[scored["settings"] == settings]
    if metric == "gap":
        g = g[g["expect"] != "infeasible"]
        vals = np.where(g["success"], g["gap"] + gap_shift, np.inf)
    elif metric == "time":
        vals = np.where(g["success"] & np.isfinite(g["time"]), np.maximum(g["time"], 1e-9), np.inf)
    else:
        raise ValueError(f"metric {metric!r}: time or gap")
    g = g.assign(_v=vals)
    return g.pivot_table(index="instance", columns="solver", values="_v", aggfunc="first", sort=False)
