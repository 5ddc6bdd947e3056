"""Verscheure's SOCP (Verscheure et al. 2009, IEEE TAC 54(10); methods.md section 4) on the shared
canonical rows, in cvxpy, solved by Clarabel.

Variables b_k = x_k = sd_k^2 (N of them) and c_k <= sqrt(b_k) (Verscheure's c_k^2 <= b_k cones);
a_k = u_k = (b_{k+1} - b_k) / (2 Delta_k) is the collocation equality (17) substituted, which keeps
the cone data O(1) (the pseudo-accelerations are O(100) on the reference path). Minimise
    sum_k 2 Delta_k / (c_k + c_{k+1})   (>= T of the b profile, equal at the optimum)
subject to b_0 = b_{N-1} = 0, b_k <= sd_vel_k^2 (eq. 11) and, at k = 0..N-2, the rows
    alpha u_k + beta b_k + gamma sqrt(b_k) + delta <= 0      (methods.md section 0)
Rows with gamma <= 0 are convex and kept exactly, with gamma c_k (gamma c_k >= gamma sqrt(b_k)).
Rows with gamma > 0 (viscous friction, falling torque-speed curve) are nonconvex: sqrt(b_k) is
replaced by an upper bound t0_k + t1_k b_k, a conservative inner approximation:
  - "mvc-tangent" (default): the tangent of sqrt at the maximum velocity curve,
    sqrt(x) <= sqrt(x*)/2 + x / (2 sqrt(x*)), x* = mvc_k^2. On every feasible state
    (x <= mvc_k^2) it is at most mvc_k <= sd_vel_k, so it dominates the velocity bound;
  - "velocity-limit": sqrt(x) <= sd_vel_k (the lowest torque over the reachable speed range).
At k = 0 the term is exact (b_0 = 0 is fixed, so t0 = t1 = 0), and so at k = N-1 (interpolation);
there it is dropped for gamma < 0 as well (the cone tolerance lets c reach ~1e-4 at b = 0).

Interpolation scheme (problem.py): the rows of point k+1, with the coefficients of the piece behind
it (problem.rows(side="behind")), are imposed as well at the far end of segment k, in the same
variables: alpha u_k + beta b_{k+1} + gamma sqrt(b_{k+1}) + delta <= 0, k = 0..N-2. Each block of
rows (`Rows`) names the segment whose u it uses (`seg`) and the point whose state it uses (`pt`):
collocation has the N-1 blocks seg = pt = k, interpolation adds the N-1 blocks seg = k, pt = k+1.
Convexity and the gamma > 0 approximation are those of the near rows, with the bound taken at the
state of the block's point, so the program stays an SOCP (exact without gamma > 0 rows).

Compilation: the row coefficients are constants of the compiled problem (sparse matrices acting on
b and c, the selections by seg and pt folded in) and only the tangent coefficients (t0, t1, one
pair per row block) are cvxpy Parameters. Making the row coefficients Parameters as well costs 7 s
of DPP canonicalisation at N = 527 (measured; about 0.1 s as constants), so the compiled problem
is cached per problem (a fingerprint of s, the scheme, the blocks, the rows and the speed limits):
repeated solves and every SCP iteration (solvers/scp.py) only update (t0, t1).

The returned profile is recomputed from b (T from sqrt(max(b, 0))), and checked against the exact
rows; a profile that violates them by more than `feas_tol` because of the solver tolerance is
shrunk, x -> (1 - eps) x (see `make_feasible`). These helpers (Rows, make_feasible,
rest_infeasibility, locate_infeasibility) are shared with solvers/scp.py and solvers/casadi_.py."""

import hashlib
import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..errors import ProblemError
from .base import Capabilities, Settings, Solution, Solver, failed, register

APPROXIMATIONS = ("mvc-tangent", "velocity-limit")
SHRINKS = (0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)  # x -> (1 - eps) x, tried in order
_SOLVED = "Solved"
_INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible")
_CACHE_SIZE = 8


