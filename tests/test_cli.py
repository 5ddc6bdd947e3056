"""The CLI end to end, and every bad input with its clear message, a non-zero exit, no traceback."""

import subprocess
import sys

import pandas as pd
import pytest

from totp_bench.cli import main
from totp_bench.evaluation.run import SUMMARY_COLUMNS
from conftest import DATA, edited_robot


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "totp_bench.cli", *args], capture_output=True, text=True, timeout=600)


def test_run_writes_the_result_files(tmp_path):
    out = tmp_path / "ni"
    assert main(["run", "--solver", "ni-like", "--out", str(out)]) == 0
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns) == SUMMARY_COLUMNS and len(summary) == 1
    row = summary.iloc[0]
    assert row.solver == "ni-like" and row.points == 527 and row.status == "feasible"
    assert row.execution_time == pytest.approx(0.42239, rel=1e-4)
    traj = pd.read_csv(out / "trajectory.csv", comment="#")     # after its '#' header
    assert len(traj) == 527 and list(traj.columns[:4]) == ["t", "s", "sd", "sdd"]
    assert traj.t.iloc[-1] == pytest.approx(row.execution_time)
    assert {"tau_6", "tau_max_6", "qdd_1"} <= set(traj.columns)
    assert (out / "summary.md").read_text().startswith("# totp-bench run: ni-like")
    assert (out / "run.json").exists()


def test_run_uniform_constant(tmp_path):
    assert main(["run", "--solver", "nigm", "--points", "200", "--levels", "500", "--torque", "constant",
                 "--friction", "coulomb", "--out", str(tmp_path)]) == 0
    row = pd.read_csv(tmp_path / "summary.csv").iloc[0]
    assert row.points == 200 and row.grid_m == 500 and row.discretisation == "uniform"


def test_solvers_lists_the_registry(capsys):
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    assert "ni-like" in out and "nigm" in out


def _bad_robot(tmp_path, edit):
    return edited_robot(tmp_path, toml=edit, folder="bad_robot")


BAD_INPUTS = {
    "missing robot": (lambda tmp: ["--robot", "no_such_robot"], "robot 'no_such_robot' not found"),
    "malformed drive file": (lambda tmp: ["--robot", str(_bad_robot(tmp, lambda t: t.replace("[robot]", "[robot")))],
                             "not valid TOML"),
    "missing field": (lambda tmp: ["--robot", str(_bad_robot(tmp, lambda t: t.replace("gear_ratio = 100\n", "", 1)))],
                      "joint 'joint_3': missing field 'gear_ratio'"),
    "non-increasing curve": (lambda tmp: ["--robot", str(_bad_robot(tmp, lambda t: t.replace("[4500, 2.23]", "[7000, 2.23]")))],
                             "speeds must be strictly increasing"),
    "negative torque": (lambda tmp: ["--robot", str(_bad_robot(tmp, lambda t: t.replace("[6000, 0.30]", "[6000, -0.30]")))],
                        "torques must be positive"),
    "unreachable path": (lambda tmp: ["--path", str(DATA / "unreachable_stadium.toml")], "s = "),
    "unknown solver": (lambda tmp: ["--solver", "no-such-solver"], "registered solvers:"),
    "bad setting": (lambda tmp: ["--set", "levels=abc", "--solver", "nigm"], "--set levels"),
    "fractional integer setting": (lambda tmp: ["--set", "levels=500.7", "--solver", "nigm"], "--set levels"),
    "zero points": (lambda tmp: ["--points", "0"], "N must lie in [3,"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_a_clear_error(tmp_path, case, capsys):
    make_args, expected = BAD_INPUTS[case]
    args = make_args(tmp_path)
    if "--solver" not in args:
        args = ["--solver", "ni-like", *args]
    assert main(["run", *args, "--out", str(tmp_path / "out")]) == 2       # in process: fast
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("totp-bench: error:") and err.count("\n") == 1
    if expected:
        assert expected in err
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_the_console_script_reports_bad_input_without_a_traceback(tmp_path):
    """One true subprocess run of the installed entry point: exit 2, one line, no traceback."""
    proc = run_cli("run", "--solver", "ni-like", "--robot", str(_bad_robot(tmp_path, lambda t: t.replace("max_speed_rpm = 6000\n", "", 1))))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "robot.toml" in proc.stderr and "max_speed_rpm" in proc.stderr and "sgm7j_200w" in proc.stderr


def test_other_commands_reject_bad_input_cleanly(tmp_path, capsys):
    for args, expected in ((["check", str(tmp_path)], "a folder, not a trajectory file"),
                           (["compare", "--solvers", "nigm", "--torque", "bogus"], "--torque 'bogus'"),
                           (["compare", "--solvers", "nigm", "--set", "levels=x"], "--set levels"),
                           (["plot", str(tmp_path)], "no results.csv")):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert "Traceback" not in err and expected in err, (args, err)
