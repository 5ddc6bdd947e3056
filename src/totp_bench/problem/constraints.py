"""The constraint rows of one problem under its scheme, built once: the one object every solver
reads its limits from (DiscreteProblem.constraints).

One limit set (paper eqs. 9-14; methods.md section 0), in two codings:
  - the kernel arrays (KernelArgs, the NamedTuple the compiled kernels of bounds.py take): the
    coefficients m, c, f, g, q', q'' per point and the limits; the u-interval of a state is
    computed from them joint by joint (eqs. 19-20);
  - the canonical rows alpha u + beta x + gamma sqrt(x) + delta <= 0 per point (PointRows,
    (N, R) arrays), each divided by its torque, acceleration or speed bound so that all are
    O(1). Exact only for concave torque-speed curves (the min over the segment lines).
Both come twice, for the two ends of a segment (problem/scheme.py): the near end of segment k
uses the coefficients ahead of point k; the far end (imposed under interpolation only) those of
point k+1 from the piece behind it (c_left, qpp_left, g_left: they differ at path junctions and
velocity reversals only).

The layouts the solvers consume, each built here and only here:
  - `blocks` (row_blocks.Rows): one block of R rows per (segment, point) pair where the scheme
    imposes the limits, the speed rows as the bound sd <= sd_max (socp, scp, casadi, the
    profile clean-up of _rows.make_feasible);
  - `stages()` (StageRows): every row of segment k as a function of (y_k, y_{k+1}), y = sd: the
    stage form's definition; the interior point and its certificate (solvers/_kkt.py) read the
    same rows straight from the point rows (_kkt.select_rows, held equal to stages() by
    tests/test_reachability.py) instead of building the full arrays;
  - `point_rows(side)`: the rows per point, ahead or behind (reachability's root walk, toppra);
    `far_in_stage` writes the far rows in the near end's variables (u_k, x_k) through
    x_{k+1} = x_k + 2 Delta_k u_k (toppra's stage form);
  - `kernel`: the kernel arrays, with the scheme as the flag `interpolation`.
Adding a row family (a torque-rate limit, say) or the rows of a second model (robust planning)
changes this module: `_point_rows` gains columns, with labels, and every layout follows; the
solvers do not change."""

from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

from ..errors import ProblemError
from .models import ModelCoefficients, limit_tables
from .row_blocks import Rows
from .scheme import far_rows


class KernelArgs(NamedTuple):
    """The arrays the compiled kernels take after (k, sd) (bounds.py): per point (N, n) the
    coefficients of tau = m u + c x + f sd + g and q', q'' of the near end; the limits; whether
    the scheme imposes the far end too; the far end's coefficients (the piece behind each point)."""
    m: np.ndarray
    c: np.ndarray
    f: np.ndarray
    g: np.ndarray
    qp: np.ndarray
    qpp: np.ndarray
    vmax: np.ndarray          # (n,) joint speed limits
    amax: np.ndarray          # (n,) joint acceleration limits (inf: none)
    lim_w: np.ndarray         # (n, P) torque-speed curves: joint speeds
    lim_T: np.ndarray         # (n, P) and torques
    lim_n: np.ndarray         # (n,) points of each curve
    interpolation: bool       # the far end's rows are imposed (scheme.far_rows)
    c_far: np.ndarray         # c, q'', g of each point from the piece behind it
    qpp_far: np.ndarray
    g_far: np.ndarray


class PointRows(NamedTuple):
    """The canonical rows per point, (N, R) each: alpha u + beta x + gamma sqrt(x) + delta <= 0."""
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    delta: np.ndarray


class StageRows(NamedTuple):
    """Every row of every segment, flat: row m of segment seg[m] reads
    alpha (y1^2 - y0^2) / (2 Delta) + beta0 y0^2 + gamma0 y0 + beta1 y1^2 + gamma1 y1 + delta,
    (y0, y1) = (sd_k, sd_{k+1}); near rows have beta1 = gamma1 = 0, far rows beta0 = gamma0 = 0."""
    seg: np.ndarray
    alpha: np.ndarray
    beta0: np.ndarray
    gamma0: np.ndarray
    beta1: np.ndarray
    gamma1: np.ndarray
    delta: np.ndarray


