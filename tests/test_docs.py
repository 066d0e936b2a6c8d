"""The docs site and the README.

- The site builds strictly (``mkdocs build --strict``, as ``python3 tasks.py docs`` and CI
  run it) into a temporary folder, and its key pages are there, the API pages with the
  objects mkdocstrings rendered.
- The reference pages made from the code list every key of the design, scenario and
  sweep schemas in their table's section; every key has a meaning and no meaning is left
  over for a key that is gone; the allowed values shown are the validator's own messages
  for a bad value (checked here by asking the validator directly).
- The README is at most 250 lines, with one fenced code block under ``## Quick start``
  holding exactly the two commands, and every file it links or shows exists.
"""

from __future__ import annotations

import copy
import importlib.util
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

#: Pages the site must have (their folder in the built site).
KEY_PAGES = ["", "getting-started", "case-study", "designs", "scenarios", "results",
             "sweeps", "web", "fmu", "model", "sampled-control", "adding-a-part",
             "verification", "benchmarks", "about-these-docs", "reference/design-keys",
             "reference/scenario-keys", "reference/sweep-keys", "reference/cli",
             "reference/api-design", "reference/api-scenarios", "reference/api-results",
             "reference/api-rail"]
#: Objects the API pages must render (mkdocstrings gives each heading its dotted path).
API_OBJECTS = {"reference/api-design": ["switchtwin.design.load_design",
                                        "switchtwin.design.Design"],
               "reference/api-scenarios": ["switchtwin.scenarios.run_scenario",
                                           "switchtwin.scenarios.load_scenario"],
               "reference/api-results": ["switchtwin.results.Result",
                                         "switchtwin.results.Result.signal",
                                         "switchtwin.results.Result.energy"],
               "reference/api-rail": ["switchtwin.rail.ClampedRail",
                                      "switchtwin.rail.RailSection",
                                      "switchtwin.rail.SwitchRail"]}


def _generator():
    spec = importlib.util.spec_from_file_location("gen_reference_under_test",
                                                  ROOT / "docs" / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def gen():
    return _generator()


@pytest.fixture(scope="module")
def pages(gen) -> dict[str, str]:
    return gen.pages()


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("site")
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", NO_MKDOCS_2_WARNING="1")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                           "--config-file", str(ROOT / "mkdocs.yml"), "--site-dir",
                           str(folder)], cwd=ROOT, env=environment, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-4000:]
    return folder


def test_the_site_builds_strictly_with_its_key_pages(site: Path) -> None:
    missing = [page for page in KEY_PAGES if not (site / page / "index.html").is_file()]
    assert not missing, f"pages missing from the built site: {missing}"
    for page, objects in API_OBJECTS.items():
        html = (site / page / "index.html").read_text(encoding="utf-8")
        for name in objects:
            assert f'id="{name}"' in html, f"{name} not rendered on {page}"
    # the generated reference reached the site with its tables
    keys = (site / "reference" / "design-keys" / "index.html").read_text(encoding="utf-8")
    assert "cam_radius_mm" in keys and "<table>" in keys


def _sections(page: str) -> dict[str, list[str]]:
    """A generated page's sections by anchor, each its table's first column (keys)."""
    sections: dict[str, list[str]] = {}
    current = None
    for line in page.splitlines():
        heading = re.match(r"## .* \{#([\w-]+)\}$", line)
        if heading:
            current = sections.setdefault(heading.group(1), [])
            continue
        row = re.match(r"\| `([^`]+)` \|", line)
        if row and current is not None:
            current.append(row.group(1))
    return sections


@pytest.mark.parametrize(("page", "schema"), [
    ("reference/design-keys.md", "switchtwin.design:DESIGN_KEYS"),
    ("reference/scenario-keys.md", "switchtwin.scenarios:SCENARIO_KEYS"),
    ("reference/sweep-keys.md", "switchtwin.sweep.spec:SWEEP_KEYS"),
])
def test_every_schema_key_is_on_its_reference_page(gen, pages, page, schema) -> None:
    module, name = schema.split(":")
    tables = getattr(importlib.import_module(module), name)
    sections = _sections(pages[page])
    for pattern, keys in tables.items():
        anchor = gen._anchor(pattern)
        assert anchor in sections, f"{page}: no section for {pattern!r}"
        missing = [key for key in keys if key not in sections[anchor]]
        assert not missing, f"{page}: {pattern!r} lacks {missing}"


