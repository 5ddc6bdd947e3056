"""Exact projection of tool points on a path's geometry: the distance to the nearest point of the
curve (not to the nearest sample), the s of that point, and the tool rotation the path asks for
there.

- A CartesianPath whose geometry is a chain of lines and circular arcs (model/geometry.py:
  stadium, polyline, circle): closed form per piece (a line: the clipped foot of the
  perpendicular; an arc: the angle of the point in the arc's plane, clipped to the arc, else the
  nearer end), the minimum over the pieces; exact to round-off (about 1e-16 m). The rotation is
  the geometry's fixed tool rotation.
- Any other curve (a CartesianPath with another geometry; a SplinePath, whose tool curve is
  FK(q(s)) of the robot): a lattice of LATTICE points brackets every candidate local minimum
  (two lattice intervals around it), then a golden-section search, vectorised over all points
  and candidates (one curve evaluation per step for all of them; scipy's minimize_scalar, one
  call per point, took 1 ms a point), refines each to XATOL in s; for a SplinePath the rotation
  is that of FK(q(s*)).
Ties (a closed path's start and end are one point) go to the s nearest the caller's hint (the
reference's s at that tick)."""

import numpy as np
import pinocchio as pin

from ..model.geometry import Arc, Line

LATTICE = 2001        # lattice points of the generic projection
XATOL = 1e-12         # s tolerance of the golden-section refinement (the distance then holds to far below 1e-9 m)
TIE = 1e-12           # [m] candidates this close in distance are a tie (broken by the hint)


class PiecewiseProjector:
    """Closed-form projection on a chain of Line and Arc pieces (module docstring)."""

    def __init__(self, geometry):
        self.pieces = list(geometry.pieces)
        lens = np.array([pc.length for pc in self.pieces])
        self.L = float(lens.sum())
        edges = np.concatenate([[0.0], np.cumsum(lens)]) / self.L   # as PiecewiseCurve._set_pieces
        edges[-1] = 1.0
        self.edges = edges
        self.R = np.asarray(geometry.rotation, float)

    def _piece(self, pc, X):
        """Nearest point of one piece: (distance, arc length into the piece)."""
        if isinstance(pc, Line):
            ell = np.clip((X - pc.start) @ pc.direction, 0.0, pc.length)
            foot = pc.start + ell[:, None] * pc.direction
            return np.linalg.norm(X - foot, axis=1), ell
        rel = X - pc.centre
        a, b = rel @ pc.radial0, rel @ pc.tangent0
        th = np.mod(np.arctan2(b, a), 2.0 * np.pi)
        inside = th <= pc.angle
        ends = np.array([0.0, pc.angle])
        # outside the arc: the nearer of its two ends
        pe = pc.centre + pc.radius * (np.cos(ends)[:, None] * pc.radial0 + np.sin(ends)[:, None] * pc.tangent0)
        d_end = np.linalg.norm(X[:, None, :] - pe[None, :, :], axis=2)
        phi = np.where(inside, th, ends[np.argmin(d_end, axis=1)])
        p = pc.centre + pc.radius * (np.cos(phi)[:, None] * pc.radial0 + np.sin(phi)[:, None] * pc.tangent0)
        return np.linalg.norm(X - p, axis=1), pc.radius * phi

    def project(self, X, hint=None):
        X = np.atleast_2d(np.asarray(X, float))
        D = np.empty((X.shape[0], len(self.pieces)))
        Ssel = np.empty_like(D)
        for k, pc in enumerate(self.pieces):
            if not isinstance(pc, (Line, Arc)):
                raise TypeError(f"unknown piece {type(pc).__name__}")
            d, ell = self._piece(pc, X)
            D[:, k] = d
            Ssel[:, k] = np.minimum(self.edges[k] + ell / self.L, self.edges[k + 1])
        return _pick(D, Ssel, hint) + (np.broadcast_to(self.R, (X.shape[0], 3, 3)),)


def _pick(D, S, hint):
    """(distance, s) of the best candidate per row; ties within TIE go to the s nearest the hint."""
    best = D.min(axis=1)
    if hint is None:
        i = np.argmin(D, axis=1)
    else:
        key = np.where(D <= best[:, None] + TIE, np.abs(S - np.asarray(hint, float)[:, None]), np.inf)
        i = np.argmin(key, axis=1)
    r = np.arange(D.shape[0])
    return D[r, i], S[r, i]


