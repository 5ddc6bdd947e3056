"""Your own robot in minutes (issue 22, item 3), on the Kinova Jaco2 of example-robot-data as a
new user brings it: continuous joints, the URDF's effort and velocity as the limits when
robot.toml has no drive table, check-robot without a (valid) default path, `totp-bench pose`
both ways, and the three ways to give a tool rotation. Small and fast: no path is solved."""

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

from totp_bench.cli import main
from totp_bench.errors import PathError, RobotFileError
from totp_bench.model import load_robot
from totp_bench.model.geometry import RotationWarning, rotation_from_table
from totp_bench.model.robot_file import _package_file

JACO_URDF = "robots/kinova_description/robots/kinova.urdf"
JACO_TOML = f"""[robot]
urdf = {{ package = "example-robot-data", file = "{JACO_URDF}" }}
tool_frame = "j2s6s200_end_effector"
"""
CONTINUOUS = ("j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6")
EFFORT = [40, 80, 40, 20, 20, 20]                         # N m, kinova.urdf <limit effort>
VELOCITY = [0.628318530718] * 3 + [0.837758040957] * 3    # rad/s, <limit velocity>


def jaco(tmp_path, toml=JACO_TOML, urdf_edit=None, name="jaco"):
    """A robot folder of the Jaco2: only robot.toml (the URDF stays in its package), or with
    urdf_edit a copy of the URDF passed through that text edit."""
    folder = tmp_path / name
    folder.mkdir()
    if urdf_edit is not None:
        text = _package_file({"package": "example-robot-data", "file": JACO_URDF}, "test").read_text()
        edited = urdf_edit(text)
        assert edited != text
        (folder / "robot.urdf").write_text(edited)
        toml = re.sub(r"urdf = \{.*\}", 'urdf = "robot.urdf"', toml)
    (folder / "robot.toml").write_text(toml)
    return folder


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("totp-bench: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


# --- continuous joints, and joints that are not supported ----------------------------------------
def test_continuous_joints_are_unbounded_revolute(tmp_path):
    robot = load_robot(jaco(tmp_path))
    assert robot.nq == robot.model.nv == 6                # one angle per joint, not (cos, sin)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for j, name in enumerate(robot.joint_names):
        assert np.isinf(lo[j]) == np.isinf(hi[j]) == (name in CONTINUOUS)
    assert lo[1] == pytest.approx(0.820304748437)          # joint 2 keeps its revolute limits


def test_an_unsupported_joint_is_named_with_its_type(tmp_path, capsys):
    folder = jaco(tmp_path, urdf_edit=lambda t: t.replace('name="j2s6s200_joint_4" type="continuous"',
                                                          'name="j2s6s200_joint_4" type="floating"'))
    assert main(["check-robot", "--robot", str(folder)]) == 2
    assert "joint 'j2s6s200_joint_4' (floating: 6 degrees of freedom) is not supported" in one_error_line(capsys)


# --- the URDF's limits without a drive table --------------------------------------------------------
def test_urdf_limits_are_flat_limits_without_a_drive_table(tmp_path):
    robot = load_robot(jaco(tmp_path))
    np.testing.assert_allclose(robot.speed_limits, VELOCITY, rtol=1e-15)
    assert all(d.limit_source == "URDF" and d.gear_ratio == 1 and d.viscous_friction == d.coulomb_friction == 0
               for d in robot.drives)
    for mode in ("constant", "speed-dependent", "continuous"):     # flat: the effort at rest and at the speed limit
        tau = robot.torque_limits(np.array([np.zeros(6), robot.speed_limits]), mode)
        np.testing.assert_array_equal(tau, [EFFORT, EFFORT])


def test_check_robot_says_where_each_limit_comes_from(tmp_path, capsys):
    """Joint 1 with a drive table, the others by name only (the URDF's limits, friction of joint 2)."""
    entries = ['[[joints]]\nname = "j2s6s200_joint_1"\ngear_ratio = 100\nmax_speed_rpm = 3000\n'
               'acceleration_curve = [[0, 0.5], [3000, 0.5]]\ncontinuous_curve = [[0, 0.3], [3000, 0.3]]\n',
               '[[joints]]\nname = "j2s6s200_joint_2"\nviscous_friction = 1.5\n']
    entries += [f'[[joints]]\nname = "j2s6s200_joint_{k}"\n' for k in range(3, 7)]
    robot = load_robot(jaco(tmp_path, JACO_TOML + "\n".join(entries)))
    assert [d.limit_source for d in robot.drives] == ["drive table"] + ["URDF"] * 5
    assert robot.drives[0].acceleration_curve.peak == pytest.approx(50.0) and robot.drives[1].viscous_friction == 1.5
    assert main(["check-robot", "--robot", str(robot.folder)]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines():   # the first table: the limits
        if line.startswith("j2s6s200_joint_"):
            rows.setdefault(line.split()[0], line)
    assert "unbounded (continuous)" in rows["j2s6s200_joint_1"] and "drive table (max_speed_rpm)" in rows["j2s6s200_joint_1"]
    assert "47 .. 313 deg" in rows["j2s6s200_joint_2"]
    assert "URDF <limit effort>, flat" in rows["j2s6s200_joint_2"] and "URDF <limit velocity>" in rows["j2s6s200_joint_2"]


@pytest.mark.parametrize("field", ["effort", "velocity"])
def test_a_urdf_limit_missing_without_a_drive_table_is_one_line(field, tmp_path, capsys):
    limit = '<limit effort="20" lower="-6.28318530718" upper="6.28318530718" velocity="0.837758040957"/>'
    kept = {"effort": 'velocity="0.837758040957"', "velocity": 'effort="20"'}[field]
    folder = jaco(tmp_path, urdf_edit=lambda t: t.replace(limit, f"<limit {kept}/>", 1))   # joint 4, continuous
    with pytest.raises(RobotFileError, match=f"joint 'j2s6s200_joint_4' has no <limit {field}>"):
        load_robot(folder)
    assert main(["check-robot", "--robot", str(folder)]) == 2
    assert f"no <limit {field}>" in one_error_line(capsys)


# --- check-robot without a (valid) default path ---------------------------------------------------
@pytest.mark.parametrize("default, note", [
    (None, "the robot has no default path"),
    ("nowhere.toml", "the default path is not found"),
    ("short_seed.toml", "the default path is invalid"),
])
def test_check_robot_shows_a_robot_whatever_its_default_path(default, note, tmp_path, capsys):
    toml = JACO_TOML.replace("tool_frame", f'default_path = "{default}"\ntool_frame') if default else JACO_TOML
    folder = jaco(tmp_path, toml)
    (folder / "short_seed.toml").write_text('[path]\ntype = "circle"\ncentre = [0.0, -0.45, 0.3]\nradius = 0.05\n'
                                            'tool_rpy_deg = [180, 0, 0]\nq_seed_deg = [0, 180]\n')
    assert main(["check-robot", "--robot", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"path check skipped: {note}" in out and "tool position at q = 0" in out


# --- totp-bench pose ----------------------------------------------------------------------------------
def _floats(line: str):
    return [float(v) for v in re.findall(r"-?\d+\.\d+", line.split(":", 1)[1].split("[R =")[0])]


def test_pose_forward_then_inverse_returns_the_joint_vector(capsys):
    q = [-15.0, 30.0, 10.0, 20.0, 45.0, -15.0]
    assert main(["pose", "--robot", "puma560", "--q", *map(str, q)]) == 0
    out = {line.split(":")[0]: line for line in capsys.readouterr().out.splitlines()}
    xyz, quat = _floats(out["position (mm)"]), _floats(out["quaternion (x, y, z, w)"])
    seed = [v + 5.0 for v in q]
    assert main(["pose", "--robot", "puma560", "--xyz", *map(str, xyz), "--quaternion", *map(str, quat),
                 "--seed", *map(str, seed)]) == 0
    back = _floats(next(line for line in capsys.readouterr().out.splitlines() if line.startswith("q (deg)")))
    np.testing.assert_allclose(back, q, atol=1e-6)
    robot = load_robot("puma560")                        # and in Python, to round-off
    pose = robot.tool_pose(np.radians(q))
    np.testing.assert_allclose(np.degrees(robot.inverse_kinematics(pose.rotation, pose.translation, np.radians(seed))),
                               q, atol=1e-8)


@pytest.mark.parametrize("argv, message", [
    (["--q", "1", "2", "3"], "--q has 3 values, puma560 has 6 joints"),
    (["--xyz", "3000", "0", "0", "--rpy", "0", "0", "0"], "no joint vector within the joint limits reaches this pose"),
    (["--xyz", "300", "0", "0", "--seed", "0"], "--seed has 1 value, puma560 has 6 joints"),
    (["--q", "0", "0", "0", "0", "0", "0", "--rpy", "0", "0", "0"], "--rpy is for the inverse"),
    (["--xyz", "300", "0", "0", "--quaternion", "0", "0", "0", "2"], "--quaternion must be a unit quaternion"),
])
def test_pose_errors_are_one_line(argv, message, capsys):
    assert main(["pose", "--robot", "puma560", *argv]) == 2
    assert message in one_error_line(capsys)


# --- the tool rotation: a matrix to 4 decimals, a quaternion, roll-pitch-yaw ------------------------------
RPY = (30.0, -20.0, 110.0)   # deg
EXACT = pin.rpy.rpyToMatrix(*np.radians(RPY))


def test_a_rotation_matrix_to_4_decimals_is_accepted_with_a_warning():
    with pytest.warns(RotationWarning, match="re-orthonormalised"):
        R = rotation_from_table({"tool_rotation": np.round(EXACT, 4).tolist()}, "p.toml [path]")
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(R, EXACT, atol=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # an exact matrix: no warning
        np.testing.assert_array_equal(rotation_from_table({"tool_rotation": EXACT.tolist()}, "p"), EXACT)
    with pytest.raises(PathError, match=r"p.toml \[path\]: tool_rotation must be a 3x3 rotation matrix .* off the nearest"):
        rotation_from_table({"tool_rotation": np.round(EXACT, 2).tolist()}, "p.toml [path]")


def test_quaternion_and_rpy_give_the_matrix():
    x, y, z, w = pin.Quaternion(EXACT).coeffs()
    np.testing.assert_allclose(rotation_from_table({"tool_quaternion": [x, y, z, w]}, "p"), EXACT, atol=1e-15)
    np.testing.assert_allclose(rotation_from_table({"tool_rpy_deg": list(RPY)}, "p"), EXACT, atol=1e-15)
    # roll about x first, then pitch about y, then yaw about z, all fixed base axes
    Rx, Ry, Rz = (pin.AngleAxis(np.radians(a), np.eye(3)[i]).matrix() for i, a in enumerate(RPY))
    np.testing.assert_allclose(Rz @ Ry @ Rx, EXACT, atol=1e-15)
    with pytest.raises(PathError, match="'tool_rotation' and 'tool_rpy_deg' both give the tool orientation"):
        rotation_from_table({"tool_rotation": EXACT.tolist(), "tool_rpy_deg": list(RPY)}, "p")


def test_a_path_file_takes_a_quaternion(tmp_path):
    """The puma's default path with its matrix given as a quaternion: the same path."""
    from totp_bench.model.path_file import load_path
    robot = load_robot("puma560")
    text = robot.default_path.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("tool_rotation"))
    f = tmp_path / "quat.toml"
    f.write_text(text.replace(line, "tool_quaternion = [0.0, 0.7071067811865476, 0.0, 0.7071067811865476]"))
    a, b = load_path(robot.default_path, robot), load_path(f, robot)
    np.testing.assert_allclose(b.geometry.rotation, a.geometry.rotation, atol=1e-15)
    np.testing.assert_allclose(b.evaluate([0.0, 0.3])[0], a.evaluate([0.0, 0.3])[0], atol=1e-9)


# --- the walk-through of docs/adding-a-robot.md stays true -------------------------------------------
def test_the_jaco2_walk_through_of_the_docs_holds(tmp_path, monkeypatch, capsys):
    """Its robot.toml and path file load, and its pose command prints the q_seed_deg it quotes."""
    from pathlib import Path
    from totp_bench.model.path_file import load_path
    doc = (Path(__file__).parents[1] / "docs" / "adding-a-robot.md").read_text()
    section = doc.split("## Your own robot in minutes", 1)[1].split("\n## ", 1)[0]
    robot_toml, path_toml = re.findall(r"```toml\n(.*?)```", section, re.S)
    (tmp_path / "robots" / "jaco2").mkdir(parents=True)
    (tmp_path / "robots" / "jaco2" / "robot.toml").write_text(robot_toml)
    (tmp_path / "paths").mkdir()
    (tmp_path / "paths" / "jaco2_circle.toml").write_text(path_toml)
    monkeypatch.setenv("TOTP_BENCH_HOME", str(tmp_path))
    command = re.search(r"^totp-bench pose --robot jaco2 --xyz .*$", section, re.M).group(0)
    assert main(command.split()[1:]) == 0
    printed = next(line for line in capsys.readouterr().out.splitlines() if "q_seed_deg = " in line).strip()
    assert printed in " ".join(section.split()).replace("`", "")     # the doc quotes it (across a line break)
    robot = load_robot("jaco2")
    assert load_path("jaco2_circle", robot).evaluate([0.0])[0].shape == (1, 6)   # the IK starts from the seed
