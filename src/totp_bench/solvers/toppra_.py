"""TOPP-RA through the `toppra` package (Pham & Pham, IEEE T-RO 34(3), 2018; methods.md section 3)
on the problem's own gridpoints, under the problem's constraint scheme (problem.scheme).

toppra receives the problem's coefficients, not a second model of the dynamics: a path object that
returns the problem's q, q', q'' at its gridpoints (for toppra's JointVelocityConstraint, eq. 11)
and one linear constraint a u + b x + c <= 0 per canonical row (DiscreteProblem.rows: torque with
m, c, f, g, the motor-curve segments, the optional joint acceleration limits).

toppra only takes rows affine in (u, x). A row with gamma != 0 (viscous friction f sd, a falling
torque-speed segment) gets a conservative inner approximation, an upper bound on gamma sqrt(x)
that is affine in x on the admissible range [0, X_k], so every profile toppra accepts holds the
true row (methods.md section 4):
    gamma > 0: sqrt(x) <= sqrt(x*)/2 + x / (2 sqrt(x*))   (tangent at x*; exact there),
    gamma < 0: sqrt(x) >= x / sqrt(X_k) on [0, X_k]        (chord; exact at 0 and X_k; the best
                                                            affine lower bound on the whole range).
First pass, setting `approximation`: "mvc-tangent" takes X_k = MVC_k^2 (the exact maximum velocity
curve, imposed as x <= X_k) and x* = X_k; "velocity-bound" takes X_k = the velocity-limit sd^2 and
replaces sqrt(x) by sqrt(X_k) in gamma > 0 rows (the lowest torque and the largest viscous torque
over the whole speed range). Each further pass (setting `passes`) moves the tangent points to the
previous toppra profile, x* = max(x_k, floor): the tangent is exact there, so the previous profile
stays admissible and T does not grow (the convex-concave step of methods.md section 5, with toppra
as the convex solver). No viscous term is ever put into an inverse-dynamics callback (toppra would
multiply it by sd^2, not sd).

Schemes. Collocation: the rows of point i in (u_i, x_i). Interpolation: stage i also carries the
rows of point i+1 in (u_i, x_i) via x_{i+1} = x_i + 2 Delta_i u_i (a' = a_{i+1} + 2 Delta_i b_{i+1},
b' = b_{i+1}, c' = c_{i+1}), with the coefficients of the piece behind i+1 (constraints.point_rows("behind")).
When these equal the ahead rows at every point (no junction on the grid), toppra's own
DiscretizationType.Interpolation is used (canlinear_colloc_to_interpolate); otherwise the far rows
are the behind rows written in stage i's variables and stacked with the near rows as one
Collocation-type constraint (constraints.ConstraintRows.far_in_stage; toppra's own would use the
ahead q'' at a junction). The affine
approximation is applied to the far rows at the far point's state x_{i+1} before the transformation
(chord with X_{i+1}, valid by x_{i+1} <= X_{i+1} at stage i+1; re-tangent passes at x*_{i+1}), so
every accepted profile holds the true rows at both ends. The x-bound and JointVelocityConstraint
are per gridpoint, as under collocation."""

import time
from dataclasses import dataclass

import numpy as np
import toppra
from toppra.constraint import (DiscretizationType, JointVelocityConstraint, LinearConstraint,
                               canlinear_colloc_to_interpolate)
from toppra.interpolator import AbstractGeometricPath

from ..errors import ProblemError
from ..problem.problem import violated_at_rest
from ..problem.profile import execution_time
from .base import Capabilities, Settings, Solution, Solver, failed, register
from ._certificate import load_proof, proven

APPROXIMATIONS = ("mvc-tangent", "velocity-bound")
X_FLOOR = 1e-12        # floor of X_k and x* where the MVC is 0 (any x* > 0 gives a valid bound)
TANGENT_FLOOR = 1e-9   # later passes: x* >= TANGENT_FLOOR * max_k x_k (the profile is 0 at the ends)


class GridPath(AbstractGeometricPath):
    """The problem's q, q', q'' as a toppra path, defined at the gridpoints only (no interpolation:
    any other s is an error)."""

    def __init__(self, problem):
        self._s = problem.s
        self._tables = (problem.q, problem.qp, problem.qpp)

    def __call__(self, path_positions, order=0):
        s = np.asarray(path_positions, dtype=float)
        idx = np.clip(np.searchsorted(self._s, s), 0, self._s.size - 1)
        if not np.array_equal(self._s[idx], s):
            raise ValueError("GridPath is defined at the problem's gridpoints only")
        return self._tables[order][idx]

    @property
    def dof(self):
        return self._tables[0].shape[1]

    @property
    def path_interval(self):
        return np.array([self._s[0], self._s[-1]])

    def get_duration(self):
        return float(self._s[-1] - self._s[0])


