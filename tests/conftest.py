"""Shared fixtures: the reference robot and path, built problems (session-scoped: IK once)."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings as hypothesis_settings

from totp_bench.locations import package_data
from totp_bench.model import load_robot
from totp_bench.problem.scenario import Scenario, build, load_scenario_path

# Property tests draw the same examples on every run (same seed, same result).
hypothesis_settings.register_profile("deterministic", derandomize=True)
hypothesis_settings.load_profile("deterministic")

DATA = Path(__file__).parent / "data"
ONE_JOINT = DATA / "one_joint"


def edited_robot(tmp_path, source="gsk_rb03a1", toml=None, urdf=None, folder="edited_robot"):
    """A copy of a robot folder (a shipped robot's name, or a folder) in tmp_path, its robot.toml
    and robot.urdf passed through the text edits given (each must change its file)."""
    src = source if isinstance(source, Path) else package_data() / "robots" / source
    dst = tmp_path / folder
    shutil.copytree(src, dst)
    for name, edit in (("robot.toml", toml), ("robot.urdf", urdf)):
        if edit is not None:
            f = dst / name
            old = f.read_text()
            new = edit(old)
            assert new != old, f"the edit of {name} changed nothing"
            f.write_text(new)
    return dst


# --- numba's disk cache, filled once before the workers start ---------------------------------
# On a cold cache (a fresh clone) both xdist workers would compile the kernels the suite needs, often
# the same kernel at the same moment, each for itself, between tests. Instead the controller runs
# numba_probe's paths (every solver's timed code) in two processes at once, the solvers split in two
# groups of about equal compile time, and the workers start with the cache full. A warm cache
# (WARM_CACHE_FILES index files or more) skips it; a failed warm-up only means the workers compile.
WARM_GROUPS = ("casadi,ni-like,nigm,reachability,scp,socp,toppra", "grid-dp,iavrl,iavrl-plus,iql,q-learning")
WARM_CACHE_FILES = 80     # numba index files (*.nbi) of the package with every path compiled: 88


def pytest_configure(config):
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return      # a worker, or a run without xdist (-n 0): nothing to share
    import totp_bench
    root = Path(totp_bench.__file__).parent
    if len(list(root.rglob("*.nbi"))) >= WARM_CACHE_FILES:
        return
    probe = Path(__file__).with_name("numba_probe.py")
    procs = [subprocess.Popen([sys.executable, str(probe), group], cwd=probe.parent, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for group in WARM_GROUPS]
    for proc in procs:
        try:
            proc.wait(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="session")
def robot():
    return load_robot("gsk_rb03a1")


@pytest.fixture(scope="session")
def stadium(robot):
    return load_scenario_path(robot, None)


@pytest.fixture(scope="session")
def reference_problem(robot, stadium):
    """The reference case: 527 selective points, speed-dependent torque, full friction."""
    return build(Scenario(), robot=robot, path=stadium)


@pytest.fixture(scope="session")
def problems(robot, stadium, reference_problem):
    """The reference points under every torque mode (full friction)."""
    return {t: reference_problem.variant(torque=t) for t in ("constant", "speed-dependent", "continuous")}


@pytest.fixture(scope="session")
def convex(reference_problem):
    """The convex scenario of issue 3: constant torque, Coulomb friction only, the same points
    (built once per session: test_convex_solvers, test_toppra and others use it)."""
    return reference_problem.variant(torque="constant", friction="coulomb")


@pytest.fixture(scope="session")
def one_joint_robot():
    return load_robot(ONE_JOINT)


def scaled_limits(problem, factor):
    """A copy of the problem with every torque limit multiplied by `factor` (factor 0.05 puts the
    reference arm's gravity torque above its limits: an infeasible problem)."""
    import dataclasses
    from totp_bench.model.curves import TorqueSpeedCurve
    curves = [TorqueSpeedCurve(c.speed, c.torque * factor) for c in problem.curves]
    return dataclasses.replace(problem, lim_T=problem.lim_T * factor, curves=curves, _mvc=None)


@pytest.fixture(scope="session")
def small_problem(robot, stadium):
    """A small reference problem for per-solver checks: 60 uniform points, speed-dependent, full."""
    return build(Scenario(discretisation="uniform", points=60), robot=robot, path=stadium)


# measured: iavrl, 60 uniform points (junctions, reversals among them) x 100 levels, seed 0, defaults
# but ties = "random" and no prior (test_learners.SMALL): its return as % of grid-dp's
# (test_learners pins it, test_iavrl_plus beats it)
IAVRL_PCT_SEED0 = 71.608
GRID_U_TOL = 1e-9
# iavrl on the short uniform test paths (40-60 points): its default ties kill the start state there
# and, with random ties, it dies before its return stays unchanged
# (test_learners.test_highest_ties_kill_the_start_of_a_short_path)
SHORT_PATH_IAVRL = {"ties": "random", "convergence": "no-better"}


def grid_violations(problem, sd, M):
    """Independent grid feasibility test (accel_bounds directly, not _actions.action_range): the
    profile sits on the levels i * delta (i <= M), starts and ends at rest, moves in between,
    every state (k, sd_k), k < N-1, has a non-empty u-interval and the segment's u_k lies in it.
    Used by test_grid_dp, test_learners and test_iavrl_plus."""
    from totp_bench.solvers._levels import grid_delta
    delta = grid_delta(problem, M)
    lv = np.asarray(sd) / delta
    bad = []
    if not np.allclose(lv, np.round(lv), atol=1e-6) or lv.max() > M + 1e-6:
        bad.append("off the grid")
    if sd[0] != 0 or sd[-1] != 0 or np.any(np.round(lv[1:-1]) < 1):
        bad.append("not (0, 0) -> moving -> (1, 0)")
    for k in range(problem.N - 1):
        lo, hi = problem.accel_bounds(k, sd[k])
        u = (sd[k + 1] ** 2 - sd[k] ** 2) / (2.0 * (problem.s[k + 1] - problem.s[k]))
        if not lo <= hi:
            bad.append(f"state {k} violates")
        elif not lo - GRID_U_TOL * (1 + abs(lo)) <= u <= hi + GRID_U_TOL * (1 + abs(hi)):
            bad.append(f"step {k} leaves the action range")
    return bad


def both_end_residuals(problem, sd, include_velocity=True):
    """Largest residual of the near rows ('ahead', at (u_k, x_k)) and of the far rows ('behind',
    at (u_k, x_{k+1})), k = 0..N-2, computed here from problem.constraints.point_rows (independent of every solver)."""
    sd = np.asarray(sd, float)
    x = sd * sd
    u = np.diff(x) / (2.0 * np.diff(problem.s))
    A, B, G, D, _ = problem.constraints.point_rows("ahead", speed=include_velocity)
    near = A[:-1] * u[:, None] + B[:-1] * x[:-1, None] + G[:-1] * sd[:-1, None] + D[:-1]
    A, B, G, D, _ = problem.constraints.point_rows("behind", speed=include_velocity)
    far = A[1:] * u[:, None] + B[1:] * x[1:, None] + G[1:] * sd[1:, None] + D[1:]
    return float(near.max()), float(far.max())
