"""The closed-loop execution from the command line (docs/execution.md, "From the command line"):
`totp-bench execute`, `run --execute`, `compare --execute`, --plants, --headroom, --model-set, and
their bad input (one line, exit 2, nothing written). Small problems: 50 uniform points."""

import json

import numpy as np
import pandas as pd
import pytest

from totp_bench.cli import main
from totp_bench.evaluation.run import EXECUTION_COLUMNS, SUMMARY_COLUMNS

SMALL = ["--points", "50"]
PLANTS = ["nominal", "payload -20 %", "payload +20 %", "friction -30 %", "friction +30 %"]   # gsk_rb03a1's plants.toml
EXECUTION_FILES = {"execution.csv", "execution.json", "execution.png", "execution_path.png"}


def _json(path):
    return json.loads(path.read_text())


def _metrics(doc):
    """Each plant's metrics of an execution.json, without the wall time."""
    return {p["name"]: {k: v for k, v in p["metrics"].items() if k != "simulation_wall_time"} for p in doc["plants"]}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """run --execute on the nominal plant (reachability, 50 points, 1 kHz)."""
    out = tmp_path_factory.mktemp("run") / "reach"
    assert main(["run", "--solver", "reachability", *SMALL, "--execute", "--out", str(out)]) == 0
    return out


def test_run_execute_writes_the_execution_files_and_the_summary_columns(run_dir):
    names = {p.name for p in run_dir.iterdir()}
    assert EXECUTION_FILES <= names, names
    doc = _json(run_dir / "execution.json")
    (nominal,) = doc["plants"]
    m = nominal["metrics"]
    assert nominal["name"] == "nominal" and nominal["ok"] and doc["worst"]["plant"] == "nominal"
    assert 0 < m["path_error_max_mm"] < 50 and 0 <= m["saturated_share"] <= 1 and m["rate_hz"] == 1000
    summary = pd.read_csv(run_dir / "summary.csv", keep_default_na=False)
    assert list(summary.columns) == SUMMARY_COLUMNS and set(EXECUTION_COLUMNS) <= set(summary.columns)
    row = summary.iloc[0]
    assert row.exec_plant == "nominal" and row.exec_plants == "nominal" and row.exec_reason == ""
    assert row.exec_path_error_max_mm == pytest.approx(m["path_error_max_mm"], rel=1e-9)
    assert row.exec_path_error_nominal_mm == row.exec_path_error_max_mm
    assert row.exec_saturated_share == pytest.approx(m["saturated_share"], rel=1e-9)
    assert row.exec_mode == "pd" and row.exec_setpoints == "hold" and row.exec_rate_hz == 1000
    series = pd.read_csv(run_dir / "execution.csv", comment="#")
    assert series.path_error_mm.max() == pytest.approx(m["path_error_max_mm"], rel=1e-8)
    assert {"t", "q_6", "tau_applied_1", "saturated_6"} <= set(series.columns)
    assert _json(run_dir / "run.json")["summary"]["exec_plant"] == "nominal"


