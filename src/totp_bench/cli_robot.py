"""The robot commands of the command line: `check-robot` (a robot's limits, drive, friction and
gravity figures) and `pose` (the tool pose at a joint vector, or a joint vector for a tool pose:
to place a path). Their parsers are added to cli.py's by add_commands; their errors are
TotpErrors, which cli.main prints as one line (exit 2).

pose's units are those a person reads and types: joint values in degrees, tool positions in mm;
the path-file lines it prints are in the path file's units (m, degrees). Every joint value goes
through degrees, as q_seed_deg of a path file does (model/path_file.py): a prismatic joint's
value is read and printed as its value in m times 180 / pi, a known limitation of both (no
shipped robot has a prismatic joint)."""

import numpy as np

from .errors import TotpError


def cmd_check_robot(args):
    from .model.check_robot import check_robot, render
    from .model.robot_file import load_robot
    # the default path may be missing or broken: check-robot shows the robot all the same
    print(render(check_robot(load_robot(args.robot, check_default_path=False), args.path)))
    return 0


# --- pose --------------------------------------------------------------------------------------
def _target_rotation(args, robot, seed):
    """The rotation asked for by --rotation, --quaternion or --rpy (geometry.py's rules, as in a
    path file); none given: the tool's rotation at the seed."""
    from .model.geometry import quaternion_matrix, rotation_matrix, rpy_matrix
    if args.rotation is not None:
        return rotation_matrix(np.reshape(args.rotation, (3, 3)), "--rotation")
    if args.quaternion is not None:
        return quaternion_matrix(args.quaternion, "--quaternion")
    if args.rpy is not None:
        return rpy_matrix(args.rpy, "--rpy")
    return robot.tool_pose(seed).rotation


def _default_seed(robot) -> np.ndarray:
    """q = 0, each joint clipped into its limits (0 may lie outside them: the Jaco's joint 2)."""
    return np.clip(np.zeros(robot.nq), robot.model.lowerPositionLimit, robot.model.upperPositionLimit)


def _radians(robot, values_deg, what) -> np.ndarray:
    return robot.check_joint_vector(np.radians(np.asarray(values_deg, dtype=float)), what)


def _numbers(values, digits=6):
    """Fixed-point numbers, comma-separated; round-off below the last digit printed as 0, not -0."""
    return ", ".join(f"{round(float(v), digits) + 0.0:.{digits}f}" for v in values)


def pose_lines(robot, q) -> list:
    """The tool pose at q (rad) as text: position, rotation matrix, quaternion, roll-pitch-yaw,
    and the lines of a path file that place a path there."""
    import pinocchio as pin
    pose = robot.tool_pose(q)
    R, p = pose.rotation, pose.translation
    quat = pin.Quaternion(R).coeffs()                  # (x, y, z, w)
    rpy = np.degrees(pin.rpy.matrixToRpy(R))
    qdeg = np.degrees(q)
    lines = [f"robot {robot.name}, tool frame {robot.tool_frame}, base frame coordinates",
             f"q (deg):               [{_numbers(qdeg)}]",
             f"position (mm):         ({_numbers(1000 * p)})",
             "rotation matrix (rows; its columns are the tool's x, y, z axes):",
             *(f"    [{_numbers(row, 9)}]" for row in R),
             f"quaternion (x, y, z, w): ({_numbers(quat, 9)})",
             f"roll, pitch, yaw (deg): ({_numbers(rpy)})   [R = Rz(yaw) Ry(pitch) Rx(roll), pinocchio's rpy]",
             "", "for a path file (m, deg):",
             f"    tool_rotation = [{', '.join('[' + _numbers(row, 9) + ']' for row in R)}]",
             f"    q_seed_deg = [{_numbers(qdeg)}]",
             f"    # the tool is at [{_numbers(p)}] m"]
    outside = [n for n, v, lo, hi in zip(robot.joint_names, q, robot.model.lowerPositionLimit,
                                         robot.model.upperPositionLimit) if not lo - 1e-9 <= v <= hi + 1e-9]
    if outside:
        lines.append(f"note: q is outside the joint limits of {', '.join(outside)} (totp-bench check-robot lists them)")
    return lines


def cmd_pose(args):
    from .model.robot_file import load_robot
    robot = load_robot(args.robot, check_default_path=False)   # the pose does not need a path
    if args.q is not None:
        for opt in ("xyz", "rotation", "quaternion", "rpy", "seed"):
            if getattr(args, opt) is not None:
                raise TotpError(f"--{opt} is for the inverse (--xyz X Y Z): with --q the pose is computed, drop --{opt}")
        q = _radians(robot, args.q, "--q")
    else:
        seed = _default_seed(robot) if args.seed is None else _radians(robot, args.seed, "--seed")
        R = _target_rotation(args, robot, seed)
        q = robot.inverse_kinematics(R, np.asarray(args.xyz, dtype=float) / 1000.0, seed)
    print("\n".join(pose_lines(robot, q)))
    return 0


def _add_pose(sub):
    po = sub.add_parser("pose", help="the tool pose at a joint vector (--q), or a joint vector for a tool pose "
                                     "(--xyz and a rotation): to place a path",
                        description="Forward: totp-bench pose --robot R --q DEG... prints the tool pose. Inverse: "
                                    "totp-bench pose --robot R --xyz X Y Z [--rpy R P Y | --quaternion X Y Z W | "
                                    "--rotation R11 ... R33] [--seed DEG...] solves the inverse kinematics from the "
                                    "seed and prints the joint vector and its pose.")
    po.add_argument("--robot", default="gsk_rb03a1", help="robot name (totp-bench robots) or a robot folder")
    what = po.add_mutually_exclusive_group(required=True)
    what.add_argument("--q", type=float, nargs="+", metavar="DEG", help="joint vector [deg]: print the tool pose")
    what.add_argument("--xyz", type=float, nargs=3, metavar=("X", "Y", "Z"),
                      help="tool position [mm, base frame]: solve for the joint vector")
    rot = po.add_mutually_exclusive_group()
    rot.add_argument("--rpy", type=float, nargs=3, metavar=("ROLL", "PITCH", "YAW"),
                     help="tool rotation as roll, pitch, yaw [deg]: R = Rz(yaw) Ry(pitch) Rx(roll) (pinocchio's rpy)")
    rot.add_argument("--quaternion", type=float, nargs=4, metavar=("X", "Y", "Z", "W"), help="tool rotation as a quaternion")
    rot.add_argument("--rotation", type=float, nargs=9, metavar="R",
                     help="tool rotation as a matrix, 9 numbers row by row (as tool_rotation in a path file)")
    po.add_argument("--seed", type=float, nargs="+", metavar="DEG",
                    help="joint vector [deg] the solve starts from; it picks the arm's branch (default: 0, clipped "
                         "into the joint limits). Without a rotation option the tool keeps its rotation at the seed")
    po.set_defaults(func=cmd_pose)


def add_commands(sub):
    cr = sub.add_parser("check-robot", help="a robot's limits and where they come from, drive, friction and gravity "
                                            "figures, to hold against hand figures")
    cr.add_argument("--robot", default="gsk_rb03a1", help="robot name (totp-bench robots) or a robot folder")
    cr.add_argument("--path", default=None, help="path file for the gravity check (default: the robot's default path, "
                                                 "when it has one that loads)")
    cr.set_defaults(func=cmd_check_robot)
    _add_pose(sub)
