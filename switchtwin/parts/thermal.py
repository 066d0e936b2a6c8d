"""The motor winding's temperature: a first-order thermal model, and what protects it.

The winding is one thermal capacity C_th [J/K] heated by its copper loss and cooled to the
ambient through one thermal resistance R_th [K/W]:

    C_th dT/dt = R i^2 - (T - T_ambient) / R_th

with ``i`` the current that flows (through an unpowered drive's shorted terminals or its
freewheel diode too) and R the winding's own resistance (drifted where a fault drifts
it; a supply cable in the circuit heats the cable, not the winding).  Its time constant is R_th C_th; a current held at I heats it towards
T_ambient + R_th R I^2.  Temperatures are in degrees Celsius (their differences in K).

A powered drive's winding above its trip temperature opens the drive (a state event,
:func:`switchtwin.parts.protection.heat_guard`).  The model has no feedback on the
circuit (R stays as the design gives it): the winding's temperature is a watch, not a
part of the dynamics.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def heating(copper_loss, temperature, thermal_resistance, thermal_capacity, ambient):
    """dT/dt [K/s] of a winding at ``temperature`` [degC] with ``copper_loss`` [W], and its
    derivatives by the temperature [1/s] and by the copper loss [K/J]."""
    rate = (copper_loss - (temperature - ambient) / thermal_resistance) / thermal_capacity
    return (rate, -1.0 / (thermal_resistance * thermal_capacity), 1.0 / thermal_capacity)


def steady_temperature(copper_loss: float, thermal_resistance: float, ambient: float
                       ) -> float:
    """The temperature [degC] a constant ``copper_loss`` [W] holds the winding at, in
    closed form (a check on :func:`heating`)."""
    return ambient + thermal_resistance * copper_loss
