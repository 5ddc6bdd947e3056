"""Verscheure's SOCP of one set of rows (solvers/socp.py explains the program), written directly
in Clarabel's conic form and solved by Clarabel; the assembled programs are kept in a cache
(caches.py) keyed by the rows' fingerprint, so repeated solves and every SCP iteration only
refill the entries that depend on the tangent coefficients (t0, t1).
socp_solution is the whole SOCP solve with its status: socp's algorithm, and scp's start.

The conic form (Clarabel: minimise q'x subject to A x + s = h, s in a product of cones; no
quadratic term, P = 0) in the variables x = [b_1..b_{N-2} | c_1..c_{N-2} | e_0..e_{K-1}], K = N-1.
b_0 = b_{N-1} = 0 and so c_0 = c_{N-1} = 0 are not variables: their terms vanish (as equalities,
they would hold the cones c_0^2 <= b_0 at their apex, and Clarabel stalls there: AlmostSolved).

    minimise   sum_k 2 Delta_k e_k                          (T of the profile at the optimum)
    nonnegative cone   b_k <= sd_max_k^2 (finite limits), -c_k <= 0          (interior points)
                       the rows alpha u_seg + (beta + g_bound t1) b_pt + g_exact c_pt
                            <= -delta - g_bound t0,  u_seg = (b_{seg+1} - b_seg) / (2 Delta_seg)
    SOC(3), each interior point k   (b_k + 1, b_k - 1, 2 c_k):  c_k^2 <= b_k, so c_k <= sqrt(b_k)
    SOC(3), each segment k          (e_k + y_k, e_k - y_k, 2),  y_k = c_k + c_{k+1}:
                                    e_k y_k >= 1, e_k >= 0, so e_k >= 1 / (c_k + c_{k+1})

(the rotated cone u v >= w^2, u, v >= 0 written as the SOC (u + v, u - v, 2 w); g_exact = gamma
<= 0 multiplies c exactly, g_bound = gamma > 0 the bound t0 + t1 b, solvers/socp.py). Every row
has a few entries, so the data are O(N) and so are Clarabel's KKT system and its factor (the
variables of neighbouring points only are coupled). The cvxpy model this replaces, with t0, t1
as Parameters multiplied into the rows, needed memory growing as N^1.9 in its DPP compile
(18.7 GB at N = 10,000; issue 23, benchmarks/bench_socp_memory.py).

The only entries that depend on (t0, t1) are those of the approximated rows: the coefficient of
b_pt in A (beta + gamma t1, its slot shared with beta's) and the bound in h (-delta - gamma t0).
Their slots in A's CSC data are found once; a solve refills them and sets up a new Clarabel
solver (its equilibration and factorisation are those of the new data: a cold solve)."""

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from ..caches import Cache
from ..errors import ProblemError
from ..problem.row_blocks import Rows
from ._rows import locate_infeasibility, make_feasible, tangent_bound
from .base import Solution, failed

SOLVED = "Solved"
INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible")
# Clarabel's raw statuses whose x is a (possibly inaccurate) primal point, returned for the exact-row
# check (as cvxpy's accept_unknown did); the others (infeasibility certificates, NumericalError,
# Unsolved) return no point
WITH_POINT = ("Solved", "AlmostSolved", "InsufficientProgress", "MaxIterations", "MaxTime")
COMPILED = Cache("compiled SOCPs", "the conic data (Clarabel's A, h, q, cones) of one set of rows (socp, scp)",
                 "one timed solve (per_solve); filled by socp and scp, a hit skips the assembly (O(N): about "
                 "0.01 s at N = 527): scp's iterations and casadi's warm start reuse it", 8, per_solve=True)


