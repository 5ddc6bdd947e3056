"""Verscheure's SOCP (Verscheure et al. 2009, IEEE TAC 54(10); methods.md section 4) on the shared
canonical rows, in Clarabel's conic form, solved by Clarabel.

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
there it is dropped for gamma < 0 as well (b = c = 0 at both ends are not variables: _convex.py).

Interpolation scheme (problem.py): the rows of point k+1, with the coefficients of the piece behind
it (constraints.point_rows("behind")), are imposed as well at the far end of segment k, in the same
variables: alpha u_k + beta b_{k+1} + gamma sqrt(b_{k+1}) + delta <= 0, k = 0..N-2. Each block of
rows (`Rows`) names the segment whose u it uses (`seg`) and the point whose state it uses (`pt`):
collocation has the N-1 blocks seg = pt = k, interpolation adds the N-1 blocks seg = k, pt = k+1.
Convexity and the gamma > 0 approximation are those of the near rows, with the bound taken at the
state of the block's point, so the program stays an SOCP (exact without gamma > 0 rows).

Assembly: the program is written directly as Clarabel's conic data (solvers/_convex.py lists
the cones), sparse and O(N) in size, built once per problem and cached (a fingerprint of s, the
scheme, the blocks, the rows and the speed limits): repeated solves and every SCP iteration
(solvers/scp.py) only refill the entries of the tangent coefficients (t0, t1, one pair per row
block). The assembly is counted in the computation time (build_time). It replaces a cvxpy model
whose DPP compile, with (t0, t1) as Parameters, needed memory growing as N^1.9 (issue 23).

The returned profile is recomputed from b (T from sqrt(max(b, 0))), and checked against the exact
rows; a profile that violates them by more than `feas_tol` because of the solver tolerance is
shrunk, x -> (1 - eps) x (see `make_feasible`). The rows and that check are solvers/_rows.py, the
compiled program and the solve itself (socp_solution) solvers/_convex.py: both shared with
solvers/scp.py (and the rows with casadi)."""

from dataclasses import dataclass

from ._convex import APPROXIMATIONS, clarabel_options, socp_solution
from .base import Capabilities, Settings, Solution, Solver, register


# --- the solver -----------------------------------------------------------------------------
@dataclass
class SOCPSettings(Settings):
    approximation: str = "mvc-tangent"  # upper bound of sqrt(x) in gamma > 0 rows: "mvc-tangent" (tangent at the MVC)
                                        # or "velocity-limit" (sqrt(x) <= sd_vel)
    tangent_floor: float = 1e-6      # the tangent point x* is at least tangent_floor * max_k sd_vel_k^2
    clarabel_tol: float = 1e-8       # Clarabel tol_gap_abs = tol_gap_rel = tol_feas
    clarabel_max_iter: int = 200     # Clarabel interior-point iterations
    feas_tol: float = 1e-8           # largest row residual (relative to the row's bound) accepted in the returned
                                     # profile


@register
class SOCP(Solver):
    name = "socp"
    summary = "Verscheure 2009: SOCP in b = sd^2 (Clarabel), tangent inner approximation of gamma > 0 rows"
    capabilities = Capabilities(viscous_friction=False, speed_dependent_torque=False)
    Settings = SOCPSettings
    setting_choices = {"approximation": APPROXIMATIONS}

    def _solve(self, problem) -> Solution:
        st = self.settings
        return socp_solution(self.name, problem, st.approximation, st.tangent_floor, clarabel_options(st), st.feas_tol)
