"""Designs: load a design file (TOML, user units), validate it, convert to SI.

This is the one place where user units (mm, cm^4, GPa, mH, kg cm^2, N/mm)
become SI.  Every key is required, unknown keys are errors, and every error
names the field (as written in the file) and the allowed range.
"""

from __future__ import annotations

import functools

import math

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from switchtwin.parts.back_drive import BackDriveLaw
from switchtwin.parts.deck import DeckSupport
from switchtwin.parts.drive import DriveParameters
from switchtwin.parts.drive_rod import DriveRodLaw
from switchtwin.parts.hopper import HopperLink
from switchtwin.parts.hopper_walls import HopperWalls
from switchtwin.parts.paper_contact import PaperLaw
from switchtwin.parts.pin_in_slot import PinInSlot
from switchtwin.parts.stock_rail import StockRailContact
from switchtwin.parts.stretcher_bar import StretcherBarLaw
from switchtwin.parts.support import SupportLaw
from switchtwin.control.cascade import CascadeGains
from switchtwin.control.sampling import SPEED_SENSORS, Sampling
from switchtwin.errors import InputError, UnknownKeyError, require_finite, require_int_range
from switchtwin.rail import (
    MAX_ELEMENTS,
    ClampedRail,
    Heel,
    ModalDamping,
    PointForce,
    RailSection,
    RayleighDamping,
    SectionSegment,
    SwitchRail,
)
from switchtwin.rail.clamped import NODE_TOLERANCE, STANDARD_GRAVITY
from switchtwin.tables import Table, read_toml, read_with
from switchtwin.threads import limited

MM = 1e-3
MM2 = 1e-6
CM4 = 1e-8
GPA = 1e9
MH = 1e-3
KG_CM2 = 1e-4
N_PER_MM = 1e3

#: Bundled designs, by short name.
BUNDLED = {"repoint": "repoint.toml", "repoint-paper-cams": "repoint-paper-cams.toml",
           "long-stub": "long-stub.toml", "repoint-single-drive": "repoint-single-drive.toml",
           "uk-conventional": "uk-conventional.toml"}
#: Contact laws a design may name.
CONTACT_LAWS = ("hopper-walls", "pin-in-slot", "paper")
#: Rail damping laws a design may name.
RAIL_DAMPING_MODELS = ("modal", "rayleigh")
#: How a design gives its motors' constants (``[drive] motor_constants``): "consistent",
#: one constant K = K_T [N m/A] = K_b [V s/rad] (an ideal DC motor in SI: the power K_T i
#: omega_M it converts to shaft power equals the power K_b omega_M i it draws from the
#: circuit); "paper", the paper's printed pair, K_T and K_b apart (not energy-consistent:
#: the motor makes (K_T - K_b) i omega_M from nowhere).
MOTOR_CONSTANTS = ("consistent", "paper")
#: How a design's cams take their lateral semi-axes ([cam] fit): "lateral", from the rail's
#: lateral bending shape through the first bearer's throw; "none", the bearer's cam radius.
CAM_FITS = ("lateral", "none")
#: Rail bases a design may name.
RAIL_BASES = ("reduced", "full")
#: Largest number of bearers and of rails a design may have.
MAX_BEARERS = 64
MAX_RAILS = 8


@dataclass(frozen=True)
class RailDamping:
    """The rail's damping law (``[rail.damping]``), ratios [-].

    ``model = "modal"``: constant modal damping, ``ratio`` for every mode of the rail's
    basis, or ``ratios`` one per mode (lowest first; then ``ratio`` is unused).
    ``model = "rayleigh"``: D = phi1 M + phi2 K with ``ratio_first_lateral`` and
    ``ratio_first_vertical`` at the first lateral and first vertical frequency."""

    model: str
    ratio: float = 0.0
    ratios: tuple[float, ...] = ()
    ratio_first_lateral: float = 0.0
    ratio_first_vertical: float = 0.0

    def build(self, rail: ClampedRail, field: str = "rail.damping"
              ) -> RayleighDamping | ModalDamping:
        """The damping law on ``rail`` (the Rayleigh fit needs its first frequencies)."""
        if self.model == "rayleigh":
            return rail.rayleigh_damping(self.ratio_first_lateral, self.ratio_first_vertical)
        return ModalDamping(self.ratio, self.ratios, field)


@dataclass(frozen=True)
class RailDesign:
    """One moving rail: length [m], element count, section (SI), gravity [m/s^2].

    ``segments``: a switch rail's sections along it (``[[rail.segments]]``), (end [m],
    section) heel to toe, the last ending at ``length``; none for a prismatic rail of
    ``section``.  ``heel``: its heel (``[rail.heel]``, default a clamp)."""

    length: float
    n_elements: int
    section: RailSection
    damping: RailDamping
    gravity: float = STANDARD_GRAVITY
    segments: tuple[tuple[float, RailSection], ...] = ()
    heel: Heel = Heel()

    @property
    def prismatic(self) -> bool:
        """One section on a clamped heel: the paper's rail, with its closed forms."""
        return not self.segments and self.heel.kind == "clamp"

    def build(self, shear_deformation: bool = True, rotary_inertia: bool = True,
              n_elements: int | None = None) -> ClampedRail:
        """The FE rail of this design (optionally another element count): a
        :class:`ClampedRail`, or a :class:`SwitchRail` where the design gives segments or
        a heel.  One object per distinct rail, kept (a rail is not changed after it is
        made, and keeps its assembled matrices and stiffness factorisation)."""
        count = self.n_elements if n_elements is None else n_elements
        if self.prismatic:
            section = self.section if shear_deformation else self.section.without_shear()
            return _clamped_rail(self.length, count, section, rotary_inertia, self.gravity)
        segments = self.segments or ((self.length, self.section),)
        if not shear_deformation:
            segments = tuple((end, s.without_shear()) for end, s in segments)
        return _switch_rail(self.length, count, segments, self.heel, rotary_inertia,
                            self.gravity)


@functools.lru_cache(maxsize=32)
def _switch_rail(length: float, n_elements: int, segments: tuple[tuple[float, RailSection], ...],
                 heel: Heel, rotary_inertia: bool, gravity: float) -> SwitchRail:
    return SwitchRail(length, n_elements, [SectionSegment(end, s) for end, s in segments],
                      heel, rotary_inertia=rotary_inertia, gravity=gravity)


@functools.lru_cache(maxsize=32)
def _clamped_rail(length: float, n_elements: int, section: RailSection, rotary_inertia: bool,
                  gravity: float) -> ClampedRail:
    return ClampedRail(length, n_elements, section, rotary_inertia=rotary_inertia,
                       gravity=gravity)


@dataclass(frozen=True)
class RailSpec:
    """One rail of the switch: its name and its design."""

    name: str
    rail: RailDesign


@dataclass(frozen=True)
class Bearer:
    """A drive point: name, position x [m] from the clamp, cam radius r [m]
    (lift r, and throw 2 r unless the design fits its cams' lateral semi-axes to the rail:
    :meth:`Design.cam_radii`), the clearance its lift must
    exceed [m], the rails it acts on, whether it has a deck under each rail node and a
    hopper linking its rails' nodes, and its ``mechanism`` (:data:`MECHANISMS`): a REPOINT
    actuator bearer's cams, each pin in its hopper ("cam"), or a point machine's crank of
    radius r and its drive rod on the rail's node ("drive-rod": stroke 2 r, no lift, deck
    or hopper; :mod:`switchtwin.parts.drive_rod`), whose lock reads the gaps of
    ``lock_contacts`` (the stock-rail contacts of the rail that closes at the low end of
    its travel and of the one that closes at its high end; none: no lock)."""

    name: str
    position: float
    cam_radius: float
    required_clearance: float
    rails: tuple[str, ...] = ("A", "B")
    deck: bool = True
    hopper: bool = True
    mechanism: str = "cam"
    lock_contacts: tuple[str, ...] = ()


#: How a bearer's drives act on the rails (:class:`Bearer`).
MECHANISMS = ("cam", "drive-rod")
#: The keys of a [[bearers]] entry, by its mechanism.
BEARER_KEYS = {"cam": ("name", "rails", "position_mm", "cam_radius_mm",
                       "required_clearance_mm", "deck", "hopper", "mechanism"),
               "drive-rod": ("name", "rails", "position_mm", "mechanism", "crank_radius_mm",
                             "lock_contacts")}


@dataclass(frozen=True)
class SupportSite:
    """A sleeper support under the rails: name (e.g. "S1"), position x [m] from the
    clamp (a node of every rail it is under), the rails it carries and its law
    (:class:`switchtwin.parts.support.SupportLaw`: the design's ``[support]`` with its own
    friction coefficient where its entry gives one)."""

    name: str
    position: float
    rails: tuple[str, ...]
    law: SupportLaw


#: Most sleeper supports a design may have.
MAX_SUPPORTS = 256


@dataclass(frozen=True)
class StretcherBarSite:
    """A stretcher bar between two rails: name (e.g. "SB1"), position x [m] from the
    heel (a node of both rails, where no bearer or support is), the two rails (first,
    second) and its law (:class:`switchtwin.parts.stretcher_bar.StretcherBarLaw`)."""

    name: str
    position: float
    rails: tuple[str, str]
    law: StretcherBarLaw


#: Most stretcher bars a design may have.
MAX_STRETCHER_BARS = 16


@dataclass(frozen=True)
class BackDriveSite:
    """A back drive on one rail: name (e.g. "BD1"), position x [m] from the heel (a node
    of the rail where no other site is), the rail (a 1-tuple), the drive-rod bearer whose
    node drives it (``driving``) and its law
    (:class:`switchtwin.parts.back_drive.BackDriveLaw`)."""

    name: str
    position: float
    rails: tuple[str]
    driving: str
    law: BackDriveLaw


#: Most back drives a design may have.
MAX_BACK_DRIVES = 8


@dataclass(frozen=True)
class StockRailSite:
    """A node of a switch rail that bears on its stock rail: name (e.g. "SRA3"),
    position x [m] from the heel (a node of the rail where nothing else is), the rail
    (a 1-tuple, as other sites have their rails) and its law
    (:class:`switchtwin.parts.stock_rail.StockRailContact`: the shared ``[stock_rail]``
    law at this rail's side and face, its face moved by an obstruction's thickness where
    one is)."""

    name: str
    position: float
    rails: tuple[str]
    law: StockRailContact


#: Most stock-rail contact nodes a design may have.
MAX_STOCK_RAIL_CONTACTS = 256
#: A stock rail's side as a design file writes it, and its sign.
STOCK_RAIL_SIDES = {"+y": 1.0, "-y": -1.0}


