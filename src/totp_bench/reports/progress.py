"""The progress lines of `totp-bench run`, tqdm like the sweep's bar (experiments/sweep.py): while a
grid learner runs (RunProgress, the callback the solver calls after each chunk of episodes:
solvers/_learn.GridLearner.progress), and while a solver's warm-up loads its compiled code
(loading_line; a sweep's bar says the same through experiments/sweep.Ticker)."""

import os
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
    """The progress of `totp-bench run` while a learner runs, on a stream (stderr): called with the
    learner's progress dict (GridLearner.progress, after each chunk of episodes: episodes,
    max_episodes, seconds, first_success, best_return), a tqdm bar of the episodes against
    max_episodes, its postfix the episodes/s, the first success and the best return. On a
    terminal, the bar redrawn in place (at most every TTY_SECONDS) and left, in its final state,
    by close(); into a log (not a terminal), a line after LOG_SECONDS, then at intervals doubling
    up to LOG_MAX_SECONDS, and the final state at close() if any line was written (a run shorter
    than LOG_SECONDS writes nothing). The clock is the learner's: `seconds` counts from its start,
    after the warm-up. A stream that cannot be written ends the reporting, never the run."""
    TTY_SECONDS, LOG_SECONDS, LOG_MAX_SECONDS = 0.2, 5.0, 60.0

    def __init__(self, name, stream, tty=None):
        self.name = name
        self.tty = _isatty(stream) if tty is None else tty
        self.stream = None if stream is None else _Guarded(stream)
        self.bar = None        # made at the first report, which gives max_episodes and the learner's start

    def __call__(self, p):
        if self.stream is None:
            return
        if self.bar is None:
            self.bar = _LearnerBar(self.name, self.stream, p, log=not self.tty)
        self.bar.report(p)
        if self.stream.broken:   # closed or broken stream: stop reporting, the run goes on
            self._stop()

    def close(self):
        """The bar's final state: left on the terminal; into a log, as a last line if it had lines."""
        if self.bar is not None:
            self.bar.close()
        self._stop()

    def _stop(self):
        if self.bar is not None:
            self.bar.disable = True     # a disabled tqdm writes nothing more, not even at close or __del__
        self.bar = self.stream = None


class _Guarded:
    """The stream as tqdm's file: a write or flush that fails (a closed stream, a broken pipe, a
    full disk) sets `broken` and writes nothing more, instead of raising inside tqdm (which would
    leave tqdm's lock, shared by every bar of the process, held); the rest is the stream's (its
    encoding and fileno: tqdm's unicode and width checks)."""

    def __init__(self, stream):
        self.stream, self.broken = stream, False

    def write(self, text):
        self._do(self.stream.write, text)

    def flush(self):
        self._do(self.stream.flush)

    def _do(self, call, *args):
        if not self.broken:
            try:
                call(*args)
            except (OSError, ValueError):
                self.broken = True

    def __getattr__(self, name):
        return getattr(self.stream, name)


# The bar on a terminal, and the line into a log (one per display, no bar: a log reads as text).
TTY_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n:,}/{total:,} [{elapsed}<{remaining}{postfix}]"
LOG_FORMAT = "{desc}: episode {n:,} / {total:,} ({percentage:.0f}%){postfix}"


class _LearnerBar(tqdm):
    """RunProgress's tqdm bar, drawn by tqdm's own rule: when mininterval has passed since the
    last display (miniters = 0: time only), TTY_SECONDS on a terminal; on a log, LOG_SECONDS from
    the learner's start for the first line, and each line (a display: a whole line) doubles it up
    to LOG_MAX_SECONDS. Its clock is this module's time.monotonic, started at the learner's start
    (`seconds` before the first report), so the elapsed time and the intervals are the learner's."""
    monitor_interval = 0   # no monitor thread: every write within a report, in the learner's thread

    def __init__(self, name, stream, p, log: bool):
        """`stream`: a _Guarded stream; `p`: the first report; `log`: lines, not a bar redrawn."""
        self.log, self.last_line = log, None
        # delay = inf: tqdm draws nothing in its __init__, before its clock is the learner's (below)
        super().__init__(total=p["max_episodes"], desc=name, file=stream, leave=not log, miniters=0,
                         mininterval=RunProgress.LOG_SECONDS if log else RunProgress.TTY_SECONDS,
                         bar_format=LOG_FORMAT if log else TTY_FORMAT, delay=float("inf"))
        if not log:            # the bar fitted to the terminal's width at each display (tqdm's dynamic_ncols)
            self.dynamic_ncols = _terminal_size
        self._time = lambda: time.monotonic()
        self.start_t = self.last_print_t = self._time() - p["seconds"]
        self.delay = 0.0
        if not log:            # a terminal: the first report drawn at once
            self.n = self.last_print_n = p["episodes"]
            self.set_postfix_str(_postfix(p), refresh=False)
            self.refresh()
            self.last_print_t = self._time()

    def report(self, p):
        """The learner's state (its progress dict); drawn if tqdm's interval has passed."""
        self.set_postfix_str(_postfix(p), refresh=False)
        self.update(p["episodes"] - self.n)

    def display(self, msg=None, pos=None):
        if not self.log:
            return super().display(msg, pos)
        if msg is not None:    # tqdm clearing the bar (close, leave=False): nothing to clear in a log
            return False
        self.last_line = str(self)
        self.fp.write(self.last_line + "\n")
        self.fp.flush()
        self.mininterval = min(2 * self.mininterval, RunProgress.LOG_MAX_SECONDS)
        return True

    def close(self):
        if self.log and not self.disable and self.last_line not in (None, str(self)):
            self.display()     # the final state, unless the log is empty or its last line says it
        super().close()


def _postfix(p) -> str:
    """The learner's rate and results: "11,900 episodes/s, first success at 3,845, best return 1145.34"."""
    e, secs = p["episodes"], p["seconds"]
    first, best = p.get("first_success"), p.get("best_return")
    return (f"{_round3(e / secs if secs > 0 else 0.0):,} episodes/s, "
            + (f"first success at {first:,}" if first is not None else "no success yet")
            + (f", best return {best:.2f}" if best is not None else ""))


def _terminal_size(stream) -> tuple[int | None, int | None]:
    """(columns, rows) of the terminal `stream` writes to, None where it does not say (0: a
    pseudo-terminal without a size, as under `script`; not a terminal): then tqdm's defaults, a
    bar of 10 and no trimming (tqdm's own reading gives -1 there, and draws nothing)."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return None, None
    return size.columns or None, size.lines or None


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, OSError, ValueError):
        return False


def _round3(x: float) -> int:
    """x rounded to three significant digits, as an integer (11,873.2 -> 11,900)."""
    return int(float(f"{x:.3g}")) if x >= 1 else 0
