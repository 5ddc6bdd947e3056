"""The discrete problem every solver receives (paper eqs. 4-8 and 16; methods.md section 0).

Points s_0 < ... < s_{N-1}; at each point the coefficients of
    tau = m sdd + c sd^2 + f sd + g
    m = M(q) q',  c = M(q) q'' + C(q, q') q',  f = Fv q' (friction 'full'),
    g = G(q) + Fc sgn(q') (friction 'coulomb' or 'full')
from pinocchio's rnea (the armature, i.e. the reflected rotor inertia, included):
    g_rigid = rnea(q, 0, 0), m = rnea(q, 0, q') - g_rigid, c = rnea(q, q', q'') - g_rigid
(models.py: one model's coefficients; a model set plans on several, `models`; `headroom`
lowers the planning limits).
Two constraint schemes (toppra's names, problem/scheme.py), `scheme`:
  - collocation (the paper's, eqs. 16-17): x = sd^2, u_k constant on segment k,
    x_{k+1} = x_k + 2 Delta_k u_k; the limits are imposed at (s_k, sd_k, u_k) only, so between
    points they hold up to an O(Delta) error;
  - interpolation: each segment's limits are imposed at both of its ends with the segment's own
    acceleration, at (s_k, x_k, u_k) and at (s_{k+1}, x_{k+1}, u_k); the error between points is
    O(Delta^2). The far-end rows are the same family alpha u + beta x + gamma sqrt(x) + delta in
    the segment's variables (u_k, x_{k+1}), with the coefficients of point k+1 taken from the
    piece BEHIND it (c_left, qpp_left: the one-sided q'' of the segment's own piece; they differ
    from c, qpp at path junctions only). In the kernels: u_k must lie in the u-interval of
    (k, sd_k) and in that of (k+1, sd_{k+1}) computed with the left coefficients
    (bounds.segment_bounds). The rows of either scheme, in every layout a solver takes, are built
    in one place: constraints.ConstraintRows (`DiscreteProblem.constraints`).

sgn(q') (eq. 8) uses a dead band: |q'_j| <= QD_DEADBAND = 1e-9 counts as 0 (the wrist joint of the
reference path has q'_4 = 0 up to round-off); the checker uses the same band (model.robot). At a
velocity reversal (a grid point where q'_j = 0 but q''_j != 0, discretize.py) the sign is
one-sided like q'': the segment leaving the point moves with sgn(q''_j) (in g), the segment
arriving with -sgn(q''_j from behind) (in g_left, used by the far end under interpolation)."""

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import ProblemError
from ..model.robot import FRICTION_MODES, QD_DEADBAND, TORQUE_MODES
from .bounds import accel_bounds, mvc_arrays, segment_bounds
from .constraints import ConstraintRows
from .models import Headroom, limit_tables, model_coefficients, same_joints
from .scheme import check_scheme, far_rows


def stands_still(s: float) -> str:
    """The one text for a point where the path does not move."""
    return f"the path does not move at s = {s:.6f} (q' = 0): no finite speed limit"


def violated_at_rest(s: float) -> str:
    """The one text for a point where the limits are violated even at sd = 0."""
    return f"the limits are violated even at rest at s = {s:.6f}"