@dataclass(frozen=True)
class DriveSpec:
    """One drive (motor, gearhead, cam): its name (e.g. "B1M1"), the bearer it sits on,
    the rail its cam acts on, its parameters that differ from the design's shared
    ``[drive]`` (field name, SI value) and its cam's radii [m] (None: the bearer's,
    see :meth:`Design.cam_radii`; a given vertical radius defaults to the given lateral
    one)."""

    name: str
    bearer: str
    rail: str
    overrides: tuple[tuple[str, float], ...] = ()
    cam_lateral_radius: float | None = None
    cam_vertical_radius: float | None = None


@dataclass(frozen=True)
class ModelOptions:
    """Numerical model choices: the rail basis and the number of low modes it keeps."""

    rail_basis: str
    low_modes: int


@dataclass(frozen=True)
class ControllerDesign:
    """One named controller: cascade gains (SI), command shaping duration [s], and how it
    samples: ``sampling_rate`` [Hz], every loop at that rate with exact readings and no
    delay (0: not so), or ``sampling``, per-loop rates, sensors and delay
    (:class:`~switchtwin.control.sampling.Sampling`); neither: the continuous cascade."""

    name: str
    gains: CascadeGains
    command_duration: float
    sampling_rate: float = 0.0
    sampling: Sampling | None = None

    def __post_init__(self) -> None:
        where = f"control.{self.name}"
        if self.sampling is not None and self.sampling_rate != 0.0:
            raise InputError(f"{where}.sampling_rate_Hz", self.sampling_rate,
                             "0 when the controller has per-loop rates (position_rate_Hz, "
                             "...): one or the other")
        digital = self.digital
        if digital is not None and digital.adc_bits and (
                digital.adc_full_scale <= self.gains.current_limit):
            raise InputError(f"{digital.where}.adc_full_scale_A", digital.adc_full_scale,
                             f"> current_limit_A ({self.gains.current_limit:g} A): the ADC "
                             f"must read the currents the speed loop asks for")

    @property
    def digital(self) -> Sampling | None:
        """How the controller samples (None: continuous)."""
        if self.sampling is not None:
            return self.sampling
        if self.sampling_rate > 0.0:
            return Sampling.single_rate(self.sampling_rate, f"control.{self.name}")
        return None


@dataclass(frozen=True)
class Design:
    """A validated switch design in SI units.

    ``motor_constants``: "consistent" (each drive's K_b equals its K_T) or "paper" (K_T and
    K_b as given apart): :data:`MOTOR_CONSTANTS`.  ``cam_fit``: "lateral" (the cams'
    lateral semi-axes follow the rail's lateral shape, ``lateral_shape``: (bearer, rail,
    ratio to the rail's first bearer) from :func:`lateral_shape`) or "none"."""

    name: str
    rail: RailDesign
    bearers: tuple[Bearer, ...]
    cam_clearance: float
    drive: DriveParameters
    brake: bool
    contact: HopperWalls | PinInSlot | PaperLaw | None
    deck: DeckSupport | None
    hopper: HopperLink | None
    model: ModelOptions
    controllers: dict[str, ControllerDesign]
    default_controller: str
    source: str
    rails: tuple[RailSpec, ...] = ()
    drives: tuple[DriveSpec, ...] = ()
    motor_constants: str = "consistent"
    cam_fit: str = "none"
    lateral_shape: tuple[tuple[str, str, float], ...] = ()
    lateral_flexibility: tuple[tuple[str, float], ...] = ()
    supports: tuple[SupportSite, ...] = ()
    stretcher_bars: tuple[StretcherBarSite, ...] = ()
    stock_rail_contacts: tuple[StockRailSite, ...] = ()
    drive_rod: DriveRodLaw | None = None
    back_drives: tuple[BackDriveSite, ...] = ()
    detection: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not self.rails:
            object.__setattr__(self, "rails", (RailSpec("A", self.rail),
                                               RailSpec("B", self.rail)))
        if not self.drives:
            object.__setattr__(self, "drives", default_drives(self.bearers))

    def controller(self, name: str | None = None) -> ControllerDesign:
        """The named controller, or the design's default one."""
        key = self.default_controller if name is None else name
        if key not in self.controllers:
            raise InputError("controller", key, f"one of {sorted(self.controllers)}")
        return self.controllers[key]

    def bearer(self, name: str) -> Bearer:
        """The bearer called ``name`` (e.g. "B1")."""
        for bearer in self.bearers:
            if bearer.name == name:
                return bearer
        raise InputError("bearer", name, f"one of {[b.name for b in self.bearers]}")

    @property
    def drive_names(self) -> tuple[str, ...]:
        """Drive names, in order (by default B{b}M{k}: M1 on the bearer's first rail, M2 on
        its second)."""
        return tuple(drive.name for drive in self.drives)

    @property
    def rail_names(self) -> tuple[str, ...]:
        return tuple(rail.name for rail in self.rails)

    def drive_parameters(self, drive: DriveSpec | str) -> DriveParameters:
        """A drive's parameters: the shared ``[drive]`` with its own values."""
        spec = drive if isinstance(drive, DriveSpec) else self.drive_spec(drive)
        return replace(self.drive, **dict(spec.overrides)) if spec.overrides else self.drive

    def drive_spec(self, name: str) -> DriveSpec:
        for spec in self.drives:
            if spec.name == name:
                return spec
        raise InputError("drive", name, f"one of {list(self.drive_names)}")

    def cam_radii(self, drive: DriveSpec | str) -> tuple[float, float]:
        """A drive's cam radii (lateral, vertical) [m]: its own where its [[drives]] entry
        gives them (the vertical defaults to its lateral), else the bearer's cam radius,
        the lateral one fitted to the rail's lateral shape when ``cam_fit`` is "lateral"; a
        drive-rod bearer's crank lifts nothing (vertical 0)."""
        spec = drive if isinstance(drive, DriveSpec) else self.drive_spec(drive)
        if self.bearer(spec.bearer).mechanism == "drive-rod":     # a crank: no lift
            lateral = (self.bearer(spec.bearer).cam_radius if spec.cam_lateral_radius is None
                       else spec.cam_lateral_radius)
            return lateral, 0.0
        if spec.cam_lateral_radius is not None:
            lateral = spec.cam_lateral_radius
            vertical = lateral if spec.cam_vertical_radius is None else spec.cam_vertical_radius
            return lateral, vertical
        bearer = self.bearer(spec.bearer)
        vertical = (bearer.cam_radius if spec.cam_vertical_radius is None
                    else spec.cam_vertical_radius)
        if self.cam_fit == "lateral":
            return self.fitted_lateral_radius(spec.bearer, spec.rail), vertical
        return bearer.cam_radius, vertical

    def fitted_lateral_radius(self, bearer: str, rail: str) -> float:
        """The lateral cam radius [m] at ``bearer`` on ``rail`` that puts the rail's node
        there on the rail's lateral bending shape through the first bearer's throw: that
        radius times the shape's ratio (:func:`lateral_shape`), and at the first bearer
        half the slot's give under the force that holds the rails thrown.

        The shape is the rail's under a lateral force at its first bearer alone, so only
        that bearer's pins carry a lateral force at the end of the throw: the rails' own
        holding force, 2 r / c for each rail on the bearer (c its lateral flexibility
        there, :func:`lateral_statics`), shared by the bearer's drives.  A pin in the
        slot gives ``slot_clearance + F / stiffness_lateral`` under F (the contact law's
        lateral spring), so its crank throws that much further and the node lands on the
        throw whatever the slot's stiffness."""
        for name, on, ratio in self.lateral_shape:
            if (name, on) == (bearer, rail):
                first = next(b for b in self.bearers if rail in b.rails)
                radius = first.cam_radius * ratio
                if name == first.name:
                    radius += 0.5 * self.slot_give(first)
                return radius
        raise InputError("bearer", bearer, f"a bearer on rail {rail}")

    def slot_give(self, bearer: Bearer) -> float:
        """How far [m] a pin at ``bearer`` sits from its node when the rails are held at
        the first bearer's throw (the fitted cams' allowance; 0 without a lateral slot
        stiffness or off the rails' first bearers)."""
        flexibility = dict(self.lateral_flexibility)
        holding = sum(2 * bearer.cam_radius / flexibility[r] for r in bearer.rails
                      if r in flexibility
                      and next(b for b in self.bearers if r in b.rails).name == bearer.name)
        drives = [d for d in self.drives if d.bearer == bearer.name]
        stiffness = getattr(self.contact, "stiffness_lateral", 0.0)
        if not drives or holding == 0.0 or stiffness <= 0.0:
            return 0.0
        clearance = getattr(self.contact, "slot_clearance", 0.0)
        return clearance + holding / len(drives) / stiffness

    def rail_design(self, name: str) -> RailDesign:
        for spec in self.rails:
            if spec.name == name:
                return spec.rail
        raise InputError("rail", name, f"one of {list(self.rail_names)}")


def default_drives(bearers: tuple[Bearer, ...]) -> tuple[DriveSpec, ...]:
    """One drive per bearer and rail it acts on: B{b}M{k} on its k-th rail."""
    return tuple(DriveSpec(f"{b.name}M{k + 1}", b.name, rail)
                 for b in bearers for k, rail in enumerate(b.rails))


def lateral_statics(rails: tuple[RailSpec, ...], bearers: tuple[Bearer, ...]
                    ) -> tuple[tuple[tuple[str, str, float], ...], tuple[tuple[str, float], ...]]:
    """From one FE static solve per rail (a lateral 1 N at its first bearer, no
    self-weight, which does not load it laterally): the rail's own lateral bending shape
    at each bearer on it relative to its first bearer, (bearer, rail, v(x_b) / v(x_first)),
    and its lateral flexibility at the first bearer, (rail, v(x_first) [m/N]).  Cams whose
    throws follow the shape hold the rail where it would be under the first bearer's
    throw alone, so the other bearers' slots lock in no lateral force."""
    shapes, flexibilities = [], []
    for spec in rails:
        on = [b for b in bearers if spec.name in b.rails]
        if not on:
            continue
        rail = spec.rail.build()
        deflection = rail.static([PointForce(x=on[0].position, lateral=1.0)],
                                 self_weight=False)
        lateral = np.asarray(deflection.lateral)
        tip = float(np.interp(on[0].position, rail.positions, lateral))
        shapes += [(b.name, spec.name, float(np.interp(b.position, rail.positions, lateral))
                    / tip) for b in on]
        flexibilities.append((spec.name, tip))
    return tuple(shapes), tuple(flexibilities)


