"""`totp-bench run` with a learner: the progress line on stderr (a terminal: rewritten in place; a
log: sparse lines; --no-progress / --quiet: none), set for the timed solve only, and the learner
columns of the summary (the best feasible exploitation)."""

import io
import re

import pandas as pd
import pytest

from totp_bench.reports import progress as cli_progress
from totp_bench.cli import main
from totp_bench.reports.progress import RunProgress
from totp_bench.evaluation.run import SUMMARY_COLUMNS, WARMED, run
from totp_bench.solvers import make_solver

SMALL = ["--points", "60", "--levels", "60"]   # iavrl learns this one in a few thousand episodes
LINE = re.compile(r"iavrl: episode [\d,]+ / 500,000 \(\d+%\), [\d,]+ episodes/s, "
                  r"(no success yet|first success at [\d,]+)(, best return \d+\.\d\d)?")


def test_run_shows_progress_on_a_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli_progress, "_isatty", lambda stream: True)
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert err.startswith("\riavrl: episode ") and err.endswith("\n") and err.count("\n") == 1
    lines = [x.rstrip() for x in err[1:-1].split("\r")]
    assert lines and all(LINE.fullmatch(x) for x in lines), lines
    ep = pd.read_csv(tmp_path / "learning_curve.csv").episode.max()
    assert lines[-1].startswith(f"iavrl: episode {ep:,} / 500,000")     # the final state


@pytest.mark.parametrize("flag", ["--no-progress", "--quiet"])
def test_no_progress_flag(tmp_path, capsys, monkeypatch, flag):
    monkeypatch.setattr(cli_progress, "_isatty", lambda stream: True)
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", flag, "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert captured.err == "" and "iavrl on gsk_rb03a1" in captured.out


def test_a_short_run_writes_no_progress_into_a_log(tmp_path, capsys):
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", "--out", str(tmp_path)])   # stderr: not a terminal
    assert capsys.readouterr().err == ""


def test_the_log_gets_sparse_lines_and_the_final_state(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(cli_progress.time, "monotonic", lambda: clock[0])
    out = io.StringIO()
    p = RunProgress("iavrl", out, tty=False)
    for i in range(1, 161):            # 40 s of chunks of 0.25 s
        clock[0] = 100.0 + 0.25 * i
        p({"episodes": 1000 * i, "max_episodes": 500_000, "seconds": 0.25 * i, "first_success": None,
           "best_return": None})
    p.close()
    lines = out.getvalue().splitlines()
    assert [int(x.split()[2].replace(",", "")) for x in lines] == [20_000, 60_000, 140_000, 160_000]  # 5, 15, 35 s; end
    assert lines[0] == "iavrl: episode 20,000 / 500,000 (4%), 4,000 episodes/s, no success yet"


def test_the_line_reads_well():
    p = RunProgress("iavrl", None, tty=True)
    assert p.line({"episodes": 41_000, "max_episodes": 500_000, "seconds": 41_000 / 11_873, "first_success": 3845,
                   "best_return": 1145.3412}) == ("iavrl: episode 41,000 / 500,000 (8%), 11,900 episodes/s, "
                                                  "first success at 3,845, best return 1145.34")


def test_progress_is_set_for_the_timed_solve_only(small_problem):
    solver = make_solver("iavrl", {"levels": 60})
    seen, calls = [], []
    solve = solver.solve

    def spy(problem, **kw):
        seen.append((problem.N, solver.progress))
        return solve(problem, **kw)
    solver.solve = spy
    WARMED.clear()        # so that this run warms the solver up
    res = run(small_problem, solver, check=False, progress=calls.append)
    assert seen == [(12, None), (60, calls.append)] and solver.progress is None
    assert calls and calls[-1]["episodes"] == res.solution.extras["episodes"]
    assert set(calls[-1]) == {"episodes", "max_episodes", "seconds", "first_success", "best_return"}


def test_summary_has_the_best_exploitation(tmp_path):
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", "--no-progress", "--out", str(tmp_path)])
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert list(summary.columns) == SUMMARY_COLUMNS
    row = summary.iloc[0]
    assert row.status == "feasible"
    assert 1 <= row.first_success_episode <= row.best_exploitation_episode
    assert row.best_exploitation_return >= row["return"] - 1e-9          # the final policy is among those seen
    main(["run", "--solver", "nigm", *SMALL, "--no-check", "--out", str(tmp_path / "nigm")])
    other = pd.read_csv(tmp_path / "nigm" / "summary.csv", keep_default_na=False).iloc[0]
    assert other.best_exploitation_return == "" and other.best_exploitation_episode == ""


def test_old_results_without_the_new_columns_still_load(tmp_path):
    from totp_bench.experiments.store import ResultStore
    from totp_bench.reports.report import sweep_report
    old = [c for c in SUMMARY_COLUMNS if not c.startswith("best_exploitation")]
    row = {c: "" for c in old} | {"solver": "nigm", "robot": "gsk_rb03a1", "path": "stadium", "status": "feasible",
                                  "torque": "constant", "friction": "coulomb", "points": 60, "execution_time": 0.5,
                                  "key": "k0", "tag": "compare", "job": "{}", "settings": "{}"}
    pd.DataFrame([row]).to_csv(tmp_path / "results.csv", index=False)
    store = ResultStore(tmp_path)
    assert len(store.frame) == 1 and "best_exploitation_return" not in store.frame
    assert "nigm" in sweep_report(store.frame, "old results")


def test_a_failed_final_exploitation_keeps_the_best_one(small_problem):
    import numpy as np
    from totp_bench.evaluation.run import summary_row
    from totp_bench.solvers.base import Solution
    solver = make_solver("iavrl", {"levels": 60})
    sol = Solution("iavrl", small_problem.s.copy(), np.full(small_problem.N, np.nan), "failed",
                   reason="final exploitation infeasible: it violates at s = 0.1 (point 6) after 900 episodes; ...",
                   extras={"first_success_episode": 120, "converged": False, "convergence_episode": None,
                           "best_exploitation_return": 131.25, "best_exploitation_episode": 640})
    row = summary_row(small_problem, solver, sol, None)
    assert row["status"] == "failed" and row["reason"].startswith("final exploitation infeasible")
    assert row["return"] == "" and row["best_exploitation_return"] == 131.25 and row["best_exploitation_episode"] == 640
