"""Sweeps, reports and figures end to end on tiny grids: compare, reproduce, check, plot; forced
failures become failed rows; resume skips done rows; an interrupted sweep leaves whole files;
the same sweep through a local Dask cluster on loopback."""

import itertools
import json

import pandas as pd
import pytest

from totp_bench.cli import main
from totp_bench.experiments.executors import InProcess, LocalPool
from totp_bench.experiments.jobs import Job
from totp_bench.experiments.store import ResultStore
from totp_bench.experiments.sweep import run_sweep
from conftest import SHORT_PATH_IAVRL

TINY = ["--points", "40", "--levels", "60"]


def _jobs(n=4):
    return [Job("nigm", discretisation="uniform", points=40, levels=40 + 10 * i, tag="t") for i in range(n)]


def test_compare_writes_results_report_and_figures(tmp_path):
    out = tmp_path / "cmp"
    rc = main(["compare", "--solvers", "ni-like,nigm", "--torque", "constant,speed-dependent", *TINY,
               "--repeat", "2", "--quiet", "--out", str(out)])
    assert rc == 0
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 8 and set(df.solver) == {"ni-like", "nigm"}
    assert {"versions", "settings", "key"} <= set(df.columns) and df["versions"].str.contains("pin").all()
    report = (out / "report.md").read_text()
    assert report.startswith("# totp-bench comparison") and "| toolkit |" in report
    assert "| ni-like |" in report and "| nigm |" in report and "Known limitations" in report
    figs = {p.name for p in (out / "figures").iterdir()}
    assert any(f.startswith("phase_plane") for f in figs) and any(f.startswith("torques") for f in figs)


def test_a_torque_figure_drawn_during_the_sweep_is_the_one_the_end_draws(tmp_path):
    """A solver's torque figure is drawn as soon as its last run is in (reports/early_figures.py),
    not again at the end, and it is byte for byte the figure the end (or `plot`) draws."""
    from totp_bench.reports.early_figures import EarlyTorqueFigures
    from totp_bench.reports.figures import job_problem, torque_figures
    from totp_bench.reports.sweep_files import write_sweep_files
    from totp_bench.reports.tables import prepare
    jobs = [Job("ni-like", discretisation="uniform", points=40, tag="t"),
            Job("nigm", discretisation="uniform", points=40, levels=60, tag="t")]
    early = EarlyTorqueFigures(jobs, tmp_path / "s", torque_solvers=["ni-like"])
    seen = []
    store = run_sweep(jobs, tmp_path / "s", InProcess(), quiet=True,
                      on_row=lambda st, job: (early(st, job), seen.append(sorted(early.paths))))
    assert seen == [["ni-like"], ["ni-like"]] or seen == [[], ["ni-like"]]   # drawn once its run was in
    assert early.remaining() == [] and len(early.drawn()) == 1
    made = write_sweep_files(store, lambda f: "report", torque_solvers=["ni-like"], early=early)
    assert sum(p.name.startswith("torques") for p in made) == 1               # not drawn twice
    again = torque_figures(prepare(store.frame), store, tmp_path, job_problem, ["ni-like"])
    assert again[0].read_bytes() == early.drawn()[0].read_bytes()


def test_forced_failure_is_a_failed_row_and_the_sweep_goes_on(tmp_path):
    """A run that fails for a reason other than its input (here: past --timeout) is a failed row
    with its reason; the other runs go on; a rerun retries it unless --keep-failed."""
    out = tmp_path / "fail"
    args = ["compare", "--solvers", "ni-like,iql", "--points", "40", "--levels", "2000", "--timeout", "1.5",
            "--set", "max_episodes=50000000", "--set", "patience=0", "--quiet", "--out", str(out)]  # iql: minutes
    assert main(args) == 0
    df = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert len(df) == 2
    bad = df[df.solver == "iql"].iloc[0]
    assert bad.status == "failed" and "timed out after 1.5 s" in bad.reason
    assert float(bad.computation_time) < 3.0                     # counted from the job's start, not the child's
    assert df[df.solver == "ni-like"].iloc[0].status == "feasible"
    assert "failed" in (out / "report.md").read_text()
    first = df.set_index("solver").finished_utc
    assert main(args + ["--keep-failed"]) == 0                   # kept: nothing runs again
    again = pd.read_csv(out / "results.csv", keep_default_na=False).set_index("solver").finished_utc
    assert again.equals(first)


