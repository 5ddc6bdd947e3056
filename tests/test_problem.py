"""The discrete problem: coefficients against pinocchio, the u-interval, the MVC, discretisation."""

import numpy as np
import pinocchio as pin
import pytest

from totp_bench.problem import discretize
from totp_bench.problem.problem import build_problem


def test_coefficients_equal_rnea_plus_friction(robot, problems):
    pr = problems["speed-dependent"]
    rng = np.random.default_rng(1)
    data = robot.model.createData()
    for k in rng.choice(pr.N, 40, replace=False):
        sd, sdd = rng.uniform(0.1, 3.0), rng.uniform(-200, 200)
        tau = pr.torque_at(k, sd, sdd)
        q, qp, qpp = pr.q[k], pr.qp[k], pr.qpp[k]
        ref = pin.rnea(robot.model, data, q, qp * sd, qp * sdd + qpp * sd * sd)
        ref = ref + robot.viscous * qp * sd + robot.coulomb * np.sign(qp)
        np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_friction_switch(robot, reference_problem):
    none = reference_problem.variant(friction="none")
    coul = reference_problem.variant(friction="coulomb")
    assert np.all(none.f == 0) and np.all(coul.f == 0) and np.any(reference_problem.f != 0)
    sgn = np.sign(reference_problem.qp)
    # at a velocity reversal (q'_j = 0 at a grid point) the sign of the segment ahead: sgn(q''_j)
    still = reference_problem.qp == 0
    sgn[still] = np.where(np.abs(reference_problem.qpp[still]) > 1e-9, np.sign(reference_problem.qpp[still]), 0.0)
    np.testing.assert_allclose(coul.g - none.g, robot.coulomb * sgn)
    rev = np.searchsorted(reference_problem.s, reference_problem.disc.info["velocity_reversals"])
    assert rev.size == 6 and np.all(np.any(still[rev], axis=1))
    # the segment arriving there moved the other way: g_left carries the opposite sign
    d = (coul.g_left - coul.g)[rev]
    assert np.all(np.abs(d[still[rev]] - (-2 * robot.coulomb[None, :] * sgn[rev])[still[rev]]) < 1e-12)


def _brute_force_interval(pr, k, sd, grid):
    """u values of a fine grid that satisfy every torque and speed limit at (k, sd)."""
    taus = pr.m[k][None, :] * grid[:, None] + (pr.c[k] * sd * sd + pr.f[k] * sd + pr.g[k])[None, :]
    lim = pr.torque_limit_at(k, sd)
    speed_ok = np.all(np.abs(pr.qp[k]) * sd <= pr.vmax * (1 + 1e-9))
    ok = np.all(np.abs(taus) <= lim[None, :], axis=1) & speed_ok
    return grid[ok]


@pytest.mark.parametrize("mode", ["constant", "speed-dependent", "continuous"])
def test_accel_bounds_agree_with_brute_force(problems, mode):
    pr = problems[mode]
    rng = np.random.default_rng(7)
    grid = np.linspace(-2000, 2000, 400001)
    step = grid[1] - grid[0]
    checked_empty = checked_full = 0
    for k in rng.choice(pr.N, 25, replace=False):
        for sd in rng.uniform(0, 1.2 * pr.sd_velocity_limit[k], 4):
            lo, hi = pr.accel_bounds(k, sd)
            ok = _brute_force_interval(pr, k, sd, grid)
            if lo > hi:
                assert ok.size == 0 or ok.max() - ok.min() < 2 * step
                checked_empty += 1
            else:
                assert ok.size > 0
                assert abs(ok.min() - lo) <= step and abs(ok.max() - hi) <= step
                checked_full += 1
    assert checked_full > 20 and checked_empty > 5


def test_mvc_is_the_feasibility_boundary(problems):
    pr = problems["speed-dependent"]
    mvc = pr.mvc
    assert np.all(mvc > 0) and np.all(mvc <= pr.sd_velocity_limit + 1e-12)
    for k in range(0, pr.N, 37):
        lo, hi = pr.accel_bounds(k, mvc[k] * (1 - 1e-9))
        assert lo <= hi
        if mvc[k] < pr.sd_velocity_limit[k] * (1 - 1e-9):
            lo, hi = pr.accel_bounds(k, mvc[k] * (1 + 1e-6))
            assert lo > hi


def test_canonical_rows_match_accel_bounds(problems):
    """u is admissible by the rows exactly when it is inside accel_bounds (methods.md sec. 0)."""
    pr = problems["speed-dependent"]
    A, B, G, D, labels = pr.constraints.point_rows()
    rng = np.random.default_rng(3)
    for k in rng.choice(pr.N, 20, replace=False):
        sd = rng.uniform(0.2, 0.95) * pr.mvc[k]
        lo, hi = pr.accel_bounds(k, sd)
        for u, inside in ((lo + 1e-6 * (hi - lo), True), (hi - 1e-6 * (hi - lo), True),
                          (hi + 1e-3 * (hi - lo), False), (lo - 1e-3 * (hi - lo), False)):
            val = A[k] * u + B[k] * sd * sd + G[k] * sd + D[k]
            assert (val.max() <= 1e-12) == inside


def test_selective_discretisation_targets_the_paper_count(stadium):
    d = discretize.selective(stadium, target_points=527)
    assert d.points == 527
    assert np.all(np.isin(stadium.breakpoints, d.s))          # junctions are grid points
    assert len(d.info["velocity_reversals"]) == 6 and np.all(np.isin(d.info["velocity_reversals"], d.s))
    assert d.s[0] == 0 and d.s[-1] == 1 and np.all(np.diff(d.s) > 0)
    # inside each smooth piece adjacent points respect the scaled thresholds
    piece = np.searchsorted(stadium.pieces(), d.s, side="right") - 1
    same = piece[1:] == piece[:-1]
    dqp = np.abs(np.diff(d.qp, axis=0)).max(axis=1)[same]
    dqpp = np.abs(np.diff(d.qpp, axis=0)).max(axis=1)[same]
    assert dqp.max() <= d.epsilon * (1 + 1e-12) and dqpp.max() <= d.sigma * (1 + 1e-12)
    # finer spacing where the path bends (arcs) than on the straight sides
    ds = np.diff(d.s)
    assert ds[piece[:-1] == 1].mean() < ds[piece[:-1] == 0].mean()


def test_selective_raw_thresholds_are_finer_than_527(stadium):
    d = discretize.selective(stadium)
    assert d.points > 527 and d.epsilon == 0.01 and d.sigma == 0.1


def test_uniform(robot, stadium):
    d = discretize.uniform(stadium, 100)
    pr = build_problem(robot, stadium, d, torque="constant", friction="none")
    assert pr.N == 100
    # uniform but for the points moved onto the path's junctions (q'' jumps there) and velocity
    # reversals (a joint turns: Coulomb friction jumps there)
    assert set(stadium.breakpoints) <= set(pr.s)
    rev = d.info["velocity_reversals"]
    assert len(rev) == 6 and set(rev) <= set(pr.s)
    moved = ~np.isclose(pr.s, np.linspace(0, 1, 100), rtol=0, atol=1e-12)
    assert moved.sum() == len(stadium.breakpoints) + len(rev)
    assert np.all(np.abs(pr.s - np.linspace(0, 1, 100)) <= 0.5 / 99 + 1e-12)