# --- the shared rows and the feasibility check ------------------------------------------
def row_blocks(N: int, scheme: str):
    """(seg, pt) of the row blocks of N points under a scheme (Rows): collocation seg = pt =
    0..N-2; interpolation those, then seg = 0..N-2 with pt = 1..N-1 (the far ends)."""
    near = np.arange(N - 1)
    if scheme == "collocation":
        return near, near.copy()
    if scheme == "interpolation":
        return np.concatenate([near, near]), np.concatenate([near, near + 1])
    raise ProblemError(f"unknown scheme {scheme!r}")


@dataclass
class Rows:
    """The canonical rows where they are imposed, without the speed rows, which are the bound
    sd_k <= sd_max_k instead (the same set, one row per point). Block i (row i of the (M, R)
    arrays) uses the acceleration of segment seg[i] and the state b, sqrt(b) of point pt[i]:
    collocation M = N-1 blocks, seg = pt = 0..N-2 (the 'ahead' rows of points 0..N-2);
    interpolation M = 2(N-1), those followed by seg = 0..N-2, pt = 1..N-1 (the 'behind' rows of
    points 1..N-1, the far ends)."""
    s: np.ndarray
    alpha: np.ndarray        # (M, R)
    beta: np.ndarray
    gamma: np.ndarray
    delta: np.ndarray
    sd_max: np.ndarray       # (N,) velocity-limit sd (eq. 11)
    labels: list
    seg: np.ndarray = None   # (M,) segment of each block's u; default 0..M-1
    pt: np.ndarray = None    # (M,) point of each block's state; default 0..M-1
    scheme: str = "collocation"

    def __post_init__(self):
        M = self.alpha.shape[0]
        self.seg = np.arange(M) if self.seg is None else np.asarray(self.seg, np.int64)
        self.pt = np.arange(M) if self.pt is None else np.asarray(self.pt, np.int64)

    @classmethod
    def from_problem(cls, problem) -> "Rows":
        A, B, G, D, labels = problem.rows(include_velocity=False)
        seg, pt = row_blocks(problem.N, problem.scheme)
        if not problem.interpolation:
            return cls(problem.s.copy(), A[:-1], B[:-1], G[:-1], D[:-1], problem.sd_velocity_limit, labels,
                       seg, pt, problem.scheme)
        Ab, Bb, Gb, Db, labels_b = problem.rows(include_velocity=False, side="behind")
        if labels_b != labels:
            raise ProblemError("the rows of the two sides of the points differ in their labels")
        cat = lambda X, Y: np.concatenate([X[:-1], Y[1:]])  # noqa: E731
        return cls(problem.s.copy(), cat(A, Ab), cat(B, Bb), cat(G, Gb), cat(D, Db), problem.sd_velocity_limit,
                   labels, seg, pt, problem.scheme)

    @property
    def shape(self):
        """(M, R): row blocks, rows per block."""
        return self.alpha.shape

    @property
    def N(self) -> int:
        return int(self.s.size)

    @property
    def fixed(self) -> np.ndarray:
        """Blocks whose point has b fixed at 0 (pt = 0 or N-1): their gamma term vanishes."""
        return (self.pt == 0) | (self.pt == self.N - 1)

    @property
    def approximated(self) -> np.ndarray:
        """Mask of the nonconvex entries (gamma > 0) that an upper bound of sqrt(x) replaces;
        blocks at pt = 0 or N-1 are excluded: there b = 0 and the term vanishes exactly."""
        return (self.gamma > 0.0) & ~self.fixed[:, None]

    def fingerprint(self) -> str:
        h = hashlib.blake2b(digest_size=16)
        h.update(self.scheme.encode())
        for arr in (self.seg, self.pt):
            h.update(np.ascontiguousarray(arr, dtype=np.int64).tobytes())
        for arr in (self.s, self.alpha, self.beta, self.gamma, self.delta, self.sd_max):
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        return h.hexdigest()

    def residuals(self, sd) -> np.ndarray:
        """(M, R) row residuals of the profile sd, u_k recomputed from x = sd^2 by (17)."""
        sd = np.asarray(sd, float)
        x = sd * sd
        u = np.diff(x) / (2.0 * np.diff(self.s))
        return (self.alpha * u[self.seg, None] + self.beta * x[self.pt, None] + self.gamma * sd[self.pt, None]
                + self.delta)

    def violation(self, sd):
        """(largest row residual, its point index, its row label) of the profile sd, with u_k
        recomputed from x = sd^2 by (17); residuals are relative to each row's torque or speed
        bound. A far-end row (interpolation) is labelled '<row> (far end of segment k)'."""
        res = self.residuals(sd)
        i, j = np.unravel_index(int(np.argmax(res)), res.shape)
        speed = sd / self.sd_max - 1.0
        ks = int(np.argmax(speed))
        if speed[ks] > res[i, j]:
            return float(speed[ks]), ks, "speed"
        label = self.labels[j]
        if self.pt[i] != self.seg[i]:
            label = f"{label} (far end of segment {int(self.seg[i])})"
        return float(res[i, j]), int(self.pt[i]), label


