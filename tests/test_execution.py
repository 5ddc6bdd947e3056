"""Closed-loop execution (src/totp_bench/execution, docs/execution.md): the plant's dynamics,
friction and drives, the controller laws, the integrator's convergence in the sub-steps and the
control rate, the exact path projection, the reference layout and the settling."""

import copy
import dataclasses

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from conftest import ONE_JOINT
from totp_bench.evaluation.checker import check_solution
from totp_bench.evaluation.run import run
from totp_bench.evaluation.trajectory import controller_table, trajectory_columns
from totp_bench.execution import (CurveProjector, ExecutionError, ExecutionSettings, Plant, PiecewiseProjector,
                                  execute, execution_columns, make_reference, nominal_inertia, projector,
                                  reference_from_samples, reference_from_solution, reference_from_table,
                                  settling_time)
from totp_bench.execution.path_error import tool_poses
from totp_bench.model import load_robot
from totp_bench.model.curves import TorqueSpeedCurve
from totp_bench.model.path_file import load_path
from totp_bench.solvers import make_solver

ORDER_BAND = (-1.25, -0.85)   # fitted slope of log(max path error) on log(rate), 1..8 kHz; measured -1.05
SUBSTEP_TOL_MM = 1e-4         # 8 -> 16 sub-steps, unsaturated: change of the max path error; measured 1.8e-5 mm
SUBSTEP_RTOL_SATURATED = 0.02  # the same with saturation (a drive cut at top speed); measured 0.94 %
SHORT = ExecutionSettings(settle_window=0.05)


def unsaturated(robot):
    """The robot with flat torque curves 10x its peak torques up to twice its top speeds: a plant
    that never clips on the test trajectories."""
    drives = [dataclasses.replace(d, max_speed_rpm=2 * d.max_speed_rpm,
                                  acceleration_curve=TorqueSpeedCurve.flat(10 * d.acceleration_curve.peak,
                                                                           2 * d.speed_limit))
              for d in robot.drives]
    return dataclasses.replace(robot, drives=drives)


@pytest.fixture(scope="session")
def small_solution(small_problem):
    res = run(small_problem, make_solver("reachability"), rate=1000.0)
    assert res.solution.ok
    return res.solution


@pytest.fixture(scope="session")
def small_refs(small_problem, small_solution):
    return {rate: reference_from_solution(small_problem, small_solution, rate) for rate in (1000.0, 2000.0, 4000.0,
                                                                                          8000.0)}


@pytest.fixture(scope="session")
def small_execution(small_problem, small_refs):
    """The small problem at 1 kHz with plant = model (it saturates: collocation between points)."""
    return execute(small_refs[1000.0], small_problem.robot, small_problem.path)


# --- the plant ----------------------------------------------------------------------------------
def test_one_joint_rigid_body_under_constant_torque_matches_the_closed_form(one_joint_robot):
    """No friction, no saturation, feedforward only (bandwidth 0): q = q0 + qd0 t + (tau / I) t^2 / 2
    (I = izz = 0.5 kg m^2, the arm's centre of mass on the axis); RK4 is exact on it."""
    I, tau, q0, qd0 = 0.5, 1.0, 0.3, 0.5
    T, rate = 0.2, 1000.0
    t = np.append(np.arange(0.0, T, 1.0 / rate), T)
    ones = np.ones((t.size, 1))
    ref = make_reference(t, t / T, q0 + 0 * ones, qd0 * ones, 0 * ones, tau * ones)
    ex = execute(ref, one_joint_robot, load_path(ONE_JOINT / "line.toml", one_joint_robot),
                 settings=ExecutionSettings(bandwidth=0.0, hold_torque="last", settle_window=0.3))
    tt = ex.t
    a = tau / I
    np.testing.assert_allclose(ex.record.q[:, 0], q0 + qd0 * tt + 0.5 * a * tt**2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ex.record.qd[:, 0], qd0 + a * tt, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ex.record.qdd[:, 0], a, rtol=0, atol=1e-9)
    assert not ex.record.saturated.any()


def test_the_simulators_qdd_through_rnea_and_the_plant_friction_gives_back_the_applied_torque(small_problem,
                                                                                           small_execution):
    robot, rec = small_problem.robot, small_execution.record
    plant = Plant(robot)
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, rec.q[k], rec.qd[k], rec.qdd[k]) for k in range(rec.t.size)])
    tau += plant.friction(rec.qd)
    assert rec.saturated.any()   # the check covers clipped torques too
    np.testing.assert_allclose(tau, rec.tau_applied, rtol=0, atol=1e-9)


