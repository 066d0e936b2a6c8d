"""The stock rail: a unilateral lateral contact of a switch rail's nodes, and obstructions.

Truths: the law against its definition (the deck's unilateral penalty on the penetration
s (y - y_s), pushing along -s), its derivatives against differences, its elastic part the
gradient of its potential, its damping never producing energy; an obstruction moving the
face by its thickness; on a switch: the compiled equations against tests/numpy_switch.py,
the energy ledger's closure through a blocked throw, fast against reference, and what the
obstruction does to the throw (decided by the rails, cams and drives, not set here).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from switchtwin.design import parse_design
from switchtwin.errors import InputError
from switchtwin.parts import stock_rail
from switchtwin.parts.smooth import ramp
from switchtwin.sweep.spec import read_design_data

K, C, EPS = 5.0e7, 2.0e4, 1e-4


def definition(side: float, face: float, y: float, vy: float) -> float:
    """The stock rail's force on the node, from the module docstring."""
    p, rate = side * (y - face), side * vy
    push = K * ramp(p, EPS)[0] + C * rate * min(max(p / EPS, 0.0), 1.0)
    return -side * max(push, 0.0)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_law_is_its_definition(side) -> None:
    face = 0.12
    for y in face + side * np.linspace(-2e-3, 1e-3, 61):
        for vy in (-0.05, 0.0, 0.04):
            value, slope, rate_slope = stock_rail.force(K, C, EPS, side, face, y, vy)
            assert value == pytest.approx(definition(side, face, y, vy), rel=1e-12, abs=1e-9)
            assert side * value <= 0.0                       # it only pushes the blade back
            p = side * (y - face)
            if min(abs(p), abs(p - EPS)) > 1e-8 and definition(side, face, y, vy) != 0.0:
                h = 1e-10
                assert slope == pytest.approx(
                    (definition(side, face, y + h, vy) - definition(side, face, y - h, vy))
                    / (2 * h), rel=1e-5)
                assert rate_slope == pytest.approx(
                    (definition(side, face, y, vy + 1e-6) - definition(side, face, y, vy - 1e-6))
                    / 2e-6, rel=1e-6)
            # elastic share: minus the potential's gradient along y
            h = 1e-9
            gradient = (stock_rail.potential(K, EPS, side, face, y + h)
                        - stock_rail.potential(K, EPS, side, face, y - h)) / (2 * h)
            assert stock_rail.force(K, 0.0, EPS, side, face, y, 0.0)[0] == pytest.approx(
                -gradient, rel=1e-6, abs=1e-3)
            assert stock_rail.dissipation(K, C, EPS, side, face, y, vy) >= 0.0


def test_an_obstruction_moves_the_face_towards_the_open_side() -> None:
    closing_up = stock_rail.StockRailContact(K, C, EPS, 1.0, 0.13)
    assert closing_up.obstructed(5e-3).contact_face == pytest.approx(0.125)
    assert closing_up.obstructed(5e-3).face == 0.13                 # the stock rail stays
    closing_down = stock_rail.StockRailContact(K, C, EPS, -1.0, 0.0)
    assert closing_down.obstructed(5e-3).contact_face == pytest.approx(0.005)
    with pytest.raises(InputError) as error:
        closing_up.obstructed(0.0)
    assert error.value.field == "obstruction.thickness"


# -- on a switch -------------------------------------------------------------------------
def node_mm(n: int) -> float:
    return 7800.0 * n / 33


#: Rail B's lateral displacement at nodes 31 and 32 at the end of the normal throw [mm]
#: (measured with the stock rails out of reach).
FREE_END_MM = (121.107, 127.148)


def with_stock_rails(obstruction_mm: float | None = None) -> dict:
    """REPOINT with stock rails at nodes 31 and 32 (between B2 and B1): rail A's at -y,
    closed at rest; rail B's at +y, where B's nodes end a free throw (node 31's 1 mm
    beyond); and an obstruction of ``obstruction_mm`` at B's node 32."""
    data, _ = read_design_data("repoint")
    data = copy.deepcopy(data)
    data["stock_rail"] = {"stiffness_N_per_mm": 50000.0, "damping_N_s_per_mm": 20.0,
                          "smoothing_mm": 0.1}
    data["stock_rail_contacts"] = [
        {"rail": "A", "side": "-y", "face_mm": 0.0, "positions_mm": [node_mm(31), node_mm(32)]},
        {"rail": "B", "side": "+y", "face_mm": [FREE_END_MM[0] + 1.0, FREE_END_MM[1]],
         "positions_mm": [node_mm(31), node_mm(32)]}]
    if obstruction_mm is not None:
        data["obstructions"] = [{"rail": "B", "position_mm": node_mm(32),
                                 "thickness_mm": obstruction_mm}]
    return data


