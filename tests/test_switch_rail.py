"""The switch rail: a piecewise prismatic Timoshenko rail on a clamped, spring or pinned heel.

Truths:

- a rail of one segment is the prismatic :class:`ClampedRail`, matrix for matrix;
- statics under a point load: the unit-load (Castigliano) integral of the piecewise
  prismatic Timoshenko cantilever, v(x) = P [int_0^min(x,a) (x - s)(a - s) / EI(s) ds
  + int_0^min(x,a) ds / (kappa G A)(s)] + P a x / k_h for a load P at x = a, computed by
  quadrature with the segments' ends as breakpoints (an independent computation: the
  element's nodal values are exact for point loads, so 1e-9);
- the heel: a rigid rotation about a pinned heel costs nothing (K r = 0), about a spring
  heel exactly its spring's energy (r^T K r = k_h);
- the Ritz model of the rail (its static shapes per port) has the FE rail's port
  flexibility on any heel;
- self-weight sums to each segment's weight.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from switchtwin.errors import InputError
from switchtwin.rail.clamped import ClampedRail, PointForce, RayleighDamping
from switchtwin.rail.modal import ModalRail
from switchtwin.rail.switch_rail import Heel, SectionSegment, SwitchRail
from tests.conftest import REPOINT, STUBBY

EXACT = 1e-9


def planed(section, share_area, share_lateral, share_vertical):
    """A planed version of ``section``: its area (and mass) and inertias scaled."""
    return dataclasses.replace(section, area=section.area * share_area,
                               mass_per_length=section.mass_per_length * share_area,
                               inertia_lateral=section.inertia_lateral * share_lateral,
                               inertia_vertical=section.inertia_vertical * share_vertical,
                               torsion_constant=section.torsion_constant * share_lateral,
                               polar_inertia=section.polar_inertia * share_vertical)


def blade(section, heel=Heel(), length=6.0, n_elements=24):
    """Three segments heel to toe: full, then planed twice (ends at 3.0, 4.5, 6.0 m)."""
    return SwitchRail(length, n_elements, [
        SectionSegment(0.5 * length, section),
        SectionSegment(0.75 * length, planed(section, 0.8, 0.5, 0.7)),
        SectionSegment(length, planed(section, 0.55, 0.15, 0.4))], heel=heel)


def quadrature_deflection(rail: SwitchRail, x: float, a: float, force: float,
                          direction: str) -> float:
    """v(x) [m] of a piecewise prismatic cantilever under ``force`` at ``a`` (module
    docstring), with the heel's spring for lateral bending."""
    ends = [0.0] + [s.end for s in rail.segments]

    def section_at(s: float):
        for start, segment in zip(ends, rail.segments, strict=False):
            if start <= s <= segment.end:
                return segment.section
        return rail.segments[-1].section

    def rigidity(s: float) -> tuple[float, float]:
        sec = section_at(s)
        if direction == "lateral":
            return sec.flexural_rigidity_lateral, sec.shear_rigidity_lateral
        return sec.flexural_rigidity_vertical, sec.shear_rigidity_vertical

    top = min(x, a)
    points = [e for e in ends if 0.0 < e < top]
    bending = quad(lambda s: (x - s) * (a - s) / rigidity(s)[0], 0.0, top, points=points,
                   epsabs=0.0, epsrel=1e-13, limit=200)[0]
    shear = quad(lambda s: 1.0 / rigidity(s)[1], 0.0, top, points=points, epsabs=0.0,
                 epsrel=1e-13, limit=200)[0]
    heel = 0.0
    if direction == "lateral" and rail.heel.kind == "spring":
        heel = a * x / rail.heel.rotational_stiffness
    return force * (bending + shear + heel)


def test_one_segment_is_the_prismatic_rail() -> None:
    prismatic = ClampedRail(7.8, 33, REPOINT)
    switch = SwitchRail(7.8, 33, [SectionSegment(7.8, REPOINT)])
    assert switch.n_dofs == prismatic.n_dofs
    for name in ("stiffness_matrix", "mass_matrix"):
        np.testing.assert_array_equal(getattr(switch, name).toarray(),
                                      getattr(prismatic, name).toarray())
    np.testing.assert_array_equal(switch.self_weight_vector(), prismatic.self_weight_vector())


@pytest.mark.parametrize("base", [REPOINT, STUBBY], ids=["repoint", "stubby"])
@pytest.mark.parametrize("heel", [Heel(), Heel("spring", 2.0e5)], ids=["clamp", "spring"])
@pytest.mark.parametrize("load_node", [24, 15, 7])
def test_statics_match_the_piecewise_cantilever(base, heel, load_node) -> None:
    rail = blade(base, heel)
    a = rail.positions[load_node]
    deflection = rail.static([PointForce(a, lateral=-410.0, vertical=250.0)])
    for direction, force in (("lateral", -410.0), ("vertical", 250.0)):
        expected = np.array([quadrature_deflection(rail, x, a, force, direction)
                             for x in rail.positions])
        np.testing.assert_allclose(getattr(deflection, direction), expected, rtol=EXACT,
                                   atol=EXACT * np.abs(expected).max())


