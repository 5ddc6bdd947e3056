"""iql: the improved Q-learning of section 5.1, steps 1-9, on the grid MDP of the learners (`_mdp`,
`_actions`, `_qstore`). A variant of q-learning: subclasses q_learning.QLearning (its settings
QLearningSettings), whose choice, update, episode and kernels it runs with two switches on.

Step 3 prior knowledge (+-25 (sd_k + sd_{k+1}), section 6.1) and terminal set; step 5
epsilon-greedy over the action range of section 4.2 with negative actions neglected; step 6 end on
reaching or crossing the terminal set; step 7 a next state violates when its limits do or every
action it has is negative; update (15) with alpha = gamma = 0.8 and the reward / penalty (23),
mu = 1.25; step 8 exploitation with epsilon = 0 after each successful exploration; step 9 until the
exploitation return is no longer updated or 500,000 episodes. The update, the episode and step 9
are Algorithm 1's (`q_learning.episode`, `_loop.converged`): what section 5.1 changes are the
switches `neglect_negative` (step 5, `q_learning.choose`) and `negative_counts` (step 7,
`_qstore.violates`), and the prior knowledge. The readings of the text: docs/rl-readings.md.

  step  what                                      function
  1, 2  N points (4.11), the N x M grid (4.12)    problem.scenario.discretise; _levels.grid_delta
  3     prior knowledge, its terminal set and     _mdp._prior_knowledge (_nigm.nigm_kernel);
        its prior Q values (6.1)                  _loop.begin -> _qstore.set_prior
  4     (0, 0) the initial state                  q_learning.episode; _loop.next_episode
  5     epsilon-greedy, negative actions          q_learning.choose (_qstore.pick_nonnegative,
        neglected                                 _qstore.greedy); the range _actions.action_range
  6, 7  the terminal set reached or crossed; the  _qstore.transition (_mdp.hits_terminal,
        next state violates                       _qstore.violates); _loop.explored
  (15)  the update of each step, (23) rewards     q_learning.episode (_qstore.set_q, _qstore.max_q)
  8     epsilon = 0: the exploitation, return     q_learning.episode(explore=False); _loop.exploited
  9     until the return is no longer updated     _loop.converged (_loop.window_passed)
  4-9   the loop                                  q_learning_learn_kernel of _kernels.kernels"""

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
