"""The toolkit's caches, each an explicit object with a documented lifetime and size bound.

No solver keeps hidden state between solves: what is kept is listed here (`CACHES`), each with
what it holds, who fills it and how long it lives, so that a timing can say what it includes.
The rule for computation times (evaluation/run.py): every timed solve starts from a problem
without its cached MVC, so every solver pays for the shared precomputation it uses; compiled
code (numba kernels, from numba's disk cache) is loaded by one warm-up per solver and process, as
the paper's MATLAB times exclude MATLAB's start-up; what a solver builds for the problem itself
(a compiled SOCP, a CasADi graph) is part of its computation time: those caches are `per_solve`,
cleared before every timed solve, so they serve within one solve (scp's iterations on one
compiled SOCP, casadi's warm start) and a repeated run pays what the first paid.
`clear_all()` forgets every cache for cold-start measurements (benchmarks/bench_convex_nlp.py)."""

from collections import OrderedDict

CACHES: dict = {}


class Cache:
    """A bounded least-recently-used map from a key to a built object."""

    def __init__(self, name: str, holds: str, lifetime: str, maxsize: int, per_solve: bool = False):
        """per_solve: the cache serves within one timed solve only (cleared before each: what it
        holds is part of a solve's computing cost, clear_per_solve)."""
        self.name, self.holds, self.lifetime, self.maxsize = name, holds, lifetime, maxsize
        self.per_solve = per_solve
        self._items: OrderedDict = OrderedDict()
        self.hits = self.misses = 0
        CACHES[name] = self

    def get(self, key, build):
        """(the object for key, whether it was cached); `build()` makes it on a miss."""
        if key in self._items:
            self._items.move_to_end(key)
            self.hits += 1
            return self._items[key], True
        self.misses += 1
        value = build()
        self._items[key] = value
        while len(self._items) > self.maxsize:
            self._items.popitem(last=False)
        return value, False

    def peek(self, key):
        """The object for key (it must be there), not counted as a use."""
        return self._items[key]

    def keys(self):
        return list(self._items)

    def __contains__(self, key):
        return key in self._items

    def __len__(self):
        return len(self._items)

    def clear(self):
        self._items.clear()

    def describe(self) -> str:
        return f"{self.name}: {self.holds}; {self.lifetime}; at most {self.maxsize} entries"


def clear_per_solve():
    """Forget the caches whose content counts in a solve's computation time (per_solve): called
    before every timed solve (evaluation/run.py)."""
    for cache in CACHES.values():
        if cache.per_solve:
            cache.clear()


def clear_all():
    """Forget every cache (cold-start timings)."""
    for cache in CACHES.values():
        cache.clear()