def test_the_planed_segments_are_what_makes_the_toe_flexible() -> None:
    """Not a restatement of the input: the toe's lateral flexibility of the planed blade
    against the full section's, and how much of it the last (thinnest) quarter adds."""
    full = SwitchRail(6.0, 24, [SectionSegment(6.0, REPOINT.without_shear())])
    planed_blade = blade(REPOINT.without_shear())
    tip = lambda r: abs(r.static([PointForce(6.0, lateral=1.0)]).lateral[-1])  # noqa: E731
    # Closed form (Euler-Bernoulli): sum over segments of ((L-a)^3 - (L-b)^3) / (3 EI)
    EI = REPOINT.flexural_rigidity_lateral
    expected = (6.0**3 - 3.0**3) / (3 * EI) + (3.0**3 - 1.5**3) / (3 * 0.5 * EI) + (
        1.5**3) / (3 * 0.15 * EI)
    assert tip(planed_blade) == pytest.approx(expected, rel=EXACT)
    assert tip(full) == pytest.approx(6.0**3 / (3 * EI), rel=EXACT)


def rigid_rotation(rail: SwitchRail) -> np.ndarray:
    """The free-DOF vector of a unit rigid rotation about the heel's vertical axis."""
    vector = np.zeros(rail.n_dofs)
    for node in range(1, rail.n_elements + 1):
        vector[rail.dof(node, "v")] = rail.positions[node]
        vector[rail.dof(node, "gamma")] = 1.0
    vector[-1] = 1.0                                     # the heel's own gamma
    return vector


def test_a_pinned_heel_lets_the_blade_turn_freely() -> None:
    rail = blade(REPOINT, Heel("pin"))
    assert rail.n_dofs == 6 * rail.n_elements + 1
    stiffness = rail.stiffness_matrix
    rotation = rigid_rotation(rail)
    scale = abs(stiffness).max() * np.abs(rotation).max()
    assert np.abs(stiffness @ rotation).max() <= 1e-9 * scale
    assert rail.modes(count=1).frequencies[0] < 1e-3         # the mechanism [Hz]


def test_a_spring_heel_stores_its_own_energy_in_a_rigid_turn() -> None:
    rail = blade(REPOINT, Heel("spring", 3.5e5))
    rotation = rigid_rotation(rail)
    assert rotation @ (rail.stiffness_matrix @ rotation) == pytest.approx(3.5e5, rel=EXACT)
    clamped = blade(REPOINT)
    assert rail.modes(count=1).frequencies[0] < clamped.modes(count=1).frequencies[0]


def test_the_ritz_model_keeps_the_port_flexibility_on_any_heel() -> None:
    for heel in (Heel(), Heel("spring", 2.0e5)):
        rail = blade(REPOINT, heel)
        ports = [8, 16, 24]
        modal = ModalRail.reduced(rail, ports, RayleighDamping(0.0, 0.0), low_modes=4)
        lateral, vertical = modal.port_flexibility()
        for column, node in enumerate(ports):
            static = rail.static([PointForce(rail.positions[node], lateral=1.0, vertical=1.0)])
            np.testing.assert_allclose(lateral[:, column], static.lateral[ports],
                                       rtol=1e-8, atol=1e-8 * np.abs(static.lateral).max())
            np.testing.assert_allclose(vertical[:, column], static.vertical[ports],
                                       rtol=1e-8, atol=1e-8 * np.abs(static.vertical).max())
        assert np.all(modal.node_lateral[0] == 0.0)          # the heel does not translate
    with pytest.raises(InputError) as error:                 # a mechanism has no statics
        ModalRail.reduced(blade(REPOINT, Heel("pin")), [8], RayleighDamping(0.0, 0.0), 4)
    assert error.value.field == "heel.kind"


def test_self_weight_is_each_segments_weight() -> None:
    rail = blade(REPOINT)
    weight = -rail.self_weight_vector()[[rail.dof(n, "w") for n in
                                         range(1, rail.n_elements + 1)]].sum()
    expected = rail.gravity * REPOINT.mass_per_length * (3.0 + 0.8 * 1.5 + 0.55 * 1.5)
    assert rail.mass * rail.gravity == pytest.approx(expected, rel=1e-12)
    # the heel node carries half of its element's weight, which the clamp takes
    heel_share = 0.5 * rail.element_length * REPOINT.mass_per_length * rail.gravity
    assert weight == pytest.approx(expected - heel_share, rel=1e-12)