def lateral_shape(rails: tuple[RailSpec, ...], bearers: tuple[Bearer, ...]
                  ) -> tuple[tuple[str, str, float], ...]:
    """The rails' own lateral bending shape at their bearers (:func:`lateral_statics`)."""
    return lateral_statics(rails, bearers)[0]


_SECTION_KEYS = {
    "area": ("area_mm2", "> 0 mm^2"),
    "inertia_lateral": ("inertia_lateral_cm4", "> 0 cm^4"),
    "inertia_vertical": ("inertia_vertical_cm4", "> 0 cm^4"),
    "torsion_constant": ("torsion_constant_cm4", "> 0 cm^4"),
    "polar_inertia": ("polar_inertia_cm4", "> 0 cm^4"),
    "mass_per_length": ("mass_per_metre_kg", "> 0 kg/m"),
    "youngs_modulus": ("youngs_modulus_GPa", "> 0 GPa"),
    "poisson_ratio": ("poisson_ratio", None),
    "shear_coefficient_lateral": ("shear_coefficient_lateral", None),
    "shear_coefficient_vertical": ("shear_coefficient_vertical", None),
}


def _rail(table: Table) -> RailDesign:
    numbers = {key: table.number(key) for key, _ in _SECTION_KEYS.values()}
    length = table.positive("length_mm", "mm") * MM
    gravity = table.nonnegative("gravity", "m/s^2")
    elements = require_int_range(table.field("elements"), table.take("elements"), 1,
                                 MAX_ELEMENTS)
    damping = _rail_damping(table.table("damping"))
    section = _section(table, numbers)
    segments = (_segments(table, numbers, length, elements) if "segments" in table.data
                else ())
    heel = _heel(table.table("heel")) if "heel" in table.data else Heel()
    table.finish()
    return RailDesign(length, elements, section, damping, gravity, segments, heel)


def _segments(table: Table, numbers: dict[str, float], length: float, elements: int
              ) -> tuple[tuple[float, RailSection], ...]:
    """``[[rail.segments]]``: heel to toe, each ``end_mm`` and any section key of [rail]
    that changes there (the rest are the rail's)."""
    entries = table.take("segments")
    if not isinstance(entries, list) or not entries:
        raise InputError(table.field("segments"), entries,
                         "a non-empty list of [[rail.segments]] tables (end_mm and the "
                         "section keys that change)")
    segments = []
    element_mm = length / elements / MM
    start_mm = 0.0
    for index, entry in enumerate(entries):
        segment = Table(entry, f"{table.field('segments')}[{index}]")
        end_mm = segment.positive("end_mm", "mm")
        nodes = end_mm / element_mm
        if abs(nodes - round(nodes)) > 1e-6 or not end_mm > start_mm + 0.5 * element_mm:
            raise InputError(segment.field("end_mm"), segment.data["end_mm"],
                             f"a node beyond the previous end ({start_mm:g} mm): a multiple "
                             f"of the element length {element_mm:g} mm (the nearest "
                             f"{max(round(nodes), 1) * element_mm:g} mm)")
        own = {key: segment.number(key) for key, _ in _SECTION_KEYS.values()
               if key in segment.data}
        segment.finish()
        segments.append((round(nodes) * element_mm * MM, _section(segment, {**numbers, **own})))
        start_mm = round(nodes) * element_mm
    if abs(start_mm - length / MM) > 1e-6 * element_mm:
        last = f"{table.field('segments')}[{len(entries) - 1}].end_mm"
        raise InputError(last, entries[-1].get("end_mm"),
                         f"the rail's length {length / MM:g} mm (the segments cover the "
                         "whole rail, heel to toe)")
    return tuple(segments)


def _heel(table: Table) -> Heel:
    """``[rail.heel]``: kind = "clamp", "spring" (rotational_stiffness_kNm_per_rad about
    the vertical axis) or "pin"."""
    kind = table.choice("kind", HEEL_KINDS_IN_FILES)
    stiffness = None
    if kind == "spring":
        stiffness = table.positive("rotational_stiffness_kNm_per_rad", "kN m/rad") * 1e3
    table.finish()
    return Heel(kind, stiffness)


def _section(table: Table, numbers: dict[str, float]) -> RailSection:
    """The section of ``numbers`` (the file's keys and units), its errors named in
    ``table``."""
    try:
        section = RailSection(
            area=numbers["area_mm2"] * MM2,
            inertia_lateral=numbers["inertia_lateral_cm4"] * CM4,
            inertia_vertical=numbers["inertia_vertical_cm4"] * CM4,
            torsion_constant=numbers["torsion_constant_cm4"] * CM4,
            polar_inertia=numbers["polar_inertia_cm4"] * CM4,
            mass_per_length=numbers["mass_per_metre_kg"],
            youngs_modulus=numbers["youngs_modulus_GPa"] * GPA,
            poisson_ratio=numbers["poisson_ratio"],
            shear_coefficient_lateral=numbers["shear_coefficient_lateral"],
            shear_coefficient_vertical=numbers["shear_coefficient_vertical"],
        )
    except InputError as error:
        key, allowed = _SECTION_KEYS[error.field.removeprefix("section.")]
        owner = table if key in table.data else None
        raise InputError(table.field(key) if owner else key, numbers[key],
                         allowed or error.allowed) from None
    return section


def _rail_damping(table: Table) -> RailDamping:
    """``[rail.damping]``: model = "modal" (ratio, or ratios per mode) or "rayleigh"
    (ratio_first_lateral, ratio_first_vertical); every ratio in [0, 1)."""
    model = table.choice("model", RAIL_DAMPING_MODELS)
    table.expect(RAIL_DAMPING_KEYS[model], f'model = "{model}"')

    def ratio(key: str, value: object) -> float:
        number = require_finite(table.field(key), value)
        if not 0.0 <= number < 1.0:
            raise InputError(table.field(key), value, "in [0, 1)")
        return number

    if model == "rayleigh":
        lateral, vertical = (ratio(key, table.take(key))
                             for key in ("ratio_first_lateral", "ratio_first_vertical"))
        table.finish()
        return RailDamping(model, ratio_first_lateral=lateral, ratio_first_vertical=vertical)
    if ("ratio" in table.data) == ("ratios" in table.data):
        raise InputError(table.field("ratio"), table.data.get("ratio", "<missing>"),
                         "given, or else ratios = [...] one per mode (exactly one of the two)")
    if "ratio" in table.data:
        value = ratio("ratio", table.take("ratio"))
        table.finish()
        return RailDamping(model, ratio=value)
    values = table.take("ratios")
    if not isinstance(values, list) or not values:
        raise InputError(table.field("ratios"), values, "a non-empty list of ratios in [0, 1)")
    per_mode = tuple(ratio(f"ratios[{k}]", v) for k, v in enumerate(values))
    table.finish()
    return RailDamping(model, ratios=per_mode)


def _name(table: Table, key: str, taken: set[str], what: str) -> str:
    name = table.take(key)
    if not isinstance(name, str) or not name.strip():
        raise InputError(table.field(key), name, "a non-empty string")
    if name in taken:
        raise InputError(table.field(key), name, f"a name not used by another {what}")
    return name


def _rails(entries: Any, shared: RailDesign, rail_data: dict[str, Any]
           ) -> tuple[RailSpec, ...]:
    """The [[rails]] list (default: rails A and B, both the [rail] table); each entry
    names a rail and may override any key of [rail]."""
    if entries is None:
        return (RailSpec("A", shared), RailSpec("B", shared))
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_RAILS:
        raise InputError("rails", entries, f"a list of 1 to {MAX_RAILS} [[rails]] tables")
    rails: list[RailSpec] = []
    for index, entry in enumerate(entries):
        table = Table(entry, f"rails[{index}]")
        name = _name(table, "name", {r.name for r in rails}, "rail")
        overrides = {key: value for key, value in table.data.items() if key != "name"}
        if not overrides:
            rails.append(RailSpec(name, shared))
            continue
        merged = {**rail_data, **overrides}
        if "damping" in overrides and isinstance(overrides["damping"], dict):
            merged["damping"] = {**rail_data["damping"], **overrides["damping"]}
        rails.append(RailSpec(name, _rail(Table(merged, table.path))))
    return tuple(rails)


def _bearers(entries: Any, rails: tuple[RailSpec, ...],
             rail_field: Any = lambda rail, key: f"rail.{key}") -> tuple[Bearer, ...]:
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_BEARERS:
        raise InputError("bearers", entries, f"a list of 1 to {MAX_BEARERS} [[bearers]] tables")
    probes = {spec.name: spec.rail.build() for spec in rails}
    names = [spec.name for spec in rails]
    bearers: list[Bearer] = []
    for index, entry in enumerate(entries):
        # (the keys a bearer knows follow its mechanism: a cam's typo is offered cam keys)
        kind = entry.get("mechanism", "cam") if isinstance(entry, dict) else "cam"
        table = Table(entry, f"bearers[{index}]", known=BEARER_KEYS.get(kind))
        name = _name(table, "name", {b.name for b in bearers}, "bearer")
        on = names
        if "rails" in table.data:
            on = table.take("rails")
            if (not isinstance(on, list) or not on or len(set(on)) != len(on)
                    or any(rail not in names for rail in on)):
                raise InputError(table.field("rails"), on,
                                 f"a non-empty list of distinct rail names from {names}")
        position_field = table.field("position_mm")
        position_mm = table.number("position_mm")
        nodes = {}
        for rail in on:
            probe = probes[rail]
            node = _bearer_node(probe, position_mm, position_field, rail, rail_field)
            if any(rail in b.rails and probe.node_at(b.position) == node for b in bearers):
                raise InputError(position_field, table.data["position_mm"],
                                 f"a node of rail {rail} not used by another bearer")
            nodes[rail] = node
        exact = float(probes[on[0]].positions[nodes[on[0]]])
        mechanism = table.choice("mechanism", MECHANISMS) if "mechanism" in table.data else "cam"
        if mechanism == "drive-rod":
            # A point machine's crank: its stroke is twice its radius, it lifts nothing,
            # and its rod is pinned to the rail's node (no deck, no hopper).
            radius = table.positive("crank_radius_mm", "mm") * MM
            for key in ("cam_radius_mm", "required_clearance_mm", "deck", "hopper"):
                if key in table.data:
                    raise InputError(table.field(key), table.data[key],
                                     'absent on a drive-rod bearer (mechanism = "drive-rod": '
                                     'a crank of crank_radius_mm and its rod, no cam, lift, '
                                     'deck or hopper)')
            clearance, deck, hopper = 0.0, False, False
            locks = ()
            if "lock_contacts" in table.data:
                locks = table.take("lock_contacts")
                if (not isinstance(locks, list) or len(locks) != 2
                        or not all(isinstance(name, str) for name in locks)):
                    raise InputError(table.field("lock_contacts"), locks,
                                     "two stock-rail contact names: where the lock reads "
                                     "the gap at the low and at the high end of its travel")
                locks = tuple(locks)
        else:
            locks = ()
            radius = table.positive("cam_radius_mm", "mm") * MM
            clearance = table.nonnegative("required_clearance_mm", "mm") * MM
            deck = table.boolean("deck") if "deck" in table.data else True
            hopper = table.boolean("hopper") if "hopper" in table.data else len(on) > 1
            if hopper and len(on) < 2:
                raise InputError(table.field("hopper"), True,
                                 "false for a bearer on one rail (a hopper links two rails)")
        table.finish()
        bearers.append(Bearer(name, exact, radius, clearance, tuple(on), deck, hopper,
                              mechanism, locks))
    return tuple(bearers)


