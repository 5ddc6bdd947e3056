"""Cartesian path geometry: tool position p(s) with exact p'(s), p''(s), s in [0, 1] proportional
to arc length, and a fixed tool orientation.

Both shapes are chains of straight lines and circular arcs (pieces). With L the total length and
ell = s L the arc length: p' = L t and p'' = L^2 kappa, t the unit tangent and kappa the curvature
vector of the piece (zero on a line, -radial / r on an arc of radius r). The curvature jumps
where two pieces meet: those s values are the path's `breakpoints`, where p'' (and so q'') is
discontinuous; at a breakpoint every function returns the value of the piece AHEAD.

- Stadium (rounded rectangle) of the paper's section 6.1: two semicircles of diameter D whose
  centres are L apart, joined by straight sides, in any plane. It starts at the beginning of the
  first straight side, runs along +long_axis, and turns clockwise seen from +normal (so the
  second side is on the +(long_axis x normal) side).
- Polyline: straight segments through given points, each corner replaced by the tangent circular
  arc of a given blend radius (the arc meets both segments at distance r tan(phi / 2) from the
  corner, phi the turning angle).
- Circle: one full turn of radius r about a centre, in the plane of a given normal, starting at
  centre + r start_direction and running counter-clockwise about +normal (right-hand rule). One
  piece, so no breakpoint: the curvature is constant.

The fixed tool orientation is given by exactly one of three fields (rotation_from_table):
tool_rotation (a rotation matrix, rows), tool_quaternion (x, y, z, w) or tool_rpy_deg (roll,
pitch, yaw in degrees, pinocchio's rpy: R = Rz(yaw) Ry(pitch) Rx(roll), i.e. rotations about the
fixed base axes x, then y, then z; the same as ZYX about the moving axes). A matrix or a quaternion
typed to 4 decimals is not exact: within ORTHONORMAL_TOL of a rotation it is replaced by the
nearest one, with a RotationWarning; further off it is refused."""

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import PathError

ROTATION_KEYS = ("tool_rotation", "tool_quaternion", "tool_rpy_deg")
PATH_KEYS_COMMON = ("type", "name", "description", *ROTATION_KEYS, "q_seed_deg")
STADIUM_KEYS = PATH_KEYS_COMMON + ("centre", "long_axis", "normal", "straight_length", "diameter")
POLYLINE_KEYS = PATH_KEYS_COMMON + ("points", "blend_radius")
CIRCLE_KEYS = PATH_KEYS_COMMON + ("centre", "radius", "normal", "start_direction")
COLLINEAR = 1e-12     # turning angle [rad] below which a corner is straight (no arc)
REVERSAL = 1e-9       # turning angle this close to pi: the path turns back, no arc can blend it
MIN_LENGTH = 1e-6     # m: a shorter path does not move the tool (s in [0, 1] would divide by ~0)
ORTHONORMAL_TOL = 1e-4  # largest entry of R - (nearest rotation) accepted, R replaced by the nearest
                        # rotation with a warning: a rotation rounded to 4 decimals is within 7.7e-5
                        # (the worst of 20000 random ones); so is a quaternion's |norm - 1|
EXACT_ROTATION = 1e-9   # ... below it replaced silently (9 decimals, as `pose` prints a matrix)
ROUND_OFF = 1e-12       # ... below it R is kept as given (a matrix of 0 and +-1 stays exact)
EXACT_NORM = 1e-8       # a quaternion's |norm - 1| normalised silently (9 decimals, as `pose` prints it)


class RotationWarning(UserWarning):
    """A tool rotation (matrix or quaternion) not exact, replaced by the nearest rotation."""


