"""The sd levels of the N x M phase-plane grid (paper section 4.12), shared by NIGM, the learners'
grid MDP and grid-dp: the level spacing and the rounding down to a level."""

import math

import numpy as np
from numba import njit

LEVEL_TOL = 1e-9      # level_floor: v / delta within 1e-9 of a level counts as that level
RANGE_TOL = 1e-12     # relative slack on sd_min in the followability test


@njit(cache=True, inline="always")
def level_floor(v, delta):
    """Highest grid level j with j * delta <= v (up to LEVEL_TOL): NIGM's rounding down."""
    return int(math.floor(v / delta + LEVEL_TOL))


def grid_delta(problem, levels: int) -> float:
    """Level spacing of the N x M grid (section 4.12): max_k(velocity-limit sd) / M."""
    sdv = problem.sd_velocity_limit
    return float(np.max(sdv[np.isfinite(sdv)])) / levels
