"""Compiling hot numba kernels without reference counting.

numba counts the references of every array it passes to or pulls out of a tuple, with atomic
increments and decrements; in the learners' step loop and grid-dp's backward pass, which
allocate nothing, that bookkeeping was most of the time (measured: iql 193 -> 129 ns a step on
527 x 2000, grid-dp's action ranges 450 -> 40 ns). `_nrt=False` is a private option of numba's:
a numba without it gets the plain kernels (the same numbers, slower). A kernel compiled so must
not allocate (numba then fails at compile time, "NRT required but not enabled"); the functions it
calls keep their own flags unless they are inlined (`inline="always"`: numba inlines their IR,
so they compile under the caller's)."""

import types

from numba import njit
from numba.core.registry import CPUDispatcher


def njit_without_refcounts(**options):
    """`njit(**options)` with reference counting off where this numba supports it."""
    try:
        return njit(**options, _nrt=False)
    except (TypeError, KeyError, ValueError):   # a numba without the private option
        return njit(**options)


def without_refcounts(fn, **options):
    """The jitted function `fn` compiled again from its Python source with numba's reference
    counting (NRT) off, as is every jitted function it calls by a global name (recursively): the
    same code and options (plus `options`), so the same numbers, for a function that allocates
    nothing (one that does fails to compile: "NRT required but not enabled"). `_nrt` is a private
    option of numba's. Not cached itself (the kernel that calls it is).

    Why: each call of `_actions.action_range` increments and decrements, atomically, the reference
    count of each of its 15 arrays (s and the 14 of `args`, a KernelArgs), and `accel_bounds_arrays` again for
    its 11: 90 % of the 450 ns a range cost on the reference problem (this machine, 2025)."""
    py = fn.py_func
    env = dict(py.__globals__)
    for name in py.__code__.co_names:
        if isinstance(env.get(name), CPUDispatcher):
            env[name] = without_refcounts(env[name])
    clone = types.FunctionType(py.__code__, env, py.__name__, py.__defaults__, py.__closure__)
    kept = {key: value for key, value in fn.targetoptions.items() if key != "nopython"}   # (njit's own)
    try:
        return njit(**{**kept, **options}, _nrt=False)(clone)
    except (TypeError, KeyError, ValueError):   # a numba without the private option: the plain function
        return njit(**{**kept, **options})(clone)