@dataclass
class DiscreteProblem:
    robot: object
    path: object
    disc: object                  # the Discretisation (kind, thresholds, info)
    torque: str
    friction: str
    s: np.ndarray
    q: np.ndarray
    qp: np.ndarray
    qpp: np.ndarray
    m: np.ndarray
    c: np.ndarray
    f: np.ndarray
    g: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    lim_w: np.ndarray
    lim_T: np.ndarray
    lim_n: np.ndarray
    curves: list
    scheme: str = "collocation"
    c_left: np.ndarray = None     # c with the q'' of the piece behind each point (interpolation)
    qpp_left: np.ndarray = None
    g_left: np.ndarray = None     # g with the friction sign of the segment arriving (velocity reversals)
    headroom: Headroom = Headroom()   # the fractions the planning limits are lowered by (models.py)
    models: tuple = ()            # the other models planned on (ModelCoefficients: robust planning, models.py)
    _mvc: np.ndarray = field(default=None, repr=False)
    _constraints: ConstraintRows = field(default=None, init=False, repr=False, compare=False)   # built once

    def __post_init__(self):
        check_scheme(self.scheme)
        if self.qpp_left is None:
            self.qpp_left, self.c_left = self.qpp, self.c
        if self.g_left is None:
            self.g_left = self.g

    # --- shape -------------------------------------------------------------------------
    @property
    def N(self) -> int:
        return int(self.s.size)

    @property
    def n(self) -> int:
        return int(self.q.shape[1])

    @property
    def interpolation(self) -> bool:
        """Whether the scheme imposes each segment's far end too (scheme.far_rows)."""
        return far_rows(self.scheme)

    @property
    def constraints(self) -> ConstraintRows:
        """The constraint rows under the scheme, in every layout the solvers take, built once per
        problem object (uncached() and head() start without them, so a timed solve builds its own)."""
        if self._constraints is None:
            self._constraints = ConstraintRows(self)
        return self._constraints

    @property
    def kernel_args(self):
        """The arrays the compiled kernels take after (k, sd): constraints.KernelArgs."""
        return self.constraints.kernel

    # --- the u-interval and the MVC ----------------------------------------------------
    def accel_bounds(self, k: int, sd: float):
        """(u_lo, u_hi) at point k and pseudo-velocity sd (eqs. 19-20); (inf, -inf) if infeasible."""
        return accel_bounds(int(k), float(sd), self.kernel_args)

    def segment_bounds(self, k: int, sd: float):
        """(u_lo, u_hi) of segment k from (s_k, sd): accel_bounds under collocation; under
        interpolation also u in the interval of the far end (s_{k+1}, sqrt(sd^2 + 2 Delta_k u))."""
        return segment_bounds(int(k), float(sd), float(self.s[k + 1] - self.s[k]), self.kernel_args)

    @property
    def sd_velocity_limit(self) -> np.ndarray:
        """min_j qd_max_j / |q'_j| per point (eq. 11); inf where the path does not move."""
        with np.errstate(divide="ignore"):
            r = self.vmax[None, :] / np.abs(self.qp)
        return np.min(r, axis=1)

    def standstill_point(self):
        """Index of the first point where the path does not move (q' = 0: no finite speed
        limit, the problem cannot be posed in s), or None."""
        bad = np.nonzero(~np.isfinite(self.sd_velocity_limit))[0]
        return int(bad[0]) if bad.size else None

    def compute_mvc(self) -> np.ndarray:
        """Maximum velocity curve (largest feasible sd per point); -1 where infeasible at rest.
        Computed anew (solvers call this, so their time includes it); `mvc` caches it."""
        k = self.standstill_point()
        if k is not None:
            raise ProblemError(stands_still(self.s[k]))
        return mvc_arrays(self.sd_velocity_limit, self.kernel_args)

    def uncached(self) -> "DiscreteProblem":
        """The same problem without its cached MVC and rows (a shallow copy): what every timed solve
        gets (evaluation/run.py), so that each solver pays for the MVC and the rows it uses."""
        return dataclasses.replace(self, _mvc=None)

    @property
    def mvc(self) -> np.ndarray:
        if self._mvc is None:
            self._mvc = self.compute_mvc()
        return self._mvc

    def head(self, points: int) -> "DiscreteProblem":
        """The first `points` points as a problem of their own (warm-up of compiled solvers)."""
        sl = slice(0, int(points))
        arrays = {k: getattr(self, k)[sl] for k in ("s", "q", "qp", "qpp", "m", "c", "f", "g", "c_left", "qpp_left",
                                                     "g_left")}
        disc = dataclasses.replace(self.disc, **{k: getattr(self.disc, k)[sl] for k in ("s", "q", "qp", "qpp", "qpp_left")})
        models = tuple(dataclasses.replace(mc, **{k: getattr(mc, k)[sl] for k in ("m", "c", "f", "g", "c_left", "g_left")})
                       for mc in self.models)
        return dataclasses.replace(self, disc=disc, _mvc=None, models=models, **arrays)

    def infeasible_at_rest(self, mvc=None):
        """Index of the first point that violates the limits even at sd = 0 (mvc < 0; `mvc` a
        solver's own, else the problem's), or None."""
        bad = np.nonzero((self.mvc if mvc is None else mvc) < 0)[0]
        return int(bad[0]) if bad.size else None

    # --- torques -------------------------------------------------------------------------
    def torque_at(self, k, sd, u):
        return self.m[k] * u + self.c[k] * sd * sd + self.f[k] * sd + self.g[k]

    def torque_limit_at(self, k, sd):
        w = np.abs(self.qp[k]) * sd
        return np.array([self.curves[j](w[j]) for j in range(self.n)])

    def variant(self, torque=None, friction=None, scheme=None) -> "DiscreteProblem":
        """The same robot, path and points under other limits (reuses the IK of the points); the
        prior knowledge of IQL/IAVRL is the NIGM solution of variant(torque='constant')."""
        return build_problem(self.robot, self.path, self.disc, torque=torque or self.torque,
                             friction=friction or self.friction, scheme=scheme or self.scheme, headroom=self.headroom,
                             models=self.plants)

    def with_points(self, disc) -> "DiscreteProblem":
        """The same robot, path, limits and scheme on another discretisation (refinement)."""
        return build_problem(self.robot, self.path, disc, torque=self.torque, friction=self.friction,
                             scheme=self.scheme, headroom=self.headroom, models=self.plants)

    @property
    def plants(self) -> tuple:
        """The Robot objects of the other models planned on (robust planning), () without."""
        return tuple(mc.robot for mc in self.models)

    def describe(self) -> dict:
        return {"robot": self.robot.name, "path": self.path.name, "torque": self.torque,
                "friction": self.friction, "points": self.N, "discretisation": self.disc.kind,
                "scheme": self.scheme, "headroom": self.headroom.describe(),
                "models": ", ".join(mc.name for mc in self.models) or "nominal"}