def _csc_pattern(rows: np.ndarray, cols: np.ndarray, shape) -> tuple:
    """The CSC pattern of the entries (rows[i], cols[i]), duplicates merged: (indptr, indices,
    slot), slot[i] the position of entry i in the data array, so that
    data = np.bincount(slot, weights=values) sums the values of each position."""
    m, n = shape
    keys, slot = np.unique(cols.astype(np.int64) * m + rows, return_inverse=True)   # column-major order
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(keys // m, minlength=n), out=indptr[1:])
    return indptr, (keys % m).astype(np.int64), slot


@dataclass
class ConvexResult:
    b: np.ndarray | None     # None when Clarabel returned no primal point
    status: str              # Clarabel's raw status
    iterations: int


class ConvexModel:
    """The SOCP of one problem in Clarabel's conic form (module docstring), assembled once. A
    solve takes the coefficients (t0, t1) (one pair per row block, M) of the upper bound
    sqrt(b_pt) <= t0_i + t1_i b_pt used in the gamma > 0 entries of block i (pt = rows.pt[i])."""

    def __init__(self, rows: Rows):
        N = rows.N
        K = N - 1
        M, R = rows.shape
        ds2 = 2.0 * np.diff(rows.s)
        # the columns: b and c of the interior points 1..N-2, then e; b = c = 0 at the fixed ends are
        # not variables (a cone held at its apex by b_0 = 0 stalls the interior point: AlmostSolved)
        col_b = np.concatenate([[-1], np.arange(N - 2), [-1]])        # -1: fixed at 0, the entry is dropped
        col_c = np.where(col_b >= 0, col_b + (N - 2), -1)
        col_e = 2 * (N - 2) + np.arange(K)
        self.N, self.n = N, 2 * (N - 2) + K
        inner = np.arange(1, N - 1)
        # at a fixed point (b = 0) the gamma term is exactly 0 (and so is c there)
        mask = rows.approximated
        g_exact = np.where(mask | rows.fixed[:, None], 0.0, np.minimum(rows.gamma, 0.0))
        g_bound = np.where(mask, rows.gamma, 0.0)

        # the entries (row, column, value) of A, cone by cone; `r` counts the rows, h is the constant vector
        ent_r, ent_c, ent_v, h = [], [], [], []

        def add(i, j, v):
            shape = np.broadcast_shapes(np.shape(i), np.shape(j), np.shape(v))
            i, j, v = (np.broadcast_to(arr, shape).ravel() for arr in (i, j, v))
            keep = j >= 0                    # entries of the fixed b_0, b_{N-1}, c_0, c_{N-1}: zero terms
            ent_r.append(i[keep].astype(np.int64))
            ent_c.append(j[keep].astype(np.int64))
            ent_v.append(v[keep].astype(float))

        # nonnegative cone (h - A x >= 0): the speed limits b_k <= sd_max_k^2 (an infinite limit has no row) ...
        lim = inner[np.isfinite(rows.sd_max[inner])]
        r = 0
        add(r + np.arange(lim.size), col_b[lim], 1.0)
        h.append(rows.sd_max[lim] ** 2)
        r += lim.size
        # ... c_k >= 0 ...
        add(r + np.arange(N - 2), col_c[inner], -1.0)
        h.append(np.zeros(N - 2))
        r += N - 2
        # ... and the rows, row (i, j) at r + i R + j: alpha_ij u_seg + (beta_ij + g_bound_ij t1_i) b_pt
        # + g_exact_ij c_pt <= -delta_ij - g_bound_ij t0_i, with u_seg = (b_{seg+1} - b_seg) / ds2_seg
        row = r + np.arange(M * R).reshape(M, R)
        self.row_slice = slice(r, r + M * R)     # where the rows are in A and h, row (i, j) at i R + j
        seg, pt = rows.seg[:, None], rows.pt[:, None]
        a = rows.alpha / ds2[rows.seg][:, None]
        for cols, vals in ((col_b[seg], -a), (col_b[seg + 1], a), (col_b[pt], rows.beta), (col_c[pt], g_exact)):
            keep = vals != 0.0               # structural zeros only in the t1-dependent slots below
            add(row[keep], np.broadcast_to(cols, (M, R))[keep], vals[keep])
        n_const = sum(v.size for v in ent_v)
        # the t1-dependent entries g_bound_ij t1_i at (row (i, j), b_pt), merged with beta's slot by the
        # pattern; kept structurally where t1 = 0 (velocity-limit); none at a fixed pt (rows.approximated)
        self.var_block, var_j = np.nonzero(mask)
        self.var_gamma = g_bound[self.var_block, var_j]
        self.var_row = row[self.var_block, var_j]
        var_col = col_b[rows.pt[self.var_block]]
        assert np.all(var_col >= 0), "an approximated entry at a fixed point"   # none is dropped: slots align
        add(self.var_row, var_col, 0.0)
        n_var = self.var_row.size
        h.append(-rows.delta.ravel())
        r += M * R
        n_nonneg = r
        # SOC per interior point: (b_k + 1, b_k - 1, 2 c_k) in SOC(3), i.e. c_k^2 <= b_k (with c_k >= 0:
        # c_k <= sqrt(b_k)); s = h - A x, so A holds minus the affine map and h its constant
        rk = r + 3 * np.arange(N - 2)
        add(np.concatenate([rk, rk + 1, rk + 2]), np.concatenate([col_b[inner], col_b[inner], col_c[inner]]),
            np.repeat([-1.0, -1.0, -2.0], N - 2))
        h.append(np.tile([1.0, -1.0, 0.0], N - 2))
        r += 3 * (N - 2)
        # SOC per segment: (e_k + y_k, e_k - y_k, 2) in SOC(3), y_k = c_k + c_{k+1}: e_k y_k >= 1, the
        # epigraph e_k >= 1 / (c_k + c_{k+1}) of the objective's term 2 Delta_k / (c_k + c_{k+1}); the
        # third component is the constant 2 (a row of h only)
        k = np.arange(K)
        rk = r + 3 * k
        add(np.concatenate([rk, rk, rk, rk + 1, rk + 1, rk + 1]),
            np.concatenate([col_e, col_c[k], col_c[k + 1], col_e, col_c[k], col_c[k + 1]]),
            np.repeat([-1.0, -1.0, -1.0, -1.0, 1.0, 1.0], K))
        h.append(np.tile([0.0, 0.0, 2.0], K))
        r += 3 * K
        self.m = r
        self.cones = [clarabel.NonnegativeConeT(n_nonneg)] + [clarabel.SecondOrderConeT(3)] * (N - 2 + K)
        self.q = np.concatenate([np.zeros(2 * (N - 2)), ds2])       # sum_k 2 Delta_k e_k
        self.P = sp.csc_matrix((self.n, self.n))
        ent_r, ent_c, ent_v = np.concatenate(ent_r), np.concatenate(ent_c), np.concatenate(ent_v)
        self.indptr, self.indices, slot = _csc_pattern(ent_r, ent_c, (self.m, self.n))
        self.nnz = self.indices.size
        self.data0 = np.bincount(slot, weights=ent_v, minlength=self.nnz)   # A at t1 = 0
        self.var_slot = slot[n_const:n_const + n_var]
        self.h0 = np.concatenate(h)                                          # h at t0 = 0

    def data(self, t0, t1):
        """(A, h) for these bound coefficients: the constant data with the t-dependent entries added."""
        A_data = self.data0.copy()
        A_data += np.bincount(self.var_slot, weights=self.var_gamma * np.asarray(t1, float)[self.var_block],
                              minlength=self.nnz)
        h = self.h0.copy()
        h[self.var_row] -= self.var_gamma * np.asarray(t0, float)[self.var_block]   # one entry per row
        return sp.csc_matrix((A_data, self.indices, self.indptr), shape=(self.m, self.n)), h

    def solve(self, t0, t1, clarabel_opts: dict) -> ConvexResult:
        """Fill in the bound's coefficients and call Clarabel (a new solver, set up on these data);
        Clarabel's point is returned whatever its status, but for the statuses without a primal
        point (WITH_POINT)."""
        A, h = self.data(t0, t1)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for key, value in clarabel_opts.items():
            setattr(settings, key, value)
        raw = clarabel.DefaultSolver(self.P, self.q, A, h, self.cones, settings).solve()
        status = str(raw.status)
        x = np.asarray(raw.x, float)
        b = None
        if status in WITH_POINT and x.size == self.n and np.all(np.isfinite(x)):
            b = np.zeros(self.N)
            b[1:-1] = x[:self.N - 2]
        return ConvexResult(b, status, int(raw.iterations))


def convex_model(rows: Rows):
    """(the compiled ConvexModel of these rows, whether it came from the cache)."""
    return COMPILED.get(rows.fingerprint(), lambda: ConvexModel(rows))


def clarabel_options(settings) -> dict:
    tol = float(settings.clarabel_tol)
    return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol, "max_iter": int(settings.clarabel_max_iter)}