class _Identity(np.ndarray):
    """The F = I of RowConstraint, whose transpose is the scalar 1 (issue 23 item 3).

    toppra's seidel wrapper (seidelWrapper.__init__, cy_seidel_solverwrapper.pyx) forms the stage
    rows of an `identical` constraint as a.dot(F.T), b.dot(F.T), c.dot(F.T) - g: with F = np.eye(R)
    three (N, R) x (R, R) products, which numpy hands to OpenBLAS's dgemm. Past N R^2 of about
    5.2e5 (measured: one thread at 518,400, several at 547,200; N near 950 for the 24 rows of the
    reference case, near 230 for the 48 of the interpolation scheme) OpenBLAS runs them on several
    threads. On a loaded machine each such call waits milliseconds for its worker thread, and the
    worker then spin-waits for about 0.1 s (OpenBLAS's thread timeout), competing for the cores
    with toppra's Python stage loop that follows, which ran about 2x slower on the shared 2-core
    machine: a step of 2.4x in computation time from N = 527 to 1,000, amortised at larger N
    (benchmarks/bench_toppra_scaling.py). With F.T = 1 the products are a * 1.0: elementwise,
    single-threaded, the same numbers as the products with I for finite rows (RowConstraint passes
    the rows C-ordered with -0.0 made 0.0, as those products were). Any other use of F sees the
    identity matrix itself; toppra's other solver wrappers (F.dot, F @ v, F.shape) get a plain
    np.eye from RowConstraint anyway."""

    @property
    def T(self):
        return 1.0


def _identity(R):
    return np.eye(R).view(_Identity)


class RowConstraint(LinearConstraint):
    """Rows a u + b x + c <= 0 per gridpoint (toppra's form with F = I, g = 0, identical at every
    point) and an optional bound on x per gridpoint. interpolate=True: toppra's own interpolation
    discretisation of these rows (canlinear_colloc_to_interpolate: the rows of gridpoint i+1 are
    added to stage i in (u_i, x_i)). seidel=True (toppra's seidel wrapper): F is an _Identity, so
    that toppra copies the rows instead of multiplying them by I through a multithreaded dgemm."""

    def __init__(self, a, b, c, xbound=None, interpolate=False, seidel=True):
        super().__init__()
        self.set_discretization_type(DiscretizationType.Interpolation if interpolate
                                     else DiscretizationType.Collocation)
        self.a, self.b, self.c, self.xbound = a, b, c, xbound
        self.seidel = seidel
        self.identical = True
        self.dof = a.shape[1]
        self._format_string = f"    Canonical rows: {a.shape[1]}\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        R = self.a.shape[1]
        a, b, c, F, g = self.a, self.b, self.c, np.eye(R), np.zeros(R)
        if self.discretization_type == DiscretizationType.Interpolation:
            a, b, c, F, g, _, _ = canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints,
                                                                  identical=True)
        if not self.seidel:
            return a, b, c, F, g, None, self.xbound
        # C order: toppra copies the rows point by point, and the product with I it made before _Identity was C
        # ordered (from the F-ordered rows, 3 N R strided reads: toppra's setup took about 1 s instead of 0.1-0.2 s
        # at N = 50,000). + 0.0: -0.0 -> 0.0, as in that product; else the same bits
        a, b, c = (np.add(v, 0.0, order="C") for v in (a, b, c))
        return a, b, c, _identity(F.shape[0]), g, None, self.xbound


def scheme_rows(problem, rows, behind, approximation, x_star=None):
    """(a, b, c, xbound, interpolate) for RowConstraint under the problem's scheme (module
    docstring): rows, behind = the problem's point rows ahead and behind each point
    (constraints.point_rows), behind None under collocation."""
    a, b, c, xbound = affine_rows(rows, problem, approximation, x_star)
    if behind is None:
        return a, b, c, xbound, False
    ab, bb, cb, _ = affine_rows(behind, problem, approximation, x_star)
    if np.array_equal(ab, a) and np.array_equal(bb, b) and np.array_equal(cb, c):
        return a, b, c, xbound, True   # no junction: toppra's own interpolation
    return (*problem.constraints.far_in_stage((a, b, c), (ab, bb, cb)), xbound, False)


