#!/usr/bin/env python3
"""The reference pages that are made from the code, so that they cannot drift from it.

``docs/hooks.py`` calls :func:`pages` when MkDocs builds the site; run on its own,

    python docs/gen_reference.py [FOLDER]

writes the same pages into FOLDER (default: prints their names and sizes).

What each page is made from:

- ``reference/design-keys.md``: every key of every table of
  :data:`switchtwin.design.DESIGN_KEYS` (the schema the design validator reads with).
  Its allowed values are the validator's own words: :func:`switchtwin.design.parse_design`
  is asked with a probe value in that one field (below range, then far above it; for
  text an empty string and an unknown option; for a flag a string) of the bundled
  ``repoint`` design, or of ``repoint`` with the examples on the page for the tables it
  lacks, and a rejection *at that field* is kept (the web app's form does the same,
  :mod:`switchtwin.web.form`).  Units are those the validator states, else the unit
  :data:`switchtwin.design._DRIVE_KEYS` gives, else the key's suffix.  Values and notes
  come from ``switchtwin/designs/repoint.toml``.  Meanings: the attribute docstrings of
  :class:`switchtwin.parts.drive.DriveParameters` for the drive keys, else
  :data:`MEANINGS` below (a test checks that every schema key has one and that none is
  left over).
- ``reference/scenario-keys.md``: :data:`switchtwin.scenarios.SCENARIO_KEYS` and
  :data:`switchtwin.scenarios.FAULT_KEYS`, probed with
  :func:`switchtwin.scenarios.parse_scenario` on the bundled scenarios and on the fault
  examples below.
- ``reference/sweep-keys.md``: :data:`switchtwin.sweep.spec.SWEEP_KEYS` and the
  ``[sensitivity]`` and ``[optimise]`` tables (their keys from those modules' docstrings,
  which are TOML), probed with :func:`switchtwin.sweep.spec.parse_sweep` on
  ``examples/radii_sweep.toml``.
- ``reference/cli.md``: ``switchtwin --help`` and each command's ``--help``, from
  :func:`switchtwin.cli.build_parser`.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import inspect
import math
import os
import re
import sys
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:                 # document the checkout being built
    sys.path.insert(0, str(ROOT))

Path_ = tuple[str | int, ...]

#: Probes tried on a field, by the kind of its value; every rejection at that field is
#: kept (in this order), so a number shows its lower bound and, if it has one, its upper.
PROBES: dict[str, tuple[Any, ...]] = {
    "number": (-1.0, 1e12),
    "integer": (-1, 10**9),
    "text": ("", "\u2400not-an-option"),
    "boolean": ("not a boolean",),
    "list": ("not a list",),
}
#: The order in which probes are tried on a key the example file does not have.
ABSENT_PROBES = ("number", "text", "boolean")

# -- meanings ----------------------------------------------------------------------------
#: Meaning of each key, by its table's schema path and key.  Keys of ``rails[]`` (and
#: its sub-tables) and of ``drives[]`` are those of ``rail`` and ``drive`` unless given
#: here (:data:`SAME_AS`); the drive's physical keys take their meaning from
#: ``DriveParameters``' docstring.
MEANINGS: dict[str, str] = {
    # top level
    ".name": "the design's name (reports and figures)",
    ".rail": "the moving rails' shared data: table `[rail]`",
    ".rails": "the rails, by name, each any `[rail]` key of its own (default: rails `A` "
              "and `B`, both `[rail]`): list `[[rails]]`",
    ".bearers": "the actuator bearers: list `[[bearers]]`",
    ".cam": "the cams' clearance and fit: table `[cam]`",
    ".drive": "every drive's motor, gearhead and cam: table `[drive]`",
    ".supply": "the supply and its cable: table `[supply]`",
    ".drives": "the drives, each on a bearer and a rail, with values of its own (default: "
               "one per bearer and rail, `B1M1` on the bearer's first rail, `B1M2` on its "
               "second): list `[[drives]]`",
    ".end_stops": "the cams' end stops (absent: the defaults in `DriveParameters`): table "
                  "`[end_stops]`",
    ".protection": "limit switches, over-current trip, stall time-out, thermal model "
                   "(absent: the defaults in `DriveParameters`): table `[protection]`",
    ".contact": "the cam pin against its hopper: table `[contact]`",
    ".deck": "the decks under the bearers' rail nodes: table `[deck]`",
    ".hopper": "the hoppers that link the rails at each bearer: table `[hopper]`",
    ".support": "the sleeper supports' shared law (needed with `[[supports]]`): table "
                "`[support]`",
    ".supports": "the sleeper supports, each at a node of the rails it carries: list "
                 "`[[supports]]`",
    ".stretcher_bars": "axial links between two rails: list `[[stretcher_bars]]`",
    ".stock_rail": "the stock rails' contact law (needed with `[[stock_rail_contacts]]`): "
                   "table `[stock_rail]`",
    ".stock_rail_contacts": "where each rail bears on its stock rail: list "
                            "`[[stock_rail_contacts]]`",
    ".obstructions": "an object in an open gap at a stock-rail contact node: list "
                     "`[[obstructions]]`",
    ".model": "numerical model choices: table `[model]`",
    ".drive_rod": "the drive rods of the drive-rod bearers (needed with `mechanism = "
                  "\"drive-rod\"`): table `[drive_rod]`",
    ".back_drives": "linkages that drive another node of a rail from a drive-rod bearer's "
                    "node: list `[[back_drives]]`",
    "bearers[].mechanism": "`\"cam\"` (default: an actuator bearer's cams, each pin in its "
                           "hopper) or `\"drive-rod\"` (a point machine's crank and its "
                           "drive rod on the rail's node: stroke 2 r, no lift, deck or "
                           "hopper; the cam keys are refused)",
    "bearers[].crank_radius_mm": "drive-rod: the crank's radius r (stroke 2 r)",
    "drive_rod.stiffness_kN_per_mm": "axial stiffness of the rod and its pins",
    "drive_rod.damping_N_s_per_mm": "its damping",
    "drive_rod.play_mm": "its pins' total free travel (0: none)",
    "drive_rod.smoothing_mm": "width of its C1 onsets",
    "back_drives[].name": "its name (default `BD1`, `BD2`, ...)",
    "back_drives[].rail": "the rail it acts on",
    "back_drives[].from": "the drive-rod bearer on that rail whose node drives it",
    "back_drives[].position_mm": "its node on the rail, where no other site is",
    "back_drives[].ratio": "its stroke over the drive point's",
    "back_drives[].adjustment_mm": "its adjustment error: its target's offset at its node "
                                   "(default 0)",
    "back_drives[].stiffness_kN_per_mm": "its linkage's stiffness",
    "back_drives[].damping_N_s_per_mm": "its linkage's damping",
    "back_drives[].play_mm": "its joints' total free travel",
    "back_drives[].smoothing_mm": "width of its C1 onsets",
    ".lock": "a point machine's lock (needed with a bearer's `lock_contacts`): table "
             "`[lock]`",
    ".detection": "detection of a point machine's end positions (with locks): table "
                  "`[detection]`",
    "bearers[].lock_contacts": "drive-rod: the two stock-rail contacts whose gaps its lock "
                               "(and detection) reads, the rail that closes at the low end "
                               "of its travel, then the one that closes at the high end",
    "lock.zone_deg": "how far from each end of the travel the lock engages",
    "lock.gap_mm": "the largest gap of the closing rail to its stock rail at which the lock "
                   "engages (between the gauges it must and must not lock with)",
    "detection.make_mm": "detection is made where the closed rail's gap falls to this",
    "detection.break_mm": "and broken where it rises to this (> make_mm)",
    "protection.throw_time_limit_s": "the throw-time supervision: a drive still powered this "
                                     "long after a command is cut",
    ".control": "the controllers: table `[control]` and one `[control.NAME]` each",
    # [rail]
    "rail.length_mm": "length L of the moving rail, from its heel (the clamp, x = 0) to "
                      "its free end",
    "rail.elements": "number N of equal Timoshenko elements (nodes every L / N: bearers, "
                     "supports and contacts sit on nodes)",
    "rail.area_mm2": "cross-section area A",
    "rail.inertia_lateral_cm4": "second moment of area for lateral bending (in y, about "
                                "the vertical axis)",
    "rail.inertia_vertical_cm4": "second moment of area for vertical bending (in z, about "
                                 "the lateral axis)",
    "rail.torsion_constant_cm4": "Saint-Venant torsion constant J",
    "rail.polar_inertia_cm4": "polar second moment of area (the torsional rotary inertia)",
    "rail.mass_per_metre_kg": "mass per length [kg/m]",
    "rail.youngs_modulus_GPa": "Young's modulus E",
    "rail.poisson_ratio": "Poisson's ratio nu (shear modulus G = E / (2 (1 + nu)))",
    "rail.shear_coefficient_lateral": "Timoshenko shear coefficient kappa for lateral "
                                      "bending (`inf`: no shear deformation)",
    "rail.shear_coefficient_vertical": "Timoshenko shear coefficient kappa for vertical "
                                       "bending (`inf`: no shear deformation)",
    "rail.gravity": "gravitational acceleration for the rail's self-weight [m/s^2] (0: none)",
    "rail.damping": "the rail's damping law: table `[rail.damping]`",
    "rail.segments": "a switch rail's sections heel to toe: list `[[rail.segments]]` "
                     "(absent: one section, the prismatic rail)",
    "rail.heel": "the rail's heel: table `[rail.heel]` (absent: a clamp)",
    "rail.damping.model": "`\"rayleigh\"`: D = phi1 M + phi2 K fitted to two ratios; "
                          "`\"modal\"`: constant modal damping",
    "rail.damping.ratio": "modal: the damping ratio of every mode of the rail's basis",
    "rail.damping.ratios": "modal: one damping ratio per mode, lowest first (instead of "
                           "`ratio`)",
    "rail.damping.ratio_first_lateral": "rayleigh: damping ratio at the first lateral "
                                        "frequency",
    "rail.damping.ratio_first_vertical": "rayleigh: damping ratio at the first vertical "
                                         "frequency",
    "rail.segments[].end_mm": "where the segment ends, from the heel (a node; the last "
                              "ends at the rail's length)",
    "rail.segments[].*": "the section value of this segment (the rest are `[rail]`'s)",
    "rail.heel.kind": "`\"clamp\"` or `\"spring\"` (a rotational spring about the vertical "
                      "axis); a pinned heel only in the Python API",
    "rail.heel.rotational_stiffness_kNm_per_rad": "spring heel: its rotational stiffness",
    "rails[].name": "the rail's name (bearers, drives and supports name their rails)",
    # [[bearers]]
    "bearers[].name": "the bearer's name (`B1`, ...)",
    "bearers[].rails": "the rails it acts on (default: every rail)",
    "bearers[].position_mm": "position x from the heel: a node of every rail it is on, "
                             "used by no other bearer",
    "bearers[].cam_radius_mm": "its cams' radius r: the lift r, and the throw 2 r unless "
                               "`[cam] fit = \"lateral\"` fits the lateral semi-axis",
    "bearers[].required_clearance_mm": "the lift the requirements ask of this bearer "
                                       "(0: none)",
    "bearers[].deck": "a deck under each of its rail nodes (default true)",
    "bearers[].hopper": "a hopper linking its rails' nodes (default: true on two or more "
                        "rails; false on one)",
    # [cam]
    "cam.clearance_mm": "the pin's top below the hopper at rest, so the decks carry the "
                        "rails at rest; smaller than every cam's vertical radius",
    "cam.fit": "`\"lateral\"`: each crank's lateral semi-axis follows the rail's lateral "
               "bending shape through the first bearer's throw; `\"none\"`: both "
               "semi-axes are the bearer's `cam_radius_mm`",
    # [drive] (the rest from DriveParameters)
    "drive.motor_constants": "`\"consistent\"`: one motor constant K = K_T = K_b; "
                             "`\"paper\"`: K_T and K_b apart (give `back_emf_V_s_per_rad`; "
                             "not energy-consistent)",
    "drive.brake": "a holding brake that engages on power loss (`brake_torque_Nm`)",
    "drive.back_emf_V_s_per_rad": "K_b, only with `motor_constants = \"paper\"`",
    "drive.cable_resistance_ohm": "a drive's own supply-cable loop resistance: read in a "
                                  "`[[drives]]` entry (the shared cable is `[supply]`'s)",
    # [supply]
    "supply.voltage_V": "the supply voltage: every drive's voltage limit |V| <= V",
    "supply.cable_length_m": "length of the cable from the supply to each motor (two "
                             "conductors: loop resistance 2 L rho / A)",
    "supply.cable_cross_section_mm2": "cross-section A of each conductor",
    "supply.cable_resistivity_ohm_mm2_per_m": "the conductors' resistivity rho (default "
                                              "copper at 20 degC, 1/58)",
    # [[drives]]
    "drives[].bearer": "the bearer it sits on",
    "drives[].rail": "the rail its cam acts on (one its bearer is on, with no other drive)",
    "drives[].name": "its name (default `B{b}M{k}`, k the rail's place on the bearer)",
    "drives[].cam_radius_mm": "its cam's own lateral radius (default the bearer's, or the "
                              "fitted one)",
    "drives[].cam_vertical_radius_mm": "its cam's own vertical radius (default its own "
                                       "lateral radius if given, else the bearer's)",
    # [end_stops]
    "end_stops.margin_deg": "where the stops begin, beyond 0 and 180 deg of cam angle",
    "end_stops.stiffness_Nm_per_rad": "the stops' stiffness (0: no stops)",
    "end_stops.damping_Nm_s_per_rad": "the stops' damping",
    "end_stops.smoothing_deg": "overtravel over which a stop's contact sets in (C1)",
    # [protection]
    "protection.limit_switch_margin_deg": "limit switches that open a drive this far "
                                          "beyond 0 and 180 deg (negative: inside the "
                                          "travel, a point machine's end-of-stroke "
                                          "cut-off; `false`: none)",
    "protection.trip_current_A": "over-current trip level",
    "protection.trip_time_s": "how long the current must exceed the trip level",
    "protection.diode_voltage_V": "forward voltage V_f of a freewheel diode (a power "
                                  "loss with `terminal = \"diode\"`)",
    "protection.stall_current_A": "stall time-out level: a powered drive whose current "
                                  "stays above it for `stall_time_s` is cut",
    "protection.stall_time_s": "how long at the stall level before the drive is cut",
    "protection.thermal_resistance_K_per_W": "the winding's thermal resistance to ambient "
                                             "R_th",
    "protection.thermal_capacity_J_per_K": "the winding's heat capacity C_th (0: no "
                                           "thermal model)",
    "protection.ambient_temperature_C": "ambient temperature, where the winding starts "
                                        "[degC]",
    "protection.trip_temperature_C": "winding temperature above which a powered drive is "
                                     "cut [degC]",
    # [contact]
    "contact.law": "`\"hopper-walls\"` (the pin against the hopper's floor and the slot's "
                   "two walls, from one potential), `\"pin-in-slot\"` (faded springs) or "
                   "`\"paper\"` (the paper's literal law)",
    "contact.stiffness_vertical_N_per_mm": "the pin under the hopper's floor",
    "contact.damping_vertical_N_s_per_mm": "damping along the vertical depth",
    "contact.stiffness_lateral_N_per_mm": "the pin against the slot's walls",
    "contact.damping_lateral_N_s_per_mm": "damping along the lateral depth",
    "contact.engagement_depth_mm": "how far the slot's walls reach below the hopper's "
                                   "underside",
    "contact.slot_half_width_mm": "the slot walls' outer faces from the slot's centre "
                                  "(pin-in-slot: its capture half-width); at most half "
                                  "`hopper_width_mm`",
    "contact.hopper_width_mm": "width of the hopper's underside",
    "contact.edge_fade_mm": "rounding of the slot's and the hopper's edges; smaller than "
                            "`slot_half_width_mm`",
    "contact.smoothing_mm": "C1 smoothing of the contact onset",
    "contact.slot_clearance_mm": "hopper-walls: the walls' inner faces, the pin's play "
                                 "each way (0: the pin fits the slot)",
    # [deck], [hopper]
    "deck.stiffness_N_per_mm": "a deck's vertical stiffness (unilateral: z >= 0, no "
                               "friction)",
    "deck.damping_N_s_per_mm": "a deck's damping",
    "deck.smoothing_mm": "C1 onset of the deck contact",
    "hopper.stiffness_N_per_mm": "the spring joining the rails' nodes at a bearer, in y "
                                 "and z",
    "hopper.damping_N_s_per_mm": "its damping",
    # [support], [[supports]]
    "support.stiffness_N_per_mm": "vertical stiffness of a sleeper's unilateral contact",
    "support.damping_N_s_per_mm": "its damping",
    "support.smoothing_mm": "C1 onset of the contact",
    "support.friction_coefficient": "Coulomb friction mu on the rail's sideways motion "
                                    "(stick and slip as state events)",
    "support.tangential_stiffness_N_per_mm": "the stuck contact's shear spring (a stuck "
                                             "node moves mu N / k_t before it slips)",
    "support.tangential_damping_N_s_per_mm": "the stuck contact's shear damping",
    "supports[].name": "its name (default `S1`, `S2`, ...)",
    "supports[].position_mm": "a node of every rail it carries, where no other site is "
                              "(not the heel)",
    "supports[].rails": "the rails it carries (default: every rail)",
    "supports[].friction_coefficient": "its own friction coefficient (default "
                                       "`[support]`'s)",
    # [[stretcher_bars]]
    "stretcher_bars[].name": "its name (default `SB1`, `SB2`, ...)",
    "stretcher_bars[].position_mm": "a node of both its rails, where no bearer, support or "
                                    "contact is",
    "stretcher_bars[].rails": "the two rails it ties (default the design's first two)",
    "stretcher_bars[].stiffness_kN_per_mm": "axial stiffness k along y",
    "stretcher_bars[].damping_N_s_per_mm": "axial damping",
    "stretcher_bars[].play_mm": "the bolts' total free travel (0: a tight bar); beyond "
                                "it the force is k (|s| - play / 2)",
    "stretcher_bars[].smoothing_mm": "width of its C1 onsets, centred on the play",
    # stock rails
    "stock_rail.stiffness_N_per_mm": "lateral stiffness of the unilateral stock-rail "
                                     "contact",
    "stock_rail.damping_N_s_per_mm": "its damping",
    "stock_rail.smoothing_mm": "C1 onset of the contact",
    "stock_rail_contacts[].rail": "the rail (one entry per rail)",
    "stock_rail_contacts[].side": "where its stock rail is: `\"+y\"` or `\"-y\"`",
    "stock_rail_contacts[].face_mm": "the rail's lateral displacement at which it touches "
                                     "the stock rail: one value, or one per node (not "
                                     "inside the rail at rest)",
    "stock_rail_contacts[].positions_mm": "its contact nodes, where no other site is",
    "stock_rail_contacts[].name": "prefix of the contacts' names (default `SR` and the "
                                  "rail's name; numbered from the heel)",
    "obstructions[].rail": "a rail with stock-rail contacts",
    "obstructions[].position_mm": "one of that rail's contact nodes (one obstruction a "
                                  "node)",
    "obstructions[].thickness_mm": "its thickness, less than the open gap at rest there",
    # [model]
    "model.rail_basis": "`\"reduced\"` (Ritz: static shapes for loads at every port and "
                        "self-weight, plus low modes) or `\"full\"` (every FE mode)",
    "model.low_modes": "bending modes the reduced basis keeps (at most 4 N)",
    # [control]
    "control.use": "the controller scenarios use unless they name one",
    "control.sampling_rate_Hz": "every loop at this rate, exact readings, no delay "
                                "(0: continuous); for every controller without sampling "
                                "keys of its own",
    "control.position_rate_Hz": "per-loop sampling: the position loop's rate (0: analog)",
    "control.speed_rate_Hz": "per-loop sampling: the speed loop's rate (0: analog)",
    "control.current_rate_Hz": "per-loop sampling: the current loop's rate (0: analog)",
    "control.speed_sensor": "`\"encoder\"` (motor-encoder difference over the speed "
                            "period) or `\"tachometer\"` (the motor speed sampled)",
    "control.cam_encoder_counts": "counts per cam revolution of the position reading "
                                  "(0: exact)",
    "control.motor_encoder_counts": "counts per motor revolution of the speed estimate "
                                    "(0: exact)",
    "control.adc_bits": "the current ADC's resolution (0: exact reading)",
    "control.adc_full_scale_A": "the current ADC's full scale (above the current limit)",
    "control.computation_delay_periods": "delay of the output, in periods of the fastest "
                                         "sampled loop (0, 0.25, 0.5, 0.75 or 1)",
    "control.*.kind": "`\"cascade\"` (default: the cascaded PI loops) or "
                      "`\"direct-on-line\"` (a point machine's contactor: the supply in the "
                      "commanded direction until the end-of-stroke limit switch cuts it; "
                      "only in a design whose bearers are all drive-rod)",
    "control.*.command_duration_s": "duration of the shaped (sigmoid) command for each "
                                    "step of cam angle",
    "control.*.speed_feedforward": "add the command's rate n theta_cmd' to the speed "
                                   "reference",
    "control.*.position_kp_per_s": "position loop's proportional gain (motor-speed "
                                   "reference per rad of cam-angle error)",
    "control.*.position_ki_per_s2": "position loop's integral gain",
    "control.*.speed_kp_A_s_per_rad": "speed loop's proportional gain",
    "control.*.speed_ki_A_per_rad": "speed loop's integral gain",
    "control.*.current_kp_V_per_A": "current loop's proportional gain",
    "control.*.current_ki_V_per_A_s": "current loop's integral gain",
    "control.*.speed_limit_rad_s": "limit on the motor-speed reference",
    "control.*.current_limit_A": "limit on the current reference",
}
#: Tables whose keys mean what another table's do.
SAME_AS = {"rails[]": "rail", "rails[].segments[]": "rail.segments[]",
           "rails[].heel": "rail.heel", "rails[].damping": "rail.damping",
           "drives[]": "drive", "control.*": "control"}

#: What each table is, shown above its keys.
TABLES: dict[str, str] = {
    "": "The top level: the design's name and its tables.",
    "rail": "The moving rail: a Timoshenko FE beam from its heel (x = 0) to its free end; "
            "shared by every rail unless `[[rails]]` gives a rail its own values.",
    "rail.damping": "The rail's damping law. `model = \"rayleigh\"` takes "
                    "`ratio_first_lateral` and `ratio_first_vertical`; `model = \"modal\"` "
                    "takes `ratio` or `ratios` (exactly one).",
    "rail.segments[]": "A switch rail (blade) whose section changes along it: heel to toe, "
                       "each entry an `end_mm` and the section keys of `[rail]` that "
                       "change there.",
    "rail.heel": "The rail's heel: a clamp (default) or a rotational spring.",
    "rails[]": "Rails by name; each entry may give any key of `[rail]` (and its "
               "sub-tables) a value of its own.",
    "rails[].segments[]": "A named rail's own segments (as `[[rail.segments]]`).",
    "rails[].heel": "A named rail's own heel (as `[rail.heel]`).",
    "rails[].damping": "A named rail's own damping (as `[rail.damping]`; keys not given "
                       "are `[rail.damping]`'s).",
    "bearers[]": "The actuator bearers: where each sits and its cams.",
    "cam": "The cams of every bearer.",
    "drive": "Every drive's motor, gearhead and cam (the shared values; a `[[drives]]` "
             "entry may give its own).",
    "supply": "The supply, and optionally the cable from it to each motor.",
    "drives[]": "The drives, one per cam: a bearer and a rail, and any `[drive]` key with "
                "this drive's own value.",
    "end_stops": "Stiff unilateral stops on each cam a little beyond its travel.",
    "protection": "Each drive's protection: limit switches, over-current trip, stall "
                  "time-out, and the winding's thermal model and trip.",
    "contact": "The cam pin against its hopper.",
    "deck": "The unilateral deck under each bearer's rail nodes.",
    "hopper": "The spring-damper joining the rails' nodes at each bearer.",
    "support": "The sleeper supports' shared law: vertically a unilateral contact, "
               "laterally Coulomb friction that sticks and slips.",
    "supports[]": "The sleeper supports.",
    "stretcher_bars[]": "Axial links between two rails' nodes at one position (along y).",
    "stock_rail": "The contact law of the stock rails the blades bear on.",
    "stock_rail_contacts[]": "Per rail: which side its stock rail is on, the contact nodes "
                             "and where the rail touches.",
    "obstructions[]": "Objects in the open gap at a stock-rail contact node.",
    "model": "Numerical model choices.",
    "drive_rod": "The drive rods of the drive-rod bearers: a point machine's crank pushing "
                 "its rail's node through the rod (the stretcher bar's law).",
    "back_drives[]": "Back drives: a linkage from a drive point's node to another node of "
                     "its rail, with a stroke ratio and an adjustment error.",
    "lock": "A point machine's lock: where it engages and the gap it needs.",
    "detection": "Detection of a point machine's end positions, with hysteresis.",
    "control": "The controllers: the one scenarios use, and sampling for every controller "
               "without sampling keys of its own (all per-loop keys or none).",
    "control.*": "One named controller (`[control.final]`, `[control.C1]`, ...): its "
                 "cascaded PI gains and limits, command shaping, and optionally its own "
                 "sampling.",
}

#: Tables the bundled repoint design lacks: examples added to it to probe their keys,
#: shown on the page.  Each must be accepted by the validator (the build fails if not).
DESIGN_EXAMPLES: dict[str, str] = {
    "rails": '''\
# Two named rails; B is a switch rail on a spring heel, planed towards its toe.
[[rails]]
name = "A"

[[rails]]
name = "B"
elements = 33

[rails.heel]
kind = "spring"
rotational_stiffness_kNm_per_rad = 500.0

[rails.damping]                # keys not given here are [rail.damping]'s
ratio_first_lateral = 0.03

[[rails.segments]]
end_mm = 5200.0                # node 22 of 33
[[rails.segments]]
end_mm = 7800.0
area_mm2 = 4800.0
mass_per_metre_kg = 37.6
inertia_lateral_cm4 = 120.0
''',
    "rail.segments": '''\
# The shared rail as a switch rail: full section to 5200 mm, planed to the toe.
[[rail.segments]]
end_mm = 5200.0
[[rail.segments]]
end_mm = 7800.0
area_mm2 = 4800.0
mass_per_metre_kg = 37.6
inertia_lateral_cm4 = 120.0

[rail.heel]
kind = "spring"
rotational_stiffness_kNm_per_rad = 500.0
''',
    "drives": '''\
# One drive per bearer on rail A, B3's with a motor of its own.
[[drives]]
bearer = "B1"
rail = "A"

[[drives]]
bearer = "B2"
rail = "A"

[[drives]]
bearer = "B3"
rail = "A"
name = "B3M1"
resistance_ohm = 0.8
torque_constant_Nm_per_A = 0.6
cam_radius_mm = 48.64
cam_vertical_radius_mm = 47.2
cable_resistance_ohm = 0.5
''',
    "supply": '''\
# 300 m of 2.5 mm^2 copper from the supply to each motor.
[supply]
voltage_V = 110.0
cable_length_m = 300.0
cable_cross_section_mm2 = 2.5
cable_resistivity_ohm_mm2_per_m = 0.0172
''',
    "stretcher_bars": '''\
# A bar near the toe (node 29 of 33), 20 kN/mm axial, 1 mm of play.
[[stretcher_bars]]
name = "SB1"
position_mm = 6854.545455
rails = ["A", "B"]
stiffness_kN_per_mm = 20.0
damping_N_s_per_mm = 0.5
play_mm = 1.0
smoothing_mm = 0.2
''',
    "stock_rail": '''\
# Stock rails at nodes 31 and 32: rail A's closed at rest (-y), rail B's where B's
# nodes end the throw (+y); 5 mm of ballast in B's gap at node 32.
[stock_rail]
stiffness_N_per_mm = 50000.0
damping_N_s_per_mm = 20.0
smoothing_mm = 0.1

[[stock_rail_contacts]]
rail = "A"
side = "-y"
face_mm = 0.0
positions_mm = [7327.272727, 7563.636364]

[[stock_rail_contacts]]
rail = "B"
side = "+y"
face_mm = [122.1, 127.1]
positions_mm = [7327.272727, 7563.636364]
name = "SRB"

[[obstructions]]
rail = "B"
position_mm = 7563.636364
thickness_mm = 5.0
''',
    "rail.damping": '''\
# Constant modal damping: 2 % on every mode of the rail's basis.
[rail.damping]
model = "modal"
ratio = 0.02
''',
    "rail.damping.ratios": '''\
# Constant modal damping, one ratio per mode of the basis, lowest first (the rest: 0).
[rail.damping]
model = "modal"
ratios = [0.02, 0.02, 0.03]
''',
    "control": '''\
# Every controller without sampling keys of its own sampled as a drive runs it.
[control]
use = "final"
sampling_rate_Hz = 0.0
position_rate_Hz = 250.0
speed_rate_Hz = 1000.0
current_rate_Hz = 0.0
speed_sensor = "encoder"
cam_encoder_counts = 65536
motor_encoder_counts = 16384
adc_bits = 0
adc_full_scale_A = 0.0
computation_delay_periods = 1.0
''',
    "drive_rod": '''\
# A point machine instead of REPOINT's bearers: one drive-rod bearer on both rails (its
# [cam], [contact], [deck] and [hopper] tables go), a back drive at the toe, and a
# direct-on-line contactor as a controller.
[[bearers]]
name = "P1"
position_mm = 7090.909091
mechanism = "drive-rod"
crank_radius_mm = 60.0

[drive_rod]
stiffness_kN_per_mm = 50.0
damping_N_s_per_mm = 5.0
play_mm = 0.5
smoothing_mm = 0.1

[[back_drives]]
name = "BD1"
rail = "A"
from = "P1"
position_mm = 7800.0
ratio = 1.1
adjustment_mm = 0.5
stiffness_kN_per_mm = 20.0
damping_N_s_per_mm = 2.0
play_mm = 1.0
smoothing_mm = 0.2

[control.contactor]
kind = "direct-on-line"
command_duration_s = 1.6
''',
    "bearers": '''\
# (in repoint.toml's [[bearers]]) a bearer on one rail, without deck or hopper:
rails = ["A"]
deck = false
hopper = false
''',
}

#: Fault entries for the scenario page, one per kind and form, each added in turn to the
#: bundled ``normal`` scenario and accepted by the validator.
FAULT_EXAMPLES: dict[str, str] = {
    "power loss of a bearer": '''\
[[faults]]
kind = "power_loss"
bearer = "B1"
time_s = 1.8
''',
    "power loss of drives, shorted terminals": '''\
[[faults]]
kind = "power_loss"
drives = ["B3M1", "B3M2"]
time_s = 2.2
terminal = "short"          # "open" (default) | "short" | "diode"
''',
    "cam jam": '''\
[[faults]]
kind = "cam_jam"
drive = "B3M2"
time_s = 1.5
''',
    "sensor freeze": '''\
[[faults]]
kind = "sensor_freeze"
drive = "B1M1"
time_s = 1.5
''',
    "drift": '''\
[[faults]]
kind = "drift"
drive = "B2M1"
parameter = "resistance"    # "resistance" | "torque_constant"
time_s = 0.0
factor = 1.5
duration_s = 10.0
''',
}

SCENARIO_MEANINGS: dict[str, str] = {
    ".name": "the scenario's name (reports, figures, sweep rows)",
    ".description": "one sentence on what happens (reports and figure titles)",
    ".duration_s": "simulated time from rest",
    ".powered_bearers": "the bearers powered from t = 0 (a list of names, or `\"all\"`); "
                        "every other bearer's drives are unpowered from the start",
    ".controller": "a `[control.NAME]` of the design (default its `[control] use`)",
    ".brake": "overrides the design's `[drive] brake`",
    ".commands": "the cam-angle commands: list `[[commands]]`",
    ".faults": "what fails and when: list `[[faults]]`",
    ".paper": "the source paper's figures for this scenario, printed beside the run's: "
              "table `[paper]`",
    "commands[].time_s": "when the step is commanded (each later than the one before, "
                         "within the run)",
    "commands[].angle_deg": "the cam angle it commands (shaped by the controller's "
                            "`command_duration_s`)",
    "faults[].kind": "`\"power_loss\"`, `\"cam_jam\"`, `\"sensor_freeze\"` or `\"drift\"`",
    "faults[].time_s": "when it happens (within the run)",
    "faults[].terminal": "power_loss: the unpowered drives' terminals, `\"open\"` (default: "
                         "current 0), `\"short\"` (the motor brakes into its own "
                         "resistance) or `\"diode\"` (a freewheel diode)",
    "faults[].bearer": "power_loss: every drive of this bearer (instead of `drives`)",
    "faults[].drives": "power_loss: the drives, by name (instead of `bearer`)",
    "faults[].drive": "cam_jam, sensor_freeze, drift: the drive",
    "faults[].parameter": "drift: `\"resistance\"` or `\"torque_constant\"` (with one motor "
                          "constant the back-EMF constant drifts with it)",
    "faults[].factor": "drift: the parameter's final value over its nominal one",
    "faults[].duration_s": "drift: how long it drifts, linearly, to `factor` (0: a step); "
                           "then held",
    "paper.settling_s": "the paper's settling time",
    "paper.peak_current_A": "the paper's peak motor current",
    "paper.peak_current_drive": "the drive the paper's peak current is of",
    ".obstructions": "objects in the gaps of stock-rail contacts for this run (a gauge "
                     "test): list `[[obstructions]]`",
    ".expect": "what a standard's gauge test asks of the first move, where it differs from "
               "a normal throw: table `[expect]`",
    "obstructions[].contact": "the stock-rail contact, by name (e.g. `\"SRR4\"`)",
    "obstructions[].thickness_mm": "the object's thickness (less than the gap there at rest)",
    "expect.locked": "`false`: the lock must not engage",
    "expect.detected": "`false`: detection must not be made",
}

SWEEP_MEANINGS: dict[str, str] = {
    ".design": "bundled design name or path, relative to the sweep file (default "
               "`repoint`)",
    ".scenarios": "bundled scenario names or scenario files; each point runs on every one",
    ".metrics": "metric names or patterns (`lift_*`) kept in the rows (default: all; the "
                "verdicts are always kept)",
    ".series": "keep each run's time series as NetCDF in `OUT/series/`",
    ".sampling": "how the points are drawn: table `[sampling]`",
    ".values": "the values varied, by dotted name: list `[[values]]`",
    ".plot": "figures after the sweep: table `[plot]`",
    ".sensitivity": "read by `switchtwin sensitivity`: table `[sensitivity]`",
    ".optimise": "read by `switchtwin optimise`: table `[optimise]`",
    "sampling.method": "`\"grid\"` (the full product), `\"lhs\"`, `\"sobol\"` or "
                       "`\"montecarlo\"` (seeded, `scipy.stats.qmc`)",
    "sampling.points": "lhs, sobol (a power of 2), montecarlo: the number of points",
    "sampling.seed": "lhs, sobol, montecarlo: the seed",
    "values[].name": "the dotted name of a design value (`bearers.B2.cam_radius_mm` or "
                     "`bearers[1].cam_radius_mm`) or `scenario.KEY` (set in every "
                     "scenario)",
    "values[].list": "the values it takes (any TOML values)",
    "values[].range": "`[low, high]` (grid sampling needs `count`)",
    "values[].count": "grid: how many values across the range",
    "values[].log": "range: log-spaced (log-uniform when sampled)",
    "values[].distribution": "`\"uniform\"`, `\"normal\"`, `\"lognormal\"` or "
                             "`\"triangular\"` (lhs, sobol, montecarlo only)",
    "values[].low": "uniform, triangular: the lower end",
    "values[].high": "uniform, triangular: the upper end",
    "values[].mean": "normal: the mean",
    "values[].std": "normal: the standard deviation",
    "values[].median": "lognormal: the median",
    "values[].sigma": "lognormal: sigma of the log",
    "values[].mode": "triangular: the mode",
    "plot.map": "two swept values: a requirement map (o passes, x fails)",
    "plot.contour": "a metric drawn as contours on the map",
    "plot.pareto": "two columns `[x, y]`: a Pareto front",
}

# -- helpers -----------------------------------------------------------------------------


def _field_name(path: Path_) -> str:
    from switchtwin.web.form import field_name

    return field_name(path)


def _get(data: Any, path: Path_) -> Any:
    for key in path:
        data = data[key]
    return data


def _with(data: dict, path: Path_, value: Any) -> dict:
    """A deep copy of ``data`` with ``value`` at ``path`` (set, or added)."""
    edited = copy.deepcopy(data)
    _get(edited, path[:-1])[path[-1]] = value
    return edited


def _kind(value: Any) -> str:
    """A value's kind as the web form has it (the probes differ by kind)."""
    from switchtwin.web.form import value_kind

    return value_kind(value)


