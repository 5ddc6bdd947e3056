"""Independent check of a trajectory (methods.md section 9; the paper's Figs. 9 and 14).

The profile (s_k, sd_k) is turned into time under uniform acceleration per segment, sampled at
both ends of every segment and at `rate` Hz (the controller rate) in between; q, qd, qdd come
from the exact path (IK again, not the problem's coefficient tables; at the far end of a segment
the q'' of the segment's own piece, path.qpp_left), the torque from pinocchio rnea plus friction
at the actual joint speed, and it is compared with the torque limit of the chosen mode at that
speed, and the speed with the joint speed limit.

Coulomb friction jumps where a joint's velocity changes sign inside a segment (q'_j = 0 between
two points): the torque is discontinuous there, and a sample grid at any rate can step over the
jump. Every such event is located (regula falsi on q'_j along the exact path) and sampled just
before and just after it, so a violation there is never missed by sampling luck.

"At grid points" are the samples where the scheme imposes the limits: the start of every segment
(its acceleration at s_k) under collocation, both ends of every segment under interpolation.
Every other sample counts as "between points" (under collocation the far end of each segment and
the final point too, where collocation has an O(Delta) error by construction). Violations are
percentages of the limit, per joint. The report also keeps the worst sample (joint, time,
segment) and the worst violation per segment, which certified refinement splits.

Coulomb friction at qd = 0 (start and end at rest) takes the sign of q', the direction of motion
(paper eq. 8 with sd >= 0), as the problem does.

`check_samples` checks a trajectory given at the controller rate (t, s, sd, sdd per sample, the
trajectory_<rate>hz.csv file) sample by sample, as given."""

from dataclasses import dataclass, field

import numpy as np

from ..errors import ProblemError
from ..model.robot import QD_DEADBAND
from ..problem.discretize import velocity_reversals, with_left
from ..problem.scheme import check_scheme, far_rows
from .metrics import segment_times

MAX_SAMPLES = 2_000_000
START, INNER, END, EVENT = 0, 1, 2, 3   # sample kinds: segment start, time sample, segment end, friction event
EVENT_OFFSET = 1e-4             # events are sampled this far (relative to the segment) on either side,
                                # enough for |qd_j| to leave the friction dead band
GRID_TAU = 1e-12                # a time sample this close (relative to T) to a segment start is that point
JUNCTION_TOL = 1e-9             # a grid point this close to a path junction (in s) is the junction
REVERSAL_QP = 1e-8              # |q'_j| at a grid point below this (and q''_j != 0): a velocity reversal
EXECUTABLE_TOL_PCT = 0.5        # the executable verdict without a certification tolerance [% of the limit]


@dataclass
class Samples:
    """Every evaluated sample of a trajectory, in the order built (not sorted by time)."""
    t: np.ndarray
    seg: np.ndarray
    kind: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tau_max: np.ndarray
    torque_pct: np.ndarray       # (samples, n) violation of the torque limit [% of the limit]
    speed_pct: np.ndarray

    def select(self, mask) -> "Samples":
        return Samples(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))


