"""Sweep results on disk: results.csv (long format, one row per run, written whole after every
finished run: temporary file + rename), profiles/<key>.npz (the profile arrays of each run: s,
sd, mvc) and profiles/<key>.curve.npz (its learning curve, where it has one: the bulk of a
learner sweep, 7 of 7.7 MB in the reference reproduce run, kept apart so that a committed run can
leave it out; .gitignore does). Resuming: keys already in results.csv are skipped unless rerun is
asked for.

Several sweeps may write one folder at once (two `compare` with other solvers and the same
--out): every write of results.csv is a read-merge-write under an exclusive lock (fcntl.flock)
on the folder's lock file `.results.lock`, so each adds its rows to the others' and none is lost."""

import contextlib
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import atomic_open, write_frame
from ..evaluation.run import SUMMARY_COLUMNS
from ..locations import file_kind, open_regular
from .results_file import COUNTS, read_results

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock (one writer per folder)
    fcntl = None

CURVE = "curve_"   # arrays named curve_* (the learning curve) go to profiles/<key>.curve.npz
META_COLUMNS = ["key", "tag", "job", "settings", "versions", "finished_utc"]
COLUMNS = SUMMARY_COLUMNS + META_COLUMNS
LOCK = ".results.lock"

__all__ = ["COLUMNS", "META_COLUMNS", "ResultStore", "read_results"]


def whole_counts(frame: pd.DataFrame) -> pd.DataFrame:
    """The count columns (seed, points, episodes: results_file.COUNTS) written as whole numbers:
    "0", never "0.0" (a column read back with a blank cell becomes float in pandas)."""
    frame = frame.copy()
    for col in COUNTS:
        if col in frame:
            num = pd.to_numeric(frame[col], errors="coerce")
            whole = np.isfinite(num) & (num % 1 == 0)
            frame[col] = [str(int(v)) if w else ("" if pd.isna(c) else c)
                          for c, v, w in zip(frame[col], num, whole)]
    return frame


def _stamp(path: Path):
    """What identifies one version of a file (a rename makes a new inode), or None if absent."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


class ResultStore:
    def __init__(self, outdir):
        self.outdir = Path(outdir)
        self.csv = self.outdir / "results.csv"
        self.profiles = self.outdir / "profiles"
        self.frame, self._seen = pd.DataFrame(columns=COLUMNS), None
        self.reload()

    @contextlib.contextmanager
    def _locked(self):
        """The folder's lock held (exclusive) for a read-merge-write of results.csv."""
        if fcntl is None:
            yield
            return
        self.outdir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.outdir / LOCK, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)   # releases the lock

    def reload(self):
        """Read results.csv again if another writer changed it since this store read or wrote it:
        its rows, plus the rows of this store not there (none is lost)."""
        stamp = _stamp(self.csv)
        if stamp is None or stamp == self._seen:
            return
        disk = read_results(self.csv)
        mine = self.frame[~self.frame["key"].astype(str).isin(set(disk["key"].astype(str)))] if len(self.frame) else self.frame
        self.frame = disk if not len(mine) else pd.concat([disk, mine], ignore_index=True)
        self._seen = stamp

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
        with self._locked():
            self.reload()                      # the rows other writers added meanwhile
            keep = self.frame[self.frame["key"].astype(str) != str(row["key"])] if len(self.frame) else self.frame
            frame = new if not len(keep) else pd.concat([keep, new], ignore_index=True)
            self.frame = whole_counts(frame.sort_values(["tag", "job"], kind="stable", ignore_index=True))
            write_frame(self.csv, self.frame)
            self._seen = _stamp(self.csv)

    def arrays(self, key: str) -> dict:
        """The arrays of a run: its profile and, where present, its learning curve."""
        out = {}
        for p in (self.profiles / f"{key}.npz", self.profiles / f"{key}.curve.npz"):
            if file_kind(p) != "missing":
                with open_regular(p, what="profile file") as fh, np.load(fh) as z:
                    out.update({k: z[k] for k in z.files})
        return out

    def write_meta(self, meta: dict):
        with atomic_open(self.outdir / "sweep.json", "w") as fh:
            json.dump(meta, fh, indent=1, default=str)

    def read_meta(self) -> dict:
        """sweep.json, or {} if there is none (or it is not a JSON object)."""
        path = self.outdir / "sweep.json"
        if file_kind(path) != "a regular file":
            return {}
        try:
            with open_regular(path, what="sweep file") as fh:
                meta = json.load(fh)
        except (OSError, ValueError):
            return {}
        return meta if isinstance(meta, dict) else {}

    def begin_call(self, call: dict) -> int:
        """Record one call of a sweep writing this folder (its command line, start, commit, job
        counts) in sweep.json's "calls", after the calls before it (a resumed sweep keeps the
        history); the other keys describe the latest call. Returns the call's index."""
        with self._locked():
            meta = self.read_meta()
            calls = list(meta.get("calls", []))
            calls.append(call)
            self.write_meta({**{k: v for k, v in call.items() if k != "argv"}, "argv": call.get("argv"),
                             "calls": calls})
        return len(calls) - 1

    def end_call(self, index: int, **fields):
        """The end of call `index` (begin_call): its end time and how many runs it finished."""
        with self._locked():
            meta = self.read_meta()
            calls = list(meta.get("calls", []))
            if 0 <= index < len(calls):
                calls[index] = {**calls[index], **fields}
            self.write_meta({**meta, "calls": calls})
