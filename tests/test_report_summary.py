"""The main job's report starts with its answer (issue 25, item 3).

``switchtwin run`` on the bundled design, every scenario (the real command, in a child
process, as a user runs it, its standard output a pipe): at most 150 printed lines, each
at most 100 characters, beginning with the summary that report.txt begins with; the
summary's margins are the requirement rows' own (measured value against the row's
bounds); report.html holds every figure the run wrote, embedded, and opens in Debian's
Chromium with them (skipped, saying why, without Chromium or Playwright; ``.ci/run``
installs Chromium).  A design whose drives each set K_T = 1.44 prints 1.44; a scenario
file's description is in its figure's title, with what the run did on this design; the
figures draw the limits, the command and fault instants, and both rails.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

import switchtwin.plots as plots
from switchtwin.casestudy import limit_name
from switchtwin.cli import main
from switchtwin.reference import paper_tables
from switchtwin.report import DETAIL_HEADING, Pre, _table, wrap_lines

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def _environment() -> dict[str, str]:
    """The child's environment: this checkout's package first, no $COLUMNS (a pipe: the
    default 100 columns)."""
    environment = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    environment["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT), *filter(None, [environment.get("PYTHONPATH")])])
    environment.setdefault("OPENBLAS_NUM_THREADS", "1")
    return environment


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """``switchtwin run --out OUT`` with its defaults (every scenario, figures, sweep)."""
    out = tmp_path_factory.mktemp("run") / "out"
    completed = subprocess.run([sys.executable, "-m", "switchtwin", "run", "--out", str(out)],
                               capture_output=True, text=True, check=False, cwd=ROOT,
                               env=_environment(), timeout=900)
    assert completed.returncode in (0, 1), completed.stderr[-3000:]
    assert "Traceback" not in completed.stderr, completed.stderr[-3000:]
    return completed.stdout, out


def test_the_run_prints_at_most_150_lines_and_begins_with_the_summary(full_run) -> None:
    printed, out = full_run
    lines = printed.splitlines()
    print(f"switchtwin run printed {len(lines)} lines, the longest "
          f"{max(len(line) for line in lines)} characters")
    assert len(lines) <= 150
    assert max(len(line) for line in lines) <= 100
    assert lines[0] == "switchtwin case study: REPOINT stub switch (bundled:repoint)"
    assert lines[1].startswith(("ALL REQUIREMENTS PASS in: ", "SOME REQUIREMENTS FAIL in: ",
                                "SOME STAGES FAILED in: "))
    assert lines[1].endswith(" in: normal, single-bearer, bearer1-fails")
    for scenario in ("normal", "single-bearer", "bearer1-fails"):
        assert any(line.startswith(f"  {scenario}: PASS: ") or
                   line.startswith(f"  {scenario}: FAIL: ") for line in lines[:40])
    heading = next(k for k, line in enumerate(lines) if line.startswith("Worst margin"))
    healthy = next(k for k, line in enumerate(lines) if line.startswith("Healthy drives'"))
    assert heading < healthy                      # the summary first, then the tables
    # the same summary heads report.txt, whose detail follows it
    text = (out / "report.txt").read_text()
    summary = text[:text.index(f"\n{DETAIL_HEADING} (")]
    assert printed.startswith(summary)
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "energy ledger [J]" in text and "energy ledger [J]" not in printed
    assert text.rstrip().splitlines()[-1] == lines[1]           # the verdict closes it


def test_each_limits_margin_is_the_worst_row_against_its_own_bounds(full_run) -> None:
    """report.json's summary: per run and limit the least margin of that limit's rows over
    every move, each row's margin its value against its bounds, positive exactly when the
    row passes; and the peak current's bound is the requirement table's limit."""
    _, out = full_run
    data = json.loads((out / "report.json").read_text())
    assert list(data)[:3] == ["design", "passed", "summary"]
    runs = {r["run"]: r for r in data["summary"]["runs"]}
    assert set(runs) == {"normal", "single-bearer", "bearer1-fails", "bearer1-fails (brake)"}
    scenarios = {s["name"] + (" (brake)" if s["brake"] else ""): s for s in data["scenarios"]}
    limit = paper_tables()["requirements"]["motor_current_A_max"]
    for label, summary in runs.items():
        rows = scenarios[label]["requirements"]
        for row in rows:
            sides = ([row["value"] - row["low"]] if row["low"] is not None else []) + \
                    ([row["high"] - row["value"]] if row["high"] is not None else [])
            assert sides, row["name"]                   # every requirement has a bound
            assert row["margin"] == pytest.approx(min(sides), abs=1e-12)
            if row["margin"] != 0.0:
                assert (row["margin"] > 0.0) == row["passed"], row
            if row["unit"] == "A":
                assert row["high"] == limit
                assert row["margin"] == pytest.approx(limit - row["value"])
        for entry in summary["limits"]:
            same = [r for r in rows if _limit(r) == entry["name"]]
            assert entry["rows"] == len(same) >= 1
            assert entry["margin"] == pytest.approx(min(r["margin"] for r in same))
            assert entry["passed"] == all(r["passed"] for r in same)
        assert summary["passed"] == all(r["passed"] for r in rows)
        assert summary["failed"] == [r["name"] for r in rows if not r["passed"]]
        assert {e["name"] for e in summary["limits"]} == {_limit(r) for r in rows}
    # the return move's rows count: a limit judged on both moves has two rows
    assert any(entry["rows"] == 2 for entry in runs["normal"]["limits"])


def _limit(row: dict) -> str:
    from switchtwin.metrics import Requirement

    return limit_name(Requirement(**{k: v for k, v in row.items() if k != "margin"}))


class _Page(HTMLParser):
    """Every tag's attributes, and the <img> sources."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag, attrs) -> None:
        self.tags.append((tag, dict(attrs)))