def _rejections(parse: Callable[[dict], Any], data: dict, path: Path_, present: bool,
                kind: str | None) -> tuple[list[str], bool]:
    """The validator's messages for probe values at ``path`` (only those that name that
    field), and whether it calls the key unknown there."""
    from switchtwin.errors import UnknownKeyError

    name = _field_name(path)
    # the value's own kind first; then the others (a number any finite value of which
    # is allowed is still refused as text, in the validator's words)
    kinds = [kind] if present and kind is not None else []
    kinds += [other for other in ABSENT_PROBES if other not in kinds]
    for probe_kind in kinds:
        found: list[str] = []
        for probe in PROBES[probe_kind]:
            try:
                parse(_with(data, path, probe))
            except UnknownKeyError as error:
                if error.field == name:
                    return ([f"read only with another choice: unknown with {error.context}"]
                            if error.context else []), not error.context
                continue
            except Exception as error:          # a probe may fail anywhere
                if getattr(error, "field", None) != name:
                    continue
                # (the node or value nearest the probe is the probe's, not a range)
                message = re.sub(r"\s*\((the )?nearest [^)]*\)", "", error.allowed)
                if message not in found:
                    found.append(message)
        if found:
            return found, False
    return [], False


def _unit_from_message(message: str) -> str:
    match = re.fullmatch(r">=? 0(?: ([^()]+?))?(?: \(inf for rigid\))?", message)
    return (match.group(1) or "") if match else ""


