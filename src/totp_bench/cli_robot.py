"""The robot commands of the command line: `check-robot` (a robot's drive, friction and gravity
figures) and `pose`. Their parsers are added to cli.py's by add_commands."""


def cmd_check_robot(args):
    from .model.check_robot import check_robot, render
    from .model.robot_file import load_robot
    print(render(check_robot(load_robot(args.robot), args.path)))
    return 0


def add_commands(sub):
    cr = sub.add_parser("check-robot", help="a robot's drive, friction and gravity figures, to hold against hand figures")
    cr.add_argument("--robot", default="gsk_rb03a1", help="robot name (totp-bench robots) or a robot folder")
    cr.add_argument("--path", default=None, help="path file for the gravity check (default: the robot's default path)")
    cr.set_defaults(func=cmd_check_robot)