def test_a_design_file_places_the_contacts_and_the_obstruction() -> None:
    design = parse_design(with_stock_rails(5.0))
    names = [site.name for site in design.stock_rail_contacts]
    assert names == ["SRA1", "SRA2", "SRB1", "SRB2"]
    b2 = design.stock_rail_contacts[3]
    assert b2.rails == ("B",) and b2.law.side == 1.0
    assert b2.law.face == pytest.approx(FREE_END_MM[1] * 1e-3)
    assert b2.law.contact_face == pytest.approx((FREE_END_MM[1] - 5.0) * 1e-3)
    assert design.stock_rail_contacts[2].law.face == pytest.approx((FREE_END_MM[0] + 1) * 1e-3)


@pytest.mark.parametrize(("edit", "field"), [
    (lambda d: d["stock_rail_contacts"][0].update(side="left"), "stock_rail_contacts[0].side"),
    (lambda d: d["stock_rail_contacts"][1].update(face_mm=[1.0]),
     "stock_rail_contacts[1].face_mm"),
    (lambda d: d["stock_rail_contacts"][0].update(positions_mm=[7000.0]),
     "stock_rail_contacts[0].positions_mm[0]"),
    (lambda d: d["stock_rail_contacts"][0].update(positions_mm=[node_mm(30)]),  # B2's node
     "stock_rail_contacts[0].positions_mm[0]"),
    (lambda d: d["stock_rail_contacts"][1].update(rail="A"), "stock_rail_contacts[1].rail"),
    (lambda d: d.update(obstructions=[{"rail": "B", "position_mm": node_mm(29),
                                       "thickness_mm": 5.0}]), "obstructions[0].position_mm"),
    (lambda d: d.update(obstructions=[{"rail": "B", "position_mm": node_mm(32),
                                       "thickness_mm": 0.0}]), "obstructions[0].thickness_mm"),
    (lambda d: d["stock_rail"].update(stiffness_N_per_mm=0.0), "stock_rail.stiffness_N_per_mm"),
    # a stock rail on the -y side with its face at +5 mm: the rail would rest inside it
    (lambda d: d["stock_rail_contacts"][0].update(face_mm=5.0), "stock_rail_contacts[0].face_mm"),
    # an obstruction on the closed blade A (no open gap there), one thicker than the gap
    (lambda d: d.update(obstructions=[{"rail": "A", "position_mm": node_mm(32),
                                       "thickness_mm": 3.0}]), "obstructions[0].thickness_mm"),
    (lambda d: d.update(obstructions=[{"rail": "B", "position_mm": node_mm(32),
                                       "thickness_mm": 130.0}]), "obstructions[0].thickness_mm"),
    (lambda d: d.update(obstructions=[{"rail": "B", "position_mm": node_mm(32),
                                       "thickness_mm": 5.0}] * 2), "obstructions[1].position_mm"),
])
def test_bad_stock_rail_input_names_the_field(edit, field) -> None:
    data = with_stock_rails()
    edit(data)
    with pytest.raises(InputError) as error:
        parse_design(data)
    assert error.value.field == field