@dataclass
class CheckReport:
    grid_torque_pct: np.ndarray      # max violation per joint at grid points [% of limit]
    between_torque_pct: np.ndarray   # max violation per joint between points
    grid_speed_pct: np.ndarray
    between_speed_pct: np.ndarray
    samples: int
    rate: float = 1000.0
    scheme: str = "collocation"
    segment_pct: np.ndarray = None   # (N-1,) worst torque or speed violation of each segment [%]
    worst: dict = field(default_factory=dict)   # the worst sample: pct, what, joint, t, s, segment
    controller: Samples | None = None           # the samples at the controller rate (keep_samples)
    model: str = ""                             # with a model set: the model of `worst` (check_solution)
    per_model: dict = field(default_factory=dict)   # with a model set: each model's worst violation [%]

    @property
    def max_violation_pct(self) -> float:
        """Largest torque violation anywhere (grid points and between), in percent."""
        return float(max(self.grid_torque_pct.max(initial=0.0), self.between_torque_pct.max(initial=0.0)))

    @property
    def max_any_pct(self) -> float:
        """Largest torque or speed violation anywhere, in percent (what certification bounds)."""
        return float(max(self.max_violation_pct, self.max_speed_pct))

    @property
    def max_speed_pct(self) -> float:
        """Largest speed violation anywhere, in percent."""
        return float(max(self.grid_speed_pct.max(initial=0.0), self.between_speed_pct.max(initial=0.0)))

    @property
    def max_grid_violation_pct(self) -> float:
        return float(max(self.grid_torque_pct.max(initial=0.0), self.grid_speed_pct.max(initial=0.0)))

    def executable(self, tol_pct: float | None = None) -> bool:
        """Worst torque or speed violation anywhere within tol_pct (default EXECUTABLE_TOL_PCT)."""
        return self.max_any_pct <= (EXECUTABLE_TOL_PCT if tol_pct is None else tol_pct)

    def verdict(self, tol_pct: float | None = None) -> str:
        """The one violation verdict (of `run`, `check` and summary.md), one line: the worst torque
        and the worst speed violation anywhere at the checked rate, named apart, the worst sample,
        and whether both are within tol_pct (default EXECUTABLE_TOL_PCT: the test of the
        `executable` column), naming the tolerance."""
        hz = f"{self.rate / 1000:g} kHz" if self.rate >= 1000 else f"{self.rate:g} Hz"
        tol = EXECUTABLE_TOL_PCT if tol_pct is None else tol_pct
        w = self.worst
        at = "sample" if self.scheme == "samples" else "segment"
        worst = (f" (worst: joint {w['joint']} {w['what']}, t = {w['t']:.3f} s, {at} {w['segment']})"
                 if w.get("pct", 0.0) > 0 else "")
        figures = (f"limits at {hz}: torque {_pct(self.max_violation_pct, tol)} % over, "
                   f"speed {_pct(self.max_speed_pct, tol)} % over{worst}")
        if self.executable(tol):
            return f"{figures}; executable: yes (tolerance {tol:g} %)"
        hint = "" if tol_pct is not None else f"; use --certify {EXECUTABLE_TOL_PCT:g}"
        return f"{figures}; executable: no (tolerance {tol:g} %{hint})"

    def as_dict(self):
        return {"max_violation_pct": self.max_violation_pct,
                "max_grid_violation_pct": self.max_grid_violation_pct,
                "max_any_pct": self.max_any_pct, "rate": self.rate, "scheme": self.scheme,
                "grid_torque_pct": self.grid_torque_pct.tolist(),
                "between_torque_pct": self.between_torque_pct.tolist(),
                "grid_speed_pct": self.grid_speed_pct.tolist(),
                "between_speed_pct": self.between_speed_pct.tolist(), "samples": self.samples,
                "worst": self.worst, **({"per_model": self.per_model} if self.per_model else {})}


def sample_times(s, sd, rate=1000.0):
    """(segment index, tau inside the segment, is_grid_point) of the samples: every segment start,
    the time samples strictly inside, the final point; and the grid times."""
    dt = segment_times(s, sd)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    if not np.isfinite(t_grid[-1]) or t_grid[-1] * rate > MAX_SAMPLES:
        raise ProblemError(f"the profile takes {t_grid[-1]:.4g} s: more than {MAX_SAMPLES} samples at {rate:g} Hz "
                           "(it stands still, or sd is far too small)")
    t_fine = np.arange(0.0, t_grid[-1], 1.0 / rate)
    seg = np.clip(np.searchsorted(t_grid, t_fine, side="right") - 1, 0, len(dt) - 1)
    tau = t_fine - t_grid[seg]
    inner = tau > GRID_TAU * max(1.0, t_grid[-1])
    k_all = np.concatenate([np.arange(len(dt)), seg[inner], [len(dt) - 1]])
    tau_all = np.concatenate([np.zeros(len(dt)), tau[inner], [dt[-1]]])
    grid = np.concatenate([np.ones(len(dt), bool), np.zeros(int(inner.sum()) + 1, bool)])
    return k_all, tau_all, grid, t_grid


def _pct(value: float, tol: float) -> str:
    """A violation in percent to 3 significant digits, more where 3 would print it equal to the
    tolerance it is held to (0.50004 against 0.5 is over: "0.50004", not "0.5")."""
    text = f"{value:.3g}"
    digits = 3
    while value != tol and float(text) == tol and digits < 12:
        digits += 1
        text = f"{value:.{digits}g}"
    return text


def state_at(s, sd, k, tau):
    """s, sd, sdd at time tau into segment k (uniform acceleration)."""
    u = np.diff(np.asarray(sd, float) ** 2) / (2.0 * np.diff(np.asarray(s, float)))
    uk = u[k]
    sdk = sd[k] + uk * tau
    sk = s[k] + sd[k] * tau + 0.5 * uk * tau * tau
    return np.minimum(sk, s[k + 1]), np.maximum(sdk, 0.0), uk