def _bearer_node(rail: ClampedRail, position_mm: float, field: str, name: str,
                 rail_field: Any) -> int:
    """The node of ``rail`` (called ``name``) at a bearer's ``position_mm``; an error in
    the file's millimetres that names the rail's fields a position must fit
    (``rail_field(name, key)``: ``rail.length_mm`` or a ``[[rails]]`` entry's own)."""
    length, spacing = rail.length / MM, rail.element_length / MM
    length_field = rail_field(name, "length_mm")
    if not 0.0 < position_mm <= length + NODE_TOLERANCE * spacing:
        raise InputError(field, position_mm, f"on rail {name}: in (0, {length:g}] mm, up to "
                         f"its length {length_field} = {length:g} (0 is its clamp)")
    try:
        return rail.node_at(position_mm * MM, field=field)
    except InputError:
        nearest = spacing * round(position_mm / spacing)
        raise InputError(field, position_mm, (
            f"a node of rail {name}: a multiple of its element length {spacing:.6g} mm "
            f"({length_field} / {rail_field(name, 'elements')} = {length:g} mm / "
            f"{rail.n_elements}) (nearest node {nearest:.6g} mm)")) from None


#: [drive] keys a [[drives]] entry may override, with their SI factors and checks.
_DRIVE_KEYS = {
    "resistance_ohm": ("resistance", 1.0, "ohm"),
    "inductance_mH": ("inductance", MH, "mH"),
    "torque_constant_Nm_per_A": ("torque_constant", 1.0, "N m/A"),
    "back_emf_V_s_per_rad": ("back_emf_constant", 1.0, "V s/rad"),
    "motor_inertia_kg_cm2": ("motor_inertia", KG_CM2, "kg cm^2"),
    "gearhead_inertia_kg_cm2": ("gearhead_inertia", KG_CM2, "kg cm^2"),
    "motor_damping_Nm_s_per_rad": ("motor_damping", 1.0, "N m s/rad"),
    "gearhead_damping_Nm_s_per_rad": ("gearhead_damping", 1.0, "N m s/rad"),
    "gear_ratio": ("gear_ratio", 1.0, ""),
    "gearhead_stiffness_Nm_per_rad": ("gearhead_stiffness", 1.0, "N m/rad"),
    "gearhead_damping_ratio": ("gearhead_damping_ratio", 1.0, ""),
    "cam_inertia_kg_m2": ("cam_inertia", 1.0, "kg m^2"),
    "cam_damping_Nm_s_per_rad": ("cam_damping", 1.0, "N m s/rad"),
    "gearhead_coulomb_torque_Nm": ("gearhead_coulomb_torque", 1.0, "N m"),
    "friction_speed_rad_s": ("friction_speed", 1.0, "rad/s"),
    "brake_torque_Nm": ("brake_torque", 1.0, "N m"),
    # (a drive's own supply cable, its loop resistance: where [supply]'s cable is not its)
    "cable_resistance_ohm": ("cable_resistance", 1.0, "ohm"),
    # (a point machine's friction clutch, its set torque at the output: absent, none)
    "clutch_torque_Nm": ("clutch_torque", 1.0, "N m"),
}
_POSITIVE_DRIVE = {"resistance", "inductance", "torque_constant", "back_emf_constant",
                   "motor_inertia", "gear_ratio", "gearhead_stiffness", "cam_inertia",
                   "friction_speed", "clutch_torque"}


def _drives(entries: Any, bearers: tuple[Bearer, ...], shared: DriveParameters,
            cam_clearance: float, motor_constants: str = "consistent"
            ) -> tuple[DriveSpec, ...]:
    """The [[drives]] list (default: one drive per bearer and rail it acts on).  With
    consistent motor constants a drive's own torque constant is its back-EMF constant too,
    and a back-EMF constant of its own is refused."""
    if entries is None:
        drives = default_drives(bearers)
    else:
        if not isinstance(entries, list) or len(entries) > 2 * MAX_BEARERS * MAX_RAILS:
            raise InputError("drives", entries, "a list of [[drives]] tables")
        by_name = {b.name: b for b in bearers}
        specs: list[DriveSpec] = []
        for index, entry in enumerate(entries):
            table = Table(entry, f"drives[{index}]")
            bearer_name = table.take("bearer")
            if bearer_name not in by_name:
                raise InputError(table.field("bearer"), bearer_name,
                                 f"the name of a bearer, one of {sorted(by_name)}")
            bearer = by_name[bearer_name]
            rail = table.take("rail")
            if rail not in bearer.rails:
                raise InputError(table.field("rail"), rail,
                                 f"a rail that {bearer_name} acts on, one of {list(bearer.rails)}")
            if any(s.bearer == bearer_name and s.rail == rail for s in specs):
                raise InputError(table.field("rail"), rail,
                                 f"a rail of {bearer_name} that has no drive yet (one cam per "
                                 f"rail node)")
            default = f"{bearer_name}M{bearer.rails.index(rail) + 1}"
            name = (_name(table, "name", {s.name for s in specs}, "drive")
                    if "name" in table.data else default)
            if name in {s.name for s in specs}:
                raise InputError(table.field("name"), name, "a name not used by another drive")
            lateral = vertical = None
            if "cam_radius_mm" in table.data:
                lateral = table.positive("cam_radius_mm", "mm") * MM
            if "cam_vertical_radius_mm" in table.data:
                vertical = table.positive("cam_vertical_radius_mm", "mm") * MM
            overrides = []
            for key in [k for k in table.data if k not in table.used]:
                if key not in _DRIVE_KEYS:
                    continue
                if key == "back_emf_V_s_per_rad" and motor_constants == "consistent":
                    raise InputError(table.field(key), table.data[key], _CONSISTENT_BACK_EMF)
                attribute, factor, unit = _DRIVE_KEYS[key]
                value = (table.positive(key, unit) if attribute in _POSITIVE_DRIVE
                         else table.nonnegative(key, unit))
                overrides.append((attribute, value * factor))
                if attribute == "torque_constant" and motor_constants == "consistent":
                    overrides.append(("back_emf_constant", value * factor))
            table.finish()
            specs.append(DriveSpec(name, bearer_name, rail, tuple(overrides), lateral,
                                   vertical))
        drives = tuple(specs)
    for index, spec in enumerate(drives):
        bearer = next(b for b in bearers if b.name == spec.bearer)
        if bearer.mechanism != "cam":
            replace(shared, **dict(spec.overrides))      # checks the combination
            continue
        lateral = bearer.cam_radius if spec.cam_lateral_radius is None else spec.cam_lateral_radius
        vertical = lateral if spec.cam_vertical_radius is None else spec.cam_vertical_radius
        if cam_clearance >= vertical:
            field = (f"drives[{index}].cam_vertical_radius_mm" if entries is not None
                     and spec.cam_vertical_radius is not None else "cam.clearance_mm")
            raise InputError(field, (vertical if field.startswith("drives") else cam_clearance)
                             / MM, f"a cam that reaches its hopper: the pin's lift "
                             f"({vertical / MM:g} mm for {spec.name}) must exceed the clearance "
                             f"({cam_clearance / MM:g} mm)")
        replace(shared, **dict(spec.overrides))          # checks the combination
    return drives


_CONSISTENT_BACK_EMF = ('absent with motor_constants = "consistent" (one motor constant: '
                        'K_b = K_T = torque_constant_Nm_per_A); set motor_constants = "paper" '
                        'to give K_b apart')


def _drive(table: Table, supply: Table) -> tuple[DriveParameters, bool, str]:
    """The shared ``[drive]`` (with the supply limit), its brake flag and its
    :data:`MOTOR_CONSTANTS` choice."""
    motor_constants = table.choice("motor_constants", MOTOR_CONSTANTS)
    torque_constant = table.positive("torque_constant_Nm_per_A", "N m/A")
    if motor_constants == "paper":
        back_emf = table.positive("back_emf_V_s_per_rad", "V s/rad")
    elif "back_emf_V_s_per_rad" in table.data:
        raise InputError(table.field("back_emf_V_s_per_rad"),
                         table.data["back_emf_V_s_per_rad"], _CONSISTENT_BACK_EMF)
    else:
        back_emf = torque_constant
    parameters = DriveParameters(
        resistance=table.positive("resistance_ohm", "ohm"),
        inductance=table.positive("inductance_mH", "mH") * MH,
        torque_constant=torque_constant,
        back_emf_constant=back_emf,
        motor_inertia=table.positive("motor_inertia_kg_cm2", "kg cm^2") * KG_CM2,
        gearhead_inertia=table.nonnegative("gearhead_inertia_kg_cm2", "kg cm^2") * KG_CM2,
        motor_damping=table.nonnegative("motor_damping_Nm_s_per_rad", "N m s/rad"),
        gearhead_damping=table.nonnegative("gearhead_damping_Nm_s_per_rad", "N m s/rad"),
        gear_ratio=table.positive("gear_ratio", ""),
        gearhead_stiffness=table.positive("gearhead_stiffness_Nm_per_rad", "N m/rad"),
        gearhead_damping_ratio=(table.nonnegative("gearhead_damping_ratio", "")
                                if "gearhead_damping_ratio" in table.data else 0.0),
        cam_inertia=table.positive("cam_inertia_kg_m2", "kg m^2"),
        cam_damping=table.nonnegative("cam_damping_Nm_s_per_rad", "N m s/rad"),
        gearhead_coulomb_torque=table.nonnegative("gearhead_coulomb_torque_Nm", "N m"),
        brake_torque=table.nonnegative("brake_torque_Nm", "N m"),
        friction_speed=table.positive("friction_speed_rad_s", "rad/s"),
        supply_voltage=supply.positive("voltage_V", "V"),
        cable_resistance=_cable_resistance(supply),
        clutch_torque=(table.positive("clutch_torque_Nm", "N m")
                       if "clutch_torque_Nm" in table.data else math.inf),
    )
    brake = table.boolean("brake")
    table.finish()
    supply.finish()
    return parameters, brake, motor_constants