@dataclass
class Repair:
    sd: np.ndarray | None    # the cleaned profile, None if no shrink made it feasible
    violation: float         # its largest row residual (before shrinking if sd is None)
    shrink: float            # the eps of x -> (1 - eps) x that was applied
    k: int                   # the point of the largest residual
    row: str                 # and its row label


def make_feasible(rows: Rows, sd, tol: float) -> Repair:
    """Clean a solver's profile: sd >= 0, sd_0 = sd_{N-1} = 0, then shrink x = sd^2 by the
    smallest (1 - eps) of SHRINKS that brings every row within `tol` (solver tolerances leave
    violations of about 1e-9; shrinking moves every state towards rest, which is feasible)."""
    sd = np.asarray(sd, float)
    if not np.all(np.isfinite(sd)):
        return Repair(None, np.inf, 0.0, int(np.argmin(np.isfinite(sd))), "non-finite sd")
    sd = np.maximum(sd, 0.0)
    sd[0] = sd[-1] = 0.0
    first = None
    for eps in SHRINKS:
        trial = sd * np.sqrt(1.0 - eps)
        v, k, row = rows.violation(trial)
        first = first or (v, k, row)
        if v <= tol:
            return Repair(trial, v, eps, k, row)
    return Repair(None, first[0], 0.0, first[1], first[2])


def rest_infeasibility(problem, name: str) -> Solution | None:
    """A failed Solution if the problem cannot be posed (the path does not move somewhere) or is
    infeasible even at sd = 0 somewhere (status 'infeasible', naming the s), else None."""
    try:
        k = problem.infeasible_at_rest()
    except ProblemError as exc:
        return failed(name, problem, "failed", str(exc))
    if k is not None:
        return failed(name, problem, "infeasible", f"the limits are violated even at rest at s = {problem.s[k]:.6f}")
    return None


def locate_infeasibility(problem) -> str | None:
    """Where an infeasible problem fails, from the exact phase-plane passes of NI-like (a quick
    reachability-like test); None if NI-like finds a feasible profile."""
    from .ni_like import NILike
    sol = NILike().solve(problem)
    return None if sol.ok else sol.reason


# --- the compiled convex program ----------------------------------------------------------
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


_MODELS: "OrderedDict[str, ConvexModel]" = OrderedDict()


def convex_model(rows: Rows):
    """(the compiled ConvexModel of these rows, whether it came from the cache)."""
    key = rows.fingerprint()
    if key in _MODELS:
        _MODELS.move_to_end(key)
        return _MODELS[key], True
    model = ConvexModel(rows)
    _MODELS[key] = model
    while len(_MODELS) > _CACHE_SIZE:
        _MODELS.popitem(last=False)
    return model, False


def clear_compiled_models():
    """Forget every compiled SOCP (for cold-start timings)."""
    _MODELS.clear()