#: Unit tokens of key suffixes (``stiffness_kN_per_mm`` -> kN/mm).
_TOKENS = {"mm": "mm", "mm2": "mm^2", "cm4": "cm^4", "m": "m", "m2": "m^2", "kg": "kg",
           "GPa": "GPa", "mH": "mH", "ohm": "ohm", "V": "V", "A": "A", "s": "s",
           "s2": "s^2", "Hz": "Hz", "deg": "deg", "N": "N", "kN": "kN", "Nm": "N m",
           "kNm": "kN m", "J": "J", "K": "K", "W": "W", "C": "degC", "rad": "rad",
           "cm2": "cm^2", "percent": "%"}


def suffix_unit(key: str) -> str:
    """The unit a key's suffix names, by the files' convention: ``_N_s_per_mm`` N s/mm,
    ``_rad_s`` rad/s, ``_per_s`` 1/s, ``_C`` degC; "" if it names none."""
    parts = key.split("_")
    tokens: list[str] = []
    while len(parts) > 1 and (parts[-1] in _TOKENS or parts[-1] == "per"):
        tokens.insert(0, parts.pop())
    while tokens and tokens[0] == "per" and len(tokens) == 1:
        tokens.pop()
    if not tokens:
        return ""
    if tokens[-2:] == ["rad", "s"] and "per" not in tokens:      # speed_rad_s
        return " ".join(_TOKENS[t] for t in tokens[:-2]) + ("" if len(tokens) == 2 else " ") \
            + "rad/s"
    if "per" in tokens:
        index = tokens.index("per")
        top = " ".join(_TOKENS[t] for t in tokens[:index]) or "1"
        below = [_TOKENS[t] for t in tokens[index + 1:]]
        bottom = below[0] if len(below) == 1 else f"({' '.join(below)})"
        return f"{top}/{bottom}"
    return " ".join(_TOKENS[t] for t in tokens)


