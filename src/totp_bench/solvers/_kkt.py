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
iteration costs O(N R). The interior point (slacks s, multipliers lambda, barrier mu 1e-4, then
1e-13 in one jump, fraction to the boundary, backtracking on the KKT error, else on an l1-penalty barrier
merit, a tridiagonal LDL' with a diagonal shift where H is indefinite) starts from a feasible
profile. T is scaled by (N-1)/T_start, so that each step's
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

from ..problem.constraints import StageRows
from ..problem.profile import execution_time

TAU = 0.995        # fraction to the boundary
MU0 = 1e-4         # first barrier parameter (T is scaled to O(1) per step, the rows are O(1))
MU_MIN = 1e-13
S_FLOOR = 1e-2     # the least starting slack
MAX_ITER = 300
ROUND_OFF = 64.0   # the KKT error's floor: this many eps times the magnitude of the terms (_kkt_err)
NO_TRACE = np.zeros((0, 5))   # interior_point's trace argument when no trace is wanted


# --- the rows, flat (constraints.StageRows): row m belongs to segment seg[m] ---------------------
@njit(cache=True)
def _rows_eval(y, dl, rows, c, g0, g1):
    """c_m and its partial derivatives w.r.t. y_k (g0) and y_{k+1} (g1), k = seg[m], in place."""
    seg, A, B0, G0, B1, G1, D = rows.seg, rows.alpha, rows.beta0, rows.gamma0, rows.beta1, rows.gamma1, rows.delta
    for m in range(seg.size):
        k = seg[m]
        a0, a1 = y[k], y[k + 1]
        a = A[m] * 0.5 / dl[k]
        c[m] = a * (a1 * a1 - a0 * a0) + (B0[m] * a0 + G0[m]) * a0 + (B1[m] * a1 + G1[m]) * a1 + D[m]
        g0[m] = 2.0 * (B0[m] - a) * a0 + G0[m]
        g1[m] = 2.0 * (B1[m] + a) * a1 + G1[m]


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
def _constraint_curvature(lam, dl, rows, N):
    """The diagonal of sum lambda_m Hess c_m (constant in y)."""
    seg, A, B0, B1 = rows.seg, rows.alpha, rows.beta0, rows.beta1
    dc = np.zeros(N)
    for m in range(seg.size):
        k = seg[m]
        a = A[m] / dl[k]
        dc[k] += lam[m] * (2.0 * B0[m] - a)
        dc[k + 1] += lam[m] * (2.0 * B1[m] + a)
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


@njit(cache=True, inline="always")
def _row(y0, y1, a, b0, c0, b1, c1, d, far):
    """c_m, dc/dy_k, dc/dy_{k+1} of one row (the arithmetic of _rows_eval; the far terms only
    where the rows have them: a near row's zero far terms add exactly nothing)."""
    if far:
        return (a * (y1 * y1 - y0 * y0) + (b0 * y0 + c0) * y0 + (b1 * y1 + c1) * y1 + d,
                2.0 * (b0 - a) * y0 + c0, 2.0 * (b1 + a) * y1 + c1)
    return a * (y1 * y1 - y0 * y0) + (b0 * y0 + c0) * y0 + d, 2.0 * (b0 - a) * y0 + c0, 2.0 * a * y1


@njit(cache=True)
def _objective_into(y, dl, w, grad, h):
    """_objective in place (grad, h; one division per segment): returns w T(y)."""
    N = y.size
    f = 0.0
    grad[0] = 0.0
    for k in range(N - 1):
        inv = 1.0 / (y[k] + y[k + 1])
        t = 2.0 * dl[k] * inv
        f += t
        gk = -w * t * inv
        grad[k] += gk
        grad[k + 1] = gk
        h[k] = -2.0 * gk * inv
    return w * f


@njit(cache=True)
def _kkt_err(y, grad, ptr, a, B0, G0, B1, G1, D, far, s, ds, lam, dlam, a_p, a_d, mu, ipscale, fl):
    """max(|dual residual| on the interior variables, |c + s|, |s lambda - mu|) at y, the slacks
    s + a_p ds and multipliers lam + a_d dlam, the rows evaluated at y on the fly, segment by
    segment (ptr: the rows of segment k are ptr[k]..ptr[k+1]-1). The dual residual of point k and
    the primal residual of row m are measured against their round-off floor (ROUND_OFF eps times
    the sum of the magnitudes of the terms: the dual residual's terms grow as N^2 where rows of
    both segments of k are active, and cancel), where that floor is above tol (fl = ROUND_OFF eps
    / tol): without it the interior point stalled at the floor above tol from N = 50,000 on
    (ipscale: 1 / the primal factor of each row, set at the start)."""
    N = y.size
    rp = 0.0
    rc = 0.0
    dmax = 0.0
    r1 = grad[0]
    b1 = abs(grad[0])
    for k in range(N - 1):
        r0, b0 = r1, b1
        r1 = grad[k + 1]
        b1 = abs(r1)
        y0, y1 = y[k], y[k + 1]
        for m in range(ptr[k], ptr[k + 1]):
            c, g0, g1 = _row(y0, y1, a[m], B0[m], G0[m], B1[m], G1[m], D[m], far)
            lm = lam[m] + a_d * dlam[m]
            sm = s[m] + a_p * ds[m]
            t0 = lm * g0
            t1 = lm * g1
            r0 += t0
            r1 += t1
            b0 += abs(t0)
            b1 += abs(t1)
            rp = max(rp, abs(c + sm) * ipscale[m])
            rc = max(rc, abs(sm * lm - mu))
        if k >= 1:
            den = max(1.0, fl * b0)
            if abs(r0) > dmax * den:
                dmax = abs(r0) / den
    return max(dmax, rp, rc)


@njit(cache=True)
def _merit_at(f, y, ptr, a, B0, G0, B1, G1, D, far, s, ds, a_p, mu, nu):
    """l1-penalty barrier merit f - mu sum log s + nu |c + s|_1 at y and the slacks s + a_p ds
    (the rows evaluated at y on the fly)."""
    v = f
    for k in range(y.size - 1):
        for m in range(ptr[k], ptr[k + 1]):
            c, _, _ = _row(y[k], y[k + 1], a[m], B0[m], G0[m], B1[m], G1[m], D[m], far)
            sm = s[m] + a_p * ds[m]
            v += nu * abs(c + sm) - mu * math.log(sm)
    return v


@njit(cache=True)
def _ldl_inner(d, e, shift, rhs, p, l, z):
    """_ldl of the tridiagonal matrix d_i + shift (1 + |d_i|) on i = 1..n-2, e[1:n-2] (the
    interior points), in place into p (the inverse pivots), l (same indices), with the forward
    substitution z = L^-1 rhs; returns the min pivot, -1 as soon as a pivot is not positive
    (p, l, z then incomplete)."""
    n = d.size
    pi = d[1] + shift * (1.0 + abs(d[1]))
    pmin = pi
    z[1] = rhs[1]
    for i in range(2, n - 1):
        if pi <= 0.0:
            return -1.0
        inv = 1.0 / pi
        p[i - 1] = inv
        li = e[i - 1] * inv
        l[i - 1] = li
        z[i] = rhs[i] - li * z[i - 1]
        pi = d[i] + shift * (1.0 + abs(d[i])) - li * e[i - 1]
        pmin = min(pmin, pi)
    if n > 2:
        p[n - 2] = 1.0 / pi
    return pmin


@njit(cache=True)
def interior_point(y0, dl, rows, w, tol, trace):
    """KKT point of the problem of the module docstring from y0 (y0[0], y0[-1] kept: the ends);
    w scales T to O(1) per step; trace, rows per iteration: mu, KKT error, primal and dual step, 1
    if a step lowered the KKT error (NO_TRACE for none; no default value: numba keys its disk cache
    on a default array's identity, so a default made the cache miss in every process). Returns
    (y, lam, iterations, converged). The rows must be ordered by segment (as stages() and
    select_rows give them). No allocation in the iterations: the rows are evaluated where they are
    used, segment by segment (three passes over the rows per iteration: the Newton matrix, the
    step, each trial of the line search), the work arrays allocated once."""
    N = y0.size
    seg, B0, G0, B1, G1, D = rows.seg, rows.beta0, rows.gamma0, rows.beta1, rows.gamma1, rows.delta
    M = seg.size
    a = np.empty(M)
    ptr = np.zeros(N, np.int64)          # rows of segment k: ptr[k] .. ptr[k+1]-1
    far = False
    for m in range(M):
        k = seg[m]
        if m > 0 and k < seg[m - 1]:
            raise ValueError("interior_point: the rows must be ordered by segment")
        ptr[k + 1] += 1
        a[m] = rows.alpha[m] * 0.5 / dl[k]
        if B1[m] != 0.0 or G1[m] != 0.0:
            far = True
    for k in range(N - 1):
        ptr[k + 1] += ptr[k]
    fl = ROUND_OFF * 2.220446049250313e-16 / tol
    y = y0.copy()
    yt = np.empty(N)
    grad = np.empty(N); h = np.empty(N - 1)
    gradt = np.empty(N); ht = np.empty(N - 1)
    d = np.empty(N); e = np.empty(N); rhs = np.empty(N)
    p = np.empty(N); l = np.empty(N); dy = np.zeros(N)
    s = np.empty(M); lam = np.empty(M); ipscale = np.empty(M)
    ds = np.zeros(M); dlam = np.zeros(M)
    mu = MU0
    for m in range(M):
        k = seg[m]
        a0, a1 = y[k], y[k + 1]
        c, _, _ = _row(a0, a1, a[m], B0[m], G0[m], B1[m], G1[m], D[m], far)
        s[m] = max(-c, S_FLOOR)
        lam[m] = mu / s[m]
        mag = (abs(rows.alpha[m]) * 0.5 / dl[k] * (a0 * a0 + a1 * a1) + abs(B0[m]) * a0 * a0 + abs(G0[m]) * a0
               + abs(B1[m]) * a1 * a1 + abs(G1[m]) * a1 + abs(D[m]))
        ipscale[m] = 1.0 / max(1.0, fl * mag)
    f = _objective_into(y, dl, w, grad, h)
    nu = 10.0
    err = _kkt_err(y, grad, ptr, a, B0, G0, B1, G1, D, far, s, ds, lam, dlam, 0.0, 0.0, mu, ipscale, fl)
    for it in range(MAX_ITER):
        if err <= max(10.0 * mu, tol):
            if mu <= MU_MIN and err <= tol:
                return y, lam, it, True
            mu = MU_MIN     # one jump: measured faster than 0.2 mu or mu^1.5 steps (bench_exact.py cases)
            err = _kkt_err(y, grad, ptr, a, B0, G0, B1, G1, D, far, s, ds, lam, dlam, 0.0, 0.0, mu, ipscale, fl)
            continue
        # the tridiagonal Newton matrix (H + sum lambda Hess c + J' Sigma J) on y_1..y_{N-2}
        d1 = 0.0
        r1 = -grad[0]
        for k in range(N - 1):
            d0, r0 = d1, r1
            d1 = 0.0
            r1 = -grad[k + 1]
            ek = h[k]
            y0, y1 = y[k], y[k + 1]
            for m in range(ptr[k], ptr[k + 1]):
                am = a[m]
                c, g0, g1 = _row(y0, y1, am, B0[m], G0[m], B1[m], G1[m], D[m], far)
                lm = lam[m]
                inv = 1.0 / s[m]
                sig = lm * inv
                q = sig * (c + s[m]) + mu * inv
                d0 += lm * (2.0 * B0[m] - 2.0 * am) + sig * g0 * g0
                if far:
                    d1 += lm * (2.0 * B1[m] + 2.0 * am) + sig * g1 * g1
                else:
                    d1 += lm * (2.0 * am) + sig * g1 * g1
                ek += sig * g0 * g1
                r0 -= g0 * q
                r1 -= g1 * q
            d[k] = d0 + (h[k - 1] + h[k] if k >= 1 else h[k])
            e[k] = ek
            rhs[k] = r0
        d[N - 1] = d1 + h[N - 2]
        rhs[N - 1] = r1
        pmin = _ldl_inner(d, e, 0.0, rhs, p, l, dy)
        shift = 0.0
        for _ in range(80):                       # inertia correction: H may be indefinite
            if pmin > 0.0:
                break
            shift = 1e-10 if shift == 0.0 else 4.0 * shift
            pmin = _ldl_inner(d, e, shift, rhs, p, l, dy)
        if N > 2:                                 # dy on the interior points (dy[0] = dy[N-1] = 0)
            dy[N - 2] *= p[N - 2]
            for i in range(N - 3, 0, -1):
                dy[i] = dy[i] * p[i] - l[i] * dy[i + 1]
        ap = 1.0
        ad = 1.0
        for k in range(N - 1):
            y0, y1, dy0, dy1 = y[k], y[k + 1], dy[k], dy[k + 1]
            if k >= 1 and dy0 < 0.0:              # fraction to the boundary: y > 0
                ap = min(ap, -TAU * y0 / dy0)
            for m in range(ptr[k], ptr[k + 1]):
                c, g0, g1 = _row(y0, y1, a[m], B0[m], G0[m], B1[m], G1[m], D[m], far)
                jd = g0 * dy0 + g1 * dy1
                sm, lm = s[m], lam[m]
                inv = 1.0 / sm
                dsm = -(c + sm) - jd
                dlm = lm * inv * (jd + c + sm) - lm + mu * inv
                ds[m] = dsm
                dlam[m] = dlm
                if dsm < 0.0:                     # fraction to the boundary: s, lambda, y > 0
                    ap = min(ap, -TAU * sm / dsm)
                if dlm < 0.0:
                    ad = min(ad, -TAU * lm / dlm)
        # backtracking on the KKT error (primal and dual step scaled together): the first step
        # that lowers it is taken; if none does in 8 halvings, backtracking on the l1-penalty
        # barrier merit from the full step
        lowered = False
        a_p, a_d = ap, ad
        err_t = err
        ft = f
        for _ in range(8):
            for k in range(N):
                yt[k] = y[k] + a_p * dy[k]
            ft = _objective_into(yt, dl, w, gradt, ht)
            err_t = _kkt_err(yt, gradt, ptr, a, B0, G0, B1, G1, D, far, s, ds, lam, dlam, a_p, a_d, mu, ipscale, fl)
            if err_t <= (1.0 - 1e-4 * a_p) * err:
                lowered = True
                break
            a_p *= 0.5
            a_d *= 0.5
        if lowered:
            ap, ad = a_p, a_d
        else:
            top = -math.inf
            for m in range(M):
                top = max(top, lam[m] + ad * dlam[m])
            nu = max(nu, 1.1 * top + 1.0)
            m0 = _merit_at(f, y, ptr, a, B0, G0, B1, G1, D, far, s, ds, 0.0, mu, nu)
            for k in range(N):
                yt[k] = y[k] + ap * dy[k]
            ft = _objective_into(yt, dl, w, gradt, ht)
            for _ in range(30):
                if _merit_at(ft, yt, ptr, a, B0, G0, B1, G1, D, far, s, ds, ap, mu, nu) <= m0 + 1e-12 * abs(m0):
                    break
                ap *= 0.5
                for k in range(N):
                    yt[k] = y[k] + ap * dy[k]
                ft = _objective_into(yt, dl, w, gradt, ht)
            err_t = _kkt_err(yt, gradt, ptr, a, B0, G0, B1, G1, D, far, s, ds, lam, dlam, ap, ad, mu, ipscale, fl)
        if it < trace.shape[0]:
            trace[it, 0], trace[it, 1], trace[it, 2], trace[it, 3], trace[it, 4] = mu, err, ap, ad, lowered
        y, yt = yt, y
        for m in range(M):
            s[m] += ap * ds[m]
            lam[m] += ad * dlam[m]
        f = ft
        grad, gradt = gradt, grad
        h, ht = ht, h
        err = err_t
    return y, lam, MAX_ITER, False


@njit(cache=True)
def lagrangian_bound(y, lam, lo, hi, dl, w, rows):
    """(certified lower bound on w T over every feasible profile, convex) for the multipliers lam,
    by the argument of the module docstring on the box [lo, hi] (hi >= y is used for the curvature).
    convex = False when the Lagrangian's Hessian is not PSD on the box (no bound then: -inf)."""
    N = y.size
    top = np.maximum(hi, y)
    _, _, h = _objective(top, dl, w)
    d = _constraint_curvature(lam, dl, rows, N)
    e = np.zeros(N - 1)
    for k in range(N - 1):
        d[k] += h[k]
        d[k + 1] += h[k]
        e[k] += h[k]
    if N > 2:
        _, _, pmin = _ldl(d[1:N - 1].copy(), e[1:N - 2].copy())
        if pmin < 0.0:
            return -math.inf, False
    f, grad, _ = _objective(y, dl, w)
    seg = rows.seg
    M = seg.size
    c = np.empty(M); g0 = np.empty(M); g1 = np.empty(M)
    _rows_eval(y, dl, rows, c, g0, g1)
    L = f
    gl = grad.copy()
    for m in range(M):
        k = seg[m]
        L += lam[m] * c[m]
        gl[k] += lam[m] * g0[m]
        gl[k + 1] += lam[m] * g1[m]
    for k in range(1, N - 1):
        width = max(top[k] - y[k], y[k] - min(lo[k], y[k]))
        L -= abs(gl[k]) * width
    return L, True


# --- the problem's rows in the stage form above (constraints.StageRows), from the point rows ------
@njit(cache=True, inline="always")
def _point_row(k, r, y0, y1, dl, A, B, G, D, Ab, Bb, Gb, Db, far_part):
    """c of row r of segment k of stages() from the point rows, with _rows_eval's arithmetic
    (bit for bit): the near row of point k (far_part False) or the far row of point k+1 (True)."""
    if far_part:
        a = Ab[k + 1, r] * 0.5 / dl[k]
        c, _, _ = _row(y0, y1, a, 0.0, 0.0, Bb[k + 1, r], Gb[k + 1, r], Db[k + 1, r], True)
        return c
    a = A[k, r] * 0.5 / dl[k]
    c, _, _ = _row(y0, y1, a, B[k, r], G[k, r], 0.0, 0.0, D[k, r], False)
    return c


@njit(cache=True)
def select_rows(profiles, dl, A, B, G, D, Ab, Bb, Gb, Db, far, margin):
    """The rows of stages() near active: (seg, [alpha, beta0, gamma0, beta1, gamma1, delta]) of
    the rows with c > -margin[k] (per segment k) at any profile (the rows of `profiles`), in the
    order of stages(), straight from the point rows (constraints.point_rows, (N, R) each; Ab..
    the rows behind, read only with far) without building the full stage arrays. Dropping the
    others is exact for the certificate (their multiplier is 0) as long as the final profile
    holds every row, which polish checks (max_point_rows)."""
    P, N = profiles.shape
    R = A.shape[1]
    parts = 2 if far else 1
    keep = np.zeros((N - 1) * parts * R, np.bool_)
    n = 0
    for k in range(N - 1):
        for part in range(parts):
            for r in range(R):
                j = (k * parts + part) * R + r
                for q in range(P):
                    if _point_row(k, r, profiles[q, k], profiles[q, k + 1], dl, A, B, G, D, Ab, Bb, Gb, Db,
                                  part == 1) > -margin[k]:
                        keep[j] = True
                        n += 1
                        break
    seg = np.empty(n, np.int64)
    out = np.zeros((6, n))
    i = 0
    for k in range(N - 1):
        for part in range(parts):
            for r in range(R):
                if not keep[(k * parts + part) * R + r]:
                    continue
                seg[i] = k
                if part == 0:
                    out[0, i], out[1, i], out[2, i], out[5, i] = A[k, r], B[k, r], G[k, r], D[k, r]
                else:
                    out[0, i], out[3, i], out[4, i], out[5, i] = Ab[k + 1, r], Bb[k + 1, r], Gb[k + 1, r], Db[k + 1, r]
                i += 1
    return seg, out


@njit(cache=True)
def max_point_rows(y, dl, A, B, G, D, Ab, Bb, Gb, Db, far):
    """The largest c_m(y) over every row of stages() (rows are O(1); <= 0 for a feasible
    profile), straight from the point rows (as select_rows)."""
    N = y.size
    R = A.shape[1]
    v = -math.inf
    for k in range(N - 1):
        for part in range(2 if far else 1):
            for r in range(R):
                v = max(v, _point_row(k, r, y[k], y[k + 1], dl, A, B, G, D, Ab, Bb, Gb, Db, part == 1))
    return v if (N - 1) * R > 0 else 0.0


MARGIN = 0.1     # polish keeps the rows within this of active (rows are O(1)) ...
WIDE = 3         # ... and every row within this many segments of a segment the caller names (near)


def polish(problem, sd_start, hi, lo=None, tol=1e-12, margin=MARGIN, near=None):
    """Interior point from sd_start on the rows near active (c > -margin at sd_start; every row of
    the segments within WIDE of a segment where `near` (a mask of the N-1 segments, optional) is
    true: where the caller expects the optimum to leave sd_start, e.g. reachability's unproven
    greedy steps; while the result violates a dropped row, again with the rows near active at
    that result too: dropping rows is exact, only slower where it takes another round), and the
    certificate on the box [lo, hi] (lo = 0 by default). Returns dict(sd, T, converged,
    iterations, T_lower_bound (nan without a certificate), convex, max_violation over every row,
    box_bound: T of the box's top, the loose bound every feasible profile respects)."""
    s = problem.s
    dl = np.diff(s)
    cons = problem.constraints
    A, B, G, D = cons.point_rows("ahead")[:4]
    far = bool(cons.far)
    Ab, Bb, Gb, Db = cons.point_rows("behind")[:4] if far else (A, B, G, D)
    y0 = np.ascontiguousarray(sd_start, dtype=float)
    w = (problem.N - 1) / execution_time(s, y0)
    margins = np.full(problem.N - 1, float(margin))
    if near is not None:
        for k in np.flatnonzero(near):
            margins[max(0, k - WIDE):k + WIDE + 1] = math.inf
    profiles = [y0]
    for _ in range(4):
        seg, cols = select_rows(np.stack(profiles), dl, A, B, G, D, Ab, Bb, Gb, Db, far, margins)
        red = StageRows(seg, *cols)
        y, lam, it, ok = interior_point(y0, dl, red, w, tol, NO_TRACE)
        viol = max_point_rows(y, dl, A, B, G, D, Ab, Bb, Gb, Db, far)
        if not ok or viol <= 1e-9:
            break
        profiles.append(y)
    hi = np.asarray(hi, float)
    box = execution_time(s, hi)        # T of the box's top: a bound too, a loose one
    out = dict(sd=y, T=execution_time(s, y), converged=bool(ok), iterations=int(it), T_lower_bound=float("nan"),
               convex=False, max_violation=viol, box_bound=box)
    if ok:
        lo = np.zeros(problem.N) if lo is None else np.asarray(lo, float)
        bound, convex = lagrangian_bound(y, lam, lo, hi, dl, w, red)
        out["convex"] = bool(convex)
        if convex:
            out["T_lower_bound"] = float(bound / w)
    return out
