"""Modal form of a clamped rail, for coupling to actuators.

Loads on the switch rails act at bearer nodes, in y and z, through the
centroid: they never excite axial or torsional motion, so only the bending
DOFs (v, gamma, w, beta) are kept.  With mass-normalised shapes Phi the
rail becomes

    q'' + 2 zeta_k omega_k q' + omega_k^2 q = Phi_p^T f_p + Phi^T F_gravity,

with port displacements ``y_p = Phi_p q`` at the bearer nodes.  Both damping
laws of :mod:`switchtwin.rail.damping` are diagonal in these coordinates:
Rayleigh gives zeta_k = phi1 / (2 omega_k) + phi2 omega_k / 2, constant modal
damping the ratio asked for (one for all modes, or one per mode of the basis).

Two bases:

- ``full``: every bending mode of the FE rail (4 N modes).  Exactly the FE
  model, restricted to the loaded planes.
- ``reduced``: a Ritz basis of the static shapes for unit loads at every port
  and for self-weight, plus the lowest bending modes, made M- and
  K-orthogonal.  The static response to any port loads plus self-weight is
  exact (it lies in the basis); the lowest modes are those of the FE rail to
  the accuracy the tests state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from numpy.typing import NDArray

from switchtwin.errors import InputError, require_int_range
from switchtwin.rail.clamped import ClampedRail, RayleighDamping
from switchtwin.rail.damping import ModalDamping
from switchtwin.rail.element import DOFS_PER_NODE

#: Offsets of the bending DOFs within a node: v, w, beta, gamma.
LATERAL, VERTICAL = 1, 2
BENDING_OFFSETS = (1, 2, 4, 5)


@dataclass(frozen=True)
class ModalRail:
    """A rail in modal coordinates, with shapes at its bearer nodes ("ports").

    Attributes
    ----------
    omega: natural frequencies omega_k [rad/s], (n_modes,)
    damping_ratio: zeta_k [-], (n_modes,)
    port_nodes: FE node index (1..N) of each port, (n_ports,)
    lateral_shapes, vertical_shapes: v and w of each mode at each port node,
        (n_ports, n_modes) [m per unit modal coordinate]
    gravity_load: Phi^T F_gravity [N per unit modal coordinate], (n_modes,)
    node_lateral, node_vertical: v and w of each mode at every node, clamp
        included, (N + 1, n_modes), for deflection profiles
    positions: node positions [m], (N + 1,)
    """

    omega: NDArray
    damping_ratio: NDArray
    port_nodes: NDArray
    lateral_shapes: NDArray
    vertical_shapes: NDArray
    gravity_load: NDArray
    node_lateral: NDArray
    node_vertical: NDArray
    positions: NDArray

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    @property
    def n_ports(self) -> int:
        return int(self.port_nodes.size)

    def port_flexibility(self) -> tuple[NDArray, NDArray]:
        """Static flexibility between ports, lateral and vertical [m/N], (n_ports, n_ports)."""
        inverse_stiffness = 1.0 / self.omega**2
        return ((self.lateral_shapes * inverse_stiffness) @ self.lateral_shapes.T,
                (self.vertical_shapes * inverse_stiffness) @ self.vertical_shapes.T)

    def static_modal(self, lateral_forces: NDArray, vertical_forces: NDArray,
                     self_weight: bool = True) -> NDArray:
        """Static modal coordinates under port forces [N] (and self-weight)."""
        load = self.lateral_shapes.T @ lateral_forces + self.vertical_shapes.T @ vertical_forces
        if self_weight:
            load = load + self.gravity_load
        return load / self.omega**2

    @classmethod
    def full(cls, rail: ClampedRail, port_nodes: list[int],
             damping: RayleighDamping | ModalDamping) -> ModalRail:
        """All bending modes of the FE rail."""
        stiffness, mass, dofs = _bending_matrices(rail)
        eigenvalues, vectors = la.eigh(stiffness, mass)
        return cls._build(rail, port_nodes, damping, eigenvalues, vectors, dofs)

    @classmethod
    def reduced(cls, rail: ClampedRail, port_nodes: list[int],
                damping: RayleighDamping | ModalDamping, low_modes: int) -> ModalRail:
        """Ritz basis: static shapes for port loads and self-weight, plus ``low_modes``
        lowest bending modes (lateral and vertical together)."""
        low_modes = require_int_range("model.low_modes", low_modes, 0, 4 * rail.n_elements)
        stiffness, mass, dofs = _bending_matrices(rail)
        columns = []
        for node in port_nodes:
            for offset in (LATERAL, VERTICAL):
                load = np.zeros(dofs.size)
                load[np.searchsorted(dofs, DOFS_PER_NODE * (node - 1) + offset)] = 1.0
                columns.append(load)
        columns.append(rail.self_weight_vector()[dofs])
        static = la.solve(stiffness, np.array(columns).T, assume_a="pos")
        basis = [static]
        if low_modes:
            _, vectors = la.eigh(stiffness, mass, subset_by_index=(0, low_modes - 1))
            basis.append(vectors)
        ritz = np.hstack(basis)
        # Orthonormalise (drop dependent directions), then diagonalise the reduced problem.
        q, r = np.linalg.qr(ritz)
        keep = np.abs(np.diag(r)) > 1e-10 * np.abs(np.diag(r)).max()
        ritz = q[:, keep]
        eigenvalues, reduced_vectors = la.eigh(ritz.T @ stiffness @ ritz, ritz.T @ mass @ ritz)
        return cls._build(rail, port_nodes, damping, eigenvalues, ritz @ reduced_vectors, dofs)

    @classmethod
    def _build(cls, rail: ClampedRail, port_nodes: list[int],
               damping: RayleighDamping | ModalDamping,
               eigenvalues: NDArray, vectors: NDArray, dofs: NDArray) -> ModalRail:
        nodes = np.array(port_nodes, dtype=int)
        if nodes.size == 0 or nodes.min() < 1 or nodes.max() > rail.n_elements:
            raise InputError("port_nodes", port_nodes, f"nodes from 1 to {rail.n_elements}")
        omega = np.sqrt(eigenvalues)
        full_vectors = np.zeros((rail.n_dofs, vectors.shape[1]))
        full_vectors[dofs] = vectors
        per_node = rail.to_full(full_vectors.T)            # (modes, N + 1, 6), the heel's too
        node_lateral = np.ascontiguousarray(per_node[:, :, LATERAL].T)
        node_vertical = np.ascontiguousarray(per_node[:, :, VERTICAL].T)
        gravity = full_vectors.T @ rail.self_weight_vector()
        return cls(omega=omega, damping_ratio=np.asarray(damping.ratio_at(omega), dtype=float),
                   port_nodes=nodes, lateral_shapes=node_lateral[nodes],
                   vertical_shapes=node_vertical[nodes], gravity_load=gravity,
                   node_lateral=node_lateral, node_vertical=node_vertical,
                   positions=rail.positions.copy())


def _bending_matrices(rail: ClampedRail) -> tuple[NDArray, NDArray, NDArray]:
    """Dense K and M restricted to the bending DOFs, and the DOF indices kept."""
    if rail.is_mechanism:
        raise InputError("heel.kind", "pin", "clamp or spring for a modal rail: a pinned "
                         "blade alone turns freely about its heel (its stiffness is "
                         "singular), so it has no static shapes")
    dofs = np.flatnonzero(np.isin(rail.kept_dofs % DOFS_PER_NODE, BENDING_OFFSETS))
    stiffness = rail.stiffness_matrix[dofs][:, dofs].toarray()
    mass = rail.mass_matrix[dofs][:, dofs].toarray()
    return stiffness, mass, dofs
