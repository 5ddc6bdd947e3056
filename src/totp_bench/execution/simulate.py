"""The closed loop in time: the controller at its ticks, the drives and the plant's RK4 at the
sub-steps (Record: the time series at the control ticks).

Integration: classical fixed-step RK4 at `substeps` sub-steps per control period, h = 1 / (rate
substeps); the applied torque is constant within a sub-step, the drive's output clipped at the
sub-step's start speed. A fixed step fits a sampled controller (the torque changes at the
sub-step grid, an adaptive solver would restart there anyway); scipy.integrate.solve_ivp (RK45,
rtol 1e-8) took 3.3 s called per sub-step and 1.9 s called per tick on the reference case, against
0.15 s for this loop (docs/execution.md). An explicit
step must resolve the stiffest rate of the velocity dynamics, the friction's slope at rest
Fv + Fc / v_c (plus the loop's velocity gain when the loop closes at every sub-step): the run is
refused when h x that rate (Plant.stiffness, at the start pose) exceeds STABLE_HRATE (RK4 is
stable up to 2.785 on the negative real axis).

Time line: ticks t_k = k / rate, k = 0..N-1, the last one at or before T + settle_window. At
each tick the state is recorded, then the command is computed and the period integrated.
Under "hold" the command of the tick holds for the whole period (the drive clips it at every
sub-step's speed); under "interpolate" the command is recomputed at every sub-step from the
interpolated setpoints. Before the first tick the drive holds the first command (no slew from
zero at t = 0: the robot stands holding its start pose)."""

import math
import time
from dataclasses import dataclass

import numpy as np

from . import _kernels as K
from .controller import Law, gains, hold_torque, interpolated_setpoints, tick_setpoints
from .plant import RK4, Plant
from .reference import Reference
from .settings import ExecutionError, ExecutionSettings

STABLE_HRATE = 2.0


@dataclass
class Record:
    """The time series at the control ticks (row k: tick t_k)."""
    t: np.ndarray            # (N,) tick times [s]
    q: np.ndarray            # (N, n) plant state at the tick
    qd: np.ndarray           # (N, n)
    qdd: np.ndarray          # (N, n) plant acceleration at the tick under the torque applied then (ABA)
    tau_cmd: np.ndarray      # (N, n) the command at the tick (first sub-step of its period)
    tau_applied: np.ndarray  # (N, n) the torque the drives apply at the tick (first sub-step)
    saturated: np.ndarray    # (N, n) bool: the drive clipped on some sub-step of the tick's period
    saturated_tick: np.ndarray  # (N, n) bool: the drive clipped at the tick itself (its first sub-step)
    overspeed: np.ndarray    # (N, n) bool: the joint was beyond its top speed on some sub-step of the period
    demand: np.ndarray       # (N, n) largest |tau_cmd| / limit over the period's sub-steps
    q_ref: np.ndarray        # (N, n) the position setpoint at the tick
    s_ref: np.ndarray        # (N,) the reference's s at the tick (1 after T)
    motion: np.ndarray       # (N,) bool: the tick lies before T (False: the hold after T)
    T: float
    rate: float
    substeps: int
    wall_time: float         # [s] the time loop alone


def controller_rate(reference: Reference, settings: ExecutionSettings) -> float:
    if settings.rate is not None and abs(settings.rate - reference.rate) > 1e-9 * reference.rate:
        raise ExecutionError(f"the controller runs at {settings.rate:g} Hz but the reference is sampled at "
                             f"{reference.rate:g} Hz: give a reference at the controller rate "
                             "(reference_from_solution(problem, solution, rate))")
    return reference.rate