@pytest.mark.parametrize(("segments", "field"), [
    ([SectionSegment(3.1, REPOINT), SectionSegment(6.0, REPOINT)], "segments[0].end"),
    ([SectionSegment(3.0, REPOINT), SectionSegment(5.5, REPOINT)], "segments[1].end"),
    ([SectionSegment(3.0, REPOINT), SectionSegment(3.0, REPOINT),
      SectionSegment(6.0, REPOINT)], "segments[1].end"),
    ([], "segments"),
    ([SectionSegment(6.0, "60E1")], "segments[0].section"),
    ([SectionSegment(-1.0, REPOINT)], "segments[0].end"),
])
def test_bad_segments_name_the_field(segments, field) -> None:
    with pytest.raises(InputError) as error:
        SwitchRail(6.0, 24, segments)
    assert error.value.field == field


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"kind": "hinge"}, "heel.kind"),
    ({"kind": "spring"}, "heel.rotational_stiffness"),
    ({"kind": "spring", "rotational_stiffness": -1.0}, "heel.rotational_stiffness"),
    ({"kind": "pin", "rotational_stiffness": 1e5}, "heel.rotational_stiffness"),
    ({"kind": "spring", "rotational_stiffness": math.nan}, "heel.rotational_stiffness"),
])
def test_bad_heels_name_the_field(kwargs, field) -> None:
    with pytest.raises(InputError) as error:
        Heel(**kwargs)
    assert error.value.field == field


# -- in a design file ------------------------------------------------------------------
def repoint_with(rail_changes: dict) -> dict:
    """The bundled REPOINT design file's data with ``rail_changes`` in its [rail]."""
    import tomllib
    from importlib.resources import files

    data = tomllib.loads(files("switchtwin.designs").joinpath("repoint.toml").read_text())
    data["rail"].update(rail_changes)
    return data


#: A planed toe (from 5.2 m: less area, a third of the lateral inertia) on a heel spring.
PLANED = {"segments": [{"end_mm": 5200.0},
                       {"end_mm": 7800.0, "area_mm2": 6000.0, "inertia_lateral_cm4": 170.0,
                        "mass_per_metre_kg": 47.0}],
          "heel": {"kind": "spring", "rotational_stiffness_kNm_per_rad": 500.0}}


def test_a_design_file_gives_the_segments_and_the_heel() -> None:
    from switchtwin.design import lateral_statics, parse_design

    design = parse_design(repoint_with(PLANED))
    rail = design.rail.build()
    assert isinstance(rail, SwitchRail) and not design.rail.prismatic
    assert rail.heel == Heel("spring", 5.0e5)
    toe = rail.element_sections[-1]
    assert (toe.area, toe.inertia_lateral, toe.mass_per_length) == pytest.approx(
        (6000e-6, 170e-8, 47.0))
    assert rail.element_sections[0] == design.rail.section           # the heel's: [rail]'s
    # The physics the file decides: the rail's lateral flexibility at B1, which sets the
    # cams' fit, is the piecewise cantilever's on its heel spring.
    (_, flexibility), = [f for f in lateral_statics(design.rails, design.bearers)[1]
                         if f[0] == "A"]
    b1 = next(b for b in design.bearers if b.name == "B1").position
    assert flexibility == pytest.approx(quadrature_deflection(rail, b1, b1, 1.0, "lateral"),
                                        rel=1e-9)
    prismatic = parse_design(repoint_with({}))
    assert flexibility > lateral_statics(prismatic.rails, prismatic.bearers)[1][0][1]


def test_a_switch_rail_runs_on_both_paths_alike() -> None:
    """No second kernel: the segmented rail on its spring heel runs through the one
    assembly on the fast path and the reference, which agree as on the paper's rail."""
    from switchtwin.accuracy import largest_changes
    from switchtwin.design import parse_design
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.simulate import SolverSettings

    design = parse_design(repoint_with(PLANED))
    normal = load_scenario("normal")
    throw = dataclasses.replace(normal, duration=2.8, commands=normal.commands[:1])
    results = [run_scenario(design, throw, SolverSettings(path=path, output_step=1e-3),
                            profiles=False) for path in ("fast", "reference")]
    assert all(r.result.attrs.get("solver_fallback") in (None, "") for r in results)
    current, _, angle, _, throw_mm = largest_changes(results[0].result, results[1].result,
                                                     1e-3)
    assert current <= 0.05 and angle <= 0.02 and throw_mm <= 0.02, (current, angle, throw_mm)


