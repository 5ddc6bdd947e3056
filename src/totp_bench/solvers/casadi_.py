"""The nonconvex NLP with the exact rows, CasADi + IPOPT (methods.md section 6).

Variables y_k = sd_k (N; not x = sd^2, which avoids the infinite slope of sqrt at rest) and
a_k = u_k (N-1). Minimise sum_k 2 Delta_k / (y_k + y_{k+1}) subject to
    y_{k+1}^2 - y_k^2 = 2 Delta_k a_k          (eq. 17)
    alpha a_seg + beta y_pt^2 + gamma y_pt + delta <= 0   for every row block, every row exactly
    0 <= y_k <= sd_vel_k,  y_0 = y_{N-1} = 0
with the shared rows of problem/row_blocks.Rows (each motor-curve segment its own smooth row, no min/abs). A row
block uses the acceleration of segment seg and the state of point pt: collocation seg = pt = k,
k = 0..N-2; interpolation adds the far ends, seg = k with pt = k+1 and the rows of point k+1 from
the piece behind it (socp.py, problem.py). IPOPT: exact Hessian, MUMPS, mu_strategy adaptive,
tol `tol`.

Compile once per shape: the rows enter as the NLP parameter vector and the block selections
(seg, pt) as constant sparse matrices, so the graph and the IPOPT interface are built once per
(N, R, scheme, options) and cached. The graph is vectorised: a handful of matrix-valued MX nodes,
no Python loop over N (an SX graph of the same expressions takes 0.8 s to build at N = 527,
R = 24; this one 0.1 s, and IPOPT's iterations cost the same).

Start: the `scp` (default) or `socp` solution (each with its default settings), or a cold guess
y = mvc / 2 ("none"). IPOPT's
return status is kept in extras["ipopt_status"]: "Solve_Succeeded" is a local optimum, which stays
"optimal" only when its T is within 1e-7 of the certified lower bound (_certificate.proven: the
interior point and Lagrangian certificate of _kkt.py), else "feasible" with the gap;
"Solved_To_Acceptable_Level" gives "feasible" (never "optimal"). The result is cleaned
and re-checked against the exact rows (_rows.make_feasible); if it violates them beyond `feas_tol`,
or IPOPT fails, the warm start is returned instead and extras["fallback"] says why."""

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..caches import Cache
from ..errors import ProblemError
from ..problem.constraints import block_index
from ..problem.row_blocks import Rows
from ._certificate import load_proof, proven
from ._rows import make_feasible
from .base import Capabilities, Settings, Solution, Solver, failed, register, solver_class

WARM_STARTS = ("scp", "socp", "none")
IPOPT_STATUS = {"Solve_Succeeded": "optimal", "Solved_To_Acceptable_Level": "feasible"}
GRAPHS = Cache("CasADi NLP graphs", "the IPOPT interface of one (N, R, scheme, options)",
               "one timed solve (per_solve); filled by casadi, a hit skips building the graph (about 0.1 s at "
               "N = 527)", 8, per_solve=True)
# IPOPT from a nearby profile: start close to the central path, not at the default mu = 0.1
WARM_IPOPT = {"ipopt.mu_init": 1e-5, "ipopt.warm_start_init_point": "yes", "ipopt.bound_push": 1e-8,
              "ipopt.bound_frac": 1e-8}


def solution_status(ipopt_status: str) -> str | None:
    """Our status for IPOPT's return status; None when IPOPT's point is not to be used."""
    return IPOPT_STATUS.get(ipopt_status)


