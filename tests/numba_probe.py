"""Every timed code path of the solvers on small problems, with numba's compilations recorded:
run as a script (a fresh process) it prints one JSON object, {"compiled": [names of the functions
numba compiled in this process], "paths": [what was run]}. In a second fresh process, after a
first one filled numba's disk cache, "compiled" must be empty (test_numba_cache.py): a kernel
that compiles again in every process counts its compilation as computation time.

The paths: every registered solver under both constraint schemes (learners on a small grid),
certified refinement under both schemes, the interior point with its certificate (polish), the
independent check, and the closed-loop execution (both setpoint modes, both controllers). A robust
plan (a model set) runs the same kernels on wider arrays of the same types: nothing more to load."""

import json
import sys

from numba.core.event import install_recorder

POINTS = 40
LEVELS = 60
EPISODES = 300


EXTRAS = "reachability"   # the solver whose group also runs certify, polish and the executions


def run_paths(only=None) -> list:
    """Run every path (only: those of these solvers; the extra paths with EXTRAS); their labels."""
    from totp_bench.evaluation.run import run
    from totp_bench.execution import ExecutionSettings, execute_solution
    from totp_bench.model import load_robot
    from totp_bench.problem.scenario import Scenario, build, load_scenario_path
    from totp_bench.solvers import REGISTRY, solver_class
    from totp_bench.solvers._kkt import polish

    robot = load_robot("gsk_rb03a1")
    path = load_scenario_path(robot, None)
    done = []
    for scheme in ("collocation", "interpolation"):
        problem = build(Scenario(discretisation="uniform", points=POINTS, scheme=scheme), robot=robot, path=path)
        for name in sorted(REGISTRY):
            if only is not None and name not in only:
                continue
            cls = solver_class(name)
            grid = cls.capabilities.grid
            kw = dict(levels=LEVELS, max_episodes=EPISODES) if grid and "max_episodes" in cls.Settings.__dataclass_fields__ \
                else (dict(levels=LEVELS) if grid else {})
            run(problem, cls(cls.Settings(**kw)))
            done.append(f"{name}/{scheme}")
        if only is not None and EXTRAS not in only:
            continue
        res = run(problem, solver_class("reachability")(), certify=0.5, max_rounds=3)
        done.append(f"reachability/{scheme}/certify:{res.solution.status}")
        sol = res.solution
        polish(res.problem, sol.sd, sol.sd * 1.5 + 1e-3)
        done.append(f"polish/{scheme}")
        for setpoints, mode in (("hold", "pd"), ("interpolate", "computed-torque")):
            execute_solution(res.problem, sol, settings=ExecutionSettings(setpoints=setpoints, mode=mode))
            done.append(f"execute/{scheme}/{setpoints}/{mode}")
    return done


def main() -> None:
    only = sys.argv[1].split(",") if len(sys.argv) > 1 else None   # a group of solvers (conftest's warm-up)
    with install_recorder("numba:compile") as rec:
        paths = run_paths(only)
    compiled = sorted({str(ev.data.get("dispatcher").py_func.__qualname__) if isinstance(ev.data, dict)
                       and ev.data.get("dispatcher") is not None else str(ev.data)
                       for _, ev in rec.buffer if ev.is_start})
    json.dump({"compiled": compiled, "paths": paths}, sys.stdout)


if __name__ == "__main__":
    main()
