"""FE-Rail: 3D Timoshenko beam elements, a clamped rail and its closed forms, and the
switch rail (blade) whose section changes along it, on its heel."""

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
from switchtwin.rail.switch_rail import HEEL_KINDS, Heel, SectionSegment, SwitchRail

__all__ = [
    "HEEL_KINDS",
    "MAX_ELEMENTS",
    "ClampedRail",
    "Heel",
    "ModalDamping",
    "PointForce",
    "RailDeflection",
    "RailModes",
    "RailSection",
    "RailTransient",
    "RayleighDamping",
    "SectionSegment",
    "SwitchRail",
]