def test_resume_skips_done_rows(tmp_path):
    store = run_sweep(_jobs(2), tmp_path, InProcess(), quiet=True)
    first = store.frame.finished_utc.tolist()
    store = run_sweep(_jobs(4), tmp_path, InProcess(), quiet=True)
    assert len(store.frame) == 4
    assert store.frame.finished_utc.tolist()[:2] == first      # the two done rows were not rerun
    again = run_sweep(_jobs(4), tmp_path, InProcess(), rerun=True, quiet=True)
    assert len(again.frame) == 4


class _Interrupting(InProcess):
    def run(self, jobs, timeout=None):
        for i, item in enumerate(super().run(jobs, timeout)):
            if i == 2:
                raise KeyboardInterrupt
            yield item


def test_interrupted_sweep_leaves_whole_files(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_jobs(4), tmp_path, _Interrupting(), quiet=True)
    df = pd.read_csv(tmp_path / "results.csv")
    assert len(df) == 2 and df.status.eq("feasible").all()
    assert not [p for p in tmp_path.rglob("*.tmp")]
    assert len(ResultStore(tmp_path).done) == 2
    store = run_sweep(_jobs(4), tmp_path, InProcess(), quiet=True)   # resumes
    assert len(store.frame) == 4


def test_local_pool_runs_isolated_jobs(tmp_path):
    store = run_sweep(_jobs(3), tmp_path, LocalPool(2), timeout=120, quiet=True)
    assert len(store.frame) == 3 and store.frame.status.eq("feasible").all()


def _md_table(report, heading):
    """The markdown table right below `heading` as a list of {column: cell} (cells as printed)."""
    lines = report.split(heading + "\n", 1)[1].lstrip("\n").splitlines()
    lines = itertools.takewhile(lambda ln: ln.startswith("|"), lines)
    rows = [[c.strip() for c in ln.strip()[1:-1].split("|")] for ln in lines]
    return [dict(zip(rows[0], r)) for r in rows[2:]]


