"""The exact optimum of the discrete problem where a greedy pass cannot prove its profile
optimal: a primal-dual interior point on the canonical rows in y = sd, and a Lagrangian
certificate of global optimality.

Problem (paper eqs. 16-17, methods.md section 2), in y_k = sd_k with y_0 = y_{N-1} = 0:
    minimise  T(y) = sum_k 2 Delta_k / (y_k + y_{k+1})
    subject to c_kr(y) = alpha_kr (y_{k+1}^2 - y_k^2) / (2 Delta_k) + beta0_kr y_k^2 + gamma0_kr y_k
               + beta1_kr y_{k+1}^2 + gamma1_kr y_{k+1} + delta_kr <= 0 for every row r of segment k.
Collocation rows (every limit at (s_k, sd_k, u_k)) have beta1 = gamma1 = 0; the interpolation
scheme adds each segment's far-end rows (u_k at s_{k+1}, beta0 = gamma0 = 0). Every row touches
(y_k, y_{k+1}) only, so the Newton matrix H + J' diag(lambda/s) J is tridiagonal and one
iteration costs O(N R). The interior point (slacks s, multipliers lambda, barrier mu from 1e-4
to 1e-13, fraction to the boundary, a full step whenever it lowers the KKT error, else
backtracking on an l1-penalty barrier merit, a tridiagonal LDL' with a diagonal shift where H is
indefinite) starts from a feasible profile. T is scaled by (N-1)/T_start, so that each step's
term is O(1) like the rows: with T scaled to O(1) in total the barrier swamped the objective at
N = 527 and the method stalled.

Certificate (why the result is the global optimum, not only a KKT point): every c_kr is a
quadratic with a constant, diagonal Hessian, and every feasible profile lies in a box
B = [lo_k, hi_k] (lo = 0 or the controllable sets' lower ends; hi: a pointwise upper bound on
every feasible profile). On B the Hessian of T is bounded below (Loewner order) by its value at
the box's top, a sum of rank-one terms 4 Delta_k/(y_k + y_{k+1})^3 [1 1; 1 1] that shrink as y
grows. If M = Hess T(hi) + sum lambda_kr Hess c_kr is positive semidefinite (a tridiagonal LDL'
with no negative pivot), the Lagrangian L(y) = T(y) + lambda' c(y) is convex on B, and for every
feasible y (lambda >= 0, c(y) <= 0):
    T(y) >= L(y) >= L(y*) + grad L(y*)'(y - y*) >= L(y*) - sum_k |grad_k L(y*)| width_k(B),
a certified lower bound on the optimum. At a converged KKT point it equals T(y*) to round-off
(complementary slackness): measured 3e-12 relative on the reference (527 selective) and on the
PUMA 60-point corner case. M can fail to be PSD where the profile turns from braking to
accelerating on short segments (the two rows' a/Delta curvatures add up negative): then the
KKT point is kept but not called optimal (reference, 2000 uniform points: one point)."""

import math

import numpy as np
from numba import njit

TAU = 0.995        # fraction to the boundary
MU0 = 1e-4
MU_MIN = 1e-13
MAX_ITER = 300


@njit(cache=True)
def _rows_eval(y, dl, rows, c, g0, g1):
    """c (N-1, R) and its partial derivatives w.r.t. y_k (g0) and y_{k+1} (g1), in place."""
    A, B0, G0, B1, G1, D = rows
    N1, R = A.shape
    for k in range(N1):
        a0, a1 = y[k], y[k + 1]
        h = 0.5 / dl[k]
        for r in range(R):
            a = A[k, r] * h
            c[k, r] = (a * (a1 * a1 - a0 * a0) + (B0[k, r] * a0 + G0[k, r]) * a0
                       + (B1[k, r] * a1 + G1[k, r]) * a1 + D[k, r])
            g0[k, r] = 2.0 * (B0[k, r] - a) * a0 + G0[k, r]
            g1[k, r] = 2.0 * (B1[k, r] + a) * a1 + G1[k, r]


@njit(cache=True)
def _objective(y, dl, w):
    """w T(y), its gradient, and the coefficients h_k = w 4 Delta_k / (y_k + y_{k+1})^3."""
    N = y.size
    f = 0.0
    grad = np.zeros(N)
    h = np.empty(N - 1)
    for k in range(N - 1):
        sm = y[k] + y[k + 1]
        f += 2.0 * dl[k] / sm
        gk = -2.0 * w * dl[k] / (sm * sm)
        grad[k] += gk
        grad[k + 1] += gk
        h[k] = w * 4.0 * dl[k] / (sm * sm * sm)
    return w * f, grad, h