SIDES = ("ahead", "behind")


class ConstraintRows:
    """The rows of `problem` under its scheme (module docstring). The kernel arrays are built
    at once (no copies: the problem's own arrays); the row arrays on first use, once."""

    def __init__(self, problem):
        self.scheme = problem.scheme
        self.far = far_rows(self.scheme)
        self.s = problem.s
        self.N = int(problem.s.size)
        self._problem = problem
        self.models = [_nominal(problem)] + list(problem.models)   # robust planning: every model's rows
        self.kernel = _kernel(problem, self.models, self.far)

    # --- the rows per point ------------------------------------------------------------
    @cached_property
    def _ahead(self):
        return _point_rows(self._problem, self.models, "ahead")

    @cached_property
    def _behind(self):
        return _point_rows(self._problem, self.models, "behind")

    @property
    def labels(self) -> list:
        """The R labels of every row, speed rows included ('tau2+seg0', 'qdd3-', 'qd1')."""
        return list(self._ahead[1])

    def point_rows(self, side: str = "ahead", speed: bool = True):
        """(alpha, beta, gamma, delta, labels) per point: (N, R) arrays with the coefficients ahead of
        each point (the near end of the segment leaving it) or behind it (the far end of the
        segment arriving); speed=False leaves out the speed rows (eq. 11)."""
        if side not in SIDES:
            raise ValueError(f"side must be 'ahead' or 'behind', got {side!r}")
        rows, labels, is_speed = self._ahead if side == "ahead" else self._behind
        if speed:
            return (*rows, list(labels))
        keep = ~is_speed
        return (*(z[:, keep] for z in rows), [lab for lab, sp in zip(labels, is_speed) if not sp])

    # --- the layouts -----------------------------------------------------------------------
    @cached_property
    def blocks(self) -> Rows:
        """The rows where the scheme imposes them, speed rows as a bound on sd (row_blocks.Rows):
        collocation N-1 blocks (the near ends); interpolation those, then the far ends."""
        A, B, G, D, labels = self.point_rows("ahead", speed=False)
        seg, pt = block_index(self.N, self.scheme)
        sd_max = self._problem.sd_velocity_limit
        if not self.far:
            return Rows(self.s.copy(), A[:-1], B[:-1], G[:-1], D[:-1], sd_max, labels, seg, pt, self.scheme)
        Ab, Bb, Gb, Db, _ = self.point_rows("behind", speed=False)
        cat = lambda X, Y: np.concatenate([X[:-1], Y[1:]])  # noqa: E731
        return Rows(self.s.copy(), cat(A, Ab), cat(B, Bb), cat(G, Gb), cat(D, Db), sd_max, labels, seg, pt,
                    self.scheme)

    def stages(self) -> StageRows:
        """Every row of segments 0..N-2 in (y_k, y_{k+1}) (StageRows): the near rows of point k,
        then under interpolation the far rows (point k+1 behind)."""
        A, B, G, D = (z[:-1] for z in self.point_rows("ahead")[:4])
        Z = np.zeros_like(A)
        parts = [(A, B, G, Z, Z, D)]
        if self.far:
            Ab, Bb, Gb, Db = self.point_rows("behind")[:4]
            parts.append((Ab[1:], Z, Z, Bb[1:], Gb[1:], Db[1:]))
        cols = [np.concatenate([p[i] for p in parts], axis=1) for i in range(6)]
        seg = np.repeat(np.arange(A.shape[0]), cols[0].shape[1])
        return StageRows(seg, *(np.ascontiguousarray(c.ravel()) for c in cols))

    def far_in_stage(self, near, behind):
        """(a, b, c) of rows affine in (u, x), a u + b x + c <= 0, as one stage constraint per point:
        point i's near rows `near` next to point i+1's rows `behind` (each (N, R), e.g. an affine
        approximation of point_rows) written in (u_i, x_i) through x_{i+1} = x_i + 2 Delta_i u_i:
        a' = a_{i+1} + 2 Delta_i b_{i+1}, b' = b_{i+1}, c' = c_{i+1}. The last point has no u: its
        near rows twice."""
        d = np.diff(self.s)[:, None]
        a, b, c = behind
        far = [a.copy(), b.copy(), c.copy()]
        far[0][:-1] = a[1:] + 2.0 * d * b[1:]
        far[1][:-1], far[2][:-1] = b[1:], c[1:]
        out = []
        for n, f in zip(near, far):
            f[-1] = n[-1]
            out.append(np.concatenate([n, f], axis=1))
        return tuple(out)