def _drive_units() -> dict[str, str]:
    from switchtwin import design

    return {key: unit for key, (_, _, unit) in getattr(design, "_DRIVE_KEYS", {}).items()}


def drive_meanings() -> dict[str, str]:
    """``[drive]`` key -> its attribute's line in ``DriveParameters``' docstring (via the
    validator's ``_DRIVE_KEYS``)."""
    from switchtwin import design
    from switchtwin.parts.drive import DriveParameters

    lines: dict[str, str] = {}
    current = None
    for line in inspect.getdoc(DriveParameters).splitlines():
        match = re.match(r"(\w+): (.*)", line.strip())
        if match and line[:1] != " ":
            current = match.group(1)
            lines.setdefault(current, match.group(2))
        elif current and line.startswith("    ") and current in lines:
            lines[current] += " " + line.strip()
    meanings = {}
    for key, (attribute, _, _) in getattr(design, "_DRIVE_KEYS", {}).items():
        if attribute in lines:
            text = re.sub(r"\s*\[[^\]]*\]", "", lines[attribute]).strip()
            text = re.sub(r"\s*\(:attr:`[^`]*`\)", "", text)
            words = attribute.replace("_", " ")
            meanings[key] = text if words in text else f"{words}: {text}"
    return meanings


def meaning(meanings: dict[str, str], pattern: str, key: str,
            fallback: dict[str, str] | None = None) -> str | None:
    """A key's meaning: its own entry, its table's ``*`` entry, the table it is the same
    as (:data:`SAME_AS`), then ``fallback`` (the drive's docstring)."""
    for table in (pattern, SAME_AS.get(pattern)):
        if table is None:
            continue
        for name in (f"{table}.{key}", f"{table}.*"):
            if name in meanings:
                return meanings[name]
        if fallback and table == "drive" and key in fallback:
            return fallback[key]
    return None