@njit(cache=True)
def _constraint_curvature(lam, dl, rows):
    """The diagonal of sum lambda_kr Hess c_kr (constant in y)."""
    A, B0, G0, B1, G1, D = rows
    N1, R = A.shape
    dc = np.zeros(N1 + 1)
    for k in range(N1):
        for r in range(R):
            a = A[k, r] / dl[k]
            dc[k] += lam[k, r] * (2.0 * B0[k, r] - a)
            dc[k + 1] += lam[k, r] * (2.0 * B1[k, r] + a)
    return dc


@njit(cache=True)
def _ldl(d, e):
    """LDL' of the tridiagonal matrix (diagonal d, off-diagonal e): (pivots, l, min pivot);
    min pivot -1 as soon as a pivot is not positive."""
    n = d.size
    p = np.empty(n)
    l = np.zeros(max(n - 1, 0))
    p[0] = d[0]
    pmin = p[0]
    for i in range(1, n):
        if p[i - 1] <= 0.0:
            return p, l, -1.0
        l[i - 1] = e[i - 1] / p[i - 1]
        p[i] = d[i] - l[i - 1] * e[i - 1]
        pmin = min(pmin, p[i])
    return p, l, pmin


@njit(cache=True)
def _ldl_solve(p, l, b):
    n = b.size
    z = b.copy()
    for i in range(1, n):
        z[i] -= l[i - 1] * z[i - 1]
    for i in range(n):
        z[i] /= p[i]
    for i in range(n - 2, -1, -1):
        z[i] -= l[i] * z[i + 1]
    return z


@njit(cache=True)
def _kkt_error(grad, c, g0, g1, s, lam, mu):
    """max(|dual residual| on the interior variables, |c + s|, |s lambda - mu|)."""
    N = grad.size
    N1, R = c.shape
    rd = grad.copy()
    rp = 0.0
    rc = 0.0
    for k in range(N1):
        for r in range(R):
            rd[k] += lam[k, r] * g0[k, r]
            rd[k + 1] += lam[k, r] * g1[k, r]
            rp = max(rp, abs(c[k, r] + s[k, r]))
            rc = max(rc, abs(s[k, r] * lam[k, r] - mu))
    return max(np.max(np.abs(rd[1:N - 1])), rp, rc)


@njit(cache=True)
def _merit(f, c, s, mu, nu):
    """l1-penalty barrier merit f - mu sum log s + nu |c + s|_1."""
    v = f
    N1, R = c.shape
    for k in range(N1):
        for r in range(R):
            v += nu * abs(c[k, r] + s[k, r]) - mu * math.log(s[k, r])
    return v