def block_index(N: int, scheme: str):
    """(seg, pt) of the row blocks of N points under a scheme (row_blocks.Rows): collocation
    seg = pt = 0..N-2; interpolation those, then seg = 0..N-2 with pt = 1..N-1 (the far ends)."""
    near = np.arange(N - 1)
    if not far_rows(scheme):
        return near, near.copy()
    return np.concatenate([near, near]), np.concatenate([near, near + 1])


def _nominal(problem):
    """The planning robot's own model, as models.ModelCoefficients has it (the problem's arrays)."""
    return ModelCoefficients(problem.robot.name, problem.robot, problem.m, problem.c, problem.f, problem.g,
                             problem.c_left, problem.g_left, problem.curves, problem.vmax, problem.amax)


def _kernel(problem, models, far) -> KernelArgs:
    """KernelArgs of the problem; with a model set, the models side by side as more joints (the
    kernels intersect the u-interval of every column: every model's limits at once)."""
    p = problem
    if len(models) == 1:
        return KernelArgs(p.m, p.c, p.f, p.g, p.qp, p.qpp, p.vmax, p.amax, p.lim_w, p.lim_T, p.lim_n, far,
                          p.c_left, p.qpp_left, p.g_left)
    K = len(models)
    side = lambda name: np.ascontiguousarray(np.hstack([getattr(mc, name) for mc in models]))  # noqa: E731
    tile = lambda a: np.ascontiguousarray(np.tile(a, (1, K)))  # noqa: E731
    W, T, cnt = limit_tables([cv for mc in models for cv in mc.curves])
    return KernelArgs(side("m"), side("c"), side("f"), side("g"), tile(p.qp), tile(p.qpp),
                      np.concatenate([mc.vmax for mc in models]), np.concatenate([mc.amax for mc in models]),
                      W, T, cnt, far, side("c_left"), tile(p.qpp_left), side("g_left"))


def _point_rows(problem, models, side):
    """(PointRows, labels, is_speed) of every row per point with the coefficients of one side
    (ahead: c, q'', g; behind: c_left, qpp_left, g_left). Per joint, in this order: its torque rows
    (one pair per distinct segment line of its curve), its acceleration pair (if limited), its
    speed row. With a model set, the torque rows of every further model follow, labelled
    '@model' (the acceleration and speed rows depend on the path only: once, with the lowest
    limits of the set, problem.vmax and amax). The columns are listed here (_model_rows) and
    filled by one compiled pass per model (_fill_rows)."""
    qpp = problem.qpp if side == "ahead" else problem.qpp_left
    specs, labels, speed = [], [], []
    for i, mc in enumerate(models):
        specs.append(_model_rows(problem, mc, "" if i == 0 else f"@{mc.name}", i == 0, labels, speed))
    R, N = len(labels), problem.N
    rows = PointRows(*(np.empty((N, R)) for _ in range(4)))
    col = 0
    for mc, spec in zip(models, specs):
        cc, gg = (mc.c, mc.g) if side == "ahead" else (mc.c_left, mc.g_left)
        kind = np.array([r[0] for r in spec], np.int64)
        joint = np.array([r[1] for r in spec], np.int64)
        coef = np.array([r[2:] for r in spec], float).reshape(len(spec), 4)
        _fill_rows(*rows, col, kind, joint, coef, _f64(mc.m), _f64(cc), _f64(mc.f), _f64(gg), _f64(problem.qp),
                   _f64(qpp), _f64(problem.vmax))
        col += len(spec)
    return rows, tuple(labels), np.array(speed, bool)


def _f64(a):
    return np.ascontiguousarray(a, dtype=float)


