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
:class:`SampledCascade` is the same law as a digital drive runs it: each loop
sampled at its own rate, quantised readings, a computation delay and
zero-order holds (:mod:`switchtwin.control.sampling`), its integrators
updated by the forward-Euler sum at each of their samples.  ``opened`` lets
one drive's position loop be cut for margins: the plant then sees an external
motor-speed reference instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from switchtwin.control.command import SigmoidCommand
from switchtwin.control.sampling import Sampling
from switchtwin.errors import InputError, require_nonnegative, require_positive
from switchtwin.sensors import Sensors


@dataclass(frozen=True)
class CascadeGains:
    """PI gains of the three loops and their limits (SI).

    position_kp [1/s] and position_ki [1/s^2]: motor-speed reference per rad
    of cam-angle error; speed_kp [A s/rad], speed_ki [A/rad]; current_kp
    [V/A], current_ki [V/(A s)]; speed_limit [rad/s] (motor), current_limit [A];
    gear_ratio n [-] for the speed feedforward n theta_cmd', used when ``feedforward``.

    ``direct_on_line``: no loops at all, but the contactor of a point machine's motor: the
    full supply voltage in the direction of the last commanded move, from the command's
    step until the drive is cut (its end-of-stroke limit switch, a trip); its gains are
    then all 0 (:meth:`contactor`), and the cascade's integrators stay at 0.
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
    direct_on_line: bool = False

    @classmethod
    def contactor(cls, gear_ratio: float = 1.0) -> CascadeGains:
        """A direct-on-line contactor's row (see the class docstring)."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf, math.inf, gear_ratio,
                   feedforward=False, direct_on_line=True)

    def __post_init__(self) -> None:
        if self.direct_on_line:
            require_positive("control.gear_ratio", self.gear_ratio)
            if any(getattr(self, name) != 0.0 for name in (
                    "position_kp", "position_ki", "speed_kp", "speed_ki", "current_kp",
                    "current_ki")) or self.feedforward:
                raise InputError("control.direct_on_line", True,
                                 "a contactor without gains or feedforward (all 0)")
            return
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
        if self.gains.direct_on_line:
            voltage[:] = contactor_voltage(gains, 0, self.command.direction(t))
            rates[:] = 0.0
            own[:] = 0.0
            return LoopSignals(voltage, rates.ravel(), own)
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


#: The blocks of a :class:`SampledCascade`'s state, ``n_drives`` entries each: the three
#: integrators; the position loop's held output omega_ref [rad/s]; the speed loop's inputs
#: at its last sample (its reference [rad/s], its speed reading [rad/s], its integrator
#: before that sample's update), which give its output i_ref again through the law; the
#: same inputs as an analog current loop sees them (the delayed copy); the motor
#: encoder's last reading [rad]; the voltage applied and the one computed, pending its
#: delay [V].
SAMPLED_BLOCKS = ("int_position", "int_speed", "int_current", "speed_reference",
                  "speed_input_reference", "speed_input_reading", "speed_input_integral",
                  "applied_reference", "applied_reading", "applied_integral", "motor_reading",
                  "applied_voltage", "pending_voltage")
_B = {name: k for k, name in enumerate(SAMPLED_BLOCKS)}


