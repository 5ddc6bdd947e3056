"""Executability (issue 13): path junctions in every discretisation, the interpolation scheme, the
checker at the controller rate (segment ends, per-segment violations, the worst sample), certified
refinement, and the files and verdict of `run` and `check`."""

import numpy as np
import pandas as pd
import pytest

from conftest import ONE_JOINT
from totp_bench.cli import main
from totp_bench.evaluation.checker import check_profile, check_solution
from totp_bench.evaluation.run import run
from totp_bench.problem import discretize
from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver

TOL = 0.5   # certification tolerance [% of the limit]


def T(sol):
    return execution_time(sol.s, sol.sd)


@pytest.fixture(scope="module")
def n150(robot, stadium):
    p = build(Scenario(discretisation="uniform", points=150), robot=robot, path=stadium)
    return {"collocation": p, "interpolation": p.variant(scheme="interpolation")}


# --- junctions ------------------------------------------------------------------------------
def test_junctions_are_points_of_every_discretisation_with_both_one_sided_qpp(stadium, reference_problem, n150):
    b = stadium.breakpoints
    assert b.size == 3
    for p in (reference_problem, n150["collocation"]):
        idx = np.searchsorted(p.s, b)
        np.testing.assert_array_equal(p.s[idx], b)
        jump = np.abs(p.qpp_left - p.qpp).max(axis=1)
        assert np.all(jump[idx] > 0.1)                      # q'' jumps there (line to arc)
        others = np.setdiff1d(np.arange(p.N), idx)
        assert np.all(jump[others] == 0) and np.all(p.c_left[others] == p.c[others])
        # the left value is the limit from the piece behind
        _, _, qpp_behind = stadium.evaluate(b - 1e-7)
        np.testing.assert_allclose(p.qpp_left[idx], qpp_behind, atol=1e-4)


def test_refined_points_come_from_the_exact_path(stadium, n150):
    p = n150["collocation"]
    new = 0.5 * (p.s[:5] + p.s[1:6])
    d = discretize.refined(stadium, p.disc, new)
    assert d.points == p.N + 5 and np.all(np.diff(d.s) > 0)
    q, qp, qpp = stadium.evaluate(new)
    i = np.searchsorted(d.s, new)
    np.testing.assert_allclose(d.q[i], q, atol=1e-9)
    np.testing.assert_allclose(d.qpp[i], qpp, atol=1e-6)
    j = np.searchsorted(d.s, p.s)
    np.testing.assert_array_equal(d.q[j], p.disc.q)      # the old points keep their values


# --- the interpolation scheme ------------------------------------------------------------------
def test_interpolation_changes_nothing_on_the_one_joint_robot():
    """Constant inertia, no friction, flat torque: the far end has the same limits, T is the closed
    form 2 sqrt(L I / tau) in both schemes."""
    p = build(Scenario(robot=str(ONE_JOINT), torque="constant", friction="none", discretisation="uniform",
                       points=500))
    exact = 2.0 * np.sqrt(2.0 * 0.5 / 10.0)
    for name, same in (("reachability", 1e-12), ("ni-like", 1e-12), ("toppra", 1e-9), ("casadi", 1e-7)):
        col = make_solver(name).solve(p)
        itp = make_solver(name).solve(p.variant(scheme="interpolation"))
        assert col.ok and itp.ok, (name, col.reason, itp.reason)
        assert abs(T(itp) / exact - 1) < 1e-6, name
        assert abs(T(itp) / T(col) - 1) < same, name     # the solver's own tolerance (IPOPT: 1e-9)


def test_exact_solvers_agree_under_interpolation_on_the_reference_convex_case(convex):
    p = convex.variant(scheme="interpolation")
    Ts = {}
    for name in ("reachability", "ni-like", "toppra", "socp"):
        sol = make_solver(name).solve(p)
        assert sol.ok and sol.exact, (name, sol.reason)
        Ts[name] = T(sol)
    assert max(Ts.values()) / min(Ts.values()) - 1 < 1e-4, Ts
    assert min(Ts.values()) > T(make_solver("reachability").solve(convex))   # more rows: slower


