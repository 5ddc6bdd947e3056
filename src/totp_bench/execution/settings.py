"""The settings of a closed-loop execution (ExecutionSettings) and its error (ExecutionError).

Defaults are those of a typical industrial servo drive in cyclic-synchronous-position use: a
1 kHz setpoint stream (the rate of the reference), a position loop of 15 Hz bandwidth, critically
damped, on a current loop fast enough to be ideal (no torque-rate limit). Every modelling choice
they switch is stated once, in docs/execution.md."""

import math
from dataclasses import asdict, dataclass

from ..errors import TotpError

MODES = ("pd", "computed-torque")
SETPOINTS = ("hold", "interpolate")
HOLD_TORQUES = ("gravity", "last")


class ExecutionError(TotpError):
    """A closed-loop execution cannot be run as asked (settings, reference or robots at fault)."""


@dataclass(frozen=True)
class ExecutionSettings:
    rate: float | None = None        # controller rate [Hz]; None = the reference's own sample rate (must equal it)
    mode: str = "pd"                 # "pd": tau_ff + decentralised PD on the nominal reflected inertia;
                                     # "computed-torque": M_nom(q)(qdd_ref + Kp e + Kd e') + nle_nom + friction_nom
    bandwidth: float = 15.0          # position-loop bandwidth [Hz] (w = 2 pi bandwidth); 0 = feedforward only
    damping: float = 1.0             # damping ratio zeta of the position loop (1 = critically damped)
    setpoints: str = "hold"          # "hold": the command of each tick held until the next (zero-order hold);
                                     # "interpolate": the drive interpolates q_ref, qd_ref, tau_ff linearly between
                                     # ticks and closes its loop at every integrator sub-step
    substeps: int = 8                # fixed-step RK4 sub-steps per control period (8 at 1 kHz: h = 125 us)
    torque_rate: float | None = None  # current-loop slew limit: the applied torque moves at most torque_rate x the
                                      # joint's peak torque per second (e.g. 2000 = full torque in 0.5 ms); None = none
    settle_window: float = 0.5       # [s] the final setpoint is held this long after T
    settle_tolerance: float = 0.05e-3  # [m] the tool within this of the path end counts as arrived (0.05 mm)
    rest_tolerance: float = 1e-3     # [rad/s, m/s for a prismatic joint] every |qd_j| below this counts as at rest
    coulomb_velocity: float = 0.01   # [rad/s] v_c of the plant's Coulomb friction Fc tanh(qd / v_c): 0 at rest,
                                     # 99.5 % of Fc beyond 3 v_c (the RK4 step must resolve it: see stability)
    hold_torque: str = "gravity"     # feedforward held after T: "gravity" = the nominal gravity torque at q_end
                                     # (the rest torque); "last" = tau of the reference's final sample (which
                                     # carries the final deceleration)

    def __post_init__(self):
        def positive(name, allow_zero=False, allow_none=False):
            v = getattr(self, name)
            if v is None and allow_none:
                return
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and (
                v >= 0 if allow_zero else v > 0)
            if not ok:
                raise ExecutionError(f"execution setting {name} = {v!r}: must be a finite number "
                                     f"{'>= 0' if allow_zero else '> 0'}")
        positive("rate", allow_none=True)
        positive("bandwidth", allow_zero=True)
        positive("damping", allow_zero=True)
        positive("torque_rate", allow_none=True)
        positive("settle_window", allow_zero=True)
        positive("settle_tolerance")
        positive("rest_tolerance")
        positive("coulomb_velocity")
        for name, allowed in (("mode", MODES), ("setpoints", SETPOINTS), ("hold_torque", HOLD_TORQUES)):
            if getattr(self, name) not in allowed:
                raise ExecutionError(f"execution setting {name} = {getattr(self, name)!r}: use one of "
                                     f"{', '.join(allowed)}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ExecutionError(f"execution setting substeps = {self.substeps!r}: must be an integer >= 1")

    def as_dict(self) -> dict:
        return asdict(self)