def test_friction_at_zero_speed_is_zero_and_coulomb_beyond_a_few_vc(robot):
    vc = 0.01
    p = Plant(robot, coulomb_velocity=vc)
    Fv, Fc = robot.viscous, robot.coulomb
    assert np.all(Fc > 0)
    np.testing.assert_array_equal(p.friction(np.zeros(6)), np.zeros(6))
    for x in (1e-5, 1e-3, 0.02, 0.5):
        np.testing.assert_array_equal(p.friction(-x * np.ones(6)), -p.friction(x * np.ones(6)))   # odd
    small = p.friction(np.full(6, 1e-6))          # the regularised slope at rest: Fc / v_c
    np.testing.assert_allclose(small, (Fv + Fc / vc) * 1e-6, rtol=1e-8)
    assert np.all(p.friction(np.full(6, 3 * vc)) - Fv * 3 * vc >= 0.995 * Fc)
    qd = np.array([0.1, -0.2, 0.3, -1.0, 2.0, -5.0])   # 10 v_c and beyond: Fv qd + Fc sgn(qd)
    np.testing.assert_allclose(p.friction(qd), Fv * qd + Fc * np.sign(qd), rtol=0, atol=1e-7 * Fc.max())


def test_the_drive_clips_to_the_curve_at_the_current_speed_and_gives_nothing_beyond_top_speed(robot):
    p = Plant(robot)
    top = robot.speed_limits
    curve = lambda qd: robot.torque_limits(qd, "speed-dependent")  # noqa: E731
    for f in (0.0, 0.3, 0.8, 0.9, 0.97, 1.0):        # the knees of the curves lie at 0.75 and 0.83 of top speed
        qd = f * top * np.array([1, -1, 1, -1, 1, -1])
        np.testing.assert_allclose(p.torque_limit(qd), curve(qd), rtol=1e-14)
        lim = curve(qd)
        cmd = 1.5 * lim * np.array([1, -1, -1, 1, 1, -1])
        applied, clipped = p.drive(cmd, qd)
        np.testing.assert_allclose(applied, np.sign(cmd) * lim, rtol=1e-14)
        assert clipped.all()
        inside = 0.9 * cmd / 1.5
        applied, clipped = p.drive(inside, qd)
        np.testing.assert_array_equal(applied, inside)
        assert not clipped.any()
    beyond = top * (1 + 1e-9)
    applied, clipped = p.drive(np.full(6, 1.0), beyond)
    np.testing.assert_array_equal(applied, np.zeros(6))
    assert clipped.all()
    # the current loop: at most torque_rate x peak x h from the torque before
    applied, _ = p.drive(np.full(6, 50.0), np.zeros(6), previous=np.zeros(6), torque_rate=1000.0, h=1e-4)
    np.testing.assert_allclose(applied, np.minimum(0.1 * p.peak, 50.0))


def test_an_equal_plant_gives_the_nominal_executions_metrics_exactly(small_problem, small_refs, small_execution):
    robot = small_problem.robot
    ref = small_refs[1000.0]
    drop = lambda m: {k: v for k, v in m.items() if k != "simulation_wall_time"}  # noqa: E731
    nominal = drop(small_execution.metrics)
    for plant in (robot, copy.deepcopy(robot), load_robot("gsk_rb03a1")):
        ex = execute(ref, robot, small_problem.path, plant=plant)
        assert drop(ex.metrics) == nominal
        np.testing.assert_array_equal(ex.record.q, small_execution.record.q)


def test_a_step_too_long_for_the_frictions_slope_is_refused(small_problem, small_refs):
    with pytest.raises(ExecutionError, match="at least 4 substeps"):
        execute(small_refs[1000.0], small_problem.robot, small_problem.path, settings=ExecutionSettings(substeps=2))


