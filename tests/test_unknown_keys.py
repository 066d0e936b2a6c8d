"""Errors that name the real mistake: unknown keys with "did you mean", values in the
file's own units, ranges that name the field they follow from.

The typo test draws 50 one-key typos (seeded) from every key of the bundled design and
scenario files and expects each to be reported as an unknown key at its own dotted
field, with the key it was made from as the first suggestion.
"""

from __future__ import annotations

import copy
import random
from importlib import resources

import pytest

from switchtwin.cli import main
from switchtwin.design import _DRIVE_KEYS, BUNDLED, load_design, parse_design
from switchtwin.errors import InputError, UnknownKeyError
from switchtwin.scenarios import BUNDLED as SCENARIOS
from switchtwin.scenarios import load_scenario, parse_scenario
from switchtwin.sweep.spec import load_sweep
from switchtwin.tables import read_toml

DESIGNS = {name: read_toml(name, "switchtwin.designs", BUNDLED, "design")[0] for name in BUNDLED}
SCENARIO_DATA = {name: read_toml(name, "switchtwin.scenarios_data",
                                 {s: f"{s}.toml" for s in SCENARIOS}, "scenario")[0]
                 for name in SCENARIOS}


def keys_of(data: dict, path: tuple = ()) -> list[tuple]:
    """Every key of a parsed TOML document as its path (names of [control.NAME] tables are
    names, not keys: left out, their keys kept)."""
    found = []
    for key, value in data.items():
        here = (*path, key)
        if not (path == ("control",) and isinstance(value, dict)):
            found.append(here)
        if isinstance(value, dict):
            found += keys_of(value, here)
        elif isinstance(value, list):
            for index, item in enumerate(value):
                if isinstance(item, dict):
                    found += keys_of(item, (*here, index))
    return found


def dotted(path: tuple) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


def typo(key: str, rng: random.Random, taken: set[str]) -> str:
    """One edit of ``key`` (swap two neighbours, drop, double or change a letter) that is
    not a key of its table."""
    while True:
        i = rng.randrange(len(key))
        operation = rng.choice(("swap", "drop", "double", "change"))
        if operation == "swap" and i + 1 < len(key) and key[i] != key[i + 1]:
            made = key[:i] + key[i + 1] + key[i] + key[i + 2:]
        elif operation == "drop" and len(key) > 3:
            made = key[:i] + key[i + 1:]
        elif operation == "double":
            made = key[:i] + key[i] + key[i:]
        elif operation == "change" and key[i].isalpha():
            made = key[:i] + rng.choice("abcdefghijklmnopqrstuvwxyz".replace(key[i], "")) \
                + key[i + 1:]
        else:
            continue
        if made != key and made not in taken:
            return made


def with_typo(data: dict, path: tuple, made: str) -> dict:
    edited = copy.deepcopy(data)
    table = edited
    for part in path[:-1]:
        table = table[part]
    table[made] = table.pop(path[-1])
    return edited


def cases(count: int = 50, seed: int = 25) -> list[tuple]:
    documents = [("design", name, data) for name, data in DESIGNS.items()] + [
        ("scenario", name, data) for name, data in SCENARIO_DATA.items()]
    every = [(kind, name, data, path) for kind, name, data in documents
             for path in keys_of(data)]
    rng = random.Random(seed)
    picked = rng.sample(every, count)
    out = []
    for kind, name, data, path in picked:
        table = data
        for part in path[:-1]:
            table = table[part]
        out.append((kind, name, data, path, typo(path[-1], rng, set(table))))
    return out


CASES = cases()


def test_the_typos_cover_both_kinds_of_file_and_many_tables():
    tables = {(kind, dotted(path[:-1])) for kind, _, _, path, _ in CASES}
    assert {kind for kind, _ in tables} == {"design", "scenario"}
    assert len(tables) >= 12
    assert len({(name, path) for _, name, _, path, _ in CASES}) == 50