def build_problem(robot, path, disc, torque="speed-dependent", friction="full", scheme="collocation",
                  headroom=Headroom(), models=()) -> DiscreteProblem:
    """The problem of `robot` on the points `disc` of `path`; `headroom` lowers the planning limits,
    `models` (other Robot objects with the same joints: a model set) are planned on too: their rows
    join the nominal robot's (robust planning, models.py)."""
    if torque not in TORQUE_MODES:
        raise ProblemError(f"unknown torque mode {torque!r}; use one of {', '.join(TORQUE_MODES)}")
    if friction not in FRICTION_MODES:
        raise ProblemError(f"unknown friction mode {friction!r}; use one of {', '.join(FRICTION_MODES)}")
    headroom = Headroom(*headroom).checked()
    qp = disc.qp.copy()
    qp[np.abs(qp) <= QD_DEADBAND] = 0.0   # round-off of a joint the path does not move
    qpp = disc.qpp.copy()
    qpp[np.abs(qpp) <= QD_DEADBAND] = 0.0
    qpp_left = disc.qpp_left.copy()
    qpp_left[np.abs(qpp_left) <= QD_DEADBAND] = 0.0
    nom = model_coefficients(robot, disc.q, qp, qpp, qpp_left, friction, torque, headroom)
    others = []
    for other in models:
        same_joints(robot, other, "model set")
        others.append(model_coefficients(other, disc.q, qp, qpp, qpp_left, friction, torque, headroom))
    vmax, amax = nom.vmax, nom.amax
    if others:   # the planning speed limits: the lowest of the models (the rows hold each model's own)
        vmax = np.minimum.reduce([vmax] + [o.vmax for o in others])
        amax = np.minimum.reduce([amax] + [o.amax for o in others])
    W, T, cnt = limit_tables(nom.curves)
    return DiscreteProblem(robot=robot, path=path, disc=disc, torque=torque, friction=friction,
                           s=disc.s.copy(), q=disc.q.copy(), qp=qp, qpp=qpp, m=nom.m, c=nom.c, f=nom.f, g=nom.g,
                           vmax=vmax, amax=amax, lim_w=W, lim_T=T, lim_n=cnt, curves=nom.curves, scheme=scheme,
                           c_left=nom.c_left, qpp_left=qpp_left, g_left=nom.g_left, headroom=headroom,
                           models=tuple(others))
