"""Closed-loop execution of a trajectory (docs/execution.md): a Robot as the plant (pinocchio
forward dynamics, its friction, its drives' torque-speed curves), a controller at the control
rate (feedforward + decentralised PD, or computed torque; zero-order hold or interpolated
setpoints), fixed-step RK4 at sub-steps of the control period, and the metrics (path error by
exact projection, orientation and joint errors, saturation, settling, completion).

    ref = reference_from_samples(run(problem, solver, keep_samples=True).check.controller)
    ex = execute(ref, problem.robot, problem.path, plant=None, settings=ExecutionSettings())
    ex.metrics["path_error_max_mm"], ex.dataframe()   # the rows of execution.csv

Modules: settings (ExecutionSettings), reference (Reference and its constructors), plant (Plant,
RK4), controller (gains, setpoints, law), simulate (the time loop, Record), path_error
(projection), metrics (Execution, metrics, settling), execute (execute, execute_solution), on_plants
(execute_on_plants: the nominal plant and every plant of a model set, ExecutionSet), source (what
`totp-bench execute` reads: a run folder or a trajectory file)."""

from .controller import Gains, gains, nominal_inertia
from .execute import execute, execute_solution, measure
from .metrics import Execution, execution_columns, settling_time
from .path_error import CurveProjector, PiecewiseProjector, projector
from .plant import RK4, Plant
from .on_plants import ExecutionSet, PlantRun, execute_on_plants, plant_set
from .reference import (Reference, make_reference, reference_as_written, reference_from_samples,
                        reference_from_solution, reference_from_table)
from .settings import ExecutionError, ExecutionSettings
from .simulate import Record, simulate

__all__ = ["CurveProjector", "Execution", "ExecutionError", "ExecutionSet", "ExecutionSettings", "Gains",
           "PiecewiseProjector", "Plant", "PlantRun", "RK4", "Record", "Reference", "execute", "execute_on_plants",
           "execute_solution", "execution_columns", "gains", "make_reference", "measure", "nominal_inertia",
           "plant_set", "projector", "reference_as_written", "reference_from_samples", "reference_from_solution",
           "reference_from_table", "settling_time", "simulate"]
