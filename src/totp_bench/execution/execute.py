"""One call from a reference (or a solution) to an Execution: simulate, then measure."""

import numpy as np

from .metrics import Execution, compute_metrics
from .path_error import path_end, projector, rotation_angle_deg, tool_poses
from .reference import Reference, reference_from_solution
from .settings import ExecutionSettings
from .simulate import simulate


def measure(record, path, nominal, plant_robot, settings: ExecutionSettings) -> Execution:
    """The geometry of a record: the plant's tool at every tick projected on the path (the
    nominal robot gives FK for a joint-space path's tool curve), and the metrics."""
    P, R = tool_poses(plant_robot, record.q)
    dist, s_proj, R_ref = projector(path, nominal).project(P, hint=record.s_ref)
    orient = rotation_angle_deg(R_ref, R)
    end = np.linalg.norm(P - path_end(path, nominal), axis=1)
    ex = Execution(record, P, dist * 1e3, s_proj, orient, end * 1e3, settings)
    ex.metrics = compute_metrics(record, ex.path_error_mm, s_proj, orient, ex.end_distance_mm, settings,
                                 plant_robot.speed_limits)
    return ex


def execute(reference: Reference, robot, path, plant=None, settings: ExecutionSettings | None = None) -> Execution:
    """Execute `reference` in closed loop. robot = the nominal (planning) robot, path = the
    path it follows (metrics), plant = the robot executed (None: the nominal robot itself)."""
    settings = settings or ExecutionSettings()
    plant = robot if plant is None else plant
    rec = simulate(reference, robot, plant, settings)
    return measure(rec, path, robot, plant, settings)


def execute_solution(problem, solution, plant=None, settings: ExecutionSettings | None = None,
                     rate: float = 1000.0) -> Execution:
    """Execute a solution of a problem: its checker samples at `rate` (settings.rate, when set,
    wins) on the problem's robot and path."""
    settings = settings or ExecutionSettings()
    rate = settings.rate if settings.rate is not None else rate
    ref = reference_from_solution(problem, solution, rate)
    return execute(ref, problem.robot, problem.path, plant, settings)