def test_interpolation_cuts_the_violation_between_points(reference_problem):
    col = make_solver("reachability").solve(reference_problem)
    p = reference_problem.variant(scheme="interpolation")
    itp = make_solver("reachability").solve(p)
    r_col, r_itp = check_solution(reference_problem, col), check_solution(p, itp)
    assert r_col.max_any_pct > 40           # collocation, accelerating from rest on long segments
    assert r_itp.max_any_pct < 0.05         # interpolation: O(Delta^2)
    assert r_itp.max_grid_violation_pct < 1e-6 and r_itp.scheme == "interpolation"
    assert 0 < T(itp) / T(col) - 1 < 0.01


@pytest.mark.parametrize("name,levels", [("grid-dp", 300), ("nigm", 300), ("iavrl-plus", 300)])
def test_grid_solvers_hold_both_ends_under_interpolation(n150, name, levels):
    p = n150["interpolation"]
    sol = make_solver(name, {"levels": levels}).solve(p)
    assert sol.ok, sol.reason
    rep = check_solution(p, sol)
    assert rep.max_grid_violation_pct < 1e-6
    # every step of the profile lies in the segment interval (both ends)
    u = np.diff(sol.sd**2) / (2 * np.diff(p.s))
    for k in range(p.N - 1):
        lo, hi = p.segment_bounds(k, sol.sd[k])
        assert lo - 1e-6 * (1 + abs(lo)) <= u[k] <= hi + 1e-6 * (1 + abs(hi)), k


# --- the checker ----------------------------------------------------------------------------------
def test_a_violating_profile_is_caught_at_its_segment_and_joint(reference_problem):
    p = reference_problem.variant(scheme="interpolation")
    sol = make_solver("reachability").solve(p)
    base = check_solution(p, sol)
    k = 300
    sd = sol.sd.copy()
    sd[k] *= 1.03                       # one point 3 % too fast: the segments on both sides break
    rep = check_profile(p.robot, p.path, p.s, sd, p.torque, p.friction, scheme="interpolation")
    assert rep.worst["segment"] in (k - 1, k)
    assert rep.max_any_pct > 1.0 and rep.max_grid_violation_pct > 1.0
    per_joint = np.maximum.reduce([rep.grid_torque_pct, rep.between_torque_pct, rep.grid_speed_pct,
                                   rep.between_speed_pct])
    assert rep.worst["joint"] == int(np.argmax(per_joint)) + 1
    away = np.r_[0:k - 2, k + 2:p.N - 1]
    # elsewhere only the sample times move (T changed): no violation beyond the unperturbed profile's
    assert rep.segment_pct[away].max() <= base.segment_pct.max() * 1.5 + 1e-6 < 0.1
    v = rep.verdict()
    assert v.startswith("limits at 1 kHz: torque ") and "; executable: no (tolerance 0.5 %; use --certify 0.5)" in v
    assert f"segment {rep.worst['segment']})" in v and f"joint {rep.worst['joint']} {rep.worst['what']}" in v


# --- certified refinement ---------------------------------------------------------------------------
@pytest.mark.parametrize("name,overrides,scheme", [
    ("reachability", {}, "collocation"),
    ("socp", {}, "collocation"),
    ("iavrl-plus", {"levels": 300}, "interpolation"),
])
def test_certification_drives_the_check_below_the_tolerance(n150, name, overrides, scheme):
    p = n150[scheme]
    first = check_solution(p, make_solver(name, overrides).solve(p))
    res = run(p, make_solver(name, overrides), certify=TOL, max_rounds=10)
    cert = res.certification
    assert cert.certified and res.solution.status in ("optimal", "feasible"), res.solution.reason
    again = check_solution(res.problem, res.solution)                       # independently, once more
    assert again.max_any_pct <= TOL and res.check.max_any_pct <= TOL
    row = res.row
    assert row["certified"] is True and row["certify_rounds"] == cert.n_rounds and row["scheme"] == scheme
    assert row["final_points"] == res.problem.N and row["initial_points"] == 150
    if first.max_any_pct > TOL:
        assert cert.n_rounds > 1 and res.problem.N > 150
        assert row["execution_time"] >= row["execution_time_uncertified"] * (1 - 1e-6)
    assert set(p.path.breakpoints) <= set(res.problem.s)