# --- the controller ---------------------------------------------------------------------------------
def test_the_pd_and_computed_torque_laws_at_the_ticks(small_problem, small_refs):
    """tau_cmd at every tick from the recorded state, recomputed here: PD on the nominal reflected
    inertia (the diagonal of M(q0)), and computed torque by the nominal model."""
    robot, ref = small_problem.robot, small_refs[1000.0]
    w = 2 * np.pi * 15.0
    J = np.diag(pin.crba(robot.model, robot.model.createData(), ref.q[0]))
    np.testing.assert_array_equal(nominal_inertia(robot, ref.q[0]), J)
    assert J[0] > robot.model.armature[0] > 0.3       # armature included
    ex = execute(ref, robot, small_problem.path, settings=SHORT)
    r = ex.record
    e, ed = r.q_ref - r.q, -r.qd
    K = ref.ticks
    ed[:K] += ref.qd[:K]
    ff = np.vstack([ref.tau_ff[:K], np.tile(robot.gravity(ref.q[-1]), (r.t.size - K, 1))])
    np.testing.assert_allclose(r.tau_cmd, ff + J * w * w * e + 2 * J * w * ed, rtol=0, atol=1e-9)
    ex = execute(ref, robot, small_problem.path, plant=unsaturated(robot),
                 settings=ExecutionSettings(mode="computed-torque", settle_window=0.05))
    r = ex.record
    e, ed = r.q_ref - r.q, -r.qd
    ed[:K] += ref.qd[:K]
    a = w * w * e + 2 * w * ed
    a[:K] += ref.qdd[:K]
    data = robot.model.createData()
    want = np.array([pin.rnea(robot.model, data, r.q[k], r.qd[k], a[k]) for k in range(r.t.size)])
    want += Plant(robot).friction(r.qd)
    np.testing.assert_allclose(r.tau_cmd, want, rtol=0, atol=1e-9)
    assert ex.metrics["path_error_max_mm"] < 0.5      # measured 0.26 mm (PD on this plant: 0.22 mm)


# --- convergence ------------------------------------------------------------------------------------
def test_the_path_error_falls_at_first_order_in_the_control_rate(small_problem, small_refs):
    """plant = model, unsaturated, hold: the feedforward is held (and jumps at every grid point,
    the planned sdd being piecewise constant), an O(1 / rate) error; slope fitted on 1..8 kHz."""
    plant = unsaturated(small_problem.robot)
    rates = sorted(small_refs)
    err = []
    for rate in rates:
        ex = execute(small_refs[rate], small_problem.robot, small_problem.path, plant=plant, settings=SHORT)
        assert ex.metrics["saturated_share"] == 0.0
        err.append(ex.metrics["path_error_max_mm"])
    slope = np.polyfit(np.log(rates), np.log(err), 1)[0]
    assert ORDER_BAND[0] <= slope <= ORDER_BAND[1], (slope, err)


def test_doubling_the_substeps_does_not_change_the_metrics(small_problem, small_refs):
    ref, robot = small_refs[1000.0], small_problem.robot
    m = {}
    for plant in ("unsaturated", "model"):
        for S in (8, 16):
            m[plant, S] = execute(ref, robot, small_problem.path, plant=unsaturated(robot) if plant == "unsaturated"
                                  else robot, settings=ExecutionSettings(substeps=S)).metrics
    a, b = m["unsaturated", 8], m["unsaturated", 16]
    assert abs(a["path_error_max_mm"] - b["path_error_max_mm"]) < SUBSTEP_TOL_MM
    assert abs(a["path_error_rms_mm"] - b["path_error_rms_mm"]) < SUBSTEP_TOL_MM
    assert a["settling_time"] == b["settling_time"] is not None
    a, b = m["model", 8], m["model", 16]
    assert abs(a["path_error_max_mm"] / b["path_error_max_mm"] - 1) < SUBSTEP_RTOL_SATURATED
    assert abs(a["saturated_share"] - b["saturated_share"]) < 0.01


