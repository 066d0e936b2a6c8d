"""FE-Rail validation: the paper's section 2.2 with our parameters.

Every figure is computed here from the design; the paper's own figures are
read from the bundled ``paper_tables.toml`` and shown beside ours, never used
in a calculation.  Rendering (text, JSON, plots) lives elsewhere.

Definitions used in the report:

- *FE*: the clamped Timoshenko FE rail of the design (shear and rotary
  inertia on) at the design's element count.
- *Euler-Bernoulli*: the closed-form cantilever (bending only).
- *Timoshenko*: the closed-form cantilever with bending plus shear
  deflection (statics), or the numerically solved Timoshenko frequency
  equation (dynamics).
- error [%] = 100 (FE - Euler-Bernoulli) / Euler-Bernoulli; the difference
  left is shear deformation, which the Timoshenko column accounts for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from switchtwin.design import Design
from switchtwin.errors import InputError
from switchtwin.rail import ClampedRail, PointForce
from switchtwin.rail import closed_form as cf
from switchtwin.reference import paper_tables

#: Element counts of the mesh-convergence table.
CONVERGENCE_ELEMENTS = (3, 6, 11, 33, 66)
#: Forces of the paper's multiple-force cases (Table 3/4), per active bearer [N].
CASE_VERTICAL_FORCE = 2000.0
CASE_LATERAL_FORCE = 500.0
#: Bearer combinations of the paper's Table 3.
CASES = {1: ("B1", "B2"), 2: ("B1", "B3"), 3: ("B2", "B3"), 4: ("B1", "B2", "B3")}
#: Number of lateral and of vertical modes compared.
N_MODES = 3

PAPER_DIFFERENCES = (
    "The paper's figures differ from ours because its inputs differ, not its method: "
    "its lateral analytical columns imply E I_lat ~ 1.17e6 N m^2 (I ~ 585 cm^4, not the "
    "512.3 cm^4 of its Table 1), so our lateral forces are ~14 % lower and deflections "
    "~14 % larger; its vertical offsets imply ~68-69 kg/m of self-weight, and its Table 2 "
    "implies E I_vert ~ 7.9e6 N m^2 while its Table 4 implies ~ 6.9e6 N m^2, so no single "
    "parameter set reproduces both. The paper's FE-vs-analytical errors (up to 4.5 %) are "
    "far above what a correct Timoshenko element gives (shear only, < 0.2 %)."
)


@dataclass(frozen=True)
class ForceRow:
    """Table 2: the force at B1 [N] that gives a deflection there."""

    direction: str
    deflection_mm: float
    fe_N: float
    euler_bernoulli_N: float
    timoshenko_N: float
    error_vs_euler_bernoulli_percent: float
    relative_error_vs_timoshenko: float
    paper_analytical_N: float
    paper_fe_N: float
    paper_error_percent: float


@dataclass(frozen=True)
class CaseRow:
    """Tables 3/4: maximum displacement [mm] under forces at several bearers."""

    case: int
    bearers: tuple[str, ...]
    direction: str
    fe_mm: float
    euler_bernoulli_mm: float
    timoshenko_mm: float
    error_vs_euler_bernoulli_percent: float
    relative_error_vs_timoshenko: float
    paper_fe_mm: float
    paper_analytical_mm: float


@dataclass(frozen=True)
class FrequencyRow:
    """A natural frequency [Hz], FE against closed forms, with and without shear."""

    direction: str
    mode: int
    fe_timoshenko_Hz: float
    timoshenko_Hz: float
    error_timoshenko_percent: float
    fe_euler_bernoulli_Hz: float
    euler_bernoulli_Hz: float
    error_euler_bernoulli_percent: float
    shear_and_rotary_shift_percent: float


@dataclass(frozen=True)
class ConvergenceRow:
    """FE error against the closed forms at one element count.

    Frequency errors [%] are of the Euler-Bernoulli-limit FE (shear and rotary
    inertia off) against the analytical cantilever; the static error is the
    relative error of the tip deflection under a tip load against the
    Timoshenko closed form (exact at every N: nodal values of this element
    are exact).
    """

    n_elements: int
    lateral_frequency_error_percent: tuple[float, ...]
    vertical_frequency_error_percent: tuple[float, ...]
    timoshenko_vertical_frequency_error_percent: tuple[float, ...]
    tip_load_relative_error: float


@dataclass(frozen=True)
class Profile:
    """A deflected profile for the figure: FE at nodes, closed forms on a fine grid [m]."""

    case: int
    fe_x: NDArray
    fe_lateral: NDArray
    fe_vertical: NDArray
    x: NDArray
    euler_bernoulli_lateral: NDArray
    euler_bernoulli_vertical: NDArray


@dataclass(frozen=True)
class ValidationReport:
    """The whole FE-Rail validation, ready to render."""

    design: str
    n_elements: int
    parameters: dict[str, float]
    forces: list[ForceRow]
    cases: list[CaseRow]
    frequencies: list[FrequencyRow]
    convergence: list[ConvergenceRow]
    convergence_rate_mode3: float
    euler_bernoulli_limit_max_static_error: float
    profiles: list[Profile] = field(repr=False)
    notes: list[str]

    @property
    def max_static_error_vs_euler_bernoulli_percent(self) -> float:
        """Largest |FE - Euler-Bernoulli| over all static rows [%]."""
        values = [abs(r.error_vs_euler_bernoulli_percent) for r in self.forces]
        values += [abs(r.error_vs_euler_bernoulli_percent) for r in self.cases]
        return max(values)

    @property
    def max_static_error_vs_timoshenko(self) -> float:
        """Largest relative |FE - Timoshenko closed form| over all static rows [-]."""
        values = [abs(r.relative_error_vs_timoshenko) for r in self.forces]
        values += [abs(r.relative_error_vs_timoshenko) for r in self.cases]
        return max(values)


class _ClosedForms:
    """Superposed cantilever closed forms for one rail, with and without shear."""

    def __init__(self, rail: ClampedRail) -> None:
        self.rail = rail
        s = rail.section
        self.rigidity = {"lateral": s.flexural_rigidity_lateral,
                         "vertical": s.flexural_rigidity_vertical}
        self.shear = {"lateral": s.shear_rigidity_lateral,
                      "vertical": s.shear_rigidity_vertical}

    def deflection(self, x: NDArray, direction: str, loads: list[tuple[float, float]],
                   self_weight: bool, shear: bool) -> NDArray:
        """Deflection [m] at ``x`` under point loads (position, force) and self-weight."""
        shear_rigidity = self.shear[direction] if shear else math.inf
        total = np.zeros_like(np.asarray(x, dtype=float))
        for position, force in loads:
            total = total + cf.point_load_deflection(x, position, force, self.rail.length,
                                                     self.rigidity[direction], shear_rigidity)
        if self_weight and direction == "vertical":
            q = -self.rail.section.mass_per_length * self.rail.gravity
            total = total + cf.uniform_load_deflection(x, q, self.rail.length,
                                                       self.rigidity[direction],
                                                       shear_rigidity)
        return total


def _relative(value: float, truth: float) -> float:
    return (value - truth) / truth


def _force_rows(design: Design, rail: ClampedRail, closed: _ClosedForms) -> list[ForceRow]:
    paper = paper_tables()["table2_single_force_at_bearer1"]
    tip = design.bearer("B1").position
    rows = []
    for direction, paper_key, with_weight in (("lateral", "horizontal", False),
                                              ("vertical", "vertical", True)):
        component = "lateral" if direction == "lateral" else "vertical"
        unit = rail.static([PointForce(tip, **{component: 1.0})])
        fe_flexibility = float(getattr(unit, component)[rail.node_at(tip)])
        fe_offset = float(rail.static(self_weight=True).vertical[rail.node_at(tip)]
                          ) if with_weight else 0.0
        closed_values = {}
        for shear in (False, True):
            flexibility = float(closed.deflection(np.array([tip]), direction, [(tip, 1.0)],
                                                  False, shear)[0])
            offset = float(closed.deflection(np.array([tip]), direction, [], with_weight,
                                             shear)[0])
            closed_values[shear] = (flexibility, offset)
        for deflection_mm, analytical, fe, error in paper[paper_key]:
            target = deflection_mm * 1e-3
            fe_force = (target - fe_offset) / fe_flexibility
            eb_force = (target - closed_values[False][1]) / closed_values[False][0]
            timo_force = (target - closed_values[True][1]) / closed_values[True][0]
            rows.append(ForceRow(direction, deflection_mm, fe_force, eb_force, timo_force,
                                 100.0 * _relative(fe_force, eb_force),
                                 _relative(fe_force, timo_force), analytical, fe, error))
    return rows


def _case_forces(design: Design, bearers: tuple[str, ...]) -> list[PointForce]:
    return [PointForce(design.bearer(name).position, lateral=CASE_LATERAL_FORCE,
                       vertical=CASE_VERTICAL_FORCE) for name in bearers]


def _case_rows(design: Design, rail: ClampedRail, closed: _ClosedForms
               ) -> tuple[list[CaseRow], list[Profile]]:
    paper = paper_tables()["table4_multiple_forces"]
    rows, profiles = [], []
    fine_x = np.linspace(0.0, rail.length, 400)
    for case, bearers in CASES.items():
        fe = rail.static(_case_forces(design, bearers), self_weight=True)
        profile_values = {}
        for direction, paper_key, force, with_weight in (
                ("lateral", "horizontal", CASE_LATERAL_FORCE, False),
                ("vertical", "vertical", CASE_VERTICAL_FORCE, True)):
            loads = [(design.bearer(name).position, force) for name in bearers]
            fe_profile = getattr(fe, direction)
            index = int(np.argmax(np.abs(fe_profile)))
            eb = closed.deflection(rail.positions, direction, loads, with_weight, False)
            timo = closed.deflection(rail.positions, direction, loads, with_weight, True)
            fe_max = float(fe_profile[index])
            eb_max = float(eb[np.argmax(np.abs(eb))])
            timo_max = float(timo[np.argmax(np.abs(timo))])
            paper_row = next(r for r in paper[paper_key] if r[0] == case)
            rows.append(CaseRow(case, bearers, direction, 1e3 * fe_max, 1e3 * eb_max,
                                1e3 * timo_max, 100.0 * _relative(fe_max, eb_max),
                                _relative(fe_max, timo_max), paper_row[1], paper_row[2]))
            profile_values[direction] = closed.deflection(fine_x, direction, loads,
                                                          with_weight, False)
        profiles.append(Profile(case, rail.positions, fe.lateral, fe.vertical, fine_x,
                                profile_values["lateral"], profile_values["vertical"]))
    return rows, profiles


def _closed_frequencies(rail: ClampedRail, direction: str, count: int,
                        timoshenko: bool) -> NDArray:
    s = rail.section
    rigidity = s.flexural_rigidity_lateral if direction == "lateral" else \
        s.flexural_rigidity_vertical
    if not timoshenko:
        return cf.euler_bernoulli_frequencies(count, rail.length, rigidity, s.mass_per_length)
    shear = s.shear_rigidity_lateral if direction == "lateral" else s.shear_rigidity_vertical
    inertia = s.inertia_lateral if direction == "lateral" else s.inertia_vertical
    return cf.timoshenko_frequencies(count, rail.length, rigidity, shear, s.mass_per_length,
                                     s.density * inertia)


def _fe_frequencies(rail: ClampedRail, direction: str, count: int) -> NDArray:
    modes = rail.modes(count=min(rail.n_dofs, 8 * count + 8))
    found = modes.of_kind(direction, count)
    if found.size < count:
        raise ArithmeticError(f"only {found.size} {direction} modes found with "
                              f"N = {rail.n_elements}")
    return found


def _frequency_rows(design: Design) -> list[FrequencyRow]:
    full = design.rail.build()
    euler = design.rail.build(shear_deformation=False, rotary_inertia=False)
    rows = []
    for direction in ("lateral", "vertical"):
        fe_t = _fe_frequencies(full, direction, N_MODES)
        fe_e = _fe_frequencies(euler, direction, N_MODES)
        an_t = _closed_frequencies(full, direction, N_MODES, timoshenko=True)
        an_e = _closed_frequencies(full, direction, N_MODES, timoshenko=False)
        for mode in range(N_MODES):
            rows.append(FrequencyRow(
                direction, mode + 1, float(fe_t[mode]), float(an_t[mode]),
                100.0 * _relative(fe_t[mode], an_t[mode]), float(fe_e[mode]),
                float(an_e[mode]), 100.0 * _relative(fe_e[mode], an_e[mode]),
                100.0 * _relative(an_t[mode], an_e[mode])))
    return rows


def _convergence_rows(design: Design) -> tuple[list[ConvergenceRow], float]:
    rows = []
    reference = design.rail.build()
    an_e = {d: _closed_frequencies(reference, d, N_MODES, False) for d in ("lateral", "vertical")}
    an_t = _closed_frequencies(reference, "vertical", N_MODES, True)
    for n in CONVERGENCE_ELEMENTS:
        euler = design.rail.build(shear_deformation=False, rotary_inertia=False, n_elements=n)
        full = design.rail.build(n_elements=n)
        errors = {d: tuple(100.0 * (_fe_frequencies(euler, d, N_MODES) / an_e[d] - 1.0))
                  for d in ("lateral", "vertical")}
        timo = tuple(100.0 * (_fe_frequencies(full, "vertical", N_MODES) / an_t - 1.0))
        tip = full.static([PointForce(full.length, vertical=1.0)]).vertical[-1]
        tip_truth = cf.point_load_deflection(full.length, full.length, 1.0, full.length,
                                             full.section.flexural_rigidity_vertical,
                                             full.section.shear_rigidity_vertical)
        rows.append(ConvergenceRow(n, errors["lateral"], errors["vertical"], timo,
                                   float(_relative(tip, tip_truth))))
    # Observed rate of the 3rd vertical Euler-Bernoulli mode between N = 6 and 33.
    pick = [r for r in rows if r.n_elements in (6, 33)]
    rate = math.log(abs(pick[0].vertical_frequency_error_percent[2])
                    / abs(pick[1].vertical_frequency_error_percent[2])) / math.log(33 / 6)
    return rows, rate


def validate_rail(design: Design) -> ValidationReport:
    """Run the FE-Rail validation of the paper's section 2.2 on ``design``: its closed
    forms are of a prismatic rail on a clamped heel, so a design whose rail has segments
    or another heel is refused (``tests/test_switch_rail.py`` holds that rail to the
    piecewise cantilever's integrals instead)."""
    if not design.rail.prismatic:
        raise InputError("rail", "segments or a heel",
                         "a prismatic rail on a clamped heel for validate: the paper's "
                         "closed forms are of one (a switch rail's statics are checked "
                         "against the piecewise cantilever in tests/test_switch_rail.py)")
    rail = design.rail.build()
    closed = _ClosedForms(rail)
    forces = _force_rows(design, rail, closed)
    cases, profiles = _case_rows(design, rail, closed)
    frequencies = _frequency_rows(design)
    convergence, rate = _convergence_rows(design)
    # The same static rows with shear switched off: FE against Euler-Bernoulli.
    thin = design.rail.build(shear_deformation=False)
    thin_rows = _force_rows(design, thin, _ClosedForms(thin)) + \
        _case_rows(design, thin, _ClosedForms(thin))[0]
    thin_error = max(abs(row.relative_error_vs_timoshenko) for row in thin_rows)
    s = rail.section
    parameters = {
        "length_m": rail.length, "n_elements": rail.n_elements, "area_m2": s.area,
        "inertia_lateral_m4": s.inertia_lateral, "inertia_vertical_m4": s.inertia_vertical,
        "mass_per_length_kg_m": s.mass_per_length, "youngs_modulus_Pa": s.youngs_modulus,
        "poisson_ratio": s.poisson_ratio,
        "shear_coefficient_lateral": s.shear_coefficient_lateral,
        "shear_coefficient_vertical": s.shear_coefficient_vertical, "gravity_m_s2": rail.gravity,
    }
    shear_tip = (s.flexural_rigidity_vertical * 3.0
                 / (s.shear_rigidity_vertical * rail.length**2))
    notes = [
        "FE - Euler-Bernoulli is shear deformation alone: the FE agrees with the Timoshenko "
        "closed form (bending + shear) to the column FE/Timo-1, and with shear switched off "
        f"it equals Euler-Bernoulli to {thin_error:.1e} relative (round-off).",
        f"Shear adds {100 * shear_tip:.3f} % to a vertical tip-load deflection "
        f"(3 EI / (kappa G A L^2), kappa = {s.shear_coefficient_vertical}); where the "
        "vertical case is a small net of upward forces and downward self-weight, the "
        "relative share grows.",
        "Frequencies: shear deformation and rotary inertia lower the higher vertical modes "
        "by ~1-2 %: that is Timoshenko-beam physics, checked against the Timoshenko "
        "frequency equation, not an FE error.",
        PAPER_DIFFERENCES,
    ]
    return ValidationReport(design.name, rail.n_elements, parameters, forces, cases,
                            frequencies, convergence, rate, thin_error, profiles, notes)
