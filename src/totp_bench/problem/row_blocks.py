"""The canonical rows where a scheme imposes them, as blocks (Rows): the layout of the convex and
nonlinear programs (socp, scp, casadi) and of the exact-row check of a profile. Built by
constraints.ConstraintRows.blocks, the one builder of the rows."""

import hashlib
from dataclasses import dataclass

import numpy as np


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
        """The problem's blocks, built once (constraints.ConstraintRows.blocks)."""
        return problem.constraints.blocks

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
