"""`totp-bench run` with a learner: the progress on stderr (a tqdm bar: on a terminal, redrawn in
place; into a log, sparse lines; --no-progress / --quiet: none), set for the timed solve only, and
the learner columns of the summary (the best feasible exploitation)."""

import io
import re
import threading

import pandas as pd
import pytest
from tqdm import tqdm

from totp_bench.reports import progress as cli_progress
from totp_bench.cli import main
from totp_bench.reports.progress import RunProgress
from totp_bench.evaluation.run import SUMMARY_COLUMNS, WARMED, run
from totp_bench.solvers import make_solver

SMALL = ["--points", "60", "--levels", "60"]   # iavrl learns this one in a few thousand episodes
POSTFIX = r"[\d,]+ episodes/s, (no success yet|first success at [\d,]+)(, best return \d+\.\d\d)?"
BAR = re.compile(r"iavrl: +\d+%\|[^|]*\| [\d,]+/500,000 \[[\d:]+<[\d:?]+, " + POSTFIX + r"\]")


def report(episodes, seconds, first=None, best=None):
    """A learner's progress dict (GridLearner.progress), of 500,000 episodes at most."""
    return {"episodes": episodes, "max_episodes": 500_000, "seconds": seconds, "first_success": first,
            "best_return": best}


@pytest.fixture
def clock(monkeypatch):
    """The progress's clock (time.monotonic), set by the test: clock[0] [s]."""
    now = [100.0]
    monkeypatch.setattr(cli_progress.time, "monotonic", lambda: now[0])
    return now


def test_run_shows_progress_on_a_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli_progress, "_isatty", lambda stream: True)
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert err.startswith("\riavrl: ") and err.endswith("\n") and err.count("\n") == 1   # one line, redrawn
    bars = [x.rstrip() for x in err[1:-1].split("\r")]
    assert bars and all(BAR.fullmatch(x) for x in bars), bars
    ep = pd.read_csv(tmp_path / "learning_curve.csv").episode.max()
    assert f"| {ep:,}/500,000 [" in bars[-1]     # left in the final state


@pytest.mark.parametrize("flag", ["--no-progress", "--quiet"])
def test_no_progress_flag(tmp_path, capsys, monkeypatch, flag):
    monkeypatch.setattr(cli_progress, "_isatty", lambda stream: True)
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", flag, "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert captured.err == "" and "iavrl on gsk_rb03a1" in captured.out


def test_a_short_run_writes_no_progress_into_a_log(tmp_path, capsys):
    main(["run", "--solver", "iavrl", *SMALL, "--no-check", "--out", str(tmp_path)])   # stderr: not a terminal
    assert capsys.readouterr().err == ""


def test_a_log_gets_nothing_before_log_seconds(clock):
    out = io.StringIO()
    p = RunProgress("iavrl", out, tty=False)
    for i in range(1, 20):             # 4.75 s of chunks of 0.25 s
        clock[0] = 100.0 + 0.25 * i
        p(report(1000 * i, 0.25 * i))
    p.close()
    assert out.getvalue() == ""


def test_the_log_gets_sparse_lines_and_the_final_state(clock):
    out = io.StringIO()
    p = RunProgress("iavrl", out, tty=False)
    for i in range(1, 161):            # 40 s of chunks of 0.25 s
        clock[0] = 100.0 + 0.25 * i
        p(report(1000 * i, 0.25 * i))
    p.close()
    assert "\r" not in out.getvalue() and out.getvalue().endswith("\n")
    lines = out.getvalue().splitlines()
    assert [int(x.split()[2].replace(",", "")) for x in lines] == [20_000, 60_000, 140_000, 160_000]  # 5, 15, 35 s; end
    assert lines[0] == "iavrl: episode 20,000 / 500,000 (4%), 4,000 episodes/s, no success yet"


def test_the_log_line_reads_well_and_is_not_repeated_at_close(clock):
    out = io.StringIO()
    p = RunProgress("iavrl", out, tty=False)
    p(report(41_000, 41_000 / 1_187.3, 3845, 1145.3412))   # a first chunk past LOG_SECONDS: a line at once
    p.close()
    assert out.getvalue() == ("iavrl: episode 41,000 / 500,000 (8%), 1,190 episodes/s, first success at 3,845, "
                              "best return 1145.34\n")


def test_the_bar_reads_well(clock):
    out = io.StringIO()                # no encoding: tqdm draws the bar in ASCII
    p = RunProgress("iavrl", out, tty=True)
    p(report(41_000, 41_000 / 11_873, 3845, 1145.3412))    # drawn at the first report
    assert out.getvalue() == ("\riavrl:   8%|8         | 41,000/500,000 [00:03<00:38, 11,900 episodes/s, "
                              "first success at 3,845, best return 1145.34]")
    clock[0] += 0.1
    p(report(42_000, 42_000 / 11_873, 3845, 1150.0))        # within TTY_SECONDS: not drawn
    assert out.getvalue().count("\r") == 1
    p.close()                                               # the final state, and the end of the line
    assert out.getvalue().count("\r") == 2 and out.getvalue().endswith("\n") and out.getvalue().count("\n") == 1
    last = out.getvalue().split("\r")[-1].rstrip()         # (padded to clear the longer line before)
    assert "| 42,000/500,000 [" in last and last.endswith("best return 1150.00]")


def test_no_report_no_output():
    for tty in (True, False):          # a solver that is not a learner reports nothing
        out = io.StringIO()
        RunProgress("reachability", out, tty=tty).close()
        assert out.getvalue() == ""


class BrokenPipe(io.StringIO):
    """A stream whose writes fail after the first `ok` of them."""
    def __init__(self, ok):
        super().__init__()
        self.ok, self.tries = ok, 0

    def write(self, text):
        self.tries += 1
        if self.tries > self.ok:
            raise BrokenPipeError(32, "Broken pipe")
        return super().write(text)


@pytest.mark.parametrize("tty", [True, False])
def test_a_broken_stream_ends_the_reporting_not_the_run(clock, tty):
    out = BrokenPipe(ok=1)
    p = RunProgress("iavrl", out, tty=tty)
    for i in range(1, 101):            # 100 s of chunks of 1 s
        clock[0] = 100.0 + i
        p(report(1000 * i, i))
    p.close()
    assert out.tries == 2 and out.getvalue().count("iavrl") == 1     # one line written, one refused, then none
    done = threading.Event()           # tqdm's lock (shared by the process's bars) is free: a bar in another thread
    threading.Thread(target=lambda: (tqdm(total=1, file=io.StringIO()).close(), done.set()), daemon=True).start()
    assert done.wait(10)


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