def test_reproduce_table1_small(tmp_path, monkeypatch):
    """reproduce table1 on 40 x 60 with 2 repeats: the paper's jobs (ni-like, nigm, iql and iavrl
    without prior, seeds 0 and 1) and our extra rows (grid-dp, iavrl-plus, the continuous solvers),
    every one a success; Table 1 and 2 list the grid as run (40 x 60, not the paper's) with our
    numbers, "-" for the paper's columns and the ours/paper ratios; the scenario table has every
    variant with its status, run count and the numbers of results.csv. iavrl runs with random ties
    and the no-better test from a settings file on the search path (its defaults kill the start of
    so short a path: test_learners.test_highest_ties_kill_the_start_of_a_short_path)."""
    from totp_bench.reports.markdown import fmt
    home = tmp_path / "home"
    (home / "solvers").mkdir(parents=True)
    (home / "solvers" / "iavrl.toml").write_text("".join(f"{k} = {v!r}\n" for k, v in SHORT_PATH_IAVRL.items()))
    monkeypatch.setenv("TOTP_BENCH_HOME", str(home))
    out = tmp_path / "rep"
    assert main(["reproduce", "table1", "--repeat", "2", "--points", "40", "--levels", "60", "--quiet",
                 "--out", str(out), "--torque-solvers", "iavrl"]) == 0    # one torque figure: 1-2 s each
    df = pd.read_csv(out / "results.csv")
    learners, grid_once, continuous = ("iql", "iavrl", "iavrl-plus"), ("nigm", "grid-dp"), \
        ("ni-like", "reachability", "toppra", "socp", "scp", "casadi")
    assert sorted(df.solver) == sorted([*learners, *learners, *grid_once, *continuous])
    assert df.status.isin(["optimal", "feasible"]).all(), df[["solver", "status", "reason"]]
    assert (df.tag == "table1").all() and (df.torque == "constant").all() and (df.friction == "full").all()
    assert (df.points == 40).all() and (df.discretisation == "uniform").all()
    on_grid = df.solver.isin(learners + grid_once)
    assert (df.grid_m[on_grid] == 60).all() and df.grid_m[~on_grid].isna().all()
    for name in learners:
        runs = df[df.solver == name]
        assert sorted(runs.seed.astype(int)) == [0, 1]
        assert all(json.loads(json.loads(j)["overrides"]) == {"prior": False} for j in runs.job)
    T = df.groupby("solver").execution_time.mean()
    G = df.groupby("solver")["return"].mean()
    assert T["scp"] == pytest.approx(T["reachability"], rel=1e-4) and T["casadi"] == pytest.approx(T["scp"], rel=1e-4)
    assert all(G["grid-dp"] >= df["return"][df.solver == n].max() - 1e-9 for n in learners + ("nigm",))

    report = (out / "report.md").read_text()
    t1 = _md_table(report, "## Table 1: conservative (constant) torque limits, no prior knowledge")
    assert [(r["grid"], r["algorithm"]) for r in t1] == [("40 x 60", a) for a in ("ni-like", "nigm", "iql", "iavrl")]
    for r in t1:
        assert r["runs ok"] == ("2/2" if r["algorithm"] in ("iql", "iavrl") else "1/1")
        assert (r["return ours"], r["exec. time [s] ours"]) == (fmt(G[r["algorithm"]]), fmt(T[r["algorithm"]]))
        assert all(r[c] == "-" for c in r if c.endswith(" paper"))
        ratios = [r[c] for c in ("first success ours/paper", "convergence ep. ours/paper", "comp. time ours/paper")]
        assert ratios == (["-"] * 3 if r["algorithm"] in ("iql", "iavrl") else [""] * 3)
    assert "Not the paper's grid" in report
    t2 = _md_table(report, "## Table 2: IQL and IAVRL as % of NI-like and NIGM (conservative limits)")
    assert [(r["grid"], r["algorithm"]) for r in t2] == [("40 x 60", a) for a in ("iql", "iavrl")]
    for r in t2:
        assert r["return % of NIGM ours"] == fmt(100 * G[r["algorithm"]] / G["nigm"])
        assert all(r[c] == "-" for c in r if c.endswith(" paper"))

    path = df.path.iloc[0]
    runs = _md_table(report, f"### gsk_rb03a1, {path}, torque constant, friction full, uniform 40 x 60 grid, "
                             "collocation")
    by = {r["solver"]: r for r in runs}
    assert {k: r["status"] for k, r in by.items()} == {
        "casadi": "optimal", "ni-like": "feasible", "reachability": "optimal", "scp": "optimal", "socp": "feasible",
        "toppra": "feasible", "grid-dp": "optimal", "nigm": "feasible", "iql (prior=false)": "feasible (2/2 ok)",
        "iavrl (prior=false)": "feasible (2/2 ok)", "iavrl-plus (prior=false)": "feasible (2/2 ok)"}
    for label, r in by.items():
        name = label.split(" (")[0]
        assert (r["execution time [s]"], r["return"]) == (fmt(T[name]), fmt(G[name])), label
        assert float(r["at grid pts %"]) < 1e-4, label
    assert by["reachability"]["% of best exact T"] == "100.00" and by["grid-dp"]["% of grid-dp return"] == "100.00"