def _instances(data: Any, pattern: str) -> list[tuple[str, Path_]]:
    """Every table of ``data`` a schema path stands for, with a label for each list
    entry (its ``name``, else its index) or named sub-table."""
    found: list[tuple[str, Path_]] = [("", ())]
    if pattern == "":
        return found
    for part in pattern.split("."):
        many = part.endswith("[]")
        key = part.removesuffix("[]")
        step: list[tuple[str, Path_]] = []
        for label, path in found:
            node = _get(data, path)
            if key == "*":
                for name, value in node.items():
                    if isinstance(value, dict):
                        step.append((f"{label} {name}".strip(), (*path, name)))
                continue
            if not isinstance(node, dict) or key not in node:
                continue
            value = node[key]
            if many and isinstance(value, list):
                for index, item in enumerate(value):
                    if isinstance(item, dict):
                        own = item.get("name", index)
                        step.append((f"{label} {own}".strip(), (*path, key, index)))
            elif not many and isinstance(value, dict):
                step.append((label, (*path, key)))
        found = step
    return found


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, float):
        return f"{value:.10g}"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _anchor(pattern: str) -> str:
    text = (pattern or "top-level").replace("*", "NAME").lower()
    return re.sub(r"[^a-z0-9]+", "-", text).strip("-")


