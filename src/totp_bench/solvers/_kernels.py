"""The numba kernels of the grid learners, one factory: each learner's (q-learning, iql, iavrl,
iavrl-plus) learn_kernel and exploit_kernel are the learning loop of paper section 5.1, steps 4-9
(`_loop`, its docstring), around that learner's own episode (steps 5-7 and its update (15) or (25),
in its file): `kernels(name, episode)`.

Built so that numba's disk cache keeps working (measured with tests/numba_probe.py: a second fresh
process compiles none of the six kernels; each learner has its own cache file,
`_kernels.{name}_learn_kernel-*.nbi`). Two things break it otherwise:
- plain closures over `episode` (`def kernels(episode): @njit(cache=True) def learn_kernel...`):
  numba keys a closure's cache entry by the pickle of its cells, and a jitted function pickles
  with a uuid new in every process, so each fresh process missed the cache and compiled
  `kernels.<locals>.learn_kernel` and `exploit_kernel` again, adding an entry each time
  (measured, the second probe: those two compiled). Here `episode` is a global of the compiled
  function instead, which numba's key leaves out;
- a stale kernel: numba invalidates a cache entry only when the file of the function changes
  (this one), not when a function it calls does, so an edited episode would keep running from the
  cache. The function's one closure cell holds the sha256 of the episode's file and of _loop.py
  (`_stamp`), which numba's key includes: editing either compiles the kernels concerned again
  (measured: touching iavrl_plus.py recompiled its episode and its two kernels only, touching
  _loop.py the six kernels; the next process, nothing). The entry of the old stamp stays in the
  index (about 0.3 MB a kernel) until this file changes or the cache is cleared.
Functions the episodes call in other files (_qstore, _actions) are numba's usual case: an edit there
is not seen by a cached caller; clear the cache (`find src -name "*.nb[ic]" -delete`)."""

import hashlib
import inspect
import types
from pathlib import Path

from numba import njit

from ._loop import converged, exploited, explored, finished, next_episode, stop_converged


def episode(g, hp, run, S, Q, explore, learn):
    """Placeholder for a learner's own episode (steps 4-7 and its update): (outcome, K). `kernels`
    compiles the templates with the learner's in its place."""
    raise NotImplementedError


def _templates():
    stamp = ""   # the closure cell of the kernels, set by `kernels`: in numba's cache key

    def learn_kernel(g, hp, loop, run, S, Q, n):
        """Up to n more exploration episodes, each success (or every episode) followed by an
        exploitation; stops at step 9 (the loop of _loop.py)."""
        stamp    # (reads the cell: no effect)
        for _ in range(n):
            if not next_episode(run, loop, g, Q):
                return
            outcome, K = episode(g, hp, run, S, Q, True, True)
            if explored(run, loop, outcome, K):
                outcome, K = episode(g, hp, run, S, Q, False, loop.exploit_learns)
                exploited(run, g, outcome, K)
                if converged(run, loop, S):
                    stop_converged(run)
                    return

    def exploit_kernel(g, hp, run, S, Q):
        """The final policy: one exploitation (epsilon = 0) without learning."""
        stamp
        outcome, K = episode(g, hp, run, S, Q, False, False)
        finished(run, g, outcome, K)

    return learn_kernel, exploit_kernel


def _stamp(*functions) -> str:
    """sha256 of the source files of the jitted functions (of their bytecode where a file cannot
    be read)."""
    h = hashlib.sha256()
    for fn in functions:
        try:
            h.update(Path(inspect.getfile(fn.py_func)).read_bytes())
        except (OSError, TypeError):
            h.update(fn.py_func.__code__.co_code)
    return h.hexdigest()


def kernels(name, episode):
    """(learn_kernel, exploit_kernel) of the learner `name` (GridLearner) whose episode is the
    jitted `episode(g, hp, run, S, Q, explore, learn) -> (outcome, K)`: the templates of
    `_templates` with their global `episode` bound to it and their cell to `_stamp`, compiled as
    `{name}_learn_kernel` and `{name}_exploit_kernel` (the name of the cache file)."""
    env = {**globals(), "episode": episode}
    cell = types.CellType(_stamp(episode, next_episode))
    out = []
    for template in _templates():
        fn = types.FunctionType(template.__code__, env, f"{name}_{template.__name__}", None, (cell,))
        fn.__qualname__, fn.__doc__ = fn.__name__, template.__doc__
        out.append(njit(cache=True)(fn))
    return tuple(out)