# --- the SOCP solve (socp.py; scp.py's start) ----------------------------------------------------
APPROXIMATIONS = ("mvc-tangent", "velocity-limit")   # socp's bound of sqrt(x) in gamma > 0 rows


def socp_solution(name, problem, approximation, tangent_floor, clarabel_opts, feas_tol) -> Solution:
    """Verscheure's SOCP on the problem's row blocks (socp.py's docstring), under the conservative
    bound `approximation` of sqrt(x) in gamma > 0 rows: the Solution, named `name`."""
    t_start = time.perf_counter()
    try:
        rows = problem.constraints.blocks
    except ProblemError as exc:
        return failed(name, problem, "failed", str(exc))
    model, cached = convex_model(rows)
    build_time = time.perf_counter() - t_start
    t0, t1 = upper_bound(problem, rows, approximation, tangent_floor)
    res = model.solve(t0, t1, clarabel_opts)
    exact = not rows.approximated.any()
    extras = {"clarabel_status": res.status, "clarabel_iterations": res.iterations, "compiled_from_cache": cached,
              "approximation": "none (all rows convex)" if exact else approximation}
    sol = profile_solution(name, problem, rows, res, feas_tol, exact, build_time, extras)
    sol.solve_time = time.perf_counter() - t_start - build_time
    return sol