def _vector(v, what):
    try:
        v = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{what} must be a 3-vector of numbers, got {v!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise PathError(f"{what} must be a finite 3-vector, got {v.tolist()}")
    return v


def _unit(v, what):
    v = _vector(v, what)
    n = np.linalg.norm(v)
    if n == 0:
        raise PathError(f"{what} must be a non-zero 3-vector, got {v.tolist()}")
    return v / n


def rotation_matrix(R, what: str = "tool_rotation") -> np.ndarray:
    """A rotation matrix (rows of three numbers): as given when exact to ROUND_OFF; else the
    nearest rotation (SVD: U V^T, in the Frobenius norm; the IK needs an orthonormal one), with a
    RotationWarning when more than EXACT_ROTATION off (largest entry of the difference); refused
    beyond ORTHONORMAL_TOL, and when det < 0."""
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{what} must be a 3x3 rotation matrix, got {R!r}") from None
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise PathError(f"{what} must be a 3x3 rotation matrix (rows of three numbers), got {R.tolist()}")
    U, _, Vt = np.linalg.svd(R)
    nearest = U @ Vt
    if np.linalg.det(nearest) < 0:
        raise PathError(f"{what} must be a 3x3 rotation matrix (orthonormal, det +1): this one is a reflection "
                        "(det -1)")
    off = float(np.abs(R - nearest).max())
    if off > ORTHONORMAL_TOL:
        raise PathError(f"{what} must be a 3x3 rotation matrix (rows of three numbers, orthonormal to "
                        f"{ORTHONORMAL_TOL:g}, det +1): it is {off:.3g} off the nearest rotation")
    if off > EXACT_ROTATION:
        warnings.warn(f"{what} is {off:.2g} off a rotation (within {ORTHONORMAL_TOL:g}): re-orthonormalised, the "
                      "nearest rotation matrix is used", RotationWarning, stacklevel=2)
    return R if off <= ROUND_OFF else nearest



def quaternion_matrix(q, what: str = "tool_quaternion") -> np.ndarray:
    """The rotation of a quaternion (x, y, z, w), normalised: silently when its norm is 1 to
    EXACT_NORM, with a RotationWarning within ORTHONORMAL_TOL; refused beyond (a typo)."""
    q = _numbers(q, 4, what, "a quaternion [x, y, z, w]")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > ORTHONORMAL_TOL:
        raise PathError(f"{what} must be a unit quaternion [x, y, z, w] (norm 1 to {ORTHONORMAL_TOL:g}), "
                        f"got norm {norm:.6g}")
    if abs(norm - 1.0) > EXACT_NORM:
        warnings.warn(f"{what} has norm {norm:.8g} (within {ORTHONORMAL_TOL:g} of 1): normalised",
                      RotationWarning, stacklevel=2)
    return pin.Quaternion(q / norm).toRotationMatrix()   # pin.Quaternion(array) takes (x, y, z, w)


def rpy_matrix(rpy_deg, what: str = "tool_rpy_deg") -> np.ndarray:
    """The rotation of roll, pitch, yaw in degrees: pinocchio's rpyToMatrix, Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = np.radians(_numbers(rpy_deg, 3, what, "[roll, pitch, yaw] in degrees"))
    return pin.rpy.rpyToMatrix(r, p, y)


def _numbers(v, n: int, what: str, shape: str) -> np.ndarray:
    try:
        v = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{what} must be {shape}, got {v!r}") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise PathError(f"{what} must be {shape} (finite numbers), got {v.tolist()}")
    return v


def rotation_from_table(table: dict, where: str) -> np.ndarray:
    """The tool rotation of a path table: exactly one of tool_rotation, tool_quaternion and
    tool_rpy_deg (module docstring), as a rotation matrix; errors and warnings name the table
    and the field."""
    given = [key for key in ROTATION_KEYS if key in table]
    if not given:
        raise PathError(f"{where}: missing field 'tool_rotation' (the fixed tool orientation: give one of "
                        f"{', '.join(ROTATION_KEYS)})")
    if len(given) > 1:
        raise PathError(f"{where}: fields {' and '.join(repr(k) for k in given)} both give the tool orientation: "
                        "give one")
    key = given[0]
    make = {"tool_rotation": rotation_matrix, "tool_quaternion": quaternion_matrix, "tool_rpy_deg": rpy_matrix}[key]
    return make(table[key], f"{where}: {key}")


# --- pieces --------------------------------------------------------------------------------
@dataclass
class Line:
    start: np.ndarray
    direction: np.ndarray  # unit
    length: float

    def at(self, ell):
        """Position, unit tangent and curvature vector at arc lengths ell (shape (m,)) into the piece."""
        e = np.asarray(ell, dtype=float)[:, None]
        return self.start + e * self.direction, np.broadcast_to(self.direction, (e.size, 3)), np.zeros((e.size, 3))


@dataclass
class Arc:
    centre: np.ndarray
    radial0: np.ndarray   # unit vector centre -> start point
    tangent0: np.ndarray  # unit tangent at the start (perpendicular to radial0)
    radius: float
    angle: float          # angle turned [rad]

    @property
    def length(self) -> float:
        return self.radius * self.angle

    def at(self, ell):
        th = (np.asarray(ell, dtype=float) / self.radius)[:, None]
        radial = self.radial0 * np.cos(th) + self.tangent0 * np.sin(th)
        tangent = -self.radial0 * np.sin(th) + self.tangent0 * np.cos(th)
        return self.centre + self.radius * radial, tangent, -radial / self.radius


class PiecewiseCurve:
    """A chain of Line and Arc pieces, parameterised by s = arc length / total length."""

    def _set_pieces(self, pieces):
        self.pieces = list(pieces)
        lens = np.array([pc.length for pc in self.pieces])
        self.length = float(lens.sum())
        if not self.length >= MIN_LENGTH:
            raise PathError(f"the path is {self.length:.3g} m long: a path must be at least {MIN_LENGTH:g} m "
                            "(the tool must move)")
        self._edges = np.concatenate([[0.0], np.cumsum(lens)]) / self.length
        self._edges[-1] = 1.0
        inner = np.unique(self._edges[1:-1])
        self.breakpoints = inner[(inner > 0) & (inner < 1)]

    def _piece(self, s, side="right"):
        i = np.searchsorted(self._edges, s, side=side) - 1
        return np.clip(i, 0, len(self.pieces) - 1)

    def evaluate(self, s, side="right"):
        """p, dp/ds, d2p/ds2 at s (arrays of shape (len(s), 3)); at a breakpoint the piece ahead,
        or with side="left" the piece behind (its one-sided p'', used by the far end of the segment
        that arrives there, interpolation scheme)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        L = self.length
        p = np.empty((s.size, 3)); dp = np.empty_like(p); ddp = np.empty_like(p)
        piece = self._piece(s, side)
        ell = (s - self._edges[piece]) * L  # arc length inside the piece
        for k, pc in enumerate(self.pieces):
            mask = piece == k
            if mask.any():
                pos, tangent, kappa = pc.at(ell[mask])
                p[mask], dp[mask], ddp[mask] = pos, L * tangent, L * L * kappa
        return p, dp, ddp


# --- the stadium ------------------------------------------------------------------------------
@dataclass
class Stadium(PiecewiseCurve):
    centre: np.ndarray
    long_axis: np.ndarray
    normal: np.ndarray
    straight_length: float
    diameter: float
    rotation: np.ndarray  # fixed tool orientation (3x3)

    def __post_init__(self):
        self.centre = _vector(self.centre, "centre")
        self.u = _unit(self.long_axis, "long_axis")
        n = _unit(self.normal, "normal")
        n = n - self.u * (n @ self.u)
        if np.linalg.norm(n) < 1e-9:
            raise PathError("normal must not be parallel to long_axis")
        self.n = n / np.linalg.norm(n)
        self.v = np.cross(self.u, self.n)  # the side the loop turns to
        if not (np.isfinite(self.straight_length) and np.isfinite(self.diameter)):
            raise PathError("straight_length and diameter must be finite numbers")
        if self.straight_length < 0 or self.diameter <= 0:
            raise PathError("straight_length must be >= 0 and diameter > 0")
        self.rotation = rotation_matrix(self.rotation)
        self._set_pieces(self._stadium_pieces())

    def _stadium_pieces(self):
        """Line along +u on the -v side, arc around +u end, line along -u on the +v side, arc."""
        r, half, c, u, v = self.diameter / 2, self.straight_length / 2, self.centre, self.u, self.v
        return [Line(c - r * v - half * u, u, self.straight_length),
                Arc(c + half * u, -v, u, r, np.pi),
                Line(c + r * v + half * u, -u, self.straight_length),
                Arc(c - half * u, v, -u, r, np.pi)]


# --- the circle ---------------------------------------------------------------------------------
class Circle(PiecewiseCurve):
    """A full circle (module docstring); fixed tool orientation `rotation`."""

    def __init__(self, centre, radius: float, normal, start_direction, rotation):
        self.centre = _vector(centre, "centre")
        if not np.isfinite(radius) or radius <= 0:
            raise PathError(f"radius must be a positive number, got {radius!r}")
        self.radius = float(radius)
        self.n = _unit(normal, "normal")
        d = _unit(start_direction, "start_direction")
        d = d - self.n * (d @ self.n)
        if np.linalg.norm(d) < 1e-9:
            raise PathError("start_direction must not be parallel to normal")
        self.start_direction = d / np.linalg.norm(d)
        self.rotation = rotation_matrix(rotation)
        self._set_pieces([Arc(self.centre, self.start_direction, np.cross(self.n, self.start_direction),
                              self.radius, 2.0 * np.pi)])


# --- the polyline with circular blends ---------------------------------------------------------
class Polyline(PiecewiseCurve):
    """Straight segments through `points` (m, base frame), every corner blended by the tangent
    circular arc of radius `blend_radius`; fixed tool orientation `rotation`."""

    def __init__(self, points, blend_radius: float, rotation):
        P = self._points(points)
        if not np.isfinite(blend_radius) or blend_radius <= 0:
            raise PathError(f"blend_radius must be a finite number > 0 (m), got {blend_radius!r}")
        self.points, self.blend_radius = P, float(blend_radius)
        self.rotation = rotation_matrix(rotation)
        seg = np.diff(P, axis=0)
        self.segment_lengths = np.linalg.norm(seg, axis=1)
        self.directions = seg / self.segment_lengths[:, None]
        self.turn_angles = self._turn_angles()
        self.setbacks = self.blend_radius * np.tan(self.turn_angles / 2)  # corner -> arc ends
        self._check_fit()
        self._set_pieces(self._polyline_pieces())

    @staticmethod
    def _points(points):
        try:
            P = np.asarray(points, dtype=float)
        except (TypeError, ValueError):
            raise PathError("points must be a list of [x, y, z] points (m)") from None
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2 or not np.all(np.isfinite(P)):
            raise PathError("points must be a list of at least two finite [x, y, z] points (m)")
        same = np.nonzero(np.linalg.norm(np.diff(P, axis=0), axis=1) == 0)[0]
        if same.size:
            i = int(same[0])
            raise PathError(f"points[{i}] and points[{i + 1}] coincide ({P[i].tolist()}): a segment needs a length")
        return P

    def _turn_angles(self):
        """Turning angle at every point (0 at the two ends)."""
        d = self.directions
        sin = np.linalg.norm(np.cross(d[:-1], d[1:]), axis=1)
        cos = np.einsum("ij,ij->i", d[:-1], d[1:])
        phi = np.concatenate([[0.0], np.arctan2(sin, cos), [0.0]])  # accurate for small and large turns
        phi[phi < COLLINEAR] = 0.0
        back = np.nonzero(phi > np.pi - REVERSAL)[0]
        if back.size:
            i = int(back[0])
            raise PathError(f"the corner at points[{i}] = {self.points[i].tolist()} turns back on itself (180 deg): "
                            "no circular blend can join its segments")
        return phi

    def _check_fit(self):
        """Each segment must hold the two arc ends that eat into it."""
        for i, length in enumerate(self.segment_lengths):
            need = self.setbacks[i] + self.setbacks[i + 1]
            if need > length * (1 + 1e-12):
                corners = [k for k in (i, i + 1) if self.setbacks[k] > 0]
                fit = length / sum(np.tan(self.turn_angles[k] / 2) for k in corners)
                names = " and ".join(f"points[{k}] = {self.points[k].tolist()} (turn {np.degrees(self.turn_angles[k]):.1f} deg)"
                                     for k in corners)
                raise PathError(f"blend_radius {self.blend_radius:g} m is too large for the corner at {names}: the blend "
                                f"needs {need:.6g} m of segment points[{i}]-points[{i + 1}], which is {length:.6g} m long "
                                f"(largest radius that fits: {fit:.6g} m)")

    def _polyline_pieces(self):
        pieces, r = [], self.blend_radius
        for i, length in enumerate(self.segment_lengths):
            d = self.directions[i]
            straight = length - self.setbacks[i] - self.setbacks[i + 1]
            if straight > 1e-12 * length:
                pieces.append(Line(self.points[i] + self.setbacks[i] * d, d, straight))
            k = i + 1  # the corner at the end of this segment
            if 0 < k < len(self.points) - 1 and self.turn_angles[k] > 0:
                b = self.directions[k]
                inward = b - (b @ d) * d
                inward /= np.linalg.norm(inward)
                start = self.points[k] - self.setbacks[k] * d
                pieces.append(Arc(start + r * inward, -inward, d, r, float(self.turn_angles[k])))
        return pieces


# --- path-file tables ----------------------------------------------------------------------------
def check_keys(table: dict, known, where: str):
    """Unknown keys in a path table are errors (a misspelt field must not fall back silently)."""
    for key in table:
        if key not in known:
            raise PathError(f"{where}: unknown field '{key}' (known fields: {', '.join(known)})")


def _get(table: dict, key: str, where: str, default=None):
    if key not in table:
        if default is None:
            raise PathError(f"{where}: missing field '{key}'")
        return default
    return table[key]


def _number(table: dict, key: str, where: str):
    val = _get(table, key, where)
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise PathError(f"{where}: field '{key}' must be a number, got {val!r}")
    return float(val)


def _build(where: str, make, **kwargs):
    """make(**kwargs), with a geometry error prefixed by the path table it comes from."""
    try:
        return make(**kwargs)
    except PathError as exc:
        raise PathError(f"{where}: {exc}") from None


def stadium_from_table(table: dict, where: str) -> Stadium:
    check_keys(table, STADIUM_KEYS, where)
    return _build(where, Stadium, centre=_get(table, "centre", where),
                  long_axis=_get(table, "long_axis", where, [0, 1, 0]), normal=_get(table, "normal", where, [0, 0, 1]),
                  straight_length=_number(table, "straight_length", where),
                  diameter=_number(table, "diameter", where), rotation=rotation_from_table(table, where))


def polyline_from_table(table: dict, where: str) -> Polyline:
    check_keys(table, POLYLINE_KEYS, where)
    return _build(where, Polyline, points=_get(table, "points", where),
                  blend_radius=_number(table, "blend_radius", where), rotation=rotation_from_table(table, where))


def circle_from_table(table: dict, where: str) -> Circle:
    check_keys(table, CIRCLE_KEYS, where)
    return _build(where, Circle, centre=_get(table, "centre", where), radius=_number(table, "radius", where),
                  normal=_get(table, "normal", where, [0, 0, 1]),
                  start_direction=_get(table, "start_direction", where, [1, 0, 0]),
                  rotation=rotation_from_table(table, where))