#: Copper's resistivity at 20 degC [ohm mm^2/m] (IEC 60228: annealed copper, 1/58).
COPPER_RESISTIVITY = 1.0 / 58.0


def _cable_resistance(supply: Table) -> float:
    """The supply cable's loop resistance [ohm]: 2 L rho / A, its two conductors
    (``cable_length_m`` from the supply to the motor, ``cable_cross_section_mm2`` each,
    copper at 20 degC unless ``cable_resistivity_ohm_mm2_per_m`` says otherwise); 0
    without a cable."""
    keys = ("cable_length_m", "cable_cross_section_mm2")
    given = [key in supply.data for key in keys]
    if not any(given) and "cable_resistivity_ohm_mm2_per_m" not in supply.data:
        return 0.0
    if not all(given):
        missing = keys[given.index(False)]
        try:
            supply.take(missing)                   # a misspelt key is reported as unknown
        except UnknownKeyError:
            raise
        except InputError:
            raise InputError(supply.field(missing), "<missing>",
                             "given with the cable's other keys (length and "
                             "cross-section)") from None
    length = supply.nonnegative("cable_length_m", "m")
    area = supply.positive("cable_cross_section_mm2", "mm^2")
    resistivity = (supply.positive("cable_resistivity_ohm_mm2_per_m", "ohm mm^2/m")
                   if "cable_resistivity_ohm_mm2_per_m" in supply.data
                   else COPPER_RESISTIVITY)
    return 2.0 * length * resistivity / area


def _contact(table: Table) -> HopperWalls | PinInSlot | PaperLaw:
    law = table.choice("law", CONTACT_LAWS)
    stiffness_vertical = table.positive("stiffness_vertical_N_per_mm", "N/mm") * N_PER_MM
    damping_vertical = table.nonnegative("damping_vertical_N_s_per_mm", "N s/mm") * N_PER_MM
    stiffness_lateral = table.positive("stiffness_lateral_N_per_mm", "N/mm") * N_PER_MM
    damping_lateral = table.nonnegative("damping_lateral_N_s_per_mm", "N s/mm") * N_PER_MM
    geometry = {key: table.positive(f"{key}_mm", "mm") * MM for key in (
        "engagement_depth", "slot_half_width", "hopper_width", "edge_fade", "smoothing")}
    clearance = table.nonnegative("slot_clearance_mm", "mm") * MM
    table.finish()
    if geometry["edge_fade"] >= geometry["slot_half_width"]:
        raise InputError(table.field("edge_fade_mm"), table.data["edge_fade_mm"],
                         "smaller than slot_half_width_mm")
    if geometry["slot_half_width"] > 0.5 * geometry["hopper_width"]:
        raise InputError(table.field("slot_half_width_mm"), table.data["slot_half_width_mm"],
                         "at most half of hopper_width_mm")
    if law == "paper":
        return PaperLaw(stiffness_vertical, damping_vertical, stiffness_lateral, damping_lateral)
    if law == "hopper-walls":
        wall = geometry["slot_half_width"] - geometry["edge_fade"]
        if clearance >= wall:
            raise InputError(table.field("slot_clearance_mm"), table.data["slot_clearance_mm"],
                             f"smaller than slot_half_width_mm - edge_fade_mm ({wall / MM:g} "
                             f"mm): the walls need a thickness beyond their rounded edges")
        return HopperWalls(stiffness_vertical, damping_vertical, stiffness_lateral,
                           damping_lateral, geometry["engagement_depth"],
                           geometry["slot_half_width"], geometry["hopper_width"], clearance,
                           geometry["edge_fade"], geometry["smoothing"])
    return PinInSlot(stiffness_vertical, damping_vertical, stiffness_lateral, damping_lateral,
                     **geometry)


_GAIN_KEYS = (
    ("position_kp", "position_kp_per_s", "1/s"),
    ("position_ki", "position_ki_per_s2", "1/s^2"),
    ("speed_kp", "speed_kp_A_s_per_rad", "A s/rad"),
    ("speed_ki", "speed_ki_A_per_rad", "A/rad"),
    ("current_kp", "current_kp_V_per_A", "V/A"),
    ("current_ki", "current_ki_V_per_A_s", "V/(A s)"),
    ("speed_limit", "speed_limit_rad_s", "rad/s"),
    ("current_limit", "current_limit_A", "A"),
)


#: Keys of a sampled controller with per-loop rates (switchtwin.control.sampling): each
#: of them, in [control] (for every controller without its own) or in [control.NAME].
SAMPLING_KEYS = ("position_rate_Hz", "speed_rate_Hz", "current_rate_Hz", "speed_sensor",
                 "cam_encoder_counts", "motor_encoder_counts", "adc_bits", "adc_full_scale_A",
                 "computation_delay_periods")


def _sampling(table: Table, required_rate: bool) -> tuple[bool, float, Sampling | None]:
    """(whether the table says how to sample, its sampling_rate_Hz, its per-loop
    Sampling) from ``table``'s sampling keys: ``sampling_rate_Hz`` (every loop at that
    rate; required in [control], optional in [control.NAME]) or all of
    :data:`SAMPLING_KEYS`."""
    has_rate = required_rate or "sampling_rate_Hz" in table.data
    rate = table.nonnegative("sampling_rate_Hz", "Hz") if has_rate else 0.0
    given = [key for key in SAMPLING_KEYS if key in table.data]
    if not given:
        return has_rate, rate, None
    if rate > 0.0:
        raise InputError(table.field("sampling_rate_Hz"), rate,
                         f"0 when the table gives per-loop rates ({given[0]}, ...): one or "
                         f"the other")
    counts = {key: require_int_range(table.field(key), table.take(key), 0, 2**31)
              for key in ("cam_encoder_counts", "motor_encoder_counts")}
    sampling = Sampling(
        position_rate=table.nonnegative("position_rate_Hz", "Hz"),
        speed_rate=table.nonnegative("speed_rate_Hz", "Hz"),
        current_rate=table.nonnegative("current_rate_Hz", "Hz"),
        speed_sensor=table.choice("speed_sensor", SPEED_SENSORS),
        adc_bits=require_int_range(table.field("adc_bits"), table.take("adc_bits"), 0, 24),
        adc_full_scale=table.nonnegative("adc_full_scale_A", "A"),
        delay_periods=table.nonnegative("computation_delay_periods", ""),
        where=table.path, **counts)
    return True, 0.0, sampling


#: Kinds of ``[control.NAME]``: the cascaded PI loops, or a point machine's
#: direct-on-line contactor (the supply in the commanded direction until the drive's
#: end-of-stroke limit switch cuts it: :class:`~switchtwin.control.cascade.CascadeGains`).
CONTROLLER_KINDS = ("cascade", "direct-on-line")


def _controllers(table: Table, drive: DriveParameters
                 ) -> tuple[dict[str, ControllerDesign], str]:
    use = table.take("use")
    _, rate, sampling = _sampling(table, required_rate=True)
    controllers = {}
    for name in [key for key in table.data
                 if key not in ("use", "sampling_rate_Hz", *SAMPLING_KEYS)]:
        entry = table.table(name)
        kind = entry.choice("kind", CONTROLLER_KINDS) if "kind" in entry.data else "cascade"
        duration = entry.positive("command_duration_s", "s")
        if kind == "direct-on-line":
            entry.finish()
            controllers[name] = ControllerDesign(name, CascadeGains.contactor(drive.gear_ratio),
                                                 duration)
            continue
        own, own_rate, own_sampling = _sampling(entry, required_rate=False)
        values = {}
        for attribute, key, unit in _GAIN_KEYS:
            positive = attribute.endswith("kp") or attribute.endswith("limit")
            values[attribute] = (entry.positive(key, unit) if positive
                                 else entry.nonnegative(key, unit))
        feedforward = entry.boolean("speed_feedforward")
        entry.finish()
        gains = CascadeGains(**values, gear_ratio=drive.gear_ratio, feedforward=feedforward)
        # A controller's own sampling keys win over [control]'s.
        controllers[name] = (ControllerDesign(name, gains, duration, own_rate, own_sampling)
                             if own else ControllerDesign(name, gains, duration, rate, sampling))
    table.finish()
    if not controllers:
        raise InputError(table.field("<name>"), "<none>", "at least one [control.NAME] table")
    if use not in controllers:
        raise InputError(table.field("use"), use, f"one of {sorted(controllers)}")
    return controllers, use


#: The keys of each table of a design file (switchtwin.tables.reading: ``bearers[]`` for
#: every [[bearers]] entry, ``control.*`` for every named controller).  A key read but not
#: listed here is read all the same: the list words the unknown-key errors.
_RAIL_KEYS = (*(key for key, _ in _SECTION_KEYS.values()), "length_mm", "gravity",
              "elements", "damping", "segments", "heel")
#: Heels a design file may give.  A pinned blade alone is a mechanism, which the rail's
#: modal basis cannot take (:func:`switchtwin.rail.modal._bending_matrices`), so a design's
#: rail is clamped or on a spring until the supports are part of that basis.
HEEL_KINDS_IN_FILES = ("clamp", "spring")
_SEGMENT_KEYS = ("end_mm", *(key for key, _ in _SECTION_KEYS.values()))
_HEEL_KEYS = ("kind", "rotational_stiffness_kNm_per_rad")
#: The [rail.damping] keys of each model.
RAIL_DAMPING_KEYS = {"rayleigh": ("model", "ratio_first_lateral", "ratio_first_vertical"),
                     "modal": ("model", "ratio", "ratios")}
