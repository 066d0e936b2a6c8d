"""Three cascaded PI loops per drive (MODEL.md section 5, paper Fig. 7).

    position:  omega_ref = sat_w( n theta_cmd' + Kp_p e_theta + Ki_p int e_theta ),
               e_theta = theta_cmd - theta_C
    speed:     i_ref     = sat_i( Kp_w e_omega + Ki_w int e_omega ),  e_omega = omega_ref - omega_M
    current:   V         = sat_V( Kp_i e_i     + Ki_i int e_i     ),  e_i     = i_ref - i

The position loop adds the commanded cam rate through the gear, n theta_cmd'
(speed feedforward, with ``feedforward = True``): the PI then only corrects the
tracking error, so its integrator does not wind up over the move and the
throw does not overshoot.  Without it the loop is the paper's plain PI.
Units: omega_ref is a motor-speed reference [rad/s], i_ref [A], V [V].  Each
saturation is symmetric (motor speed limit, current limit, supply voltage).
Anti-windup by clamping: an integrator stops while its loop is saturated and
its error would drive it further in.  All arrays are vectorised over drives.

The continuous controller integrates its three integrators in the solver;
:class:`SampledCascade` is the same law sampled at a fixed rate with a
zero-order hold, its integrators updated by the forward-Euler sum at each
sample.  ``opened`` lets one drive's position loop be cut for margins: the
plant then sees an external motor-speed reference instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from switchtwin.control.command import SigmoidCommand
from switchtwin.errors import require_nonnegative, require_positive
from switchtwin.sensors import Sensors


@dataclass(frozen=True)
class CascadeGains:
    """PI gains of the three loops and their limits (SI).

    position_kp [1/s] and position_ki [1/s^2]: motor-speed reference per rad
    of cam-angle error; speed_kp [A s/rad], speed_ki [A/rad]; current_kp
    [V/A], current_ki [V/(A s)]; speed_limit [rad/s] (motor), current_limit [A];
    gear_ratio n [-] for the speed feedforward n theta_cmd', used when ``feedforward``.
    """

    position_kp: float
    position_ki: float
    speed_kp: float
    speed_ki: float
    current_kp: float
    current_ki: float
    speed_limit: float
    current_limit: float
    gear_ratio: float = 1.0
    feedforward: bool = True

    def __post_init__(self) -> None:
        for name in ("gear_ratio", "position_kp", "speed_kp", "current_kp", "speed_limit",
                     "current_limit"):
            require_positive(f"control.{name}", getattr(self, name))
        for name in ("position_ki", "speed_ki", "current_ki"):
            require_nonnegative(f"control.{name}", getattr(self, name))


@dataclass(frozen=True)
class LoopSignals:
    """The cascade's outputs for each drive: the voltage demand [V], the integrators'
    rates (..., 3 n_drives: position, speed, current loops) and the position loop's own
    output omega_ref [rad/s]."""

    voltage: NDArray
    rates: NDArray
    position_output: NDArray


@dataclass(frozen=True)
class CascadedPI:
    """The continuous cascade for ``n_drives`` drives (see the module docstring).

    ``supply_voltage`` [V] is the voltage limit; ``opened`` an optional drive
    index whose position-loop output is replaced by ``injection`` (a function
    of time, or a constant, [rad/s]) for loop-transfer measurements, or, with
    ``additive``, has the injection added to it (the loop stays closed: a
    frequency sweep).
    """

    gains: CascadeGains
    command: SigmoidCommand
    n_drives: int
    supply_voltage: float
    opened: int | None = None
    injection: object = 0.0
    additive: bool = False
    n_states: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_states", 3 * self.n_drives)

    def split(self, state: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        n = self.n_drives
        return state[..., :n], state[..., n:2 * n], state[..., 2 * n:]

    def signals(self, t: float, state: NDArray, sensors: Sensors) -> LoopSignals:
        """The loops at ``t`` for ``state`` (3 n_drives: the position, speed and current
        integrators) and the sensors' readings, by the compiled law :func:`cascade`."""
        position, speed, current = self.split(np.asarray(state, dtype=float))
        gains = np.array([packed_gains(self.gains, self.supply_voltage)])
        command, command_rate = self.command(t), self.command.rate(t)
        voltage = np.empty(self.n_drives)
        rates = np.empty((3, self.n_drives))
        own = np.empty(self.n_drives)
        jac = np.zeros((5, 6))
        for d in range(self.n_drives):
            add, cut = 0.0, math.nan
            if self.opened == d:
                injected = self.injection(t) if callable(self.injection) else self.injection
                add, cut = (injected, math.nan) if self.additive else (0.0, injected)
            voltage[d], *rate, own[d] = cascade(
                gains, 0, command, command_rate, float(sensors.cam_angle[d]),
                float(sensors.motor_speed[d]), float(sensors.current[d]), float(position[d]),
                float(speed[d]), float(current[d]), add, cut, jac)
            rates[:, d] = rate
        rates = rates.ravel()
        if sensors.powered is not None:
            rates = np.where(np.tile(sensors.powered, 3), rates, 0.0)
        return LoopSignals(voltage, rates, own)

    def position_output(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        """The position loops' own outputs omega_ref [rad/s], before any opening."""
        return self.signals(t, state, sensors).position_output

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        """Integrators that hold the drives still where they are.

        The position integrator is set so omega_ref = 0 at the present angle error,
        the speed integrator gives the present (holding) current, and the current
        integrator the voltage that holds it (no motion, so no back EMF).
        """
        g = self.gains
        error = self.command(0.0) - sensors.cam_angle
        position = np.where(g.position_ki > 0, -g.position_kp * error / max(g.position_ki,
                                                                           1e-300), 0.0)
        speed = sensors.current / g.speed_ki if g.speed_ki > 0 else np.zeros(self.n_drives)
        current = holding_voltage / g.current_ki if g.current_ki > 0 else np.zeros(
            self.n_drives)
        return np.concatenate([position, speed, current])

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        return self.signals(t, state, sensors).voltage

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray:
        return self.signals(t, state, sensors).rates


@dataclass(frozen=True)
class SampledCascade:
    """The cascade sampled every ``period`` [s] with a zero-order hold.

    State: the three integrators per drive and the held voltage.  Between
    samples nothing changes; at each sample (a scheduled event) the loops are
    evaluated on the sensors and the integrators advance by rate x period.
    """

    continuous: CascadedPI
    period: float
    n_states: int = field(init=False)

    def __post_init__(self) -> None:
        require_positive("control.sample_period", self.period, "s")
        object.__setattr__(self, "n_states", 4 * self.continuous.n_drives)

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        integrators = self.continuous.initial_state(sensors, holding_voltage)
        voltage = self.continuous.voltage(0.0, integrators, sensors)
        return np.concatenate([integrators, voltage])

    def sample(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        """The state after the sample at time ``t``."""
        n3 = 3 * self.continuous.n_drives
        signals = self.continuous.signals(t, state[..., :n3], sensors)
        integrators = state[..., :n3] + self.period * signals.rates
        return np.concatenate([integrators, signals.voltage], axis=-1)

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        return state[..., 3 * self.continuous.n_drives:]

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray:
        return np.zeros_like(state)


# -- the law, compiled: the one definition both integration paths run ---------------------
#: Gains of one drive's cascade as the compiled law takes them.
PACKED_GAINS = ("position_kp", "position_ki", "speed_kp", "speed_ki", "current_kp",
                "current_ki", "speed_limit", "current_limit", "feedforward_gain",
                "supply_voltage")
(KPP_, KIP_, KPW_, KIW_, KPI_, KII_, WLIM_, ILIM_, FF_, VSUP_) = range(len(PACKED_GAINS))


def packed_gains(gains: CascadeGains, supply_voltage: float) -> tuple[float, ...]:
    """One drive's gains in the order of :data:`PACKED_GAINS`."""
    return (gains.position_kp, gains.position_ki, gains.speed_kp, gains.speed_ki,
            gains.current_kp, gains.current_ki, gains.speed_limit, gains.current_limit,
            gains.gear_ratio if gains.feedforward else 0.0, supply_voltage)


@njit(cache=True, error_model="numpy")
def _pi_stage(error, integral, kp, ki, limit, feedforward):
    """Saturated PI output, the back-calculated integrator rate, whether it saturates."""
    raw = feedforward + kp * error + ki * integral
    output = min(max(raw, -limit), limit)
    return output, error + (output - raw) / kp, raw > limit or raw < -limit


@njit(cache=True, error_model="numpy")
def cascade(gains, row, command, command_rate, angle, motor_speed, current, int_position,
            int_speed, int_current, speed_add, speed_set, jac):
    """The three cascaded PI loops of one drive (see the module docstring).

    ``gains[row]`` is a row of :data:`PACKED_GAINS`; readings: cam ``angle`` [rad],
    ``motor_speed`` [rad/s], ``current`` [A]; the three integrators.  ``speed_add`` [rad/s]
    is added to the position loop's output (a frequency-sweep injection, 0 for none);
    ``speed_set`` replaces it (a cut loop, NaN for none).  Returns (voltage demand [V],
    the integrators' rates, the position loop's own output [rad/s]) and writes their
    derivatives by (angle, motor speed, current, int_position, int_speed, int_current)
    into ``jac`` (5, 6), rows in the order returned.
    """
    kpp, kip, kpw, kiw = gains[row, KPP_], gains[row, KIP_], gains[row, KPW_], gains[row, KIW_]
    kpi, kii = gains[row, KPI_], gains[row, KII_]
    for i in range(5):
        for j in range(6):
            jac[i, j] = 0.0
    # Position: omega_ref = sat(n theta_cmd' + Kp e + Ki int e), e = theta_cmd - theta.
    own, rate_p, sat_p = _pi_stage(command - angle, int_position, kpp, kip, gains[row, WLIM_],
                                   gains[row, FF_] * command_rate)
    g_own_angle = 0.0 if sat_p else -kpp
    g_own_ip = 0.0 if sat_p else kip
    jac[4, 0], jac[4, 3] = g_own_angle, g_own_ip
    jac[1, 0] = -1.0 + (g_own_angle + kpp) / kpp
    jac[1, 3] = (g_own_ip - kip) / kpp
    # The speed reference the speed loop sees: the loop's own, with an injection.
    g_ref_angle, g_ref_ip = g_own_angle, g_own_ip
    if speed_set == speed_set:                     # not NaN: the loop is cut
        reference, g_ref_angle, g_ref_ip = speed_set, 0.0, 0.0
    elif speed_add != 0.0:
        raw = own + speed_add
        reference = min(max(raw, -gains[row, WLIM_]), gains[row, WLIM_])
        if reference != raw:
            g_ref_angle, g_ref_ip = 0.0, 0.0
    else:
        reference = own
    # Speed: i_ref = sat(Kp e + Ki int e), e = omega_ref - omega_M.
    current_ref, rate_w, sat_w = _pi_stage(reference - motor_speed, int_speed, kpw, kiw,
                                           gains[row, ILIM_], 0.0)
    g_raw_w = (kpw * g_ref_angle, -kpw, 0.0, kpw * g_ref_ip, kiw, 0.0)
    for j in range(6):
        g_iref = 0.0 if sat_w else g_raw_w[j]
        jac[2, j] = ((g_ref_angle if j == 0 else g_ref_ip if j == 3 else 0.0)
                     - (1.0 if j == 1 else 0.0) + (g_iref - g_raw_w[j]) / kpw)
    # Current: V = sat(Kp e + Ki int e), e = i_ref - i.
    voltage, rate_i, sat_i = _pi_stage(current_ref - current, int_current, kpi, kii,
                                       gains[row, VSUP_], 0.0)
    for j in range(6):
        g_iref = 0.0 if sat_w else g_raw_w[j]
        g_raw_i = kpi * g_iref - (kpi if j == 2 else 0.0) + (kii if j == 5 else 0.0)
        g_v = 0.0 if sat_i else g_raw_i
        jac[0, j] = g_v
        jac[3, j] = g_iref - (1.0 if j == 2 else 0.0) + (g_v - g_raw_i) / kpi
    return voltage, rate_p, rate_w, rate_i, own
