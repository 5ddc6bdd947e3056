"""The trajectory an execution follows (Reference): its setpoints at the control rate.

The checker's controller-rate samples (checker.evaluate_samples, kind INNER; the rows of
trajectory_<rate>hz.csv) are t = 0, 1/rate, ..., the last tick before T, and then one more
sample at exactly T (the end of the last segment: s = 1, sd = sd_end, sdd = the last segment's
acceleration, tau the torque of that deceleration). So t[0] = 0 is a tick and the final step is
shorter than 1/rate (0.36 ms on the reference case: the last tick is 0.422 s, T = 0.42236 s).
A tick that falls within TICK_TOL of T (T a multiple of 1/rate up to round-off) would repeat the
final sample: it is dropped, the sample at T is kept. The Reference keeps this layout:
rows 0..K-1 are the ticks k / rate < T, row K is the final sample at T.

How the controller uses the rows (controller.py): a tick t_k < T takes row k; the ticks from T on
hold the final setpoint (q_end = q of row K, qd = 0, qdd = 0, the hold torque); the "interpolate"
setpoints run linearly between rows at their own times, so over [t_{K-1}, T] towards row K."""

from dataclasses import dataclass

import numpy as np

from .settings import ExecutionError

TICK_TOL = 1e-9     # [s] a tick this close to T is T (see the module docstring)
RATE_RTOL = 1e-6    # the sample spacing must equal 1 / rate to this (relative), but for the final step
T0_TOL = 1e-9       # [s] the first sample must be at t = 0


@dataclass
class Reference:
    t: np.ndarray        # (K+1,) ticks 0, 1/rate, ... (< T), then T
    s: np.ndarray        # (K+1,) path position
    q: np.ndarray        # (K+1, n)
    qd: np.ndarray       # (K+1, n)
    qdd: np.ndarray      # (K+1, n)
    tau_ff: np.ndarray   # (K+1, n) the planned torque (nominal inverse dynamics with the plan's friction)
    T: float             # the trajectory's duration [s] (= t[-1])
    rate: float          # the sample rate [Hz]

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def ticks(self) -> int:
        """K: the number of rows that are control ticks before T (row K is the final sample)."""
        return self.t.size - 1


def _rate_of(t) -> float:
    dts = np.diff(t)
    if dts.size == 0:
        raise ExecutionError("a reference needs at least two samples (t = 0 and t = T)")
    inner = dts[:-1] if dts.size > 1 else dts
    return float(np.round(1.0 / np.median(inner), 6))


def make_reference(t, s, q, qd, qdd, tau, rate=None) -> Reference:
    """A Reference from controller-rate samples in any order (sorted by t here, stable); checks the
    layout of the module docstring and drops a tick that repeats the final sample."""
    t = np.asarray(t, float)
    o = np.argsort(t, kind="stable")
    t = t[o]
    s = np.asarray(s, float)[o]
    q, qd, qdd, tau = (np.atleast_2d(np.asarray(a, float))[o] for a in (q, qd, qdd, tau))
    if t.ndim != 1 or not all(a.shape == (t.size, q.shape[1]) for a in (qd, qdd, tau)) or s.shape != t.shape:
        raise ExecutionError("reference arrays of inconsistent shapes")
    arrays = (t, s, q, qd, qdd, tau)
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise ExecutionError("the reference holds a value that is not a finite number")
    if t.size < 2:
        raise ExecutionError("a reference needs at least two samples (t = 0 and t = T)")
    if abs(t[0]) > T0_TOL:
        raise ExecutionError(f"the reference starts at t = {t[0]:.9g} s, not at 0")
    T = float(t[-1])
    if t.size > 2 and T - t[-2] <= TICK_TOL:   # a tick on T: the sample at T is the end, the tick goes
        keep = np.r_[np.arange(t.size - 2), t.size - 1]
        t, s, q, qd, qdd, tau = (a[keep] for a in (t, s, q, qd, qdd, tau))
    if rate is None:
        rate = _rate_of(t)
    rate = float(rate)
    dt = 1.0 / rate
    ticks = t[:-1]
    k = np.arange(ticks.size)
    if np.any(np.abs(ticks - k * dt) > RATE_RTOL * dt * np.maximum(k, 1)) or not 0 < T - ticks[-1] <= dt * (1 + RATE_RTOL):
        raise ExecutionError(f"the reference is not sampled at {rate:g} Hz from t = 0 (ticks k / rate, then T)")
    return Reference(t, s, q, qd, qdd, tau, T, rate)


def reference_from_samples(samples, rate=None) -> Reference:
    """From the checker's controller-rate samples (CheckReport.controller, e.g.
    run(..., keep_samples=True).check.controller): attributes t, s, q, qd, qdd, tau."""
    return make_reference(samples.t, samples.s, samples.q, samples.qd, samples.qdd, samples.tau, rate)


def reference_from_table(table, n: int, rate=None) -> Reference:
    """From the columns of trajectory_<rate>hz.csv (trajectory.trajectory_columns): a pandas
    DataFrame with those column names (others are ignored), or an array whose columns are in that
    order (t, s, sd, sdd, q_1..q_n, qd_1.., qdd_1.., tau_1.., tau_max_1..)."""
    if hasattr(table, "columns"):
        missing = [c for c in ["t", "s"] + [f"{k}_{j + 1}" for k in ("q", "qd", "qdd", "tau") for j in range(n)]
                   if c not in table.columns]
        if missing:
            raise ExecutionError(f"the trajectory table lacks the columns {', '.join(missing)}")
        col = lambda name: np.asarray(table[name], float)  # noqa: E731
        joint = lambda name: np.column_stack([col(f"{name}_{j + 1}") for j in range(n)])  # noqa: E731
        return make_reference(col("t"), col("s"), joint("q"), joint("qd"), joint("qdd"), joint("tau"), rate)
    a = np.asarray(table, float)
    if a.ndim != 2 or a.shape[1] < 4 + 4 * n:
        raise ExecutionError(f"a trajectory table for {n} joints has at least {4 + 4 * n} columns")
    block = lambda i: a[:, 4 + i * n: 4 + (i + 1) * n]  # noqa: E731
    return make_reference(a[:, 0], a[:, 1], block(0), block(1), block(2), block(3), rate)


def reference_as_written(samples, n: int) -> Reference:
    """The reference a drive reads from trajectory_<rate>hz.csv: the checker's controller-rate
    samples formatted as that file is written (atomic.frame_text: t, s, sd to 17 digits, the rest
    to 10) and read back. `run --execute`, `compare --execute` and `totp-bench execute` of the run
    folder therefore execute the same numbers, bit for bit."""
    import io

    import pandas as pd

    from ..atomic import frame_text
    from ..evaluation.trajectory import EXACT_COLUMNS, controller_table, trajectory_columns
    frame = pd.DataFrame(controller_table(samples), columns=trajectory_columns(n))
    return reference_from_table(pd.read_csv(io.StringIO(frame_text(frame, EXACT_COLUMNS)), comment="#"), n)


def reference_from_solution(problem, solution, rate=1000.0) -> Reference:
    """The checker's samples of a solution at `rate` (checker.check_solution, keep_samples)."""
    from ..evaluation.checker import check_solution
    rep = check_solution(problem, solution, rate=rate, keep_samples=True)
    return reference_from_samples(rep.controller, rate=rate)