def _figures(out: Path) -> list[Path]:
    return sorted(out.glob("fig*.png"))


def test_report_html_is_self_contained_with_every_figure_embedded(full_run) -> None:
    _, out = full_run
    page = (out / "report.html").read_text()
    parser = _Page()
    parser.feed(page)
    images = [attrs for tag, attrs in parser.tags if tag == "img"]
    figures = _figures(out)
    assert len(figures) == 6                        # Figs. 8-12 and the brake run's
    assert len(images) == len(figures)
    embedded = sorted(base64.b64decode(a["src"].split(",", 1)[1]) for a in images
                      if a["src"].startswith("data:image/png;base64,"))
    assert embedded == sorted(path.read_bytes() for path in figures)    # the files, each
    for tag, attrs in parser.tags:
        assert tag not in ("link", "script", "iframe", "object", "embed"), tag
        for name in ("src", "href"):
            value = attrs.get(name)
            assert value is None or value.startswith(("data:", "#")), (tag, name, value)
    assert "url(" not in page                       # no file or address from the style
    for label in ("normal", "single-bearer", "bearer1-fails", "bearer1-fails (brake)"):
        assert f"<td>{label}</td>" in page


def test_report_html_opens_in_chromium_with_its_figures(full_run, tmp_path) -> None:
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium; .ci/run does)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="Playwright's Python package is not installed")
    _, out = full_run
    path = (out / "report.html").resolve()
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            requested: list[str] = []

            def only_the_file(route) -> None:    # anything else the page asks for: refused
                url = route.request.url
                if url == path.as_uri() or url.startswith("data:"):
                    route.continue_()
                else:
                    requested.append(url)
                    route.abort()

            page.route("**/*", only_the_file)
            errors: list[str] = []
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.goto(path.as_uri(), wait_until="load")
            shown = page.evaluate("""() => Array.from(document.images).map(image => ({
                complete: image.complete, width: image.naturalWidth,
                height: image.naturalHeight, alt: image.alt,
                drawn: image.getBoundingClientRect().width}))""")
            verdict = page.inner_text("#verdict")
            summary = page.inner_text("body")
            page.screenshot(path=str(tmp_path / "report.png"), full_page=False)
        finally:
            browser.close()
    assert not errors and not requested, (errors, requested)
    assert len(shown) == len(_figures(out)) == 6
    for image in shown:
        assert image["complete"] and image["width"] > 500 and image["height"] > 300, image
        assert image["drawn"] > 300, image
    assert {image["alt"].split(":")[0] for image in shown} >= {
        "normal", "single-bearer", "bearer1-fails", "bearer1-fails (brake)"}
    assert verdict.startswith(("ALL REQUIREMENTS PASS", "SOME REQUIREMENTS FAIL",
                               "SOME STAGES FAILED"))
    assert "Worst margin to each limit" in summary and "Headline figures" in summary
    assert (tmp_path / "report.png").read_bytes()[:4] == b"\x89PNG"


