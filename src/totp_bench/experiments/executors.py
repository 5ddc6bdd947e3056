"""Where jobs run: one seam, three places.

- InProcess: here, one after the other (no timeout: nothing can stop a compiled loop in-process).
- LocalPool(K): K jobs at a time on this machine in K worker processes, each running one job at a
  time, killed at its timeout. A worker lives for the sweep: it keeps the problems and the
  compiled code it loaded across its jobs, as a sweep in one process does. The workers are forked
  off the sweep's process when no other Python thread runs there (fork_safe: the CLI makes its
  executor in its only thread, after building the sweep's problems), so they start in
  milliseconds with its modules and problems; else (a threaded parent: a notebook, a test runner)
  the forkserver starts them (safe from a threaded parent; its start imports the solvers, about
  2 s, once per process) and the parent hands each worker the problems it built (pickled, at its
  first job of that problem) instead of it building them again. A job that crashes or times out
  costs its worker: it is killed, the job is a failed row, and a new worker (from the
  forkserver) takes the next job. The jobs run the learners first, then the longest estimated
  first (jobs.by_cost), so that no worker waits on a long job started last.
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
import queue
import selectors
import signal
import logging
import subprocess
import sys
import threading
import time
import weakref
from concurrent.futures import CancelledError, ThreadPoolExecutor, as_completed

from ..errors import TotpError
from .jobs import by_cost, failed_row, give_problem, has_problem, problem_for, problem_key, run_job

START_WAIT = 600.0   # s a child may take to start (imports, numba cache) before the timeout counts

_CTX = None


def _context():
    global _CTX
    if _CTX is None:
        _CTX = mp.get_context("forkserver")
        _CTX.set_forkserver_preload(["totp_bench.experiments.preload"])   # the modules and numba's tables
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
        self.timings = []

    def run(self, jobs, timeout=None):
        """The jobs in the order given. `timings`: one dict a job (LocalPool.timings)."""
        self.timings = []
        for job in jobs:
            t0 = time.perf_counter()
            row, arrays = run_job(job, self.check)
            took = time.perf_counter() - t0
            self.timings.append({"key": job.key(), "solver": job.solver, "worker": os.getpid(), "job_seconds": took,
                                 "wall_seconds": took, "worker_start_seconds": 0.0, "wait_seconds": 0.0})
            yield job, row, arrays

    def close(self):
        pass


NEED, STARTED = "need", "started"   # a worker's words before a job's result: it lacks the job's problem; it starts


def _worker(conn, check):
    """A LocalPool worker: runs the jobs it is sent, one at a time, until None (or its parent is
    gone). For each job (job, problem key): asks for the problem ("need") if it does not hold it,
    says "started", then sends (row, arrays, seconds the job took here)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a Ctrl-C stops the sweep, which kills its workers
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                return
            job, key = msg
            if key is not None and not has_problem(key):
                conn.send(NEED)
                blob = conn.recv_bytes()
                if blob:
                    try:
                        give_problem(key, pickle.loads(blob))
                    except Exception:  # noqa: BLE001 - then the job builds it
                        pass
            conn.send(STARTED)
            t0 = time.perf_counter()
            row, arrays = _run_reported(job, check)
            took = time.perf_counter() - t0
            try:
                conn.send((row, arrays, took))
            except (BrokenPipeError, EOFError, OSError):
                raise
            except Exception as exc:  # noqa: BLE001 - a result that does not pickle (nothing was sent)
                why = f"the result could not be sent: {type(exc).__name__}: {exc}"
                conn.send((failed_row(job, why, took), {}, took))
    except (BrokenPipeError, EOFError, OSError):   # the parent is gone (killed): end quietly
        pass
    finally:
        conn.close()


_PARENT_ENDS = weakref.WeakSet()   # this process's ends of its local pools' pipes: a forked worker closes its copies


def _forked_worker(conn, check):
    """_worker in a process forked off the sweep's: first close its copies of the parent's pipe ends
    (the Reapers' stdin, the parent's ends of every worker's pipe, its own too), or the Reaper and
    the workers would not see the parent die (their end of file)."""
    for end in list(_PARENT_ENDS):
        try:
            end.close()
        except Exception:  # noqa: BLE001 - closed already
            pass
    _worker(conn, check)


def fork_safe() -> bool:
    """Whether this process may fork a worker off itself: fork exists here and no Python thread runs
    but this one, so none can hold a lock (logging's, the import lock, a queue's) that the child would
    find held forever, which is what the forkserver is for. (Native threads: numpy's and scipy's
    OpenBLAS pools shut down around a fork, pthread_atfork.) A forked worker starts in milliseconds
    with all the parent has loaded: the modules, numba's tables, the problems it built."""
    return "fork" in mp.get_all_start_methods() and threading.active_count() == 1


