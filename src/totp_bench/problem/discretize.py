"""Path discretisation (paper section 4.11, Fig. 2).

Uniform: N equally spaced points in s.

Selective (our reading of Fig. 2, which the text does not spell out): march along s and put the
next point as far ahead as possible while, for every joint j, |q'_j(s_next) - q'_j(s_k)| <= epsilon
and |q''_j(s_next) - q''_j(s_k)| <= sigma (and the same for every candidate in between). The
march runs over a fine candidate grid (q', q'' exact on each candidate), so the chosen points are
candidates. The paper's thresholds are epsilon = 0.01 and sigma = 0.1 (section 6.1).

Junctions (breakpoints, where q'' jumps: the line/arc junctions of the stadium): no refinement can
bring |delta q''| under sigma across a jump, so every breakpoint is a grid point of every
discretisation (uniform: the nearest point moves onto it, so N stays as asked), the test is
applied inside each smooth piece only, and the point at a breakpoint carries the q'' of the piece
ahead (the segment that starts there) in `qpp` and the q'' of the piece behind (the segment that
arrives there, used by the interpolation scheme) in `qpp_left`. The jump itself is reported as
`junction_jumps`. A segment never straddles a junction, so each segment's rows use its own
piece's one-sided q'' at both of its ends.

Refinement (`refined`): the points of a discretisation plus new ones, with q, q', q'' of the new
points from the exact path (IK by continuation, exact derivatives), never interpolated.

Targeting N: the paper reports 527 points for its own path scaling. Our s runs over [0, 1] for the
whole loop, so the raw thresholds give another count; `target_points` scales epsilon and sigma by
one common factor (bisection) until the count equals the target, and records the factor."""

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ProblemError

PAPER_EPSILON = 0.01
PAPER_SIGMA = 0.1
CANDIDATES = 4000   # fine grid (over the whole path) the selective march chooses from


@dataclass
class Discretisation:
    kind: str                     # "uniform" or "selective"
    s: np.ndarray
    q: np.ndarray
    qp: np.ndarray
    qpp: np.ndarray
    epsilon: float = float("nan")
    sigma: float = float("nan")
    scale: float = float("nan")
    info: dict = field(default_factory=dict)
    qpp_left: np.ndarray = None   # q'' of the piece behind each point (differs at junctions only)

    def __post_init__(self):
        if self.qpp_left is None:
            self.qpp_left = self.qpp.copy()

    @property
    def points(self) -> int:
        return int(self.s.size)


def with_left(path, s, q, qp, qpp):
    """q'' of the piece behind every point: qpp except at the path's breakpoints."""
    left = np.array(qpp, float, copy=True)
    b = np.asarray(path.breakpoints, float)
    if b.size:
        hit = np.nonzero(np.min(np.abs(s[:, None] - b[None, :]), axis=1) <= 1e-12)[0]
        if hit.size:
            left[hit] = path.qpp_left(s[hit], q[hit], qp[hit])
    return left


def snap_to_junctions(s, breakpoints):
    """Move the point nearest each breakpoint onto it (the ends stay; N is kept)."""
    s = np.array(s, float, copy=True)
    for b in np.asarray(breakpoints, float):
        i = int(np.argmin(np.abs(s - b)))
        if 0 < i < s.size - 1:
            s[i] = b
        else:  # the nearest point is an end: insert instead
            s = np.sort(np.append(s, b))
    return np.unique(s)


def uniform(path, points: int) -> Discretisation:
    if points < 3:
        raise ProblemError(f"--points must be at least 3, got {points}")
    s = snap_to_junctions(np.linspace(0.0, 1.0, int(points)), path.breakpoints)
    q, qp, qpp = path.evaluate(s)
    return Discretisation("uniform", s, q, qp, qpp, qpp_left=with_left(path, s, q, qp, qpp),
                          info={"junctions_snapped": int(len(path.breakpoints))})


