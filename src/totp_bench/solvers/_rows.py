"""The canonical rows where a scheme imposes them (Rows), the exact-row check and clean-up of a
solver's profile (make_feasible), the tangent bound of sqrt(x): shared by socp, scp and casadi
(no backend needed here)."""

import hashlib
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError

SHRINKS = (0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)  # x -> (1 - eps) x, tried in order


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


def locate_infeasibility(problem) -> str | None:
    """Where an infeasible problem fails, from the exact phase-plane passes of NI-like (a quick
    reachability-like test); None if NI-like finds a feasible profile."""
    from .ni_like import NILike
    sol = NILike().solve(problem)
    return None if sol.ok else sol.reason
