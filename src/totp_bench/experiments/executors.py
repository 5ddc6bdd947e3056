"""Where jobs run: one seam, three places.

- InProcess: here, one after the other (no timeout: nothing can stop a compiled loop in-process).
- LocalPool(K): K jobs at a time on this machine, each in its own child process (forkserver:
  safe from a threaded parent, cheap forks of a preloaded server), killed at its timeout.
- DaskPool(address): the same isolated call submitted to a Dask cluster (`--scheduler
  tcp://HOST:PORT`); each worker runs it in its own child process, so timeouts kill there too.
  A worker started by a nanny is a daemonic process, which multiprocessing forbids to have
  children: there the job runs in a process started with subprocess (`python -m
  totp_bench.experiments.executors`), which the worker kills at the timeout just the same. With no
  worker for `worker_wait` seconds (before the first job or later), or with the scheduler lost,
  the sweep ends with a clear error; the rows not run stay absent, so a rerun does them.

Every executor yields (job, row, arrays) as jobs finish; a job that raises, crashes or times out
comes back as a failed row with its reason. A timed-out row's computation time counts from the
start of the job in the child, not from the start of the child process. A child whose parent is
killed is killed too (Reaper: no orphan left computing) or ends quietly if it gets to send. A
local sweep that is interrupted (SIGINT, Ctrl-C: the children ignore it) or fails kills its
running children and cancels the others, so it ends at once."""

import base64
import multiprocessing as mp
import os
import pickle
import selectors
import signal
import logging
import subprocess
import sys
import threading
import time
from concurrent.futures import CancelledError, ThreadPoolExecutor, as_completed

from ..errors import TotpError
from .jobs import failed_row, run_job

START_WAIT = 600.0   # s a child may take to start (imports, numba cache) before the timeout counts

_CTX = None


def _context():
    global _CTX
    if _CTX is None:
        _CTX = mp.get_context("forkserver")
        _CTX.set_forkserver_preload(["totp_bench.experiments.jobs"])
    return _CTX


REAPER = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)   # a Ctrl-C is the sweep's to handle, not the reaper's
pids = set()
for line in sys.stdin:
    word = line.strip()
    if word == "done":
        sys.exit(0)
    if word.startswith("-"):
        pids.discard(int(word[1:]))
    elif word:
        pids.add(int(word))
