"""Reading a sweep's results.csv, checked whole: a file that is not one (not a regular file, NUL
bytes, not CSV, a column missing, text in a number column, a negative point count, a job that is
not a JSON object of job fields) is one TotpError naming the file, the row and the column, so
that neither `plot` nor a resumed sweep meets it later as a traceback."""

import dataclasses
import io
import json

import numpy as np
import pandas as pd

from ..errors import TotpError
from ..evaluation.run import SUMMARY_COLUMNS
from ..locations import open_regular
from .jobs import Job

# The columns every results.csv has had since the first one (results/scaling keeps one of those):
# key, status and solver first (the ones a resumed sweep needs), then the paper's summary columns.
REQUIRED = ["key", "status", "solver"] + [c for c in SUMMARY_COLUMNS[:SUMMARY_COLUMNS.index("reason") + 1]
                                          if c not in ("status", "solver")] + ["tag", "job"]
COUNTS = {"points": 1, "grid_m": 1, "final_points": 1, "initial_points": 1,     # whole numbers >= the bound
          "seed": 0, "first_success_episode": 0, "convergence_episode": 0, "certify_rounds": 0,
          "best_exploitation_episode": 0}
NUMBERS = ("execution_time", "return", "computation_time", "max_violation_pct", "max_grid_violation_pct",
           "build_time", "solve_time", "check_rate_hz", "certify_tolerance_pct", "execution_time_uncertified",
           "load_time", "best_exploitation_return",
           # the closed-loop execution (compare --execute); settling and completion may be inf (not settled)
           "exec_path_error_max_mm", "exec_path_error_nominal_mm", "exec_path_error_rms_mm",
           "exec_orientation_error_max_deg", "exec_saturated_share", "exec_worst_demand_pct", "exec_settling_time",
           "exec_completion_time", "exec_rate_hz")
JOB_FIELDS = {f.name for f in dataclasses.fields(Job)}


def _refuse(csv, why: str):
    return TotpError(f"{csv}: not a results file ({why}); move it away or use another --out")


def _first_bad_number(frame: pd.DataFrame, col: str):
    """(row index, why) of the first cell of a number column that is not a number (or, in a
    count column, not a whole number >= its bound); None if every cell is valid or empty."""
    text = frame[col].astype(str).str.strip()
    given = text != ""
    num = pd.to_numeric(text.where(given), errors="coerce")
    bad = given & num.isna() & ~text.str.lower().isin(["nan", "+nan", "-nan"])
    if bad.any():
        return int(np.argmax(bad.to_numpy())), "is not a number"
    if col in COUNTS:
        whole = np.isfinite(num) & (num % 1 == 0) & (num >= COUNTS[col])
        bad = given & ~whole
        if bad.any():
            return int(np.argmax(bad.to_numpy())), f"must be a whole number >= {COUNTS[col]}"
    return None


def _job_problem(text: str) -> str:
    try:
        job = json.loads(text)
    except ValueError:
        return "is not JSON"
    if not isinstance(job, dict):
        return "is not a JSON object"
    unknown = sorted(set(job) - JOB_FIELDS)
    if unknown:
        return f"has the unknown job field {unknown[0]!r}"
    return ""


def check_frame(frame: pd.DataFrame, csv):
    """Raise at the first column missing or the first cell that is not valid (module docstring);
    `frame` is the file read as text (dtype str)."""
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise _refuse(csv, f"no {missing[0]!r} column")
    keys = frame["key"].astype(str)
    for col in ("status", "solver"):
        empty = frame[col].astype(str).str.strip() == ""
        if empty.any():
            i = int(np.argmax(empty.to_numpy()))
            raise _refuse(csv, f"row {i + 1} (key {keys[i]}): empty {col!r}")
    for col in (c for c in (*COUNTS, *NUMBERS) if c in frame.columns):
        bad = _first_bad_number(frame, col)
        if bad is not None:
            i, why = bad
            raise _refuse(csv, f"row {i + 1} (key {keys[i]}), column {col!r}: {frame[col][i]!r} {why}")
    for i, text in enumerate(frame["job"].astype(str)):
        why = _job_problem(text)
        if why:
            raise _refuse(csv, f"row {i + 1} (key {keys[i]}), column 'job': {text[:60]!r} {why}")


def read_results(csv) -> pd.DataFrame:
    """results.csv as a frame (numbers as numbers where a column holds only numbers), checked
    (check_frame). A row without a key (the partial last line of a file cut short) is dropped: it
    is not a finished run."""
    with open_regular(csv, TotpError, "results file") as fh:
        data = fh.read()
    nul = data.find(b"\0")
    if nul >= 0:
        raise _refuse(csv, f"a NUL byte at byte {nul}")
    try:
        text = pd.read_csv(io.BytesIO(data), dtype=str, keep_default_na=False)
        frame = pd.read_csv(io.BytesIO(data), dtype={"key": str}, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise _refuse(csv, " ".join(str(exc).split())) from None
    if "key" in text.columns:
        whole = (text["key"].str.len() > 0).to_numpy()
        text, frame = text[whole].reset_index(drop=True), frame[whole].reset_index(drop=True)
    check_frame(text, csv)
    return frame
