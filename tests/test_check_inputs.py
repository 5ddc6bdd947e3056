"""`totp-bench check` on hostile files (issue 19): each is refused with one line on stderr naming
the file and the field or row, exit 2, no traceback, before the IK where the input alone tells;
and the header of the trajectory files: check's defaults, refused contradictions, the tolerance."""


import numpy as np
import pandas as pd
import pytest

from totp_bench.cli import main
from totp_bench.evaluation.trajectory import parse_header, trajectory_columns


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A certified run (interpolation, 40 uniform points, 0.5 %): trajectory.csv and the 1 kHz file."""
    out = tmp_path_factory.mktemp("chk") / "run"
    assert main(["run", "--solver", "reachability", "--points", "40", "--scheme", "interpolation",
                 "--certify", "0.5", "--no-progress", "--out", str(out)]) == 0
    return out


def _split(f):
    lines = f.read_text().splitlines(keepends=True)
    head = "".join(ln for ln in lines if ln.startswith("#"))
    return head, pd.read_csv(f, comment="#")


def _write(tmp, name, df, head=""):
    p = tmp / name
    p.write_text(head + df.to_csv(index=False))
    return p


def grid(run, tmp, edit, keep_header=True, name="edited.csv"):
    head, df = _split(run / "trajectory.csv")
    return _write(tmp, name, edit(df), head if keep_header else "")


def ctrl(run, tmp, edit, head_edit=lambda h: h):
    head, df = _split(run / "trajectory_1000hz.csv")
    return _write(tmp, "ctrl.csv", edit(df), head_edit(head))


def first_row(run):
    """Line of the first data row of trajectory.csv: after the header and the column names."""
    return sum(ln.startswith("#") for ln in (run / "trajectory.csv").read_text().splitlines()) + 2


def _off(df, row, col, by):
    df = df.copy()
    df.loc[row, col] += by
    return df


def _big(run, tmp):
    n = 150_001
    sd = np.ones(n)
    sd[[0, -1]] = 0.0
    p = tmp / "big.csv"
    pd.DataFrame({"s": np.linspace(0.0, 1.0, n), "sd": sd}).to_csv(p, index=False)
    return [str(p)]


def _duplicate(run, tmp):
    head, df = _split(run / "trajectory.csv")
    text = df.to_csv(index=False).replace("q_2,", "q_1,", 1)
    p = tmp / "dup.csv"
    p.write_text(head + text)
    return [str(p)]


same = lambda df: df  # noqa: E731
no_q = lambda *cols: (lambda df: df.drop(columns=list(cols)))  # noqa: E731

# case: (argv from (run_dir, tmp), what the one stderr line must hold; "{row}" = first_row + k)
CASES = {
    "6-joint file, header, --robot xarm7": (
        lambda r, t: [str(r / "trajectory.csv"), "--robot", "xarm7"],
        "made for robot gsk_rb03a1 (its header), not xarm7 (--robot)"),
    "6-joint file without header, --robot xarm7": (
        lambda r, t: [str(grid(r, t, same, keep_header=False)), "--robot", "xarm7"],
        "columns q_* of 6 joints, robot xarm7 has 7: missing q_7"),
    "controller file whose t starts at 1 s": (
        lambda r, t: [str(ctrl(r, t, lambda df: df.assign(t=df.t + 1.0)))],
        "row {row0}: t = 1 s: a trajectory starts at t = 0"),
    "150,001 rows, beyond MAX_POINTS": (_big, "150001 rows: a grid file takes at most 100000 points"),
    "q_1 1 rad off the path": (
        lambda r, t: [str(grid(r, t, lambda df: _off(df, 7, "q_1", 1.0)))],
        "row {row7}: q_1 = "),
    "q_1 1 rad off, no header": (
        lambda r, t: [str(grid(r, t, lambda df: _off(df, 7, "q_1", 1.0), keep_header=False))],
        "row 9: q_1 = "),
    "another path's file, no header": (
        lambda r, t: [str(grid(r, t, same, keep_header=False)), "--path", "gsk_rb03a1_polyline"],
        "not a trajectory of robot gsk_rb03a1 on path gsk-u-polyline"),
    "only q_1..q_3 of 6 joints": (
        lambda r, t: [str(grid(r, t, no_q("q_4", "q_5", "q_6")))],
        "columns q_* of 3 joints, robot gsk_rb03a1 has 6: missing q_4, q_5, q_6"),
    "a q_7 on a 6-joint robot": (
        lambda r, t: [str(grid(r, t, lambda df: df.assign(q_7=0.0)))], "column 'q_7': robot gsk_rb03a1 has 6 joints"),
    "duplicate column names": (_duplicate, "column 'q_1' appears twice (columns 5 and 6)"),
    "q not a number": (lambda r, t: [str(grid(r, t, lambda df: _nan(df, 3, "q_2")))],
                       "row {row3}: column 'q_2' is not a finite number"),
    "a row cut from a file with a header": (lambda r, t: [str(grid(r, t, lambda df: df.drop(index=5)))],
                                            "header: rows "),
    "--torque against the header": (lambda r, t: [str(r / "trajectory.csv"), "--torque", "constant"],
                                    "made for torque speed-dependent (its header), not constant (--torque)"),
    "--friction against the header": (lambda r, t: [str(r / "trajectory.csv"), "--friction", "none"],
                                      "made for friction full (its header), not none (--friction)"),
    "--scheme against the header": (lambda r, t: [str(r / "trajectory.csv"), "--scheme", "collocation"],
                                    "made for scheme interpolation (its header), not collocation (--scheme)"),
    "--path against the header": (lambda r, t: [str(r / "trajectory.csv"), "--path", "gsk_rb03a1_polyline"],
                                  "made for path stadium-100x200 (its header), not gsk-u-polyline (--path)"),
    "a header torque mode that does not exist": (
        lambda r, t: [str(_header_edit(grid(r, t, same), "# torque: speed-dependent", "# torque: bogus"))],
        "header: torque 'bogus': expected one of"),
    "a controller file at another rate than its header's": (
        lambda r, t: [str(ctrl(r, t, same, lambda h: h.replace("# rate_hz: 1000", "# rate_hz: 500")))],
        "header: rate_hz 500, but t is spaced at 1000 Hz"),
}


def _nan(df, row, col):
    df = df.copy()
    df[col] = df[col].astype(object)
    df.loc[row, col] = "x"
    return df


def _header_edit(p, old, new):
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new))
    return p


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_hostile_file_is_one_line_and_exit_2(case, run_dir, tmp_path, capsys, monkeypatch):
    build, expected = CASES[case]
    argv = build(run_dir, tmp_path)
    r0 = first_row(run_dir)
    expected = expected.format(row0=r0, row3=r0 + 3, row7=r0 + 7)
    if "150,001" in case:   # refused before any IK (it once took 19 s to check, then exit 1)
        from totp_bench.model.path import CartesianPath, SplinePath

        def no_ik(*a, **k):
            raise AssertionError("the path's IK ran before the row count was checked")
        for cls in (CartesianPath, SplinePath):
            monkeypatch.setattr(cls, "evaluate", no_ik)
    assert main(["check", *argv]) == 2, case
    captured = capsys.readouterr()
    err = captured.err
    assert err.startswith(f"totp-bench: error: {argv[0]}: ") and err.count("\n") == 1, err
    assert expected in err and "Traceback" not in err, err
    assert captured.out == ""


# --- the header: what check takes from it -------------------------------------------------------
def test_the_header_says_what_made_the_file_and_pandas_reads_past_it(run_dir):
    for name, kind in (("trajectory.csv", "grid"), ("trajectory_1000hz.csv", "samples")):
        text = (run_dir / name).read_text().splitlines()
        comments = [ln[1:].strip() for ln in text if ln.startswith("#")]
        h = parse_header(comments)
        df = pd.read_csv(run_dir / name, comment="#")
        assert list(df.columns) == trajectory_columns(6) and h["rows"] == str(len(df))
        summary = pd.read_csv(run_dir / "summary.csv").iloc[0]
        assert h["kind"] == kind and h["robot"] == "gsk_rb03a1" and h["path"] == "stadium-100x200"
        assert (h["torque"], h["friction"], h["scheme"], h["solver"]) == ("speed-dependent", "full", "interpolation",
                                                                          "reachability")
        assert h["points"] == str(summary.final_points) and h["initial_points"] == "40"
        assert (h["rate_hz"], h["tolerance_pct"], h["certified"]) == ("1000", "0.5", "yes")
        assert h["joints"] == ", ".join(f"joint_{j}" for j in range(1, 7)) and "tau and tau_max N m" in h["units"]


def test_check_takes_robot_limits_scheme_and_tolerance_from_the_header(run_dir, capsys):
    """The run certified the file within 0.5 % (interpolation): check agrees with no option (the
    old default, 1e-4 % and collocation, rejected it), and names the tolerance it used."""
    assert main(["check", str(run_dir / "trajectory.csv")]) == 0
    out = capsys.readouterr().out
    assert "scheme interpolation" in out and "tolerance 0.5 % (the file's)" in out
    assert out.splitlines()[-1].endswith("; executable: yes (tolerance 0.5 %)")
    assert main(["check", str(run_dir / "trajectory.csv"), "--tolerance", "1e-4", "--rate", "2000"]) == 1
    out = capsys.readouterr().out
    assert "at 2000 Hz (given)" in out and out.splitlines()[-1].endswith("executable: no (tolerance 0.0001 %)")
    assert main(["check", str(run_dir / "trajectory_1000hz.csv")]) == 0
    assert capsys.readouterr().out.splitlines()[-1].endswith("; executable: yes (tolerance 0.5 %)")


def test_a_file_without_header_keeps_working_and_says_what_it_assumed(run_dir, tmp_path, capsys):
    p = grid(run_dir, tmp_path, same, keep_header=False)
    assert main(["check", str(p), "--scheme", "interpolation"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.endswith("executable: yes (tolerance 0.5 %) [no header: assumed robot gsk_rb03a1, path "
                         "stadium-100x200, torque speed-dependent, friction full]")
    only_s = pd.read_csv(p)[["s", "sd"]]     # another tool's file: no q to compare
    only_s.to_csv(tmp_path / "s.csv", index=False)
    assert main(["check", str(tmp_path / "s.csv"), "--scheme", "interpolation"]) == 0
    assert "the file has no q columns" in capsys.readouterr().out
