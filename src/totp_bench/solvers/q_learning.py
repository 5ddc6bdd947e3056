"""q-learning: classical Q-learning (paper section 3, Algorithm 1, eq. 15) on the grid MDP of the
learners (`_grid`), the baseline IQL and IAVRL improve on.

Differences from IQL: no prior knowledge by default (all Q start at zero, Algorithm 1), the
exploration picks any action of the range (negative ones are not neglected) and a state counts as
violating only when its limits do (not when all its actions are negative). The terminal set, the
reward and penalty (23), the exploitation of step 8 and the convergence test of step 9 are the
same as IQL's, so the three learners differ only in what the paper changes."""

from dataclasses import dataclass

from ._grid import EXPLORE_ALL, RULE_Q_LEARNING, GridLearner, LearnerSettings
from .base import register


@dataclass
class QLearningSettings(LearnerSettings):
    prior: bool = False              # Algorithm 1 starts from Q = 0; true = the prior knowledge of section 5.1 step 3
    alpha: float = 0.8               # learning coefficient of (15), IQL's value (section 6.1)
    gamma: float = 0.8               # discount factor of (15), IQL's value (section 6.1)


@register
class QLearning(GridLearner):
    name = "q-learning"
    summary = "paper section 3, Algorithm 1: classical Q-learning (15) on the N x M grid"
    Settings = QLearningSettings
    rule = RULE_Q_LEARNING

    def explore_among(self, st):
        return EXPLORE_ALL