def joint_states(path, s_t, sd_t, sdd_t, states=None):
    """q, q', q'', qd, qdd at the samples, from the exact path (IK again, unless `states` gives
    its (q, q', q'') at s_t)."""
    q, qp, qpp = path.evaluate(np.clip(s_t, 0.0, 1.0)) if states is None else (np.asarray(a, float) for a in states)
    return q, qp, qpp, qp * sd_t[:, None], qp * sdd_t[:, None] + qpp * (sd_t**2)[:, None]


def _dynamics(robot, q, qp, qd, qdd, torque, friction, direction=None):
    """tau, tau_max, torque and speed violation [%] at the samples (rnea per sample, friction at
    the actual speed for all samples at once: robot.inverse_dynamics, vectorised). `direction`:
    the sign of the motion where a joint stands still (default q')."""
    import pinocchio as pin
    model, data = robot.model, robot.model.createData()
    tq = np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]) for i in range(len(q))]).reshape(len(q), robot.nq)
    tq = tq + robot.friction_torque(qd, friction, direction=qp if direction is None else direction)
    lim = robot.torque_limits(qd, torque).reshape(len(q), robot.nq)
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(lim > 0, np.maximum(np.abs(tq) - lim, 0.0) / lim * 100.0,
                      np.where(np.abs(tq) > 0, np.inf, 0.0))
    vv = np.maximum(np.abs(qd) - robot.speed_limits[None, :], 0.0) / robot.speed_limits[None, :] * 100.0
    return tq, lim, tv, vv


def snap_junctions(path, s):
    """s with every point within JUNCTION_TOL of a path junction moved onto it (a file's s written
    to 10 digits: a point that is a junction is made one again)."""
    b = np.asarray(path.breakpoints, float)
    s = np.asarray(s, float)
    if not b.size:
        return s
    i, j = np.nonzero(np.abs(s[:, None] - b[None, :]) <= JUNCTION_TOL)
    s = s.copy()
    s[i] = b[j]
    return s


def evaluate_samples(robot, path, s, sd, torque, friction, rate=1000.0, grid_states=None) -> Samples:
    """Both ends of every segment and the time samples at `rate` (t = 0, 1/rate, ... and the
    final time), each with its exact joint state, torque and limits. grid_states = (q, q', q'')
    at s when already known (the problem's discretisation, from the same path): the IK of the
    grid points is then not repeated, and the time samples' IK starts from the nearest point."""
    s, sd = np.asarray(s, float), np.asarray(sd, float)
    dt = segment_times(s, sd)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    T = t_grid[-1]
    if not np.isfinite(T) or T * rate > MAX_SAMPLES:
        raise ProblemError(f"the profile takes {T:.4g} s: more than {MAX_SAMPLES} samples at {rate:g} Hz "
                           "(it stands still, or sd is far too small)")
    K = s.size - 1
    s = snap_junctions(path, s)
    u = np.diff(sd**2) / (2.0 * np.diff(s))
    # the grid points: one IK each; the far end of segment k uses the left q'' of point k+1
    if grid_states is not None:
        qg, qpg, qppg = (np.asarray(a, float) for a in grid_states)
    else:
        qg, qpg, qppg = path.evaluate(s)
    qpp_left = with_left(path, s, qg, qpg, qppg)
    # the time samples at the controller rate
    t_fine = np.append(np.arange(0.0, T, 1.0 / rate), T)
    seg = np.clip(np.searchsorted(t_grid, t_fine, side="right") - 1, 0, K - 1)
    tau = t_fine - t_grid[seg]
    s_t, sd_t, sdd_t = state_at(s, sd, seg, tau)
    s_t[-1], sd_t[-1] = s[-1], sd[-1]
    q_t, qp_t, qpp_t = path.evaluate(np.clip(s_t, 0.0, 1.0), anchors=(s, qg, qpg, qppg))
    ks = np.arange(K)
    ev = _friction_events(robot, path, s, sd, u, t_grid, friction, (s, qg, qpg, qppg))
    parts = {  # starts, ends, time samples, friction events
        "t": (t_grid[:-1], t_grid[1:], t_fine, ev["t"]), "seg": (ks, ks, seg, ev["seg"]),
        "kind": (np.full(K, START), np.full(K, END), np.full(t_fine.size, INNER), np.full(ev["t"].size, EVENT)),
        "s": (s[:-1], s[1:], s_t, ev["s"]), "sd": (sd[:-1], sd[1:], sd_t, ev["sd"]),
        "sdd": (u, u, sdd_t, ev["sdd"]), "q": (qg[:-1], qg[1:], q_t, ev["q"]),
        "qp": (qpg[:-1], qpg[1:], qp_t, ev["qp"]), "qpp": (qppg[:-1], qpp_left[1:], qpp_t, ev["qpp"])}
    a = {k: np.concatenate(v) for k, v in parts.items()}
    # a grid point at a velocity reversal has q'_j = 0 up to the IK's round-off (about 1e-10 from a
    # fresh IK): that residue must not pick the friction sign
    ends = np.isin(a["kind"], (START, END))[:, None]
    at_reversal = ends & (np.abs(a["qp"]) <= REVERSAL_QP) & (np.abs(a["qpp"]) > QD_DEADBAND)
    a["qp"] = np.where(at_reversal, 0.0, a["qp"])
    qd = a["qp"] * a["sd"][:, None] + 0.0
    qdd = a["qp"] * a["sdd"][:, None] + a["qpp"] * (a["sd"] ** 2)[:, None]
    # at a velocity reversal (a grid point with q'_j = 0) friction takes the segment's own sign:
    # ahead of a segment start, behind a segment end (as the problem's g and g_left do)
    still = np.abs(a["qp"]) <= QD_DEADBAND
    sign_of_motion = np.where(a["kind"][:, None] == END, -a["qpp"], a["qpp"])
    direction = np.where(still & ends, sign_of_motion, a["qp"])
    tq, lim, tv, vv = _dynamics(robot, a["q"], a["qp"], qd, qdd, torque, friction, direction)
    return Samples(a["t"], a["seg"], a["kind"], a["s"], a["sd"], a["sdd"], a["q"], qd, qdd, tq, lim, tv, vv)


