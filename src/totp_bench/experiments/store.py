"""Sweep results on disk: results.csv (long format, one row per run, written whole after every
finished run: temporary file + rename), profiles/<key>.npz (the profile arrays of each run: s,
sd, mvc) and profiles/<key>.curve.npz (its learning curve, where it has one: the bulk of a
learner sweep, 7 of 7.7 MB in the reference reproduce run, kept apart so that a committed run can
leave it out; .gitignore does). Resuming: keys already in results.csv are skipped unless rerun is
asked for."""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import TotpError
from ..evaluation.run import SUMMARY_COLUMNS
from ..atomic import atomic_open, write_frame

CURVE = "curve_"   # arrays named curve_* (the learning curve) go to profiles/<key>.curve.npz
META_COLUMNS = ["key", "tag", "job", "settings", "versions", "finished_utc"]
COLUMNS = SUMMARY_COLUMNS + META_COLUMNS


def read_results(csv: Path) -> pd.DataFrame:
    """results.csv as a frame; a file that is not one (empty, binary, no key or status column) is
    a TotpError naming it, in one line. A row without a key (the partial last line of a file cut
    short) is dropped: it is not a finished run."""
    try:
        frame = pd.read_csv(csv, dtype={"key": str}, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise TotpError(f"{csv}: not a results file ({' '.join(str(exc).split())}); move it away or use "
                        "another --out") from None
    missing = [c for c in ("key", "status", "solver") if c not in frame.columns]
    if missing:
        raise TotpError(f"{csv}: not a results file (no {missing[0]!r} column); move it away or use another --out")
    return frame[frame["key"].astype(str).str.len() > 0].reset_index(drop=True)


class ResultStore:
    def __init__(self, outdir):
        self.outdir = Path(outdir)
        self.csv = self.outdir / "results.csv"
        self.profiles = self.outdir / "profiles"
        self.frame = read_results(self.csv) if self.csv.exists() else pd.DataFrame(columns=COLUMNS)

    @property
    def done(self) -> set:
        return set(self.frame["key"].astype(str)) if len(self.frame) else set()

    @property
    def done_ok(self) -> set:
        """Keys of the rows that did not fail (a rerun retries failed rows)."""
        if not len(self.frame):
            return set()
        return set(self.frame.loc[self.frame["status"].astype(str) != "failed", "key"].astype(str))

    def add(self, row: dict, arrays: dict):
        for suffix, part in (("", {k: v for k, v in arrays.items() if not k.startswith(CURVE)}),
                             (".curve", {k: v for k, v in arrays.items() if k.startswith(CURVE)})):
            if part:
                self.profiles.mkdir(parents=True, exist_ok=True)
                with atomic_open(self.profiles / f"{row['key']}{suffix}.npz", "wb") as fh:
                    np.savez_compressed(fh, **{k: np.asarray(v) for k, v in part.items()})
        new = pd.DataFrame([{c: row.get(c, "") for c in COLUMNS}], columns=COLUMNS)
        keep = self.frame[self.frame["key"].astype(str) != str(row["key"])] if len(self.frame) else self.frame
        frame = new if not len(keep) else pd.concat([keep, new], ignore_index=True)
        self.frame = frame.sort_values(["tag", "job"], kind="stable", ignore_index=True)
        write_frame(self.csv, self.frame)

    def arrays(self, key: str) -> dict:
        """The arrays of a run: its profile and, where present, its learning curve."""
        out = {}
        for p in (self.profiles / f"{key}.npz", self.profiles / f"{key}.curve.npz"):
            if p.exists():
                with np.load(p) as z:
                    out.update({k: z[k] for k in z.files})
        return out

    def write_meta(self, meta: dict):
        with atomic_open(self.outdir / "sweep.json", "w") as fh:
            json.dump(meta, fh, indent=1, default=str)
