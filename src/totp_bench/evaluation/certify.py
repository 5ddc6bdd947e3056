"""Certified refinement (`--certify TOL`): solve, check at the controller rate, split the segments
that exceed TOL, rebuild, solve again, until the independent check passes.

Round r: solve the problem; check the profile with the independent checker (checker.py) at
`rate`; if its worst torque or speed violation anywhere is at most TOL percent of the limit, the
trajectory is certified. Otherwise every segment whose samples exceed TOL is split into
p = clip(ceil((v / (SAFETY TOL))^(1/order)), 2, MAX_SPLIT) equal parts, v its worst violation
and order the scheme's error order between points (collocation O(Delta): 1, interpolation
O(Delta^2): 2); the new points are evaluated on the exact path (IK, exact q', q''; the old
points keep theirs, discretize.refined), the problem is rebuilt on them with the same limits and
scheme, and solved again. After `max_rounds` solves without passing, or when a solve fails, the
result is not certified, with the reason ("uncertified" status: the profile still holds the
limits at the grid points).

Path junctions are grid points of every discretisation, so no segment straddles a jump of q''
(a straddling segment stays violated however short it gets).

Learners (grid solvers): each round is a new grid (more points, the same M levels), so the
learner starts again from scratch on it, with the same seed; its episodes, first success and
convergence are those of the last round, and its computation time is the sum over the rounds.
Warm starts: a solver with warm_startable (casadi) gets the previous round's profile, x = sd^2
interpolated linearly onto the new points, as its initial point (IPOPT needs no feasible start;
if its point fails, casadi falls back to its own scp warm start). The others solve each round
anew: the integration-type solvers take milliseconds, and the convex ones need a feasible start
that an interpolated profile is not.

The computation time of a certified run is the wall-clock time of the whole loop: every solve,
every rebuild and every check."""

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import TotpError
from ..problem.discretize import refined
from ..problem.profile import execution_time
from ..problem.scheme import ERROR_ORDER
from .checker import check_solution

MAX_SPLIT = 16      # parts a segment is split into in one round, at most
SAFETY = 0.7        # aim below TOL when choosing the number of parts


@dataclass
class Certification:
    tolerance_pct: float
    rate: float
    max_rounds: int
    certified: bool = False
    reason: str = ""
    execution_time_uncertified: float = float("nan")
    rounds: list = field(default_factory=list)   # per solve: points, status, T, worst %, times

    @property
    def n_rounds(self) -> int:
        return len(self.rounds)

    def as_dict(self) -> dict:
        return {"tolerance_pct": self.tolerance_pct, "rate": self.rate, "max_rounds": self.max_rounds,
                "certified": self.certified, "reason": self.reason,
                "execution_time_uncertified": self.execution_time_uncertified, "rounds": self.rounds}


def split_points(s, segment_pct, tol_pct, scheme):
    """The new points of one refinement round (module docstring)."""
    bad = np.nonzero(segment_pct > tol_pct)[0]
    order = ERROR_ORDER[scheme]
    new = []
    for k in bad:
        ratio = segment_pct[k] / (SAFETY * tol_pct)
        parts = int(np.clip(np.ceil(ratio ** (1.0 / order)), 2, MAX_SPLIT))
        new.append(s[k] + (s[k + 1] - s[k]) * np.arange(1, parts) / parts)
    return np.concatenate(new) if new else np.zeros(0)


def certify(problem, solve, tol_pct, rate=1000.0, max_rounds=10, keep_samples=False):
    """Run the loop; `solve(problem, warm) -> Solution` never raises (run.solve_safely); warm is
    None in round 1, then the previous round's (s, sd). Returns (the last Solution, its problem,
    its CheckReport or None, the Certification); keep_samples keeps the controller-rate samples
    in the reports (check_solution)."""
    if not (tol_pct > 0 and np.isfinite(tol_pct)):
        raise ValueError(f"the certification tolerance must be a positive percentage, got {tol_pct}")
    cert = Certification(float(tol_pct), float(rate), int(max_rounds))
    sol, rep, warm, last = None, None, None, None
    for r in range(1, int(max_rounds) + 1):
        t0 = time.perf_counter()
        sol = solve(problem, warm)
        t1 = time.perf_counter()
        entry = {"round": r, "points": problem.N, "status": sol.status, "solve_time": sol.solve_time,
                 "solver_build_time": sol.build_time, "wall_solve": t1 - t0}
        cert.rounds.append(entry)
        if not sol.ok:
            cert.reason = f"round {r} ({problem.N} points): the solver returned {sol.status}: {sol.reason}"
            return _stop(sol, problem, last, cert)
        T = execution_time(sol.s, sol.sd)
        if r == 1:
            cert.execution_time_uncertified = T
        try:
            rep = check_solution(problem, sol, rate=rate, keep_samples=keep_samples)
        except TotpError as exc:   # e.g. more samples than the checker takes
            cert.reason = f"round {r} ({problem.N} points): the check failed: {exc}"
            return _stop(sol, problem, last, cert)
        entry.update(T=T, max_pct=rep.max_any_pct, worst=rep.worst, check_time=time.perf_counter() - t1)
        if rep.max_any_pct <= tol_pct:
            cert.certified = True
            return sol, problem, rep, cert
        last = (sol, problem, rep)
        if r == max_rounds:
            break
        t2 = time.perf_counter()
        warm = (sol.s, sol.sd)
        try:
            new = split_points(problem.s, rep.segment_pct, tol_pct, problem.scheme)
            problem = problem.with_points(refined(problem.path, problem.disc, new))
        except TotpError as exc:   # e.g. the IK meets a singularity at a new point
            cert.reason = f"round {r}: the refined points cannot be built: {exc}"
            return _stop(None, problem, last, cert)
        entry["rebuild_time"] = time.perf_counter() - t2
    w = rep.worst
    cert.reason = (f"not certified at {rate:g} Hz within {tol_pct:g} % after {cert.n_rounds} round(s) "
                   f"({problem.N} points): joint {w['joint']} exceeds its {w['what']} limit by {w['pct']:.3g} % "
                   f"at t = {w['t']:.4f} s (segment {w['segment']})")
    return sol, problem, rep, cert


def _stop(sol, problem, last, cert):
    """The result of a loop that cannot go on: the last checked profile of an earlier round (its
    grid-feasible profile, not certified), else the failed Solution itself."""
    if last is not None:
        return last[0], last[1], last[2], cert
    return sol, problem, None, cert