def _friction_events(robot, path, s, sd, u, t_grid, friction, anchors) -> dict:
    """Samples just before and after every sign change of q'_j inside a segment (module
    docstring), for the joints with Coulomb friction (located by discretize.velocity_reversals)."""
    n = robot.nq
    empty = {"t": np.zeros(0), "seg": np.zeros(0, int), "s": np.zeros(0), "sd": np.zeros(0), "sdd": np.zeros(0),
             "q": np.zeros((0, n)), "qp": np.zeros((0, n)), "qpp": np.zeros((0, n))}
    if friction == "none":
        return empty
    x = velocity_reversals(path, *anchors, joints=np.asarray(robot.coulomb, float) > 0)
    if not x.size:
        return empty
    k = np.clip(np.searchsorted(s, x, side="right") - 1, 0, s.size - 2)
    d = EVENT_OFFSET * (s[k + 1] - s[k])
    kk = np.concatenate([k, k])
    se = np.clip(np.concatenate([x - d, x + d]), s[kk], s[kk + 1])
    sde = np.sqrt(np.maximum(sd[kk] ** 2 + 2.0 * u[kk] * (se - s[kk]), 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(np.abs(u[kk]) > 1e-300, (sde - sd[kk]) / u[kk], (se - s[kk]) / np.maximum(sd[kk], 1e-300))
    q, qpe, qppe = path.evaluate(se, anchors=anchors)
    return {"t": t_grid[kk] + dt, "seg": kk, "s": se, "sd": sde, "sdd": u[kk], "q": q, "qp": qpe, "qpp": qppe}


def _worst(smp: Samples) -> dict:
    tv, vv = smp.torque_pct, smp.speed_pct
    if not len(tv):
        return {"pct": 0.0, "what": "torque", "joint": 1, "t": 0.0, "s": 0.0, "segment": 0}
    it, jt = np.unravel_index(int(np.argmax(tv)), tv.shape)
    iv, jv = np.unravel_index(int(np.argmax(vv)), vv.shape)
    i, j, what = (it, jt, "torque") if tv[it, jt] >= vv[iv, jv] else (iv, jv, "speed")
    pct = float(tv[i, j] if what == "torque" else vv[i, j])
    return {"pct": pct, "what": what, "joint": int(j) + 1, "t": float(smp.t[i]), "s": float(smp.s[i]),
            "segment": int(smp.seg[i])}


def _report(smp: Samples, grid, n, segments, rate, scheme, keep) -> CheckReport:
    z = np.zeros(n)
    between = ~grid
    mx = lambda a, m: a[m].max(axis=0, initial=0.0) if m.any() else z  # noqa: E731
    seg_pct = np.zeros(segments)
    if segments:
        np.maximum.at(seg_pct, smp.seg, np.maximum(smp.torque_pct.max(axis=1), smp.speed_pct.max(axis=1)))
    ctrl = smp.select(smp.kind == INNER) if keep else None
    return CheckReport(grid_torque_pct=mx(smp.torque_pct, grid), between_torque_pct=mx(smp.torque_pct, between),
                       grid_speed_pct=mx(smp.speed_pct, grid), between_speed_pct=mx(smp.speed_pct, between),
                       samples=int(len(smp.t)), rate=float(rate), scheme=scheme, segment_pct=seg_pct,
                       worst=_worst(smp), controller=ctrl)


def check_profile(robot, path, s, sd, torque, friction, rate=1000.0, scheme="collocation",
                  keep_samples=False, grid_states=None) -> CheckReport:
    """The check of a grid profile (module docstring); keep_samples keeps the controller-rate
    samples in report.controller (for trajectory_<rate>hz.csv)."""
    check_scheme(scheme)
    smp = evaluate_samples(robot, path, s, sd, torque, friction, rate, grid_states)
    # a time sample on a segment start repeats that grid point: counted once, as the grid point
    T = float(smp.t.max(initial=0.0))
    inner = smp.kind == INNER
    dup = inner & (smp.t - np.concatenate([[0.0], np.cumsum(segment_times(s, sd))])[smp.seg]
                   <= GRID_TAU * max(1.0, T))
    dup[np.nonzero(inner)[0][-1]] = False  # the final point is the end of the last segment: kept
    grid = (smp.kind == START) | ((smp.kind == END) & far_rows(scheme))
    stats = ~dup
    rep = _report(smp.select(stats), grid[stats], robot.nq, len(s) - 1, rate, scheme, False)
    if keep_samples:
        rep.controller = smp.select(inner)
    return rep


def check_samples(robot, path, t, s, sd, sdd, torque, friction, states=None) -> CheckReport:
    """The check of a trajectory given sample by sample (t, s, sd, sdd), e.g. at the controller
    rate: each sample's joint state from the exact path, its torque against its limit. states =
    (q, q', q'') of the path at s when already evaluated (path.evaluate(clip(s, 0, 1)))."""
    s, sd, sdd = (np.asarray(a, float) for a in (s, sd, sdd))
    q, qp, qpp, qd, qdd = joint_states(path, s, sd, sdd, states)
    tq, lim, tv, vv = _dynamics(robot, q, qp, qd, qdd, torque, friction)
    n = robot.nq
    idx = np.arange(len(t))
    smp = Samples(np.asarray(t, float), idx, np.full(len(t), INNER), s, sd, sdd, q, qd, qdd, tq, lim, tv, vv)
    dts = np.diff(np.asarray(t, float))
    rate = float(np.round(1.0 / np.median(dts), 6)) if dts.size else 0.0
    rep = _report(smp, np.ones(len(t), bool), n, len(t), rate, "samples", False)
    rep.segment_pct = None
    return rep


def known_grid_states(problem, s):
    """(q, q', q'') the discretisation already evaluated, when s are the problem's own points
    (else None: the checker evaluates the path at s itself)."""
    d = problem.disc
    same = d.s.size == np.size(s) and np.array_equal(d.s, s)
    return (d.q, d.qp, d.qpp) if same else None


def check_solution(problem, solution, rate=1000.0, keep_samples=False) -> CheckReport:
    """check_profile of a solution on its problem: its scheme, and the q, q', q'' the
    discretisation already evaluated on the same path (the coefficient tables m, c, f, g and the
    solvers' rows are not used), against the robot's true limits (never the headroom's). A problem
    planned on a model set is checked on every model: the report holds the worst of each figure
    over the models (worst, model: the model of the worst sample; per_model), the controller
    samples those of the planning robot (the feedforward a drive is given)."""
    grid = known_grid_states(problem, solution.s)
    check = lambda robot, keep: check_profile(robot, problem.path, solution.s, solution.sd, problem.torque,  # noqa: E731
                                              problem.friction, rate=rate, scheme=problem.scheme,
                                              keep_samples=keep, grid_states=grid)
    nominal = check(problem.robot, keep_samples)
    if not problem.models:
        return nominal
    reports = {problem.robot.name: nominal}
    for mc in problem.models:
        reports[mc.name] = check(mc.robot, False)
    return worst_of(reports, nominal.controller)


def worst_of(reports: dict, controller) -> CheckReport:
    """One report of several models' ({name: CheckReport}): every figure the worst over them."""
    name = max(reports, key=lambda k: reports[k].max_any_pct)
    reps = list(reports.values())
    worst = lambda f: np.maximum.reduce([getattr(r, f) for r in reps])  # noqa: E731
    top = reports[name]
    return CheckReport(worst("grid_torque_pct"), worst("between_torque_pct"), worst("grid_speed_pct"),
                       worst("between_speed_pct"), top.samples, top.rate, top.scheme, worst("segment_pct"),
                       dict(top.worst, model=name), controller, name,
                       {k: r.max_any_pct for k, r in reports.items()})
