"""Solve one problem with one solver and evaluate it the same way for every solver: metrics from
the profile, the independent check, and the summary row of the paper's figures; with `certify`,
the certified refinement loop (certify.py) around the solve.

Computation times are counted the same way for every solver and every command (caches.py):
- one warm-up (Solver.warm_up: a solve, and the proof where a timed solve may reach it) on the
  first WARM_UP_POINTS points per solver and process loads the compiled code (numba kernels,
  from numba's disk cache) before the timed solve, as the paper's MATLAB times exclude MATLAB's
  start-up; its wall time is reported as its own column, `load_time` (0 when already loaded);
- the timed solve gets the problem without its cached MVC (DiscreteProblem.uncached) and with
  the per-solve caches cleared (a compiled SOCP, a CasADi graph: caches.clear_per_solve), so
  every solver pays for the precomputation it uses, whatever ran before it in the process;
- a solve's computation time covers the whole `solve` call (Solver.solve, the template of every
  solve: base.covering): work a solver did outside its own timers is added to its solve time."""

import dataclasses
import time
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field

import numpy as np

from ..caches import Cache, clear_per_solve
from ..errors import TotpError
from ..solvers.base import Solution
from .certify import Certification, certify as certify_loop
from .checker import CheckReport, check_solution
from .metrics import metrics

WARM_UP_POINTS = 12
WARMED = Cache("warmed-up solvers", "the seconds of each warm-up (its load_time), per solver, settings, scheme and limits",
               "the process: each is warmed up once (warm_up_key); clear_all() makes the next run warm it again", 1000)
UNCERTIFIED = "uncertified"   # status of a run whose certification failed (the profile holds at grid points)

SUMMARY_COLUMNS = ["solver", "robot", "path", "torque", "friction", "points", "grid_m", "seed", "status",
                   "execution_time", "return", "computation_time", "first_success_episode", "converged",
                   "convergence_episode", "max_violation_pct",
                   # beyond the paper's figures
                   "max_grid_violation_pct", "exact", "build_time", "solve_time", "discretisation", "reason",
                   # executability (the constraint scheme and certified refinement)
                   "scheme", "check_rate_hz", "executable", "certified", "certify_tolerance_pct", "certify_rounds",
                   "final_points", "execution_time_uncertified", "initial_points",
                   # the one-off loading of compiled code before the timed solve (not in computation_time)
                   "load_time",
                   # learners: the best feasible exploitation seen and its episode (also on a failed "final
                   # exploitation infeasible" row, whose status and reason flag it)
                   "best_exploitation_return", "best_exploitation_episode",
                   # planning with headroom (lowered limits) or on a model set (robust)
                   "headroom", "model_set"]
# the closed-loop execution of the run (--execute; execution/on_plants.py): blank without one. exec_plant is the
# plant of the largest path error; every other figure is the worst over the plants executed (the nominal one
# included); exec_settling_time and exec_completion_time are inf when a plant did not settle in the window
EXECUTION_COLUMNS = ["exec_plant", "exec_path_error_max_mm", "exec_path_error_nominal_mm", "exec_path_error_rms_mm",
                     "exec_orientation_error_max_deg", "exec_saturated_share", "exec_worst_demand_pct",
                     "exec_settling_time", "exec_completion_time", "exec_plants", "exec_rate_hz", "exec_mode",
                     "exec_setpoints", "exec_reason"]
SUMMARY_COLUMNS += EXECUTION_COLUMNS


@dataclass
class RunResult:
    solution: Solution
    problem: object
    check: CheckReport | None
    settings: dict
    row: dict = field(default_factory=dict)
    certification: Certification | None = None


def warm_up(solver, problem, loading=None) -> float:
    """Run a solver's warm-up (Solver.warm_up: a solve, and the proof where a timed solve may
    reach it) on the first few points before its timed run, so that its computation time does not
    include the one-off loading of compiled (numba) code. Once per solver and process; failures
    are ignored. `loading(name)`, a context manager (the CLI's progress line), is entered around
    a warm-up that runs. Returns the seconds it took (0 when the solver was warm)."""
    def solve_head() -> float:
        t0 = time.perf_counter()
        with (loading(solver.name) if loading is not None else nullcontext()):
            try:
                solver.warm_up(problem.head(min(WARM_UP_POINTS, problem.N)))
            except Exception:  # noqa: BLE001 - a warm-up only
                pass
        return time.perf_counter() - t0
    seconds, warm = WARMED.get(warm_up_key(solver, problem), solve_head)
    return 0.0 if warm else seconds


def warm_up_key(solver, problem) -> tuple:
    """What decides which compiled code a timed solve reaches: the solver, its settings but the
    seed, the scheme and the limits (another scheme, torque mode or a prior setting takes other
    kernels, or the same ones with other types): one warm-up for each."""
    st = {k: v for k, v in dataclasses.asdict(solver.settings).items() if k != "seed"}
    return solver.name, problem.scheme, problem.torque, problem.friction, tuple(sorted(st.items()))