def _heading(pattern: str, kind: str = "design") -> str:
    if pattern == "":
        return "top level"
    text = pattern.replace(".*", ".NAME")
    if text.endswith("[]"):
        return f"[[{text[:-2].replace('[]', '')}]]"
    return f"[{text.replace('[]', '')}]"


def _toml_table_comments(text: str) -> dict[str, str]:
    """The comment lines right after each table header of a TOML text, by the header's
    schema path (``bearers[]``; a named controller's under ``control.*``)."""
    from switchtwin.tables import schema_pattern

    comments: dict[str, list[str]] = {}
    header = None
    for line in text.splitlines():
        stripped = line.strip()
        match = re.fullmatch(r"\[\[\s*([\w.-]+)\s*\]\]|\[\s*([\w.-]+)\s*\]", stripped)
        if match:
            name = match.group(1) or match.group(2)
            header = schema_pattern(f"{name}[0]" if match.group(1) else name)
            if header.startswith("control.") and header.count(".") == 1:
                header = "control.*"
            if header in comments:          # the first entry's comment only
                header = None
            else:
                comments[header] = []
        elif header is not None and stripped.startswith("#"):
            comments[header].append(stripped.lstrip("#").strip())
        else:
            header = None
    return {key: " ".join(lines) for key, lines in comments.items() if lines}


# -- the design reference ----------------------------------------------------------------


def _merge(base: dict, extra: dict) -> dict:
    merged = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _example_documents(base: dict) -> dict[str, dict]:
    """repoint with each example added (the bearers' example in B1's entry)."""
    from switchtwin.design import parse_design

    documents = {}
    for name, text in DESIGN_EXAMPLES.items():
        extra = tomllib.loads(text)
        if name == "bearers":                 # a change to B1's entry
            document = copy.deepcopy(base)
            document["bearers"][0].update(extra)
        elif name == "drive_rod":             # drive points instead of cam bearers
            document = copy.deepcopy(base)
            for table in ("cam", "contact", "deck", "hopper"):
                document.pop(table, None)
            document["bearers"] = extra["bearers"]
            document["drive_rod"] = extra["drive_rod"]
            document["back_drives"] = extra["back_drives"]
            document["control"].update(extra["control"])
        elif name.startswith("rail.damping"):  # another model: the table replaced
            document = copy.deepcopy(base)
            document["rail"]["damping"] = extra["rail"]["damping"]
        else:
            document = _merge(base, extra)
        try:
            parse_design(copy.deepcopy(document), f"<example {name}>")
        except Exception as error:
            raise RuntimeError(f"docs/gen_reference.py: the design example {name!r} is "
                               f"refused by the validator: {error}") from error
        documents[name] = document
    return documents


def _probe_document(pattern: str, key: str, base: dict, examples: dict[str, dict]
                    ) -> tuple[dict, Path_, bool] | None:
    """A document with the table ``pattern``, the path of ``key`` in it (in the first
    instance that has it, else the first instance) and whether the key is there."""
    top = pattern.split(".")[0].removesuffix("[]")
    candidates = [base] + [doc for name, doc in examples.items()
                           if name.split(".")[0] == top or name == pattern.split("[")[0]]
    candidates += list(examples.values())
    for document in candidates:
        instances = _instances(document, pattern)
        for _, path in instances:
            if key in _get(document, path):
                return document, (*path, key), True
    for document in candidates:
        instances = _instances(document, pattern)
        if instances:
            return document, (*instances[0][1], key), False
    return None


