"""The random streams of the grid learners: the draws of the epsilon-greedy choice (paper section
3, Algorithm 1; section 5.1 step 5) and of random tie breaking. xorshift64* seeded by splitmix64
of the `seed` setting: the same run, episode for episode, in any process (as CleanRL's seeds)."""

import numpy as np
from numba import njit


@njit(cache=True)
def rng_new(seed):
    """splitmix64 of the seed, never zero."""
    z = np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    st = np.empty(1, np.uint64)
    st[0] = z if z != np.uint64(0) else np.uint64(1)
    return st


@njit(cache=True, inline="always")
def rng_uniform(st):
    """A uniform double in [0, 1) (53 bits) from the stream st, advanced by one xorshift64* step."""
    x = st[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    st[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def rng_below(st, n):
    """A uniform integer in [0, n) (one draw)."""
    return min(int(rng_uniform(st) * n), n - 1)
