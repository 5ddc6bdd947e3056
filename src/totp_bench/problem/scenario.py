"""One call from (robot, path, limits, discretisation) to the DiscreteProblem."""

from dataclasses import dataclass

from ..errors import ProblemError
from ..model.path_file import load_path
from ..model.robot_file import load_robot
from . import discretize
from .problem import build_problem

PAPER_POINTS = 527  # the paper's selective discretisation of its task path (section 6.1)
MAX_POINTS = 100_000  # N: each point costs an IK solve (about 60 us) and about 2 kB of coefficients


@dataclass
class Scenario:
    robot: str = "gsk_rb03a1"
    path: str | None = None           # path file; None = the robot's default path
    torque: str = "speed-dependent"
    friction: str = "full"
    discretisation: str = "selective"  # "selective" or "uniform"
    points: int | None = None          # uniform: N; selective: target N (None = PAPER_POINTS)
    unscaled: bool = False             # selective with the paper's raw thresholds (no target)
    scheme: str = "collocation"        # constraint scheme (problem.py): "collocation" or "interpolation"
    headroom: tuple = (0.0, 0.0)       # (torque, speed) fractions the planning limits are lowered by (models.py)
    model_set: str | None = None       # plan on every plant of this model set too (robust; model/plant_file.py)


def load_scenario_path(robot, path_file):
    if path_file is None:
        if robot.default_path is None:
            raise ProblemError(f"robot {robot.name} has no default_path in robot.toml: give --path")
        path_file = robot.default_path
    return load_path(path_file, robot)


def discretise(path, sc: Scenario):
    if sc.points is not None and not 3 <= sc.points <= MAX_POINTS:
        raise ProblemError(f"--points {sc.points}: N must lie in [3, {MAX_POINTS}] (each point costs an IK solve "
                           f"and about 2 kB; {MAX_POINTS} points take about 6 s and 200 MB)")
    if sc.discretisation == "uniform":
        return discretize.uniform(path, PAPER_POINTS if sc.points is None else sc.points)
    if sc.discretisation == "selective":
        target = None if sc.unscaled else (PAPER_POINTS if sc.points is None else sc.points)
        return discretize.selective(path, target_points=target)
    raise ProblemError(f"unknown discretisation {sc.discretisation!r}; use 'selective' or 'uniform'")


def planning_models(robot, model_set):
    """The plants of `model_set` (a path or name, model/plant_file.find_model_set) as Robot objects;
    () without a model set."""
    if model_set is None:
        return ()
    from ..model.plant_file import load_model_set
    from ..model.plants import plants
    return tuple(plants(robot, load_model_set(model_set, robot)))


def build(sc: Scenario, robot=None, path=None):
    """DiscreteProblem of a scenario (robot and path may be passed in to reuse their IK)."""
    robot = robot or load_robot(sc.robot)
    path = path or load_scenario_path(robot, sc.path)
    return build_problem(robot, path, discretise(path, sc), torque=sc.torque, friction=sc.friction,
                         scheme=sc.scheme, headroom=sc.headroom, models=planning_models(robot, sc.model_set))
