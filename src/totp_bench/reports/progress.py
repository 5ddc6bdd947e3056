"""The progress lines of `totp-bench run`: while a grid learner runs (the callback the solver
calls after each chunk of episodes: solvers/_learn.GridLearner.progress), and while a solver's
warm-up loads its compiled code (loading_line; a sweep's bar says the same through
experiments/sweep.Ticker)."""

import threading
import time
from contextlib import contextmanager

from tqdm import tqdm

LOADING_DELAY = 2.0   # a warm-up longer than this gets a progress line [s]


@contextmanager
def loading_line(name, stream, delay=LOADING_DELAY, every=0.5):
    """Within the block (a solver's warm-up: evaluation/run.warm_up), a tqdm line "NAME: loading
    compiled code (numba cache) (00:05)" on `stream`, shown once the block has lasted `delay`
    seconds and refreshed every `every` seconds by a thread (the warm-up itself reports
    nothing); a shorter block shows nothing. The line is removed at the end on a terminal."""
    stop = threading.Event()
    t0 = time.monotonic()

    def tick():
        if stop.wait(delay):
            return
        bar = tqdm(total=None, desc=f"{name}: loading compiled code (numba cache)", bar_format="{desc} ({elapsed})",
                   file=stream, leave=False, initial=0)
        bar.start_t = bar._time() - (time.monotonic() - t0)   # the elapsed time of the whole block
        bar.refresh()
        try:
            while not stop.wait(every):
                bar.refresh()
        finally:
            bar.close()

    thread = threading.Thread(target=tick, name=f"loading {name}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


class RunProgress:
    """The progress line of `totp-bench run` while a learner runs, on a stream (stderr): called
    with the learner's progress dict (GridLearner.progress, after each chunk of episodes). On a
    terminal, one line rewritten in place (at most every TTY_SECONDS) and ended by close(); into a
    log (not a terminal), a line after LOG_SECONDS, then at intervals doubling up to LOG_MAX_SECONDS,
    and the final state at close() if any line was written (a run shorter than LOG_SECONDS writes
    nothing). A stream that cannot be written ends the reporting, never the run."""
    TTY_SECONDS, LOG_SECONDS, LOG_MAX_SECONDS = 0.2, 5.0, 60.0

    def __init__(self, name, stream, tty=None):
        self.name, self.stream = name, stream
        self.tty = _isatty(stream) if tty is None else tty
        self.width, self.lines = 0, 0
        self.last = self.written = self.shown = self.t0 = None
        self.gap = self.TTY_SECONDS if self.tty else self.LOG_SECONDS

    def line(self, p) -> str:
        e, n, secs = p["episodes"], p["max_episodes"], p["seconds"]
        rate = e / secs if secs > 0 else 0.0
        first = p.get("first_success")
        best = p.get("best_return")
        return (f"{self.name}: episode {e:,} / {n:,} ({int(100 * e / n) if n else 0}%), {_round3(rate):,} episodes/s, "
                + (f"first success at {first:,}" if first is not None else "no success yet")
                + (f", best return {best:.2f}" if best is not None else ""))

    def __call__(self, p):
        self.last = p
        now = time.monotonic()
        if self.t0 is None:
            self.t0 = now - p["seconds"]    # the learner's start, after the warm-up
        since = self.shown if self.shown is not None else (None if self.tty else self.t0)
        if since is not None and now - since < self.gap:
            return
        if not self.tty:
            self.gap = min(2 * self.gap, self.LOG_MAX_SECONDS)
        self.shown = now
        self._write(p)

    def _write(self, p):
        if self.stream is None:
            return
        text = self.line(p)
        self.written = p
        try:
            if self.tty:
                self.stream.write("\r" + text.ljust(self.width))
                self.width = len(text)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()
            self.lines += 1
        except (OSError, ValueError):   # closed or broken stream: stop reporting, the run goes on
            self.stream = None

    def close(self):
        """The final state and the end of the line (terminal); the final state if the log has lines."""
        if self.lines and self.last is not self.written:
            self._write(self.last)
        if self.tty and self.lines and self.stream is not None:
            try:
                self.stream.write("\n")
                self.stream.flush()
            except (OSError, ValueError):
                pass
        self.lines = 0


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, OSError, ValueError):
        return False


def _round3(x: float) -> int:
    """x rounded to three significant digits, as an integer (11,873.2 -> 11,900)."""
    return int(float(f"{x:.3g}")) if x >= 1 else 0