def design_rows(text: str | None = None) -> dict[str, list[dict[str, str]]]:
    """Per schema table, a row per key: key, unit, allowed, value, note, meaning."""
    from switchtwin.design import DESIGN_KEYS, parse_design
    from switchtwin.web.form import file_notes

    if text is None:
        text = (ROOT / "switchtwin" / "designs" / "repoint.toml").read_text(encoding="utf-8")
    base = tomllib.loads(text)
    notes = file_notes(text)
    examples = _example_documents(base)
    drive_units = _drive_units()
    drive_text = drive_meanings()

    def parse(document: dict) -> Any:
        return parse_design(document, "<probe>")

    tables: dict[str, list[dict[str, str]]] = {}
    for pattern, keys in DESIGN_KEYS.items():
        rows = []
        for key in dict.fromkeys(keys):
            sub = f"{pattern}.{key}" if pattern else key
            is_table = any(p == sub or p == f"{sub}[]" or p.startswith(f"{sub}.")
                           or p.startswith(f"{sub}[]") for p in DESIGN_KEYS)
            row = {"key": key, "unit": "", "allowed": "", "value": "", "note": "",
                   "meaning": meaning(MEANINGS, pattern, key, drive_text) or ""}
            if is_table:
                target = next(p for p in DESIGN_KEYS
                              if p in (sub, f"{sub}[]") or p.startswith(f"{sub}."))
                row["allowed"] = f"a table: [{_heading(target)}](#{_anchor(target)})"
                rows.append(row)
                continue
            found = _probe_document(pattern, key, base, examples)
            messages, unknown = [], False
            if found is not None:
                document, path, present = found
                value = _get(document, path) if present else None
                messages, unknown = _rejections(parse, document, path, present,
                                                _kind(value) if present else None)
            unit = next((_unit_from_message(m) for m in messages if _unit_from_message(m)),
                        "")
            unit = unit or (drive_units.get(key, "") if pattern in ("drive", "drives[]")
                            else "") or suffix_unit(key)
            row["unit"] = unit
            if unknown:
                row["allowed"] = ("not read in this table: the validator calls it an "
                                  "unknown key here")
            elif messages:
                row["allowed"] = "; ".join(messages)
            elif found is None:
                row["allowed"] = "(not probed: no example has this table)"
            else:
                row["allowed"] = "no probe refused when the file is read"
            values, row_notes = [], []
            for label, path in _instances(base, pattern):
                table = _get(base, path)
                if key in table:
                    values.append((label, _show(table[key])))
                    note = notes.get(_field_name((*path, key)), "")
                    if note:
                        row_notes.append((label, note))
            if len({v for _, v in values}) == 1 and len(values) > 1:
                values = [("", values[0][1])]
            row["value"] = "; ".join(f"{label}: {v}" if label else v for label, v in values)
            if len({n for _, n in row_notes}) == 1:
                row_notes = [("", row_notes[0][1])]
            row["note"] = "; ".join(f"{label}: {n}" if label else n for label, n in row_notes)
            rows.append(row)
        tables[pattern] = rows
    return tables


def design_keys_page() -> str:
    from switchtwin.design import DESIGN_KEYS

    text = (ROOT / "switchtwin" / "designs" / "repoint.toml").read_text(encoding="utf-8")
    rows = design_rows(text)
    comments = _toml_table_comments(text)
    out = [
        "# Design file keys",
        "",
        "<!-- generated by docs/gen_reference.py: edit that script, not this page -->",
        "",
        "Every key of every table of a design file, **made when the site is built** from "
        "the design validator's own tables (`switchtwin.design.DESIGN_KEYS`), so this "
        "page lists exactly the keys the validator knows. How each column is made:",
        "",
        "- **unit**: the unit the validator itself states for the key (the reader's "
        "`table.positive(key, unit)` and `table.nonnegative(key, unit)`), else the one "
        "`switchtwin.design._DRIVE_KEYS` gives, else the key's suffix (`_mm`, "
        "`_N_s_per_mm`, ...). Values are in these user units; the validator converts "
        "them to SI.",
        "- **allowed**: the validator's own words. `parse_design` is asked with a probe "
        "in that one field of the bundled `repoint` design (a value below range, -1, and "
        "one far above it, 1e12; for text an empty string and an unknown option; for a "
        "flag a string), and every rejection that names that field is shown. A range "
        "that follows from another field (a bearer's position from `rail.length_mm`, "
        "`model.low_modes` from `rail.elements`) is given for `repoint`'s values. Where "
        "the probes found no bound, the page says so: the validator may still refuse a "
        "value for a reason these probes do not reach (a combination of fields). No "
        "range here is written by hand.",
        "- **repoint.toml**: the value in the bundled `switchtwin/designs/repoint.toml` "
        "(per entry for lists and named controllers); empty where it does not set the "
        "key.",
        "- **meaning**, and the file's own **note** on that line where it has one "
        "(`assumed` marks a value the source paper does not give, with the reason).",
        "",
        "For the tables `repoint` lacks, the keys are probed on `repoint` with the "
        "example shown in that table's section added; the build checks that the "
        "validator accepts each example as it is.",
        "",
    ]
    examples_by_table = {
        "rails[]": "rails", "rail.segments[]": "rail.segments", "rail.heel": "rail.segments",
        "drives[]": "drives", "supply": "supply", "stretcher_bars[]": "stretcher_bars",
        "stock_rail": "stock_rail", "bearers[]": "bearers", "rail.damping": "rail.damping",
        "control": "control", "drive_rod": "drive_rod", "back_drives[]": "drive_rod"}
    for pattern in DESIGN_KEYS:
        out += [f"## {_heading(pattern)} {{#{_anchor(pattern)}}}", ""]
        if pattern in TABLES:
            out += [TABLES[pattern], ""]
        if comments.get(pattern):
            out += [f"*repoint.toml:* {comments[pattern]}", ""]
        example = examples_by_table.get(pattern)
        if example:
            out += ["Example:", "", "```toml", DESIGN_EXAMPLES[example].rstrip(), "```", ""]
        out += ["| key | unit | allowed | repoint.toml | meaning |",
                "| --- | --- | --- | --- | --- |"]
        for row in rows[pattern]:
            meaning_text = row["meaning"] or ""
            if row["note"]:
                meaning_text += f" *(repoint.toml: {row['note']})*"
            out.append(f"| `{row['key']}` | {_cell(row['unit'])} | {_cell(row['allowed'])} "
                       f"| {_cell(row['value'])} | {_cell(meaning_text)} |")
        out.append("")
    return "\n".join(out)


# -- scenarios ---------------------------------------------------------------------------


def scenario_keys_page() -> str:
    from switchtwin.scenarios import FAULT_KEYS, SCENARIO_KEYS, parse_scenario

    folder = ROOT / "switchtwin" / "scenarios_data"
    documents = {path.stem: tomllib.loads(path.read_text(encoding="utf-8"))
                 for path in sorted(folder.glob("*.toml"))}
    normal = documents["normal"]
    fault_documents = []
    for title, text in FAULT_EXAMPLES.items():
        document = copy.deepcopy(normal)
        document["faults"] = tomllib.loads(text)["faults"]
        try:
            parse_scenario(copy.deepcopy(document), f"<example {title}>")
        except Exception as error:
            raise RuntimeError(f"docs/gen_reference.py: the fault example {title!r} is "
                               f"refused by the validator: {error}") from error
        fault_documents.append(document)
    chosen = copy.deepcopy(normal)              # the optional top-level keys
    chosen.update(controller="final", brake=True)
    parse_scenario(copy.deepcopy(chosen), "<example controller and brake>")
    fault_documents.append(chosen)

    def parse(document: dict) -> Any:
        return parse_scenario(document, "<probe>")

    out = [
        "# Scenario file keys",
        "",
        "<!-- generated by docs/gen_reference.py: edit that script, not this page -->",
        "",
        "Every key of a scenario file, made when the site is built from the scenario "
        "validator's tables (`switchtwin.scenarios.SCENARIO_KEYS`, and `FAULT_KEYS` for "
        "the keys of each kind of fault). **allowed** is the validator's own words for a "
        "probe in that field (as on the [design keys](design-keys.md) page) of a bundled "
        "scenario or of `normal` with the fault examples of [Scenario files and "
        "faults](../scenarios.md) added; **bundled** gives the value in each bundled "
        "scenario (`switchtwin/scenarios_data/`) that sets it.",
        "",
    ]
    for pattern, keys in SCENARIO_KEYS.items():
        out += [f"## {_heading(pattern)} {{#{_anchor(pattern)}}}", "",
                "| key | unit | allowed | bundled | meaning |", "| --- | --- | --- | --- | --- |"]
        for key in dict.fromkeys(keys):
            candidates = [*documents.values(), *fault_documents]
            found = None
            for document in candidates:
                for _, path in _instances(document, pattern):
                    if key in _get(document, path):
                        found = (document, (*path, key))
                        break
                if found:
                    break
            sub_table = any(p.split("[")[0].split(".")[0] == key for p in SCENARIO_KEYS if p)
            if pattern == "" and sub_table:
                target = next(p for p in SCENARIO_KEYS if p.startswith(key))
                allowed = f"a table: [{_heading(target)}](#{_anchor(target)})"
            elif found:
                document, path = found
                messages, _ = _rejections(parse, document, path, True,
                                          _kind(_get(document, path)))
                allowed = ("; ".join(messages) if messages else
                           "no probe refused when the file is read")
            else:
                allowed = "(not probed: no bundled scenario or example sets it)"
            unit = next((_unit_from_message(m) for m in allowed.split("; ")
                         if _unit_from_message(m)), "") or suffix_unit(key)
            if pattern == "" and sub_table:
                unit = ""
            values = []
            for name, document in documents.items():
                for label, path in _instances(document, pattern):
                    table = _get(document, path)
                    value = table.get(key)
                    if key in table and not isinstance(value, dict) and not (
                            isinstance(value, list) and any(isinstance(v, dict) for v in value)):
                        values.append(f"{name}{'[' + label + ']' if label else ''}: "
                                      f"{_show(table[key])}")
            text = meaning(SCENARIO_MEANINGS, pattern, key) or ""
            kinds = [kind for kind, fault_keys in FAULT_KEYS.items() if key in fault_keys]
            if pattern == "faults[]" and kinds:
                text += f" (kinds: {', '.join(kinds)})"
            out.append(f"| `{key}` | {_cell(unit)} | {_cell(allowed)} | "
                       f"{_cell('; '.join(values))} | {_cell(text)} |")
        out.append("")
    out += ["## Keys of each kind of fault", "",
            "| kind | keys |", "| --- | --- |"]
    out += [f"| `{kind}` | {', '.join(f'`{k}`' for k in keys)} |"
            for kind, keys in FAULT_KEYS.items()]
    out.append("")
    return "\n".join(out)


