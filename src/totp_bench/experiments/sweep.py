"""Run a list of jobs through an executor into a ResultStore, with a progress bar."""

import datetime as _dt
import errno
import threading
import time

from tqdm import tqdm

from ..errors import TotpError
from ..provenance import provenance
from .store import ResultStore


def utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


class Ticker:
    """The sweep's progress bar kept alive between finished runs: every EVERY seconds without a
    finished run (a warm-up loading compiled code, a long solve) a thread refreshes the bar with
    how long the sweep has waited, so no stretch of more than a few seconds shows nothing."""
    EVERY = 1.0

    def __init__(self, bar, todo):
        self.bar, self.last = bar, time.monotonic()
        self.label = "running"
        self._stop = threading.Event()
        self._thread = None
        if not bar.disable:
            self._thread = threading.Thread(target=self._tick, name="sweep progress", daemon=True)
            self._thread.start()

    def _tick(self):
        while not self._stop.wait(self.EVERY):
            waited = time.monotonic() - self.last
            if waited >= 2.0:
                self.bar.set_postfix_str(f"{self.label}, {waited:.0f} s since the last finished run "
                                         "(loading compiled code or solving)")

    def done(self, job, row):
        self.last = time.monotonic()
        self.label = f"last: {job.solver} {row.get('status', '')}"
        self.bar.set_postfix_str(self.label)
        self.bar.update(1)

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


def run_sweep(jobs, outdir, executor, timeout=None, rerun=False, quiet=False, meta=None,
              keep_failed=False, keep_arrays=True, on_row=None) -> ResultStore:
    """Run the jobs not yet done: a row in results.csv counts as done unless rerun; a failed row
    only with keep_failed (by default a rerun retries it). keep_arrays=False: the rows only, no
    profiles/ (a benchmark scores rows; its profiles at N = 100,000 would be megabytes each).
    on_row(store, job): called after each finished run is written (the figures of a solver whose
    runs are all in: reports/early_figures.py); it must not raise. Interrupted (Ctrl-C, SIGINT): the
    executor stops its runs and a KeyboardInterrupt says how many rows results.csv keeps."""
    try:
        store = ResultStore(outdir)
        done = set() if rerun else (store.done if keep_failed else store.done_ok)
        todo, seen = [], set()
        for j in jobs:
            k = j.key()
            if k not in done and k not in seen:
                todo.append(j)
                seen.add(k)
        prov = provenance()
        call = store.begin_call({"provenance": prov, "commit": prov.get("commit", ""), "start_utc": utc_now(),
                                 "executor": executor.name, "timeout": timeout, "jobs": len(jobs),
                                 "skipped_done": len(jobs) - len(todo), **(meta or {})})
    except BaseException:     # a results folder that cannot be read or written: the executor's workers end too
        executor.close()
        raise
    bar = tqdm(total=len(todo), disable=quiet or not todo, unit="run", dynamic_ncols=True)
    finished = 0
    results = executor.run(todo, timeout)
    ticker = Ticker(bar, todo)
    try:
        for job, row, arrays in results:
            store.add(row, arrays if keep_arrays else {})
            finished += 1
            ticker.done(job, row)
            if on_row is not None:
                on_row(store, job)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(f"{finished} of {len(todo)} run(s) finished, kept in {store.csv}; the same "
                                "command runs the others") from None
    except OSError as exc:   # a failed write (a full disk): results.csv stays as it was before this row
        hint = "free space and " if exc.errno in (errno.ENOSPC, errno.EDQUOT) else ""
        raise TotpError(f"{exc.filename or store.outdir}: {' '.join(str(exc.strerror or exc).split())}; "
                        f"{store.csv} keeps the {finished} run(s) finished before it (of {len(todo)}); {hint}"
                        "the same command runs the others") from None
    finally:
        ticker.stop()
        if hasattr(results, "close"):   # a generator: its runs stopped now (a failed write), not when collected
            results.close()
        bar.close()
        executor.close()
        try:
            store.end_call(call, end_utc=utc_now(), ran=finished)
        except OSError:   # sweep.json cannot be written (a full disk): the error above says what was kept
            pass
    store.reload()    # the rows other sweeps writing the same folder added since this one's last
    return store