def refined(path, disc: Discretisation, new_s) -> Discretisation:
    """`disc` with the points new_s added (certified refinement): the old points keep their
    values, the new ones are evaluated on the exact path."""
    new_s = np.setdiff1d(np.asarray(new_s, float), disc.s)
    if new_s.size == 0:
        return disc
    q_n, qp_n, qpp_n = path.evaluate(new_s, anchors=(disc.s, disc.q, disc.qp, disc.qpp))
    s = np.concatenate([disc.s, new_s])
    order = np.argsort(s, kind="stable")
    cat = lambda a, b: np.concatenate([a, b])[order]  # noqa: E731
    q, qp = cat(disc.q, q_n), cat(disc.qp, qp_n)
    qpp, left = cat(disc.qpp, qpp_n), cat(disc.qpp_left, qpp_n)
    info = dict(disc.info, refined_from=int(disc.s.size))
    return Discretisation(disc.kind, s[order], q, qp, qpp, disc.epsilon, disc.sigma, disc.scale, info, left)


def _candidates(path, count):
    edges = path.pieces()
    parts = []
    for a, b in zip(edges[:-1], edges[1:]):
        m = max(4, int(np.ceil((b - a) * count)))
        parts.append(np.linspace(a, b, m + 1)[:-1])
    s = np.concatenate(parts + [[1.0]])
    piece = np.searchsorted(edges, s, side="right") - 1
    piece[-1] = len(edges) - 2
    return s, piece


@njit(cache=True)
def _march(qp, qpp, piece, eps, sig):
    """Indices of the selected candidates (compiled: the bisection on the scale calls it often)."""
    n, nj = qp.shape
    out = np.empty(n, np.int64)
    out[0] = 0
    cnt, k = 1, 0
    while k < n - 1:
        e = k + 1  # the next forced point: a piece start (breakpoint) or the last candidate
        while e < n - 1 and piece[e] == piece[k]:
            e += 1
        j = k + 1
        while j < e:
            bad = False
            for c in range(nj):
                if abs(qp[j, c] - qp[k, c]) > eps or abs(qpp[j, c] - qpp[k, c]) > sig:
                    bad = True
                    break
            if bad:
                break
            j += 1
        nxt = e if j == e else max(j - 1, k + 1)
        out[cnt] = nxt
        cnt += 1
        k = nxt
    return out[:cnt]


def selective(path, epsilon=PAPER_EPSILON, sigma=PAPER_SIGMA, target_points=None,
              candidates=CANDIDATES) -> Discretisation:
    if epsilon <= 0 or sigma <= 0:
        raise ProblemError("selective thresholds epsilon and sigma must be > 0")
    s_c, piece = _candidates(path, candidates)
    q, qp, qpp = path.evaluate(s_c)
    scale = 1.0
    idx = _march(qp, qpp, piece, epsilon, sigma)
    if target_points is not None:
        target = int(target_points)
        n_forced = len(path.breakpoints) + 2
        if target < n_forced + 1 or target > s_c.size:
            raise ProblemError(f"selective target of {target} points is outside [{n_forced + 1}, {s_c.size}] for this path")
        lo, hi = 1e-4, 1e4   # count(scale) is non-increasing in scale
        best = (abs(idx.size - target), scale, idx)
        for _ in range(80):
            mid = np.sqrt(lo * hi)
            cand = _march(qp, qpp, piece, epsilon * mid, sigma * mid)
            if abs(cand.size - target) < best[0]:
                best = (abs(cand.size - target), mid, cand)
            if cand.size == target:
                break
            if cand.size > target:
                lo = mid
            else:
                hi = mid
        _, scale, idx = best
    jumps = []
    for b in path.breakpoints:
        _, _, left = path.evaluate([max(b - 1e-9, 0.0)])
        ib = np.searchsorted(s_c, b)
        jumps.append(float(np.max(np.abs(qpp[ib] - left[0]))))
    return Discretisation("selective", s_c[idx], q[idx], qp[idx], qpp[idx], epsilon * scale, sigma * scale, scale,
                          info={"candidates": int(s_c.size), "junction_jumps": jumps,
                                "paper_epsilon": epsilon, "paper_sigma": sigma},
                          qpp_left=with_left(path, s_c[idx], q[idx], qp[idx], qpp[idx]))
