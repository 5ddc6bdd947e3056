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

Velocity reversals (where some q'_j of a joint with Coulomb friction changes sign: the joint stops
and turns, and its friction jumps from +Fc to -Fc, a jump of the torque along the path) are grid
points too, located
by regula falsi on the exact q'_j to REVERSAL_TOL in s, and moved onto like the junctions; the
problem gives them one-sided friction signs (problem.py). Without them a segment across a
reversal has an O(Delta) torque error under either scheme, which a check at any rate can step over.

Refinement (`refined`): the points of a discretisation plus new ones, with q, q', q'' of the new
points from the exact path (IK by continuation, exact derivatives), never interpolated.

Targeting N: the paper reports 527 points for its own path scaling. Our s runs over [0, 1] for the
whole loop, so the raw thresholds give another count; `target_points` scales epsilon and sigma by
one common factor (bisection) until the count equals the target, and records the factor."""

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ProblemError
from ..model.robot import QD_DEADBAND

REVERSAL_TOL = 1e-13   # |s - s*| of a located velocity reversal
MERGE_TOL = 1e-9       # reversals (of several joints) closer than this in s are one point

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


def force_points(s, forced):
    """s with every forced location (junctions, velocity reversals) among its points: the nearest
    point that is not an end or already forced moves onto it, so N is kept; where there is none
    within half a spacing, the location is inserted. Returns (s, moved mask, inserted count)."""
    s = np.array(s, float, copy=True)
    fixed = np.zeros(s.size, bool)
    fixed[0] = fixed[-1] = True
    extra = []
    forced = np.sort(np.asarray(forced, float))
    if forced.size:
        forced = forced[np.concatenate([[True], np.diff(forced) > MERGE_TOL])]
    moved = np.zeros(s.size, bool)
    for b in forced:
        d = np.abs(s - b)
        hit = np.nonzero(d <= MERGE_TOL)[0]
        if hit.size:   # a point is (nearly) there already: it becomes the location
            i = int(hit[0])
            if s[i] != b and not fixed[i]:
                s[i], moved[i] = b, True
            fixed[i] = True
            continue
        d[fixed] = np.inf
        i = int(np.argmin(d))
        if np.isfinite(d[i]) and s[i - 1] < b < s[i + 1]:
            s[i] = b
            fixed[i] = moved[i] = True
        else:
            extra.append(b)
    if extra:
        s = np.concatenate([s, extra])
        moved = np.concatenate([moved, np.ones(len(extra), bool)])
        order = np.argsort(s, kind="stable")
        s, moved = s[order], moved[order]
    return s, moved, len(extra)


def coulomb_joints(path):
    """Mask of the joints whose reversals matter: those with Coulomb friction (a reversal of a
    joint without it changes no torque); None (all) for a path that knows no robot."""
    robot = getattr(path, "robot", None)
    return None if robot is None else np.asarray(robot.coulomb, float) > 0


def velocity_reversals(path, s, q, qp, qpp, joints=None):
    """The s where some q'_j changes sign between consecutive points (module docstring); joints:
    a mask of the joints to look at (default all)."""
    sgn = np.where(np.abs(qp) > QD_DEADBAND, np.sign(qp), 0.0)
    flips = sgn[:-1] * sgn[1:] < 0
    if joints is not None:
        flips &= np.asarray(joints, bool)[None, :]
    k, j = np.nonzero(flips)
    if not k.size:
        return np.zeros(0)
    anchors = (s, q, qp, qpp)
    lo, hi, flo, fhi = s[k].copy(), s[k + 1].copy(), qp[k, j].copy(), qp[k + 1, j].copy()
    x = lo - flo * (hi - lo) / (fhi - flo)
    side = np.zeros(k.size)
    for _ in range(60):      # Illinois regula falsi on q'_j(s), bracketed
        fx = path.evaluate(x, anchors=anchors)[1][np.arange(k.size), j]
        done = (np.abs(fx) <= 1e-14) | (hi - lo <= REVERSAL_TOL)
        if done.all():
            break
        left = np.sign(fx) == np.sign(flo)
        fhi = np.where(left & (side > 0), 0.5 * fhi, fhi)
        flo = np.where(~left & (side < 0), 0.5 * flo, flo)
        lo, flo = np.where(left, x, lo), np.where(left, fx, flo)
        hi, fhi = np.where(left, hi, x), np.where(left, fhi, fx)
        side = np.where(left, 1.0, -1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = np.where(fhi != flo, lo - flo * (hi - lo) / (fhi - flo), 0.5 * (lo + hi))
        x = np.where(done, x, np.clip(nxt, lo, hi))   # a located root stays where it was found
    out = np.sort(x)
    keep = np.concatenate([[True], np.diff(out) > MERGE_TOL])
    return out[keep]


def _with_forced(path, s, q, qp, qpp, info, reversals=None):
    """The points with the junctions and velocity reversals among them, re-evaluated where moved;
    reversals None: located between these points."""
    rev = velocity_reversals(path, s, q, qp, qpp, coulomb_joints(path)) if reversals is None else np.asarray(reversals, float)
    forced = np.concatenate([np.asarray(path.breakpoints, float), rev])
    s2, moved, inserted = force_points(s, forced)
    if moved.any() or s2.size != s.size:
        keep = ~moved
        q2 = np.empty((s2.size, q.shape[1])); qp2 = np.empty_like(q2); qpp2 = np.empty_like(q2)
        old = np.searchsorted(s, s2[keep])
        q2[keep], qp2[keep], qpp2[keep] = q[old], qp[old], qpp[old]
        q2[moved], qp2[moved], qpp2[moved] = path.evaluate(s2[moved], anchors=(s, q, qp, qpp))
        s, q, qp, qpp = s2, q2, qp2, qpp2
    info = dict(info, junctions=int(len(path.breakpoints)), velocity_reversals=[float(v) for v in rev],
                forced_points_inserted=int(inserted))
    return s, q, qp, qpp, info


def uniform(path, points: int) -> Discretisation:
    if points < 3:
        raise ProblemError(f"--points must be at least 3, got {points}")
    s = np.linspace(0.0, 1.0, int(points))
    s, _, _ = force_points(s, path.breakpoints)
    q, qp, qpp = path.evaluate(s)
    s, q, qp, qpp, info = _with_forced(path, s, q, qp, qpp, {})
    return Discretisation("uniform", s, q, qp, qpp, qpp_left=with_left(path, s, q, qp, qpp), info=info)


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
    # velocity reversals located on the fine candidate grid become candidates and forced points of
    # the march (edges of its pieces, like the junctions): the thresholds still hold around them
    rev = velocity_reversals(path, s_c, q, qp, qpp, coulomb_joints(path))
    if rev.size:
        rq, rqp, rqpp = path.evaluate(rev, anchors=(s_c, q, qp, qpp))
        order = np.argsort(np.concatenate([s_c, rev]), kind="stable")
        s_c = np.concatenate([s_c, rev])[order]
        q, qp, qpp = (np.concatenate([a, b])[order] for a, b in ((q, rq), (qp, rqp), (qpp, rqpp)))
        edges = np.concatenate([path.pieces()[:-1], rev, [1.0]])
        edges.sort()
        piece = np.searchsorted(edges, s_c, side="right") - 1
        piece[-1] = len(edges) - 2
    scale = 1.0
    idx = _march(qp, qpp, piece, epsilon, sigma)
    if target_points is not None:
        target = int(target_points)
        n_forced = len(path.breakpoints) + len(rev) + 2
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
    s, qs, qps, qpps = s_c[idx], q[idx], qp[idx], qpp[idx]
    info = {"candidates": int(s_c.size), "junction_jumps": jumps, "paper_epsilon": epsilon, "paper_sigma": sigma,
            "junctions": int(len(path.breakpoints)), "velocity_reversals": [float(v) for v in rev]}
    return Discretisation("selective", s, qs, qps, qpps, epsilon * scale, sigma * scale, scale, info=info,
                          qpp_left=with_left(path, s, qs, qps, qpps))
