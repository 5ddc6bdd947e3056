"""Every robot of robots/: it loads, its data are what its sources say, the solvers run on it, and
`totp-bench check-robot` reports it. The PUMA 560 URDF is held against its standard-DH source
(kinematics and dynamics computed here from the DH table, independently of the URDF); the UR5
against the URDF of the installed example-robot-data package."""

import importlib.metadata

import numpy as np
import pinocchio as pin
import pytest

from totp_bench.locations import package_data
from totp_bench.cli import main
from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.model import list_robots, load_robot
from totp_bench.model.check_robot import check_robot
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import REGISTRY, make_solver
from conftest import edited_robot

ROBOTS_DIR = package_data() / "robots"
SHIPPED = ("gsk_rb03a1", "puma560", "ur5")

# PUMA 560, Corke & Armstrong-Helouvry 1994 (robotics-toolbox-python models/DH/Puma560.py):
# standard DH, link masses, COM in the DH link frame, inertia about the COM [Ixx, Iyy, Izz].
DH_D = [0.672, 0.0, 0.15005, 0.4318, 0.0, 0.0]
DH_A = [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0]
DH_ALPHA = [np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0]
MASS = [0.0, 17.4, 4.8, 0.82, 0.34, 0.09]
COM = [[0, 0, 0], [-0.3638, 0.006, 0.2275], [-0.0203, -0.0141, 0.070], [0, 0.019, 0], [0, 0, 0], [0, 0, 0.032]]
INERTIA = [[0, 0.35, 0], [0.13, 0.524, 0.539], [0.066, 0.086, 0.0125], [1.8e-3, 1.3e-3, 1.8e-3],
           [0.3e-3, 0.4e-3, 0.3e-3], [0.15e-3, 0.15e-3, 0.04e-3]]
GEAR = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
JM = np.array([200e-6] * 3 + [33e-6] * 3)
B = np.array([1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6])
TC = np.array([[0.395, -0.435], [0.126, -0.071], [0.132, -0.105], [11.2e-3, -16.9e-3], [9.26e-3, -14.5e-3],
               [3.96e-3, -10.5e-3]])
PEAK = [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]        # Armstrong, Khatib & Burdick 1986, Table 7
MOTOR_SPEED = np.array([120, 163, 129, 406, 366, 440.0])  # rad/s at the motor, Corke 1996, Table 2.18


def dh_frames(q):
    """T_0i, i = 1..6, of the standard DH table: T_(i-1,i) = Rz(q) Tz(d) Tx(a) Rx(alpha)."""
    T, out = np.eye(4), []
    for qi, d, a, al in zip(q, DH_D, DH_A, DH_ALPHA):
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        T = T @ np.array([[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]])
        out.append(T)
    return out


def dh_dynamics(q, gravity):
    """Mass matrix (with armature G^2 Jm) and gravity torque from the DH data, by the Jacobians of
    every link's centre of mass: M = sum m Jv^T Jv + Jw^T R I R^T Jw, g = -sum m Jv^T gravity."""
    frames = dh_frames(q)
    origins = [np.zeros(3)] + [T[:3, 3] for T in frames]
    axes = [np.array([0.0, 0, 1])] + [T[:3, 2] for T in frames]
    M, g = np.diag(GEAR**2 * JM), np.zeros(6)
    for i, T in enumerate(frames):
        com = T[:3, :3] @ COM[i] + T[:3, 3]
        Jv, Jw = np.zeros((3, 6)), np.zeros((3, 6))
        for j in range(i + 1):
            Jv[:, j] = np.cross(axes[j], com - origins[j])
            Jw[:, j] = axes[j]
        R = T[:3, :3]
        M += MASS[i] * Jv.T @ Jv + Jw.T @ R @ np.diag(INERTIA[i]) @ R.T @ Jw
        g -= MASS[i] * Jv.T @ gravity
    return M, g


@pytest.fixture(scope="module")
def puma():
    return load_robot("puma560")


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def random_q(robot, count, seed=0):
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, robot.nq))


def test_the_shipped_robots_are_listed_with_their_paths():
    assert set(SHIPPED) <= set(list_robots())
    assert all(load_robot(name).default_path is not None for name in SHIPPED)


@pytest.mark.parametrize("name", list_robots())
def test_robot_loads(name):
    r = load_robot(name)
    assert r.nq == len(r.drives) == r.model.nq
    assert np.all(r.speed_limits > 0) and np.all(r.model.armature >= 0)
    assert r.default_path is None or r.default_path.is_file()
    for mode in ("constant", "speed-dependent", "continuous"):
        assert np.all(r.torque_limits(np.zeros(r.nq), mode) > 0)