class _Worker:
    """The parent's end of one LocalPool worker process, listed with the sweep's Reaper. fork: forked
    off this process (fork_safe), else started by the forkserver."""

    def __init__(self, check, reaper, fork=False):
        t0 = time.perf_counter()
        ctx = mp.get_context("fork") if fork else _context()
        self.conn, child = ctx.Pipe()
        _PARENT_ENDS.add(self.conn)
        _PARENT_ENDS.add(reaper.proc.stdin)
        self.proc = ctx.Process(target=_forked_worker if fork else _worker, args=(child, check), daemon=True)
        self.proc.start()
        child.close()
        self.reaper, self.pid, self.forked = reaper, self.proc.pid, fork
        reaper.add(self.pid)
        self.start_seconds = time.perf_counter() - t0   # the start() call (the forkserver's start, the first time)

    def run(self, job, timeout, problem_bytes):
        """(row, arrays, seconds the job took in the worker); seconds None: the job timed out or
        crashed, and the worker is killed (it is not to be used again). `problem_bytes(job)`: the
        job's problem pickled, b"" if there is none (the worker then builds it). handed_problem:
        whether this job's problem was handed over (the worker did not hold it)."""
        t0 = time.perf_counter()
        self.handed_problem = False
        try:
            try:
                key = problem_key(job)
            except Exception:  # noqa: BLE001 - a scenario that does not say: the worker builds it
                key = None
            self.conn.send((job, key))
            msg = self.conn.recv() if self.conn.poll(START_WAIT) else None
            if msg == NEED:
                blob = problem_bytes(job)
                self.conn.send_bytes(blob)
                self.handed_problem = bool(blob)
                msg = self.conn.recv() if self.conn.poll(START_WAIT) else None
            if msg == STARTED:
                t0 = time.perf_counter()
                if self.conn.poll(timeout):
                    return self.conn.recv()
                row = failed_row(job, f"timed out after {timeout:g} s", time.perf_counter() - t0)
                self.kill()
                return row, {}, None
        except (EOFError, OSError):   # the worker died (BrokenPipeError on a send)
            pass
        self.proc.join(5)
        row = failed_row(job, f"the run crashed (exit code {self.proc.exitcode})", time.perf_counter() - t0)
        self.kill()
        return row, {}, None

    def kill(self):
        self.proc.kill()     # not if it has ended (and been waited for): its pid may be another's by now
        self.proc.join(5)
        self.conn.close()
        self.reaper.remove(self.pid)

    def close(self):
        """End an idle worker: None on its pipe, then killed if it has not ended within 2 s."""
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.proc.join(2)
        self.kill()