for pid in pids:
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass
"""


def _kill(pid):
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass


class Reaper:
    """Kills the children of a sweep whose process dies without closing them (SIGKILL): a tiny
    process that reads the children's pids on its stdin and, at end of file without "done",
    kills those still listed. (A thread in the child cannot do it: a compiled numba loop holds
    the GIL for minutes; and the forkserver between parent and child can outlive the parent.)"""

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", REAPER], stdin=subprocess.PIPE,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.lock = threading.Lock()
        self.pids, self.stopping = set(), False

    def _say(self, word):
        with self.lock:
            try:
                self.proc.stdin.write(f"{word}\n".encode())
                self.proc.stdin.flush()
            except (BrokenPipeError, OSError, ValueError):
                pass

    def add(self, pid):
        with self.lock:
            self.pids.add(pid)
            stopping = self.stopping
        self._say(pid)
        if stopping:            # the sweep is ending: a child started meanwhile is killed at once
            _kill(pid)

    def remove(self, pid):
        with self.lock:
            self.pids.discard(pid)
        self._say(f"-{pid}")

    def kill_all(self):
        """Kill every child listed, now and any listed later (a sweep interrupted or failed: its
        threads waiting for them return at once)."""
        with self.lock:
            self.stopping = True
            pids = list(self.pids)
        for pid in pids:
            _kill(pid)

    def close(self):
        self._say("done")
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        self.proc.wait(10)


def _run_reported(job, check):
    """run_job in a child: anything it raises becomes a failed row (the parent decides)."""
    try:
        return run_job(job, check)
    except BaseException as exc:  # noqa: BLE001 - report anything
        return failed_row(job, f"{type(exc).__name__}: {exc}"), {}


def _child(conn, job, check):
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a Ctrl-C stops the sweep, which kills its children
    try:
        conn.send("started")
        conn.send(_run_reported(job, check))
    except (BrokenPipeError, EOFError, OSError):   # the parent is gone (killed): end quietly
        pass
    finally:
        conn.close()


def run_isolated(job, timeout=None, check=True, reaper=None):
    """Run one job in a child process; kill it `timeout` seconds after the job started there.
    Inside a daemonic process (a Dask worker under a nanny), which may not have multiprocessing
    children: a subprocess instead (run_spawned) when there is a timeout, else in this process."""
    if mp.current_process().daemon:
        return run_spawned(job, timeout, check) if timeout is not None else run_job(job, check)
    ctx = _context()
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, job, check), daemon=True)
    proc.start()
    send.close()
    if reaper is not None:
        reaper.add(proc.pid)
    t0 = time.perf_counter()
    try:
        try:
            if recv.poll(START_WAIT) and recv.recv() == "started":
                t0 = time.perf_counter()
                if recv.poll(timeout):
                    return recv.recv()
                return failed_row(job, f"timed out after {timeout:g} s", time.perf_counter() - t0), {}
        except EOFError:
            pass
        proc.join(5)
        return failed_row(job, f"the run crashed (exit code {proc.exitcode})", time.perf_counter() - t0), {}
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        recv.close()
        if reaper is not None:
            reaper.remove(proc.pid)


def _spawned_main():
    """The subprocess side of run_spawned: (job, check) on stdin; a start line, then the result."""
    job, check = pickle.loads(base64.b64decode(sys.stdin.buffer.read()))
    out = sys.stdout.buffer
    try:
        out.write(b"S\n")
        out.flush()
        out.write(base64.b64encode(pickle.dumps(_run_reported(job, check))) + b"\n")
        out.flush()
    except (BrokenPipeError, OSError):
        pass


def _readline(stream, sel, timeout, buf):
    """A line from the pipe within `timeout` seconds (None: none came; b"": the pipe closed)."""
    end = None if timeout is None else time.monotonic() + timeout
    while b"\n" not in buf:
        left = None if end is None else end - time.monotonic()
        if left is not None and left <= 0:
            return None
        if not sel.select(left):
            return None
        chunk = stream.read1(1 << 20)
        if not chunk:
            return b""
        buf.extend(chunk)
    i = buf.index(b"\n")
    line = bytes(buf[:i])
    del buf[:i + 1]
    return line


def run_spawned(job, timeout=None, check=True):
    """run_isolated for a daemonic process: the job in `python -m totp_bench.experiments.executors`,
    killed `timeout` seconds after it started the job, or by its Reaper when this process dies
    first (a Dask worker closed with its lost scheduler: no orphan left computing)."""
    reaper = Reaper()
    proc = subprocess.Popen([sys.executable, "-m", "totp_bench.experiments.executors"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    reaper.add(proc.pid)
    t0 = time.perf_counter()
    try:
        proc.stdin.write(base64.b64encode(pickle.dumps((job, check))))
        proc.stdin.close()
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        buf = bytearray()
        if _readline(proc.stdout, sel, START_WAIT, buf) == b"S":
            t0 = time.perf_counter()
            line = _readline(proc.stdout, sel, timeout, buf)
            if line is None:
                return failed_row(job, f"timed out after {timeout:g} s", time.perf_counter() - t0), {}
            if line:
                return pickle.loads(base64.b64decode(line))
        proc.wait(5)
        return failed_row(job, f"the run crashed (exit code {proc.returncode})", time.perf_counter() - t0), {}
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(5)
        proc.stdout.close()
        reaper.remove(proc.pid)
        reaper.close()


class InProcess:
    name = "in-process"

    def __init__(self, check=True):
        self.check = check

    def run(self, jobs, timeout=None):
        for job in jobs:
            row, arrays = run_job(job, self.check)
            yield job, row, arrays

    def close(self):
        pass


class LocalPool:
    name = "local"

    def __init__(self, workers: int, check=True):
        self.workers, self.check = max(1, int(workers)), check

    def run(self, jobs, timeout=None):
        """Ended early (a Ctrl-C, an error writing a row, the consumer stopping): the jobs not
        started are cancelled and the running children killed, so it ends at once."""
        reaper = Reaper()
        pool = ThreadPoolExecutor(self.workers)
        try:
            futs = {pool.submit(run_isolated, job, timeout, self.check, reaper): job for job in jobs}
            try:
                for fut in as_completed(futs):
                    row, arrays = fut.result()
                    yield futs[fut], row, arrays
            finally:
                for fut in futs:
                    fut.cancel()
                reaper.kill_all()      # none left after a normal end
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            reaper.close()

    def close(self):
        pass


def _quiet_distributed() -> dict:
    """distributed's loggers at CRITICAL (a lost scheduler is logged as tracebacks on stderr; the
    sweep says it in one line); returns their levels before, for _restore."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    return levels