def upper_bound(problem, rows: Rows, approximation, tangent_floor):
    """(t0, t1) per row block of the chosen conservative bound sqrt(b_pt) <= t0 + t1 b_pt."""
    if approximation == "velocity-limit":
        t0 = rows.sd_max[rows.pt].copy()
        t0[rows.fixed] = 0.0
        return t0, np.zeros_like(t0)
    floor = tangent_floor * float(np.max(rows.sd_max)) ** 2
    return tangent_bound(np.maximum(problem.mvc, 0.0) ** 2, floor, rows.pt)


def profile_solution(name, problem, rows, res: ConvexResult, feas_tol, exact, build_time, extras) -> Solution:
    """The Solution of one convex solve: status from Clarabel's raw status and the exact-row
    check of the cleaned profile (a stalled solve whose point holds the rows is 'feasible')."""
    if res.status in INFEASIBLE:
        where = locate_infeasibility(problem)
        if exact:  # the convex program is the problem itself: Clarabel's certificate is the proof
            return failed(name, problem, "infeasible", f"Clarabel: {res.status}" + (f"; NI-like: {where}" if where else ""),
                          build_time=build_time, extras=extras)
        if where is not None:
            return failed(name, problem, "failed", f"Clarabel: {res.status} for the conservative approximation; "
                          f"NI-like fails too: {where}", build_time=build_time, extras=extras)
        return failed(name, problem, "failed", f"Clarabel: {res.status} for the conservative approximation, "
                      "although the exact problem is feasible (NI-like finds a profile)", build_time=build_time,
                      extras=extras)
    if res.b is None:
        return failed(name, problem, "failed", f"Clarabel returned no point ({res.status})", build_time=build_time,
                      extras=extras)
    rep = make_feasible(rows, np.sqrt(np.maximum(res.b, 0.0)), feas_tol)
    extras.update(max_row_violation=rep.violation, shrink=rep.shrink)
    if rep.sd is None:
        return failed(name, problem, "failed", f"Clarabel {res.status}: the profile violates row {rep.row} at "
                      f"s = {problem.s[rep.k]:.6f} by {rep.violation:.2e} (relative), even after shrinking",
                      build_time=build_time, extras=extras)
    status = "optimal" if (res.status == SOLVED and exact) else "feasible"
    return Solution(name, problem.s.copy(), rep.sd, status, build_time=build_time, exact=exact, extras=extras)