@dataclass(frozen=True)
class SampledCascade:
    """The cascade as a digital drive runs it: each loop sampled at its own rate,
    quantised readings, a computation delay, zero-order holds (:mod:`switchtwin.control.
    sampling`).  The law is the compiled :func:`cascade`, called at each sample with the
    readings of the loops that sample then and, for those that do not, the inputs they
    last sampled (which give their held outputs again); the integrators advance by the
    forward-Euler sum, rate x the loop's period, the rate with the law's anti-windup.

    ``sampling`` says how (:class:`~switchtwin.control.sampling.Sampling`); without it,
    every loop samples every ``period`` [s], readings exact, no delay.  The state is
    :data:`SAMPLED_BLOCKS`; it changes at the scheduled events every :attr:`period` (the
    tick, :attr:`Sampling.tick`), and between them only where a loop is analog: an
    analog current (and speed) loop integrates continuously on the live readings from
    the delayed output of the sampled loops.
    """

    continuous: CascadedPI
    period: float = 0.0
    sampling: Sampling | None = None
    n_states: int = field(init=False)

    def __post_init__(self) -> None:
        if self.sampling is None:
            require_positive("control.sample_period", self.period, "s")
            object.__setattr__(self, "sampling", Sampling.single_rate(1.0 / self.period))
        elif self.period not in (0.0, self.sampling.tick):
            raise InputError("control.sample_period", self.period,
                             f"0 or the sampling's tick ({self.sampling.tick:g} s)")
        if self.continuous.opened is not None:
            raise InputError("control.opened", self.continuous.opened,
                             "None: a sampled cascade is analysed by its discrete "
                             "linearisation (switchtwin.control.sampled_margins), not cut")
        sampling = self.sampling
        if sampling.adc_bits and sampling.adc_full_scale <= self.continuous.gains.current_limit:
            raise InputError(f"{sampling.where}.adc_full_scale_A", sampling.adc_full_scale,
                             f"> the current limit {self.continuous.gains.current_limit:g} A "
                             f"(the ADC must read the currents the speed loop asks for)")
        object.__setattr__(self, "period", sampling.tick)
        object.__setattr__(self, "n_states", len(SAMPLED_BLOCKS) * self.continuous.n_drives)
        law = self.continuous
        object.__setattr__(self, "_gains", np.array([packed_gains(law.gains,
                                                                  law.supply_voltage)]))
        object.__setattr__(self, "_last_analog", None)

    def continuous_inputs(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """What the voltage and the analog integrators' rates depend on between ticks:
        (blocks of :data:`SAMPLED_BLOCKS`, readings of :class:`Sensors`)."""
        s = self.sampling
        if s.current_rate > 0.0:
            return ("applied_voltage",), ()
        if s.speed_rate > 0.0:
            return (("int_current", "applied_reference", "applied_reading", "applied_integral"),
                    ("current",))
        return ("int_speed", "int_current", "applied_reference"), ("current", "motor_speed")

    def blocks(self, state: NDArray) -> NDArray:
        """``state`` (n_states,) as a (len(SAMPLED_BLOCKS), n_drives) view."""
        return state.reshape(len(SAMPLED_BLOCKS), self.continuous.n_drives)

    def _law(self, t: float | None, b: NDArray, angle: NDArray, speed: NDArray,
             current: NDArray, int_speed: NDArray, speed_set: NDArray
             ) -> tuple[NDArray, NDArray, NDArray]:
        """The compiled law on every drive: (voltage, rates (3, n), omega_ref own); ``t``
        None where the position loop's output is not used (no command needed)."""
        law = self.continuous
        n = law.n_drives
        voltage, rates, own = np.empty(n), np.empty((3, n)), np.empty(n)
        command = (0.0, 0.0) if t is None else (float(law.command(t)),
                                                float(law.command.rate(t)))
        cascade_drives(self._gains, *command,
                       np.ascontiguousarray(angle, dtype=float),
                       np.ascontiguousarray(speed, dtype=float),
                       np.ascontiguousarray(current, dtype=float),
                       np.ascontiguousarray(b[_B["int_position"]]),
                       np.ascontiguousarray(int_speed, dtype=float),
                       np.ascontiguousarray(b[_B["int_current"]]),
                       np.ascontiguousarray(speed_set, dtype=float), voltage, rates, own)
        return voltage, rates, own

    def initial_state(self, sensors: Sensors, holding_voltage: NDArray) -> NDArray:
        """Integrators that hold the drives still (:meth:`CascadedPI.initial_state`, on
        the quantised readings), and every held signal as if sampled at t = 0."""
        s, n = self.sampling, self.continuous.n_drives
        digital_current = s.current_rate > 0.0
        read = Sensors(s.current_reading(sensors.current) if digital_current
                       else np.asarray(sensors.current, dtype=float), sensors.motor_angle,
                       sensors.motor_speed, s.cam_reading(sensors.cam_angle), sensors.cam_speed,
                       sensors.powered)
        state = np.zeros(self.n_states)
        b = self.blocks(state)
        b[:3] = np.asarray(self.continuous.initial_state(read, holding_voltage)).reshape(3, n)
        speed = (np.zeros(n) if s.speed_sensor == "encoder"      # at rest: two equal readings
                 else np.asarray(sensors.motor_speed, dtype=float))
        voltage, _, own = self._law(0.0, b, read.cam_angle, speed, read.current,
                                    b[_B["int_speed"]], np.full(n, np.nan))
        b[_B["speed_reference"]] = own
        for prefix in ("speed_input", "applied"):
            b[_B[f"{prefix}_reference"]] = own
            b[_B[f"{prefix}_reading"]] = speed
            b[_B[f"{prefix}_integral"]] = b[_B["int_speed"]]
        b[_B["motor_reading"]] = s.motor_reading(sensors.motor_angle)
        b[_B["applied_voltage"]] = b[_B["pending_voltage"]] = voltage
        return state

    def sample(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        """The state after the tick at time ``t`` [s] (:meth:`Sampling.actions`)."""
        s = self.sampling
        actions = s.actions(s.tick_index(t))
        new = np.array(state, dtype=float)
        b = self.blocks(new)
        if actions.apply_first:
            self._apply(b)
        if actions.computes:
            self._compute(t, actions, b, sensors)
        if actions.apply_last:
            self._apply(b)
        return new

    def _apply(self, b: NDArray) -> None:
        """The delayed output reaches the plant: the voltage, or the inputs from which an
        analog current (and speed) loop takes its reference."""
        if self.sampling.current_rate > 0.0:
            b[_B["applied_voltage"]] = b[_B["pending_voltage"]]
        else:
            for name in ("reference", "reading", "integral"):
                b[_B[f"applied_{name}"]] = b[_B[f"speed_input_{name}"]]

    def _compute(self, t: float, actions, b: NDArray, sensors: Sensors) -> None:
        """The loops that sample at this tick read, compute and advance (class doc)."""
        s, n = self.sampling, self.continuous.n_drives
        analog_speed = s.speed_rate == 0.0
        angle = s.cam_reading(sensors.cam_angle)
        if actions.speed and s.speed_sensor == "encoder":
            reading = s.motor_reading(sensors.motor_angle)
            speed = (reading - b[_B["motor_reading"]]) / s.period("speed")
            b[_B["motor_reading"]] = reading
        elif actions.speed or analog_speed:
            speed = np.asarray(sensors.motor_speed, dtype=float)
        else:
            speed = b[_B["speed_input_reading"]].copy()
        current = (s.current_reading(sensors.current) if actions.current
                   else np.asarray(sensors.current, dtype=float))
        held_reference = b[_B["speed_reference"]].copy()
        speed_set = np.full(n, np.nan) if actions.position else held_reference
        int_speed = (b[_B["int_speed"]].copy() if actions.speed or analog_speed
                     else b[_B["speed_input_integral"]].copy())
        voltage, rates, own = self._law(t, b, angle, speed, current, int_speed, speed_set)
        if sensors.powered is not None:
            rates = np.where(sensors.powered[None, :], rates, 0.0)
        if actions.position:
            b[_B["int_position"]] += s.period("position") * rates[0]
            b[_B["speed_reference"]] = own
            b[_B["speed_input_reference"]] = own
        if actions.speed:
            b[_B["speed_input_reference"]] = own if actions.position else held_reference
            b[_B["speed_input_reading"]] = speed
            b[_B["speed_input_integral"]] = int_speed
            b[_B["int_speed"]] += s.period("speed") * rates[1]
        if actions.current:
            b[_B["int_current"]] += s.period("current") * rates[2]
            b[_B["pending_voltage"]] = voltage

    def _analog(self, t: float, state: NDArray, sensors: Sensors
                ) -> tuple[NDArray, NDArray]:
        """The analog loops on the live readings: (voltage [V], rates (3, n)); the last
        call's result is kept (the right-hand side asks for the voltage, then the rates,
        of the same state)."""
        s = self.sampling
        state = np.asarray(state, dtype=float)
        key = (state.tobytes(), np.asarray(sensors.current, dtype=float).tobytes(),
               np.asarray(sensors.motor_speed, dtype=float).tobytes(),
               None if sensors.powered is None else sensors.powered.tobytes())
        kept = self._last_analog
        if kept is not None and kept[0] == key:
            return kept[1]
        b = self.blocks(state)
        analog_speed = s.speed_rate == 0.0
        speed = (np.asarray(sensors.motor_speed, dtype=float) if analog_speed
                 else b[_B["applied_reading"]])
        int_speed = b[_B["int_speed"]] if analog_speed else b[_B["applied_integral"]]
        voltage, rates, _ = self._law(None, b, b[_B["speed_reference"]], speed,
                                      sensors.current, int_speed, b[_B["applied_reference"]])
        if sensors.powered is not None:
            rates = np.where(sensors.powered[None, :], rates, 0.0)
        object.__setattr__(self, "_last_analog", (key, (voltage, rates)))
        return voltage, rates

    def voltage(self, t: float, state: NDArray, sensors: Sensors) -> NDArray:
        """The voltage demand [V]: the held output of a sampled current loop, or what the
        analog loops make of the held reference and the live readings."""
        if self.sampling.current_rate > 0.0:
            return self.blocks(np.asarray(state, dtype=float))[_B["applied_voltage"]].copy()
        return self._analog(t, state, sensors)[0].copy()

    def derivative(self, t: float, state: NDArray, sensors: Sensors,
                   applied_voltage: NDArray) -> NDArray:
        """Zero but for the integrators of analog loops."""
        out = np.zeros(self.n_states)
        s = self.sampling
        if s.current_rate > 0.0:
            return out
        rates = self._analog(t, state, sensors)[1]
        b = self.blocks(out)
        b[_B["int_current"]] = rates[2]
        if s.speed_rate == 0.0:
            b[_B["int_speed"]] = rates[1]
        return out


# -- the law, compiled: the one definition both integration paths run ---------------------
#: Gains of one drive's cascade as the compiled law takes them.
PACKED_GAINS = ("position_kp", "position_ki", "speed_kp", "speed_ki", "current_kp",
                "current_ki", "speed_limit", "current_limit", "feedforward_gain",
                "supply_voltage", "direct_on_line")
(KPP_, KIP_, KPW_, KIW_, KPI_, KII_, WLIM_, ILIM_, FF_, VSUP_, DOL_) = range(len(PACKED_GAINS))


def packed_gains(gains: CascadeGains, supply_voltage: float) -> tuple[float, ...]:
    """One drive's gains in the order of :data:`PACKED_GAINS`."""
    return (gains.position_kp, gains.position_ki, gains.speed_kp, gains.speed_ki,
            gains.current_kp, gains.current_ki, gains.speed_limit, gains.current_limit,
            gains.gear_ratio if gains.feedforward else 0.0, supply_voltage,
            1.0 if gains.direct_on_line else 0.0)


@njit(cache=True, error_model="numpy")
def contactor_voltage(gains, row, direction):
    """A direct-on-line contactor's voltage [V]: the supply (``gains[row, VSUP_]``) in the
    commanded ``direction`` (+1, -1, 0)."""
    return direction * gains[row, VSUP_]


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


@njit(cache=True, error_model="numpy")
def cascade_drives(gains, command, command_rate, angle, motor_speed, current, int_position,
                   int_speed, int_current, speed_set, voltage, rates, own):
    """:func:`cascade` (``gains[0]``) on every drive, arrays (n,): ``speed_set`` NaN where
    the speed loop takes the position loop's own output.  Writes ``voltage`` (n,) [V],
    ``rates`` (3, n) and ``own`` (n,) [rad/s]."""
    jac = np.zeros((5, 6))
    for d in range(angle.size):
        v, rate_p, rate_w, rate_i, o = cascade(gains, 0, command, command_rate, angle[d],
                                               motor_speed[d], current[d], int_position[d],
                                               int_speed[d], int_current[d], 0.0,
                                               speed_set[d], jac)
        voltage[d], own[d] = v, o
        rates[0, d], rates[1, d], rates[2, d] = rate_p, rate_w, rate_i