def solve_safely(solver, problem, warm=None) -> Solution:
    """A solver that raises becomes a failed Solution with the reason (sweeps go on). `warm`
    (s, sd) is passed to the solvers that take a warm start."""
    problem = problem.uncached()
    clear_per_solve()   # a compiled SOCP or CasADi graph of an earlier solve: this one pays for its own
    t0 = time.perf_counter()
    try:
        if warm is not None and solver.warm_startable:
            sol = solver.solve(problem, warm=warm)
        else:
            sol = solver.solve(problem)
        return sol
    except TotpError as exc:
        reason = str(exc)
    except Exception as exc:  # a solver bug or a backend error must not end a sweep
        reason = f"{type(exc).__name__}: {exc}"
    return Solution(solver.name, problem.s.copy(), np.full(problem.N, np.nan), "failed", reason=reason,
                    solve_time=time.perf_counter() - t0)


def _blank(v):
    return "" if v is None else v


def summary_row(problem, solver, solution, check, cert=None, initial_points=None, verdict_tol=None,
                load_time=0.0) -> dict:
    m = metrics(solution)
    st = solver.settings
    grid = solver.capabilities.grid
    ex = solution.extras
    rl = "first_success_episode" in ex
    return {
        "solver": solver.name, "robot": problem.robot.name, "path": problem.path.name,
        "torque": problem.torque, "friction": problem.friction, "points": problem.N,
        "grid_m": getattr(st, "levels", "") if grid else "",
        "seed": st.seed if rl else "",
        "status": solution.status,
        "execution_time": m.execution_time if solution.ok else "",
        "return": m.ret if solution.ok else "",
        "computation_time": m.computation_time,
        "first_success_episode": _blank(ex.get("first_success_episode")) if rl else "",
        "converged": _blank(ex.get("converged")) if rl else "",
        "convergence_episode": _blank(ex.get("convergence_episode")) if rl else "",
        "max_violation_pct": check.max_violation_pct if check else "",
        "max_grid_violation_pct": check.max_grid_violation_pct if check else "",
        "exact": solution.exact, "build_time": solution.build_time, "solve_time": solution.solve_time,
        "discretisation": problem.disc.kind, "reason": solution.reason,
        "scheme": problem.scheme, "check_rate_hz": check.rate if check else "",
        "executable": check.executable(verdict_tol) if check else "",
        "certified": cert.certified if cert else "",
        "certify_tolerance_pct": cert.tolerance_pct if cert else "",
        "certify_rounds": cert.n_rounds if cert else "",
        "final_points": problem.N,
        "execution_time_uncertified": (cert.execution_time_uncertified if cert else
                                       (m.execution_time if solution.ok else "")),
        "initial_points": problem.N if initial_points is None else initial_points,
        "load_time": load_time,
        "best_exploitation_return": _blank(ex.get("best_exploitation_return")) if rl else "",
        "best_exploitation_episode": _blank(ex.get("best_exploitation_episode")) if rl else "",
        "headroom": problem.headroom.describe(),
        "model_set": ", ".join(mc.name for mc in problem.models),
        **{c: "" for c in EXECUTION_COLUMNS},
    }


@contextmanager
def reporting(solver, progress):
    """Within the block, solver.progress = progress (then as before); nothing for progress None or a
    solver without a `progress` attribute (only the learners report their progress)."""
    if progress is None or not hasattr(solver, "progress"):
        yield
        return
    before = solver.progress
    solver.progress = progress
    try:
        yield
    finally:
        solver.progress = before


def run(problem, solver, check=True, rate=1000.0, certify=None, max_rounds=10, keep_samples=False,
        progress=None, loading=None) -> RunResult:
    """Solve and check once; with certify = TOL [%], the certified refinement loop (certify.py).
    The solver is warmed up first (warm_up: once per process). `progress`, a callable, is set as
    the solver's `progress` (the learners call it with a dict after each chunk of episodes) for the
    timed solve(s) only, not for the warm-up; `loading` goes to warm_up."""
    settings = dataclasses.asdict(solver.settings)
    load_time = warm_up(solver, problem, loading)
    if certify is not None:
        n0 = problem.N
        t0 = time.perf_counter()
        with reporting(solver, progress):
            sol, problem, rep, cert = certify_loop(problem, lambda p, w: solve_safely(solver, p, w), certify, rate,
                                                   max_rounds, keep_samples)
        total = time.perf_counter() - t0
        # computation time = the whole loop: solve_time sums the solver's solve time of every round,
        # build_time the rest (the solvers' set-up, rebuilding the problem on new points, the checks)
        sol.solve_time = sum(r["solve_time"] for r in cert.rounds)
        sol.build_time = max(total - sol.solve_time, 0.0)
        sol.extras["certification"] = cert.as_dict()
        if sol.ok:
            if not cert.certified:
                sol.status = UNCERTIFIED
                sol.reason = cert.reason + (f"; {sol.reason}" if sol.reason else "")
        elif cert.n_rounds > 1:
            sol.reason = cert.reason
        row = summary_row(problem, solver, sol, rep, cert, initial_points=n0, verdict_tol=certify, load_time=load_time)
        return RunResult(sol, problem, rep, settings, row, cert)
    with reporting(solver, progress):
        sol = solve_safely(solver, problem)
    rep = None
    if check and sol.ok:
        rep = check_solution(problem, sol, rate=rate, keep_samples=keep_samples)
    return RunResult(sol, problem, rep, settings, summary_row(problem, solver, sol, rep, load_time=load_time))
