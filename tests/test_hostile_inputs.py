"""Hostile input (issue 19, item 10): every case is one line on stderr, exit 2, no traceback, no
hang, nothing written half; in process (main([...])) except where a second process or a signal
is the point: two sweeps writing one folder, SIGINT to a --jobs sweep."""

import errno
import os
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest

from conftest import edited_robot
from totp_bench.cli import main
from totp_bench.experiments.jobs import Job, failed_row
from totp_bench.experiments.store import COLUMNS, ResultStore
from totp_bench.locations import package_data

SMALL = ["--points", "40", "--quiet"]
NL = "a\nb\x1bc\td"          # a name with a newline, an escape and a tab
STADIUM = package_data() / "paths" / "gsk_rb03a1_stadium.toml"


def call(argv):
    """main() in process; argparse's own errors end in SystemExit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.fixture(autouse=True)
def no_hang():
    """A case that blocks (a FIFO read) fails here instead of hanging the suite."""
    def expired(*_):
        raise TimeoutError("the case blocked for 60 s")
    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(180)   # beyond every wait of these tests (120 s at most), so a hang fails, not a slow run
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


# --- files the cases read ------------------------------------------------------------------------
def results_dir(tmp, text=None, **edits):
    """A folder with a results.csv: `text` as given, else one valid row (a failed row of a real
    job, every column) with `edits` applied."""
    out = tmp / "res"
    out.mkdir(exist_ok=True)
    if text is None:
        row = failed_row(Job("ni-like", discretisation="uniform", points=40, tag="compare"), "x")
        text = pd.DataFrame([{**{c: row.get(c, "") for c in COLUMNS}, **edits}], columns=COLUMNS).to_csv(index=False)
    (out / "results.csv").write_bytes(text.encode() if isinstance(text, str) else text)
    return out


def fifo(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(path)
    return path


def fifo_robot(tmp):
    folder = edited_robot(tmp, folder="fifo_robot")
    (folder / "robot.toml").unlink()
    fifo(folder / "robot.toml")
    return folder


def zero_stadium(tmp):
    text = STADIUM.read_text().replace("straight_length = 0.200", "straight_length = 0.0")
    f = tmp / "zero.toml"
    f.write_text(text.replace("diameter = 0.100", "diameter = 1e-12"))
    return f


def home(tmp, monkeypatch, name="nigm", text=None, folder=False, pipe=False):
    """TOTP_BENCH_HOME with solvers/NAME.toml: `text`, a folder or a FIFO."""
    h = tmp / "home"
    f = h / "solvers" / f"{name}.toml"
    f.parent.mkdir(parents=True)
    if folder:
        f.mkdir()
    elif pipe:
        fifo(f)
    else:
        f.write_text(text)
    monkeypatch.setenv("TOTP_BENCH_HOME", str(h))
    return f


def home_is(tmp, monkeypatch, what):
    p = tmp / "not_a_home"
    if what == "file":
        p.write_text("x")
    monkeypatch.setenv("TOTP_BENCH_HOME", str(p))


def file_with_newline(tmp):
    f = tmp / f"f{NL}x"
    f.write_text("x")
    return f


RUN = ["run", "--solver", "ni-like", "--points", "40", "--no-check"]
CMP = ["compare", "--solvers", "ni-like", *SMALL]
# name -> (argv builder (tmp_path, monkeypatch), text expected in the one stderr line)
CASES = {
    # tracebacks before
    "compare inproc scheduler": (lambda t, m: [*CMP, "--scheduler", "inproc://x:1"], "expected an address like tcp://"),
    "plot header only": (lambda t, m: ["plot", str(results_dir(t, ",".join(COLUMNS) + "\n"))], "no finished run in it"),
    "plot job not JSON": (lambda t, m: ["plot", str(results_dir(t, job="{not json"))], "column 'job': '{not json' is not JSON"),
    "plot key status solver only": (lambda t, m: ["plot", str(results_dir(t, "key,status,solver\nk1,feasible,ni-like\n"))],
                                    "no 'robot' column"),
    "compare resumes a job not JSON": (lambda t, m: [*CMP, "--out", str(results_dir(t, job="[1, 2"))], "is not JSON"),
    # hangs before
    "compare repeat 1e8": (lambda t, m: [*CMP, "--repeat", "100000000"], "100,000,000 runs, above the bound 100,000"),
    "reproduce repeat 1e8": (lambda t, m: ["reproduce", "table1", "--repeat", "100000000", *SMALL],
                             "above the bound 100,000 runs"),
    "check-robot FIFO robot.toml": (lambda t, m: ["check-robot", "--robot", str(fifo_robot(t))], "a FIFO (named pipe)"),
    "run FIFO path file": (lambda t, m: [*RUN, "--path", str(fifo(t / "p.toml"))], "p.toml: a FIFO (named pipe), not a regular"),
    "run FIFO settings file": (lambda t, m: [*RUN[:2], "nigm", *RUN[3:]] if home(t, m, pipe=True) else [], "nigm.toml: a FIFO"),
    "plot FIFO results.csv": (lambda t, m: ["plot", str(fifo(t / "r" / "results.csv").parent)], "results.csv: a FIFO"),
    "compare FIFO results.csv": (lambda t, m: [*CMP, "--out", str(fifo(t / "r" / "results.csv").parent)], "a FIFO"),
    # wrong exit before
    "run zero-length stadium": (lambda t, m: [*RUN, "--path", str(zero_stadium(t))], "the path is 3.14e-12 m long"),
    # silent acceptances before
    "run grid and points": (lambda t, m: [*RUN[:3], "--grid", "60x40", "--points", "40"],
                            "--grid 60x40 and --points 40: --grid gives N and M"),
    "run grid and levels": (lambda t, m: ["run", "--solver", "nigm", "--grid", "60x40", "--levels", "40"],
                            "--grid 60x40 and --levels 40"),
    "compare grid and points": (lambda t, m: [*CMP, "--grid", "60x40"], "--grid 60x40 and --points 40"),
    "run unscaled without selective": (lambda t, m: [*RUN, "--unscaled"], "--unscaled needs --selective"),
    "run unscaled with a target N": (lambda t, m: [*RUN, "--unscaled", "--selective"], "--unscaled and --points 40"),
    "run seed twice": (lambda t, m: ["run", "--solver", "iql", "--seed", "1", "--set", "seed=2", *SMALL[:2]],
                       "--seed 1 and --set seed=2: give seed once"),
    "run set twice": (lambda t, m: ["run", "--solver", "iql", "--set", "mu=1", "--set", "mu=2", *SMALL[:2]],
                      "--set mu=1 and --set mu=2: give each setting once"),
    "compare set seed": (lambda t, m: [*CMP, "--set", "seed=3"], "compare gives each run its seed"),
    "compare levels twice": (lambda t, m: [*CMP, "--levels", "60", "--set", "levels=80"], "--levels 60 and --set levels=80"),
    "run rate 1e-300": (lambda t, m: [*RUN[:-1], "--rate", "1e-300"], "--rate 1e-300: must be a controller rate in [1,"),
    "compare rate 1e300": (lambda t, m: [*CMP, "--rate", "1e300"], "--rate 1e+300: must be a controller rate"),
    "compare rerun keep-failed": (lambda t, m: [*CMP, "--rerun", "--keep-failed"], "--rerun runs every row again"),
    "reproduce rerun keep-failed": (lambda t, m: ["reproduce", "table1", "--rerun", "--keep-failed", *SMALL],
                                    "--keep-failed has nothing to keep"),
    "settings file is a folder": (lambda t, m: [*RUN[:2], "nigm", *RUN[3:]] if home(t, m, folder=True) else [],
                                  "nigm.toml: a folder, not a settings file"),
    "settings key outside [settings]": (lambda t, m: [*RUN[:2], "nigm", *RUN[3:]]
                                        if home(t, m, text="levels = 77\n[settings]\nseed = 1\n") else [],
                                        "'levels' is outside the [settings] table"),
    "settings command, broken file": (lambda t, m: ["settings", "iql"] if home(t, m, "iql", "[settings]\nmu = \"x\"\n")
                                      else [], "iql.toml: setting 'mu': expected float"),
    "home is a missing folder": (lambda t, m: home_is(t, m, "missing") or RUN, "not_a_home does not exist"),
    "home is a file": (lambda t, m: home_is(t, m, "file") or RUN, "not_a_home is a regular file, not a folder"),
    "plot text in execution_time": (lambda t, m: ["plot", str(results_dir(t, execution_time="fast"))],
                                    "column 'execution_time': 'fast' is not a number"),
    "plot NUL bytes": (lambda t, m: ["plot", str(results_dir(t, b"key,status,solver\nk\x00,ok,ni-like\n"))], "a NUL byte"),
    "plot negative points": (lambda t, m: ["plot", str(results_dir(t, points=-5))],
                             "column 'points': '-5' must be a whole number >= 1"),
    "compare resumes key status solver only": (lambda t, m: [*CMP, "--out", str(results_dir(t, "key,status,solver\n"))],
                                               "no 'robot' column"),
    "compare empty points": (lambda t, m: ["compare", "--solvers", "ni-like", "--points", ",", "--quiet"],
                             "--points ',': an empty list"),
    "compare empty torque": (lambda t, m: [*CMP, "--torque", ""], "--torque '': an empty list"),
    "compare empty levels": (lambda t, m: [*CMP, "--levels", ","], "--levels ','"),
}
# names with control characters: each error still one line (errors.one_line escapes them)
NOISY = {
    "run solver": lambda t: ["run", "--solver", NL],
    "run robot": lambda t: [*RUN, "--robot", NL],
    "run robot folder": lambda t: [*RUN, "--robot", str((t / NL).mkdir() or t / NL)],
    "run path": lambda t: [*RUN, "--path", NL],
    "run path file": lambda t: [*RUN, "--path", str(t / f"{NL}.toml")],
    "run torque (argparse)": lambda t: [*RUN, "--torque", NL],
    "run scheme": lambda t: [*RUN, "--scheme", NL],
    "run set": lambda t: [*RUN, "--set", f"{NL}=1"],
    "run out under a file": lambda t: [*RUN, "--out", str(file_with_newline(t) / "sub")],
    "check file": lambda t: ["check", str(t / NL)],
    "plot folder": lambda t: ["plot", str(t / NL)],
    "settings solver": lambda t: ["settings", NL],
    "check-robot robot": lambda t: ["check-robot", "--robot", NL],
    "check-robot path": lambda t: ["check-robot", "--path", NL],
    "compare solvers": lambda t: ["compare", "--solvers", NL, *SMALL],
    "compare robot": lambda t: [*CMP, "--robot", NL],
    "compare path": lambda t: [*CMP, "--path", NL],
    "compare torque": lambda t: [*CMP, "--torque", NL],
    "reproduce table (argparse)": lambda t: ["reproduce", NL],
}


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("totp-bench: error: ") and err.count("\n") == 1 and err.endswith("\n"), repr(err)
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_input_is_one_line_and_exit_2(case, tmp_path, monkeypatch, capsys):
    build, expected = CASES[case]
    argv = build(tmp_path, monkeypatch)
    assert call(argv) == 2, case
    err = one_line_error(capsys)
    assert expected in err, err


@pytest.mark.parametrize("case", sorted(NOISY))
def test_a_name_with_control_characters_is_one_line(case, tmp_path, capsys):
    assert call(NOISY[case](tmp_path)) == 2, case
    err = one_line_error(capsys)
    assert "\\n" in err and "\x1b" not in err, err


def test_a_refused_sweep_writes_nothing(tmp_path):
    out = tmp_path / "e"
    assert call(["compare", "--solvers", "ni-like", "--points", ",", "--quiet", "--out", str(out)]) == 2
    assert not out.exists()


# --- a full disk: one run's files all or none ------------------------------------------------------
def test_a_full_disk_leaves_the_run_folder_as_it_was(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert call([*RUN, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    calls = []
    real = os.fsync

    def fsync(fd):          # the disk fills up at the second file of the run
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)
    monkeypatch.setattr("totp_bench.atomic.os.fsync", fsync)
    assert call(["run", "--solver", "reachability", "--points", "40", "--out", str(out), "--overwrite"]) == 2
    err = one_line_error(capsys)
    assert "No space left on device" in err and "nothing was written, the folder is as it was" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # no new file, no temporary left


# --- two sweeps writing one folder ----------------------------------------------------------------
def test_two_stores_of_one_folder_keep_each_others_rows(tmp_path):
    """The read-merge-write of ResultStore.add, in process: the second writer keeps the first's row."""
    a, b = ResultStore(tmp_path), ResultStore(tmp_path)
    for store, solver in ((a, "ni-like"), (b, "nigm"), (a, "reachability")):
        store.add(failed_row(Job(solver, discretisation="uniform", points=40, tag="compare"), "x"), {})
    assert sorted(pd.read_csv(tmp_path / "results.csv").solver) == ["ni-like", "nigm", "reachability"]
    assert len(a.frame) == 3