def test_check_and_plot_commands(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert main(["run", "--solver", "ni-like", "--points", "60", "--out", str(run_dir), "--no-check"]) == 0
    assert main(["check", str(run_dir / "trajectory.csv")]) == 1     # collocation: 65 % over between points
    out = capsys.readouterr().out
    assert "at grid points" in out and "executable: no (tolerance 0.5 %)" in out
    assert main(["check", str(run_dir / "trajectory.csv"), "--tolerance", "100"]) == 0
    traj = pd.read_csv(run_dir / "trajectory.csv", comment="#")
    traj["sd"] *= 1.1
    traj.to_csv(tmp_path / "stale.csv", index=False)
    assert main(["check", str(tmp_path / "stale.csv")]) == 2     # its t no longer matches (s, sd)
    assert "row 3: t = " in capsys.readouterr().err
    traj = traj.drop(columns="t")
    traj.to_csv(tmp_path / "fast.csv", index=False)
    assert main(["check", str(tmp_path / "fast.csv"), "--tolerance", "100"]) == 1      # 10 % too fast: 290 %
    bad = traj.copy()
    bad.loc[5, "s"] = bad.loc[4, "s"]
    bad.to_csv(tmp_path / "bad.csv", index=False)
    assert main(["check", str(tmp_path / "bad.csv")]) == 2      # a clear error naming the row
    assert "row 7" in capsys.readouterr().err
    cmp_dir = tmp_path / "cmp"
    assert main(["compare", "--solvers", "nigm", "--points", "40", "--levels", "60", "--quiet", "--out", str(cmp_dir)]) == 0
    for f in (cmp_dir / "figures").iterdir():
        f.unlink()
    assert main(["plot", str(cmp_dir)]) == 0
    assert any((cmp_dir / "figures").iterdir())


def test_sweep_through_a_local_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    from totp_bench.experiments.executors import DaskPool
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        store = run_sweep(_jobs(3), tmp_path, DaskPool(cluster.scheduler_address), timeout=120, quiet=True)
    assert len(store.frame) == 3 and store.frame.status.eq("feasible").all()


def test_warm_up_runs_every_solver_on_the_head_of_the_problem(small_problem):
    """The timed runs exclude numba loading only if the warm-up solve itself works: on the first
    12 points every grid solver succeeds with a 12-point grid profile, none above grid-dp's."""
    import numpy as np
    from totp_bench.solvers import make_solver
    from conftest import grid_violations
    head = small_problem.head(12)
    assert head.N == 12 and head.disc.s.size == 12 and head.variant(torque="constant").N == 12
    np.testing.assert_array_equal(head.s, small_problem.s[:12])
    np.testing.assert_array_equal(head.m, small_problem.m[:12])
    sols = {name: make_solver(name, {"levels": 50}).solve(head) for name in ("grid-dp", "iavrl", "iql", "nigm")}
    assert {n: s.status for n, s in sols.items()} == {"grid-dp": "optimal", "iavrl": "feasible", "iql": "feasible",
                                                     "nigm": "feasible"}, {n: s.reason for n, s in sols.items()}
    best = sols["grid-dp"].sd.sum()
    for name, sol in sols.items():
        assert sol.sd.shape == (12,) and sol.extras["levels"] == 50, name
        assert grid_violations(head, sol.sd, 50) == [], name
        assert sol.sd.sum() <= best + 1e-9, name


def test_failed_rows_render_in_the_report(tmp_path):
    from totp_bench.experiments.jobs import failed_row
    from totp_bench.reports.report import sweep_report
    store = ResultStore(tmp_path)
    store.add(failed_row(Job("nigm", levels=60), "timed out after 1 s"), {})
    text = sweep_report(store.frame)
    assert "timed out after 1 s" in text and "527 x 60 grid" in text


def test_learning_curves_are_stored_as_their_change_points():
    """The step curve through the change points is the full curve at every episode."""
    import numpy as np
    from totp_bench.experiments.jobs import change_points
    ep = np.arange(0, 100, 5)
    ret = np.array([1, 1, 2, 2, 2, 5, 5, 3, 3, 3, 3, 8, 8, 8, 8, 8, 9, 9, 9, 9], float)
    e, r = change_points(ep, ret)
    assert len(e) == 7 and e[-1] == ep[-1]
    idx = np.searchsorted(e, ep, side="right") - 1
    np.testing.assert_array_equal(r[idx], ret)


def test_a_learning_curve_is_stored_beside_the_profile(tmp_path):
    """profiles/<key>.npz holds s, sd, mvc; profiles/<key>.curve.npz the curve (left out of the
    committed runs by .gitignore); arrays() gives both, and the profile alone without the curve."""
    import numpy as np
    from totp_bench.experiments.store import ResultStore
    store = ResultStore(tmp_path)
    arrays = {"s": np.linspace(0, 1, 5), "sd": np.ones(5), "curve_episode": np.arange(3), "curve_return": np.ones(3)}
    store.add({"key": "k1", "tag": "t", "job": "{}", "status": "feasible", "solver": "iql"}, arrays)
    with np.load(tmp_path / "profiles" / "k1.npz") as z:
        assert sorted(z.files) == ["s", "sd"]
    with np.load(tmp_path / "profiles" / "k1.curve.npz") as z:
        assert sorted(z.files) == ["curve_episode", "curve_return"]
    got = ResultStore(tmp_path).arrays("k1")
    assert all(np.array_equal(got[k], v) for k, v in arrays.items())
    (tmp_path / "profiles" / "k1.curve.npz").unlink()
    assert sorted(ResultStore(tmp_path).arrays("k1")) == ["s", "sd"]


def test_a_resumed_sweep_keeps_every_call_and_whole_counts(tmp_path):
    """sweep.json lists every call that wrote the folder (command line, start, end, commit, runs);
    the report's header shows them; count columns are whole numbers in results.csv ("0", not "0.0",
    also after a resume reads a column with blanks back); a failed run's reason is whole."""
    from totp_bench.reports.report import sweep_report
    run_sweep(_jobs(2), tmp_path, InProcess(), quiet=True, meta={"argv": ["compare", "first"]})
    long_reason = "x" * 300 + " end"
    bad = Job("nigm", discretisation="uniform", points=40, levels=10**9, tag="t")   # refused: a failed row
    store = run_sweep(_jobs(3) + [bad], tmp_path, InProcess(), quiet=True, meta={"argv": ["compare", "second"]})
    calls = store.read_meta()["calls"]
    assert [c["argv"] for c in calls] == [["compare", "first"], ["compare", "second"]]
    assert [c["ran"] for c in calls] == [2, 2] and all(c["start_utc"] <= c["end_utc"] for c in calls)
    header = sweep_report(store.frame, meta=store.read_meta())
    assert "`totp-bench compare first`" in header and "`totp-bench compare second`" in header
    text = (tmp_path / "results.csv").read_text()
    df = pd.read_csv(tmp_path / "results.csv", dtype=str, keep_default_na=False)
    assert set(df.points) == {"40"} and not any(v.endswith(".0") for v in df.grid_m)
    assert ".0," not in text.split("\n")[1].split("gsk_rb03a1")[0]
    failed = df[df.status == "failed"].reason.iloc[0]
    store.frame.loc[store.frame.status == "failed", "reason"] = long_reason
    assert long_reason in sweep_report(store.frame) and failed


# --- the local pool: persistent workers, the problems handed over, the long jobs first (issue 23) ----------
def _rows_by_run(store):
    cols = ["status", "execution_time", "return"]
    return store.frame.set_index(["solver", "torque"])[cols].astype(str).to_dict("index")


def test_jobs_run_the_learners_first_then_the_longest():
    """by_cost: the learners first (the longest, least predictable), then by estimated cost (solver
    kind x N x M, x episodes for a learner); equal estimates keep their order."""
    from totp_bench.experiments.jobs import by_cost, estimated_seconds
    j = lambda solver, **kw: Job(solver, discretisation="uniform", tag="t", **kw)  # noqa: E731
    jobs = [j("ni-like", points=40), j("nigm", points=40, levels=60), j("scp", points=40),
            j("iavrl", points=40, levels=60), j("iql", points=40, levels=60), j("scp", points=2000),
            j("nigm", points=40, levels=60, seed=1), j("iql", points=40, levels=60, overrides=(("max_episodes", 10),))]
    order = [(x.solver, x.points, dict(x.overrides)) for x in by_cost(jobs)]
    assert order == [("iql", 40, {}), ("iavrl", 40, {}), ("iql", 40, {"max_episodes": 10}), ("scp", 2000, {}),
                     ("scp", 40, {}), ("ni-like", 40, {}), ("nigm", 40, {}), ("nigm", 40, {})]
    assert [x.seed for x in by_cost(jobs) if x.solver == "nigm"] == [None, 1]      # as given
    assert estimated_seconds(j("nigm", points=40, levels=600)) > estimated_seconds(j("nigm", points=40, levels=60))
    assert estimated_seconds(j("scp", points=40, certify=0.5)) > estimated_seconds(j("scp", points=40))
    assert estimated_seconds(Job("no-such-solver")) == 0.0     # fails at once when it runs


def test_a_pool_hands_its_workers_the_problems_and_gives_the_rows_of_one_process(tmp_path):
    """Two workers run every job of the sweep (a worker per slot, kept across its jobs); one from
    the forkserver is handed each problem at its first job of it (never building it); the rows are
    those of the same sweep in one process, to the bit. Forkserver only here: this test process
    (an xdist worker) has other threads, where a fork may deadlock; the forked workers are tested in
    a fresh one-thread process (POOL_SCRIPT below), as a CLI sweep forks them."""
    fork = False
    from totp_bench.experiments.jobs import problem_for
    jobs = [Job(name, discretisation="uniform", points=40, levels=60, tag="t", torque=torque)
            for name in ("ni-like", "nigm", "reachability", "toppra") for torque in ("constant", "speed-dependent")
            if not (name == "toppra" and torque != "constant")]
    for job in jobs:
        problem_for(job)             # as validate_jobs does before a sweep
    one = run_sweep(jobs, tmp_path / "one", InProcess(), quiet=True)
    pool = LocalPool(2, fork=fork)
    two = run_sweep(jobs, tmp_path / "two", pool, timeout=120, quiet=True)
    assert len(two.frame) == len(jobs) and two.frame.status.isin(["optimal", "feasible"]).all()
    assert _rows_by_run(two) == _rows_by_run(one)
    t = pool.timings
    assert len(t) == len(jobs) and len({x["worker"] for x in t}) == 2 and all(x["forked"] == fork for x in t)
    handed = sorted(x["solver"] for x in t if x["handed_problem"])
    assert (handed == []) if fork else (1 <= len(handed) <= 4)   # two problems, each to each worker at most once
    assert all(x["job_seconds"] is not None and x["job_seconds"] <= x["wall_seconds"] for x in t)


POOL_SCRIPT = r'''
import json, os, sys
from totp_bench.experiments import executors
from totp_bench.experiments.jobs import Job, problem_for
real = executors.run_job

def run_job(job, check=True):          # forked workers inherit this: the job tagged "crash" kills its worker
    if job.tag == "crash":
        os._exit(3)
    return real(job, check)

if __name__ == "__main__":
    executors.run_job = run_job
    long = Job("iql", discretisation="uniform", points=40, levels=2000, tag="long",
               overrides=(("max_episodes", 50_000_000), ("patience", 0)))
    short = [Job("ni-like", discretisation="uniform", points=40, tag=t) for t in ("a", "crash", "b", "c")]
    jobs = short if sys.argv[1] == "crash" else [short[0], long]
    problem_for(short[0])
    pool = executors.LocalPool(2)
    assert executors.fork_safe()
    for job, row, _ in pool.run(jobs, timeout=float(sys.argv[2])):
        print(json.dumps({"tag": job.tag, "status": row["status"], "reason": row.get("reason", "")}), flush=True)
    print(json.dumps({"timings": pool.timings}), flush=True)
'''


def _pool_script(tmp_path, *args):
    import subprocess
    import sys
    script = tmp_path / "pool_script.py"
    script.write_text(POOL_SCRIPT)
    return subprocess.Popen([sys.executable, str(script), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_a_crash_costs_its_worker_and_the_sweep_goes_on(tmp_path):
    """In a process with one thread (a CLI sweep) the workers are forked; a job that kills its worker
    is a failed row ("crashed", exit code 3) and the jobs after it run on a new worker, from the
    forkserver (a timeout costs its worker the same way: test_forced_failure_is_a_failed_row...)."""
    proc = _pool_script(tmp_path, "crash", "60")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    lines = [json.loads(ln) for ln in out.splitlines()]
    rows = {x["tag"]: x for x in lines[:-1]}
    timings = lines[-1]["timings"]
    assert rows["crash"]["status"] == "failed" and "the run crashed (exit code 3)" in rows["crash"]["reason"]
    assert all(rows[t]["status"] == "feasible" for t in "abc"), rows
    assert timings[0]["forked"] and not all(x["forked"] for x in timings)   # forked; one started after the crash
    assert [x["job_seconds"] is None for x in timings].count(True) == 1


def test_the_forked_workers_of_a_killed_sweep_die_with_it(tmp_path):
    """SIGKILL of a --jobs sweep (no finally runs): its forked workers end too, the one computing
    (killed by the Reaper) and the idle one (its end of file): a forked worker closes its copies of
    the parent's pipe ends, or neither would see the parent die."""
    import signal
    psutil = pytest.importorskip("psutil")
    proc = _pool_script(tmp_path, "long", "600")
    try:
        first = json.loads(proc.stdout.readline())          # ni-like done; iql computing, the other worker idle
        assert first["tag"] == "a" and first["status"] == "feasible", first
        kids = psutil.Process(proc.pid).children(recursive=True)
        assert len(kids) == 3                                # the Reaper and two forked workers
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        _, alive = psutil.wait_procs(kids, timeout=15)
        assert not alive, [" ".join(p.cmdline())[:80] for p in alive]
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
