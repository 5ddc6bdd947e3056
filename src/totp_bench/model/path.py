"""Joint-space paths q(s), s in [0, 1], with exact q'(s) and q''(s): the geometry and the inverse
kinematics. Built from a path file by path_file.py (the file format).

- CartesianPath: a tool path (geometry.py: a stadium, a blended polyline or a circle) tracked by
  inverse kinematics with pinocchio, staying on the branch of the seed by continuation.
  q' = J^-1 [p'; 0] and q'' = J^-1([p''; 0] - (dJ/ds) q'), with the drift (dJ/ds) q' taken from
  pinocchio's classical frame acceleration at (q, q', 0). Nothing here uses finite differences
  of IK samples.
  Redundant arms (more than 6 joints; docs/adding-a-robot.md): J^-1 is the pseudo-inverse J+,
  so q' = J+ [p'; 0] is the minimum-norm joint velocity and the Newton corrections are
  minimum-norm steps (row space of J): the extra degree of freedom follows the continuation's
  second-order predictor. That walk depends on the steps it takes, so a redundant path walks a
  fixed lattice of s (LATTICE_STEP, from the seed) once, and every other s is one predictor +
  Newton step from the lattice point below it: q(s) is then the same function of s whoever asks
  (the problem, the checker, a trajectory file read back). A closed Cartesian path need not close
  in joint space under this rule. `ik_fixed_joint` (path file) holds one joint at its seed value
  instead: the IK of the other six is square, locally unique, and a closed path closes.
- SplinePath: a C2 cubic spline through joint-space waypoints (for tests and users without a
  Cartesian path).

At a breakpoint (line/arc junction) q'' jumps; every function here returns the one-sided value of
the piece AHEAD (s+), the value the constraints of the segment starting there use, except
`qpp_left`, the value of the piece BEHIND (s-), used by the segment arriving there."""

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from ..errors import PathError

IK_TOL = 1e-10        # residual (m and rad) of the IK solution
MAX_IK_STEP = 0.002   # largest s step of the continuation (keeps one branch)
ANCHORED_STEP = 0.01  # largest step from a point already solved nearby (anchors): the second-order
                      # prediction from its q', q'' is within 1e-5 rad there
SINGULAR = 1e-6      # smallest / largest singular value of J below this: a kinematic singularity
LATTICE_STEP = 1.0 / 1000  # s step of the fixed continuation lattice of a redundant path (module docstring)


class JointPath(ABC):
    name = "path"
    breakpoints = np.zeros(0)

    @abstractmethod
    def evaluate(self, s, anchors=None):
        """q, q', q'' at the given s (each shape (len(s), n)); `anchors` (points already
        evaluated) may speed it up, never change it beyond the IK tolerance."""

    def qpp_left(self, s, q, qp):
        """q'' of the piece behind s (s-), given q and q' there (continuous); equal to the value
        ahead except at a breakpoint. A path without breakpoints returns its q''."""
        return self.evaluate(s)[2]

    def pieces(self):
        """Edges of the smooth pieces, [0, b1, ..., 1]."""
        return np.concatenate([[0.0], np.asarray(self.breakpoints, float), [1.0]])


class SplinePath(JointPath):
    def __init__(self, waypoints, s=None, name="joint-spline", source=""):
        W = np.asarray(waypoints, dtype=float)
        if W.ndim != 2 or W.shape[0] < 2:
            raise PathError("waypoints must be a list of at least two joint vectors")
        if s is None:
            d = np.linalg.norm(np.diff(W, axis=0), axis=1)
            s = np.concatenate([[0.0], np.cumsum(d)])
            if s[-1] == 0:
                raise PathError("waypoints are all identical")
            s = s / s[-1]
        s = np.asarray(s, dtype=float)
        if s[0] != 0 or s[-1] != 1 or np.any(np.diff(s) <= 0):
            raise PathError("waypoint s values must increase strictly from 0 to 1")
        self.name, self.source = name, source     # source: the path file (recorded in run.json), if any
        self.n = W.shape[1]
        self._sp = CubicSpline(s, W, bc_type="natural" if W.shape[0] == 2 else "not-a-knot")  # 2 points: a line
        self.breakpoints = np.zeros(0)

    def evaluate(self, s, anchors=None):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self._sp(s), self._sp(s, 1), self._sp(s, 2)


