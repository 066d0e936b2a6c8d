"""Assembly: a design's topology turned into bodies, ports, parts and their connectivity.

The assembly knows no physics.  From a :class:`~switchtwin.design.Design` it makes

- one **body** per rail (its clamped FE rail reduced to a modal or Ritz basis with
  shapes at the rail's ports);
- the **ports**: the nodes where something attaches (every bearer the rail is on, then
  every sleeper support under it, every stretcher bar on it, then its stock-rail
  contact nodes), each with its two directions y and z;
- the **drive units** (a drive per cam, with its cascade when compiled);
- the **connectors** on ports: each cam's pin contact (its law from the design),
  a deck under each bearer node, a hopper link between the rails at each bearer, a
  sleeper support (:mod:`switchtwin.parts.support`) under each support's rail nodes,
  a stretcher bar (:mod:`switchtwin.parts.stretcher_bar`) between its two rails' nodes,
  a stock-rail contact (:mod:`switchtwin.parts.stock_rail`) at each such node;

and the index arrays that say which ports and drives each connector touches,
from which :mod:`switchtwin.equations` computes the switch and the fast path's
structured solve takes its coupling pattern.  It also finds a mirror symmetry
(two identical rails whose parts pair up exactly), so that a symmetric run can
be integrated on its half.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from switchtwin.control.cascade import PACKED_GAINS, CascadeGains, packed_gains
from switchtwin.design import Design
from switchtwin.equations import (
    CAM_AY,
    CAM_AZ,
    CAM_CLEARANCE,
    CONNECTOR_KINDS,
    LAW_,
    N_CONNECTOR_PARAMETERS,
    UNIT_STATES,
    Packed,
)
from switchtwin.parts.drive import N_UNIT_PACKED
from switchtwin.parts.drive import PACKED as DRIVE_PACKED
from switchtwin.parts.drive import DriveParameters
from switchtwin.rail.clamped import ClampedRail
from switchtwin.rail.modal import ModalRail


@dataclass(frozen=True)
class Body:
    """A rail: its name, FE model, modal basis and ports (FE node and site of each: the
    bearers on the rail, then its sleeper supports)."""

    name: str
    fe_rail: ClampedRail
    modal: ModalRail
    port_nodes: tuple[int, ...]
    port_sites: tuple[str, ...]


@dataclass(frozen=True)
class Unit:
    """A drive unit: name (e.g. "B1M1"), bearer, rail its cam acts on, parameters, and its
    cam: lateral and vertical radii and clearance [m]."""

    name: str
    bearer: str
    rail: str
    parameters: DriveParameters
    cam_lateral_radius: float
    cam_vertical_radius: float
    cam_clearance: float


@dataclass(frozen=True)
class Connector:
    """A stateless part on ports: its kind, a label, port indices, drive index (-1: none)
    and its parameter row."""

    kind: str
    label: str
    ports: tuple[int, ...]
    drive: int
    parameters: tuple[float, ...]


@dataclass(frozen=True)
class Port:
    """Rail index, FE node and site (a bearer's or a support's name) of a port; its dofs
    are 2 p (y) and 2 p + 1 (z)."""

    rail: int
    node: int
    bearer: str


@functools.lru_cache(maxsize=64)
def _rail_body(rail, positions: tuple[float, ...], basis: str, low_modes: int):
    """(FE rail, modal basis, port nodes) of a rail design with bearers at ``positions``
    [m].  Kept across assemblies: a sweep that changes cams, drives or controllers, or
    a batch of scenarios, reuses the rail's eigen-solutions (both are immutable)."""
    fe_rail = rail.build()
    damping = rail.damping.build(fe_rail)
    nodes = tuple(fe_rail.node_at(x) for x in positions)
    if basis == "full":
        modal = ModalRail.full(fe_rail, list(nodes), damping)
    else:
        modal = ModalRail.reduced(fe_rail, list(nodes), damping, low_modes)
    return fe_rail, modal, nodes


