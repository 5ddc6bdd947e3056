"""Verscheure's SOCP of one set of rows (solvers/socp.py explains the program), compiled once in
cvxpy and solved by Clarabel; the compiled programs are kept in a cache (caches.py) keyed by the
rows' fingerprint, so repeated solves and every SCP iteration only update the tangent Parameters.
socp_solution is the whole SOCP solve with its status: socp's algorithm, and scp's start."""

import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..caches import Cache
from ..errors import ProblemError
from ..problem.row_blocks import Rows
from ._rows import locate_infeasibility, make_feasible, tangent_bound
from .base import Solution, failed

SOLVED = "Solved"
INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible")
COMPILED = Cache("compiled SOCPs", "the cvxpy program of one set of rows (socp, scp)",
                 "one timed solve (per_solve); filled by socp and scp, a hit skips the canonicalisation (about "
                 "0.1 s at N = 527): scp's iterations and casadi's warm start reuse it", 8, per_solve=True)


def _per_point(C: np.ndarray) -> sp.csr_matrix:
    """(M, R) coefficients as a sparse (M R, M) matrix: row i R + j holds C[i, j] at column i."""
    M, R = C.shape
    return sp.csr_matrix((C.ravel(), (np.arange(M * R), np.repeat(np.arange(M), R))), shape=(M * R, M))


def _select(idx: np.ndarray, n: int) -> sp.csr_matrix:
    """The (len(idx), n) selection matrix: row i picks entry idx[i]."""
    m = len(idx)
    return sp.csr_matrix((np.ones(m), (np.arange(m), np.asarray(idx))), shape=(m, n))


@dataclass
class ConvexResult:
    b: np.ndarray | None     # None when Clarabel returned no primal point
    status: str              # Clarabel's raw status
    iterations: int


class ConvexModel:
    """The SOCP of one problem (module docstring), compiled once; the Parameters t0, t1 (one
    entry per row block, M) hold the upper bound sqrt(b_pt) <= t0_i + t1_i b_pt used in the
    gamma > 0 entries of block i (pt = rows.pt[i]). The rows are the constant sparse maps
    lhs = A_b b + G_c c + G_t (t1 * b[pt] + t0) + delta, with u = D b and the selections by seg
    and pt folded into A_b and G_c."""

    def __init__(self, rows: Rows):
        N = rows.N
        K = N - 1
        M, _ = rows.shape
        ds2 = 2.0 * np.diff(rows.s)
        self.b = cp.Variable(N)
        c = cp.Variable(N)
        self.t0 = cp.Parameter(M, nonneg=True)
        self.t1 = cp.Parameter(M, nonneg=True)
        b = self.b
        D = sp.csr_matrix((np.concatenate([-1.0 / ds2, 1.0 / ds2]),
                           (np.tile(np.arange(K), 2), np.concatenate([np.arange(K), np.arange(1, N)]))), shape=(K, N))
        S_pt = _select(rows.pt, N)
        mask = rows.approximated
        # at a fixed point (b = 0) the gamma term is exactly 0: dropped, not gamma c with c <= sqrt(b),
        # whose cone tolerance (c up to ~1e-4 at b = 0) would relax the rest rows there
        g_exact = np.where(mask | rows.fixed[:, None], 0.0, np.minimum(rows.gamma, 0.0))
        g_bound = np.where(mask, rows.gamma, 0.0)
        A_b = (_per_point(rows.alpha) @ (_select(rows.seg, K) @ D) + _per_point(rows.beta) @ S_pt).tocsr()
        G_c = (_per_point(g_exact) @ S_pt).tocsr()
        lhs = (A_b @ b + G_c @ c + _per_point(g_bound) @ (cp.multiply(self.t1, S_pt @ b) + self.t0)
               + rows.delta.ravel())
        constraints = [b[0] == 0, b[-1] == 0, b <= rows.sd_max**2, c >= 0, cp.sqrt(b) >= c, lhs <= 0]
        self.problem = cp.Problem(cp.Minimize(ds2 @ cp.inv_pos(c[:-1] + c[1:])), constraints)
        self.t0.value = np.zeros(M)
        self.t1.value = np.zeros(M)
        self.problem.get_problem_data(cp.CLARABEL, solver_opts={"accept_unknown": True})

    def solve(self, t0, t1, clarabel_opts: dict) -> ConvexResult:
        """Set the bound's coefficients, apply them to the compiled data (no canonicalisation)
        and call Clarabel; Clarabel's point is returned whatever its status."""
        self.t0.value, self.t1.value = t0, t1
        opts = {"accept_unknown": True, **clarabel_opts}
        data, chain, inverse = self.problem.get_problem_data(cp.CLARABEL, solver_opts=opts)
        raw = chain.solve_via_data(self.problem, data, False, False, opts)
        status = str(raw.status)
        b = None
        if raw.x is not None and len(raw.x) and np.all(np.isfinite(raw.x)):
            try:
                with warnings.catch_warnings():  # "may be inaccurate": the raw status is reported instead
                    warnings.simplefilter("ignore", UserWarning)
                    self.problem.unpack_results(raw, chain, inverse)
                b = None if self.b.value is None else np.array(self.b.value, float)
            except cp.error.SolverError:
                b = None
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
