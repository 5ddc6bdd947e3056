"""The installed package: data read from the package (not the repository), a user's search path
(TOTP_BENCH_HOME), results in ./totp-bench-results, and a broken backend disabling only its
solver. (The wheel itself is built and installed by .ci/run, which runs a solver from another
directory.)"""

import os
import shutil
import subprocess
import sys
import time
from collections import OrderedDict
from pathlib import Path

import pytest

from totp_bench import locations
from totp_bench.cli import main
from totp_bench.errors import SolverNotFound
from totp_bench.model import list_robots, load_robot
from totp_bench.model.path_file import find_path_file
from totp_bench.solvers import REGISTRY, UNAVAILABLE, load, make_settings, solver_class

SMALL = ["--points", "30"]
PAUSE = 0.1            # [s] added to a warm-up (test_the_warm_up_runs_once_...)


def test_shipped_data_is_inside_the_package():
    data = locations.package_data()
    assert data.is_dir() and data.parent == Path(sys.modules["totp_bench"].__file__).parent
    assert set(list_robots()) >= {"gsk_rb03a1", "puma560", "ur5", "xarm7"}
    for name in list_robots():   # every robot's default path lives in the one home of paths
        assert load_robot(name).default_path.parent == data / "paths"


@pytest.fixture
def home(tmp_path, monkeypatch):
    """A user's TOTP_BENCH_HOME with a robot of their own, a path and a settings file."""
    h = tmp_path / "home"
    shutil.copytree(locations.package_data() / "robots" / "puma560", h / "robots" / "my_arm")
    (h / "paths").mkdir()
    shutil.copy(locations.package_data() / "paths" / "puma560_tight_blends.toml", h / "paths" / "my_blends.toml")
    (h / "solvers").mkdir()
    (h / "solvers" / "nigm.toml").write_text("[settings]\nlevels = 77\n")
    (tmp_path / "empty").mkdir()      # a folder of the search path with nothing in it
    monkeypatch.setenv("TOTP_BENCH_HOME", os.pathsep.join([str(tmp_path / "empty"), str(h)]))
    return h


def test_a_users_home_adds_robots_paths_and_settings(home, capsys):
    assert "my_arm" in list_robots() and "gsk_rb03a1" in list_robots()
    assert load_robot("my_arm").folder == home / "robots" / "my_arm"
    assert find_path_file("my_blends") == home / "paths" / "my_blends.toml"
    assert make_settings("nigm").levels == 77 and make_settings("iavrl").levels == 2000
    assert main(["settings", "nigm"]) == 0
    assert f"in use over these defaults: {home / 'solvers' / 'nigm.toml'}" in capsys.readouterr().out
    assert main(["run", "--solver", "reachability", "--robot", "my_arm", "--path", "my_blends", *SMALL,
                 "--out", str(home / "out")]) == 0
    assert (home / "out" / "summary.csv").is_file()


def test_a_users_settings_file_is_validated(home, capsys):
    (home / "solvers" / "nigm.toml").write_text("[settings]\nlevels = 1\n")
    assert main(["run", "--solver", "nigm", *SMALL, "--out", str(home / "out")]) == 2
    err = capsys.readouterr().err
    assert str(home / "solvers" / "nigm.toml") in err and "levels = 1" in err


def test_an_unknown_path_name_lists_the_search_path(home, capsys):
    assert main(["run", "--solver", "ni-like", "--path", "no_such_path", *SMALL]) == 2
    err = capsys.readouterr().err
    assert "path 'no_such_path' not found" in err and str(home / "paths") in err and "my_blends" in err