class CurveProjector:
    """Lattice + golden-section projection on any curve (module docstring). points(s) -> (m, 3)
    for an array of s; rotation(s) -> (m, 3, 3) likewise, or one fixed (3, 3) rotation."""

    def __init__(self, points, rotation, lattice=LATTICE):
        self.points, self.rotation = points, rotation
        self.ls = np.linspace(0.0, 1.0, lattice)
        self.lp = np.asarray(points(self.ls), float)
        self.spacing = float(np.max(np.linalg.norm(np.diff(self.lp, axis=0), axis=1)))

    def _candidates(self, X):
        """(row, lattice index) of every lattice local minimum within one lattice spacing of the
        row's nearest lattice point (usually one per row; two where the curve passes twice)."""
        rows, idx = [], []
        for r, x in enumerate(X):
            d = np.linalg.norm(self.lp - x, axis=1)
            left, right = np.r_[np.inf, d[:-1]], np.r_[d[1:], np.inf]
            c = np.nonzero((d <= left) & (d <= right) & (d <= d.min() + self.spacing))[0]
            rows.extend([r] * c.size)
            idx.extend(c.tolist())
        return np.asarray(rows, int), np.asarray(idx, int)

    def project(self, X, hint=None):
        X = np.atleast_2d(np.asarray(X, float))
        m = X.shape[0]
        rows, idx = self._candidates(X)
        x = X[rows]
        lo = self.ls[np.maximum(idx - 1, 0)]
        hi = self.ls[np.minimum(idx + 1, self.ls.size - 1)]
        f = lambda s: np.sum((np.asarray(self.points(s), float) - x) ** 2, axis=1)  # noqa: E731
        # golden-section search on every bracket at once (vectorised: one curve evaluation per step)
        g = (np.sqrt(5.0) - 1.0) / 2.0
        a, b = lo.copy(), hi.copy()
        c, d = b - g * (b - a), a + g * (b - a)
        fc, fd = f(c), f(d)
        while np.max(b - a) > XATOL:
            left = fc < fd
            b = np.where(left, d, b)
            a = np.where(left, a, c)
            c_new, d_new = b - g * (b - a), a + g * (b - a)
            keep_c, keep_d = np.where(left, c, d), np.where(left, fc, fd)   # the surviving inner point
            c = np.where(left, c_new, keep_c)
            d = np.where(left, keep_c, d_new)
            f_new = f(np.where(left, c_new, d_new))
            fc = np.where(left, f_new, keep_d)
            fd = np.where(left, keep_d, f_new)
        s_in = 0.5 * (a + b)
        S = np.column_stack([s_in, lo, hi])      # the bracket's ends too (the curve's ends, a lattice edge)
        F = np.column_stack([f(s_in), f(lo), f(hi)])
        j = np.argmin(F, axis=1)
        cand_s = S[np.arange(S.shape[0]), j]
        cand_d = np.sqrt(np.maximum(F[np.arange(S.shape[0]), j], 0.0))
        # back to one row per point (pad the candidates of each point)
        k = np.bincount(rows, minlength=m).max()
        D, SS = np.full((m, k), np.inf), np.zeros((m, k))
        slot = np.zeros(m, int)
        for r, dd, ss in zip(rows, cand_d, cand_s):
            D[r, slot[r]], SS[r, slot[r]] = dd, ss
            slot[r] += 1
        dist, s_out = _pick(D, SS, hint)
        if callable(self.rotation):
            R = np.asarray(self.rotation(s_out), float)
        else:
            R = np.broadcast_to(np.asarray(self.rotation, float), (m, 3, 3))
        return dist, s_out, R


def _fk(robot):
    data = robot.model.createData()
    fid = robot.tool_frame_id

    def pose(q):
        pin.framesForwardKinematics(robot.model, data, np.asarray(q, float))
        return data.oMf[fid]
    return pose


def projector(path, robot):
    """The projector of a path (module docstring); robot gives FK for a joint-space path."""
    geometry = getattr(path, "geometry", None)
    if geometry is not None:
        pieces = getattr(geometry, "pieces", None)
        if pieces is not None and all(isinstance(pc, (Line, Arc)) for pc in pieces):
            return PiecewiseProjector(geometry)
        return CurveProjector(lambda s: geometry.evaluate(s)[0], np.asarray(geometry.rotation, float))

    def poses(s):
        return tool_poses(robot, path.evaluate(np.clip(s, 0.0, 1.0))[0])
    return CurveProjector(lambda s: poses(s)[0], lambda s: poses(s)[1])


def path_end(path, robot) -> np.ndarray:
    """The tool position at the path's end s = 1 (the geometry's, or FK of q(1))."""
    geometry = getattr(path, "geometry", None)
    if geometry is not None:
        return np.asarray(geometry.evaluate([1.0])[0][0], float)
    return _fk(robot)(path.evaluate([1.0])[0][0]).translation.copy()


def tool_poses(robot, Q):
    """(positions (m, 3), rotations (m, 3, 3)) of the robot's tool frame at the joint states Q."""
    data = robot.model.createData()
    fid, model = robot.tool_frame_id, robot.model
    P, R = np.empty((len(Q), 3)), np.empty((len(Q), 3, 3))
    for i, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        P[i], R[i] = M.translation, M.rotation
    return P, R


def rotation_angle_deg(R_ref, R) -> np.ndarray:
    """Angle [deg] of R_ref^T R per row (atan2 of its sine and cosine parts: accurate at 0 and 180)."""
    E = np.einsum("mji,mjk->mik", R_ref, R)
    tr = np.trace(E, axis1=1, axis2=2)
    w = np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], axis=1)
    return np.degrees(np.arctan2(0.5 * np.linalg.norm(w, axis=1), 0.5 * (tr - 1.0)))