def _default_sigint():
    """In the child before it runs: SIGINT's default action, as a terminal's program has it (an
    ignored SIGINT is inherited; something in a test process may have left it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "totp_bench.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint, **kw)


@pytest.fixture
def other_sweeps(tmp_path, request):
    """The sweep of a test, in a process of its own, started when the test starts (a sweep left
    running would take a core from the other xdist worker): "writer", a compare writing folder
    "both"; "sigint", a --jobs 2 compare of a minutes-long iql run and a ni-like one into "si"."""
    commands = {"writer": ("compare", "--solvers", "nigm", "--levels", "60", "--repeat", "8", *SMALL,
                           "--out", str(tmp_path / "both")),
                "sigint": ("compare", "--solvers", "iql,ni-like", "--levels", "2000", "--set",
                           "max_episodes=50000000", "--set", "patience=0", "--jobs", "2", *SMALL,
                           "--out", str(tmp_path / "si"))}
    name = request.node.get_closest_marker("sweep").args[0]
    procs = {name: _cli(*commands[name])}
    yield tmp_path, procs
    for proc in procs.values():
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def _wait_for_rows(proc, csv, rows, seconds=60):
    end = time.monotonic() + seconds
    while not (csv.exists() and len(pd.read_csv(csv)) >= rows):
        assert proc.poll() is None and time.monotonic() < end, proc.communicate()
        time.sleep(0.02)


@pytest.mark.sweep("writer")
def test_two_sweeps_writing_one_folder_lose_no_row(other_sweeps):
    """One sweep in a second process, one in this one, started once the other has written its first
    row, so that their writes interleave: every row of both is in results.csv."""
    d, procs = other_sweeps
    other, out = procs["writer"], d / "both"
    _wait_for_rows(other, out / "results.csv", 1)
    assert call(["compare", "--solvers", "ni-like", "--repeat", "8", *SMALL, "--out", str(out)]) == 0
    _, err = other.communicate(timeout=120)
    assert other.returncode == 0, err
    df = pd.read_csv(out / "results.csv")
    assert df.solver.value_counts().to_dict() == {"ni-like": 8, "nigm": 8}


# --- SIGINT to a --jobs sweep; a lost Dask scheduler ------------------------------------------------
@pytest.mark.sweep("sigint")
def test_sigint_stops_a_local_pool_sweep_at_once(other_sweeps):
    """SIGINT to the sweep's process alone (not its group) while iql computes: its children are
    killed, it exits 130 at once with one line, and results.csv keeps the finished ni-like row."""
    psutil = pytest.importorskip("psutil")
    d, procs = other_sweeps
    proc, out = procs["sigint"], d / "si"
    _wait_for_rows(proc, out / "results.csv", 1)
    children = psutil.Process(proc.pid).children(recursive=True)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130 and err.count("\n") == 1, err
    assert err.startswith("totp-bench: interrupted: 1 of 2 run(s) finished, kept in") and "Traceback" not in err, err
    assert pd.read_csv(out / "results.csv").solver.tolist() == ["ni-like"]
    _, alive = psutil.wait_procs(children, timeout=5)
    assert not alive, alive


def test_a_lost_dask_scheduler_is_one_line(tmp_path, monkeypatch, capsys):
    """The scheduler goes away while its runs are pending: exit 2, one line, the runs not done left
    out of results.csv (in process: the worker's run is a 1 s sleep; the connect timeout is cut to
    0.5 s so that the cluster's own teardown does not wait 30 s for the dead scheduler)."""
    distributed = pytest.importorskip("distributed")
    import dask
    from totp_bench.experiments import executors
    monkeypatch.setattr(executors, "run_isolated", lambda job, *a: time.sleep(1.0) or failed_row(job, "x"))
    with dask.config.set({"distributed.comm.timeouts.connect": "0.5s"}):
        cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                           host="127.0.0.1", dashboard_address=None)

        def lose_the_scheduler():    # once the sweep's runs are submitted
            end = time.monotonic() + 30
            while not cluster.scheduler.tasks and time.monotonic() < end:
                time.sleep(0.05)
            for worker in list(cluster.workers.values()):
                cluster.sync(worker.close, timeout=0.5, reason="test")
            cluster.sync(cluster.scheduler.close)
        threading.Thread(target=lose_the_scheduler, daemon=True).start()
        code = call([*CMP, "--repeat", "2", "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "d")])
        cluster.close()
    err = one_line_error(capsys)
    assert code == 2 and "lost the Dask scheduler" in err and "2 run(s) not done" in err, err
    assert not (tmp_path / "d" / "results.csv").exists()


def test_a_spawned_run_is_listed_with_a_reaper(monkeypatch):
    """run_spawned (a Dask worker's subprocess) lists its child with a Reaper, which kills it if the
    worker dies first (a lost scheduler closes the worker): no orphan left computing."""
    from totp_bench.experiments import executors
    listed = []

    class Recording(executors.Reaper):
        def add(self, pid):
            listed.append(pid)
            super().add(pid)
    real_popen = subprocess.Popen

    def popen(cmd, **kw):       # the job's subprocess (not the reaper's): starts the job, computes a minute
        if "totp_bench.experiments.executors" in cmd:
            cmd = [sys.executable, "-c", "import sys, time; sys.stdin.read(); print('S', flush=True); time.sleep(60)"]
        proc = real_popen(cmd, **kw)
        started.append(proc)
        return proc
    started = []
    monkeypatch.setattr(executors, "Reaper", Recording)
    monkeypatch.setattr(executors.subprocess, "Popen", popen)
    row, _ = executors.run_spawned(Job("ni-like", discretisation="uniform", points=40), timeout=0.2)
    assert "timed out after 0.2 s" in row["reason"]
    assert listed == [started[1].pid] and started[1].poll() == -9      # the job's child, listed, killed


def test_a_full_disk_in_a_sweep_keeps_the_finished_rows(tmp_path, monkeypatch, capsys):
    """compare: results.csv keeps the rows written before the disk filled up, and the line says so."""
    real, calls = os.fsync, []

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 4:         # the second run's profile (before it: sweep.json, run 1's profile and row)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)
    monkeypatch.setattr("totp_bench.atomic.os.fsync", fsync)
    out = tmp_path / "full"
    assert call([*CMP, "--repeat", "2", "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert "No space left on device" in err and "keeps the 1 run(s) finished before it (of 2)" in err, err
    assert len(pd.read_csv(out / "results.csv")) == 1
