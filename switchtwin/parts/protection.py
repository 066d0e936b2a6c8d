"""Drive protection and the brake's stick-slip switches, as guards of state events.

Each drive is watched by these guards, continuous functions of its state whose
sign change is an event (:mod:`switchtwin.events` says what each event does):

- **limit switch** (powered drives): ``min(theta_C - limit_low, limit_high - theta_C)``;
  falling through 0 the cam has passed a limit switch, which opens the drive;
- **over-current** (powered drives): ``|i| - I_trip``; rising through 0 starts the
  trip's timer, falling through 0 stops it; ``trip_time`` over the limit trips the
  drive open;
- **stall time-out** (powered drives): ``|i| - I_stall``, a timer as the over-current's:
  a drive held above I_stall (at the controller's current limit, stalled or jammed) for
  ``stall_time`` is cut;
- **thermal trip** (powered drives with a thermal model): ``T_trip - T`` of the winding
  (:mod:`switchtwin.parts.thermal`); falling through 0 cuts the drive;
- **slip** (a braked motor held stuck): ``capacity - |holding torque|``
  (:func:`switchtwin.parts.drive.brake_capacity`, :func:`~switchtwin.parts.drive.holding_torque`);
  falling through 0 the brake lets go and the shaft slips;
- **stick** (a braked, unpowered motor that slips):
  ``max(|omega_M| - omega_eps, |holding torque| - 0.98 capacity)``; falling through 0
  the shaft is slower than the friction law's regularisation speed omega_eps and the
  torque on it is within the brake's capacity (with 2 % hysteresis), so the brake holds
  it again (below
  omega_eps the regularised slip law would let it creep at
  ``omega_eps atanh(T / capacity)``: that is the creep this event removes);
- **diode** (an unpowered drive on its freewheel diode): while it conducts, the current
  in its direction or the current its bias drives, whichever is larger (falling below 0
  the current has decayed under a reverse bias: the diode blocks and the current is held
  at 0); while it blocks, minus the current its bias would drive
  (:func:`switchtwin.parts.drive.diode_bias`; falling below 0 the back EMF forward-biases
  it and it conducts, from i = 0).  Both from >= 0 to < 0 (:func:`diode_guard`);
- **clutch** (a drive with a friction clutch): stuck, its set torque less the gearhead
  spring's torque (from >= 0 to < 0: it slips); slipping, its relative speed along the
  slip (through 0: it sticks), :mod:`switchtwin.parts.clutch`;
- **lock** (a point machine with a lock, watching): the output's distance from the lock
  zones, falling through 0 at the start of one (:mod:`switchtwin.parts.lock`).

:func:`crossed` is the one rule of which sign change is an event; both
integration paths locate the first crossing in a step and hand it on.
"""

from __future__ import annotations

from numba import njit

#: Guard columns per drive.
LIMIT, CURRENT, SLIP, STICK, DIODE, STALL, HEAT, CLUTCH_SLIP, CLUTCH_STICK, LOCK = range(10)
N_GUARDS = 10
GUARD_NAMES = ("limit switch", "over-current", "brake slips", "brake holds", "diode",
               "stall time-out", "thermal trip", "clutch slips", "clutch sticks", "lock")


@njit(cache=True, error_model="numpy")
def limit_guard(limit_low, limit_high, cam_angle):
    """> 0 while the cam is between its limit switches [rad]."""
    return min(cam_angle - limit_low, limit_high - cam_angle)


@njit(cache=True, error_model="numpy")
def current_guard(trip_current, current):
    """> 0 while the current is above the trip level [A]."""
    return abs(current) - trip_current


@njit(cache=True, error_model="numpy")
def slip_guard(capacity, holding):
    """> 0 while a brake holds the torque it must [N m]."""
    return capacity - abs(holding)


#: A slipping shaft is held again only under this fraction of the brake's capacity
#: (hysteresis: a holding torque that hovers at the capacity cannot make the brake
#: stick and slip at every step).
STICK_BELOW = 0.98


@njit(cache=True, error_model="numpy")
def stick_guard(friction_speed, motor_speed, slip, capacity):
    """> 0 while a slipping, braked shaft cannot be held: faster than the regularisation
    speed [rad/s], or under more than :data:`STICK_BELOW` of the torque the brake holds
    (``slip`` is :func:`slip_guard`'s value, ``capacity`` the brake's [N m])."""
    return max(abs(motor_speed) - friction_speed,
               (1.0 - STICK_BELOW) * capacity - slip)


@njit(cache=True, error_model="numpy")
def diode_guard(conducting, current, bias, terminal_sign, resistance):
    """>= 0 while a freewheel diode stays as it is [A]: conducting, the larger of the current
    in its direction and the current its bias would drive through the armature
    ``resistance`` (it blocks only when both are negative: a current that the round-off of
    a step takes a hair below 0 under a forward bias grows back); blocking, minus that
    bias current (:func:`switchtwin.parts.drive.diode_bias`)."""
    driven = bias / resistance
    return max(terminal_sign * current, driven) if conducting else -driven


@njit(cache=True, error_model="numpy")
def stall_guard(stall_current, current):
    """> 0 while the current is above the stall time-out's level [A]."""
    return abs(current) - stall_current


@njit(cache=True, error_model="numpy")
def heat_guard(trip_temperature, temperature):
    """> 0 while the winding is below its trip temperature [K]."""
    return trip_temperature - temperature


@njit(cache=True, error_model="numpy")
def crossed(kind, before, after):
    """Whether a guard of ``kind`` going from ``before`` to ``after`` is an event."""
    if kind == CURRENT or kind == STALL:
        return (before > 0.0) != (after > 0.0)
    if kind == SLIP or kind == DIODE or kind == CLUTCH_SLIP:
        return before >= 0.0 > after
    return before > 0.0 >= after