def test_every_key_has_a_meaning_and_none_is_left_over(gen) -> None:
    from switchtwin.design import DESIGN_KEYS
    from switchtwin.scenarios import SCENARIO_KEYS
    from switchtwin.sweep.spec import SWEEP_KEYS

    drive = gen.drive_meanings()
    for schema, meanings, fallback in ((DESIGN_KEYS, gen.MEANINGS, drive),
                                       (SCENARIO_KEYS, gen.SCENARIO_MEANINGS, None),
                                       (SWEEP_KEYS, gen.SWEEP_MEANINGS, None)):
        lacking = [f"{pattern}.{key}" for pattern, keys in schema.items() for key in keys
                   if not gen.meaning(meanings, pattern, key, fallback)]
        assert not lacking, f"keys without a meaning in docs/gen_reference.py: {lacking}"
        left_over = []
        for entry in meanings:
            pattern, _, key = entry.rpartition(".")
            known = pattern in schema if key == "*" else key in schema.get(pattern, ())
            if not known:
                left_over.append(entry)
        assert not left_over, f"meanings for keys the schemas no longer have: {left_over}"


def _row(page: str, anchor: str, key: str) -> str:
    section = page.split(f"{{#{anchor}}}", 1)[1].split("\n## ", 1)[0]
    return next(line for line in section.splitlines() if line.startswith(f"| `{key}` |"))


@pytest.mark.parametrize(("anchor", "path", "bad"), [
    ("rail", ("rail", "elements"), 0),
    ("rail", ("rail", "poisson_ratio"), 0.7),
    ("bearers", ("bearers", 1, "cam_radius_mm"), -3.0),
    ("contact", ("contact", "law"), "glue"),
    ("model", ("model", "low_modes"), 10_000),
    ("support", ("support", "friction_coefficient"), 5.0),
])
def test_the_ranges_shown_are_the_validators_own(pages, anchor, path, bad) -> None:
    """A bad value given to the validator directly is refused with a message the page
    shows for that key (the page is not written by hand)."""
    from switchtwin.design import parse_design
    from switchtwin.errors import InputError

    data = tomllib.loads((ROOT / "switchtwin" / "designs" / "repoint.toml").read_text())
    edited = copy.deepcopy(data)
    node = edited
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = bad
    with pytest.raises(InputError) as error:
        parse_design(edited)
    row = _row(pages["reference/design-keys.md"], anchor, path[-1])
    assert error.value.allowed.replace("|", "\\|") in row, (error.value.allowed, row)


@pytest.mark.parametrize(("key", "unit"), [
    ("stiffness_kN_per_mm", "kN/mm"), ("damping_N_s_per_mm", "N s/mm"),
    ("friction_speed_rad_s", "rad/s"), ("current_ki_V_per_A_s", "V/(A s)"),
    ("position_ki_per_s2", "1/s^2"), ("cable_resistivity_ohm_mm2_per_m", "ohm mm^2/m"),
    ("ambient_temperature_C", "degC"), ("gear_ratio", ""), ("adc_bits", ""),
])
def test_units_from_key_suffixes(gen, key, unit) -> None:
    assert gen.suffix_unit(key) == unit


def test_the_readme_is_short_with_the_two_quick_start_commands() -> None:
    text = README.read_text(encoding="utf-8")
    lines = text.splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines (at most 250)"
    start = lines.index("## Quick start")
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")),
               len(lines))
    section = lines[start + 1:end]
    fences = [i for i, line in enumerate(section) if line.startswith("```")]
    assert len(fences) == 2, "one fenced code block under ## Quick start"
    commands = [line.strip() for line in section[fences[0] + 1:fences[1]] if line.strip()]
    assert commands == ["python3 tasks.py run", "python3 tasks.py test"]


def test_the_readme_links_and_figures_exist() -> None:
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert local, "the README links the docs"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README links to files that do not exist: {missing}"
    assert re.search(r"!\[[^\]]*\]\(docs/[\w-]+\.png\)", text), "the README shows a figure"