@pytest.mark.parametrize(("kind", "name", "data", "path", "made"), CASES,
                         ids=[f"{c[1]}:{dotted(c[3])}->{c[4]}" for c in CASES])
def test_a_typo_is_an_unknown_key_with_the_right_suggestion(kind, name, data, path, made):
    parse = parse_design if kind == "design" else parse_scenario
    with pytest.raises(UnknownKeyError) as caught:
        parse(with_typo(data, path, made), f"bundled:{name}")
    error = caught.value
    assert error.field == dotted((*path[:-1], made))
    assert error.key == made
    assert error.suggestions[:1] == [path[-1]]
    assert str(error).startswith(f"{error.field}: unknown key")
    assert f"did you mean '{path[-1]}'" in str(error)


# -- the messages the issue names ------------------------------------------------------
REPOINT_TEXT = resources.files("switchtwin.designs").joinpath("repoint.toml").read_text()


def design_file(tmp_path, old: str, new: str):
    assert old in REPOINT_TEXT, old
    path = tmp_path / "design.toml"
    path.write_text(REPOINT_TEXT.replace(old, new, 1))
    return path


def test_a_misspelt_required_key_is_not_reported_as_missing(tmp_path, capsys):
    path = design_file(tmp_path, "cam_radius_mm = 66.6", "cam_raduis_mm = 66.6")
    with pytest.raises(UnknownKeyError) as caught:
        load_design(path)
    assert caught.value.field == "bearers[0].cam_raduis_mm"
    assert "must be given" not in str(caught.value)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "switchtwin: error: bearers[0].cam_raduis_mm: unknown key; did you mean "
        "'cam_radius_mm'? (known keys here: cam_radius_mm, deck, hopper, mechanism, name, "
        "position_mm, rails, required_clearance_mm)"]
    assert not (tmp_path / "out").exists()                # nothing written for bad input


def test_drives_entries_know_every_drive_key_they_accept():
    data = copy.deepcopy(DESIGNS["repoint"])
    data["drives"] = [{"bearer": "B1", "rail": "A", "gear_ratoi": 25.0}]
    with pytest.raises(UnknownKeyError) as caught:
        parse_design(data)
    assert caught.value.field == "drives[0].gear_ratoi"
    assert caught.value.suggestions[0] == "gear_ratio"
    assert set(_DRIVE_KEYS) | {"bearer", "rail", "name", "cam_radius_mm",
                               "cam_vertical_radius_mm"} == set(caught.value.known)
    # and each of them is accepted there (a value of its own for that drive)
    for key in _DRIVE_KEYS:
        if key == "back_emf_V_s_per_rad":           # refused with one motor constant
            continue
        data["drives"] = [{"bearer": "B1", "rail": "A",
                           key: DESIGNS["repoint"]["drive"].get(key, 0.5)}]   # (a cable's)
        parse_design(data)


def test_a_rail_too_short_for_its_bearers_is_named_in_millimetres(tmp_path):
    with pytest.raises(InputError) as caught:
        load_design(design_file(tmp_path, "length_mm = 7800.0", "length_mm = 7.8"))
    error = caught.value
    assert error.field == "bearers[0].position_mm"
    assert error.value == 7800.0                          # as the file gives it, in mm
    assert "in (0, 7.8] mm, up to its length rail.length_mm = 7.8" in str(error)


def test_a_bearer_beyond_its_own_rail_names_that_rail_entry():
    data = copy.deepcopy(DESIGNS["repoint"])
    data["rails"] = [{"name": "A"}, {"name": "B", "length_mm": 7000.0}]
    with pytest.raises(InputError) as caught:
        parse_design(data)
    assert caught.value.field == "bearers[0].position_mm"
    assert "on rail B: in (0, 7000] mm, up to its length rails[1].length_mm = 7000" in str(
        caught.value)