def test_execute_of_the_run_folder_gives_the_runs_own_metrics(run_dir, tmp_path, capsys):
    out = tmp_path / "again"
    assert main(["execute", str(run_dir), "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.strip().startswith("nominal") and "path error max" in ln for ln in lines), lines
    assert EXECUTION_FILES <= {p.name for p in out.iterdir()}
    assert _metrics(_json(out / "execution.json")) == _metrics(_json(run_dir / "execution.json"))   # bit for bit


def test_execute_of_a_trajectory_file_on_the_robots_plants(run_dir, tmp_path, capsys):
    out = tmp_path / "plants"
    assert main(["execute", str(run_dir / "trajectory_1000hz.csv"), "--plants", "robot", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    doc = _json(out / "execution.json")
    assert [p["name"] for p in doc["plants"]] == PLANTS and all(p["ok"] for p in doc["plants"])
    errors = {p["name"]: p["metrics"]["path_error_max_mm"] for p in doc["plants"]}
    worst = max(errors, key=errors.get)
    assert doc["worst"] == {"plant": worst, "path_error_max_mm": errors[worst]}
    assert doc["summary"]["exec_plant"] == worst and doc["summary"]["exec_path_error_max_mm"] == max(errors.values())
    assert doc["summary"]["exec_path_error_nominal_mm"] == errors["nominal"]
    assert errors["payload +20 %"] != errors["nominal"]             # the plants differ from the model
    for name in PLANTS:                                                # one line per plant, one file per plant
        assert sum(ln.strip().startswith(name + " ") for ln in printed.splitlines()) == 1, (name, printed)
    files = sorted(p.name for p in out.glob("execution*.csv"))
    assert files == ["execution.csv", "execution_friction_minus30_pct.csv", "execution_friction_plus30_pct.csv",
                     "execution_payload_minus20_pct.csv", "execution_payload_plus20_pct.csv"]
    assert _metrics(doc)["nominal"] == _metrics(_json(run_dir / "execution.json"))["nominal"]
    assert f"worst plant         {worst}" in printed


def test_execute_at_another_rate_rebuilds_from_trajectory_csv(run_dir, tmp_path):
    out = tmp_path / "2k"
    assert main(["execute", str(run_dir), "--rate", "2000", "--out", str(out)]) == 0
    doc = _json(out / "execution.json")
    assert doc["reference"]["rate_hz"] == 2000 and "rebuilt from trajectory.csv" in doc["source"]["reference"]
    assert _metrics(doc)["nominal"]["path_error_max_mm"] < _metrics(_json(run_dir / "execution.json"))["nominal"][
        "path_error_max_mm"]                                            # first order in the rate (docs/execution.md)


def test_a_run_without_execute_removes_an_earlier_runs_execution_files(tmp_path):
    out = tmp_path / "r"
    assert main(["run", "--solver", "ni-like", "--points", "40", "--execute", "--plants", "robot", "--out",
                 str(out)]) == 0
    assert len(list(out.glob("execution_*.csv"))) == 4
    assert main(["run", "--solver", "ni-like", "--points", "40", "--out", str(out), "--overwrite"]) == 0
    assert not list(out.glob("execution*")), sorted(p.name for p in out.iterdir())
    row = pd.read_csv(out / "summary.csv", keep_default_na=False).iloc[0]
    assert all(row[c] == "" for c in EXECUTION_COLUMNS)


def test_compare_execute_rows_carry_the_execution_columns(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "--solvers", "reachability,ni-like", *SMALL, "--execute", "--plants", "robot",
                 "--quiet", "--out", str(out)]) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert len(df) == 2 and set(EXECUTION_COLUMNS) <= set(df.columns)
    for _, row in df.iterrows():
        assert row.exec_plant in PLANTS and row.exec_reason == "" and row.exec_plants == "nominal + 4 of plants.toml"
        assert row.exec_path_error_max_mm >= row.exec_path_error_nominal_mm > 0
    report = (out / "report.md").read_text()
    assert "exec path error max [mm]" in report and "exec worst plant" in report
    assert json.loads(df.job[0])["execute"] == [["plants", "robot"]]


def test_a_failed_execution_is_a_reason_in_its_row_and_the_sweep_goes_on(tmp_path):
    out = tmp_path / "cmp"
    # 1 sub-step at 1 kHz is too long for the friction's slope at rest: every execution is refused
    assert main(["compare", "--solvers", "reachability,ni-like", "--points", "40", "--execute", "--substeps", "1",
                 "--quiet", "--out", str(out)]) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert len(df) == 2 and set(df.status) <= {"optimal", "feasible"}   # the solves are kept
    for _, row in df.iterrows():
        assert row.exec_path_error_max_mm == "" and "use at least 4 substeps" in row.exec_reason
        assert row.exec_reason.startswith("nominal: ")
    assert "use at least 4 substeps" in (out / "report.md").read_text()


def test_a_failed_solve_has_no_execution_and_says_so(small_problem):
    from totp_bench.evaluation.run import RunResult, summary_row
    from totp_bench.experiments.jobs import Job, execution_columns
    from totp_bench.solvers import make_solver
    from totp_bench.solvers.base import Solution
    solver = make_solver("ni-like")
    sol = Solution("ni-like", small_problem.s.copy(), np.full(small_problem.N, np.nan), "failed", reason="infeasible")
    res = RunResult(sol, small_problem, None, {}, summary_row(small_problem, solver, sol, None))
    cols = execution_columns(Job("ni-like", execute=(("plants", None),)), res)
    assert set(cols) == set(EXECUTION_COLUMNS) and cols["exec_path_error_max_mm"] == ""
    assert cols["exec_reason"] == "not run: no trajectory (status failed)"


def test_headroom_plans_slower_and_is_recorded(tmp_path):
    plain, room = tmp_path / "plain", tmp_path / "room"
    assert main(["run", "--solver", "reachability", *SMALL, "--out", str(plain)]) == 0
    assert main(["run", "--solver", "reachability", *SMALL, "--headroom", "torque=0.1,speed=0.05",
                 "--out", str(room)]) == 0
    a, b = (pd.read_csv(d / "summary.csv", keep_default_na=False).iloc[0] for d in (plain, room))
    assert b.execution_time > a.execution_time * 1.02
    assert a.headroom == "none" and b.headroom == "torque=0.1,speed=0.05"
    assert _json(room / "run.json")["scenario"]["headroom"] == [0.1, 0.05]


def test_model_set_robot_with_certify_passes_on_every_model(tmp_path):
    out = tmp_path / "robust"
    assert main(["run", "--solver", "reachability", *SMALL, "--model-set", "robot", "--certify", "0.5",
                 "--scheme", "interpolation", "--out", str(out)]) == 0
    doc = _json(out / "run.json")
    per_model = doc["check"]["per_model"]
    assert sorted(per_model) == sorted(["gsk_rb03a1"] + [f"gsk_rb03a1 [{p}]" for p in PLANTS[1:]])
    assert all(v <= 0.5 for v in per_model.values()), per_model
    row = pd.read_csv(out / "summary.csv", keep_default_na=False).iloc[0]
    assert row.certified and row.executable and row.model_set.count("gsk_rb03a1 [") == 4
    assert doc["scenario"]["model_set"].endswith("plants.toml")


def _broken_set(tmp_path, body):
    f = tmp_path / "set.toml"
    f.write_text('payload_link = "payload"\n[[plants]]\nname = "heavy"\n' + body)
    return f


BAD = {
    "headroom above 1": (lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--headroom", "torque=2"],
                         "--headroom torque=2"),
    "headroom not key=value": (lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--headroom", "bogus"],
                               "--headroom 'bogus': give torque=F,speed=F"),
    "compare headroom": (lambda tmp, run_dir: ["compare", "--solvers", "ni-like", *SMALL, "--headroom", "speed=1"],
                         "--headroom speed=1"),
    "plants, unknown key (run)": (
        lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--execute", "--plants",
                              str(_broken_set(tmp, "payload_scle = 1.2\n"))],
        "set.toml: plants[0].payload_scle: unknown field"),
    "plants, negative scale (execute)": (
        lambda tmp, run_dir: ["execute", str(run_dir), "--plants", str(_broken_set(tmp, "payload_scale = -1\n"))],
        "set.toml: plants[0].payload_scale = -1: must be a positive number"),
    "plants, negative scale (compare)": (
        lambda tmp, run_dir: ["compare", "--solvers", "ni-like", *SMALL, "--execute", "--plants",
                              str(_broken_set(tmp, "friction_scale = -0.5\n"))],
        "set.toml: plants[0].friction_scale = -0.5"),
    "model set, negative scale": (
        lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--model-set",
                              str(_broken_set(tmp, "payload_scale = -1\n"))],
        "set.toml: plants[0].payload_scale = -1"),
    "plants without --execute": (lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--plants", "robot"],
                                 "--plants sets how the trajectory is executed in closed loop: add --execute"),
    "execute with --no-check": (lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--execute", "--no-check"],
                                "drop --no-check"),
    "bad bandwidth": (lambda tmp, run_dir: ["execute", str(run_dir), "--bandwidth", "-1"], "--bandwidth -1: must be"),
    "bad mode": (lambda tmp, run_dir: ["run", "--solver", "ni-like", *SMALL, "--execute", "--mode", "pid"],
                 "--mode pid: use one of pd, computed-torque"),
    "folder without a trajectory": (lambda tmp, run_dir: ["execute", str(tmp)],
                                    "no trajectory file here (neither trajectory_<rate>hz.csv nor trajectory.csv)"),
    "file without a header": (lambda tmp, run_dir: ["execute", str(_headless(tmp, run_dir))],
                              "no totp-bench header naming the robot and the path"),
    "file at another rate": (lambda tmp, run_dir: ["execute", str(run_dir / "trajectory_1000hz.csv"), "--rate", "2000"],
                             "sampled at 1000 Hz, not at --rate 2000 Hz"),
    "too few substeps (execute)": (lambda tmp, run_dir: ["execute", str(run_dir), "--substeps", "1"],
                                   "execution on the nominal plant: the RK4 sub-step"),
}


def _headless(tmp, run_dir):
    f = tmp / "plain.csv"
    f.write_text("".join(ln for ln in (run_dir / "trajectory_1000hz.csv").read_text().splitlines(True)
                         if not ln.startswith("#")))
    return f


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_exit_2(case, run_dir, tmp_path, capsys):
    make, expected = BAD[case]
    argv = make(tmp_path, run_dir)
    out = tmp_path / "out"
    before = {p.name for p in run_dir.iterdir()}
    code = main([*argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and err.startswith("totp-bench: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert not out.exists() or not list(out.iterdir())                 # nothing written
    assert {p.name for p in run_dir.iterdir()} == before


def test_the_magnification_and_the_plane():
    from totp_bench.reports.execution_files import magnification, plane_of
    assert magnification(0.3, 3e-3) == 10 and magnification(0.3, 3.5e-5) == 500 and magnification(0.3, 0.5) == 1
    t = np.linspace(0, 2 * np.pi, 50)
    ring = np.column_stack([np.cos(t), np.sin(t), 0.5 * np.cos(t) + 0.2 * np.sin(t)])   # a tilted circle: planar
    assert plane_of(ring) is not None
    assert plane_of(ring + np.column_stack([0 * t, 0 * t, 1e-3 * np.sin(3 * t)])) is None   # a saddle: not planar
