"""iql: the improved Q-learning of section 5.1, steps 1-9, on the grid MDP of `_grid`.

Step 3 prior knowledge (+-25 (sd_k + sd_{k+1}), section 6.1) and terminal set; step 5
epsilon-greedy over the action range of section 4.2 with negative actions neglected; step 6 end on
reaching or crossing the terminal set; step 7 a next state violates when its limits do or every
action it has is negative; update (15) with alpha = gamma = 0.8 and the reward / penalty (23),
mu = 1.25; step 8 exploitation with epsilon = 0 after each successful exploration; step 9 until the
exploitation return is no longer updated or 500,000 episodes. The update, the episode and step 9
are Algorithm 1's (`q_learning.episode`, `q_learning.converged`): what section 5.1 changes are the
switches `neglect_negative` (step 5, `q_learning.choose`) and `negative_counts` (step 7,
`_grid.violates`), and the prior knowledge. The readings of the text: docs/rl-readings.md."""

from dataclasses import dataclass

from .base import register
from .q_learning import QLearning, QLearningSettings


@dataclass
class IQLSettings(QLearningSettings):
    prior: bool = True               # step 3: prior knowledge (NIGM under constant torque) and its terminal set;
                                     # false = NIGM's braking curve
    alpha: float = 0.8               # learning coefficient of (15) (section 6.1)
    gamma: float = 0.8               # discount factor of (15) (section 6.1)


@register
class IQL(QLearning):
    name = "iql"
    summary = "paper section 5.1: improved Q-learning with prior knowledge on the N x M grid"
    Settings = IQLSettings
    neglect_negative = True
    negative_counts = True
