"""iavrl: the improved action-value function RL of section 5.2 on the grid MDP of `_grid`.

The steps of IQL (section 5.1) with two changes. The update is the multi-step action-value
function (25): after an episode that violates at step K, every step k of it gets
Q(S_k, A_k) <- R_{k+1} + rho^(K-k) R_{K+1} (rho = 0.8; R of eq. 23, R_{K+1} the penalty); after a
successful episode every step gets Q(S_k, A_k) <- R_{k+1} (the text defines (25) for violations
only; `success_update`). And a state is explored only while its range has untried actions. Prior
Q values +(sd_k + sd_{k+1}) / -1.25 (sd_k + sd_{k+1}) (section 6.1). The readings of the text:
docs/rl-readings.md."""

from dataclasses import dataclass

from ._grid import EXPLORE_NONNEGATIVE, EXPLORE_UNTRIED, RULE_IAVRL, GridLearner, LearnerSettings
from .base import register


@dataclass
class IAVRLSettings(LearnerSettings):
    rho: float = 0.8                 # discount factor of (25) (section 6.1)
    prior_reward: float = 1.0        # prior Q = +(sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 1.25      # prior Q = -1.25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    violation_step: str = "penalty"  # (25) at k = K: "penalty" Q = R_{K+1}; "double" Q = R_{K+1} + rho^0 R_{K+1}
    success_update: str = "reward"   # (25) after a successful episode: "reward" Q = R_{k+1}; "final-reward" adds
                                     # rho^(K-k) R_{K+1}
    explore_among: str = "untried"   # section 5.2: an exploration step picks an "untried" action, or any
                                     # "non-negative" one
    convergence: str = "fixed-point"  # step 9: "fixed-point" (no untried action left on the exploitation path),
                                      # "unchanged" or "no-better"


@register
class IAVRL(GridLearner):
    name = "iavrl"
    summary = "paper section 5.2: multi-step action-value function (25), explores only untried actions"
    Settings = IAVRLSettings
    rule = RULE_IAVRL
    convergence_tests = ("fixed-point", "unchanged", "no-better")

    def hyper(self, st):
        return 0.0, 0.0, st.rho, st.violation_step == "double", st.success_update == "final-reward"

    def explore_among(self, st):
        return EXPLORE_UNTRIED if st.explore_among == "untried" else EXPLORE_NONNEGATIVE
