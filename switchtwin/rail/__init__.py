"""FE-Rail: 3D Timoshenko beam elements, a clamped rail and its closed forms."""

from switchtwin.rail.clamped import (
    MAX_ELEMENTS,
    ClampedRail,
    PointForce,
    RailDeflection,
    RailModes,
    RailTransient,
    RayleighDamping,
)
from switchtwin.rail.damping import ModalDamping
from switchtwin.rail.section import RailSection

__all__ = [
    "MAX_ELEMENTS",
    "ClampedRail",
    "ModalDamping",
    "PointForce",
    "RailDeflection",
    "RailModes",
    "RailSection",
    "RailTransient",
    "RayleighDamping",
]