def test_puma_fk_equals_standard_dh(puma):
    data = puma.model.createData()
    for q in random_q(puma, 50):
        pin.framesForwardKinematics(puma.model, data, q)
        np.testing.assert_allclose(data.oMf[puma.tool_frame_id].homogeneous, dh_frames(q)[-1], atol=1e-9)


def test_puma_dynamics_equal_the_dh_data(puma):
    data = puma.model.createData()
    for q in random_q(puma, 20, seed=1):
        M_dh, g_dh = dh_dynamics(q, puma.model.gravity.linear)
        np.testing.assert_allclose(pin.crba(puma.model, data, q), M_dh, atol=1e-9)
        np.testing.assert_allclose(puma.gravity(q), g_dh, atol=1e-9)


def test_puma_gravity_matches_the_toolbox(puma):
    # Corke, Robotics, Vision and Control: p560.gravload(qz) = [0 37.4837 0.2489 0 0 0]
    np.testing.assert_allclose(puma.gravity(np.zeros(6)), [0, 37.4837, 0.2489, 0, 0, 0], atol=1e-4)


def test_puma_drive_numbers(puma):
    np.testing.assert_allclose([d.gear_ratio for d in puma.drives], GEAR)
    np.testing.assert_allclose(puma.model.armature, GEAR**2 * JM, rtol=1e-12)
    np.testing.assert_allclose(puma.viscous, GEAR**2 * B, rtol=1e-12)                 # G^2 B
    np.testing.assert_allclose(puma.coulomb, np.abs(GEAR) * np.abs(TC).mean(axis=1), rtol=1e-12)  # |G| Tc
    np.testing.assert_allclose(puma.speed_limits, MOTOR_SPEED / np.abs(GEAR), rtol=1e-7)
    for d, peak, w in zip(puma.drives, PEAK, puma.speed_limits):
        acc, cont = d.acceleration_curve, d.continuous_curve
        assert acc(0.0) == pytest.approx(peak, rel=1e-5)
        assert acc(0.75 * w) == pytest.approx(peak, rel=1e-5)            # the knee
        assert acc(w) == pytest.approx(0.5 * peak, rel=1e-5)             # half the peak at top speed
        assert cont(0.0) == pytest.approx(peak / 3, rel=1e-5)
        assert cont(w) == pytest.approx(0.8 * peak / 3, rel=1e-5)
        assert acc.is_concave() and cont.is_concave()


def test_a_negative_gear_ratio_only_flips_direction(puma, tmp_path):
    flipped = edited_robot(tmp_path, "puma560", toml=lambda t: t.replace("gear_ratio = -62.6111", "gear_ratio = 62.6111"))
    r = load_robot(flipped)
    assert r.drives[0].gear_ratio == -puma.drives[0].gear_ratio
    for attr in ("speed_limits", "viscous", "coulomb"):
        np.testing.assert_array_equal(getattr(r, attr), getattr(puma, attr))
    np.testing.assert_array_equal(r.model.armature, puma.model.armature)
    qd = np.linspace(0, 1, 7)[:, None] * puma.speed_limits
    np.testing.assert_array_equal(r.torque_limits(qd, "speed-dependent"), puma.torque_limits(qd, "speed-dependent"))


def test_ur5_urdf_and_limits_come_from_the_package(ur5):
    assert not list((ROBOTS_DIR / "ur5").glob("*.urdf"))  # not copied
    dist = importlib.metadata.distribution("example-robot-data")
    urdf = next(f for f in dist.files if str(f).endswith("ur_description/urdf/ur5_robot.urdf"))
    packaged = pin.buildModelFromUrdf(str(dist.locate_file(urdf)))
    assert list(ur5.model.names) == list(packaged.names)
    np.testing.assert_allclose(ur5.model.effortLimit, [150, 150, 150, 28, 28, 28])
    np.testing.assert_allclose(ur5.speed_limits, packaged.velocityLimit, rtol=1e-12)      # 3.15 ... 3.2 rad/s
    qd = np.linspace(0, 1, 5)[:, None] * ur5.speed_limits
    for mode in ("constant", "speed-dependent", "continuous"):
        np.testing.assert_allclose(ur5.torque_limits(qd, mode), np.broadcast_to(packaged.effortLimit, qd.shape))
    assert np.all(ur5.model.armature == 0) and np.all(ur5.viscous == 0) and np.all(ur5.coulomb == 0)
    assert all(d.gear_ratio == 1 for d in ur5.drives)


