"""Aggregation of a long-format results table (one row per run) into per-scenario, per-grid
comparison tables: repeats (seeds) of one solver variant collapse into one line."""

import json

import numpy as np
import pandas as pd

EPISODE_COLS = ("first_success_episode", "convergence_episode")   # means over every run that has one
EXEC_NUMBERS = ("exec_path_error_max_mm", "exec_path_error_nominal_mm", "exec_path_error_rms_mm",
                "exec_saturated_share", "exec_worst_demand_pct", "exec_settling_time", "exec_completion_time")
SCENARIO_KEYS = ["robot", "path", "torque", "friction", "discretisation", "points", "scheme"]


def _num(series):
    return pd.to_numeric(series, errors="coerce")


def variant_label(row) -> str:
    ov = json.loads(row.get("job") or "{}").get("overrides", "{}") if isinstance(row.get("job"), str) else "{}"
    ov = json.loads(ov) if isinstance(ov, str) else {}
    extra = ", ".join(f"{k}={str(v).lower()}" for k, v in sorted(ov.items()))
    tol = pd.to_numeric(pd.Series([row.get("certify_tolerance_pct", "")]), errors="coerce").iloc[0]
    if tol == tol:
        extra = ", ".join(x for x in (extra, f"certify {tol:g} %") if x)
    return f"{row['solver']} ({extra})" if extra else str(row["solver"])


def prepare(frame: pd.DataFrame) -> pd.DataFrame:
    df = frame.copy()
    for col in ("execution_time", "return", "computation_time", "first_success_episode", "convergence_episode",
                "max_violation_pct", "max_grid_violation_pct", "points", "grid_m", "final_points",
                "execution_time_uncertified", "certify_tolerance_pct", *EXEC_NUMBERS):
        if col in df:
            df[col] = _num(df[col])
    if "scheme" not in df:   # results from before the interpolation scheme
        df["scheme"] = "collocation"
    df["scheme"] = df["scheme"].fillna("collocation").replace("", "collocation")
    df["ok"] = df["status"].isin(["optimal", "feasible"])
    df["variant"] = [variant_label(r) for _, r in df.iterrows()]
    df["exact_flag"] = df.get("exact", "").astype(str).str.lower().isin(["true", "1"])
    return df


def cell_mean(rows: pd.DataFrame, col: str) -> float:
    """The mean of `col` over a cell's runs, by the one population rule of every table of the
    reports (aggregate, paper_report, findings): episodes over every run that has one (a failed
    final exploitation still had its first success), everything else over the ok runs."""
    pool = rows if col in EPISODE_COLS else rows[rows.ok]
    return float(pool[col].mean()) if len(pool) and pool[col].notna().any() else float("nan")


def with_prior(rows: pd.DataFrame, prior: bool) -> pd.DataFrame:
    """The runs of a learner variant with (prior=True) or without prior knowledge."""
    return rows[rows.variant.str.contains(f"prior={str(prior).lower()}", regex=False)]


def best_exact_T(df: pd.DataFrame) -> float:
    ok = df[df.ok & df.exact_flag & df.execution_time.notna()]
    return float(ok.execution_time.min()) if len(ok) else float("nan")


def grid_dp_return(df: pd.DataFrame, M) -> float:
    r = df[(df.solver == "grid-dp") & (df.grid_m == M) & df.ok]
    obj = r[r.settings.str.contains('"objective": "return"', na=False)] if "settings" in r else r
    r = obj if len(obj) else r
    return float(r["return"].max()) if len(r) else float("nan")


def _conv(series):
    v = series.astype(str).str.lower()
    known = v.isin(["true", "false"])
    return f"{(v == 'true').sum()}/{known.sum()}" if known.any() else ""


def _reasons(reasons: pd.Series) -> str:
    """The distinct reasons of a variant's failed runs, each whole (never cut), the most frequent
    first, with its count where several runs share it."""
    counts = reasons.astype(str).value_counts()
    return " / ".join(f"{r} ({n} runs)" if n > 1 else r for r, n in counts.items() if r)