def affine_rows(rows, problem, approximation, x_star=None):
    """(a, b, c, xbound): the canonical rows (without velocity rows) made affine in (u, x) as in
    the module docstring; x_star = tangent points of the gamma > 0 rows after the first pass."""
    alpha, beta, gamma, delta, _ = rows
    if not np.any(gamma != 0.0):
        return alpha, beta, delta, None
    if approximation == "mvc-tangent":
        X = np.maximum(problem.mvc, 0.0) ** 2
        xbound = np.stack([np.zeros(problem.N), X], 1)
    else:
        X = problem.sd_velocity_limit ** 2
        xbound = None
    chord = 1.0 / np.sqrt(np.maximum(X, X_FLOOR))[:, None]
    beta = beta + np.where(gamma < 0, gamma * chord, 0.0)
    if x_star is None and approximation == "velocity-bound":
        return alpha, beta, delta + np.where(gamma > 0, gamma * np.sqrt(X)[:, None], 0.0), xbound
    root = np.sqrt(np.maximum(X if x_star is None else x_star, X_FLOOR))[:, None]
    beta = beta + np.where(gamma > 0, gamma / (2.0 * root), 0.0)
    return alpha, beta, delta + np.where(gamma > 0, gamma * root / 2.0, 0.0), xbound


def describe_approximation(rows, approximation, passes):
    """extras['approximation'] for a problem with gamma != 0 rows (None when toppra is exact)."""
    _, _, gamma, _, labels = rows
    curved = np.nonzero(np.any(gamma != 0.0, axis=0))[0]
    if not curved.size:
        return None
    names = sorted({labels[j].split("seg")[0] for j in curved})
    first = ("tangent of sqrt(x) at x* = MVC^2, x <= MVC^2 imposed" if approximation == "mvc-tangent" else
             "sqrt(x) <= velocity-limit sd")
    return (f"conservative inner approximation, first pass {approximation} ({first}) in gamma > 0 rows, chord "
            f"of sqrt(x) in gamma < 0 rows; {passes - 1} further pass(es) with the tangent at the previous "
            f"profile; rows {', '.join(names)}")


def discretization_used(problem, params):
    """extras['toppra_discretization']: which of toppra's discretisations carries the rows."""
    if not problem.interpolation:
        return "collocation"
    if params[4]:
        return "interpolation (toppra's own)"
    return "interpolation (far rows from the behind coefficients, stacked as a collocation-type constraint)"


def _controllable_failure(problem, K):
    """Reason for toppra's None: the first stage (from the end) whose controllable set is empty."""
    bad = np.nonzero(np.isnan(K).any(axis=1))[0]
    if bad.size:
        return f"the controllable set is empty (or toppra could not compute it) at s = {problem.s[bad.max()]:.6f}"
    return f"the path cannot start from rest: K_0 = [{K[0, 0]:.3g}, {K[0, 1]:.3g}] at s = {problem.s[0]:.6f}"


def run_toppra(problem, a, b, c, xbound, interpolate, solver_wrapper):
    """One toppra solve on the rows: (sd or None, K, return code, build time, solve time)."""
    t0 = time.perf_counter()
    constraints = [RowConstraint(a, b, c, xbound, interpolate, seidel=solver_wrapper.lower() == "seidel"),
                   JointVelocityConstraint(problem.vmax)]
    instance = toppra.algorithm.TOPPRA(constraints, GridPath(problem), gridpoints=problem.s,
                                       solver_wrapper=solver_wrapper)
    t1 = time.perf_counter()
    _, sd, _, K = instance.compute_parameterization(0.0, 0.0, return_data=True)
    t2 = time.perf_counter()
    return sd, K, str(instance.problem_data.return_code), t1 - t0, t2 - t1


@dataclass
class ToppraSettings(Settings):
    solver_wrapper: str = "seidel"   # toppra's stage LP solver: its default 'seidel' ('hotqpoases'/'qpoases' need
                                     # qpOASES)
    approximation: str = "mvc-tangent"  # first pass for gamma != 0 rows: 'mvc-tangent' (tangent at MVC^2) or
                                        # 'velocity-bound' (sqrt(x) <= velocity-limit sd)
    passes: int = 3                  # toppra solves when the approximation is needed; each later pass re-tangents at
                                     # the previous profile