# -- the words are this run's -------------------------------------------------------------
FORWARD = """name = "{name}"
description = "{description}"
duration_s = 3.5
powered_bearers = "all"

[[commands]]
time_s = 1.0
angle_deg = 180.0
"""


def _every_drive(torque_constant: float) -> str:
    """The bundled design with a [[drives]] entry per drive, each with its own K_T."""
    text = (ROOT / "switchtwin" / "designs" / "repoint.toml").read_text()
    entries = "".join(f'\n[[drives]]\nbearer = "{bearer}"\nrail = "{rail}"\n'
                      f"torque_constant_Nm_per_A = {torque_constant}\n"
                      for bearer in ("B1", "B2", "B3") for rail in ("A", "B"))
    assert "\n[cam]\n" in text
    return text.replace("\n[cam]\n", entries + "\n[cam]\n", 1)


def test_every_drives_own_torque_constant_is_the_one_printed(tmp_path, monkeypatch,
                                                             capsys) -> None:
    """Each [[drives]] entry with K_T = 1.44 (the shared [drive] keeps 0.72): the summary
    and the ledger say 1.44, nowhere 0.72; --verbose prints report.txt as written."""
    monkeypatch.delenv("COLUMNS", raising=False)
    design = tmp_path / "strong.toml"
    design.write_text(_every_drive(1.44))
    scenario = tmp_path / "forward.toml"
    scenario.write_text(FORWARD.format(name="forward", description="the forward throw alone"))
    out = tmp_path / "out"
    status = main(["run", str(design), "--scenario", str(scenario), "--no-sweep", "--no-plot",
                   "--verbose", "--out", str(out)])
    printed = capsys.readouterr().out
    assert status in (0, 1)
    text = (out / "report.txt").read_text()
    assert printed.startswith(text)                 # --verbose: the full report
    assert "Motors: K_T = K_b = 1.44 N m/A (every drive)" in text
    assert "motors: one motor constant, K_T = K_b = 1.44 N m/A (energy-consistent)" in text
    assert "0.72 N m/A" not in text
    data = json.loads((out / "report.json").read_text())
    assert data["summary"]["motors"] == "K_T = K_b = 1.44 N m/A (every drive)"


def test_drives_that_differ_are_named_with_their_constants() -> None:
    from switchtwin.design import load_design
    from switchtwin.report import motors_text

    design = load_design("repoint-single-drive")       # B3's weaker motor: K_T = 1.0
    constants = {d: design.drive_parameters(d).torque_constant for d in design.drive_names}
    assert len(set(constants.values())) == 2
    text = motors_text(design)
    for value in set(constants.values()):
        drives = ", ".join(d for d, k in constants.items() if k == value)
        assert f"K_T = K_b = {value:g} N m/A ({drives})" in text


def test_a_scenarios_description_and_its_run_title_its_figure(tmp_path, monkeypatch) -> None:
    """A scenario file's own description heads its figure's title, then what the run did
    on this design (B2's drives by name, from the design); the figure draws the current
    limit of the requirements, the command and fault instants, and both rails."""
    description = "B2 drops out half a second into the throw (a check of the title)"
    scenario = tmp_path / "b2-drops.toml"
    scenario.write_text(FORWARD.format(name="b2-drops", description=description)
                        + '\n[[faults]]\nkind = "power_loss"\nbearer = "B2"\ntime_s = 1.5\n')
    drawn = []
    real = plots.run_figure

    def run_figure(result, title="", marks=None):
        figure = real(result, title, marks)
        drawn.append((title, figure))
        return figure

    monkeypatch.setattr(plots, "run_figure", run_figure)
    out = tmp_path / "out"
    status = main(["run", "--scenario", str(scenario), "--no-sweep", "--out", str(out)])
    assert status in (0, 1)
    assert [t.split(":")[0] for t, _ in drawn] == ["b2-drops", "b2-drops (brake)"]
    title, figure = drawn[0]
    first, *rest = title.split("\n")
    assert first.startswith("b2-drops: B2 drops out half a second")
    assert " ".join(title.split()).startswith(f"b2-drops: {description}")
    made = " ".join(" ".join(rest).split())
    assert made.startswith("REPOINT stub switch: every bearer powered (B1, B2 and B3); "
                           "0 -> 180 deg at 1 s; B2 (B2M1+B2M2) loses power at 1.5 s")
    assert figure._suptitle.get_text() == title
    assert (out / "fig_b2-drops.png").stat().st_size > 10_000
    assert description in (out / "report.html").read_text()

    angles, currents, lateral, vertical = figure.axes
    limit = paper_tables()["requirements"]["motor_current_A_max"]
    levels = {round(float(line.get_ydata()[0]), 9) for line in currents.lines
              if len(set(line.get_ydata())) == 1}
    assert {limit, -limit} <= levels
    instants = {float(line.get_xdata()[0]) for line in angles.lines
                if len(set(line.get_xdata())) == 1}
    assert {1.0, 1.5} <= instants                           # the command and the fault
    labels = {line.get_label() for line in lateral.lines}
    assert {"B1 A", "B1 B", "B3 A", "B3 B"} <= labels      # both rails
    segments = [c for c in vertical.collections if c.get_label().startswith("B2 lift limit")]
    assert segments and "55.2 mm" in segments[0].get_label()


