"""The rows of trajectory.csv are torques the robot has (issue 19, item 6): every row's tau is the
inverse dynamics of its own q, qd, qdd with the friction of the segment ahead, the one whose
acceleration (sdd, qdd) the row carries, also at the 6 velocity reversals of the reference path."""

import numpy as np
import pandas as pd
import pinocchio as pin

from totp_bench.evaluation.run import run
from totp_bench.reports.run_files import write_run
from totp_bench.solvers import make_solver

DEADBAND = 1e-12   # |q_{k+1} - q_k| below this: the joint does not move on the segment (the wrist, joint 4)


def motion(dq):
    """The sign of a joint's displacement over a segment, 0 where it does not move."""
    return np.where(np.abs(dq) > DEADBAND, np.sign(dq), 0.0)


def independent_tau(robot, q, qd, qdd, friction=True):
    """pinocchio rnea of the rigid bodies alone (armature 0) + armature qdd + viscous qd + Coulomb
    with the sign of the motion ahead, sgn(q_{k+1} - q_k) from the file's own q (the last row, at
    rest: the motion arriving)."""
    model = pin.Model(robot.model)
    armature = np.array(model.armature)
    model.armature = np.zeros(model.nv)
    data = model.createData()
    rigid = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(len(q))])
    ahead = motion(np.diff(q, axis=0))
    ahead = np.vstack([ahead, ahead[-1:]])
    coulomb = robot.coulomb * ahead if friction else 0.0
    return rigid + armature * qdd + robot.viscous * qd + coulomb


def test_every_row_of_trajectory_csv_has_the_torque_of_its_segment_ahead(reference_problem, tmp_path):
    p = reference_problem
    reversals = p.disc.info["velocity_reversals"]
    assert len(reversals) == 6
    result = run(p, make_solver("reachability"), check=False)
    assert result.solution.ok
    write_run(tmp_path, result)
    df = pd.read_csv(tmp_path / "trajectory.csv", comment="#")
    cols = lambda name: df[[f"{name}_{j}" for j in range(1, 7)]].to_numpy()  # noqa: E731
    q, qd, qdd, tau = cols("q"), cols("qd"), cols("qdd"), cols("tau")
    ref = independent_tau(p.robot, q, qd, qdd)
    peak = np.abs(ref).max(axis=0)
    err = np.abs(tau - ref) / peak
    assert err.max() <= 1e-9, (np.unravel_index(err.argmax(), err.shape), err.max())
    # the test sees the reversal rows: there a joint stands still (qd = 0) with the motion ahead
    # turning, and the friction sign of the segment behind (or none) is off by percents of the peak
    rows = np.searchsorted(df.s.to_numpy(), reversals)
    np.testing.assert_allclose(df.s.to_numpy()[rows], reversals, atol=1e-12)
    still = np.abs(qd[rows]) <= 1e-9
    assert still.any(axis=1).all()
    behind, ahead = motion(q[rows] - q[rows - 1]), motion(q[rows + 1] - q[rows])
    turning = still & (ahead != 0)
    assert np.all(behind[turning] == -ahead[turning]) and turning.any(axis=1).all()
    with_behind = ref[rows] + p.robot.coulomb * np.where(turning, behind - ahead, 0.0)
    assert (np.abs(tau[rows] - with_behind) / peak).max(axis=1).min() > 0.01
