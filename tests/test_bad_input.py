"""The bad-input battery (issue 10), in process and fast: every case is one line on stderr naming
what is at fault, exit status 2, no traceback, and no result written by a sweep that refused its
input. Then the sweep behaviours: per-solver --set, failed rows retried, truncated results, and
Dask (timeouts enforced on daemonic workers, a bounded wait for workers, an unreachable
scheduler) on a local cluster on 127.0.0.1."""


import pandas as pd
import pytest

from conftest import DATA, edited_robot
from totp_bench.cli import main
from totp_bench.experiments.store import ResultStore

SMALL = ["--points", "40", "--quiet"]


def broken_robot(tmp):
    return edited_robot(tmp, toml=lambda t: t.replace("gear_ratio = 120", "gear_ratio = \"many\"", 1),
                        folder="broken_robot")


def results_dir(tmp, content: bytes):
    out = tmp / "out"
    out.mkdir()
    (out / "results.csv").write_bytes(content)
    return out


# (argv builder, expected text in the one stderr line)
CASES = {
    # compare: validated whole before the first job
    "compare unknown robot": (lambda t: ["compare", "--solvers", "ni-like", "--robot", "nosuchrobot", *SMALL],
                              "robot 'nosuchrobot' not found"),
    "compare broken drive file": (lambda t: ["compare", "--solvers", "ni-like", "--robot", str(broken_robot(t)), *SMALL],
                                  "field 'gear_ratio' must be a finite number"),
    "compare unreachable path": (lambda t: ["compare", "--solvers", "ni-like", "--path", str(DATA / "unreachable_stadium.toml"),
                                            *SMALL], "unreachable_stadium.toml"),
    "compare zero points": (lambda t: ["compare", "--solvers", "ni-like", "--points", "0", "--quiet"], "N must lie in [3,"),
    "compare zero levels": (lambda t: ["compare", "--solvers", "nigm", "--levels", "0", *SMALL], "setting levels = 0"),
    "compare unknown setting": (lambda t: ["compare", "--solvers", "ni-like", "--set", "bogus=1", *SMALL],
                                "--set bogus=...: no listed solver has this setting"),
    "compare negative timeout": (lambda t: ["compare", "--solvers", "ni-like", "--timeout", "-1", *SMALL],
                                 "--timeout -1.0: must be a positive number"),
    "compare nan timeout": (lambda t: ["compare", "--solvers", "ni-like", "--timeout", "nan", *SMALL], "--timeout nan"),
    "compare no solvers": (lambda t: ["compare", "--solvers", "", *SMALL], "name at least one solver"),
    "compare repeat 0": (lambda t: ["compare", "--solvers", "ni-like", "--repeat", "0", *SMALL], "--repeat must be >= 1"),
    "compare repeat -2": (lambda t: ["compare", "--solvers", "ni-like", "--repeat", "-2", *SMALL], "--repeat must be >= 1"),
    "compare bad scheduler": (lambda t: ["compare", "--solvers", "ni-like", "--scheduler", "notaurl", *SMALL],
                              "expected an address like tcp://HOST:PORT"),
    "compare bad setting value": (lambda t: ["compare", "--solvers", "iql,ni-like", "--set", "epsilon=5", *SMALL],
                                  "setting epsilon = 5.0: must lie in [0, 1]"),
    "compare empty results.csv": (lambda t: ["compare", "--solvers", "ni-like", *SMALL, "--out", str(results_dir(t, b""))],
                                  "not a results file"),
    "compare binary results.csv": (lambda t: ["compare", "--solvers", "ni-like", *SMALL,
                                              "--out", str(results_dir(t, bytes(range(256)) * 4))], "not a results file"),
    "compare results.csv without key": (lambda t: ["compare", "--solvers", "ni-like", *SMALL,
                                                   "--out", str(results_dir(t, b"a,b\n1,2\n"))], "no 'key' column"),
    "reproduce repeat 0": (lambda t: ["reproduce", "table1", "--repeat", "0", "--points", "40", "--quiet"],
                           "--repeat must be >= 1"),
    "reproduce zero levels": (lambda t: ["reproduce", "table1", "--repeat", "1", "--points", "40", "--levels", "0",
                                         "--quiet"], "setting levels = 0"),
    "plot junk results.csv": (lambda t: ["plot", str(results_dir(t, b"\x00\x01\x02garbage\n\x00"))], "not a results file"),
    # run: bad setting values exit 2 on stderr, before any solve
    "run levels 0": (lambda t: ["run", "--solver", "nigm", "--levels", "0", *SMALL[:2]], "setting levels = 0"),
    "run levels -10": (lambda t: ["run", "--solver", "iql", "--set", "levels=-10", *SMALL[:2]], "setting levels = -10"),
    "run objective bogus": (lambda t: ["run", "--solver", "grid-dp", "--set", "objective=bogus", *SMALL[:2]],
                            "setting objective = 'bogus': use one of return, time"),
    "run epsilon 5": (lambda t: ["run", "--solver", "iql", "--set", "epsilon=5", *SMALL[:2]], "setting epsilon = 5.0"),
    "run max_episodes -5": (lambda t: ["run", "--solver", "iql", "--set", "max_episodes=-5", *SMALL[:2]],
                            "setting max_episodes = -5"),
    "run rho nan": (lambda t: ["run", "--solver", "iavrl", "--set", "rho=nan", *SMALL[:2]], "setting rho = nan: must be a finite"),
    "run mu inf": (lambda t: ["run", "--solver", "iql", "--set", "mu=inf", *SMALL[:2]], "setting mu = inf: must be a finite"),
    "run tol nan": (lambda t: ["run", "--solver", "reachability", "--set", "tol=nan", *SMALL[:2]], "setting tol = nan"),
    "run huge N": (lambda t: ["run", "--solver", "ni-like", "--points", "100000000"], "N must lie in [3, 100000]"),
    "run empty path": (lambda t: ["run", "--solver", "ni-like", "--path", ""], "the path file name is empty"),
    "run grid too large": (lambda t: ["run", "--solver", "iql", "--points", "600", "--levels", "100000"],
                           "grid cells, above the bound 50,000,000"),
    "compare grid too large": (lambda t: ["compare", "--solvers", "nigm", "--points", "600", "--levels", "100000",
                                          "--quiet"], "grid cells, above the bound 50,000,000"),
    "run levels above the bound": (lambda t: ["run", "--solver", "nigm", "--levels", "200000", *SMALL[:2]],
                                   "setting levels = 200000: must lie in [2, 100000]"),
    "run path is a folder": (lambda t: ["run", "--solver", "ni-like", "--path", str(t)], "a folder, not a path file"),
    # check
    "check tolerance nan": (lambda t: ["check", "x.csv", "--tolerance", "nan"], "--tolerance nan"),
    "check tolerance -5": (lambda t: ["check", "x.csv", "--tolerance", "-5"], "--tolerance -5.0"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_one_line_and_exit_2(case, tmp_path, capsys):
    build, expected = CASES[case]
    argv = build(tmp_path)
    assert main(argv) == 2, case
    captured = capsys.readouterr()
    err = captured.err
    assert err.startswith("totp-bench: error: ") and err.count("\n") == 1, err
    assert expected in err and "Traceback" not in err, err
    assert "failed" not in captured.out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("traj")
    assert main(["run", "--solver", "ni-like", "--points", "40", "--out", str(out), "--no-check"]) == 0
    return out


@pytest.mark.parametrize("edit, expected", [
    (lambda df: df.assign(t=df.t[::-1].to_numpy()), "t runs backwards"),
    (lambda df: df.assign(t=df.t * 1.01), "but (s, sd) imply"),
])
def test_check_refuses_a_t_column_that_is_not_the_profiles(edit, expected, run_dir, tmp_path, capsys):
    df = pd.read_csv(run_dir / "trajectory.csv", comment="#")
    edit(df).to_csv(tmp_path / "t.csv", index=False)
    assert main(["check", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert expected in err and "row " in err and err.count("\n") == 1


def test_a_set_key_goes_only_to_the_solvers_that_have_it(tmp_path):
    out = tmp_path / "s"
    assert main(["compare", "--solvers", "ni-like,iql", "--set", "max_episodes=3000", "--levels", "60",
                 "--out", str(out), *SMALL]) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert set(df.solver) == {"ni-like", "iql"} and not df.status.eq("failed").any(), df[["solver", "reason"]]
    assert '"max_episodes": 3000' in df[df.solver == "iql"].iloc[0].settings


def test_a_truncated_results_file_keeps_only_whole_rows(tmp_path):
    out = tmp_path / "tr"
    assert main(["compare", "--solvers", "ni-like", "--repeat", "2", "--out", str(out), *SMALL]) == 0
    text = (out / "results.csv").read_text()
    (out / "results.csv").write_text(text[: text.rindex("\n", 0, len(text) - 1) + 1] + "ni-like,gsk_rb03a1")
    store = ResultStore(out)
    assert len(store.frame) == 1 and "" not in store.done
    assert main(["compare", "--solvers", "ni-like", "--repeat", "2", "--out", str(out), *SMALL]) == 0
    assert len(pd.read_csv(out / "results.csv")) == 2


def test_a_failed_row_is_retried_by_default(tmp_path):
    out = tmp_path / "re"
    args = ["compare", "--solvers", "ni-like", "--out", str(out), *SMALL]
    assert main(args) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False)
    df.loc[0, "status"] = "failed"
    df.to_csv(out / "results.csv", index=False)
    assert main(args + ["--keep-failed"]) == 0
    assert pd.read_csv(out / "results.csv").status.tolist() == ["failed"]
    assert main(args) == 0
    assert pd.read_csv(out / "results.csv").status.tolist() == ["feasible"]


# --- Dask on 127.0.0.1 ---------------------------------------------------------------------------
def test_dask_enforces_the_timeout_on_daemonic_workers(tmp_path):
    """Workers under a nanny are daemonic: the run goes to a subprocess the worker kills. iql with
    50 million episodes and no convergence test runs for minutes; ni-like a millisecond."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        out = tmp_path / "dk"
        assert main(["compare", "--solvers", "iql,ni-like", "--levels", "2000", "--timeout", "2",
                     "--set", "max_episodes=50000000", "--set", "patience=0",
                     "--scheduler", cluster.scheduler_address, "--out", str(out), *SMALL]) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False).set_index("solver")
    assert df.loc["iql", "status"] == "failed" and "timed out after 2 s" in df.loc["iql", "reason"]
    assert 2.0 <= float(df.loc["iql", "computation_time"]) < 3.0
    assert df.loc["ni-like", "status"] == "feasible"


def test_dask_without_workers_ends_after_the_wait(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "nw"
        code = main(["compare", "--solvers", "ni-like", "--repeat", "2", "--scheduler", cluster.scheduler_address,
                     "--worker-wait", "1", "--out", str(out), *SMALL])
    err = capsys.readouterr().err
    assert code == 2 and "no Dask worker for 1 s" in err and "2 run(s) not done" in err and err.count("\n") == 1
    assert not (out / "results.csv").exists() or len(pd.read_csv(out / "results.csv")) == 0


def test_an_unreachable_scheduler_is_one_clear_line(tmp_path, capsys):
    assert main(["compare", "--solvers", "ni-like", "--scheduler", "tcp://127.0.0.1:1", "--worker-wait", "1",
                 "--out", str(tmp_path / "u"), *SMALL]) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and not err.startswith("totp-bench: error: :") and err.count("\n") == 1


def test_a_child_whose_parent_is_gone_ends_quietly(capfd):
    """SIGKILL of a --jobs parent closes the pipe: the child's send fails and it ends without a
    BrokenPipeError traceback."""
    import multiprocessing as mp
    from totp_bench.experiments.executors import _child
    from totp_bench.experiments.jobs import Job
    import signal
    recv, send = mp.Pipe(duplex=False)
    recv.close()
    before = signal.getsignal(signal.SIGINT)
    try:
        _child(send, Job("ni-like", discretisation="uniform", points=40), False)
    finally:   # _child ignores SIGINT, as a child should: not this process (its subprocesses would inherit it)
        signal.signal(signal.SIGINT, before)
    assert "Traceback" not in capfd.readouterr().err


def test_the_reaper_kills_the_children_of_a_dead_sweep():
    """A --jobs sweep's children are listed with a Reaper; if the sweep dies (its end of the pipe
    closes without "done") they are killed, else (a normal close) they are left alone."""
    import subprocess
    import sys
    import time
    from totp_bench.experiments.executors import Reaper
    sleeper = lambda: subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])  # noqa: E731
    orphan, kept = sleeper(), sleeper()
    dead = Reaper()
    dead.add(orphan.pid)
    dead.proc.stdin.close()                       # what the kernel does when the sweep is SIGKILLed
    dead.proc.wait(10)
    assert orphan.wait(10) == -9
    ok = Reaper()
    ok.add(kept.pid)
    ok.close()
    time.sleep(0.2)
    assert kept.poll() is None
    kept.kill()
    kept.wait()