def check_step(plant: Plant, q0, h, extra_damping, settings) -> float:
    """h x the stiffest rate (module docstring); raises when above STABLE_HRATE."""
    lam = plant.stiffness(q0, extra_damping)
    if h * lam > STABLE_HRATE:
        need = math.ceil(h * lam * settings.substeps / STABLE_HRATE)   # h' = h S / S' with h' lam <= STABLE_HRATE
        raise ExecutionError(f"the RK4 sub-step h = {h * 1e6:.4g} us is too long for the plant's stiffest rate "
                             f"{lam:.4g} 1/s (friction slope Fv + Fc / v_c at rest, v_c = {settings.coulomb_velocity:g}"
                             f"; h x rate = {h * lam:.3g} > {STABLE_HRATE:g}): use at least {need} substeps, or a "
                             "larger coulomb_velocity")
    return h * lam


def simulate(reference: Reference, nominal, plant_robot=None, settings: ExecutionSettings | None = None) -> Record:
    """Run the reference in closed loop: nominal = the planning robot (gains, computed torque,
    hold torque), plant_robot = the robot executed (default: the nominal robot itself)."""
    settings = settings or ExecutionSettings()
    plant_robot = nominal if plant_robot is None else plant_robot
    if plant_robot.nq != reference.n or nominal.nq != reference.n:
        raise ExecutionError(f"the reference has {reference.n} joints, the robots {nominal.nq} and {plant_robot.nq}")
    rate = controller_rate(reference, settings)
    S = settings.substeps
    h = 1.0 / (rate * S)
    plant = Plant(plant_robot, settings.coulomb_velocity)
    n = plant.n
    q0 = reference.q[0]
    g = gains(nominal, q0, settings)
    interpolate = settings.setpoints == "interpolate"
    if interpolate:
        loop_damping = g.kd if settings.mode == "pd" else g.kd * np.diag(plant.mass_matrix(q0))
    else:
        loop_damping = None
    check_step(plant, q0, h, loop_damping, settings)

    N = int(math.floor((reference.T + settings.settle_window) * rate + 1e-9)) + 1
    tau_hold = hold_torque(reference, nominal, settings)
    ticks = tick_setpoints(reference, N, tau_hold)
    sp = interpolated_setpoints(reference, np.arange(N * S) * h, tau_hold) if interpolate else ticks
    law = Law(nominal, g, sp, settings)

    Q, V, A = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
    TC, TA = np.empty((N, n)), np.empty((N, n))
    SAT, SAT0, OVER = (np.zeros((N, n), np.bool_) for _ in range(3))
    DEM = np.zeros((N, n))
    q = np.array(reference.q[0], float)
    v = np.array(reference.qd[0], float)
    cmd, applied, limit = np.empty(n), np.empty(n), np.empty(n)
    rk = RK4(plant)
    step = plant.max_step(settings.torque_rate, h)
    drive = K.drive
    cs, ct, cn, csl, ctop = plant.curve_tables()
    command = law.command
    t0 = time.perf_counter()
    law.command(0, q, v, cmd)
    prev = cmd.copy()
    for k in range(N):
        Q[k] = q
        V[k] = v
        sat_k, sat0_k, over_k, dem_k = SAT[k], SAT0[k], OVER[k], DEM[k]
        for i in range(S):
            if interpolate:
                command(k * S + i, q, v, cmd)
            elif i == 0:
                command(k, q, v, cmd)
            drive(cmd, v, prev, cs, ct, cn, csl, ctop, step, i == 0, applied, limit, sat_k, sat0_k, over_k, dem_k)
            if i == 0:
                TC[k] = cmd
                TA[k] = applied
                A[k] = rk.step(q, v, applied, h)
            else:
                rk.step(q, v, applied, h)
            prev[:] = applied
    wall = time.perf_counter() - t0
    s_ref = np.where(ticks.motion, reference.s[np.minimum(np.arange(N), reference.ticks - 1)], reference.s[-1])
    return Record(t=np.arange(N) / rate, q=Q, qd=V, qdd=A, tau_cmd=TC, tau_applied=TA, saturated=SAT, saturated_tick=SAT0,
                  overspeed=OVER, demand=DEM,
                  q_ref=ticks.q, s_ref=s_ref, motion=ticks.motion.copy(), T=reference.T, rate=rate, substeps=S,
                  wall_time=wall)
