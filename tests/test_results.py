"""Results: labelled access and export round trips."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.io import loadmat

from switchtwin.design import load_design
from switchtwin.errors import InputError
from switchtwin.simulate import SolverSettings, simulate
from switchtwin.system import VoltageProfile


@pytest.fixture(scope="module")
def result():
    voltage = VoltageProfile(lambda t: np.array([30.0, 30.0, 20.0, 20.0, 10.0, 10.0]))
    return simulate(load_design(), voltage, 0.1, profile_times=[0.0, 0.1],
                    settings=SolverSettings(rtol=1e-4, output_step=5e-3))


def test_signals_are_labelled_with_units(result) -> None:
    assert result.drives == ["B1M1", "B1M2", "B2M1", "B2M2", "B3M1", "B3M2"]
    assert result.bearers == ["B1", "B2", "B3"]
    assert result.unit("current") == "A" and result.unit("lateral") == "m"
    current = result.signal("current", drive="B2M1")
    assert current.shape == result.time.shape and current.max() > 1.0
    assert result.signal("vertical", bearer="B3", rail="B").shape == result.time.shape


def test_bad_selections_are_clear_errors(result) -> None:
    with pytest.raises(InputError, match="drive"):
        result.signal("current", drive="B9M1")
    with pytest.raises(InputError, match="signal"):
        result.signal("torque")
    with pytest.raises(InputError, match="rail"):
        result.signal("lateral", bearer="B1")


def test_csv_has_units_and_every_signal(result, tmp_path) -> None:
    path = result.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]"
    assert "B1M1.current [A]" in header and "A.B2.vertical [m]" in header
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    column = header.index("B1M1.current [A]")
    np.testing.assert_allclose(data[:, column], result.signal("current", drive="B1M1"),
                               rtol=1e-8, atol=1e-12)


def test_netcdf_round_trip(result, tmp_path) -> None:
    path = result.to_netcdf(tmp_path / "run.nc")
    with xr.open_dataset(path, engine="scipy") as loaded:
        np.testing.assert_array_equal(loaded["cam_angle"].sel(drive="B3M2").to_numpy(),
                                      result.signal("cam_angle", drive="B3M2"))
        assert loaded["current"].attrs["units"] == "A"
        assert loaded["profile_vertical"].shape == (2, 2, 34)


def test_mat_file_loads(result, tmp_path) -> None:
    data = loadmat(result.to_mat(tmp_path / "run.mat"))
    np.testing.assert_allclose(data["B2M2_motor_speed"].ravel(),
                               result.signal("motor_speed", drive="B2M2"))
    assert data["profile_lateral"].shape == (2, 2, 34)


def test_failed_write_leaves_no_file(result, tmp_path) -> None:
    target = tmp_path / "run.csv"
    target.write_text("previous contents")
    broken = type(result)(result.dataset.drop_vars("current"))
    broken.flat_columns = lambda: (_ for _ in ()).throw(RuntimeError("disk full"))
    with pytest.raises(RuntimeError):
        broken.to_csv(target)
    assert target.read_text() == "previous contents"
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]


def test_a_lazy_result_reads_the_same_before_and_after_its_dataset_is_built() -> None:
    voltage = VoltageProfile(lambda t: np.array([30.0, 30.0, 20.0, 20.0, 10.0, 10.0]))
    lazy = simulate(load_design(), voltage, 0.05, settings=SolverSettings(output_step=5e-3))
    assert lazy._dataset is None                     # nothing assembled yet
    before = {(name, key): lazy.signal(name, **{dim: key})
              for name, dim, key in (("current", "drive", "B2M1"),
                                     ("hopper_force_lateral", "bearer", "B3"))}
    before["lateral"] = lazy.signal("lateral", bearer="B1", rail="B")
    lazy.attrs["note"] = "kept"
    dataset = lazy.dataset                           # built on first use
    assert dataset.attrs["note"] == "kept" and lazy.attrs is dataset.attrs
    for (name, key), values in ((k, v) for k, v in before.items() if isinstance(k, tuple)):
        dim = "drive" if name == "current" else "bearer"
        np.testing.assert_array_equal(values, lazy.signal(name, **{dim: key}))
        np.testing.assert_array_equal(values, dataset[name].sel({dim: key}).to_numpy())
    np.testing.assert_array_equal(before["lateral"],
                                  dataset["lateral"].sel(bearer="B1", rail="B").to_numpy())


def test_deferred_signals_are_made_on_first_use_and_agree_sample_by_sample() -> None:
    """Forces, torques and voltages wait until asked for; ``value`` at one sample, made
    at that sample only, equals the whole signal's sample; the rails' motion read off
    the states (u = Phi q in NumPy) equals the compiled output equations' to
    round-off."""
    from switchtwin.simulate import DEFERRED

    voltage = VoltageProfile(lambda t: np.array([30.0, 30.0, 20.0, 20.0, 10.0, 10.0]))
    result = simulate(load_design(), voltage, 0.05, settings=SolverSettings(output_step=5e-3))
    assert not set(DEFERRED) & set(result._arrays)           # nothing computed yet
    single = {(name, index): result.value(name, index, drive="B2M1")
              for name in ("pin_force_vertical", "voltage", "load_torque") for index in (3, -1)}
    assert not set(DEFERRED) & set(result._arrays)           # still not: one sample each
    for (name, index), value in single.items():
        assert value == pytest.approx(result.signal(name, drive="B2M1")[index],
                                      rel=1e-12, abs=1e-12)
    # now kept: every deferred signal of this design (the bundled one has no stretcher
    # bars, stock rails nor back drives, whose signals a run has only where its design
    # does)
    from switchtwin.results import LINK_SIGNALS
    absent = {name for signals in LINK_SIGNALS.values() for name, _, _ in signals}
    assert set(DEFERRED) - absent <= set(result._arrays)
    assert not absent & set(result._arrays)
    assert result.array("deck_force").shape == (result.time.size, 2, 3)
    dataset = result.dataset
    np.testing.assert_array_equal(result.array("deck_force"), dataset["deck_force"].to_numpy())
    check_node_motion(load_design(), voltage)


def mixed_design():
    """The bundled design with rails of different meshes (so different mode counts) and
    B3 acting on rail B only."""
    from switchtwin.design import parse_design
    from switchtwin.sweep.spec import read_design_data

    data, source = read_design_data("repoint")
    data["rails"] = [{"name": "A"}, {"name": "B", "elements": 22}]
    data["bearers"][2]["rails"] = ["B"]
    return parse_design(data, source)


def test_node_motion_on_uneven_rails_and_a_one_rail_bearer() -> None:
    design = mixed_design()
    system = check_node_motion(design,
                               VoltageProfile(lambda t: np.full(len(design.drives), 10.0)))
    assert len(set(system.packed.rail_modes[:, 1].tolist())) == 2      # modes differ
    assert (system._node_index["port"] < 0).sum() == 1                  # B3 not on A


def check_node_motion(design, voltage):
    """The rails' motion at the bearers by one projection of the modal coordinates
    (:meth:`SwitchSystem.node_motion`) against the compiled port motion, NaN where a
    bearer does not act on a rail."""
    from switchtwin.system import SwitchSystem

    system = SwitchSystem(design, voltage)
    states = np.tile(system.equilibrium(), (5, 1))
    rng = np.random.default_rng(3)
    for q in system.layout.rail_q:                          # random modal amplitudes
        states[:, q] += 1e-3 * rng.standard_normal((5, q.stop - q.start))
    lateral, vertical = system.node_motion(states)
    compiled = system.interaction(states)
    scale = np.nanmax(np.abs(compiled.node_lateral))
    np.testing.assert_allclose(lateral, compiled.node_lateral, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(vertical, compiled.node_vertical, rtol=0,
                               atol=1e-12 * np.nanmax(np.abs(compiled.node_vertical)))
    port = system._node_index["port"]
    for motion in (lateral, vertical):
        np.testing.assert_array_equal(np.isnan(motion[0]), port < 0)
    one = system.node_motion(states[0])                     # one state: one row
    np.testing.assert_allclose(one[0][0], lateral[0], rtol=1e-13)   # (BLAS: gemv, gemm)
    return system
