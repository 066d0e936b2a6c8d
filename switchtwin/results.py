"""Results: labelled time series of one run, and their export.

A :class:`Result` wraps an ``xarray.Dataset`` whose variables carry their
unit and meaning in attributes and are indexed by labelled dimensions:

- ``time`` [s] (an event time appears twice: just before and just after it);
- ``drive`` ("B1M1", ...): current, voltage, motor and cam angles and speeds,
  gearhead, load and friction torques, pin forces;
- ``bearer`` ("B1", ...) and ``rail`` ("A", "B", as the design names them): node
  displacements, deck forces (NaN where a bearer is not on a rail); per bearer: hopper
  stretch and force (NaN without a hopper);
- ``support`` ("S1", ...) and ``rail``, for a design with sleeper supports: the rail's
  displacement at each support, the support's forces and its friction state;
- ``stretcher_bar`` ("SB1", ...), for a design with stretcher bars: each bar's tension
  and stretch;
- ``stock_rail_contact`` ("SRA1", ...), for a design with stock rails: the gap at each
  contact node and the stock rail's force there;
- ``back_drive`` ("BD1", ...), for a design with back drives: each linkage's force on
  its driven node and its stretch;
- ``detector`` ("PMM1 low", "PMM1 high", ...), for a point machine with a lock and a
  design with [detection]: whether each end position is detected, and the gap read;
- ``profile_time`` and ``x``: rail deflection profiles at chosen times.

A run's energy ledger (:mod:`switchtwin.energy`: supply, losses, changes of stored
energy and the closure residual, per drive, rail and link, in J) is
:meth:`Result.energy`.

Values are SI.  ``to_csv`` writes one flat column per signal with the unit in
its header; ``to_netcdf`` the labelled dataset; ``to_mat`` a MATLAB file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from switchtwin.errors import InputError

#: (variable, unit, description) of each per-drive signal.
DRIVE_SIGNALS = (
    ("current", "A", "armature current"),
    ("voltage", "V", "applied voltage, at the supply's end of any cable (after the supply "
     "limit)"),
    ("motor_angle", "rad", "motor shaft angle"),
    ("motor_speed", "rad/s", "motor shaft speed"),
    ("cam_angle", "rad", "cam angle"),
    ("cam_speed", "rad/s", "cam speed"),
    ("gearhead_torque", "N m", "gearhead output torque T_go"),
    ("load_torque", "N m", "load torque of the hopper on the cam, T_L"),
    ("friction_torque", "N m", "Coulomb gearhead friction and brake at the motor shaft"),
    ("pin_force_lateral", "N", "force of the cam pin on the hopper, +y"),
    ("pin_force_vertical", "N", "force of the cam pin on the hopper, +z (never negative)"),
    ("winding_temperature", "degC", "motor winding temperature (NaN: no thermal model)"),
)
#: (variable, unit, description) of each per-bearer-and-rail signal.
NODE_SIGNALS = (
    ("lateral", "m", "lateral displacement of the rail at the bearer node, +y"),
    ("vertical", "m", "vertical displacement of the rail at the bearer node, +z"),
    ("deck_force", "N", "upward force of the deck on the rail (never negative)"),
)
#: (variable, unit, description) of each per-support-and-rail signal (sleeper supports).
SUPPORT_SIGNALS = (
    ("support_lateral", "m", "lateral displacement of the rail at the support node, +y"),
    ("support_vertical", "m", "vertical displacement of the rail at the support node, +z"),
    ("support_force_lateral", "N", "friction force of the support on the rail, +y"),
    ("support_force_vertical", "N", "upward force of the support on the rail (never "
     "negative)"),
    ("support_friction", "1", "friction state: 0 stuck, 1 slipping, 2 free (no friction)"),
)
#: (variable, unit, description) of each per-bearer signal.
#: (variable, unit, description) of each per-stretcher-bar signal.
STRETCHER_BAR_SIGNALS = (
    ("stretcher_bar_force", "N", "+y force of the stretcher bar on its first rail's node "
     "(tension where the second rail lies at +y of the first)"),
    ("stretcher_bar_stretch", "m", "lateral stretch: y of the bar's second rail's node minus "
     "its first's"),
)
#: (variable, unit, description) of each per-stock-rail-contact signal.
STOCK_RAIL_SIGNALS = (
    ("stock_rail_gap", "m", "gap between the switch rail's node and its stock rail (> 0 "
     "open; < 0 pressed in; an obstruction holds it above its thickness)"),
    ("stock_rail_force", "N", "lateral force of the stock rail (or of an obstruction against "
     "it) on the switch rail, +y"),
)
#: (variable, unit, description) of each per-back-drive signal.
BACK_DRIVE_SIGNALS = (
    ("back_drive_force", "N", "+y force of the back drive on its driven node (its driving "
     "node gets ratio times the opposite)"),
    ("back_drive_stretch", "m", "y of the driven node minus (ratio times the driving node's "
     "y plus the adjustment error)"),
)
#: (variable, unit, description) of each per-detector signal: a point machine's detection
#: of each end position (:mod:`switchtwin.parts.lock`).
DETECTOR_SIGNALS = (
    ("detection", "1", "detection: 1 made (the closed rail within the make gap, kept until "
     "the break gap), 0 not"),
    ("detection_gap", "m", "the gap the detection reads: the closing rail's to its stock rail"),
)
#: The dimensions of links a design may have, each with its signals (time, dimension).
LINK_SIGNALS = {"stretcher_bar": STRETCHER_BAR_SIGNALS,
                "stock_rail_contact": STOCK_RAIL_SIGNALS,
                "back_drive": BACK_DRIVE_SIGNALS,
                "detector": DETECTOR_SIGNALS}
HOPPER_SIGNALS = (
    ("hopper_stretch_lateral", "m", "y of rail B's node minus rail A's at the bearer"),
    ("hopper_stretch_vertical", "m", "z of rail B's node minus rail A's at the bearer"),
    ("hopper_force_lateral", "N", "hopper link force on rail A, +y (rail B: opposite)"),
    ("hopper_force_vertical", "N", "hopper link force on rail A, +z (rail B: opposite)"),
)


class Result:
    """The labelled result of one run (see the module docstring).

    Made from a dataset, or lazily (:meth:`from_arrays`): then the signals are plain
    arrays and the ``xarray.Dataset`` is assembled only when something asks for it
    (a batch that only reads a few signals never pays for it)."""

    def __init__(self, dataset: xr.Dataset) -> None:
        self._dataset: xr.Dataset | None = dataset
        self._builder: Callable[[dict[str, Any]], xr.Dataset] | None = None
        self._arrays: dict[str, tuple[tuple[str, ...], NDArray]] = {}
        self._labels: dict[str, list[str]] = {}
        self._time: NDArray | None = None
        self._attrs: dict[str, Any] = {}
        self._energy: Callable[[], Any] | None = None
        self._deferred: tuple[Sequence[str], Callable[[], dict]] | None = None

    @classmethod
    def from_arrays(cls, time: NDArray, labels: dict[str, list[str]],
                    arrays: dict[str, tuple[tuple[str, ...], NDArray]],
                    attrs: dict[str, Any],
                    builder: Callable[[dict[str, Any]], xr.Dataset],
                    deferred: tuple[Sequence[str], Callable[[], dict]] | None = None
                    ) -> Result:
        """A result over ``arrays`` (name -> (dims, values), the values an array or a
        function that makes it when first read) whose dataset ``builder`` (called with
        the attributes) makes on first use.  ``deferred``: (names, maker)
        of signals made only when first read: ``maker()`` returns them all as name ->
        (dims, values)."""
        result = cls.__new__(cls)
        result._dataset, result._builder = None, builder
        result._arrays, result._labels, result._time = dict(arrays), labels, time
        result._attrs = dict(attrs)
        result._energy = None
        result._deferred = deferred
        return result

    def _stored(self, name: str) -> tuple[tuple[str, ...], NDArray]:
        """A signal of :meth:`from_arrays`' ``arrays``, made now if it was left to first
        use."""
        dims, values = self._arrays[name]
        if callable(values):
            values = values()
            self._arrays[name] = dims, values
        return dims, values

    def attach_energy(self, source: Callable[[], Any]) -> None:
        """Give the result its run's energy samples: ``source()`` returns the
        :class:`switchtwin.energy.EnergySamples` (made on first use)."""
        self._energy = source

    def energy(self, start: float | None = None, end: float | None = None):
        """The energy ledger (:class:`switchtwin.energy.EnergyLedger`: J per line and
        part, totals, the closure residual) over [``start``, ``end``] [s], default the
        whole run.  Only a result made by a run has one (not one read from a file)."""
        if self._energy is None:
            raise InputError("result.energy", "<no run>",
                             "a result made by a run (switchtwin.simulate); the ledger needs "
                             "the run's states, which a file does not keep")
        return self._energy().ledger(start, end)

    @property
    def dataset(self) -> xr.Dataset:
        """The labelled ``xarray.Dataset``."""
        if self._dataset is None:
            self._dataset = self._builder(self._attrs)
            self._attrs = self._dataset.attrs
        return self._dataset

    @property
    def attrs(self) -> dict[str, Any]:
        """The run's attributes (design, faults, solver statistics, ...)."""
        return self._attrs if self._dataset is None else self._dataset.attrs

    @property
    def time(self) -> NDArray:
        """Sample times [s]."""
        if self._dataset is None:
            return self._time
        return self.dataset["time"].to_numpy()

    def _label_list(self, dimension: str) -> list[str]:
        if self._dataset is None:
            return list(self._labels[dimension])
        return [str(v) for v in self.dataset.variables[dimension].values]

    @property
    def drives(self) -> list[str]:
        return self._label_list("drive")

    @property
    def bearers(self) -> list[str]:
        return self._label_list("bearer")

    def __getitem__(self, name: str) -> xr.DataArray:
        if name not in self.dataset:
            raise InputError("signal", name, f"one of {sorted(self.dataset.data_vars)}")
        return self.dataset[name]

    def _optional_labels(self, dimension: str) -> list[str]:
        """The labels of a dimension only some designs have (none where this one has not)."""
        try:
            return self._label_list(dimension)
        except KeyError:
            return []

    @property
    def supports(self) -> list[str]:
        """The sleeper supports' names (none for a design without)."""
        return self._optional_labels("support")

    @property
    def stock_rail_contacts(self) -> list[str]:
        """The stock-rail contact nodes' names (none for a design without)."""
        return self._optional_labels("stock_rail_contact")

    @property
    def stretcher_bars(self) -> list[str]:
        """The stretcher bars' names (none for a design without)."""
        return self._optional_labels("stretcher_bar")

    @property
    def rails(self) -> list[str]:
        """The rails' names, as the design names them."""
        return self._label_list("rail")

    @property
    def back_drives(self) -> list[str]:
        """The back drives' names (none for a design without)."""
        return self._optional_labels("back_drive")

    def signal(self, name: str, drive: str | None = None, bearer: str | None = None,
               rail: str | None = None, support: str | None = None,
               stretcher_bar: str | None = None,
               stock_rail_contact: str | None = None,
               back_drive: str | None = None, detector: str | None = None) -> NDArray:
        """One signal as a NumPy array, picked by drive, bearer, rail, support, stretcher
        bar, stock-rail contact, back drive and detector."""
        selection: dict[str, int] = {}
        picked = (("drive", drive), ("bearer", bearer), ("rail", rail), ("support", support),
                  ("stretcher_bar", stretcher_bar), ("stock_rail_contact", stock_rail_contact),
                  ("back_drive", back_drive), ("detector", detector))
        for dimension, label in picked:
            if label is not None:
                labels = self._label_list(dimension)
                if label not in labels:
                    raise InputError(dimension, label, f"one of {labels}")
                selection[dimension] = labels.index(label)
        if self._dataset is None and self._deferred is not None and \
                name in self._deferred[0] and name not in self._arrays:
            self._arrays.update(self._deferred[1]())
        if self._dataset is None and name in self._arrays:
            dims, values = self._stored(name)
        else:
            if name not in self.dataset.data_vars:
                raise InputError("signal", name, f"one of {sorted(self.dataset.data_vars)}")
            variable = self.dataset.variables[name]   # positional: no index lookups
            dims, values = variable.dims, variable.values
        extra = [d for d in dims if d != "time" and d not in selection]
        if extra:
            chosen = {d: label for d, label in picked if label is not None}
            raise InputError(f"{name} selection", chosen, f"a choice of {extra} as well")
        index = tuple(slice(None) if d == "time" else selection[d] for d in dims)
        return np.asarray(values[index])

    def array(self, name: str) -> NDArray:
        """One signal with all its channels, time first (dims as in the dataset)."""
        if self._dataset is None and self._deferred is not None and \
                name in self._deferred[0] and name not in self._arrays:
            self._arrays.update(self._deferred[1]())
        if self._dataset is None and name in self._arrays:
            return np.asarray(self._stored(name)[1])
        if name not in self.dataset.data_vars:
            raise InputError("signal", name, f"one of {sorted(self.dataset.data_vars)}")
        return np.asarray(self.dataset.variables[name].values)

    def value(self, name: str, index: int, drive: str | None = None,
              bearer: str | None = None, rail: str | None = None) -> float:
        """One signal's value at sample ``index`` (as :meth:`signal` picks it).  A signal
        made on first use (forces, torques, voltages) is computed at that sample only,
        unless the whole signal is already there."""
        deferred = self._deferred
        if (self._dataset is None and deferred is not None and name in deferred[0]
                and name not in self._arrays):
            row = range(self.time.size)[index]
            single = Result.from_arrays(self.time[row:row + 1], self._labels,
                                        deferred[1](np.array([row])), {}, self._builder)
            return float(single.signal(name, drive, bearer, rail)[0])
        return float(self.signal(name, drive, bearer, rail)[index])

    def sample(self, names: Sequence[str], indices: Sequence[int]) -> dict[str, NDArray]:
        """The signals ``names`` (every channel) at the sample ``indices`` only: name ->
        (k, ...).  A signal made on first use is computed at those samples alone (one pass
        for all of them), unless it is already there."""
        rows = np.asarray(indices, dtype=np.int64)
        deferred = self._deferred
        out: dict[str, NDArray] = {}
        pending = [name for name in names if self._dataset is None and deferred is not None
                   and name in deferred[0] and name not in self._arrays]
        if pending:
            made = deferred[1](rows)
            out.update({name: np.asarray(made[name][1]) for name in pending if name in made})
        for name in names:
            if name not in out:
                out[name] = self.array(name)[rows]
        return out

    def unit(self, name: str) -> str:
        """The unit of a signal."""
        return str(self[name].attrs["units"])

    # -- export -------------------------------------------------------------------
    def flat_columns(self) -> dict[str, tuple[str, NDArray]]:
        """Every time signal as one column: name -> (unit, values)."""
        columns: dict[str, tuple[str, NDArray]] = {"time": ("s", self.time)}
        for name, variable in self.dataset.data_vars.items():
            if variable.dims[0] != "time":
                continue
            unit = str(variable.attrs.get("units", ""))
            if variable.ndim == 1:
                columns[str(name)] = (unit, variable.to_numpy())
                continue
            stacked = variable.stack(channel=variable.dims[1:])
            for index, labels in enumerate(stacked["channel"].to_numpy()):
                labels = labels if isinstance(labels, tuple) else (labels,)
                key = ".".join([*map(str, labels), str(name)])
                columns[key] = (unit, stacked.to_numpy()[:, index])
        return columns

    def to_csv(self, path: str | Path) -> Path:
        """One column per signal, header ``name [unit]``."""
        columns = self.flat_columns()
        header = ",".join(f"{name} [{unit}]" for name, (unit, _) in columns.items())
        values = np.column_stack([column for _, column in columns.values()])
        return write_atomic(Path(path), lambda name: np.savetxt(
            name, values, delimiter=",", header=header, comments="", fmt="%.9g"))

    def to_netcdf(self, path: str | Path) -> Path:
        """The labelled dataset as NetCDF (classic format, no extra libraries)."""
        return write_atomic(Path(path), lambda name: self.dataset.to_netcdf(
            name, engine="scipy", format="NETCDF3_64BIT"))

    def to_mat(self, path: str | Path) -> Path:
        """A MATLAB .mat file: one variable per signal, named like the CSV columns."""
        from scipy.io import savemat

        columns = self.flat_columns()
        data = {_matlab_name(name): column for name, (_, column) in columns.items()}
        data["units"] = np.array([f"{name} [{unit}]" for name, (unit, _) in columns.items()],
                                 dtype=object)
        for name in ("profile_lateral", "profile_vertical"):
            if name in self.dataset:
                data[name] = self.dataset[name].to_numpy()
        if "profile_time" in self.dataset.coords:
            data["profile_time"] = self.dataset["profile_time"].to_numpy()
            data["profile_x"] = self.dataset["x"].to_numpy()
        return write_atomic(Path(path), lambda name: savemat(name, data, do_compression=True))