@njit(cache=True)
def interior_point(y0, dl, rows, w, tol):
    """KKT point of the problem of the module docstring from y0 (y0[0], y0[-1] kept: the ends);
    w scales T to O(1) per step. Returns (y, lam, iterations, converged)."""
    N = y0.size
    N1, R = rows[0].shape
    y = y0.copy()
    c = np.empty((N1, R)); g0 = np.empty((N1, R)); g1 = np.empty((N1, R))
    ct = np.empty((N1, R)); g0t = np.empty((N1, R)); g1t = np.empty((N1, R))
    _rows_eval(y, dl, rows, c, g0, g1)
    f, grad, h = _objective(y, dl, w)
    mu = MU0
    s = np.maximum(-c, 1e-2)
    lam = mu / s
    nu = 10.0
    for it in range(MAX_ITER):
        err = _kkt_error(grad, c, g0, g1, s, lam, mu)
        if err <= max(10.0 * mu, tol):
            if mu <= MU_MIN and err <= tol:
                return y, lam, it, True
            mu = max(MU_MIN, min(0.2 * mu, mu ** 1.5))
            continue
        # the tridiagonal Newton matrix (H + J' Sigma J) on y_1..y_{N-2}
        dc = _constraint_curvature(lam, dl, rows)
        d = dc.copy()
        e = np.zeros(N - 1)
        rhs = -grad
        for k in range(N - 1):
            d[k] += h[k]
            d[k + 1] += h[k]
            e[k] += h[k]
        for k in range(N1):
            for r in range(R):
                sig = lam[k, r] / s[k, r]
                d[k] += sig * g0[k, r] * g0[k, r]
                d[k + 1] += sig * g1[k, r] * g1[k, r]
                e[k] += sig * g0[k, r] * g1[k, r]
                q = sig * (c[k, r] + s[k, r]) + mu / s[k, r]
                rhs[k] -= g0[k, r] * q
                rhs[k + 1] -= g1[k, r] * q
        dd = d[1:N - 1].copy()
        ee = e[1:N - 2].copy()
        scale = 1.0 + np.abs(dd)
        p, l, pmin = _ldl(dd, ee)
        shift = 0.0
        for _ in range(80):                       # inertia correction: H may be indefinite
            if pmin > 0.0:
                break
            shift = 1e-10 if shift == 0.0 else 4.0 * shift
            p, l, pmin = _ldl(dd + shift * scale, ee)
        dy = np.zeros(N)
        dy[1:N - 1] = _ldl_solve(p, l, rhs[1:N - 1])
        ds = np.empty((N1, R))
        dlam = np.empty((N1, R))
        ap = 1.0
        ad = 1.0
        for k in range(N1):
            for r in range(R):
                jd = g0[k, r] * dy[k] + g1[k, r] * dy[k + 1]
                ds[k, r] = -(c[k, r] + s[k, r]) - jd
                dlam[k, r] = lam[k, r] / s[k, r] * (jd + c[k, r] + s[k, r]) - lam[k, r] + mu / s[k, r]
                if ds[k, r] < 0.0:                # fraction to the boundary: s, lambda, y > 0
                    ap = min(ap, -TAU * s[k, r] / ds[k, r])
                if dlam[k, r] < 0.0:
                    ad = min(ad, -TAU * lam[k, r] / dlam[k, r])
        for k in range(1, N - 1):
            if dy[k] < 0.0:
                ap = min(ap, -TAU * y[k] / dy[k])
        # a step that lowers the KKT error is taken (Newton on the perturbed KKT system);
        # otherwise backtracking on the l1-penalty barrier merit
        lam_t = lam + ad * dlam
        yt = y + ap * dy
        _rows_eval(yt, dl, rows, ct, g0t, g1t)
        ft, gradt, ht = _objective(yt, dl, w)
        if _kkt_error(gradt, ct, g0t, g1t, s + ap * ds, lam_t, mu) > 0.99 * err:
            nu = max(nu, 1.1 * np.max(lam_t) + 1.0)
            m0 = _merit(f, c, s, mu, nu)
            for _ in range(30):
                if _merit(ft, ct, s + ap * ds, mu, nu) <= m0 + 1e-12 * abs(m0):
                    break
                ap *= 0.5
                yt = y + ap * dy
                _rows_eval(yt, dl, rows, ct, g0t, g1t)
                ft, gradt, ht = _objective(yt, dl, w)
        y = yt
        s = s + ap * ds
        lam = lam_t
        c, ct = ct, c
        g0, g0t = g0t, g0
        g1, g1t = g1t, g1
        f, grad, h = ft, gradt, ht
    return y, lam, MAX_ITER, False


@njit(cache=True)
def lagrangian_bound(y, lam, lo, hi, dl, w, rows):
    """(certified lower bound on w T over every feasible profile, convex) for the multipliers lam,
    by the argument of the module docstring on the box [lo, hi] (hi >= y is used for the curvature).
    convex = False when the Lagrangian's Hessian is not PSD on the box (no bound then: -inf)."""
    N = y.size
    top = np.maximum(hi, y)
    _, _, h = _objective(top, dl, w)
    dc = _constraint_curvature(lam, dl, rows)
    d = np.zeros(N)
    e = np.zeros(N - 1)
    for k in range(N - 1):
        d[k] += h[k]
        d[k + 1] += h[k]
        e[k] += h[k]
    for k in range(N):
        d[k] += dc[k]
    if N > 2:
        _, _, pmin = _ldl(d[1:N - 1].copy(), e[1:N - 2].copy())
        if pmin < 0.0:
            return -math.inf, False
    f, grad, _ = _objective(y, dl, w)
    N1, R = rows[0].shape
    c = np.empty((N1, R)); g0 = np.empty((N1, R)); g1 = np.empty((N1, R))
    _rows_eval(y, dl, rows, c, g0, g1)
    L = f
    gl = grad.copy()
    for k in range(N1):
        for r in range(R):
            L += lam[k, r] * c[k, r]
            gl[k] += lam[k, r] * g0[k, r]
            gl[k + 1] += lam[k, r] * g1[k, r]
    for k in range(1, N - 1):
        width = max(top[k] - y[k], y[k] - min(lo[k], y[k]))
        L -= abs(gl[k]) * width
    return L, True


