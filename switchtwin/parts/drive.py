"""The drive of one cam: DC motor, compliant gearhead and cam (MODEL.md section 4).

State of one drive, in this order (SI):

    i        armature current               [A]
    theta_M  motor angle                    [rad]
    omega_M  motor speed                    [rad/s]
    theta_C  cam angle                      [rad]
    omega_C  cam speed                      [rad/s]

Equations (the paper's ``K_b omega_M_dot`` read as ``K_b omega_M``):

    L_a di/dt = V - R i - K_b omega_M
    (J_M + J_GH) d omega_M/dt + (B_M + B_GH) omega_M
                         = K_T i - T_go / n_GH - T_friction - T_brake
    T_go = K_GH (theta_M / n_GH - theta_C) + C_GH (omega_M / n_GH - omega_C)
           (through a friction clutch, where the drive has one: its slip offsets the
           twist, and a slipping clutch passes its set torque,
           :func:`switchtwin.parts.clutch.output_torque`)
    J_C d omega_C/dt + B_C omega_C = T_go - T_L

``C_GH`` is the gearhead's structural damping (the paper's gearhead is a pure spring):
the losses in the meshes, bearings and lubricant of a real gear train as a viscous
damper across its compliance, set from a damping ratio zeta_GH of the gearhead's
torsional mode, the cam against the rotor through K_GH
(:attr:`DriveParameters.gearhead_structural_damping`):

    C_GH = 2 zeta_GH sqrt(K_GH J_eq),   J_eq = J_C n^2 J_R / (J_C + n^2 J_R)

``T_friction`` is the gearhead's Coulomb friction, regularised as
``T_c tanh(omega_M / omega_eps)``; ``T_stop`` the cam's end stops
(:mod:`switchtwin.parts.end_stop`), acting on the cam:

    J_C d omega_C/dt + B_C omega_C = T_go - T_L + T_stop

A drive whose power is cut has one of three terminal circuits (:data:`TERMINALS`):

- open: the current is set to 0 at the cut and held there (di/dt = 0), whatever
  the back EMF;
- shorted terminals: ``L_a di/dt = - R i - K_b omega_M`` (the motor brakes as a
  generator into its own resistance);
- a freewheel diode across the terminals, conducting the current's direction
  at the cut (forward: i >= 0): ``L_a di/dt = - V_f - R i - K_b omega_M`` while it
  conducts; it **blocks** (i = 0, held) from the moment the current has decayed to 0,
  and conducts again when the back EMF forward-biases it (``-K_b omega_M`` beyond V_f
  in its direction).  Both switches are state events
  (:func:`switchtwin.parts.protection.diode_guard`), so the current never undershoots
  zero inside a step.

A holding brake (engaged when unpowered) is stick-slip: while the motor is
**stuck** its shaft is locked (theta_M and omega_M constant, omega_M = 0), which
holds as long as the torque needed to keep it there, ``K_T i - T_go / n_GH``
(:func:`holding_torque`), is within the brake's and the gearhead friction's
capacity (:func:`brake_capacity`); beyond it the shaft slips against
``(T_c + T_B) tanh(omega_M / omega_eps)`` until its speed passes zero again.  The
switches between stuck and slipping are events (``switchtwin.protection``), so
a held brake does not creep.  A jammed cam is locked where it is.

:func:`rates` is the one definition of these equations, with their partial
derivatives; both integration paths run it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from numba import njit

from switchtwin.errors import InputError, require_nonnegative, require_positive
from switchtwin.parts import clutch, end_stop

#: Names of the drive states, in order.
DRIVE_STATES = ("current", "motor_angle", "motor_speed", "cam_angle", "cam_speed")
CURRENT, MOTOR_ANGLE, MOTOR_SPEED, CAM_ANGLE, CAM_SPEED = range(5)


@dataclass(frozen=True)
class DriveParameters:
    """Motor, gearhead and cam of one drive (SI units).

    Attributes
    ----------
    resistance: armature resistance R [ohm]
    inductance: armature inductance L_a [H]
    torque_constant: K_T [N m/A]
    back_emf_constant: K_b [V s/rad]
    motor_inertia: J_M [kg m^2]
    gearhead_inertia: J_GH, at the motor shaft [kg m^2]
    motor_damping: B_M [N m s/rad]
    gearhead_damping: B_GH, at the motor shaft [N m s/rad]
    gear_ratio: n_GH [-] (motor speed / output speed)
    gearhead_stiffness: K_GH, torsional, at the output [N m/rad]
    gearhead_damping_ratio: zeta_GH, the damping ratio of the gearhead's torsional mode
        (the cam against the rotor through K_GH) [-]; sets C_GH
        (:attr:`gearhead_structural_damping`)
    cam_inertia: J_C, cam and lumped linkages [kg m^2]
    cam_damping: B_C [N m s/rad]
    gearhead_coulomb_torque: Coulomb friction at the motor shaft [N m]
    brake_torque: holding-brake torque at the motor shaft when unpowered [N m]
    friction_speed: speed scale omega_eps of the regularised friction [rad/s]
    supply_voltage: the supply limit |V| <= V_max [V], at the supply's end of the cable
    cable_resistance: R_cable, the supply cable's loop resistance [ohm] (0: none): in
        series with the armature (the voltage is applied, and an unpowered drive's
        terminals shorted or on their diode, at the supply's end), so the circuit is
        R + R_cable while the winding's copper loss and heating are R i^2 alone
    stop_low, stop_high: cam angles where the end stops begin [rad]
    stop_stiffness: the stops' stiffness [N m/rad] (0: no stops)
    stop_damping: the stops' damping [N m s/rad]
    stop_smoothing: overtravel over which a stop's contact sets in (C1) [rad]
    diode_voltage: forward voltage V_f of a freewheel diode [V]
    limit_low, limit_high: cam angles beyond which a limit switch cuts the drive [rad]
        (-inf, inf: no limit switches): beyond the travel [0, pi] on a REPOINT cam, inside
        it on a point machine (its end-of-stroke cut-off)
    trip_current: over-current trip level [A] (inf: none)
    trip_time: how long the current must exceed it to trip [s]
    gearhead_damping_ratio: see above
    stall_current: a stall time-out's level [A] (inf: none): a powered drive whose current
        stays above it for ``stall_time`` [s] is cut (a stalled or jammed drive held at the
        controller's current limit)
    thermal_resistance: the winding's to the ambient, R_th [K/W]
    thermal_capacity: the winding's, C_th [J/K] (0: no thermal model)
    ambient_temperature: [degC], where the winding starts
    trip_temperature: the winding's temperature above which a powered drive is cut [degC]
        (inf: none); see :mod:`switchtwin.parts.thermal`
    clutch_torque: T_s, the set torque of a friction clutch between the gearhead and the
        output [N m] (inf: none); see :mod:`switchtwin.parts.clutch`
    lock_low, lock_high: output angles [rad] beyond which a point machine's lock engages at
        each end of its travel (-inf, inf: no lock); lock_gap: the largest gap [m] of the
        closing rail to its stock rail at which it engages; see
        :mod:`switchtwin.parts.lock`
    throw_time_limit: the throw-time supervision [s] (inf: none): a drive still powered
        this long after a command is cut
    """

    resistance: float
    inductance: float
    torque_constant: float
    back_emf_constant: float
    motor_inertia: float
    gearhead_inertia: float
    motor_damping: float
    gearhead_damping: float
    gear_ratio: float
    gearhead_stiffness: float
    cam_inertia: float
    cam_damping: float
    gearhead_coulomb_torque: float
    brake_torque: float
    friction_speed: float
    supply_voltage: float
    stop_low: float = -math.radians(5.0)
    stop_high: float = math.pi + math.radians(5.0)
    stop_stiffness: float = 5.0e4
    stop_damping: float = 5.0
    stop_smoothing: float = 1.0e-4
    diode_voltage: float = 0.7
    limit_low: float = -math.radians(3.0)
    limit_high: float = math.pi + math.radians(3.0)
    trip_current: float = 25.0
    trip_time: float = 0.1
    gearhead_damping_ratio: float = 0.0
    stall_current: float = math.inf
    stall_time: float = 0.5
    thermal_resistance: float = 1.0
    thermal_capacity: float = 0.0
    ambient_temperature: float = 20.0
    trip_temperature: float = math.inf
    cable_resistance: float = 0.0
    clutch_torque: float = math.inf
    lock_low: float = -math.inf
    lock_high: float = math.inf
    lock_gap: float = math.inf
    throw_time_limit: float = math.inf

    def __post_init__(self) -> None:
        positive = ("resistance", "inductance", "torque_constant", "back_emf_constant",
                    "motor_inertia", "gear_ratio", "gearhead_stiffness", "cam_inertia",
                    "friction_speed", "supply_voltage", "stop_smoothing", "trip_current",
                    "thermal_resistance")
        unbounded = ("stall_current", "clutch_torque", "lock_gap",
                     "throw_time_limit")                     # > 0, inf: none
        signed = ("stop_low", "stop_high", "limit_low", "limit_high", "ambient_temperature",
                  "trip_temperature", "lock_low", "lock_high")
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name in signed:
                if math.isnan(value):
                    raise InputError(f"drive.{item.name}", value, "a number, not NaN")
            elif item.name in unbounded:
                if not value > 0.0:
                    raise InputError(f"drive.{item.name}", value, "> 0 (inf: none)")
            elif item.name in positive:
                require_positive(f"drive.{item.name}", value)
            else:
                require_nonnegative(f"drive.{item.name}", value)
        if not -60.0 <= self.ambient_temperature <= 80.0:
            raise InputError("drive.ambient_temperature", self.ambient_temperature,
                             "an ambient temperature from -60 to 80 degC")
        if not self.trip_temperature > self.ambient_temperature:
            raise InputError("drive.trip_temperature", self.trip_temperature,
                             f"above the ambient temperature ({self.ambient_temperature:g} "
                             f"degC)")
        if self.gearhead_damping_ratio > 1.0:
            raise InputError("drive.gearhead_damping_ratio", self.gearhead_damping_ratio,
                             "a damping ratio from 0 to 1")
        if not self.stop_low < 0.0 < math.pi < self.stop_high:
            raise InputError("drive.stop_low", (self.stop_low, self.stop_high),
                             "stop_low < 0 and stop_high > pi [rad]: beyond the cam's travel")
        # (beyond the travel on a REPOINT cam; inside it on a point machine, whose
        # end-of-stroke contacts cut the motor before its crank's dead centre)
        locked = (self.lock_low, self.lock_high)
        if locked != (-math.inf, math.inf) and not 0.0 < self.lock_low < 0.5 * math.pi < \
                self.lock_high < math.pi:
            raise InputError("drive.lock_low", locked,
                             "0 < lock_low < pi/2 < lock_high < pi [rad]: each lock zone "
                             "within its half of the travel (-inf, inf: no lock)")
        if locked != (-math.inf, math.inf) and not (self.limit_low < self.lock_low
                                                    and self.lock_high < self.limit_high):
            raise InputError("drive.lock_low", locked,
                             f"lock zones that begin before the end-of-stroke contacts cut "
                             f"the motor: limit_low < lock_low and lock_high < limit_high "
                             f"({self.limit_low:.4g}, {self.limit_high:.4g} rad)")
        if not self.limit_low < 0.5 * math.pi < self.limit_high:
            raise InputError("drive.limit_low", (self.limit_low, self.limit_high),
                             "limit_low < pi/2 < limit_high [rad]: one limit switch on "
                             "each side of mid-travel")

    @property
    def circuit_resistance(self) -> float:
        """R + R_cable [ohm]: the armature's circuit, its supply cable included."""
        return self.resistance + self.cable_resistance

    @property
    def rotor_inertia(self) -> float:
        """J_M + J_GH [kg m^2]."""
        return self.motor_inertia + self.gearhead_inertia

    @property
    def rotor_damping(self) -> float:
        """B_M + B_GH [N m s/rad]."""
        return self.motor_damping + self.gearhead_damping

    @property
    def thermal(self) -> bool:
        """Whether the winding's temperature is modelled (:mod:`switchtwin.parts.thermal`)."""
        return self.thermal_capacity > 0.0

    @property
    def gearhead_mode_inertia(self) -> float:
        """J_eq = J_C n^2 J_R / (J_C + n^2 J_R) [kg m^2], at the output: the inertia of the
        gearhead's torsional mode (the cam against the rotor through K_GH)."""
        rotor = self.gear_ratio**2 * self.rotor_inertia
        return self.cam_inertia * rotor / (self.cam_inertia + rotor)

    @property
    def gearhead_mode_frequency(self) -> float:
        """sqrt(K_GH / J_eq) [rad/s], the gearhead's torsional mode undamped."""
        return math.sqrt(self.gearhead_stiffness / self.gearhead_mode_inertia)

    @property
    def gearhead_structural_damping(self) -> float:
        """C_GH = 2 zeta_GH sqrt(K_GH J_eq) [N m s/rad], at the output."""
        return (2.0 * self.gearhead_damping_ratio
                * math.sqrt(self.gearhead_stiffness * self.gearhead_mode_inertia))

    def packed(self) -> tuple[float, ...]:
        """The parameters in the order of :data:`PACKED` (what :func:`rates` takes)."""
        return tuple(getattr(self, name) for name in PACKED)


#: Drive parameters as the compiled equations take them (per drive, one row): first the
#: :data:`N_RATE_PARAMETERS` that :func:`rates` takes, then the supply limit and the
#: protection's (limit switches, over-current trip).
PACKED = ("resistance", "inductance", "torque_constant", "back_emf_constant",
          "rotor_inertia", "rotor_damping", "gear_ratio", "gearhead_stiffness",
          "cam_inertia", "cam_damping", "gearhead_coulomb_torque", "brake_torque",
          "friction_speed", "stop_low", "stop_high", "stop_stiffness", "stop_damping",
          "stop_smoothing", "diode_voltage", "gearhead_structural_damping",
          "supply_voltage", "limit_low", "limit_high", "trip_current", "trip_time",
          "stall_current", "stall_time", "thermal_resistance", "thermal_capacity",
          "ambient_temperature", "trip_temperature", "cable_resistance", "clutch_torque",
          "lock_low", "lock_high", "lock_gap")
(R_, L_, KT_, KB_, J_, BM_, N_, KGH_, JC_, BC_, TC_, TB_, WEPS_, SLO_, SHI_, SK_, SC_, SEPS_,
 VD_, CGH_, VMAX_, LLO_, LHI_, TRIP_I_, TRIP_T_, STALL_I_, STALL_T_, RTH_, CTH_, TAMB_,
 TTRIP_, RCABLE_, CLUTCH_T_, LOCK_LO_, LOCK_HI_, LOCK_GAP_) = range(len(PACKED))
#: Columns the assembly appends to a drive's packed row: the connector indices of the
#: stock-rail contacts whose gap its lock reads at the low and the high end (-1: none).
(LOCK_CON_LO_, LOCK_CON_HI_) = range(len(PACKED), len(PACKED) + 2)
N_UNIT_PACKED = len(PACKED) + 2
N_RATE_PARAMETERS = VMAX_

#: Terminal circuits of an unpowered drive (a power-loss fault chooses; a limit switch
#: or a trip opens the circuit).  The diode's direction is the current's at the cut.
OPEN, SHORTED, DIODE_FORWARD, DIODE_REVERSE = range(4)
TERMINALS = {"open": OPEN, "short": SHORTED, "diode": DIODE_FORWARD}


@njit(cache=True, error_model="numpy")
def friction_torque(coulomb, brake_torque, friction_speed, motor_speed, powered, brake):
    """Coulomb gearhead friction plus holding brake (only unpowered and engaged) [N m] at the
    motor shaft, and its derivative by the motor speed."""
    level = coulomb + (brake_torque if brake and not powered else 0.0)
    th = math.tanh(motor_speed / friction_speed)
    return level * th, level * (1.0 - th * th) / friction_speed


@njit(cache=True, error_model="numpy")
def brake_capacity(coulomb, brake_torque):
    """The largest torque [N m] at the motor shaft that a stuck, braked motor holds."""
    return coulomb + brake_torque


@njit(cache=True, error_model="numpy")
def holding_torque(torque_constant, current, gearhead_stiffness, gearhead_damping, gear_ratio,
                   motor_angle, cam_angle, cam_speed, slipping=False, clutch_direction=1.0,
                   clutch_anchor=0.0, clutch_torque=math.inf):
    """The torque [N m] the brake must give to keep a stuck motor at rest:
    K_T i - T_go / n_GH (with omega_M = 0 the rotor equation leaves only these; T_go
    through the clutch, :func:`switchtwin.parts.clutch.output_torque`)."""
    t_go = clutch.output_torque(gearhead_stiffness, gearhead_damping, gear_ratio, motor_angle,
                                cam_angle, 0.0, cam_speed, slipping, clutch_direction,
                                clutch_anchor, clutch_torque)[0]
    return torque_constant * current - t_go / gear_ratio


@njit(cache=True, error_model="numpy")
def diode_bias(diode_voltage, back_emf, motor_speed, terminal):
    """The voltage [V] that drives a current through a freewheel diode in its conducting
    direction (forward: i >= 0): ``sign (-sign V_f - K_b omega_M)``; it conducts a decayed
    current again only where this is positive."""
    sign = 1.0 if terminal == DIODE_FORWARD else -1.0
    return sign * (-sign * diode_voltage - back_emf * motor_speed)


@njit(cache=True, error_model="numpy")
def circuit(resistance, inductance, back_emf, diode_voltage, current, motor_speed, voltage,
            powered, terminal, blocked=False):
    """The armature circuit: (current that flows [A], di/dt [A/s], d(di/dt)/d(i, omega_M, V),
    d(flowing current)/di).  Powered: the applied ``voltage``; unpowered: the
    ``terminal`` circuit (:data:`TERMINALS`); ``blocked``: its freewheel diode blocks."""
    if powered:
        return (current, (voltage - resistance * current - back_emf * motor_speed) / inductance,
                -resistance / inductance, -back_emf / inductance, 1.0 / inductance, 1.0)
    if terminal == SHORTED:
        return (current, (-resistance * current - back_emf * motor_speed) / inductance,
                -resistance / inductance, -back_emf / inductance, 0.0, 1.0)
    if (terminal == DIODE_FORWARD or terminal == DIODE_REVERSE) and not blocked:
        sign = 1.0 if terminal == DIODE_FORWARD else -1.0
        drive = -sign * diode_voltage - back_emf * motor_speed
        return (current, (drive - resistance * current) / inductance,
                -resistance / inductance, -back_emf / inductance, 0.0, 1.0)
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def rates(resistance, inductance, torque_constant, back_emf, rotor_inertia, rotor_damping,
          gear_ratio, gearhead_stiffness, cam_inertia, cam_damping, coulomb, brake_torque,
          friction_speed, stop_low, stop_high, stop_stiffness, stop_damping, stop_smoothing,
          diode_voltage, gearhead_damping, current, motor_angle, motor_speed, cam_angle,
          cam_speed, voltage, load_torque, powered, brake, jammed, terminal, stuck,
          blocked=False, slipping=False, clutch_direction=1.0, clutch_anchor=0.0,
          clutch_torque=math.inf):
    """d/dt of (i, theta_M, omega_M, theta_C, omega_C) under the applied ``voltage`` [V]
    (used when ``powered``) and load torque T_L [N m], and the nonzero partial derivatives,
    in this order:

    di/dt, dtheta_M/dt, domega_M/dt, dtheta_C/dt, domega_C/dt,
    d(di/dt)/d(i, omega_M, V),
    d(domega_M/dt)/d(i, theta_M, omega_M, theta_C),
    d(domega_C/dt)/d(theta_M, theta_C, omega_C, T_L),
    d(dtheta_M/dt)/d omega_M, d(dtheta_C/dt)/d omega_C (1, or 0 when locked),
    d(domega_M/dt)/d omega_C, d(domega_C/dt)/d omega_M (through the gearhead's damping),
    then the current that flows [A] and its derivative by i.
    ``terminal``: the unpowered circuit; ``stuck``: the braked motor is held at rest;
    ``jammed``: the cam is locked; ``blocked``: a freewheel diode blocks; ``slipping``:
    the clutch slips in ``clutch_direction`` at ``clutch_torque`` (stuck: its slip so far,
    ``clutch_anchor`` [rad], offsets the gearhead's twist; :mod:`switchtwin.parts.clutch`).
    """
    n = gear_ratio
    i, di, di_i, di_w, di_v, flowing_slope = circuit(resistance, inductance, back_emf,
                                                     diode_voltage, current, motor_speed,
                                                     voltage, powered, terminal, blocked)
    # The gearhead's torque through the clutch; its stiffness and damping as the
    # Jacobian sees them (0 while the clutch slips: the set torque is constant).
    t_go, k, c = clutch.output_torque(gearhead_stiffness, gearhead_damping, n, motor_angle,
                                      cam_angle, motor_speed, cam_speed, slipping,
                                      clutch_direction, clutch_anchor, clutch_torque)
    if stuck:
        dw, dw_i, dw_tm, dw_w, dw_tc, dw_wc = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        tm_w, theta_m_rate = 0.0, 0.0
    else:
        friction, friction_slope = friction_torque(coulomb, brake_torque, friction_speed,
                                                   motor_speed, powered, brake)
        dw = (torque_constant * i - rotor_damping * motor_speed - t_go / n
              - friction) / rotor_inertia
        dw_i = torque_constant * flowing_slope / rotor_inertia
        dw_tm = -k / (n * n * rotor_inertia)
        dw_w = -(rotor_damping + friction_slope + c / (n * n)) / rotor_inertia
        dw_tc = k / (n * rotor_inertia)
        dw_wc = c / (n * rotor_inertia)
        tm_w, theta_m_rate = 1.0, motor_speed
    if jammed:
        return (di, theta_m_rate, dw, 0.0, 0.0, di_i, di_w, di_v, dw_i, dw_tm, dw_w, dw_tc,
                0.0, 0.0, 0.0, 0.0, tm_w, 0.0, dw_wc, 0.0, i, flowing_slope)
    stop, stop_theta, stop_omega = end_stop.torque(stop_low, stop_high, stop_stiffness,
                                                   stop_damping, stop_smoothing, cam_angle,
                                                   cam_speed)
    dc = (t_go - cam_damping * cam_speed - load_torque + stop) / cam_inertia
    return (di, theta_m_rate, dw, cam_speed, dc, di_i, di_w, di_v, dw_i, dw_tm, dw_w, dw_tc,
            k / (n * cam_inertia), (stop_theta - k) / cam_inertia,
            (stop_omega - cam_damping - c) / cam_inertia, -1.0 / cam_inertia, tm_w, 1.0,
            dw_wc, c / (n * cam_inertia), i, flowing_slope)


def free_steady_state(p: DriveParameters, voltage: float) -> tuple[float, float]:
    """Steady motor speed [rad/s] and current [A] of an unloaded drive at ``voltage``, in
    closed form (a check on :func:`rates`).

    With no load, the gearhead carries only the cam's viscous torque:
    T_go = B_C omega_C = B_C omega_M / n.  Balancing the motor,
        K_T i = (B_M + B_GH) omega_M + B_C omega_M / n^2,
        V = (R + R_cable) i + K_b omega_M,
    so omega_M = V K_T / ((R + R_cable) B_eq + K_T K_b), B_eq = B_M + B_GH + B_C / n^2.
    """
    damping = p.rotor_damping + p.cam_damping / p.gear_ratio**2
    speed = voltage * p.torque_constant / (p.circuit_resistance * damping
                                           + p.torque_constant * p.back_emf_constant)
    current = damping * speed / p.torque_constant
    return speed, current
