"""A straight rail of N equal Timoshenko elements, clamped at x = 0.

Node 0 sits at the clamp and its six DOFs are removed, so the rail has 6 N
DOFs: node ``k`` (1..N) owns entries ``6 (k - 1) .. 6 (k - 1) + 5`` in the
order (u, v, w, alpha, beta, gamma) of :mod:`switchtwin.rail.element`.

The equation of motion is ``M u'' + D u' + K u = F`` with Rayleigh damping
``D = phi1 M + phi2 K`` or constant modal damping (:mod:`switchtwin.rail.damping`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from switchtwin.errors import (
    InputError,
    require_finite,
    require_int_range,
    require_nonnegative,
    require_positive,
)
from switchtwin.rail.damping import ModalDamping, modal_damping_matrix
from switchtwin.rail.element import (
    DOF_NAMES,
    DOFS_PER_NODE,
    element_mass,
    element_stiffness,
    shear_parameter,
    uniform_load_vector,
)
from switchtwin.rail.section import RailSection
from switchtwin.solve import newmark_linear

#: Upper limit on the element count of one rail (12 000 DOFs).
MAX_ELEMENTS = 2000
#: A position is "on a node" when it is within this fraction of an element length.
NODE_TOLERANCE = 1e-4
#: Standard gravity used for self-weight [m/s^2].
STANDARD_GRAVITY = 9.81
#: Above this many DOFs, eigenproblems use the sparse shift-invert solver.
DENSE_EIGEN_LIMIT = 3000

#: DOF groups of the decoupled straight beam, used to name each mode.
MODE_GROUPS = {
    "lateral": (1, 5),
    "vertical": (2, 4),
    "axial": (0,),
    "torsion": (3,),
}


@dataclass(frozen=True)
class PointForce:
    """A point force (and optional moment) at the node at position ``x``.

    ``x`` [m] from the clamp; forces [N] along the axes (``lateral`` = +y,
    ``vertical`` = +z up, ``axial`` = +x); moments [N m] about x, y, z.
    """

    x: float
    lateral: float = 0.0
    vertical: float = 0.0
    axial: float = 0.0
    moment_x: float = 0.0
    moment_y: float = 0.0
    moment_z: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "lateral", "vertical", "axial", "moment_x", "moment_y", "moment_z"):
            require_finite(f"force.{name}", getattr(self, name))

    def components(self) -> NDArray:
        """The six nodal load components in DOF order (u, v, w, alpha, beta, gamma)."""
        return np.array([self.axial, self.lateral, self.vertical,
                         self.moment_x, self.moment_y, self.moment_z])


@dataclass(frozen=True)
class RayleighDamping:
    """Rayleigh damping ``D = phi1 M + phi2 K``: phi1 [1/s], phi2 [s]."""

    mass_coefficient: float
    stiffness_coefficient: float

    @classmethod
    def from_ratios(cls, ratio_1: float, omega_1: float, ratio_2: float,
                    omega_2: float) -> RayleighDamping:
        """phi1, phi2 giving damping ratios ``ratio_i`` at ``omega_i`` [rad/s].

        zeta(omega) = phi1 / (2 omega) + phi2 omega / 2, solved at both points.
        """
        require_nonnegative("damping.ratio_1", ratio_1)
        require_nonnegative("damping.ratio_2", ratio_2)
        require_positive("damping.omega_1", omega_1, "rad/s")
        require_positive("damping.omega_2", omega_2, "rad/s")
        if math.isclose(omega_1, omega_2, rel_tol=1e-9):
            raise InputError("damping.omega_2", omega_2, f"different from omega_1 = {omega_1}")
        system = np.array([[0.5 / omega_1, 0.5 * omega_1], [0.5 / omega_2, 0.5 * omega_2]])
        phi1, phi2 = np.linalg.solve(system, [ratio_1, ratio_2])
        return cls(float(phi1), float(phi2))

    def ratio_at(self, omega: float | NDArray) -> float | NDArray:
        """Modal damping ratio zeta(omega) [-]."""
        return self.mass_coefficient / (2.0 * omega) + self.stiffness_coefficient * omega / 2.0


@dataclass(frozen=True)
class RailDeflection:
    """Nodal displacements of a rail, clamp node included.

    ``positions`` [m] has shape (N + 1,); ``displacement`` has shape (N + 1, 6)
    in DOF order (u, v, w [m]; alpha, beta, gamma [rad]).
    """

    positions: NDArray
    displacement: NDArray

    @property
    def axial(self) -> NDArray:
        """u(x) [m]."""
        return self.displacement[:, 0]

    @property
    def lateral(self) -> NDArray:
        """v(x) [m], +y."""
        return self.displacement[:, 1]

    @property
    def vertical(self) -> NDArray:
        """w(x) [m], +z up."""
        return self.displacement[:, 2]

    @property
    def rotation_x(self) -> NDArray:
        """alpha(x), twist [rad]."""
        return self.displacement[:, 3]

    @property
    def rotation_y(self) -> NDArray:
        """beta(x) [rad] (= -dw/dx for a thin beam)."""
        return self.displacement[:, 4]

    @property
    def rotation_z(self) -> NDArray:
        """gamma(x) [rad] (= +dv/dx for a thin beam)."""
        return self.displacement[:, 5]

    def at(self, x: float) -> dict[str, float]:
        """All six displacements at the node at ``x`` [m], by DOF name."""
        node = _node_index(self.positions, x, "x")
        return dict(zip(DOF_NAMES, self.displacement[node].tolist(), strict=True))


@dataclass(frozen=True)
class RailModes:
    """Undamped natural modes, lowest first.

    ``frequencies`` [Hz]; ``shapes`` is a list of :class:`RailDeflection`
    normalised to unit modal mass; ``kinds`` names each mode's dominant
    motion ("lateral", "vertical", "axial" or "torsion").
    """

    frequencies: NDArray
    shapes: list[RailDeflection]
    kinds: list[str]

    @property
    def angular_frequencies(self) -> NDArray:
        """omega [rad/s]."""
        return 2.0 * np.pi * self.frequencies

    def of_kind(self, kind: str, count: int | None = None) -> NDArray:
        """Frequencies [Hz] of the modes of one kind, lowest first."""
        if kind not in MODE_GROUPS:
            raise InputError("kind", kind, f"one of {sorted(MODE_GROUPS)}")
        selected = np.array([f for f, k in zip(self.frequencies, self.kinds, strict=True)
                             if k == kind])
        return selected if count is None else selected[:count]


@dataclass(frozen=True)
class RailTransient:
    """A transient run of the rail alone: ``time`` [s] and the deflection history.

    ``displacement`` and ``velocity`` have shape (n_times, N + 1, 6).
    """

    positions: NDArray
    time: NDArray
    displacement: NDArray
    velocity: NDArray

    def deflection(self, index: int) -> RailDeflection:
        """The deflected shape at sample ``index``."""
        return RailDeflection(self.positions, self.displacement[index])


def _node_index(positions: NDArray, x: float, field: str) -> int:
    """Index of the node at position ``x`` [m], or a clear error naming ``field``."""
    x = require_finite(field, x)
    spacing = positions[1] - positions[0]
    node = int(np.argmin(np.abs(positions - x)))
    if abs(positions[node] - x) > NODE_TOLERANCE * spacing:
        raise InputError(field, x, (f"a node position: a multiple of the element length "
                                    f"{spacing:.6g} m from 0 to {positions[-1]:.6g} m "
                                    f"(nearest node {positions[node]:.6g} m)"))
    return node


class ClampedRail:
    """A rail of ``n_elements`` equal Timoshenko elements, clamped at x = 0.

    Parameters
    ----------
    length:
        Rail length L [m].
    n_elements:
        Number of equal elements N (1 to :data:`MAX_ELEMENTS`).
    section:
        The cross-section and material.
    rotary_inertia:
        Include the rotary inertia of bending in the mass matrix.
    gravity:
        Acceleration of gravity g [m/s^2] for self-weight (acting in -z).

    Shear deformation is set by the section's shear coefficients; use
    ``section.without_shear()`` for the Euler-Bernoulli limit.
    """

    def __init__(self, length: float, n_elements: int, section: RailSection,
                 rotary_inertia: bool = True, gravity: float = STANDARD_GRAVITY) -> None:
        self.length = require_positive("rail.length", length, "m")
        self.n_elements = require_int_range("rail.n_elements", n_elements, 1, MAX_ELEMENTS)
        if not isinstance(section, RailSection):
            raise InputError("rail.section", section, "a RailSection")
        self.section = section
        self.rotary_inertia = bool(rotary_inertia)
        self.gravity = require_nonnegative("rail.gravity", gravity, "m/s^2")

    # -- geometry and DOF layout -------------------------------------------------
    @property
    def element_length(self) -> float:
        """l = L / N [m]."""
        return self.length / self.n_elements

    @property
    def n_dofs(self) -> int:
        """6 N free DOFs (clamp removed), plus any the heel leaves free
        (:attr:`heel_dofs`)."""
        return DOFS_PER_NODE * self.n_elements + len(self.heel_dofs)

    #: Whether the rail alone can move without strain (a pinned heel): its stiffness is
    #: then singular, and a model that inverts it (the Ritz rail) refuses it.
    is_mechanism: bool = False

    #: Offsets (0..5: u, v, w, alpha, beta, gamma) of the DOFs of node 0 that stay free,
    #: after the 6 N of nodes 1..N in the free DOF vector: none for a clamp.
    heel_dofs: tuple[int, ...] = ()

    @cached_property
    def kept_dofs(self) -> NDArray:
        """Where each free DOF sits in the full vector of 6 (N + 1) DOFs: nodes 1..N in
        order, then the heel's free DOFs (so a free DOF's index is the same for any heel)."""
        return np.concatenate([np.arange(DOFS_PER_NODE, DOFS_PER_NODE * (self.n_elements + 1)),
                               np.asarray(self.heel_dofs, dtype=int)])

    @cached_property
    def element_sections(self) -> tuple[RailSection, ...]:
        """The section of each element, heel to tip: the one section of a prismatic rail."""
        return (self.section,) * self.n_elements

    @cached_property
    def positions(self) -> NDArray:
        """Node positions x_k = k l [m], k = 0..N (node 0 is the clamp)."""
        return np.linspace(0.0, self.length, self.n_elements + 1)

    def node_at(self, x: float, field: str = "x") -> int:
        """Index (1..N) of the node at ``x`` [m]; an error if ``x`` is not a free node."""
        node = _node_index(self.positions, x, field)
        if node == 0:
            raise InputError(field, x, f"a free node position in (0, {self.length:.6g}] m: "
                                       "x = 0 is the heel")
        return node

    def dof(self, node: int, name: str) -> int:
        """Index in the free DOF vector of DOF ``name`` (u, v, w, alpha, beta, gamma)."""
        require_int_range("node", node, 1, self.n_elements)
        if name not in DOF_NAMES:
            raise InputError("dof", name, f"one of {DOF_NAMES}")
        return DOFS_PER_NODE * (node - 1) + DOF_NAMES.index(name)

    # -- matrices ----------------------------------------------------------------
    def _section_matrices(self, s: RailSection) -> tuple[NDArray, NDArray]:
        """(stiffness, mass) of one element of section ``s`` (12 x 12 each)."""
        l = self.element_length
        stiffness = element_stiffness(l, s.youngs_modulus, s.shear_modulus, s.area,
                                      s.inertia_vertical, s.inertia_lateral,
                                      s.torsion_constant, s.shear_area_lateral,
                                      s.shear_area_vertical)
        phi_y = shear_parameter(l, s.youngs_modulus, s.inertia_lateral, s.shear_modulus,
                                s.shear_area_lateral)
        phi_z = shear_parameter(l, s.youngs_modulus, s.inertia_vertical, s.shear_modulus,
                                s.shear_area_vertical)
        mass = element_mass(l, s.density, s.area, s.inertia_vertical, s.inertia_lateral,
                            s.polar_inertia, phi_y, phi_z, rotary_inertia=self.rotary_inertia)
        return stiffness, mass

    @cached_property
    def _element_matrices(self) -> tuple[NDArray, NDArray]:
        """(N, 12, 12) stiffness and mass matrices of the elements, heel to tip."""
        distinct = {id(s): self._section_matrices(s) for s in self.element_sections}
        pairs = [distinct[id(s)] for s in self.element_sections]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def _assemble(self, element_matrices: NDArray) -> sp.csc_matrix:
        """Sum the element matrices (N, 12, 12) over the rail and keep the free DOFs
        (:attr:`kept_dofs`)."""
        n_full = DOFS_PER_NODE * (self.n_elements + 1)
        local = np.arange(12)
        rows, cols, values = [], [], []
        for element in range(self.n_elements):
            dofs = DOFS_PER_NODE * element + local
            rows.append(np.repeat(dofs, 12))
            cols.append(np.tile(dofs, 12))
            values.append(element_matrices[element].ravel())
        full = sp.coo_matrix((np.concatenate(values), (np.concatenate(rows),
                                                       np.concatenate(cols))),
                             shape=(n_full, n_full)).tocsc()
        kept = self.kept_dofs
        return full[kept][:, kept].tocsc()

    def heel_stiffness(self) -> sp.csc_matrix:
        """Stiffness the heel adds on the free DOFs (none for a clamp)."""
        return sp.csc_matrix((self.n_dofs, self.n_dofs))

    @cached_property
    def stiffness_matrix(self) -> sp.csc_matrix:
        """Global stiffness K (n_dofs square, sparse) [N/m, N, N m]: the elements' and
        the heel's."""
        stiffness = self._assemble(self._element_matrices[0])
        heel = self.heel_stiffness()
        # (added only where there is one: a sum drops the explicit zeros of the assembled
        # matrix, which reorders SuperLU's factorisation and moves results by round-off)
        return (stiffness + heel).tocsc() if heel.nnz else stiffness

    @cached_property
    def mass_matrix(self) -> sp.csc_matrix:
        """Global consistent mass M (n_dofs square, sparse) [kg, kg m, kg m^2]."""
        return self._assemble(self._element_matrices[1])

    def damping_matrix(self, damping: RayleighDamping | ModalDamping) -> sp.csc_matrix:
        """Rayleigh damping D = phi1 M + phi2 K, or constant modal damping
        D = M Phi diag(2 zeta omega) Phi^T M over all n_dofs modes (dense eigenproblem)."""
        if isinstance(damping, ModalDamping):
            mass = self.mass_matrix.toarray()
            eigenvalues, shapes = la.eigh(self.stiffness_matrix.toarray(), mass)
            omega = np.sqrt(np.abs(eigenvalues))
            return sp.csc_matrix(modal_damping_matrix(mass, shapes, omega,
                                                      damping.ratio_at(omega)))
        return (damping.mass_coefficient * self.mass_matrix
                + damping.stiffness_coefficient * self.stiffness_matrix).tocsc()

    def rayleigh_damping(self, ratio_lateral: float = 0.02,
                         ratio_vertical: float = 0.02) -> RayleighDamping:
        """Rayleigh damping with the given ratios at the 1st lateral and 1st vertical modes."""
        self._stands("a Rayleigh fit to its first modes")
        modes = self.modes(count=6)
        omega_lateral = 2.0 * np.pi * modes.of_kind("lateral", 1)[0]
        omega_vertical = 2.0 * np.pi * modes.of_kind("vertical", 1)[0]
        return RayleighDamping.from_ratios(ratio_lateral, omega_lateral,
                                           ratio_vertical, omega_vertical)

    # -- loads -------------------------------------------------------------------
    def self_weight_vector(self) -> NDArray:
        """Consistent nodal loads of self-weight, q = -m g in z (each element's own m)
        [N, N m]."""
        full = np.zeros(DOFS_PER_NODE * (self.n_elements + 1))
        for element, section in enumerate(self.element_sections):
            element_load = uniform_load_vector(self.element_length, 0.0,
                                               -section.mass_per_length * self.gravity)
            full[DOFS_PER_NODE * element:DOFS_PER_NODE * element + 12] += element_load
        return full[self.kept_dofs]

    def load_vector(self, forces: Iterable[PointForce] = (),
                    self_weight: bool = False) -> NDArray:
        """Global load vector of point forces at nodes, plus self-weight if asked."""
        load = self.self_weight_vector() if self_weight else np.zeros(self.n_dofs)
        for index, force in enumerate(forces):
            if not isinstance(force, PointForce):
                raise InputError(f"forces[{index}]", force, "a PointForce")
            node = self.node_at(force.x, field=f"forces[{index}].x")
            start = DOFS_PER_NODE * (node - 1)
            load[start:start + DOFS_PER_NODE] += force.components()
        return load

    # -- analyses ----------------------------------------------------------------
    @cached_property
    def _stiffness_factor(self) -> spla.SuperLU:
        return spla.splu(self.stiffness_matrix)

    def to_full(self, free_dofs: NDArray) -> NDArray:
        """Free-DOF vectors (..., n_dofs) as nodal arrays (..., N + 1, 6), the heel's
        held DOFs zero."""
        free_dofs = np.asarray(free_dofs, dtype=float)
        full = np.zeros(free_dofs.shape[:-1] + (DOFS_PER_NODE * (self.n_elements + 1),))
        full[..., self.kept_dofs] = free_dofs
        return full.reshape(free_dofs.shape[:-1] + (self.n_elements + 1, DOFS_PER_NODE))

    def deflection_from_vector(self, free_dofs: NDArray) -> RailDeflection:
        """Wrap a free-DOF vector (n_dofs,) as a :class:`RailDeflection` with the heel."""
        return RailDeflection(self.positions, self.to_full(free_dofs))

    def _stands(self, what: str) -> None:
        """Refuse ``what`` (an analysis that inverts K) on a rail that is a mechanism."""
        if self.is_mechanism:
            raise InputError("heel.kind", "pin",
                             f"clamp or spring for {what}: a pinned blade alone turns "
                             "freely about its heel (its stiffness is singular)")

    def static(self, forces: Iterable[PointForce] = (),
               self_weight: bool = False) -> RailDeflection:
        """Static deflection K u = F under point forces (and self-weight if asked)."""
        self._stands("statics")
        load = self.load_vector(forces, self_weight)
        return self.deflection_from_vector(self._stiffness_factor.solve(load))

    def modes(self, count: int = 12) -> RailModes:
        """The ``count`` lowest undamped modes of K phi = omega^2 M phi."""
        count = require_int_range("modes.count", count, 1, self.n_dofs)
        if self.n_dofs <= DENSE_EIGEN_LIMIT:
            eigenvalues, vectors = la.eigh(self.stiffness_matrix.toarray(),
                                           self.mass_matrix.toarray(),
                                           subset_by_index=(0, count - 1))
        else:
            eigenvalues, vectors = spla.eigsh(self.stiffness_matrix, k=count,
                                              M=self.mass_matrix, sigma=0.0, which="LM")
            order = np.argsort(eigenvalues)
            eigenvalues, vectors = eigenvalues[order], vectors[:, order]
        # Rayleigh quotients of the eigenvectors: their error is the square of
        # the vectors' error, which removes the solver's round-off on fine meshes.
        stiffness_products = np.einsum("ij,ij->j", vectors, self.stiffness_matrix @ vectors)
        mass_products = np.einsum("ij,ij->j", vectors, self.mass_matrix @ vectors)
        eigenvalues = stiffness_products / mass_products
        frequencies = np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2.0 * np.pi)
        kinds = [self._mode_kind(vectors[:, i]) for i in range(count)]
        shapes = [self.deflection_from_vector(vectors[:, i]) for i in range(count)]
        return RailModes(frequencies, shapes, kinds)

    def _mode_kind(self, vector: NDArray) -> str:
        """Name of the DOF group holding most of the mode's kinetic energy."""
        mass = self.mass_matrix
        offsets = self.kept_dofs % DOFS_PER_NODE
        energies = {}
        for kind, local in MODE_GROUPS.items():
            part = np.where(np.isin(offsets, local), vector, 0.0)
            energies[kind] = float(part @ (mass @ part))
        return max(energies, key=energies.__getitem__)

    def transient(self, duration: float, time_step: float,
                  forces: Sequence[PointForce] = (), self_weight: bool = False,
                  load_history: Callable[[float], NDArray] | None = None,
                  damping: RayleighDamping | ModalDamping | None = None,
                  initial: RailDeflection | None = None,
                  record_every: int = 1) -> RailTransient:
        """Transient response of the rail alone (Newmark average acceleration).

        The load is the point forces and self-weight, applied suddenly at
        t = 0 and held, plus ``load_history(t)`` (a free-DOF vector) if
        given.  ``damping`` defaults to none (undamped).  The rail starts at
        rest, undeformed or in the shape ``initial``.
        """
        duration = require_positive("transient.duration", duration, "s")
        time_step = require_positive("transient.time_step", time_step, "s")
        n_steps = max(1, round(duration / time_step))
        constant_load = self.load_vector(forces, self_weight)
        if load_history is None:
            load: Callable[[float], NDArray] | NDArray = constant_load
        else:
            def load(t: float) -> NDArray:
                return constant_load + load_history(t)
        damping_matrix = (self.damping_matrix(damping) if damping is not None
                          else sp.csc_matrix((self.n_dofs, self.n_dofs)))
        u0 = (np.zeros(self.n_dofs) if initial is None
              else initial.displacement.ravel()[self.kept_dofs])
        history = newmark_linear(self.mass_matrix, damping_matrix, self.stiffness_matrix,
                                 load, u0, np.zeros(self.n_dofs), time_step, n_steps,
                                 record_every=record_every)
        return RailTransient(self.positions, history.time, self.to_full(history.displacement),
                             self.to_full(history.velocity))