def test_compiled_equations_and_jacobian_carry_the_contacts() -> None:
    from switchtwin.system import SwitchSystem
    from tests.numpy_switch import assert_jacobian_matches_differences, numpy_rhs
    from tests.test_fast import build_controller, forward

    design = parse_design(with_stock_rails(5.0))
    system = SwitchSystem(design, build_controller(design, forward()))
    rng = np.random.default_rng(3)
    x0, mode = system.equilibrium(), system.initial_mode()
    lay = system.layout
    engaged = 0
    for _ in range(3):
        x = x0.copy()
        for r in range(len(lay.rail_q)):               # rail A pressed into its stock rail
            q, v = lay.rail_q[r], lay.rail_v[r]
            x[q] += rng.normal(scale=1e-3, size=q.stop - q.start)
            x[v] += rng.normal(scale=1e-2, size=v.stop - v.start)
        truth = numpy_rhs(system, 1.1, x, mode)
        assert np.abs(system.rhs(1.1, x, mode) - truth).max() <= 1e-9 * np.abs(truth).max() + 1e-9
        # the analytic Jacobian against differences, with rail A pressed into its stock rail
        outputs = system.outputs(np.array([1.1]), x[None, :], np.zeros(1, dtype=np.int64),
                                 [mode])["stock_rail_contact"]
        engaged += int((outputs["stock_rail_force"][0] != 0.0).any())
        assert_jacobian_matches_differences(
            system, 1.1, x, mode, [*range(lay.rail_q[0].start, lay.rail_q[0].stop),
                                  *range(lay.rail_v[0].start, lay.rail_v[0].start + 6)])
    assert engaged >= 1


@pytest.fixture(scope="module")
def blocked_runs():
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.simulate import SolverSettings

    normal = load_scenario("normal")
    throw = dataclasses.replace(normal, duration=3.5, commands=normal.commands[:1])
    runs = {}
    for key, obstruction in (("free", None), ("blocked", 5.0)):
        design = parse_design(with_stock_rails(obstruction))
        runs[key] = run_scenario(design, throw, SolverSettings(output_step=1e-3),
                                 profiles=False).result
    runs["reference"] = run_scenario(parse_design(with_stock_rails(5.0)), throw,
                                     SolverSettings(path="reference", rtol=1e-7,
                                                    output_step=1e-3), profiles=False).result
    return runs


def test_an_obstruction_stops_the_throw_short(blocked_runs) -> None:
    """Free: rail A leaves its stock rail (its gaps open to the rail's own throw there) and
    B's nodes end where the free throw puts them, touching nothing.  With 5 mm at B's
    node 32 the blade stops on it: the cams press it in (measured 1.85 mm, 90 kN at 50 kN/mm;
    its gap to the stock rail 3.15 mm),
    B1 ends 3 mm short of the 133.2-mm throw and the drives draw more (11.7 against
    7.96 A).  The stop, the force and the currents come from the run, not from the inputs."""
    free, blocked = blocked_runs["free"], blocked_runs["blocked"]
    # (node 32's face is where the free throw ends: it touches, with less than a newton)
    assert free.signal("stock_rail_force", stock_rail_contact="SRB2").min() > -1.0
    assert free.signal("stock_rail_gap", stock_rail_contact="SRA2")[-1] > 0.12   # m: open
    force = blocked.signal("stock_rail_force", stock_rail_contact="SRB2")
    gap = blocked.signal("stock_rail_gap", stock_rail_contact="SRB2")
    assert force[-1] < -10e3                       # N: pushing B back (-y)
    # the gap to the stock rail: held open by the block, less the block's squeeze
    assert 0.0 < gap[-1] < 5e-3
    toe_free = free.signal("lateral", bearer="B1", rail="B")[-1]
    toe_blocked = blocked.signal("lateral", bearer="B1", rail="B")[-1]
    assert toe_free == pytest.approx(0.1332, abs=2e-4)
    assert toe_free - toe_blocked > 2e-3
    peak = lambda r: np.abs(r.signal("current", drive="B1M1")).max()  # noqa: E731
    assert peak(blocked) > peak(free) + 2.0


def test_a_blocked_throw_closes_its_ledger_and_agrees_on_both_paths(blocked_runs) -> None:
    from switchtwin.accuracy import largest_changes

    blocked = blocked_runs["blocked"]
    ledger = blocked.energy()
    assert abs(ledger.relative_residual) < 5e-3
    contacts = ledger.part("stock-rails")
    assert contacts["link_dissipation"] >= 0.0 and contacts["link_potential"] > 1.0   # J
    current, _, angle, _, throw = largest_changes(blocked, blocked_runs["reference"], 1e-3)
    assert current <= 0.05 and angle <= 0.02 and throw <= 0.02, (current, angle, throw)