class CartesianPath(JointPath):
    """A tool path tracked by IK. `source` (the path file) prefixes every error."""

    def __init__(self, robot, geometry, q_seed, name="cartesian", source="", fixed_joint=None):
        self.robot, self.geometry, self.name, self.source = robot, geometry, name, source
        self.n = robot.nq
        self.breakpoints = np.asarray(geometry.breakpoints, dtype=float)
        self.length = geometry.length
        self._data = robot.model.createData()
        q0 = np.asarray(q_seed, dtype=float)
        if q0.shape != (self.n,):
            raise self._error(f"IK seed has {q0.size} values, the robot has {self.n} joints")
        self.fixed_joint = fixed_joint
        self._free = np.array([j for j in range(self.n) if robot.joint_names[j] != fixed_joint], int)
        self.redundant = self._free.size > 6
        self._lattice = None
        # first solve from the seed (may need many iterations); later ones continue from here
        self._q_start = self._solve(0.0, geometry.evaluate([0.0])[0][0], q0, max_iter=200)

    def _error(self, message: str) -> PathError:
        return PathError(f"{self.source}: {message}" if self.source else message)

    # --- IK by continuation ------------------------------------------------------------
    def _solve(self, s, p, q, max_iter=30):
        """Newton iterations (pinocchio log6 error, frame Jacobian) to the pose at s."""
        model, data, fid = self.robot.model, self._data, self.robot.tool_frame_id
        target = pin.SE3(self.geometry.rotation, p)
        square = self._free.size == 6
        q = np.array(q, dtype=float)
        for _ in range(max_iter):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(target)).vector  # in the tool frame
            if np.linalg.norm(err) < IK_TOL:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, self._free]
            try:
                q[self._free] += np.linalg.solve(J, err) if square else np.linalg.lstsq(J, err, rcond=None)[0]
            except np.linalg.LinAlgError:
                raise self._error(f"the Jacobian is singular at s = {s:.6f} (a kinematic singularity)") from None
        else:
            raise self._error(f"inverse kinematics does not converge at s = {s:.6f} (the path leaves the workspace or meets a singularity)")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        bad = np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]
        if bad.size:
            j = int(bad[0])
            raise self._error(f"the path leaves the limit of joint {self.robot.joint_names[j]} at s = {s:.6f} "
                            f"(q = {q[j]:.4f} rad outside [{lo[j]:.4f}, {hi[j]:.4f}])")
        return q

    def _derivatives(self, dp, ddp, q):
        """q' and q'' from the Jacobian and the classical-acceleration drift; returns J too."""
        model, data, fid = self.robot.model, self._data, self.robot.tool_frame_id
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:, self._free]
        twist = np.concatenate([dp, np.zeros(3)])  # fixed orientation: zero angular rate
        Jinv = np.linalg.inv(J) if self._free.size == 6 else np.linalg.pinv(J)   # one factorisation, two solves
        qp = np.zeros(self.n)
        qp[self._free] = Jinv @ twist
        pin.forwardKinematics(model, data, q, qp, np.zeros(self.n))
        drift = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        qpp = np.zeros(self.n)
        qpp[self._free] = Jinv @ (np.concatenate([ddp, np.zeros(3)]) - drift)
        return qp, qpp, J

    def evaluate(self, s, anchors=None):
        """q, q', q'' at s. The continuation visits the requested s in order, with extra steps
        where they are far apart. `anchors` = (s_a, q_a, qp_a, qpp_a), points already solved on
        this path (a discretisation's): the continuation restarts from the nearest anchor below
        each s (one short IK step instead of a walk from s = 0); an s that is an anchor is
        returned as given."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.size and (s.min() < 0 or s.max() > 1):
            raise self._error("path positions must lie in [0, 1]")
        if self.redundant:
            return self._from_lattice(s)
        order = np.argsort(s, kind="stable")
        a_s = np.zeros(0) if anchors is None else np.asarray(anchors[0], float)
        a_i = np.searchsorted(a_s, s, side="right") - 1 if a_s.size else np.full(s.size, -1)
        # the plan: (target s, output index or -1, anchor index to restart from or -1)
        targets, keep, restart = [], [], []
        prev, last_anchor = 0.0, -1
        for idx in order:
            ai = int(a_i[idx])
            if ai >= 0 and ai != last_anchor and a_s[ai] >= prev:
                targets.append(a_s[ai]); keep.append(-1); restart.append(ai)
                prev, last_anchor = a_s[ai], ai
            if ai >= 0 and a_s[ai] == s[idx]:
                targets.append(s[idx]); keep.append(idx); restart.append(ai)
                continue
            gap = s[idx] - prev
            step = ANCHORED_STEP if last_anchor >= 0 else MAX_IK_STEP
            extra = int(np.ceil(gap / step)) - 1 if gap > step else 0
            targets.extend(prev + gap * np.arange(1, extra + 1) / (extra + 1))
            keep.extend([-1] * extra); restart.extend([-1] * extra)
            targets.append(s[idx]); keep.append(idx); restart.append(-1)
            prev = s[idx]
        targets = np.asarray(targets)
        solve_idx = np.nonzero(np.asarray(restart, int) < 0)[0] if targets.size else np.zeros(0, int)
        P, DP, DDP = self.geometry.evaluate(targets[solve_idx]) if solve_idx.size else (None, None, None)
        Q = np.empty((s.size, self.n)); QP = np.empty_like(Q); QPP = np.empty_like(Q)
        Js = np.empty((solve_idx.size, 6, self._free.size))
        q, qp, qpp, s_prev = self._q_start.copy(), None, None, 0.0
        m = 0
        for i, st in enumerate(targets):
            if restart[i] >= 0:
                r = restart[i]
                q, qp, qpp, s_prev = anchors[1][r], anchors[2][r], anchors[3][r], st
            else:
                q = self._solve(st, P[m], self._predict(q, qp, qpp, st - s_prev))
                try:
                    qp, qpp, Js[m] = self._derivatives(DP[m], DDP[m], q)
                except np.linalg.LinAlgError:
                    raise self._error(f"the path meets a kinematic singularity at s = {st:.6f}") from None
                s_prev = st
                m += 1
            if keep[i] >= 0:
                Q[keep[i]], QP[keep[i]], QPP[keep[i]] = q, qp, qpp
        if solve_idx.size:
            sv = np.linalg.svd(Js, compute_uv=False)
            bad = np.nonzero(sv[:, -1] < SINGULAR * sv[:, 0])[0]
            if bad.size:
                raise self._error(f"the path meets a kinematic singularity at s = {targets[solve_idx[bad[0]]]:.6f}")
        return Q, QP, QPP

    def _walk_lattice(self):
        """The continuation over s = 0, LATTICE_STEP, ..., 1 from the seed's solution (once)."""
        if self._lattice is None:
            ls = np.linspace(0.0, 1.0, int(round(1.0 / LATTICE_STEP)) + 1)
            P, DP, DDP = self.geometry.evaluate(ls)
            Q = np.empty((ls.size, self.n)); QP = np.empty_like(Q); QPP = np.empty_like(Q)
            q, qp, qpp = self._q_start.copy(), None, None
            for i in range(ls.size):
                q = self._solve(ls[i], P[i], self._predict(q, qp, qpp, LATTICE_STEP if i else 0.0))
                qp, qpp = self._checked_derivatives(ls[i], DP[i], DDP[i], q)
                Q[i], QP[i], QPP[i] = q, qp, qpp
            self._lattice = (ls, Q, QP, QPP)
        return self._lattice

    def _checked_derivatives(self, s, dp, ddp, q):
        try:
            qp, qpp, J = self._derivatives(dp, ddp, q)
        except np.linalg.LinAlgError:
            raise self._error(f"the path meets a kinematic singularity at s = {s:.6f}") from None
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] < SINGULAR * sv[0]:
            raise self._error(f"the path meets a kinematic singularity at s = {s:.6f}")
        return qp, qpp

    def _from_lattice(self, s):
        """A redundant path: each s one predictor + Newton step from the lattice point below it."""
        ls, LQ, LQP, LQPP = self._walk_lattice()
        i = np.clip(np.searchsorted(ls, s, side="right") - 1, 0, ls.size - 1)
        Q = np.empty((s.size, self.n)); QP = np.empty_like(Q); QPP = np.empty_like(Q)
        P, DP, DDP = self.geometry.evaluate(s)
        for m in range(s.size):
            k = int(i[m])
            if s[m] == ls[k]:
                Q[m], QP[m], QPP[m] = LQ[k], LQP[k], LQPP[k]
                continue
            q = self._solve(s[m], P[m], self._predict(LQ[k], LQP[k], LQPP[k], s[m] - ls[k]))
            Q[m] = q
            QP[m], QPP[m] = self._checked_derivatives(s[m], DP[m], DDP[m], q)
        return Q, QP, QPP

    def qpp_left(self, s, q, qp):
        """q'' from the piece behind s (module docstring); only breakpoints differ from evaluate."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q = np.atleast_2d(q)
        out = np.empty((s.size, self.n))
        P, DP, DDP = self.geometry.evaluate(s, side="left")
        for i in range(s.size):
            out[i] = self._derivatives(DP[i], DDP[i], q[i])[1]
        return out

    @staticmethod
    def _predict(q, qp, qpp, h):
        if qp is None:
            return q
        return q + qp * h + 0.5 * qpp * h * h

    def tool_position(self, q):
        pin.framesForwardKinematics(self.robot.model, self._data, q)
        return self._data.oMf[self.robot.tool_frame_id].translation.copy()
