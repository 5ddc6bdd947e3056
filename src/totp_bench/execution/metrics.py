"""The result of an execution (Execution: time series and metrics) and its metrics.

Every per-tick metric is taken over the ticks of the motion, t_k < T (Record.motion):
- path error: max and RMS of the distance [mm] of the executed tool point (the PLANT's FK) from
  the path geometry, by exact projection (path_error.py), with the t and s of the max;
- orientation error: max angle [deg] of R_ref^T R_exec, R_ref the path's tool rotation at the
  projected s; joint tracking error: max |q - q_ref| per joint at the ticks;
- saturated share: the share of ticks on which any drive clipped on some sub-step of the tick's
  period (per joint too); saturated_share_tick counts the clip at the tick's own state only (the
  first sub-step: what a controller sampling its drives at the ticks would see);
- worst demand over a limit: max over ticks, sub-steps and joints within their top speed of
  |tau_cmd| / limit - 1, in % (negative: the command stayed that far below the limit);
- over speed: the share of ticks with a joint beyond its top speed on some sub-step (where its
  drive gives no torque) and the largest |qd_j| / top speed - 1 at the ticks, in %.
The hold after T has its own path error (settle_path_error_max_mm) and the settling:
settling_time = t_k - T of the first tick t_k >= T from which every tick to the end of the window
has the tool within settle_tolerance of the path end AND every |qd_j| <= rest_tolerance (tick
resolution, 1 / rate); None if the last tick of the window does not; completion_time = T +
settling_time (None likewise)."""

from dataclasses import dataclass, field

import numpy as np

from .settings import ExecutionSettings
from .simulate import Record


def settling_time(t, T, distance, qd, tolerance, rest_tolerance):
    """The settling time after T (module docstring), or None."""
    t = np.asarray(t, float)
    after = t >= T
    ok = (np.asarray(distance, float) <= tolerance) & np.all(np.abs(np.asarray(qd, float)) <= rest_tolerance, axis=1)
    ok = ok[after]
    if ok.size == 0 or not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    first = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(t[after][first] - T)


@dataclass
class Execution:
    """A closed-loop execution: the record (simulate.Record), the per-tick geometry, the metrics."""
    record: Record
    tool: np.ndarray                 # (N, 3) executed tool point [m] (plant FK)
    path_error_mm: np.ndarray        # (N,) distance from the path geometry [mm]
    path_s: np.ndarray               # (N,) s of the projection
    orientation_error_deg: np.ndarray  # (N,)
    end_distance_mm: np.ndarray      # (N,) distance from the path end [mm]
    settings: ExecutionSettings
    metrics: dict = field(default_factory=dict)

    @property
    def t(self):
        return self.record.t

    def columns(self):
        return execution_columns(self.record.q.shape[1])

    def table(self) -> np.ndarray:
        """The rows of execution.csv, in execution_columns order (saturated flags as 0/1)."""
        r = self.record
        return np.column_stack([r.t, r.q, r.qd, r.tau_cmd, r.tau_applied, self.path_error_mm,
                                r.saturated.astype(float)])

    def dataframe(self):
        import pandas as pd
        df = pd.DataFrame(self.table(), columns=self.columns())
        for c in df.columns:
            if c.startswith("saturated_"):
                df[c] = df[c].astype(int)
        return df


def execution_columns(n: int):
    """The columns of execution.csv: t, q_j, qd_j, tau_cmd_j, tau_applied_j, path_error_mm, saturated_j."""
    cols = ["t"]
    for name in ("q", "qd", "tau_cmd", "tau_applied"):
        cols += [f"{name}_{j + 1}" for j in range(n)]
    return cols + ["path_error_mm"] + [f"saturated_{j + 1}" for j in range(n)]


def compute_metrics(rec: Record, path_error_mm, path_s, orientation_deg, end_distance_mm,
                    settings: ExecutionSettings, top_speed) -> dict:
    """The metrics dict (module docstring); top_speed = the plant's joint speed limits."""
    top = np.asarray(top_speed, float)
    mo = rec.motion
    hold = ~mo
    err = path_error_mm[mo]
    i_max = int(np.argmax(err)) if err.size else 0
    sat = rec.saturated[mo]
    dem = rec.demand[mo]
    if dem.size:
        iw, jw = np.unravel_index(int(np.argmax(dem)), dem.shape)
        worst = float((dem[iw, jw] - 1.0) * 100.0)
    else:
        iw = jw = 0
        worst = float("nan")
    settle = settling_time(rec.t, rec.T, end_distance_mm * 1e-3, rec.qd, settings.settle_tolerance,
                           settings.rest_tolerance)
    return {
        "T": float(rec.T), "rate_hz": float(rec.rate), "substeps": int(rec.substeps),
        "mode": settings.mode, "setpoints": settings.setpoints, "bandwidth_hz": float(settings.bandwidth),
        "path_error_max_mm": float(err.max()) if err.size else 0.0,
        "path_error_rms_mm": float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
        "path_error_max_t": float(rec.t[mo][i_max]) if err.size else 0.0,
        "path_error_max_s": float(path_s[mo][i_max]) if err.size else 0.0,
        "orientation_error_max_deg": float(orientation_deg[mo].max()) if err.size else 0.0,
        "joint_error_max": np.abs(rec.q[mo] - rec.q_ref[mo]).max(axis=0).tolist() if err.size else [],
        "saturated_share": float(np.mean(sat.any(axis=1))) if sat.size else 0.0,
        "saturated_share_joint": sat.mean(axis=0).tolist() if sat.size else [],
        "saturated_share_tick": float(np.mean(rec.saturated_tick[mo].any(axis=1))) if sat.size else 0.0,
        "overspeed_share": float(np.mean(rec.overspeed[mo].any(axis=1))) if sat.size else 0.0,
        "overspeed_max_pct": float((np.abs(rec.qd[mo]) / top - 1.0).max() * 100.0) if sat.size else 0.0,
        "worst_demand_pct": worst, "worst_demand_joint": int(jw) + 1,
        "worst_demand_t": float(rec.t[mo][iw]) if dem.size else 0.0,
        "settle_path_error_max_mm": float(path_error_mm[hold].max()) if hold.any() else 0.0,
        "settling_time": settle,
        "completion_time": None if settle is None else float(rec.T + settle),
        "ticks": int(mo.sum()), "hold_ticks": int(hold.sum()),
        "simulation_wall_time": float(rec.wall_time),
    }