def _matlab_name(name: str) -> str:
    return name.replace(".", "_")


def write_atomic(path: Path, write: Callable[[str], Any]) -> Path:
    """Write through a temporary sibling, then rename: no half-written file on failure,
    and a file that existed before is kept until the new one is complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                         suffix=path.suffix)
    os.close(handle)
    try:
        write(temporary)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return path


def build_dataset(time: NDArray, drives: list[str], bearers: list[str],
                  per_drive: dict[str, NDArray], per_node: dict[str, NDArray],
                  per_bearer: dict[str, NDArray], attributes: dict[str, Any],
                  rails: list[str] | None = None, supports: list[str] | None = None,
                  per_support: dict[str, NDArray] | None = None,
                  links: dict[str, tuple[list[str], dict[str, NDArray]]] | None = None
                  ) -> xr.Dataset:
    """Assemble the labelled dataset from arrays shaped (time, drive), (time, rail,
    bearer), (time, bearer), with sleeper supports (time, rail, support) and with links,
    ``links``: {dimension of :data:`LINK_SIGNALS`: (labels, its signals (time, link))}
    (stretcher bars, stock-rail contacts, back drives)."""
    variables = {}
    for name, unit, description in DRIVE_SIGNALS:
        variables[name] = xr.Variable(("time", "drive"), per_drive[name],
                                      {"units": unit, "long_name": description})
    for name, unit, description in NODE_SIGNALS:
        variables[name] = xr.Variable(("time", "rail", "bearer"), per_node[name],
                                      {"units": unit, "long_name": description})
    for name, unit, description in HOPPER_SIGNALS:
        variables[name] = xr.Variable(("time", "bearer"), per_bearer[name],
                                      {"units": unit, "long_name": description})
    coords = {"time": ("time", time, {"units": "s"}), "drive": drives, "bearer": bearers,
              "rail": rails or ["A", "B"]}
    if supports:
        for name, unit, description in SUPPORT_SIGNALS:
            variables[name] = xr.Variable(("time", "rail", "support"), per_support[name],
                                          {"units": unit, "long_name": description})
        coords["support"] = supports
    for dimension, (labels, values) in (links or {}).items():
        if not labels:
            continue
        for name, unit, description in LINK_SIGNALS[dimension]:
            variables[name] = xr.Variable(("time", dimension), values[name],
                                          {"units": unit, "long_name": description})
        coords[dimension] = labels
    return xr.Dataset(variables, coords=coords, attrs=attributes)