# -- sweeps ------------------------------------------------------------------------------


def _docstring_toml(module: Any, table: str) -> dict[str, Any]:
    """The ``[table]`` example of a module docstring (an indented TOML block)."""
    doc = inspect.getdoc(module) or ""
    match = re.search(rf"^( *)\[{table}\]\n((?:\1.*\n?)+)", doc, re.M)
    if not match:
        return {}
    block = "\n".join(line[len(match.group(1)):] for line in
                      f"{match.group(1)}[{table}]\n{match.group(2)}".splitlines())
    try:
        return tomllib.loads(block)[table]
    except tomllib.TOMLDecodeError:
        return {}


def sweep_keys_page() -> str:
    from switchtwin.sweep import optimise, sensitivity
    from switchtwin.sweep.spec import SWEEP_KEYS, parse_sweep

    examples = ROOT / "examples"
    base = tomllib.loads((examples / "radii_sweep.toml").read_text(encoding="utf-8"))
    sampled = copy.deepcopy(base)
    sampled["sampling"] = {"method": "lhs", "points": 16, "seed": 0}
    sampled["values"].append({"name": "contact.stiffness_lateral_N_per_mm",
                              "distribution": "normal", "mean": 10000.0, "std": 1000.0})
    sampled["values"].append({"name": "drive.gear_ratio", "list": [18.0, 20.0, 22.0]})
    sampled["values"] += [
        {"name": "contact.stiffness_vertical_N_per_mm", "range": [5000.0, 20000.0],
         "log": True},
        {"name": "deck.stiffness_N_per_mm", "distribution": "uniform", "low": 40000.0,
         "high": 60000.0},
        {"name": "hopper.stiffness_N_per_mm", "distribution": "lognormal",
         "median": 50000.0, "sigma": 0.2},
        {"name": "supply.voltage_V", "distribution": "triangular", "low": 96.0,
         "mode": 110.0, "high": 120.0}]
    sampled["metrics"] = ["peak_current_A", "lift_*"]
    sampled["series"] = False

    def parse(document: dict) -> Any:
        return parse_sweep(document, "<probe>", folder=examples)

    out = [
        "# Sweep file keys",
        "",
        "<!-- generated by docs/gen_reference.py: edit that script, not this page -->",
        "",
        "Every key of a sweep file, made when the site is built from the sweep "
        "validator's tables (`switchtwin.sweep.spec.SWEEP_KEYS`; the `[sensitivity]` "
        "and `[optimise]` keys from those commands' module docstrings). **allowed** is "
        "the validator's own words for a probe in that field of "
        "`examples/radii_sweep.toml` (and of it with Latin-hypercube sampling, each kind "
        "of distribution, a log range and a list added), as on the "
        "[design keys](design-keys.md) page.",
        "",
    ]
    documents = [base, sampled]
    for pattern, keys in SWEEP_KEYS.items():
        out += [f"## {_heading(pattern)} {{#{_anchor(pattern)}}}", "",
                "| key | allowed | meaning |", "| --- | --- | --- |"]
        for key in dict.fromkeys(keys):
            if pattern == "" and key in ("sampling", "values", "plot", "sensitivity",
                                         "optimise"):
                target = "values[]" if key == "values" else key
                allowed = f"a table: [{_heading(target)}](#{_anchor(target)})"
            else:
                found = None
                for document in documents:
                    for _, path in _instances(document, pattern):
                        if key in _get(document, path):
                            found = (document, (*path, key))
                            break
                    if found:
                        break
                if found:
                    document, path = found
                    messages, _ = _rejections(parse, document, path, True,
                                              _kind(_get(document, path)))
                    allowed = ("; ".join(messages) if messages else
                               "no probe refused when the file is read")
                else:
                    allowed = "(not probed: the examples do not set it)"
            out.append(f"| `{key}` | {_cell(allowed)} | "
                       f"{_cell(meaning(SWEEP_MEANINGS, pattern, key) or '')} |")
        out.append("")
    for table, module, settings in (("sensitivity", sensitivity,
                                     "sensitivity_settings"),
                                    ("optimise", optimise, "optimise_settings")):
        keys = _docstring_toml(module, table)
        reader = getattr(module, settings)
        out += [f"## [{table}] {{#{table}}}", "",
                f"Read by `switchtwin {table}` (`{module.__name__}.{settings}`); the keys "
                f"and the example values are those of the module's docstring, every one "
                f"optional:", "",
                "| key | example | allowed |", "| --- | --- | --- |"]
        for key, value in keys.items():
            document = copy.deepcopy(base)
            document[table] = copy.deepcopy(keys)

            def read(probed: dict, table: str = table, reader: Any = reader) -> Any:
                spec = parse_sweep(probed, "<probe>", folder=examples, purpose=table)
                return reader(spec)

            messages, _ = _rejections(read, document, (table, key), True, _kind(value))
            allowed = ("; ".join(messages) if messages else
                       "no probe refused when the file is read")
            out.append(f"| `{key}` | `{_show(value)}` | {_cell(allowed)} |")
        out.append("")
    return "\n".join(out)


# -- the command line --------------------------------------------------------------------


@contextlib.contextmanager
def _columns(width: int) -> Iterator[None]:
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        yield
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def cli_page() -> str:
    from switchtwin.cli import build_parser

    with _columns(92):
        parser = build_parser()
        commands = next(a for a in parser._actions
                        if isinstance(a, argparse._SubParsersAction)).choices
        out = ["# Command line", "",
               "<!-- generated by docs/gen_reference.py: edit that script, not this page -->",
               "",
               "`switchtwin --help` and each command's `--help`, made from the command "
               "line's own parser (`switchtwin.cli.build_parser`) when the site is built. "
               "Exit statuses are on [Getting started](../getting-started.md#exit-status).",
               "", "```text", parser.format_help().rstrip(), "```", ""]
        for name, command in commands.items():
            out += [f"## switchtwin {name}", "", "```text", command.format_help().rstrip(),
                    "```", ""]
    return "\n".join(out)


#: The generated pages: path in the site -> the function that writes it.
PAGES: dict[str, Callable[[], str]] = {
    "reference/design-keys.md": design_keys_page,
    "reference/scenario-keys.md": scenario_keys_page,
    "reference/sweep-keys.md": sweep_keys_page,
    "reference/cli.md": cli_page,
}


def pages() -> dict[str, str]:
    """Every generated page: path in the site -> Markdown."""
    from switchtwin.threads import limited

    with limited():
        return {path: make() for path, make in PAGES.items()}


def main(argv: list[str]) -> int:
    made = pages()
    if argv:
        folder = Path(argv[0])
        for path, text in made.items():
            target = folder / path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8")
            print(f"wrote {target}")
    else:
        for path, text in made.items():
            print(f"{path}: {len(text.splitlines())} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