DESIGN_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "rail", "rails", "bearers", "cam", "drive", "supply", "drives", "end_stops",
         "protection", "contact", "deck", "hopper", "support", "supports",
         "stretcher_bars", "stock_rail", "stock_rail_contacts", "obstructions", "model",
         "control", "drive_rod", "back_drives", "lock", "detection"),
    "rail": _RAIL_KEYS,
    "rail.damping": ("model", "ratio", "ratios", "ratio_first_lateral", "ratio_first_vertical"),
    "rail.segments[]": _SEGMENT_KEYS,
    "rail.heel": _HEEL_KEYS,
    "rails[]": ("name", *_RAIL_KEYS),
    "rails[].segments[]": _SEGMENT_KEYS,
    "rails[].heel": _HEEL_KEYS,
    "rails[].damping": ("model", "ratio", "ratios", "ratio_first_lateral",
                        "ratio_first_vertical"),
    "bearers[]": tuple(dict.fromkeys(key for keys in BEARER_KEYS.values() for key in keys)),
    "drive_rod": ("stiffness_kN_per_mm", "damping_N_s_per_mm", "play_mm", "smoothing_mm"),
    "lock": ("zone_deg", "gap_mm"),
    "detection": ("make_mm", "break_mm"),
    "back_drives[]": ("name", "rail", "from", "position_mm", "ratio", "adjustment_mm",
                      "stiffness_kN_per_mm", "damping_N_s_per_mm", "play_mm", "smoothing_mm"),
    "cam": ("clearance_mm", "fit"),
    "drive": ("motor_constants", "brake", *_DRIVE_KEYS),
    "supply": ("voltage_V", "cable_length_m", "cable_cross_section_mm2",
               "cable_resistivity_ohm_mm2_per_m"),
    "drives[]": ("bearer", "rail", "name", "cam_radius_mm", "cam_vertical_radius_mm",
                 *_DRIVE_KEYS),
    "end_stops": ("margin_deg", "stiffness_Nm_per_rad", "damping_Nm_s_per_rad",
                  "smoothing_deg"),
    "protection": ("limit_switch_margin_deg", "trip_current_A", "trip_time_s",
                   "diode_voltage_V", "stall_current_A", "stall_time_s",
                   "thermal_resistance_K_per_W", "thermal_capacity_J_per_K",
                   "ambient_temperature_C", "trip_temperature_C", "throw_time_limit_s"),
    "contact": ("law", "stiffness_vertical_N_per_mm", "damping_vertical_N_s_per_mm",
                "stiffness_lateral_N_per_mm", "damping_lateral_N_s_per_mm",
                "engagement_depth_mm", "slot_half_width_mm", "hopper_width_mm", "edge_fade_mm",
                "smoothing_mm", "slot_clearance_mm"),
    "deck": ("stiffness_N_per_mm", "damping_N_s_per_mm", "smoothing_mm"),
    "hopper": ("stiffness_N_per_mm", "damping_N_s_per_mm"),
    "support": ("stiffness_N_per_mm", "damping_N_s_per_mm", "smoothing_mm",
                "friction_coefficient", "tangential_stiffness_N_per_mm",
                "tangential_damping_N_s_per_mm"),
    "supports[]": ("name", "position_mm", "rails", "friction_coefficient"),
    "stretcher_bars[]": ("name", "position_mm", "rails", "stiffness_kN_per_mm",
                         "damping_N_s_per_mm", "play_mm", "smoothing_mm"),
    "stock_rail": ("stiffness_N_per_mm", "damping_N_s_per_mm", "smoothing_mm"),
    "stock_rail_contacts[]": ("rail", "side", "face_mm", "positions_mm", "name"),
    "obstructions[]": ("rail", "position_mm", "thickness_mm"),
    "model": ("rail_basis", "low_modes"),
    "control": ("use", "sampling_rate_Hz", *SAMPLING_KEYS),
    "control.*": ("kind", "command_duration_s", "speed_feedforward", "sampling_rate_Hz", *SAMPLING_KEYS,
                  *(key for _, key, _ in _GAIN_KEYS)),
}