def test_an_impossible_tolerance_or_too_few_rounds_is_a_status_not_an_exception(n150):
    p = n150["collocation"]
    for tol, rounds in ((1e-9, 2), (TOL, 1)):
        res = run(p, make_solver("reachability"), certify=tol, max_rounds=rounds)
        assert res.solution.status == "uncertified" and res.row["certified"] is False
        assert "not certified" in res.solution.reason and f"{rounds} round" in res.solution.reason
        assert res.certification.n_rounds == rounds and np.isfinite(res.row["execution_time"])


def test_a_failing_solve_inside_certification_is_reported(n150):
    res = run(n150["collocation"], bad_casadi(), certify=TOL)
    assert res.solution.status == "failed" and not res.certification.certified
    assert "round 1" in res.certification.reason


# --- run, compare and check from the command line ---------------------------------------------------
def test_run_writes_the_controller_file_and_check_reads_both(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--solver", "reachability", "--points", "60", "--scheme", "interpolation",
               "--certify", "0.5", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "; executable: yes (tolerance 0.5 %)" in text and "certified within 0.5 %" in text
    summary = pd.read_csv(out / "summary.csv")
    for col in ("scheme", "certified", "certify_tolerance_pct", "certify_rounds", "final_points",
                "execution_time_uncertified"):
        assert col in summary.columns
    ctrl = pd.read_csv(out / "trajectory_1000hz.csv", comment="#")
    grid = pd.read_csv(out / "trajectory.csv", comment="#")
    assert len(grid) == summary.final_points[0]
    assert np.allclose(np.diff(ctrl.t)[:-1], 1e-3) and ctrl.t.iloc[-1] == pytest.approx(summary.execution_time[0])
    assert {"q_1", "qd_6", "qdd_3", "tau_2", "tau_max_6"} <= set(ctrl.columns)
    lim_ok = (ctrl.filter(like="tau_").abs().to_numpy()[:, :6] <= ctrl.filter(like="tau_max").to_numpy() * 1.005)
    assert lim_ok.all()
    rc = main(["check", str(out / "trajectory_1000hz.csv"), "--tolerance", "0.5"])
    text = capsys.readouterr().out
    assert rc == 0 and "controller samples at 1000 Hz" in text
    rc = main(["check", str(out / "trajectory.csv"), "--scheme", "interpolation"])
    assert rc == 0 and "scheme interpolation" in capsys.readouterr().out


def _verdict_line(text):
    """The one line of run's output with a violation figure (issue 19, item 7)."""
    lines = [l for l in text.splitlines() if " % over" in l or "violation" in l]
    assert len(lines) == 1, lines
    return lines[0].strip()


def test_run_prints_one_verdict_naming_torque_and_speed(tmp_path, capsys):
    rc = main(["run", "--solver", "ni-like", "--points", "60", "--out", str(tmp_path)])
    text = capsys.readouterr().out
    assert rc == 0
    line = _verdict_line(text)
    summary = pd.read_csv(tmp_path / "summary.csv")
    torque = summary.max_violation_pct[0]
    assert line.startswith(f"limits at 1 kHz: torque {torque:.3g} % over, speed ")
    assert "(worst: joint " in line and line.endswith("executable: no (tolerance 0.5 %; use --certify 0.5)")
    assert not summary.executable[0]          # the same verdict in the file
    rc = main(["run", "--solver", "ni-like", "--points", "250", "--scheme", "interpolation", "--out", str(tmp_path),
               "--overwrite"])
    line = _verdict_line(capsys.readouterr().out)
    assert rc == 0 and line.endswith("; executable: yes (tolerance 0.5 %)")
    assert pd.read_csv(tmp_path / "summary.csv").executable[0]


def test_the_verdict_names_the_speed_apart_from_the_torque(reference_problem):
    """Interpolation on the reference: the speed limit is the worst (0.011 %), the torque below it."""
    p = reference_problem.variant(scheme="interpolation")
    rep = check_solution(p, make_solver("reachability").solve(p))
    assert rep.worst["what"] == "speed" and 0 < rep.max_violation_pct < rep.max_speed_pct == rep.max_any_pct
    v = rep.verdict(0.5)
    assert v.startswith(f"limits at 1 kHz: torque {rep.max_violation_pct:.3g} % over, "
                        f"speed {rep.max_speed_pct:.3g} % over")
    assert v.endswith("; executable: yes (tolerance 0.5 %)")
    assert rep.verdict(1e-4).endswith("; executable: no (tolerance 0.0001 %)")


def test_a_controller_file_at_another_rate_reads_back_as_samples(tmp_path, capsys):
    out = tmp_path / "r300"
    assert main(["run", "--solver", "reachability", "--points", "60", "--scheme", "interpolation", "--rate", "300",
                 "--certify", "0.5",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["check", str(out / "trajectory_300hz.csv"), "--tolerance", "0.5"]) == 0
    assert "controller samples at 300 Hz" in capsys.readouterr().out


def test_bad_executability_flags_are_clean_errors(tmp_path, capsys):
    for flags in (["--scheme", "bogus"], ["--certify", "-1"], ["--certify", "nan"], ["--rate", "0"],
                  ["--max-rounds", "0"], ["--certify", "0.5", "--no-check"]):
        rc = main(["run", "--solver", "ni-like", "--points", "20", "--out", str(tmp_path)] + flags)
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and "error" in err, flags


def test_compare_sweeps_both_schemes_with_certification(tmp_path):
    out = tmp_path / "cmp"
    rc = main(["compare", "--solvers", "reachability,ni-like", "--points", "40", "--scheme",
               "collocation,interpolation", "--certify", "0.5", "--quiet", "--out", str(out), "--figure-format", "SVG",
               "--torque-solvers", "ni-like"])
    assert rc == 0
    figures = sorted(f.name for f in (out / "figures").iterdir() if f.suffix in (".png", ".svg"))
    assert figures and all(f.endswith(".svg") for f in figures), figures
    assert [f for f in figures if f.startswith("torques")] and not [f for f in figures if "reachability" in f and
                                                                     f.startswith("torques")], figures
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 4 and set(df.scheme) == {"collocation", "interpolation"}
    assert df.certified.all() and (df.certify_tolerance_pct == 0.5).all()
    report = (out / "report.md").read_text()
    assert "interpolation" in report and "certified" in report and "certify 0.5 %" in report


@pytest.mark.parametrize("scheme", ["collocation", "interpolation"])
def test_casadi_starts_from_a_profile_on_other_points(n150, scheme):
    """Certified refinement hands casadi the previous round's profile (fewer points)."""
    p = n150[scheme]
    cold = make_solver("casadi").solve(p)
    coarse = make_solver("reachability").solve(p)
    keep = np.r_[0:p.N:2, p.N - 1]
    warm = make_solver("casadi").solve(p, warm=(coarse.s[keep], coarse.sd[keep]))
    assert warm.status == "optimal" and warm.extras["warm_start"].startswith("given profile")
    assert abs(T(warm) / T(cold) - 1) < 1e-6


def test_a_later_failing_round_keeps_the_last_checked_profile(n150):
    """Round 2 fails: the run ends uncertified with round 1's profile and the loop's whole time."""
    from totp_bench.solvers.reachability import Reachability
    import time as _time

    class FailsOnRefinedPoints(Reachability):
        def solve(self, problem):
            _time.sleep(0.05)
            if problem.N > 150:
                return bad_casadi().solve(problem)   # a failed Solution
            return super().solve(problem)

    res = run(n150["collocation"], FailsOnRefinedPoints(), certify=TOL)
    assert res.certification.n_rounds == 2 and not res.certification.certified
    assert res.solution.status == "uncertified" and res.problem.N == 150
    assert "round 2" in res.solution.reason and res.row["final_points"] == 150
    assert res.row["computation_time"] >= 0.1 and np.isfinite(res.row["execution_time"])


def bad_casadi():
    """A casadi whose solve fails (settings built in Python skip make_settings' check)."""
    from totp_bench.solvers import solver_class
    cls = solver_class("casadi")
    return cls(cls.Settings(warm_start="bogus"))