TORQUE, ACCEL, SPEED = range(3)   # the row kinds of _model_rows and _fill_rows


def _lines(curve):
    """curve.segment_lines() as floats, or (None, None) where not curve.is_concave(): the same
    arithmetic in plain floats (a few points per curve: numpy's call overhead was most of the
    rows' build time at N = 527)."""
    w = [float(v) for v in curve.speed]
    T = [float(v) for v in curve.torque]
    b = [(T[i + 1] - T[i]) / (w[i + 1] - w[i]) for i in range(len(w) - 1)]
    tol = 1e-12 * max(1.0, max(abs(v) for v in b))
    if not all(b[i + 1] - b[i] <= tol for i in range(len(b) - 1)):
        return None, None
    return [T[i] - b[i] * w[i] for i in range(len(b))], b


def _close(x, y):
    """np.isclose(x, y) of two floats (rtol 1e-5, atol 1e-8)."""
    return abs(x - y) <= 1e-8 + 1e-5 * abs(y)


def _model_rows(problem, mc, suffix, path_rows, labels, speed):
    """The columns of one model (module docstring of _point_rows) as (kind, joint, sign, scale,
    a, b) (a, b: the torque-speed line; for ACCEL the scale 1 / qdd_max), their labels and speed
    flags appended to `labels` and `speed`."""
    out = []
    for j, curve in enumerate(mc.curves):
        a_lines, b_lines = _lines(curve)
        if a_lines is None:
            raise ProblemError(f"joint {j + 1}: the {problem.torque} torque-speed curve is not concave, "
                               "so it cannot be written as linear rows")
        for i, (a, b) in enumerate(zip(a_lines, b_lines)):
            if i > 0 and _close(a, a_lines[i - 1]) and _close(b, b_lines[i - 1]):
                continue
            sc = 1.0 / max(abs(a), 1e-12)
            for sign in (1.0, -1.0):
                out.append((TORQUE, j, sign, sc, a, b))
                labels.append(f"tau{j + 1}{'+' if sign > 0 else '-'}seg{i}{suffix}")
                speed.append(False)
        if not path_rows:
            continue
        if np.isfinite(problem.amax[j]):
            sc = 1.0 / problem.amax[j]
            for sign in (1.0, -1.0):
                out.append((ACCEL, j, sign, sc, 0.0, 0.0))
                labels.append(f"qdd{j + 1}{'+' if sign > 0 else '-'}")
                speed.append(False)
        out.append((SPEED, j, 1.0, 1.0, 0.0, 0.0))
        labels.append(f"qd{j + 1}")
        speed.append(True)
    return out


@njit(cache=True)
def _fill_rows(A, B, G, D, col0, kind, joint, coef, m, cc, f, gg, qp, qpp, vmax):
    """Columns col0.. of the (N, R) row arrays from the column list of _model_rows (coef: sign,
    scale, a, b), the arithmetic of the rows as written in the module docstring of _point_rows:
    torque  (s m, s c, s f - b |q'|, s g - a) * scale; acceleration (s q', s q'', 0, -1) * scale;
    speed (0, q'^2 / qd_max^2, 0, -1)."""
    N = A.shape[0]
    for k in range(N):
        for r in range(kind.size):
            col = col0 + r
            j = joint[r]
            sg, sc = coef[r, 0], coef[r, 1]
            if kind[r] == 0:
                A[k, col] = sg * m[k, j] * sc
                B[k, col] = sg * cc[k, j] * sc
                G[k, col] = (sg * f[k, j] - coef[r, 3] * abs(qp[k, j])) * sc
                D[k, col] = (sg * gg[k, j] - coef[r, 2]) * sc
            elif kind[r] == 1:
                A[k, col] = sg * qp[k, j] * sc
                B[k, col] = sg * qpp[k, j] * sc
                G[k, col] = 0.0
                D[k, col] = -1.0
            else:
                aq = abs(qp[k, j])
                A[k, col] = 0.0
                B[k, col] = aq * aq / (vmax[j] * vmax[j])
                G[k, col] = 0.0
                D[k, col] = -1.0