@limited()
@read_with(DESIGN_KEYS)
def parse_design(data: dict[str, Any], source: str = "<dict>") -> Design:
    """Validate a design given as a parsed TOML document."""
    top = Table(data, "")
    name = top.take("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError("name", name, "a non-empty string")
    rail_data = top.data.get("rail")
    rail = _rail(top.table("rail"))
    rails = _rails(top.take("rails") if "rails" in top.data else None, rail, rail_data)
    bearers = _bearers(top.take("bearers"), rails, _rail_field(data))
    cams = any(b.mechanism == "cam" for b in bearers)
    # (REPOINT's tables are needed where a bearer has cams, decks or hoppers; a design of
    # drive rods alone may leave them out: a design that gives them has them checked)
    cam_clearance, cam_fit = 0.0, "none"
    if cams or "cam" in top.data:
        cam = top.table("cam")
        cam_clearance = cam.nonnegative("clearance_mm", "mm") * MM
        cam_fit = cam.choice("fit", CAM_FITS)
        cam.finish()
    drive, brake, motor_constants = _drive(top.table("drive"), top.table("supply"))
    drive_entries = top.take("drives") if "drives" in top.data else None
    drive = _stops_and_protection(top, drive)
    contact = (_contact(top.table("contact")) if cams or "contact" in top.data else None)
    deck = hopper = None
    if any(b.deck for b in bearers) or "deck" in top.data:
        deck_table = top.table("deck")
        deck = DeckSupport(deck_table.positive("stiffness_N_per_mm", "N/mm") * N_PER_MM,
                           deck_table.nonnegative("damping_N_s_per_mm", "N s/mm") * N_PER_MM,
                           deck_table.positive("smoothing_mm", "mm") * MM)
        deck_table.finish()
    if any(b.hopper for b in bearers) or "hopper" in top.data:
        hopper_table = top.table("hopper")
        hopper = HopperLink(hopper_table.positive("stiffness_N_per_mm", "N/mm") * N_PER_MM,
                            hopper_table.nonnegative("damping_N_s_per_mm", "N s/mm")
                            * N_PER_MM)
        hopper_table.finish()
    rod = (_drive_rod(top.table("drive_rod"))
           if any(b.mechanism == "drive-rod" for b in bearers) or "drive_rod" in top.data
           else None)
    # (a [[supports]] list needs its [support] law: a missing one, or a misspelt one, is
    # reported by the table as any required key is)
    law = (_support_law(top.table("support"))
           if "support" in top.data or "supports" in top.data else None)
    supports = _supports(top.take("supports") if "supports" in top.data else None, law,
                         rails, bearers)
    bars = _stretcher_bars(top.take("stretcher_bars") if "stretcher_bars" in top.data
                           else None, rails, bearers, supports)
    back_drives = _back_drives(top.take("back_drives") if "back_drives" in top.data else None,
                               rails, bearers, (*bearers, *supports, *bars))
    contacts = _stock_rail_contacts(top, rails, (*bearers, *supports, *bars, *back_drives))
    _check_locks(bearers, contacts, drive, data)
    detection = _detection(top.table("detection")) if "detection" in top.data else None
    model_table = top.table("model")
    basis = model_table.choice("rail_basis", RAIL_BASES)
    low_modes = require_int_range(model_table.field("low_modes"), model_table.take("low_modes"),
                                  0, 4 * rail.n_elements)
    model_table.finish()
    controllers, default_controller = _controllers(top.table("control"), drive)
    top.finish()
    for index, bearer in enumerate(bearers):
        if bearer.mechanism == "cam" and cam_clearance >= bearer.cam_radius:
            raise InputError("cam.clearance_mm", cam_clearance / MM,
                             f"smaller than every cam radius (bearers[{index}] has "
                             f"{bearer.cam_radius / MM:g} mm)")
    drives = _drives(drive_entries, bearers, drive, cam_clearance, motor_constants)
    if any(c.gains.direct_on_line for c in controllers.values()) and cams:
        raise InputError("control", "direct-on-line", 'a design whose bearers are all '
                         'mechanism = "drive-rod" (a contactor drives a point machine, not '
                         'a cam that must follow its command)')
    shape, flexibility = lateral_statics(rails, bearers) if cam_fit == "lateral" else ((), ())
    return Design(name, rail, bearers, cam_clearance, drive, brake, contact, deck, hopper,
                  ModelOptions(basis, low_modes), controllers, default_controller, source,
                  rails, drives, motor_constants, cam_fit, shape, flexibility, supports, bars,
                  contacts, rod, back_drives, detection)


def _support_law(table: Table) -> SupportLaw:
    """``[support]``: the sleeper supports' shared law (SI)."""
    law = SupportLaw(
        stiffness=table.positive("stiffness_N_per_mm", "N/mm") * N_PER_MM,
        damping=table.nonnegative("damping_N_s_per_mm", "N s/mm") * N_PER_MM,
        smoothing=table.positive("smoothing_mm", "mm") * MM,
        friction_coefficient=_friction(table),
        tangential_stiffness=table.positive("tangential_stiffness_N_per_mm", "N/mm") * N_PER_MM,
        tangential_damping=(table.nonnegative("tangential_damping_N_s_per_mm", "N s/mm")
                            * N_PER_MM))
    table.finish()
    return law


def _friction(table: Table) -> float:
    value = table.nonnegative("friction_coefficient", "")
    if value > 2.0:
        raise InputError(table.field("friction_coefficient"), value,
                         "a friction coefficient from 0 to 2")
    return value


def _supports(entries: Any, law: SupportLaw | None, rails: tuple[RailSpec, ...],
              bearers: tuple[Bearer, ...]) -> tuple[SupportSite, ...]:
    """The [[supports]] list: each ``position_mm`` (a node of every rail it carries, not a
    bearer's nor the clamp), optionally ``name`` (default S1, S2, ...), ``rails`` (default:
    every rail) and its own ``friction_coefficient``."""
    if entries is None:
        return ()
    if law is None:
        raise InputError("support", "<missing>",
                         "a [support] table (the law of the [[supports]] entries)")
    if not isinstance(entries, list) or len(entries) > MAX_SUPPORTS:
        raise InputError("supports", entries,
                         f"a list of at most {MAX_SUPPORTS} [[supports]] tables")
    probes = {spec.name: spec.rail.build() for spec in rails}
    names = [spec.name for spec in rails]
    sites: list[SupportSite] = []
    for index, entry in enumerate(entries):
        table = Table(entry, f"supports[{index}]")
        name = (_name(table, "name", {s.name for s in sites} | {b.name for b in bearers},
                      "support or bearer")
                if "name" in table.data else f"S{index + 1}")
        on = names
        if "rails" in table.data:
            on = table.take("rails")
            if (not isinstance(on, list) or not on or len(set(on)) != len(on)
                    or any(rail not in names for rail in on)):
                raise InputError(table.field("rails"), on,
                                 f"a non-empty list of distinct rail names from {names}")
        position_field = table.field("position_mm")
        position = table.number("position_mm") * MM
        for rail in on:
            _free_node(probes[rail], rail, position, position_field, table.data["position_mm"],
                       (*bearers, *sites))
        exact = float(probes[on[0]].positions[probes[on[0]].node_at(position)])
        own = law
        if "friction_coefficient" in table.data:
            own = replace(law, friction_coefficient=_friction(table))
        table.finish()
        sites.append(SupportSite(name, exact, tuple(on), own))
    return tuple(sites)


def _free_node(probe: ClampedRail, rail: str, position: float, field: str, value: Any,
               sites: tuple) -> int:
    """The node of rail ``rail`` (its FE rail ``probe``) at ``position`` [m], where none
    of ``sites`` (bearers, supports, bars, contacts: a name, a position, rails) is; else
    an error naming ``field`` with the file's ``value``."""
    node = probe.node_at(position, field=field)
    taken = [site.name for site in sites
             if rail in site.rails and probe.node_at(site.position) == node]
    if taken:
        raise InputError(field, value, f"a node of rail {rail} that no other site (bearer, "
                         f"support, stretcher bar, stock-rail contact) is on ({taken[0]} is)")
    return node


def _stretcher_bars(entries: Any, rails: tuple[RailSpec, ...], bearers: tuple[Bearer, ...],
                    supports: tuple[SupportSite, ...]) -> tuple[StretcherBarSite, ...]:
    """The [[stretcher_bars]] list: each ``position_mm`` (a node of both its rails where
    no bearer or support is), ``stiffness_kN_per_mm`` (axial), ``damping_N_s_per_mm``,
    ``play_mm`` (total free travel, 0 for a tight bar), ``smoothing_mm`` (its onsets),
    optionally ``name`` (default SB1, SB2, ...) and ``rails`` (two rail names, default
    the design's first two)."""
    if entries is None:
        return ()
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_STRETCHER_BARS:
        raise InputError("stretcher_bars", entries,
                         f"a list of 1 to {MAX_STRETCHER_BARS} [[stretcher_bars]] tables")
    names = [spec.name for spec in rails]
    if len(names) < 2:
        raise InputError("stretcher_bars", entries, "a design with two rails to tie")
    probes = {spec.name: spec.rail.build() for spec in rails}
    taken_names = {b.name for b in bearers} | {s.name for s in supports}
    bars: list[StretcherBarSite] = []
    for index, entry in enumerate(entries):
        table = Table(entry, f"stretcher_bars[{index}]")
        name = (_name(table, "name", taken_names | {b.name for b in bars},
                      "stretcher bar, support or bearer")
                if "name" in table.data else f"SB{index + 1}")
        if name in taken_names | {b.name for b in bars}:     # a default already taken
            raise InputError(table.field("name"), "<missing>",
                             f"given: the default {name} is another site's name")
        pair = tuple(names[:2])
        if "rails" in table.data:
            pair = table.take("rails")
            if (not isinstance(pair, list) or len(pair) != 2 or pair[0] == pair[1]
                    or any(rail not in names for rail in pair)):
                raise InputError(table.field("rails"), pair,
                                 f"two distinct rail names from {names}")
            pair = tuple(pair)
        position_field = table.field("position_mm")
        position = table.number("position_mm") * MM
        for rail in pair:
            _free_node(probes[rail], rail, position, position_field, table.data["position_mm"],
                       (*bearers, *supports, *bars))
        law = StretcherBarLaw(**_link_law(table))
        table.finish()
        exact = float(probes[pair[0]].positions[probes[pair[0]].node_at(position)])
        bars.append(StretcherBarSite(name, exact, pair, law))
    return tuple(bars)


def _check_locks(bearers: tuple[Bearer, ...], contacts: tuple[StockRailSite, ...],
                 drive: DriveParameters, data: dict[str, Any]) -> None:
    """A lock needs its [lock] table and two stock-rail contacts of its bearer's rails'
    switch, on different rails; a [lock] table needs a bearer that names them."""
    names = {site.name: site for site in contacts}
    locked = [(index, bearer) for index, bearer in enumerate(bearers) if bearer.lock_contacts]
    if locked and not math.isfinite(drive.lock_high):
        index = locked[0][0]
        raise InputError(f"bearers[{index}].lock_contacts", list(locked[0][1].lock_contacts),
                         "given with a [lock] table (zone_deg, gap_mm)")
    if math.isfinite(drive.lock_high) and not locked:
        raise InputError("lock", data.get("lock"), "a lock of a drive-rod bearer that names "
                         "its lock_contacts")
    for index, bearer in locked:
        field = f"bearers[{index}].lock_contacts"
        for name in bearer.lock_contacts:
            if name not in names:
                raise InputError(field, list(bearer.lock_contacts),
                                 f"stock-rail contact names, from {sorted(names)}")
        if names[bearer.lock_contacts[0]].rails == names[bearer.lock_contacts[1]].rails:
            raise InputError(field, list(bearer.lock_contacts),
                             "contacts of the two rails: the one that closes at the low end, "
                             "then the one that closes at the high end")


def _detection(table: Table) -> tuple[float, float]:
    """``[detection]``: make_mm (detection is made where the closed rail's gap falls to it)
    and break_mm (broken where it rises to it, > make_mm) [m]."""
    make = table.positive("make_mm", "mm")
    release = table.positive("break_mm", "mm")
    if not release > make:
        raise InputError(table.field("break_mm"), release, f"> make_mm ({make:g} mm): "
                         "detection breaks at a larger gap than it is made at")
    table.finish()
    return make * MM, release * MM


def _link_law(table: Table) -> dict[str, float]:
    """The stretcher bar's law's values as a link's table gives them (a stretcher bar, a
    drive rod, a back drive), SI: ``stiffness_kN_per_mm``, ``damping_N_s_per_mm``,
    ``play_mm`` (total free travel), ``smoothing_mm`` (its onsets)."""
    return {"stiffness": table.positive("stiffness_kN_per_mm", "kN/mm") * 1e3 * N_PER_MM,
            "damping": table.nonnegative("damping_N_s_per_mm", "N s/mm") * N_PER_MM,
            "play": table.nonnegative("play_mm", "mm") * MM,
            "smoothing": table.positive("smoothing_mm", "mm") * MM}


def _drive_rod(table: Table) -> DriveRodLaw:
    """``[drive_rod]``: the drive rods of the drive-rod bearers, ``stiffness_kN_per_mm``
    (the rod and its pins, axial), ``damping_N_s_per_mm``, ``play_mm`` (its pins' total
    free travel, 0: none) and ``smoothing_mm`` (its onsets)."""
    law = DriveRodLaw(**_link_law(table))
    table.finish()
    return law


def _back_drives(entries: Any, rails: tuple[RailSpec, ...], bearers: tuple[Bearer, ...],
                 others: tuple) -> tuple[BackDriveSite, ...]:
    """The [[back_drives]] list: each on a ``rail``, driven ``from`` a drive-rod bearer on
    that rail, at its own ``position_mm`` (a node of the rail where no other site is),
    ``ratio`` (its stroke over the drive point's, in (0, 2]), ``adjustment_mm`` (its
    adjustment error: its target offset at its point), ``stiffness_kN_per_mm`` (its
    linkage's), ``damping_N_s_per_mm``, ``play_mm`` (its joints' total), ``smoothing_mm``,
    optionally ``name`` (default BD1, BD2, ...)."""
    if entries is None:
        return ()
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_BACK_DRIVES:
        raise InputError("back_drives", entries,
                         f"a list of 1 to {MAX_BACK_DRIVES} [[back_drives]] tables")
    names = [spec.name for spec in rails]
    probes = {spec.name: spec.rail.build() for spec in rails}
    taken = {site.name for site in others}
    drives: list[BackDriveSite] = []
    for index, entry in enumerate(entries):
        table = Table(entry, f"back_drives[{index}]")
        name = (_name(table, "name", taken | {d.name for d in drives},
                      "back drive or other site")
                if "name" in table.data else f"BD{index + 1}")
        if name in taken | {d.name for d in drives}:
            raise InputError(table.field("name"), "<missing>",
                             f"given: the default {name} is another site's name")
        rail = table.take("rail")
        if rail not in names:
            raise InputError(table.field("rail"), rail, f"a rail name, one of {names}")
        driving = table.take("from")
        points = [b.name for b in bearers if b.mechanism == "drive-rod" and rail in b.rails]
        if driving not in points:
            raise InputError(table.field("from"), driving,
                             f"a drive-rod bearer on rail {rail}, one of {points}")
        position_field = table.field("position_mm")
        position = table.number("position_mm") * MM
        _free_node(probes[rail], rail, position, position_field, table.data["position_mm"],
                   (*others, *drives))
        law = BackDriveLaw(
            ratio=table.positive("ratio", ""),
            adjustment=(table.number("adjustment_mm") * MM if "adjustment_mm" in table.data
                        else 0.0),
            **_link_law(table))
        if law.ratio > 2.0:
            raise InputError(table.field("ratio"), law.ratio, "a stroke ratio in (0, 2]")
        table.finish()
        exact = float(probes[rail].positions[probes[rail].node_at(position)])
        drives.append(BackDriveSite(name, exact, (rail,), driving, law))
    return tuple(drives)


def _stock_rail_contacts(top: Table, rails: tuple[RailSpec, ...], others: tuple
                         ) -> tuple[StockRailSite, ...]:
    """``[stock_rail]`` (the contact law: stiffness_N_per_mm, damping_N_s_per_mm,
    smoothing_mm), ``[[stock_rail_contacts]]`` (per rail: ``rail``, ``side`` "+y" or "-y"
    where its stock rail is, ``positions_mm`` its contact nodes, ``face_mm`` the rail's
    lateral displacement where it touches, one for all or a list with one per node, optionally ``name``, default "SR" and
    the rail's name, its nodes numbered from the heel) and ``[[obstructions]]``
    (``rail``, ``position_mm`` one of that rail's contact nodes, ``thickness_mm``)."""
    entries = top.take("stock_rail_contacts") if "stock_rail_contacts" in top.data else None
    blocks = top.take("obstructions") if "obstructions" in top.data else None
    if entries is None:
        if blocks is not None:
            raise InputError("obstructions", blocks,
                             "[[stock_rail_contacts]] to stand between (an obstruction sits "
                             "between a rail's contact node and its stock rail)")
        if "stock_rail" in top.data:
            raise InputError("stock_rail_contacts", "<missing>",
                             "given with [stock_rail] (its contact nodes)")
        return ()
    table = top.table("stock_rail")
    law = dict(stiffness=table.positive("stiffness_N_per_mm", "N/mm") * N_PER_MM,
               damping=table.nonnegative("damping_N_s_per_mm", "N s/mm") * N_PER_MM,
               smoothing=table.positive("smoothing_mm", "mm") * MM)
    table.finish()
    if not isinstance(entries, list) or not entries:
        raise InputError("stock_rail_contacts", entries,
                         "a non-empty list of [[stock_rail_contacts]] tables, one per rail")
    names = [spec.name for spec in rails]
    probes = {spec.name: spec.rail.build() for spec in rails}
    taken = {site.name for site in others}
    sites: list[StockRailSite] = []
    done: set[str] = set()
    for index, entry in enumerate(entries):
        entry_table = Table(entry, f"stock_rail_contacts[{index}]")
        rail = entry_table.take("rail")
        if rail not in names or rail in done:
            raise InputError(entry_table.field("rail"), rail,
                             f"one of {names} not given by another entry")
        done.add(rail)
        side = entry_table.choice("side", tuple(STOCK_RAIL_SIDES))
        prefix = entry_table.take("name") if "name" in entry_table.data else f"SR{rail}"
        positions = entry_table.take("positions_mm")
        field = entry_table.field("positions_mm")
        if not isinstance(positions, list) or not 1 <= len(positions) <= MAX_STOCK_RAIL_CONTACTS:
            raise InputError(field, positions, f"a list of 1 to {MAX_STOCK_RAIL_CONTACTS} "
                             "node positions [mm]")
        faces = entry_table.take("face_mm")         # one for every node, or one each
        if isinstance(faces, list):
            if len(faces) != len(positions):
                raise InputError(entry_table.field("face_mm"), faces,
                                 f"a number, or a list of {len(positions)} (one per node of "
                                 "positions_mm)")
            faces = [require_finite(f"{entry_table.field('face_mm')}[{k}]", f) * MM
                     for k, f in enumerate(faces)]
        else:
            faces = [require_finite(entry_table.field("face_mm"), faces) * MM] * len(positions)
        for k, face in enumerate(faces):       # the rails rest at y = 0: not in the stock rail
            if STOCK_RAIL_SIDES[side] * face < 0.0:
                raise InputError(entry_table.field("face_mm"), entry_table.data["face_mm"],
                                 f"{'>=' if side == '+y' else '<='} 0 mm at every node (a "
                                 f"stock rail on the {side} side of the rail at rest; node "
                                 f"{k + 1} is not)")
        entry_table.finish()
        probe = probes[rail]
        for k, position_mm in enumerate(positions):
            position = require_finite(f"{field}[{k}]", position_mm) * MM
            node = _free_node(probe, rail, position, f"{field}[{k}]", position_mm,
                              (*others, *sites))
            name = f"{prefix}{k + 1}"
            if name in taken:
                raise InputError(entry_table.field("name"), prefix,
                                 f"a prefix whose names are not taken ({name} is)")
            taken.add(name)
            sites.append(StockRailSite(name, float(probe.positions[node]), (rail,),
                                       StockRailContact(**law, side=STOCK_RAIL_SIDES[side],
                                                        face=faces[k])))
    if blocks is not None:
        if not isinstance(blocks, list):
            raise InputError("obstructions", blocks, "a list of [[obstructions]] tables")
        for index, block in enumerate(blocks):
            block_table = Table(block, f"obstructions[{index}]")
            rail = block_table.take("rail")
            if rail not in done:
                raise InputError(block_table.field("rail"), rail,
                                 f"a rail with stock-rail contacts, one of {sorted(done)}")
            position = block_table.number("position_mm") * MM
            thickness = block_table.positive("thickness_mm", "mm") * MM
            block_table.finish()
            node = probes[rail].node_at(position, field=block_table.field("position_mm"))
            hit = [k for k, site in enumerate(sites) if site.rails == (rail,)
                   and probes[rail].node_at(site.position) == node]
            if not hit:
                raise InputError(block_table.field("position_mm"), block["position_mm"],
                                 f"one of rail {rail}'s stock-rail contact nodes")
            sites[hit[0]] = obstructed(sites[hit[0]], thickness,
                                       (block_table.field("position_mm"), block["position_mm"]),
                                       (block_table.field("thickness_mm"),
                                        block["thickness_mm"]))
    return tuple(sites)


def obstructed(site: StockRailSite, thickness: float, place: tuple[str, Any],
               size: tuple[str, Any]) -> StockRailSite:
    """Stock-rail contact ``site`` with an obstruction of ``thickness`` [m] in its gap; an
    error naming ``place`` (field, value) where it has one already, ``size`` where it is
    not less than the gap at rest (an obstruction sits in the open gap)."""
    if site.law.obstruction > 0.0:
        raise InputError(*place, f"a contact without an obstruction ({site.name} has one)")
    rest_gap = site.law.side * site.law.face       # the rails rest at y = 0
    if not thickness < rest_gap:
        raise InputError(*size, f"less than the gap at rest at {site.name} "
                         f"({rest_gap / MM:g} mm): an obstruction sits in the open gap")
    return replace(site, law=site.law.obstructed(thickness))


def _rail_field(data: dict[str, Any]) -> Any:
    """(rail name, key) -> the field that gives that rail that key: its [[rails]] entry's,
    if the entry has it, else the shared [rail] table's."""
    entries = data.get("rails")
    own = {}
    if isinstance(entries, list):
        own = {entry.get("name"): (index, entry) for index, entry in enumerate(entries)
               if isinstance(entry, dict)}

    def field(rail: str, key: str) -> str:
        index, entry = own.get(rail, (None, {}))
        return f"rails[{index}].{key}" if key in entry else f"rail.{key}"
    return field


def _stops_and_protection(top: Table, drive: DriveParameters) -> DriveParameters:
    """The optional ``[end_stops]`` and ``[protection]`` tables into every drive's
    parameters (absent: :class:`DriveParameters`' defaults, which the docstring states).

    [end_stops]  margin_deg (beyond 0 and 180 deg), stiffness_Nm_per_rad,
                 damping_Nm_s_per_rad, smoothing_deg
    [protection] limit_switch_margin_deg (beyond 0 and 180 deg, or inside them where
                 negative; false: no limit switches), throw_time_limit_s (the throw-time
                 supervision), trip_current_A, trip_time_s, diode_voltage_V, stall_current_A,
                 stall_time_s (a stall time-out), thermal_resistance_K_per_W,
                 thermal_capacity_J_per_K (0: no thermal model), ambient_temperature_C,
                 trip_temperature_C (the winding's thermal model and trip)
    [lock]       zone_deg (where a point machine's lock engages, from each end of the
                 travel), gap_mm (the largest gap of the closing rail at which it does)
    """
    values: dict[str, float] = {}
    if "end_stops" in top.data:
        table = top.table("end_stops")
        if "margin_deg" in table.data:
            margin = math.radians(table.positive("margin_deg", "deg"))
            values.update(stop_low=-margin, stop_high=math.pi + margin)
        if "stiffness_Nm_per_rad" in table.data:
            values["stop_stiffness"] = table.nonnegative("stiffness_Nm_per_rad", "N m/rad")
        if "damping_Nm_s_per_rad" in table.data:
            values["stop_damping"] = table.nonnegative("damping_Nm_s_per_rad", "N m s/rad")
        if "smoothing_deg" in table.data:
            values["stop_smoothing"] = math.radians(table.positive("smoothing_deg", "deg"))
        table.finish()
    if "protection" in top.data:
        table = top.table("protection")
        if "limit_switch_margin_deg" in table.data:
            if table.data["limit_switch_margin_deg"] is False:
                table.take("limit_switch_margin_deg")
                values.update(limit_low=-math.inf, limit_high=math.inf)
            else:
                # (negative: inside the travel, a point machine's end-of-stroke cut-off)
                margin_deg = table.number("limit_switch_margin_deg")
                if not -90.0 < margin_deg <= 90.0 or margin_deg == 0.0:
                    raise InputError(table.field("limit_switch_margin_deg"), margin_deg,
                                     "a margin in (-90, 90] deg, not 0: > 0 beyond the travel "
                                     "(a REPOINT cam's), < 0 inside it (a point machine's "
                                     "end-of-stroke cut-off)")
                margin = math.radians(margin_deg)
                values.update(limit_low=-margin, limit_high=math.pi + margin)
        if "trip_current_A" in table.data:
            values["trip_current"] = table.positive("trip_current_A", "A")
        if "trip_time_s" in table.data:
            values["trip_time"] = table.nonnegative("trip_time_s", "s")
        if "diode_voltage_V" in table.data:
            values["diode_voltage"] = table.nonnegative("diode_voltage_V", "V")
        if "stall_current_A" in table.data:
            values["stall_current"] = table.positive("stall_current_A", "A")
        if "stall_time_s" in table.data:
            values["stall_time"] = table.nonnegative("stall_time_s", "s")
        if "thermal_resistance_K_per_W" in table.data:
            values["thermal_resistance"] = table.positive("thermal_resistance_K_per_W", "K/W")
        if "thermal_capacity_J_per_K" in table.data:
            values["thermal_capacity"] = table.nonnegative("thermal_capacity_J_per_K", "J/K")
        if "ambient_temperature_C" in table.data:
            values["ambient_temperature"] = table.number("ambient_temperature_C")
        if "trip_temperature_C" in table.data:
            values["trip_temperature"] = table.number("trip_temperature_C")
        if "throw_time_limit_s" in table.data:
            values["throw_time_limit"] = table.positive("throw_time_limit_s", "s")
        table.finish()
    if "lock" in top.data:
        # A point machine's lock: it engages within zone_deg of each end of the travel, if
        # the closing rail is within gap_mm of its stock rail (parts/lock.py).
        table = top.table("lock")
        zone = table.positive("zone_deg", "deg")
        if not zone < 90.0:
            raise InputError(table.field("zone_deg"), zone,
                             "a lock zone in (0, 90) deg at each end of the travel")
        values.update(lock_low=math.radians(zone), lock_high=math.pi - math.radians(zone),
                      lock_gap=table.positive("gap_mm", "mm") * MM)
        limit_low = values.get("limit_low", drive.limit_low)
        if not limit_low < values["lock_low"]:
            raise InputError(table.field("zone_deg"), zone,
                             f"more than the end-of-stroke contacts' "
                             f"{math.degrees(limit_low):g} deg inside the travel "
                             f"(protection.limit_switch_margin_deg): the lock engages before "
                             f"they cut the motor")
        table.finish()
    return replace(drive, **values) if values else drive


@limited()
def load_design(name_or_path: str | Path = "repoint") -> Design:
    """Load a bundled design by short name ("repoint") or a design file by path."""
    data, source = read_toml(name_or_path, "switchtwin.designs", BUNDLED, "design")
    return parse_design(data, source)