def test_a_bearer_off_the_nodes_is_told_the_spacing_in_millimetres(tmp_path):
    with pytest.raises(InputError) as caught:
        load_design(design_file(tmp_path, "position_mm = 7090.909091", "position_mm = 7000.0"))
    text = str(caught.value)
    assert text.startswith("bearers[1].position_mm = 7000.0 is not allowed")
    assert "element length 236.364 mm (rail.length_mm / rail.elements = 7800 mm / 33)" in text
    assert "(nearest node 7090.91 mm)" in text


def test_a_power_loss_with_one_drive_says_what_is_wrong(tmp_path):
    text = resources.files("switchtwin.scenarios_data").joinpath("bearer1-fails.toml"
                                                                  ).read_text()
    assert 'bearer = "B1"' in text
    path = tmp_path / "one.toml"
    path.write_text(text.replace('bearer = "B1"', 'drive = "B1M1"'))
    with pytest.raises(UnknownKeyError) as caught:
        load_scenario(path)
    assert caught.value.field == f"{path}: faults[0].drive"
    assert str(caught.value).startswith(
        f"{path}: faults[0].drive: unknown key with kind = \"power_loss\"; did you mean "
        f"'drives'?")
    assert "drives must be given" not in str(caught.value)


def test_a_key_of_another_model_is_unknown_with_that_model():
    data = copy.deepcopy(DESIGNS["repoint"])
    data["rail"]["damping"]["ratio"] = 0.02
    with pytest.raises(UnknownKeyError) as caught:
        parse_design(data)
    assert str(caught.value).startswith('rail.damping.ratio: unknown key with model = '
                                        '"rayleigh"')
    assert caught.value.known == ["model", "ratio_first_lateral", "ratio_first_vertical"]


SWEEP = """design = "repoint"
scenarios = ["normal"]
[sampling]
method = "grid"
[[values]]
name = "drive.gear_ratio"
range = [18.0, 22.0]
count = 2
[plot]
pareto = ["peak_current_A", "settling_time_s"]
"""


@pytest.mark.parametrize(("old", "new", "field", "suggestion"), [
    ("range = [18.0, 22.0]", "rnage = [18.0, 22.0]", "values[0].rnage", "range"),
    ("count = 2", "cuont = 2", "values[0].cuont", "count"),
    ('method = "grid"', 'mehtod = "grid"', "sampling.mehtod", "method"),
    ('scenarios = ["normal"]', 'scenaros = ["normal"]', "scenaros", "scenarios"),
    ("pareto = [", "paerto = [", "plot.paerto", "pareto"),
])
def test_sweep_files_name_their_unknown_keys(tmp_path, old, new, field, suggestion):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.replace(old, new))
    with pytest.raises(UnknownKeyError) as caught:
        load_sweep(path)
    assert caught.value.field == f"{path}: {field}"
    assert caught.value.suggestions[0] == suggestion


def test_a_key_the_schema_does_not_list_yet_is_not_blamed_for_a_missing_one(monkeypatch):
    """A key a reader takes but its file kind's schema does not list (one added to the
    reader alone) is read as before, and not taken for the typo of a missing key."""
    import switchtwin.design as design

    schema = dict(design.DESIGN_KEYS)
    schema["drive"] = tuple(k for k in schema["drive"] if k != "cam_damping_Nm_s_per_rad")
    monkeypatch.setattr(design, "DESIGN_KEYS", schema)
    monkeypatch.setattr(design, "parse_design", design.read_with(schema)(
        design.parse_design.__wrapped__.__wrapped__))
    data = copy.deepcopy(DESIGNS["repoint"])
    design.parse_design(data)                                # read all the same
    del data["drive"]["resistance_ohm"]
    with pytest.raises(InputError) as caught:
        design.parse_design(data)
    assert not isinstance(caught.value, UnknownKeyError)
    assert caught.value.field == "drive.resistance_ohm"
    assert "required" in str(caught.value)