# --- the metrics --------------------------------------------------------------------------------------
def test_projection_is_exact_not_the_nearest_sample(robot, stadium, small_refs, one_joint_robot):
    proj = projector(stadium, robot)
    assert isinstance(proj, PiecewiseProjector)
    rng = np.random.default_rng(0)
    ls = np.linspace(0.0, 1.0, 400_001)
    dense = stadium.geometry.evaluate(ls)[0]
    base = stadium.geometry.evaluate(rng.uniform(0, 1, 40))[0]
    X = base + rng.normal(scale=2e-3, size=base.shape)
    d, s, R = proj.project(X)
    near = np.array([np.linalg.norm(dense - x, axis=1).min() for x in X])
    assert np.all(d <= near + 1e-15) and np.abs(d - near).max() < 1e-8
    np.testing.assert_allclose(np.linalg.norm(stadium.geometry.evaluate(s)[0] - X, axis=1), d, rtol=0, atol=1e-15)
    generic = CurveProjector(lambda t: stadium.geometry.evaluate(t)[0], stadium.geometry.rotation)
    dg, sg, _ = generic.project(X)
    np.testing.assert_allclose(dg, d, rtol=0, atol=1e-9)
    # the reference itself lies on the path (IK to 1e-10)
    ref = small_refs[1000.0]
    P, _ = tool_poses(robot, ref.q)
    assert proj.project(P, hint=ref.s)[0].max() < 1e-9
    # a joint-space path: the one-joint tool runs on an arc of radius 0.1 m about z, angle 0..2 rad
    line = load_path(ONE_JOINT / "line.toml", one_joint_robot)
    th, rho, z = rng.uniform(0.1, 1.9, 8), rng.uniform(0.05, 0.15, 8), rng.uniform(-0.02, 0.02, 8)
    X = np.column_stack([rho * np.cos(th), rho * np.sin(th), z])
    d, s, _ = projector(line, one_joint_robot).project(X)
    np.testing.assert_allclose(d, np.hypot(rho - 0.1, z), rtol=0, atol=1e-9)
    np.testing.assert_allclose(s, th / 2.0, rtol=0, atol=1e-7)


def test_settling_is_the_last_entry_into_the_tolerance(small_execution):
    t = np.arange(10) * 0.1
    qd = np.zeros((10, 2))
    d = np.array([9, 9, 9, 0, 0, 9, 0, 0, 0, 0], float)
    assert settling_time(t, 0.25, d, qd, 1.0, 1e-3) == pytest.approx(0.35)   # t = 0.6, not 0.3
    qd[7, 1] = 2e-3                                                        # moving at t = 0.7
    assert settling_time(t, 0.25, d, qd, 1.0, 1e-3) == pytest.approx(0.55)
    d[-1] = 2.0
    assert settling_time(t, 0.25, d, qd, 1.0, 1e-3) is None
    m = small_execution.metrics
    assert m["settling_time"] is not None and m["completion_time"] == m["T"] + m["settling_time"]


# --- the reference ---------------------------------------------------------------------------------
def test_reference_layout_and_its_constructors_agree(small_problem, small_solution):
    rep = check_solution(small_problem, small_solution, rate=1000.0, keep_samples=True)
    ref = reference_from_samples(rep.controller)
    assert ref.t[0] == 0.0 and ref.T == rep.controller.t.max() and ref.rate == 1000.0
    np.testing.assert_allclose(ref.t[:-1], np.arange(ref.ticks) / 1000.0, rtol=0, atol=1e-15)
    assert 0 < ref.T - ref.t[-2] < 1e-3 and ref.s[-1] == 1.0
    table = controller_table(rep.controller)
    df = pd.DataFrame(table, columns=trajectory_columns(6))
    for other in (reference_from_table(table, 6), reference_from_table(df, 6)):
        for f in ("t", "s", "q", "qd", "qdd", "tau_ff"):
            np.testing.assert_array_equal(getattr(other, f), getattr(ref, f))
    # a tick that falls on T repeats the final sample: dropped, the sample at T kept
    t = np.append(ref.t[:-1], ref.t[-2] + 1e-12)
    dup = make_reference(t, ref.s, ref.q, ref.qd, ref.qdd, ref.tau_ff)
    assert dup.t.size == ref.t.size - 1 and dup.T == t[-1]
    np.testing.assert_array_equal(dup.tau_ff[-1], ref.tau_ff[-1])
    with pytest.raises(ExecutionError, match="at 1000 Hz"):
        execute(ref, small_problem.robot, small_problem.path, settings=ExecutionSettings(rate=4000.0))


def test_execution_series_columns(small_execution):
    df = small_execution.dataframe()
    assert list(df.columns) == execution_columns(6)
    assert df.shape[0] == small_execution.t.size
    np.testing.assert_array_equal(df["path_error_mm"], small_execution.path_error_mm)
    assert set(df["saturated_1"].unique()) <= {0, 1}
