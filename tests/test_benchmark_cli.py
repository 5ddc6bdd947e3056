"""`totp-bench benchmark`: a 4-instance set end to end (in-process), resumed; bad set files as one
line naming the instance and the field (exit 2); the shipped sets."""

import json

import pandas as pd
import pytest

from totp_bench import locations
from totp_bench.cli import main
from totp_bench.experiments.testset import load_set, set_names

SHIPPED = ("arms", "grid", "hard", "paper", "scale")
MINI = """
[set]
description = "four small instances of the reference arm"
time_limit = 60
[[instances]]
name = "gsk-{torque}-{points}"
torque = ["constant", "speed-dependent"]
points = [30, 40]
discretisation = "uniform"
note = "small grids: the reference case on 30 and 40 points"
"""


def _write(tmp_path, text, name="mini.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_a_four_instance_set_end_to_end(tmp_path, capsys):
    src = _write(tmp_path, MINI)
    out = tmp_path / "bench"
    args = ["benchmark", str(src), "--solvers", "reachability,ni-like,grid-dp", "--out", str(out), "--quiet",
            "--in-process"]
    assert main(args) == 0
    for name in ("results.csv", "runs.csv", "summary.csv", "report.md", "profile_time.png", "profile_gap.png"):
        assert (out / name).is_file(), name
    assert not (out / "profiles").exists()            # a benchmark keeps rows, not profiles
    runs = pd.read_csv(out / "runs.csv")
    assert len(runs) == 12 and set(runs["solver"]) == {"reachability", "ni-like", "grid-dp"}
    summary = pd.read_csv(out / "summary.csv").set_index("solver")
    assert summary.loc["reachability", "correct_pct"] == 100.0     # it is the reference, certified on each
    assert summary.loc["reachability", "gap_shgeom"] == 0.0
    assert (summary["success_pct"] == 100.0).all()
    assert summary.loc["grid-dp", "correct_pct"] == 0.0            # the grid's own floor: above 1e-4
    assert summary["time_slowdown"].min() == 1.0
    # every solver is compared with the same references: grid-dp and ni-like are slower paths, not faster
    assert (runs.loc[runs["solver"] != "reachability", "gap"] > 1e-4).all()
    report = (out / "report.md").read_text(encoding="utf-8")
    heads = ["## Description", "## Solvers", "## Settings", "## CPU info", "## Known limitations",
             "## Results by settings", "## Results by metric", "### Performance profiles", "## Per-instance results"]
    at = [report.index(h) for h in heads]
    assert at == sorted(at)
    assert "four small instances" in report and "gsk-speed-dependent-40" in report
    rows = len(pd.read_csv(out / "results.csv"))
    assert rows == 12                                  # reachability's runs are the references: no extra run
    assert main(args) == 0                             # resumed: nothing runs again
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["skipped_done"] == 12 and len(meta["calls"]) == 2
    assert len(pd.read_csv(out / "results.csv")) == rows


def test_from_python_the_reference_runs_even_when_reachability_is_not_scored(tmp_path):
    import totp_bench as tb
    src = _write(tmp_path, MINI.replace('points = [30, 40]', 'points = 30'))
    out = tmp_path / "b"
    bench = tb.benchmark(str(src), solvers=["ni-like"], out=out)       # in this process: jobs 1, no timeout
    assert bench.folder == out and list(bench.summary["solver"]) == ["ni-like"]
    assert bench.references["proven"].all() and len(bench.runs) == 2
    res = pd.read_csv(out / "results.csv")
    assert sorted(res["solver"]) == ["ni-like", "ni-like", "reachability", "reachability"]
    assert set(pd.read_csv(out / "runs.csv")["solver"]) == {"ni-like"}
    assert "reachability's certified optimum on 2 of them" in (out / "report.md").read_text()
    with pytest.raises(tb.TotpError, match="overrides for 'socp'"):
        tb.benchmark(str(src), solvers=["ni-like"], out=out, overrides={"socp": {"clarabel_tol": 1e-6}})


@pytest.mark.parametrize("edit, words", [
    (('torque = ["constant", "speed-dependent"]', 'torque = ["constant", "fast"]'),
     ["instances[0] 'gsk-fast-30'", "torque = 'fast'", "must be one of"]),
    (('points = [30, 40]', 'points = [30, 2]'), ["instances[0] 'gsk-constant-2'", "points = 2", "whole number"]),
    (('note = ', 'colour = "red"\nnote = '), ["instances[0] 'gsk-{torque}-{points}'", "colour: unknown field"]),
    (('discretisation = "uniform"', 'discretisation = "uniform"\nexpect = "infeasible"'),
     ["instances[0] 'gsk-constant-30'", "needs infeasible_at"]),
    (('description = "four small instances of the reference arm"', ''), ["[set] description: required"]),
    (('name = "gsk-{torque}-{points}"', 'name = "gsk"'), ["instances[0] 'gsk'", "already used by instances[0]"]),
    (('name = "gsk-{torque}-{points}"', 'name = "gsk-{speed}"'), ["{speed} is not an instance field"]),
])
def test_a_bad_set_file_is_one_line_naming_the_instance_and_field(tmp_path, capsys, edit, words):
    src = _write(tmp_path, MINI.replace(*edit))
    assert main(["benchmark", str(src), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("totp-bench: error: ")
    assert str(src) in err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "o").exists()


def test_an_instance_that_does_not_build_is_named_before_any_run(tmp_path, capsys):
    src = _write(tmp_path, MINI.replace('discretisation = "uniform"', 'discretisation = "uniform"\npath = "nowhere"'))
    assert main(["benchmark", str(src), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "instance 'gsk-constant-30'" in err and "nowhere" in err
    assert not (tmp_path / "o" / "results.csv").exists()


def test_bad_options(tmp_path, capsys):
    src = _write(tmp_path, MINI)
    for extra, words in ((["--settings", "fast"], "--settings 'fast'"), (["--solvers", "nope"], "nope"),
                         (["--set", "levels=100"], "--set levels"), (["--set", "colour=1"], "--set colour")):
        assert main(["benchmark", str(src), "--out", str(tmp_path / "o"), *extra]) == 2
        assert words in capsys.readouterr().err
    assert main(["benchmark"]) == 2
    assert "name a test set" in capsys.readouterr().err
    assert main(["benchmark", "no-such-set"]) == 2
    assert "test set 'no-such-set' not found" in capsys.readouterr().err


def test_the_shipped_sets(capsys):
    assert set(SHIPPED) <= set(set_names())
    sets = {name: load_set(name) for name in SHIPPED}
    assert sum(len(s) for s in sets.values()) >= 80
    for s in sets.values():
        assert s.description
        for inst in s.instances:     # every robot and path is shipped (building them all is the benchmark's job)
            assert locations.find("robots", inst.robot) is not None, (s.name, inst.name)
            assert inst.path is None or locations.find("paths", inst.path) is not None, (s.name, inst.name)
    hard = sets["hard"]
    assert any(i.expect == "infeasible" for i in hard.instances)
    assert main(["benchmark", "--list"]) == 0
    out = capsys.readouterr().out
    for name in SHIPPED:
        assert f"{name}: {len(sets[name])} instances" in out


def test_a_set_on_the_search_path_shadows_nothing_and_is_listed(tmp_path, monkeypatch, capsys):
    (tmp_path / "test-sets").mkdir()
    _write(tmp_path / "test-sets", MINI, "lab.toml")
    monkeypatch.setenv("TOTP_BENCH_HOME", str(tmp_path))
    assert "lab" in set_names() and len(load_set("lab")) == 4
    assert main(["benchmark", "--list"]) == 0
    assert "lab: 4 instances" in capsys.readouterr().out