# --- the problem's rows in the stage form above --------------------------------------------
def stage_rows(problem, near=None):
    """(alpha, beta0, gamma0, beta1, gamma1, delta) of every segment k < N-1 (module docstring):
    the collocation rows of point k, plus for the interpolation scheme the far-end rows (the
    coefficients of segment k at s_{k+1}, DiscreteProblem.rows(side="behind"))."""
    A, B, G, D = (near or problem.rows())[:4]       # near: problem.rows() when the caller has it
    A, B, G, D = (np.ascontiguousarray(z[:-1]) for z in (A, B, G, D))
    Z = np.zeros_like(A)
    if not problem.interpolation:
        return (A, B, G, Z, Z, D)
    Ab, Bb, Gb, Db, _ = problem.rows(side="behind")
    Ab, Bb, Gb, Db = (np.ascontiguousarray(z[1:]) for z in (Ab, Bb, Gb, Db))
    cat = lambda a, b: np.ascontiguousarray(np.concatenate([a, b], axis=1))
    return (cat(A, Ab), cat(B, Z), cat(G, Z), cat(Z, Bb), cat(Z, Gb), cat(D, Db))


def max_violation(y, dl, rows):
    """The largest c_kr(y) (rows are O(1)): <= 0 for a feasible profile."""
    N1, R = rows[0].shape
    c = np.empty((N1, R)); g0 = np.empty((N1, R)); g1 = np.empty((N1, R))
    _rows_eval(np.ascontiguousarray(y, dtype=float), dl, rows, c, g0, g1)
    return float(c.max()) if c.size else 0.0


def near_rows(rows, dl, profiles, margin):
    """The rows within `margin` of active (c > -margin, rows are O(1)) at any of the profiles,
    packed per segment and padded with inert rows (c = -1). Dropping the others is exact for the
    certificate (their multiplier is 0) as long as the final profile holds every row, which
    polish checks."""
    A = rows[0]
    N1, R = A.shape
    keep = np.zeros((N1, R), bool)
    c = np.empty((N1, R)); g0 = np.empty((N1, R)); g1 = np.empty((N1, R))
    for y in profiles:
        _rows_eval(np.ascontiguousarray(y, dtype=float), dl, rows, c, g0, g1)
        keep |= c > -margin
    width = max(1, int(keep.sum(1).max()))
    order = np.argsort(~keep, axis=1, kind="stable")[:, :width]
    kept = np.take_along_axis(keep, order, 1)
    out = [np.ascontiguousarray(np.where(kept, np.take_along_axis(z, order, 1), 0.0)) for z in rows[:5]]
    out.append(np.ascontiguousarray(np.where(kept, np.take_along_axis(rows[5], order, 1), -1.0)))
    return tuple(out)


def polish(problem, sd_start, hi, lo=None, tol=1e-12, margin=0.6, near=None):
    """Interior point from sd_start on the rows near active (near_rows; while the result
    violates a dropped row, again with the rows near active at that result too), and the certificate on the box [lo, hi] (lo = 0 by
    default). Returns dict(sd, T, converged, iterations, T_lower_bound (nan without a
    certificate), convex, max_violation over every row)."""
    s = problem.s
    dl = np.diff(s)
    rows = stage_rows(problem, near)
    y0 = np.ascontiguousarray(sd_start, dtype=float)
    T0 = float(np.sum(2.0 * dl / (y0[:-1] + y0[1:])))
    w = (problem.N - 1) / T0
    profiles = [y0]
    for _ in range(4):
        red = near_rows(rows, dl, profiles, margin)
        y, lam, it, ok = interior_point(y0, dl, red, w, tol)
        viol = max_violation(y, dl, rows)
        if not ok or viol <= 1e-9:
            break
        profiles.append(y)
    T = float(np.sum(2.0 * dl / (y[:-1] + y[1:])))
    out = dict(sd=y, T=T, converged=bool(ok), iterations=int(it), T_lower_bound=float("nan"),
               convex=False, max_violation=viol)
    if ok:
        lo = np.zeros(problem.N) if lo is None else np.asarray(lo, float)
        bound, convex = lagrangian_bound(y, lam, lo, np.asarray(hi, float), dl, w, red)
        out["convex"] = bool(convex)
        if convex:
            out["T_lower_bound"] = float(bound / w)
    return out