@pytest.mark.parametrize(("changes", "field"), [
    ({"segments": [{"end_mm": 5100.0}, {"end_mm": 7800.0}]}, "rail.segments[0].end_mm"),
    ({"segments": [{"end_mm": 5200.0}]}, "rail.segments[0].end_mm"),
    ({"segments": [{"end_mm": 7800.0, "area_mm2": -1.0}]}, "rail.segments[0].area_mm2"),
    ({"segments": []}, "rail.segments"),
    ({"heel": {"kind": "pin"}}, "rail.heel.kind"),
    ({"heel": {"kind": "spring"}}, "rail.heel.rotational_stiffness_kNm_per_rad"),
    ({"heel": {"kind": "clamp", "rotational_stiffness_kNm_per_rad": 5.0}},
     "rail.heel.rotational_stiffness_kNm_per_rad"),
])
def test_bad_switch_rail_input_names_the_field(changes, field) -> None:
    from switchtwin.design import parse_design

    with pytest.raises(InputError) as error:
        parse_design(repoint_with(changes))
    assert error.value.field == field


def test_a_misspelt_segment_key_is_an_unknown_key() -> None:
    from switchtwin.design import parse_design
    from switchtwin.errors import UnknownKeyError

    with pytest.raises(UnknownKeyError) as error:
        parse_design(repoint_with({"segments": [{"end_mm": 7800.0, "area_mm": 6000.0}]}))
    assert error.value.field == "rail.segments[0].area_mm"
    assert "area_mm2" in str(error.value)


def test_validate_refuses_a_switch_rail_and_says_why() -> None:
    from switchtwin.design import parse_design
    from switchtwin.validation import validate_rail

    with pytest.raises(InputError, match="closed forms"):
        validate_rail(parse_design(repoint_with(PLANED)))


def test_a_pinned_blade_refuses_statics_and_a_rayleigh_fit() -> None:
    rail = blade(REPOINT, Heel("pin"))
    for call in (lambda: rail.static([PointForce(6.0, lateral=1.0)]),
                 lambda: rail.rayleigh_damping(0.02, 0.02)):
        with pytest.raises(InputError) as error:
            call()
        assert error.value.field == "heel.kind"


def spring_heel_frequency(EI: float, m: float, L: float, k: float) -> float:
    """The lowest bending frequency [Hz] of an Euler-Bernoulli cantilever on a root
    rotational spring (v(0) = 0, EI v''(0) = k v'(0), free tip): the first root of the
    determinant of v = A cosh + B sinh + C cos + D sin (beta x)."""
    from scipy.optimize import brentq

    def determinant(beta: float) -> float:
        bl = beta * L
        ch, sh, c, s = np.cosh(bl), np.sinh(bl), np.cos(bl), np.sin(bl)
        rows = [[1.0, 0.0, 1.0, 0.0],                                   # v(0)
                [EI * beta, -k, -EI * beta, -k],                        # EI v'' = k v'
                [ch, sh, -c, -s],                                       # v''(L)
                [sh, ch, s, -c]]                                        # v'''(L)
        return float(np.linalg.det(np.array(rows)) / np.cosh(bl) ** 2)

    grid = np.linspace(1e-3, 2.0 / L, 400)
    values = [determinant(b) for b in grid]
    first = next(i for i in range(len(grid) - 1) if values[i] * values[i + 1] < 0)
    beta = brentq(determinant, grid[first], grid[first + 1], xtol=1e-14)
    return beta**2 * np.sqrt(EI / m) / (2 * np.pi)


@pytest.mark.parametrize("stiffness", [1e3, 1e5, 1e7])
def test_a_spring_heels_lowest_lateral_mode_is_the_closed_forms(stiffness) -> None:
    """Dynamics on the heel spring, from the characteristic equation (an independent
    truth): Euler-Bernoulli (no shear, no rotary inertia), 33 elements, to 1e-5 (the
    element's frequency error is O(h^4); measured 2e-7)."""
    section = REPOINT.without_shear()
    rail = SwitchRail(7.8, 33, [SectionSegment(7.8, section)], Heel("spring", stiffness),
                      rotary_inertia=False)
    lateral = rail.modes(count=4).of_kind("lateral", 1)[0]
    expected = spring_heel_frequency(section.flexural_rigidity_lateral,
                                     section.mass_per_length, 7.8, stiffness)
    assert lateral == pytest.approx(expected, rel=1e-5)


def test_segment_errors_speak_the_files_units_and_paths() -> None:
    from switchtwin.design import parse_design

    with pytest.raises(InputError) as error:
        parse_design(repoint_with({"segments": [{"end_mm": 5100.0}, {"end_mm": 7800.0}]}))
    assert error.value.field == "rail.segments[0].end_mm" and error.value.value == 5100.0
    assert "236.364 mm" in error.value.allowed and "x 1000" not in error.value.allowed
    data = repoint_with({})
    data["rails"] = [{"name": "A"}, {"name": "B", "segments": [{"end_mm": 7000.0}]}]
    with pytest.raises(InputError) as error:
        parse_design(data)
    assert error.value.field == "rails[1].segments[0].end_mm"