def aggregate(df: pd.DataFrame, T_best: float, G_dp: float) -> pd.DataFrame:
    rows = []
    for label, g in df.groupby("variant", sort=False):
        ok = g[g.ok]
        ct = ok.computation_time.dropna()            # the ok runs' times; the failed ones' apart
        ct_failed = g[~g.ok].computation_time.dropna()
        T, G = cell_mean(g, "execution_time"), cell_mean(g, "return")
        statuses = g.status.value_counts()
        rows.append({
            "solver": label,
            "status": statuses.index[0] + (f" ({len(ok)}/{len(g)} ok)" if len(g) > 1 else ""),
            "execution time [s]": T, "return": G,
            "% of best exact T": 100 * T / T_best if np.isfinite(T_best) else np.nan,
            "% of grid-dp return": 100 * G / G_dp if np.isfinite(G_dp) else np.nan,
            "time min [s]": ct.min() if len(ct) else np.nan,
            "time median [s]": ct.median() if len(ct) else np.nan,
            "time max [s]": ct.max() if len(ct) else np.nan,
            "time median, failed runs [s]": ct_failed.median() if len(ct_failed) else np.nan,
            "first success": cell_mean(g, "first_success_episode"),
            "converged": _conv(g.converged) if "converged" in g else "",
            "convergence episode": cell_mean(g, "convergence_episode"),
            "max violation %": ok.max_violation_pct.max() if len(ok) else np.nan,
            "at grid pts %": ok.max_grid_violation_pct.max() if len(ok) else np.nan,
            "executable": _conv(g.executable) if "executable" in g else "",
            "certified": _conv(g.certified) if "certified" in g else "",
            "final points": g.final_points.mean() if "final_points" in g and g.final_points.notna().any() else np.nan,
            "certification cost % of T": (100 * (ok.execution_time / ok.execution_time_uncertified - 1)).mean()
            if "execution_time_uncertified" in g and len(ok) and ok.certify_tolerance_pct.notna().any() else np.nan,
            "reason": _reasons(g.loc[~g.ok, "reason"]),
            **(execution_cells(g) if has_execution(df) else {}),
        })
    return pd.DataFrame(rows)


def has_execution(df: pd.DataFrame) -> bool:
    """Whether any run of the results was executed in closed loop (compare --execute)."""
    if "exec_plants" not in df:
        return False
    plants = df["exec_plants"].astype(object).fillna("")     # an all-blank column reads back as float NaN
    return bool((plants.astype(str).str.strip() != "").any())


def execution_cells(g: pd.DataFrame) -> dict:
    """A variant's execution columns (execution/on_plants.py): each the worst over its executed
    runs (the row's figures are already the worst over the plants), the plant of the largest path
    error, and why an execution did not run or a plant failed."""
    done = g[g.exec_path_error_max_mm.notna()] if "exec_path_error_max_mm" in g else g.iloc[:0]
    worst = done.loc[done.exec_path_error_max_mm.idxmax()] if len(done) else None
    top = lambda col, k=1.0: k * done[col].max() if len(done) and done[col].notna().any() else np.nan  # noqa: E731
    reasons = g["exec_reason"].fillna("").astype(str) if "exec_reason" in g else pd.Series([], dtype=str)
    return {"exec path error max [mm]": top("exec_path_error_max_mm"),
            "exec worst plant": "" if worst is None else str(worst.exec_plant),
            "exec path error nominal [mm]": top("exec_path_error_nominal_mm"),
            "exec saturated %": top("exec_saturated_share", 100.0),
            "exec worst demand %": top("exec_worst_demand_pct"),
            "exec settling [s]": top("exec_settling_time"),
            "exec reason": _reasons(reasons[reasons != ""])}


def scenario_tables(frame: pd.DataFrame):
    """Yields (title, table) per scenario and grid. Continuous (grid-less) solvers appear in every
    grid table of their scenario as the reference they are."""
    df = prepare(frame)
    for keys, sc in df.groupby([k for k in SCENARIO_KEYS if k in df], sort=False, dropna=False):
        T_best = best_exact_T(sc)
        cont = sc[sc.grid_m.isna()]
        grids = sorted(sc.grid_m.dropna().unique())
        parts = [(M, pd.concat([cont, sc[sc.grid_m == M]])) for M in grids] or [(None, cont)]
        desc = dict(zip([k for k in SCENARIO_KEYS if k in df], keys))
        pts = desc.get("points")
        pts = int(pts) if isinstance(pts, (int, float)) and pts == pts else "?"
        for M, part in parts:
            grid = f"{pts} x {int(M)} grid" if M is not None else f"{pts} points"
            title = (f"{desc.get('robot')}, {desc.get('path')}, torque {desc.get('torque')}, friction "
                     f"{desc.get('friction')}, {desc.get('discretisation')} {grid}, {desc.get('scheme', 'collocation')}")
            yield title, aggregate(part, T_best, grid_dp_return(sc, M) if M is not None else np.nan)