class LocalPool:
    name = "local"

    def __init__(self, workers: int, check=True, start=False, fork=None):
        """start: start the workers now (start()). fork: how they start: True, forked off this
        process; False, by the forkserver; None, forked when fork_safe() says so (a command line
        sweep: the CLI makes its executor in its only thread), else by the forkserver."""
        self.workers, self.check, self.fork = max(1, int(workers)), check, fork
        self.timings = []
        self._reaper = self._idle = None
        self._slots = 0                # workers started or starting (the slots of _idle)
        self._lock = threading.Lock()
        if start:
            self.start()

    def start(self, count=None):
        """Start the workers (K, or `count` if fewer) now. Forked (fork_safe): here, one after the
        other, milliseconds each, holding what this process loaded and built (the problems of the
        sweep's jobs, validated before). Else from the forkserver, each in a thread of its own, so
        that their start (the forkserver's imports, about 2 s, once per process; then a fork)
        overlaps what this process does meanwhile. Once; run() does it if not done. A worker that
        replaces one lost to a timeout or a crash always comes from the forkserver (the sweep's
        threads are running then)."""
        with self._lock:
            if self._idle is not None:
                return
            reaper, idle = self._reaper, self._idle = Reaper(), queue.SimpleQueue()
            self._slots = n = min(self.workers, count or self.workers)
        if self.fork if self.fork is not None else fork_safe():
            for _ in range(n):
                self._start_one(reaper, idle, True)
            return
        for _ in range(n):
            threading.Thread(target=self._start_one, args=(reaper, idle, False), name="pool worker start",
                             daemon=True).start()

    def _start_one(self, reaper, idle, fork):
        try:
            worker = _Worker(self.check, reaper, fork)
        except Exception:  # noqa: BLE001 - the job that takes this slot starts one itself (and says why)
            worker = None
        idle.put(worker)

    def run(self, jobs, timeout=None):
        """The jobs on the K workers (module docstring), the long ones first (jobs.by_cost), each
        killed `timeout` s after it started in its worker. Ended early (a Ctrl-C, an error writing a
        row, the consumer stopping): the jobs not started are cancelled and the workers killed, so it
        ends at once. At its end the workers are closed. `timings`: one dict a finished job, in the
        order they finished: job_seconds, its time in its worker from receiving it to its result
        (None if it timed out or crashed); wall_seconds, the same seen from here (with the hand-over
        of its problem); worker_start_seconds, the start of its worker if it was that worker's first
        job and the worker was started for it (not by start()); wait_seconds, how long it waited for
        a worker (one still starting); forked, whether its worker was forked off this process;
        handed_problem, whether its problem was handed to the worker (which did not hold it)."""
        self.timings = []
        if not jobs:
            return
        self.start(len(jobs))
        n = min(self.workers, len(jobs))
        with self._lock:
            reaper, idle = self._reaper, self._idle     # the workers (None: one that did not start) as they start
            for _ in range(n - self._slots):            # start(count) gave fewer: these start when taken
                idle.put(None)
            self._slots = max(self._slots, n)
        lock = threading.Lock()

        def problem_bytes(job) -> bytes:
            """The job's problem pickled if this process holds it, else b"": a problem the parent
            does not hold (never built, or dropped from PROBLEMS) is built by the worker, inside
            the job's timeout and its isolation, not here without either."""
            with lock:                 # PROBLEMS is not for threads
                try:
                    if not has_problem(problem_key(job)):
                        return b""
                    return pickle.dumps(problem_for(job), protocol=pickle.HIGHEST_PROTOCOL)
                except Exception:  # noqa: BLE001 - a problem that does not build: the job says why
                    return b""

        def task(job):
            t_wait = time.perf_counter()
            worker = idle.get()
            waited = time.perf_counter() - t_wait
            try:
                started = 0.0
                if worker is None:
                    try:
                        worker = _Worker(self.check, reaper)
                    except Exception as exc:  # noqa: BLE001 - this job's failed row; the sweep goes on
                        return failed_row(job, f"its worker process did not start: {type(exc).__name__}: {exc}"), {}
                    started = worker.start_seconds
                t0 = time.perf_counter()
                row, arrays, took = worker.run(job, timeout, problem_bytes)
                self.timings.append({"key": job.key(), "solver": job.solver, "worker": worker.pid,
                                     "forked": worker.forked, "handed_problem": worker.handed_problem,
                                     "job_seconds": took,
                                     "wall_seconds": time.perf_counter() - t0, "worker_start_seconds": started,
                                     "wait_seconds": waited})
                if took is None:       # killed: the next job on this slot starts a new worker
                    worker = None
                return row, arrays
            finally:
                idle.put(worker)

        pool = ThreadPoolExecutor(n)
        whole = False
        try:
            futs = {pool.submit(task, job): job for job in by_cost(jobs)}
            try:
                for fut in as_completed(futs):
                    row, arrays = fut.result()
                    yield futs[fut], row, arrays
                whole = True
            finally:
                for fut in futs:
                    fut.cancel()
                if not whole:
                    reaper.kill_all()  # the running jobs' workers (and any starting now)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            self.close()

    def close(self):
        """End the workers: the idle ones closed, any still starting killed as it starts."""
        with self._lock:
            reaper, idle = self._reaper, self._idle
            self._reaper = self._idle = None
        if reaper is None:
            return
        while True:
            try:
                worker = idle.get_nowait()
            except queue.Empty:
                break
            if worker is not None:
                worker.close()
        reaper.kill_all()              # a worker still starting (start()), or one a failed job left
        reaper.close()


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
        order = by_cost(jobs)          # the long jobs first: submitted first and at a higher priority
        futs = {self.client.submit(run_isolated, job, timeout, self.check, pure=False, priority=len(order) - i): job
                for i, job in enumerate(order)}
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
    """The executor of a sweep; a local pool starts its workers at once (LocalPool.start): made in a
    process's only thread (the CLI's, once the jobs are validated), they are forked off it."""
    if scheduler:
        return DaskPool(scheduler, check, worker_wait)
    if jobs > 1 or timeout is not None:
        return LocalPool(jobs, check, start=True)
    return InProcess(check)


if __name__ == "__main__":   # run_spawned's child
    _spawned_main()