@register
class Toppra(Solver):
    name = "toppra"
    summary = ("TOPP-RA (toppra package) on the same gridpoints, collocation or interpolation; affine inner "
               "approximation of sd-linear rows")
    capabilities = Capabilities(viscous_friction=False, speed_dependent_torque=False)
    Settings = ToppraSettings
    setting_choices = {"approximation": APPROXIMATIONS}

    def warm_up(self, problem) -> None:
        load_proof(problem, self.solve(problem))   # its "optimal" is held to the proof (proven)

    checks_rest = False   # toppra's controllable sets find infeasibility itself (_failure)

    def _solve(self, problem) -> Solution:
        st = self.settings
        t0 = time.perf_counter()
        try:
            rows = problem.constraints.point_rows("ahead", speed=False)
            behind = problem.constraints.point_rows("behind", speed=False) if problem.interpolation else None
            note = describe_approximation(rows, st.approximation, st.passes)
            first = scheme_rows(problem, rows, behind, st.approximation)
        except ProblemError as exc:
            return failed(self.name, problem, "failed", str(exc))
        prep = time.perf_counter() - t0
        sd, K, code, tb, ts = run_toppra(problem, *first, st.solver_wrapper)
        exact = note is None
        extras = {"toppra_return_code": code, "controllable_sets": K, "scheme": problem.scheme,
                  "toppra_discretization": discretization_used(problem, first)}
        times = dict(build_time=prep + tb, solve_time=ts)
        failure = self._failure(problem, sd, K, exact)
        if failure is not None:
            return failed(self.name, problem, *failure, exact=exact, extras=extras, **times)
        if exact:   # toppra's greedy pass is optimal only where its condition holds: held to the proof
            return proven(problem, Solution(self.name, problem.s.copy(), np.asarray(sd, float), "optimal",
                                            extras=extras, **times))
        sd = self._retangent(problem, rows, behind, np.asarray(sd, float), extras, times)
        extras["approximation"] = note
        return Solution(self.name, problem.s.copy(), sd, "feasible", reason=note, exact=False, extras=extras, **times)

    def _retangent(self, problem, rows, behind, sd, extras, times):
        """Passes 2.. (module docstring): tangents at the previous profile; a pass is kept only if
        toppra succeeds and T does not grow. Updates extras (T_per_pass, K, code) and times."""
        history = [execution_time(problem.s, sd)]
        for _ in range(self.settings.passes - 1):
            t0 = time.perf_counter()
            x_star = np.maximum(sd**2, TANGENT_FLOOR * np.max(sd) ** 2)
            # x_star per point: the near rows of stage i take x*_i, the far rows x*_{i+1}
            rows_p = scheme_rows(problem, rows, behind, self.settings.approximation, x_star)
            times["build_time"] += time.perf_counter() - t0
            nxt, K, code, tb, ts = run_toppra(problem, *rows_p, self.settings.solver_wrapper)
            times["build_time"] += tb
            times["solve_time"] += ts
            if self._failure(problem, nxt, K, False) is not None or execution_time(problem.s, nxt) > history[-1]:
                break
            sd = np.asarray(nxt, float)
            history.append(execution_time(problem.s, sd))
            extras.update(toppra_return_code=code, controllable_sets=K)
        extras["T_per_pass"] = history
        return sd

    @staticmethod
    def _failure(problem, sd, K, exact):
        """(status, reason) when a toppra pass gave no usable profile, else None. An empty set of
        the approximation proves infeasibility only if the scenario fails at rest somewhere; where it
        does, the reason names the first such point first."""
        if sd is None:
            why = f"toppra: {_controllable_failure(problem, K)}"
            k = problem.infeasible_at_rest()
            if k is not None:   # named first: the first point that cannot be held (toppra's empty set lies after it)
                return "infeasible", f"{violated_at_rest(problem.s[k])}; {why}"
            if exact:
                return "infeasible", why
            return "failed", f"{why} under the conservative approximation (the scenario itself may be feasible)"
        if np.isnan(sd).any():
            return "failed", f"toppra's forward pass failed at s = {problem.s[int(np.nonzero(np.isnan(sd))[0][0])]:.6f}"
        if not np.isfinite(execution_time(problem.s, sd)):
            k = int(np.argmin(sd[1:-1])) + 1
            return "infeasible", f"toppra's profile rests on a segment: the path cannot be traversed (at s = {problem.s[k]:.6f})"
        return None