class Assembly:
    """The switch assembled from a design (see the module docstring).

    ``cascade_gains``: the compiled cascade's gains per drive (None: the controller is
    outside the compiled equations and the units have their five drive states only).
    ``command``: (steps (n, 2) of (time [s], angle [rad]), shaping duration [s],
    initial angle [rad]) of the compiled command.  ``n_external``: controller states
    that live after the units (a controller outside).
    """

    def __init__(self, design: Design, cascade_gains: CascadeGains | None = None,
                 command: tuple[NDArray, float, float] | None = None,
                 rail_basis: str | None = None, n_external: int = 0) -> None:
        self.design = design
        self.rail_basis = rail_basis or design.model.rail_basis
        built: dict = {}
        self.bodies = tuple(self._body(spec, built) for spec in design.rails)
        rail_index = {body.name: r for r, body in enumerate(self.bodies)}
        self.ports: list[Port] = []
        port_of: dict[tuple[str, str], int] = {}
        for r, body in enumerate(self.bodies):
            for node, site in zip(body.port_nodes, body.port_sites, strict=True):
                port_of[(body.name, site)] = len(self.ports)
                self.ports.append(Port(r, node, site))
        self.units = tuple(
            Unit(spec.name, spec.bearer, spec.rail, design.drive_parameters(spec),
                 *design.cam_radii(spec), design.cam_clearance)
            for spec in design.drives)
        self.connectors: list[Connector] = []
        for d, unit in enumerate(self.units):
            # Each drive's crank pin on its rail node: a cam's in its hopper (the design's
            # contact law), or a point machine's on its drive rod (which lifts nothing).
            rod = design.bearer(unit.bearer).mechanism == "drive-rod"
            law = design.drive_rod if rod else design.contact
            row = [0.0] * N_CONNECTOR_PARAMETERS
            row[CAM_AY], row[CAM_AZ] = unit.cam_lateral_radius, unit.cam_vertical_radius
            row[CAM_CLEARANCE] = 0.0 if rod else unit.cam_clearance
            row[LAW_:LAW_ + len(law.parameters())] = law.parameters()
            self.connectors.append(Connector(law.name, f"{unit.name} pin",
                                             (port_of[(unit.rail, unit.bearer)],), d,
                                             tuple(row)))
        for bearer in design.bearers:
            if bearer.deck:
                for rail in bearer.rails:
                    self.connectors.append(Connector(
                        "deck", f"{bearer.name} deck {rail}", (port_of[(rail, bearer.name)],),
                        -1, _row(design.deck.parameters())))
            if bearer.hopper:
                for first, second in zip(bearer.rails[:-1], bearer.rails[1:], strict=True):
                    self.connectors.append(Connector(
                        "hopper", f"{bearer.name} hopper {first}-{second}",
                        (port_of[(first, bearer.name)], port_of[(second, bearer.name)]), -1,
                        _row(design.hopper.parameters())))
        for site in design.supports:
            for rail in site.rails:
                self.connectors.append(Connector(
                    "support", f"{site.name} {rail}", (port_of[(rail, site.name)],), -1,
                    _row(site.law.parameters())))
        for site in design.stock_rail_contacts:
            (rail,) = site.rails
            self.connectors.append(Connector(
                "stock-rail", f"{site.name} {rail}", (port_of[(rail, site.name)],), -1,
                _row(site.law.parameters())))
        for bar in design.stretcher_bars:
            first, second = bar.rails
            self.connectors.append(Connector(
                "stretcher-bar", f"{bar.name} {first}-{second}",
                (port_of[(first, bar.name)], port_of[(second, bar.name)]), -1,
                _row(bar.law.parameters())))
        for site in design.back_drives:
            (rail,) = site.rails
            self.connectors.append(Connector(
                "back-drive", f"{site.name} {rail}",
                (port_of[(rail, site.driving)], port_of[(rail, site.name)]), -1,
                _row(site.law.parameters())))
        self.rail_index = rail_index
        self.port_of = port_of
        self.cascade_gains = cascade_gains
        self.command = command
        self.n_external = n_external
        self.unit_size = 8 if cascade_gains is not None else 5
        self._layout()
        self.mirror = self._find_mirror()
        self.packed = self._pack()

    # -- bodies and layout --------------------------------------------------------------------
    def _body(self, spec, built: dict) -> Body:
        """Rail ``spec`` as a body; identical rails with identical ports share one FE model
        and basis (``built``: what this assembly made already)."""
        design = self.design
        sites = ([b for b in design.bearers if spec.name in b.rails]
                 + [s for s in design.supports if spec.name in s.rails]
                 + [s for s in design.stretcher_bars if spec.name in s.rails]
                 + [s for s in design.stock_rail_contacts if spec.name in s.rails]
                 + [s for s in design.back_drives if spec.name in s.rails])
        key = (spec.rail, tuple(site.position for site in sites), self.rail_basis,
               design.model.low_modes)
        if key not in built:
            built[key] = _rail_body(*key)
        fe_rail, modal, nodes = built[key]
        return Body(spec.name, fe_rail, modal, nodes, tuple(site.name for site in sites))

    def _layout(self) -> None:
        """State indices: each rail's q then q', then each unit's states, then any
        controller states outside."""
        index = 0
        self.rail_q: list[slice] = []
        self.rail_v: list[slice] = []
        for body in self.bodies:
            n = body.modal.n_modes
            self.rail_q.append(slice(index, index + n))
            self.rail_v.append(slice(index + n, index + 2 * n))
            index += 2 * n
        self.unit_state = np.full((len(self.units), 8), -1, dtype=np.int64)
        self.unit_state[:, :5] = index + 5 * np.arange(len(self.units))[:, None] + np.arange(5)
        index += 5 * len(self.units)
        if self.unit_size == 8:
            self.unit_state[:, 5:] = (index + 3 * np.arange(len(self.units))[:, None]
                                      + np.arange(3))
            index += 3 * len(self.units)
        # The windings' temperatures, of the drives with a thermal model.
        self.unit_heat = np.full(len(self.units), -1, dtype=np.int64)
        for d, unit in enumerate(self.units):
            if unit.parameters.thermal:
                self.unit_heat[d] = index
                index += 1
        self.controller = slice(index, index + self.n_external)
        self.n_states = index + self.n_external

    def state_names(self) -> list[str]:
        """A name for every state, in order."""
        names = [""] * self.n_states
        for body, q, v in zip(self.bodies, self.rail_q, self.rail_v, strict=True):
            for k, (i, j) in enumerate(zip(range(q.start, q.stop), range(v.start, v.stop),
                                           strict=True)):
                names[i], names[j] = f"rail{body.name}.q{k}", f"rail{body.name}.q{k}_rate"
        for unit, states, heat in zip(self.units, self.unit_state, self.unit_heat,
                                      strict=True):
            for name, index in zip(UNIT_STATES, states, strict=True):
                if index >= 0:
                    names[index] = f"{unit.name}.{name}"
            if heat >= 0:
                names[heat] = f"{unit.name}.winding_temperature"
        for k in range(self.n_external):
            names[self.controller.start + k] = f"controller.{k}"
        return names

    @property
    def drive_names(self) -> tuple[str, ...]:
        return tuple(unit.name for unit in self.units)

    @property
    def n_dofs(self) -> int:
        return 2 * len(self.ports)

    # -- symmetry ------------------------------------------------------------------------------
    def _find_mirror(self) -> dict | None:
        """A mirror symmetry exchanging two identical rails, if the parts pair up exactly:
        {"rail": (r0, r1), "port": map, "unit": map, "connector": map} (None: none)."""
        if len(self.bodies) != 2:
            return None
        a, b = self.bodies
        if a.port_nodes != b.port_nodes or a.port_sites != b.port_sites:
            return None
        for name in ("omega", "damping_ratio", "lateral_shapes", "vertical_shapes",
                     "gravity_load"):
            if not np.array_equal(getattr(a.modal, name), getattr(b.modal, name)):
                return None
        port_map = {}
        for p, port in enumerate(self.ports):
            other = self.bodies[1 - port.rail].name
            port_map[p] = self.port_of[(other, port.bearer)]
        unit_map = {}
        for d, unit in enumerate(self.units):
            other = self.bodies[1 - self.rail_index[unit.rail]].name
            match = [e for e, u in enumerate(self.units)
                     if u.bearer == unit.bearer and u.rail == other]
            if len(match) != 1:
                return None
            twin = self.units[match[0]]
            if (twin.parameters, twin.cam_lateral_radius, twin.cam_vertical_radius) != (
                    unit.parameters, unit.cam_lateral_radius, unit.cam_vertical_radius):
                return None
            unit_map[d] = match[0]
        connector_map = {}
        for c, con in enumerate(self.connectors):
            ports = tuple(port_map[p] for p in con.ports)
            drive = unit_map[con.drive] if con.drive >= 0 else -1
            match = [e for e, other in enumerate(self.connectors)
                     if other.kind == con.kind and other.drive == drive
                     and other.parameters == con.parameters
                     and (other.ports == ports
                          or (con.kind in ("hopper", "stretcher-bar")
                              and other.ports == ports[::-1]))]
            if len(match) != 1:
                return None
            connector_map[c] = match[0]
        return {"rail": (0, 1), "port": port_map, "unit": unit_map,
                "connector": connector_map}

    def _lock_contacts(self, unit: Unit) -> tuple[float, float]:
        """The connector indices of the stock-rail contacts whose gaps ``unit``'s lock reads
        at the low and the high end of its travel (-1: none)."""
        names = self.design.bearer(unit.bearer).lock_contacts
        if not names:
            return (-1.0, -1.0)
        labels = {con.label: c for c, con in enumerate(self.connectors)}
        sites = {site.name: site for site in self.design.stock_rail_contacts}
        return tuple(float(labels[f"{name} {sites[name].rails[0]}"]) for name in names)

    # -- packing ---------------------------------------------------------------------------------
    def _pack(self) -> Packed:
        bodies = self.bodies
        n_modes = [body.modal.n_modes for body in bodies]
        first = np.concatenate([[0], np.cumsum(n_modes)[:-1]]).astype(np.int64)
        modal = [body.modal for body in bodies]
        omega2 = np.concatenate([m.omega**2 for m in modal])
        damping = np.concatenate([2.0 * m.damping_ratio * m.omega for m in modal])
        gravity = np.concatenate([np.asarray(m.gravity_load, dtype=float) for m in modal])
        mode_q = np.concatenate([np.arange(q.start, q.stop) for q in self.rail_q])
        mode_v = np.concatenate([np.arange(v.start, v.stop) for v in self.rail_v])
        n_dofs = self.n_dofs
        shape = np.zeros((n_dofs, max(n_modes)))
        dof_rail = np.empty(n_dofs, dtype=np.int64)
        rail_dofs = np.zeros((len(bodies), 2), dtype=np.int64)
        for p, port in enumerate(self.ports):
            body = bodies[port.rail]
            k = body.port_nodes.index(port.node)
            n = body.modal.n_modes
            shape[2 * p, :n] = body.modal.lateral_shapes[k]
            shape[2 * p + 1, :n] = body.modal.vertical_shapes[k]
            dof_rail[2 * p:2 * p + 2] = port.rail
        for r in range(len(bodies)):
            dofs = np.nonzero(dof_rail == r)[0]
            rail_dofs[r] = dofs[0], dofs.size
        con_kind = np.array([CONNECTOR_KINDS[c.kind] for c in self.connectors], dtype=np.int64)
        con_port = np.full((len(self.connectors), 2), -1, dtype=np.int64)
        for c, con in enumerate(self.connectors):
            con_port[c, :len(con.ports)] = con.ports
        con_drive = np.array([c.drive for c in self.connectors], dtype=np.int64)
        con_par = np.array([c.parameters for c in self.connectors], dtype=float)
        drive_par = np.array([u.parameters.packed() + self._lock_contacts(u)
                              for u in self.units], dtype=float).reshape(-1, N_UNIT_PACKED)
        assert drive_par.shape[1] == len(DRIVE_PACKED) + 2
        gains = (packed_gains(self.cascade_gains, self.design.drive.supply_voltage)
                 if self.cascade_gains is not None else (0.0,) * len(PACKED_GAINS))
        gain_par = np.tile(np.array(gains, dtype=float), (len(self.units), 1))
        unit_con = [[c for c, con in enumerate(self.connectors) if con.drive == d]
                    for d in range(len(self.units))]
        pointer = np.concatenate([[0], np.cumsum([len(u) for u in unit_con])]).astype(np.int64)
        flat = np.array([c for group in unit_con for c in group], dtype=np.int64)
        pairs = set()
        for con in self.connectors:
            dofs = [2 * p + a for p in con.ports for a in _axes(con.kind)]
            pairs.update((i, j) for i in dofs for j in dofs)
        for group in unit_con:
            dofs = [2 * p + a for c in group for p in self.connectors[c].ports
                    for a in _axes(self.connectors[c].kind)]
            pairs.update((i, j) for i in dofs for j in dofs)
        pairs = sorted(pairs)
        rail_active = np.ones(len(bodies), dtype=np.int64)
        unit_active = np.ones(len(self.units), dtype=np.int64)
        con_active = np.ones(len(self.connectors), dtype=np.int64)
        dof_fold = np.arange(n_dofs, dtype=np.int64)
        unit_fold = np.arange(len(self.units), dtype=np.int64)
        mirror_src, mirror_dst = [], []
        if self.mirror is not None:
            rep, other = self.mirror["rail"]
            rail_active[other] = 0
            for p, port in enumerate(self.ports):
                if port.rail == other:
                    twin = self.mirror["port"][p]
                    dof_fold[2 * p:2 * p + 2] = 2 * twin, 2 * twin + 1
            for d, unit in enumerate(self.units):
                if self.rail_index[unit.rail] == other:
                    unit_active[d] = 0
                    twin = self.mirror["unit"][d]
                    unit_fold[d] = twin
                    for k in range(self.unit_size):
                        mirror_src.append(self.unit_state[twin, k])
                        mirror_dst.append(self.unit_state[d, k])
                    if self.unit_heat[d] >= 0:
                        mirror_src.append(self.unit_heat[twin])
                        mirror_dst.append(self.unit_heat[d])
            for c, con in enumerate(self.connectors):
                on_rep = any(self.ports[p].rail == rep for p in con.ports)
                con_active[c] = int(on_rep or (con.drive >= 0 and unit_active[con.drive]))
            for q, q_twin in ((self.rail_q[other], self.rail_q[rep]),
                              (self.rail_v[other], self.rail_v[rep])):
                mirror_src += list(range(q_twin.start, q_twin.stop))
                mirror_dst += list(range(q.start, q.stop))
        if self.command is None:
            steps, duration, initial = np.zeros((0, 2)), 1.0, 0.0
        else:
            steps, duration, initial = self.command
        return Packed(
            omega2=np.ascontiguousarray(omega2), mode_damping=np.ascontiguousarray(damping),
            gravity=np.ascontiguousarray(gravity), mode_q=mode_q.astype(np.int64),
            mode_v=mode_v.astype(np.int64),
            rail_modes=np.column_stack([first, n_modes, [q.start for q in self.rail_q],
                                        [v.start for v in self.rail_v]]).astype(np.int64),
            rail_dofs=rail_dofs, rail_active=rail_active, dof_rail=dof_rail,
            shape=shape, dof_fold=dof_fold, con_kind=con_kind, con_port=con_port,
            con_drive=con_drive, con_par=np.ascontiguousarray(con_par),
            con_active=con_active, unit_state=np.ascontiguousarray(self.unit_state),
            unit_heat=np.ascontiguousarray(self.unit_heat),
            drive_par=np.ascontiguousarray(drive_par), gain_par=gain_par,
            unit_active=unit_active, unit_fold=unit_fold, unit_con_ptr=pointer,
            unit_con=flat, pair_a=np.array([a for a, _ in pairs], dtype=np.int64),
            pair_b=np.array([b for _, b in pairs], dtype=np.int64),
            mirror_src=np.array(mirror_src, dtype=np.int64),
            mirror_dst=np.array(mirror_dst, dtype=np.int64),
            steps=np.ascontiguousarray(np.asarray(steps, dtype=float).reshape(-1, 2)),
            command_par=np.array([duration, initial], dtype=float),
            cascade=1 if self.cascade_gains is not None else 0)


#: Connector kinds that act along y only (their law has no vertical force nor a vertical
#: derivative): the port-force system leaves out the vertical dof of a port only they use.
LATERAL_KINDS = ("stock-rail", "stretcher-bar", "back-drive", "drive-rod")


def _axes(kind: str) -> tuple[int, ...]:
    """The port axes a connector of ``kind`` acts along (0: y, 1: z)."""
    return (0,) if kind in LATERAL_KINDS else (0, 1)


def _row(values: tuple[float, ...]) -> tuple[float, ...]:
    """A connector parameter row: ``values`` first, zeros after."""
    return tuple(values) + (0.0,) * (N_CONNECTOR_PARAMETERS - len(values))

