"""A switch rail (blade): a Timoshenko FE rail whose section changes along its length,
on a heel that is clamped, a rotational spring or a pin.

A conventional switch's blade is planed over its front part: from the heel (x = 0)
towards the toe (x = L) its section steps down, segment by segment, from the full rail
to the thin tip that lies against the stock rail.  Here the section is a table of
segments, each a length of one :class:`RailSection` ending at ``end`` [m]; every
element takes its segment's section, so the rail is piecewise prismatic and each
segment's element matrices are the prismatic ones (:mod:`switchtwin.rail.element`).
A segment must end on a node, so that no element straddles two sections.

The heel holds the blade's three translations, its torsion and its vertical bending
rotation (the heel block clamps the foot); about the vertical axis, the rotation of
lateral bending (gamma) is

- ``clamp``: held, as :class:`ClampedRail`;
- ``spring``: a rotational spring k_h [N m/rad]: the heel's moment is k_h gamma_0;
- ``pin``: free (a loose heel): the blade alone is then a mechanism laterally (a
  rigid rotation about the heel costs nothing) until something else holds it: chairs,
  stock rails, stretcher bars, the drive.  Its static shapes need that support, so the
  Ritz rail (:class:`switchtwin.rail.modal.ModalRail`) refuses a pinned blade alone.

A free heel DOF sits after the 6 N DOFs of nodes 1..N in the free DOF vector
(:attr:`ClampedRail.kept_dofs`), so every node's DOF index is that of the clamped rail.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from switchtwin.errors import InputError, require_nonnegative, require_positive
from switchtwin.rail.clamped import STANDARD_GRAVITY, ClampedRail
from switchtwin.rail.section import RailSection

#: The heel's kinds (see the module docstring).
HEEL_KINDS = ("clamp", "spring", "pin")
#: Offset of the lateral bending rotation (gamma, about the vertical axis) in a node's DOFs.
GAMMA = 5
#: How close [fraction of an element] a segment's end must be to a node.
NODE_FRACTION = 1e-6


@dataclass(frozen=True)
class SectionSegment:
    """A length of switch rail of one section, from the previous segment's end (the heel,
    x = 0, for the first) to ``end`` [m]."""

    end: float
    section: RailSection


@dataclass(frozen=True)
class Heel:
    """The blade's heel: ``kind`` one of :data:`HEEL_KINDS`; ``rotational_stiffness``
    k_h [N m/rad] about the vertical axis, given for a ``spring`` only."""

    kind: str = "clamp"
    rotational_stiffness: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in HEEL_KINDS:
            raise InputError("heel.kind", self.kind, f"one of {list(HEEL_KINDS)}")
        if self.kind == "spring":
            if self.rotational_stiffness is None:
                raise InputError("heel.rotational_stiffness", None,
                                 "a stiffness [N m/rad] > 0 for a spring heel")
            require_positive("heel.rotational_stiffness", self.rotational_stiffness,
                             "N m/rad")
        elif self.rotational_stiffness is not None:
            raise InputError("heel.rotational_stiffness", self.rotational_stiffness,
                             f"not given for a {self.kind} heel (a spring heel's only)")


class SwitchRail(ClampedRail):
    """A switch rail of ``n_elements`` equal Timoshenko elements over ``length`` [m],
    its sections given by ``segments`` (heel to toe, the last ending at ``length``), on
    ``heel``.  :attr:`section` is the heel segment's (the full rail)."""

    def __init__(self, length: float, n_elements: int, segments: Sequence[SectionSegment],
                 heel: Heel = Heel(), rotary_inertia: bool = True,
                 gravity: float = STANDARD_GRAVITY) -> None:
        segments = tuple(segments)
        if not segments:
            raise InputError("segments", segments, "at least one section segment")
        for index, segment in enumerate(segments):
            if not isinstance(segment, SectionSegment):
                raise InputError(f"segments[{index}]", segment, "a SectionSegment")
            if not isinstance(segment.section, RailSection):
                raise InputError(f"segments[{index}].section", segment.section,
                                 "a RailSection")
        if not isinstance(heel, Heel):
            raise InputError("heel", heel, "a Heel")
        super().__init__(length, n_elements, segments[0].section, rotary_inertia, gravity)
        element = self.element_length
        start = 0.0
        for index, segment in enumerate(segments):
            end = require_nonnegative(f"segments[{index}].end", segment.end, "m")
            if not end > start + 0.5 * element:
                raise InputError(f"segments[{index}].end", end,
                                 f"beyond the previous end {start:.6g} m by at least an "
                                 f"element ({element:.6g} m)")
            nodes = end / element
            if abs(nodes - round(nodes)) > NODE_FRACTION:
                raise InputError(f"segments[{index}].end", end,
                                 f"on a node: a multiple of the element length "
                                 f"{element:.6g} m (the nearest {round(nodes) * element:.6g} m)")
            start = end
        if abs(start - self.length) > NODE_FRACTION * element:
            raise InputError(f"segments[{len(segments) - 1}].end", start,
                             f"the rail's length {self.length:.6g} m (the segments cover "
                             "the whole rail)")
        self.segments = segments
        self.heel = heel

    @cached_property
    def element_sections(self) -> tuple[RailSection, ...]:
        """Each element's section, heel to toe: its segment's."""
        ends = np.array([round(s.end / self.element_length) for s in self.segments])
        return tuple(self.segments[int(np.searchsorted(ends, e, side="right"))].section
                     for e in range(self.n_elements))

    @property
    def heel_dofs(self) -> tuple[int, ...]:
        """The heel's gamma, free for a spring or a pin heel."""
        return () if self.heel.kind == "clamp" else (GAMMA,)

    @property
    def is_mechanism(self) -> bool:
        """A pinned blade turns freely about its heel until something else holds it."""
        return self.heel.kind == "pin"

    def heel_stiffness(self) -> sp.csc_matrix:
        """k_h on the heel's gamma for a spring heel (none otherwise) [N m/rad]."""
        stiffness = sp.lil_matrix((self.n_dofs, self.n_dofs))
        if self.heel.kind == "spring":
            stiffness[self.n_dofs - 1, self.n_dofs - 1] = self.heel.rotational_stiffness
        return stiffness.tocsc()

    @property
    def mass(self) -> float:
        """The rail's mass [kg]: each segment's mass per length times its length."""
        return math.fsum(s.mass_per_length * self.element_length for s in self.element_sections)