def test_results_go_to_the_current_directory_by_default(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--solver", "ni-like", *SMALL]) == 0
    out = tmp_path / locations.RESULTS / "runs" / "ni-like"
    assert (out / "summary.csv").is_file() and (out / "run.json").is_file()
    assert f"written to          {out}" in capsys.readouterr().out


def test_the_console_script_runs_a_solver_from_another_directory(tmp_path):
    """The one true subprocess run of the installed console script (the others call main())."""
    script = Path(sys.executable).parent / "totp-bench"
    assert script.is_file(), "the console script is installed beside the interpreter"
    proc = subprocess.run([str(script), "run", "--solver", "reachability", *SMALL], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "status              optimal" in proc.stdout
    assert (tmp_path / locations.RESULTS / "runs" / "reachability" / "trajectory.csv").is_file()


def test_a_broken_backend_disables_only_its_solver(monkeypatch, capsys, small_problem):
    """As qpsolvers does: casadi failing to import takes casadi out of the registry, with its
    reason in `totp-bench solvers` and in the error of a run; every other solver works."""
    monkeypatch.setitem(sys.modules, "casadi", None)              # `import casadi` raises ImportError
    monkeypatch.delitem(sys.modules, "totp_bench.solvers.casadi_")
    monkeypatch.delitem(REGISTRY, "casadi")
    monkeypatch.setitem(UNAVAILABLE, "casadi", "")                 # restored (removed) after the test
    assert load("casadi_") is False
    assert "casadi" not in REGISTRY and "ModuleNotFoundError: import of casadi halted" in UNAVAILABLE["casadi"]
    with pytest.raises(SolverNotFound, match="solver 'casadi' is not available here: cannot import casadi_.py"):
        solver_class("casadi")
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    assert "casadi         UNAVAILABLE: cannot import casadi_.py: ModuleNotFoundError" in out and "reachability" in out
    assert main(["run", "--solver", "casadi", *SMALL]) == 2
    assert "not available here" in capsys.readouterr().err
    assert solver_class("scp")().solve(small_problem).ok


def test_every_timed_solve_pays_for_its_own_mvc(small_problem):
    """A problem whose MVC another solver computed reaches the next timed solve without it."""
    from totp_bench.evaluation.run import solve_safely

    class Spy:
        name, warm_startable, seen = "spy", False, []

        def solve(self, problem):
            self.seen.append(problem._mvc)
            return solver_class("ni-like")().solve(problem)

    small_problem.mvc    # filled, as a figure or an earlier solver would
    assert small_problem._mvc is not None
    assert solve_safely(Spy(), small_problem).ok and Spy.seen == [None]


def test_the_warm_up_runs_once_and_its_time_is_the_load_time_not_computation_time(small_problem, monkeypatch):
    """The first run of a solver in a process warms it up once, on the first WARM_UP_POINTS points,
    and reports that warm-up's wall time as load_time, apart from its computation time; a second run
    does not warm up again (load_time 0). The warm-up is made PAUSE s slower here, so that counting
    it in the computation time, or losing it, shows against the wall time measured outside."""
    from totp_bench.evaluation.run import WARM_UP_POINTS, WARMED, run
    monkeypatch.setattr(WARMED, "_items", OrderedDict())    # no solver warm yet (the process's restored after)
    solver, warm_ups = solver_class("reachability")(), []
    real_warm_up = solver.warm_up

    def slow_warm_up(problem):
        t0 = time.perf_counter()
        real_warm_up(problem)
        time.sleep(PAUSE)
        warm_ups.append((problem.N, time.perf_counter() - t0))

    solver.warm_up = slow_warm_up
    t0 = time.perf_counter()
    first = run(small_problem, solver, check=False)
    wall = time.perf_counter() - t0
    second = run(small_problem, solver, check=False)
    assert [n for n, _ in warm_ups] == [WARM_UP_POINTS]     # once, on the head of the path
    load, warm_up_wall = first.row["load_time"], warm_ups[0][1]
    assert warm_up_wall <= load <= warm_up_wall + 0.05, (load, warm_up_wall)
    assert 0 < first.row["computation_time"] <= wall - load, (first.row["computation_time"], wall, load)
    assert second.row["load_time"] == 0.0 and second.row["computation_time"] > 0