def _ipopt_options(settings) -> dict:
    return {"ipopt.tol": float(settings.tol), "ipopt.constr_viol_tol": float(settings.constr_viol_tol),
            "ipopt.max_iter": int(settings.max_iter), "ipopt.mu_strategy": "adaptive",
            "ipopt.hessian_approximation": "exact", "ipopt.linear_solver": "mumps",
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


def _selection(idx, n: int) -> ca.DM:
    """The constant sparse (len(idx), n) matrix whose row i picks entry idx[i]."""
    m = len(idx)
    return ca.DM(ca.Sparsity.triplet(m, n, list(range(m)), [int(i) for i in idx]), 1.0)


def build_nlp(N: int, R: int, options: dict, scheme: str = "collocation"):
    """The IPOPT solver of the NLP for N points, R rows per block and the blocks (seg, pt) of the
    scheme (constraints.block_index, M of them); parameters
    p = [vec(alpha); vec(beta); vec(gamma); vec(delta); Delta] (column-major M x R)."""
    K = N - 1
    seg, pt = block_index(N, scheme)
    M = len(seg)
    y = ca.MX.sym("y", N)
    a = ca.MX.sym("a", K)
    alpha, beta, gamma, delta = (ca.MX.sym(n, M, R) for n in ("alpha", "beta", "gamma", "delta"))
    ds = ca.MX.sym("ds", K)
    a_b = ca.mtimes(_selection(seg, K), a)      # the acceleration of each block's segment
    y_b = ca.mtimes(_selection(pt, N), y)       # the state of each block's point
    rows = (alpha * ca.repmat(a_b, 1, R) + beta * ca.repmat(y_b**2, 1, R) + gamma * ca.repmat(y_b, 1, R) + delta)
    yk = y[:K]
    nlp = {"x": ca.vertcat(y, a),
           "p": ca.vertcat(ca.vec(alpha), ca.vec(beta), ca.vec(gamma), ca.vec(delta), ds),
           "f": ca.sum1(2.0 * ds / (yk + y[1:])),
           "g": ca.vertcat(y[1:] ** 2 - yk**2 - 2.0 * ds * a, ca.vec(rows))}
    return ca.nlpsol("totp", "ipopt", nlp, options)


def nlp_solver(N: int, R: int, options: dict, scheme: str = "collocation"):
    """(the cached IPOPT solver for this shape, scheme and these options, whether it was cached)."""
    key = (N, R, scheme, tuple(sorted(options.items())))
    return GRAPHS.get(key, lambda: build_nlp(N, R, options, scheme))


def nlp_data(rows: Rows) -> dict:
    """Parameters, bounds of x = [y; a] and of g = [equalities; rows] for one problem (the rows'
    blocks must be those of constraints.block_index for their scheme, as ConstraintRows.blocks makes them)."""
    M, R = rows.shape
    N = rows.N
    K = N - 1
    seg, pt = block_index(N, rows.scheme)
    if not (np.array_equal(rows.seg, seg) and np.array_equal(rows.pt, pt)):
        raise ValueError(f"the row blocks are not those of the {rows.scheme} scheme the NLP graph is built for")
    p = np.concatenate([m.ravel(order="F") for m in (rows.alpha, rows.beta, rows.gamma, rows.delta)]
                       + [np.diff(rows.s)])
    ubx = np.concatenate([rows.sd_max, np.full(K, np.inf)])
    ubx[0] = ubx[N - 1] = 0.0
    lbx = np.concatenate([np.zeros(N), np.full(K, -np.inf)])
    lbg = np.concatenate([np.zeros(K), np.full(M * R, -np.inf)])
    return {"p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": np.zeros(K + M * R)}


@dataclass
class CasadiSettings(Settings):
    warm_start: str = "scp"          # initial point: "scp", "socp" or "none" (sd = mvc / 2)
    tol: float = 1e-9                # IPOPT tol (methods.md section 6: 1e-8..1e-10)
    constr_viol_tol: float = 1e-9    # IPOPT constr_viol_tol (absolute; the rows are scaled to O(1))
    max_iter: int = 500              # IPOPT max_iter
    feas_tol: float = 1e-8           # largest row residual (relative to the row's bound) accepted in the result


@register
class Casadi(Solver):
    name = "casadi"
    summary = "nonconvex NLP in (sd, u) with the exact rows, CasADi + IPOPT, warm-started from scp"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True)
    Settings = CasadiSettings
    setting_choices = {"warm_start": WARM_STARTS}
    warm_startable = True

    def warm_up(self, problem) -> None:
        load_proof(problem, self.solve(problem))   # its "optimal" is held to the proof (proven)

    def _solve(self, problem, warm=None) -> Solution:
        """warm = (s, sd): a profile on other points (the previous round of certified refinement)
        to start IPOPT from, interpolated in x = sd^2; if IPOPT's point from there is not usable,
        the solve goes on from the usual warm start (`warm_start` setting)."""
        st = self.settings
        if warm is not None:
            sol = self.solve_from(problem, warm)
            if sol is not None:
                return sol
        t_start = time.perf_counter()
        warm = self.warm_start(problem)
        t_warm = time.perf_counter()
        if warm is not None and warm.status == "infeasible":
            warm.solver = self.name
            warm.reason = f"{st.warm_start} warm start: {warm.reason}"
            return warm
        try:
            rows = problem.constraints.blocks
        except ProblemError as exc:
            return failed(self.name, problem, "failed", str(exc))
        solver, cached = nlp_solver(problem.N, rows.shape[1], _ipopt_options(st), rows.scheme)
        y0 = warm.sd if (warm is not None and warm.ok) else self.cold_start(problem)
        t_built = time.perf_counter()
        ipopt_status, y, iters = self.run_ipopt(solver, rows, y0)
        t_solved = time.perf_counter()
        extras = {"ipopt_status": ipopt_status, "ipopt_iterations": iters, "compiled_from_cache": cached,
                  "ipopt_time": t_solved - t_built,
                  "warm_start": st.warm_start if (warm is not None and warm.ok) else "none",
                  "warm_start_time": t_warm - t_start, "graph_time": t_built - t_warm}
        if warm is not None:
            extras["warm_start_status"] = warm.status
        sol = self.result(problem, rows, ipopt_status, y, warm, extras)   # (the proof included: timed)
        sol.build_time, sol.solve_time = t_built - t_start, time.perf_counter() - t_built
        return sol

    def solve_from(self, problem, warm) -> Solution | None:
        """IPOPT from the given profile; None when the result is not a usable, feasible point."""
        t_start = time.perf_counter()
        try:
            rows = problem.constraints.blocks
        except ProblemError:
            return None
        s_w, sd_w = (np.asarray(a, float) for a in warm)
        y0 = np.sqrt(np.maximum(np.interp(problem.s, s_w, sd_w**2), 0.0))
        y0[0] = y0[-1] = 0.0
        y0 = np.minimum(y0, rows.sd_max)
        solver, cached = nlp_solver(problem.N, rows.shape[1], {**_ipopt_options(self.settings), **WARM_IPOPT},
                                    rows.scheme)
        t_built = time.perf_counter()
        ipopt_status, y, iters = self.run_ipopt(solver, rows, y0)
        t_solved = time.perf_counter()
        extras = {"ipopt_status": ipopt_status, "ipopt_iterations": iters, "compiled_from_cache": cached,
                  "ipopt_time": t_solved - t_built, "warm_start": "given profile (previous refinement round)",
                  "graph_time": t_built - t_start}
        sol = self.result(problem, rows, ipopt_status, y, None, extras)   # no fallback: None instead
        if not sol.ok:
            return None
        sol.build_time, sol.solve_time = t_built - t_start, time.perf_counter() - t_built
        return sol

    def warm_start(self, problem) -> Solution | None:
        """The start: scp or socp with THEIR DEFAULT settings (the dataclass, not a user's settings
        file), so that casadi's result depends on casadi's settings alone; imported only here, so
        casadi with warm_start = "none" runs without clarabel."""
        if self.settings.warm_start == "none":
            return None
        return solver_class(self.settings.warm_start)().solve(problem)

    @staticmethod
    def cold_start(problem) -> np.ndarray:
        y = 0.5 * np.maximum(problem.mvc, 0.0)
        y[0] = y[-1] = 0.0
        return y

    @staticmethod
    def run_ipopt(solver, rows: Rows, y0):
        """(IPOPT return status, y, iterations); y is None when IPOPT raised."""
        data = nlp_data(rows)
        a0 = np.diff(y0**2) / (2.0 * np.diff(rows.s))
        try:
            res = solver(x0=np.concatenate([y0, a0]), **data)
        except RuntimeError as exc:
            return f"error: {exc}", None, 0
        stats = solver.stats()
        y = np.asarray(res["x"], float).ravel()[: y0.size]
        return str(stats["return_status"]), y, int(stats.get("iter_count", 0))

    def result(self, problem, rows, ipopt_status, y, warm, extras) -> Solution:
        """IPOPT's profile if its status is usable and it holds the exact rows, else the warm start."""
        status = solution_status(ipopt_status)
        why = f"IPOPT returned {ipopt_status}"
        if status is not None and y is not None:
            rep = make_feasible(rows, y, self.settings.feas_tol)
            extras.update(max_row_violation=rep.violation, shrink=rep.shrink)
            if rep.sd is not None:
                if status == "optimal":
                    extras["optimality"] = "local optimum (IPOPT Solve_Succeeded), held to the certified bound"
                return proven(problem, Solution(self.name, problem.s.copy(), rep.sd, status, exact=True, extras=extras))
            why = (f"IPOPT's profile ({ipopt_status}) violates row {rep.row} at s = {problem.s[rep.k]:.6f} by "
                   f"{rep.violation:.2e}")
        if warm is None or not warm.ok:
            return failed(self.name, problem, "failed", f"{why}, and there is no feasible warm start", extras=extras)
        extras["fallback"] = f"{why}: returned the {self.settings.warm_start} warm start"
        return Solution(self.name, problem.s.copy(), warm.sd, "feasible", reason=extras["fallback"],
                        exact=warm.exact, extras=extras)
