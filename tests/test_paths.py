"""Path geometry and path files: the blended polyline (length, tangent continuity, curvature,
breakpoints), the stadium in any plane, IK of every shipped path file, and every malformed or
unreachable path file with its clear error."""


import numpy as np
import pytest

from totp_bench.errors import PathError
from totp_bench.locations import package_data
from totp_bench.model import list_robots, load_robot
from totp_bench.model.geometry import Polyline, Stadium
from totp_bench.model.path_file import load_path
from conftest import DATA

DOWN = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # the reference arm's flange pointing down


def l_shape(r=0.2):
    return Polyline([[0, 0, 0], [1, 0, 0], [1, 1, 0]], r, np.eye(3))


def at_breakpoints(geom, eps=1e-12):
    """(behind, ahead) values of p, p', p'' at every breakpoint."""
    b = geom.breakpoints
    return geom.evaluate(b - eps), geom.evaluate(b)


# --- polyline geometry -------------------------------------------------------------------
def test_polyline_length_and_breakpoints():
    pl = l_shape(0.2)
    quarter = np.pi / 2 * 0.2
    assert pl.length == pytest.approx(0.8 + quarter + 0.8, rel=1e-14)
    np.testing.assert_allclose(pl.breakpoints, [0.8 / pl.length, (0.8 + quarter) / pl.length], rtol=1e-14)
    p, dp, _ = pl.evaluate([0.0, 1.0])
    np.testing.assert_allclose(p, [[0, 0, 0], [1, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(dp, [[pl.length, 0, 0], [0, pl.length, 0]], atol=1e-12)


def test_polyline_is_tangent_continuous_with_a_curvature_jump_at_every_junction():
    pl = Polyline([[0.3, -0.2, 0.3], [0.45, -0.1, 0.32], [0.4, 0.1, 0.45], [0.3, 0.12, 0.3], [0.35, -0.05, 0.2]],
                  0.04, np.eye(3))
    assert len(pl.breakpoints) == 6  # line/arc and arc/line at each of the three corners
    (p0, dp0, ddp0), (p1, dp1, ddp1) = at_breakpoints(pl)
    np.testing.assert_allclose(p0, p1, atol=1e-12)
    np.testing.assert_allclose(dp0, dp1, atol=1e-9 * pl.length)
    jump = np.linalg.norm(ddp1 - ddp0, axis=1)
    np.testing.assert_allclose(jump, pl.length**2 / 0.04, rtol=1e-9)  # 0 on the line, L^2/r on the arc


def test_polyline_arc_length_parameterised_with_exact_derivatives():
    pl = Polyline([[0, 0, 0], [0.3, 0.1, 0], [0.4, 0.4, 0.2], [0.1, 0.5, 0.3]], 0.05, np.eye(3))
    s = np.linspace(0, 1, 2001)
    p, dp, ddp = pl.evaluate(s)
    np.testing.assert_allclose(np.linalg.norm(dp, axis=1), pl.length, rtol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", dp, ddp), 0, atol=1e-9 * pl.length**3)
    on_arc = np.linalg.norm(ddp, axis=1) > 0
    assert on_arc.any() and (~on_arc).any()
    np.testing.assert_allclose(np.linalg.norm(ddp[on_arc], axis=1), pl.length**2 / 0.05, rtol=1e-12)
    h = 1e-6
    inner = [x for x in np.linspace(0.01, 0.99, 40) if np.min(np.abs(x - pl.breakpoints)) > 10 * h]
    (pm, dpm, _), (pp, dpp, _), (_, dpc, ddpc) = (pl.evaluate(np.array(inner) + d) for d in (-h, h, 0))
    np.testing.assert_allclose((pp - pm) / (2 * h), dpc, atol=1e-6 * pl.length)
    np.testing.assert_allclose((dpp - dpm) / (2 * h), ddpc, atol=1e-4 * pl.length**2 / 0.05)


def test_polyline_drops_a_segment_the_two_blends_use_up():
    # the middle segment is 0.4 m, exactly the two setbacks of its 90 deg corners with r = 0.2
    pl = Polyline([[0, 0, 0], [1, 0, 0], [1, 0.4, 0], [0, 0.4, 0]], 0.2, np.eye(3))
    assert len(pl.pieces) == 4 and len(pl.breakpoints) == 3
    assert pl.length == pytest.approx(0.8 + np.pi * 0.2 + 0.8)


def test_polyline_straight_through_point_has_no_blend():
    pl = Polyline([[0, 0, 0], [0.5, 0, 0], [1, 0, 0]], 0.1, np.eye(3))
    assert len(pl.breakpoints) == 1 and pl.length == pytest.approx(1.0)  # the line/line junction only
    assert np.all(pl.evaluate(np.linspace(0, 1, 11))[2] == 0)


@pytest.mark.parametrize("points, radius, expected", [
    ([[0, 0, 0], [0.1, 0, 0], [0.1, 1, 0]], 0.2, "too large for the corner at points[1] = [0.1, 0.0, 0.0] (turn 90.0 deg)"),
    ([[0, 0, 0], [1, 0, 0], [1, 0.3, 0], [0, 0.3, 0]], 0.2, "points[1] = [1.0, 0.0, 0.0] (turn 90.0 deg) and points[2]"),
    ([[0, 0, 0], [1, 0, 0], [0, 0, 0]], 0.1, "the corner at points[1] = [1.0, 0.0, 0.0] turns back on itself"),
    ([[0, 0, 0], [1, 0, 0], [1, 0, 0]], 0.1, "points[1] and points[2] coincide"),
    ([[0, 0, 0], [1, 0, 0]], 0.0, "blend_radius must be a finite number > 0"),
    ([[0, 0, 0]], 0.1, "at least two finite [x, y, z] points"),
    ([[0, 0], [1, 0]], 0.1, "at least two finite [x, y, z] points"),
])
def test_polyline_errors_name_the_corner(points, radius, expected):
    with pytest.raises(PathError) as exc:
        Polyline(points, radius, np.eye(3))
    assert expected in str(exc.value)


def test_polyline_radius_error_gives_the_radius_that_fits():
    with pytest.raises(PathError) as exc:
        Polyline([[0, 0, 0], [1, 0, 0], [1, 0.3, 0], [0, 0.3, 0]], 0.2, np.eye(3))
    assert "largest radius that fits: 0.15 m" in str(exc.value)
    Polyline([[0, 0, 0], [1, 0, 0], [1, 0.3, 0], [0, 0.3, 0]], 0.15, np.eye(3))  # and it does


# --- the stadium in any plane -------------------------------------------------------------
def test_tilted_stadium_is_the_horizontal_one_moved_rigidly():
    c, u, n = np.array([0.4, -0.1, 0.5]), np.array([1.0, 1.0, 0.2]), np.array([0.3, -0.5, 1.0])
    st = Stadium(c, u, n, 0.25, 0.08, np.eye(3))
    flat = Stadium(np.zeros(3), [0, 1, 0], [0, 0, 1], 0.25, 0.08, np.eye(3))
    ez = n / np.linalg.norm(n)
    ey = u - (u @ ez) * ez
    ey /= np.linalg.norm(ey)
    Q = np.column_stack([np.cross(ey, ez), ey, ez])  # maps the flat frame (x, y, z) onto (v', u, n)
    s = np.linspace(0, 1, 501)
    (p, dp, ddp), (pf, dpf, ddpf) = st.evaluate(s), flat.evaluate(s)
    np.testing.assert_allclose(p, c + pf @ Q.T, atol=1e-14)
    np.testing.assert_allclose(dp, dpf @ Q.T, atol=1e-12)
    np.testing.assert_allclose(ddp, ddpf @ Q.T, atol=1e-9)
    # in its plane, and clockwise seen from +normal
    np.testing.assert_allclose((p - c) @ ez, 0, atol=1e-14)
    np.testing.assert_allclose(dp @ ez, 0, atol=1e-12)
    np.testing.assert_allclose(ddp @ ez, 0, atol=1e-9)
    assert np.all(np.cross(p - c, dp) @ ez < 0)
    np.testing.assert_allclose(st.breakpoints, flat.breakpoints)


def test_stadium_rejects_a_bad_placement():
    with pytest.raises(PathError, match="normal must not be parallel to long_axis"):
        Stadium([0, 0, 0], [0, 0, 1], [0, 0, 2], 0.2, 0.1, np.eye(3))
    with pytest.raises(PathError, match="centre must be a finite 3-vector"):
        Stadium([0, 0], [0, 1, 0], [0, 0, 1], 0.2, 0.1, np.eye(3))
    with pytest.raises(PathError, match="tool_rotation must be a 3x3 rotation matrix"):
        Stadium([0, 0, 0], [0, 1, 0], [0, 0, 1], 0.2, 0.1, np.diag([1.0, 1.0, -1.0]))


# --- path files: every shipped one is followed ----------------------------------------------
def shipped_path_files():
    """(robot, path file): every robot's default path and every other shipped path file (robot by prefix)."""
    out = [(name, load_robot(name).default_path) for name in list_robots()]
    defaults = {p for _, p in out}
    for f in sorted((package_data() / "paths").glob("*.toml")):
        if f in defaults:
            continue
        out += [(name, f) for name in list_robots() if f.name.startswith(name + "_")]
    return out


@pytest.mark.parametrize("robot_name, path_file", shipped_path_files(), ids=lambda x: getattr(x, "name", x))
def test_shipped_path_files_are_followed(robot_name, path_file):
    robot = load_robot(robot_name)
    path = load_path(path_file, robot)
    s = np.linspace(0, 1, 201)
    q, qp, qpp = path.evaluate(s)
    assert np.all(np.isfinite(qp)) and np.all(np.isfinite(qpp))
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    if hasattr(path, "geometry"):
        p = path.geometry.evaluate(s)[0]
        err = max(np.linalg.norm(path.tool_position(q[k]) - p[k]) for k in range(s.size))
        assert err < 1e-6


def test_polyline_path_derivatives_match_finite_differences():
    robot = load_robot("puma560")
    path = load_path(robot.default_path, robot)
    h = 1e-5
    for s0 in (0.05, 0.16, 0.3, 0.5, 0.66, 0.9):
        assert np.min(np.abs(s0 - path.breakpoints)) > 10 * h
        q, qp, qpp = path.evaluate(np.array([s0 - h, s0, s0 + h]))
        np.testing.assert_allclose((q[2] - q[0]) / (2 * h), qp[1], atol=1e-7 * max(1, np.abs(qp).max()))
        np.testing.assert_allclose((qp[2] - qp[0]) / (2 * h), qpp[1], atol=1e-5 * max(1, np.abs(qpp).max()))


# --- path files: errors ---------------------------------------------------------------------
POLYLINE = """[path]
type = "polyline"
points = [[0.33, -0.10, 0.30], [0.33, 0.10, 0.30], [0.43, 0.10, 0.35]]
blend_radius = 0.03
tool_rotation = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
q_seed_deg = [-15.0, 30.0, 10.0, 0.0, 45.0, -15.0]
"""

BAD_PATHS = {
    "invalid TOML": (lambda t: t.replace("[path]", "[path"), "not valid TOML"),
    "no [path]": (lambda t: t.replace("[path]", "[track]"), "missing table [path]"),
    "unknown type": (lambda t: t.replace('"polyline"', '"spiral"'), "field 'type' must be one of stadium, polyline, circle, joint-waypoints"),
    "unknown field": (lambda t: t.replace("blend_radius", "blend_radios"), "unknown field 'blend_radios'"),
    "missing field": (lambda t: t.replace("blend_radius = 0.03\n", ""), "missing field 'blend_radius'"),
    "radius not a number": (lambda t: t.replace("= 0.03", '= "3 cm"'), "field 'blend_radius' must be a number"),
    "radius too large": (lambda t: t.replace("= 0.03", "= 0.5"), "too large for the corner at points[1]"),
    "points not numbers": (lambda t: t.replace("[0.33, -0.10, 0.30]", '["a", 0, 0]'), "points must be a list"),
    "bad rotation": (lambda t: t.replace("[-1.0, 0.0, 0.0]]", "[-1.0, 0.0, 0.5]]"), "tool_rotation must be a 3x3 rotation"),
    "seed too short": (lambda t: t.replace("-15.0]", "]"), "field 'q_seed_deg' needs 6 joint angles"),
    "seed not numbers": (lambda t: t.replace("[-15.0, 30.0,", '["x", 30.0,'), "field 'q_seed_deg' must be"),
    "seed missing": (lambda t: t.replace("q_seed_deg", "# q_seed_deg"), "missing field 'q_seed_deg'"),
    "unreachable": (lambda t: t.replace("[0.43, 0.10, 0.35]", "[0.93, 0.10, 0.35]"), "at s = "),
}


@pytest.mark.parametrize("case", sorted(BAD_PATHS))
def test_bad_path_file_is_a_clear_error(case, robot, tmp_path):
    edit, expected = BAD_PATHS[case]
    f = tmp_path / "path.toml"
    f.write_text(edit(POLYLINE))
    with pytest.raises(PathError) as exc:
        load_path(f, robot).evaluate(np.linspace(0, 1, 101))  # IK along the path (unreachable: its s)
    assert str(f) in str(exc.value) and expected in str(exc.value)


def test_good_polyline_file_loads(robot, tmp_path):
    f = tmp_path / "path.toml"
    f.write_text(POLYLINE)
    assert len(load_path(f, robot).breakpoints) == 2


def test_missing_path_file(robot, tmp_path):
    with pytest.raises(PathError, match="file not found"):
        load_path(tmp_path / "nope.toml", robot)


@pytest.mark.parametrize("waypoints, expected", [
    ("[[0.0], [600.0]]", "leaves the limit of joint joint_1 at s = "),   # one_joint limits are +-10 rad
    ("[[0.0, 1.0], [1.0, 2.0]]", "needs rows of 1 joint angles"),
    ("[[0.0], [nan]]", "must hold finite numbers"),
    ("[[0.0], [0.0]]", "waypoints are all identical"),
])
def test_bad_joint_waypoints(waypoints, expected, one_joint_robot, tmp_path):
    f = tmp_path / "wp.toml"
    f.write_text(f'[path]\ntype = "joint-waypoints"\nwaypoints_deg = {waypoints}\n')
    with pytest.raises(PathError) as exc:
        load_path(f, one_joint_robot)
    assert expected in str(exc.value)


def test_joint_waypoints_load(one_joint_robot):
    path = load_path(DATA / "one_joint" / "line.toml", one_joint_robot)
    np.testing.assert_allclose(path.evaluate([0.0, 1.0])[0].ravel(), [0.0, 2.0])
