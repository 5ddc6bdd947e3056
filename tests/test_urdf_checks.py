"""Robot files hold up against broken URDFs (urdf_check.py) and carry joints the path does not
use (locked_joints): each URDF defect is a one-line RobotFileError naming the file and the link
or joint, urdfdom's own stderr lines never reach the user, and the CLI exits 2 without a
traceback."""

import re

import numpy as np
import pinocchio as pin
import pytest

from conftest import DATA, edited_robot
from totp_bench.cli import main
from totp_bench.errors import RobotFileError
from totp_bench.model import load_robot

LINK2 = ('<mass value="3.909"/>', '<inertia ixx="0.0477" iyy="0.0329" izz="0.0205" ixy="0" ixz="0" iyz="0"/>')


def broken(tmp_path, old, new, count=1, toml_extra=""):
    """A copy of the reference robot whose URDF has `old` replaced by `new`."""
    def urdf(text):
        assert old in text, old
        return text.replace(old, new, count)
    toml = (lambda t: t.replace('tool_frame = ', f'{toml_extra}\ntool_frame = ', 1)) if toml_extra else None
    return edited_robot(tmp_path, urdf=urdf, toml=toml, folder="broken")


CASES = {
    "inertial deleted": (re.compile(r"(<link name=\"link_2\">)\s*<inertial>.*?</inertial>", re.S), r"\1",
                         "link 'link_2' (moved by joint 'joint_2') has no <inertial>"),
    "NaN mass": (LINK2[0], '<mass value="nan"/>', "link 'link_2': <mass value> must be a finite number, got 'nan'"),
    "non-numeric mass": (LINK2[0], '<mass value="heavy"/>', "link 'link_2': <mass value> must be a number, got 'heavy'"),
    "negative mass": (LINK2[0], '<mass value="-3.9"/>', "link 'link_2': <mass value> must not be negative, got -3.9"),
    "zero mass": (LINK2[0], '<mass value="0"/>', "link 'link_2': mass 0 with a non-zero <inertia>"),
    "non-PD inertia": (LINK2[1], '<inertia ixx="0.0477" iyy="-0.0329" izz="0.0205" ixy="0" ixz="0" iyz="0"/>',
                       "link 'link_2': the <inertia> matrix is not positive definite"),
    "NaN inertia": (LINK2[1], '<inertia ixx="nan" iyy="0.0329" izz="0.0205" ixy="0" ixz="0" iyz="0"/>',
                    "link 'link_2': <inertia ixx> must be a finite number"),
    "inverted limit": ('<limit lower="-0.890118" upper="2.513274"', '<limit lower="2.513274" upper="-0.890118"',
                       "joint 'joint_2': <limit> lower = 2.51327 is above upper = -0.890118"),
    "zero axis": ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', "joint 'joint_2': <axis xyz> is the zero vector"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_urdf_defect_is_one_line_naming_the_link(case, tmp_path, capfd):
    old, new, message = CASES[case]
    if isinstance(old, re.Pattern):
        folder = edited_robot(tmp_path, urdf=lambda text: old.sub(new, text, count=1), folder="broken")
    else:
        folder = broken(tmp_path, old, new)
    with pytest.raises(RobotFileError) as exc:
        load_robot(folder)
    text = str(exc.value)
    assert message in text and "robot.urdf" in text and "\n" not in text, text
    assert capfd.readouterr().err == ""                     # nothing from urdfdom
    assert main(["check-robot", "--robot", str(folder)]) == 2
    err = capfd.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_a_declared_massless_link_is_accepted(tmp_path):
    folder = broken(tmp_path, LINK2[0] + "\n      " + LINK2[1], '<mass value="0"/>\n      <inertia ixx="0" iyy="0.0329" izz="0" ixy="0" ixz="0" iyz="0"/>',
                    toml_extra='massless_links = ["link_2"]')
    robot = load_robot(folder)
    assert robot.model.inertias[2].mass == 0.0
    folder2 = broken(tmp_path / "b", LINK2[0], '<mass value="0"/>', toml_extra='massless_links = ["no_such_link"]')
    with pytest.raises(RobotFileError, match="field 'massless_links' names 'no_such_link'"):
        load_robot(folder2)


def test_urdfdom_stderr_is_captured_for_a_file_pinocchio_rejects(tmp_path, capfd):
    """Well-formed XML that is not a robot: pinocchio fails; its stderr is folded into the error."""
    folder = edited_robot(tmp_path, urdf=lambda _: '<?xml version="1.0"?>\n<robot name="r"><link name="a"/>'
                          '<link name="a"/></robot>\n', folder="norobot")
    with pytest.raises(RobotFileError) as exc:
        load_robot(folder)
    text = str(exc.value)
    assert "could not read the URDF" in text and "link 'a' is not unique" in text and "\n" not in text
    assert capfd.readouterr().err == ""


# --- locked joints ----------------------------------------------------------------------------
def test_locked_fingers_leave_the_arm_with_the_hand_mass():
    """Panda (9 moving joints in its URDF) with both fingers locked: 7 joints; the fingers' links
    stay, rigidly, so the total mass and the gravity torques equal the full model's at the same
    finger position."""
    robot = load_robot(DATA / "panda_locked")
    assert robot.nq == 7 and robot.joint_names[-1] == "panda_joint7"
    full = pin.buildModelFromUrdf(str(_panda_urdf()))
    q7 = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.3])
    qf = np.concatenate([q7, [0.02, 0.02]])
    g_full = pin.computeGeneralizedGravity(full, full.createData(), qf)[:7]
    np.testing.assert_allclose(robot.gravity(q7), g_full, rtol=1e-12, atol=1e-12)
    assert sum(robot.model.inertias[i].mass for i in range(robot.model.njoints)) == pytest.approx(
        sum(full.inertias[i].mass for i in range(full.njoints)), rel=1e-12)


def _panda_urdf():
    import importlib.metadata as md
    dist = md.distribution("example-robot-data")
    return dist.locate_file([f for f in dist.files if str(f).endswith("panda_description/urdf/panda.urdf")][0])


@pytest.mark.parametrize("spec, message", [
    ('["panda_finger_joint3"]', "field 'locked_joints' names 'panda_finger_joint3', not a moving joint"),
    ('{ panda_finger_joint1 = "open" }', "the position of 'panda_finger_joint1' must be a finite number"),
    ('"panda_finger_joint1"', "field 'locked_joints' must be a list of joint names or a table name = position, got 'panda_finger_joint1'"),
])
def test_bad_locked_joints_are_named(spec, message, tmp_path):
    folder = edited_robot(tmp_path, DATA / "panda_locked", folder="panda",
                          toml=lambda t: re.sub(r"^locked_joints = .*$", f"locked_joints = {spec}", t, flags=re.M))
    with pytest.raises(RobotFileError, match=re.escape(message)):
        load_robot(folder)


def test_unlocked_fingers_are_a_joint_count_error(tmp_path):
    folder = edited_robot(tmp_path, DATA / "panda_locked", folder="panda",
                          toml=lambda t: re.sub(r"^locked_joints = .*$", "", t, flags=re.M))
    with pytest.raises(RobotFileError, match="7 \\[\\[joints\\]\\] entries but the URDF panda.urdf has 9 moving joints"):
        load_robot(folder)