def _restore(levels: dict):
    for n, level in levels.items():
        logging.getLogger(n).setLevel(level)


class DaskPool:
    name = "dask"

    def __init__(self, address: str, check=True, worker_wait=60.0):
        from distributed import Client
        self.address, self.check, self.worker_wait = address, check, float(worker_wait)
        self._levels = _quiet_distributed()
        try:
            self.client = Client(address, timeout=f"{min(30.0, self.worker_wait):g}s")
        except Exception as exc:  # noqa: BLE001 - refused, timed out, a protocol not set up (tls, ucx)
            _restore(self._levels)
            why = " ".join(str(exc).split()) if isinstance(exc, (OSError, TimeoutError)) else \
                f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            raise TotpError(f"--scheduler {address}: cannot reach the Dask scheduler ({why})") from None

    def _workers(self) -> int:
        try:
            return len(self.client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - a scheduler that went away: no workers
            return 0

    def _lost(self, left: int, exc):
        return TotpError(f"--scheduler {self.address}: lost the Dask scheduler ({type(exc).__name__}); {left} run(s) "
                         "not done, left out of results.csv: restart the scheduler and its workers and rerun the "
                         "same command to do them")

    def _no_workers(self, left: int):
        return TotpError(f"--scheduler {self.address}: no Dask worker for {self.worker_wait:g} s (--worker-wait); "
                         f"{left} run(s) not done, left out of results.csv: start workers and rerun the same "
                         "command to do them")

    def run(self, jobs, timeout=None):
        from distributed import wait
        if not jobs:
            return
        try:
            self.client.wait_for_workers(1, timeout=self.worker_wait)
        except (TimeoutError, OSError):
            raise self._no_workers(len(jobs)) from None
        except CancelledError as exc:
            raise self._lost(len(jobs), exc) from None
        futs = {self.client.submit(run_isolated, job, timeout, self.check, pure=False): job for job in jobs}
        pending, idle_since, given = set(futs), None, 0
        try:
            while pending:
                try:
                    done, pending = wait(pending, timeout=min(2.0, self.worker_wait), return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                except (CancelledError, OSError) as exc:   # the scheduler went away: every future is cancelled
                    raise self._lost(len(futs) - given, exc) from None
                for fut in done:
                    job = futs[fut]
                    try:
                        row, arrays = fut.result()
                    except CancelledError as exc:
                        raise self._lost(len(futs) - given, exc) from None
                    except Exception as exc:  # noqa: BLE001 - a lost worker is a failed row
                        row, arrays = failed_row(job, f"dask: {type(exc).__name__}: {exc}"), {}
                    given += 1
                    yield job, row, arrays
                if done or self._workers():
                    idle_since = None
                elif idle_since is None:
                    idle_since = time.monotonic()
                elif time.monotonic() - idle_since > self.worker_wait:
                    raise self._no_workers(len(pending))
        finally:
            try:
                self.client.cancel(list(futs))
            except Exception:  # noqa: BLE001 - cancelling on a scheduler that is gone
                pass

    def close(self):
        try:
            self.client.close(timeout=5)
        except Exception:  # noqa: BLE001 - closing a client whose scheduler is gone
            pass
        _restore(self._levels)


def make_executor(jobs: int = 1, scheduler: str | None = None, timeout=None, check=True, worker_wait=60.0):
    if scheduler:
        return DaskPool(scheduler, check, worker_wait)
    if jobs > 1 or timeout is not None:
        return LocalPool(jobs, check)
    return InProcess(check)


if __name__ == "__main__":   # run_spawned's child
    _spawned_main()