# -- the layout ----------------------------------------------------------------------------
def test_a_wide_table_wraps_its_text_column_then_splits_into_column_groups() -> None:
    header = ["name", *(f"value {k}" for k in range(12))]
    rows = [["a long requirement name that needs wrapping", *(f"{k * 1.5:.2f}"
                                                              for k in range(12))],
            ["short", *("1.00" for _ in range(12))]]
    lines = _table(header, rows, 60, "l" + "r" * 12, wrap=0)
    assert all(isinstance(line, Pre) and len(line) <= 60 for line in lines)
    cells = " ".join(lines).split()
    for row in rows:                                    # every cell is still there
        for cell in row[1:]:
            assert cell in cells
    assert sum(line.startswith("name") for line in lines) >= 2      # column groups
    prose = wrap_lines(["  " + "word " * 40, *lines], 50)
    assert all(len(line) <= 50 for line in prose[:5])
    assert prose[1].startswith("      word")          # continuation indented four more
    assert prose[-len(lines):] == lines                  # tables are kept as laid out


def test_the_margin_of_a_requirement_is_its_value_against_its_bounds() -> None:
    from switchtwin.metrics import Requirement

    below = Requirement("peak motor current (B1M1)", "< 20 A", 7.5, "A", True, None, high=20.0)
    band = Requirement("throw at B1", "133.2 +- 1 mm", 132.6, "mm", True, None,
                       low=132.2, high=134.2)
    above = Requirement("lift at B2", "> 55.2 mm", 55.0, "mm", False, None, low=55.2)
    assert below.margin == pytest.approx(12.5)
    assert band.margin == pytest.approx(0.4)
    assert above.margin == pytest.approx(-0.2)
    assert Requirement("x", "", 1.0, "", True, None).margin is None
    assert limit_name(below) == "peak motor current"
    assert limit_name(Requirement("return: lift at B2", "> 55.2 mm", 55.3, "mm", True, None,
                                  "return", low=55.2)) == "lift at B2"


def test_the_brief_lists_only_the_sensitivity_runs_that_flip_a_verdict() -> None:
    from switchtwin.casestudy import Sensitivity, SensitivityRow
    from switchtwin.report import render_sensitivity

    def row(label: str, factor: float, flipped: dict[str, bool]) -> SensitivityRow:
        return SensitivityRow(label, factor, {"deck.stiffness_N_per_mm": 5e4 * factor}, "",
                              "normal", "ok", None, flipped, not flipped)

    rows = [row("deck stiffness", 0.1, {"lift at B2": False}),
            *(row("deck stiffness", 10.0, {}) for _ in range(5))]
    sensitivity = Sensitivity(rows, 12.0, 7)
    every = render_sensitivity(sensitivity, 100)
    brief = render_sensitivity(sensitivity, 100, flipping_only=True)
    assert sum("x10" in line for line in every) == 5
    assert sum("x10" in line for line in brief) == 0
    assert any("lift at B2 -> FAIL" in line for line in brief)
    assert "The other 5 scaled runs flip no verdict (report.txt lists every run)." in brief
    quiet = render_sensitivity(Sensitivity(rows[1:], 10.0, 6), 100, flipping_only=True)
    assert "All 5 scaled runs flip no verdict (report.txt lists every run)." in quiet