@pytest.fixture(scope="module", params=list_robots())
def short_problem(request):
    """Each robot's default path, 60 uniform points, speed-dependent torque, full friction."""
    if load_robot(request.param).default_path is None:
        pytest.skip(f"robot {request.param} has no default path")
    return build(Scenario(robot=request.param, discretisation="uniform", points=60))


def test_ni_like_solves_every_robot(short_problem):
    p = short_problem
    sol = make_solver("ni-like").solve(p)
    assert sol.ok, sol.reason
    rep = check_profile(p.robot, p.path, sol.s, sol.sd, p.torque, p.friction)
    assert rep.max_grid_violation_pct < 1e-4, rep.grid_torque_pct
    if "reachability" in REGISTRY:
        ref = make_solver("reachability").solve(p)
        assert ref.ok, ref.reason
        assert execution_time(sol.s, sol.sd) == pytest.approx(execution_time(ref.s, ref.sd), rel=5e-3)


def test_check_robot_figures(puma):
    rep = check_robot(puma)
    assert rep.path_name == "puma-tilted-rectangle" and rep.warnings == []
    np.testing.assert_allclose(rep.tool_zero, [0.4521, -0.15005, 1.1038], atol=1e-12)  # (a2 + a3, -d3, d1 + d4)
    j2 = rep.joints[1]
    assert j2.gravity_zero == pytest.approx(37.4837, abs=1e-4)
    assert j2.peak_at_max_speed == pytest.approx(0.5 * j2.peak_at_rest, rel=1e-5)
    assert j2.speed_limit == pytest.approx(163 / 107.815)
    assert 0 < j2.gravity_max < j2.continuous_at_rest and 0 <= j2.gravity_max_s <= 1


def test_check_robot_cli_prints_the_table(capsys):
    assert main(["check-robot", "--robot", "puma560"]) == 0
    out = capsys.readouterr().out
    assert "armature" in out and "37.48" in out and "-62.6111" in out
    assert "tool position at q = 0: (0.452100, -0.150050, 1.103800) m" in out
    assert "gravity alone stays below" in out and "WARNING" not in out


def test_check_robot_warns_when_gravity_exceeds_a_limit(tmp_path, capsys):
    old = "continuous_curve = [[0, 0.576296], [778.2677, 0.576296], [1556.5353, 0.461037]]"
    weak = edited_robot(tmp_path, "puma560",   # 21.6 N m at joint 2
                        toml=lambda t: t.replace(old, "continuous_curve = [[0, 0.2], [1556.5353, 0.2]]"))
    assert main(["check-robot", "--robot", str(weak)]) == 0
    out = capsys.readouterr().out
    assert "WARNING: joint joint_2: gravity alone" in out and "continuous torque limit" in out


def test_check_robot_without_a_path(tmp_path, capsys):
    bare = edited_robot(tmp_path, "puma560", toml=lambda t: t.replace('default_path = "puma560_tilted_rectangle"\n', ""))
    assert main(["check-robot", "--robot", str(bare)]) == 0
    assert "no path: the path check is skipped" in capsys.readouterr().out


# --- the independent check on every shipped robot and path --------------------------------------
def shipped_cases():
    """(robot, path file or None for its default) of every shipped robot and every shipped path
    file that is not a robot's default (named after its robot)."""
    cases = [(name, None) for name in list_robots()]
    defaults = {load_robot(name).default_path for name in list_robots()}
    for f in sorted((package_data() / "paths").glob("*.toml")):
        if f in defaults:
            continue
        robot = next((r for r in list_robots() if f.name.startswith(r + "_")), None)
        assert robot is not None, f"{f.name}: no robot of that name"
        cases.append((robot, str(f)))
    return cases


@pytest.mark.parametrize("robot_name, path_file", shipped_cases())
def test_check_from_fresh_files_agrees_at_the_grid_points(robot_name, path_file):
    """reachability at 60 uniform points, then the checker on a robot and path loaded afresh (as
    `totp-bench check` does): within 1e-6 % of every limit at the grid points (issue 9 target)."""
    from totp_bench.evaluation import check_profile
    from totp_bench.problem.scenario import Scenario, build, load_scenario_path
    from totp_bench.solvers import make_solver
    p = build(Scenario(robot=robot_name, path=path_file, discretisation="uniform", points=60))
    sol = make_solver("reachability").solve(p)
    assert sol.ok, sol.reason
    robot = load_robot(robot_name)
    path = load_scenario_path(robot, path_file)
    rep = check_profile(robot, path, sol.s, sol.sd, p.torque, p.friction)
    assert rep.max_grid_violation_pct <= 1e-6, (robot_name, path_file, rep.grid_torque_pct)