def tangent_bound(x_star, floor: float, pt=None):
    """(t0, t1) per row block of the tangent of sqrt at the state of the block's point,
    x*_pt (floored): sqrt(x) <= sqrt(x*)/2 + x / (2 sqrt(x*)) (methods.md sections 4-5); x_star
    has one entry per point, pt (Rows.pt) the point of each block (default 0..N-2, collocation).
    Zero where pt = 0 or N-1, where b = 0 makes the term exact."""
    x_star = np.asarray(x_star, float)
    N = x_star.size
    pt = np.arange(N - 1) if pt is None else np.asarray(pt)
    r = np.sqrt(np.maximum(x_star[pt], floor))
    t0, t1 = 0.5 * r, 0.5 / r
    fixed = (pt == 0) | (pt == N - 1)
    t0[fixed] = t1[fixed] = 0.0
    return t0, t1


def clarabel_options(settings) -> dict:
    tol = float(settings.clarabel_tol)
    return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol, "max_iter": int(settings.clarabel_max_iter)}


# --- the solver -----------------------------------------------------------------------------
@dataclass
class SOCPSettings(Settings):
    approximation: str = "mvc-tangent"   # upper bound of sqrt(x) in gamma > 0 rows (APPROXIMATIONS)
    tangent_floor: float = 1e-6          # x* >= tangent_floor * max_k sd_vel_k^2
    clarabel_tol: float = 1e-8           # Clarabel tol_gap_abs = tol_gap_rel = tol_feas
    clarabel_max_iter: int = 200         # Clarabel interior-point iterations
    feas_tol: float = 1e-8               # largest row residual (relative) accepted in the result


@register
class SOCP(Solver):
    name = "socp"
    summary = "Verscheure 2009: SOCP in b = sd^2 (cvxpy + Clarabel), tangent inner approximation of gamma > 0 rows"
    capabilities = Capabilities(viscous_friction=False, speed_dependent_torque=False)
    Settings = SOCPSettings
    setting_choices = {"approximation": APPROXIMATIONS}

    def solve(self, problem) -> Solution:
        st = self.settings
        if st.approximation not in APPROXIMATIONS:
            return failed(self.name, problem, "failed",
                          f"unknown approximation {st.approximation!r}; use one of {', '.join(APPROXIMATIONS)}")
        t_start = time.perf_counter()
        bad = rest_infeasibility(problem, self.name)
        if bad is not None:
            return bad
        try:
            rows = Rows.from_problem(problem)
        except ProblemError as exc:
            return failed(self.name, problem, "failed", str(exc))
        model, cached = convex_model(rows)
        build_time = time.perf_counter() - t_start
        t0, t1 = self.upper_bound(problem, rows)
        res = model.solve(t0, t1, clarabel_options(st))
        exact = not rows.approximated.any()
        extras = {"clarabel_status": res.status, "clarabel_iterations": res.iterations, "compiled_from_cache": cached,
                  "approximation": "none (all rows convex)" if exact else st.approximation}
        sol = profile_solution(self.name, problem, rows, res, st.feas_tol, exact, build_time, extras)
        sol.solve_time = time.perf_counter() - t_start - build_time
        return sol

    def upper_bound(self, problem, rows: Rows):
        """(t0, t1) per row block of the chosen conservative bound sqrt(b_pt) <= t0 + t1 b_pt."""
        if self.settings.approximation == "velocity-limit":
            t0 = rows.sd_max[rows.pt].copy()
            t0[rows.fixed] = 0.0
            return t0, np.zeros_like(t0)
        floor = self.settings.tangent_floor * float(np.max(rows.sd_max)) ** 2
        return tangent_bound(np.maximum(problem.mvc, 0.0) ** 2, floor, rows.pt)


def profile_solution(name, problem, rows, res: ConvexResult, feas_tol, exact, build_time, extras) -> Solution:
    """The Solution of one convex solve: status from Clarabel's raw status and the exact-row
    check of the cleaned profile (a stalled solve whose point holds the rows is 'feasible')."""
    if res.status in _INFEASIBLE:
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
    status = "optimal" if (res.status == _SOLVED and exact) else "feasible"
    return Solution(name, problem.s.copy(), rep.sd, status, build_time=build_time, exact=exact, extras=extras)
