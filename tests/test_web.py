"""The web app: its form, its runs, and the page in a real (headless) browser.

The browser test starts ``switchtwin serve`` on a free port on 127.0.0.1, drives
Debian's Chromium through Playwright (no browser of Playwright's own), changes
B2's cam radius and checks that the verdicts and the current plot follow, that a
rejected value is shown at its field and nothing runs, that the downloaded design
loads, and prints the median time from an edit to the updated plots (a benchmark
figure, not an assertion).  ``SWITCHTWIN_WEB_SCREENSHOT=docs/web_app.png`` makes it
refresh the web app page's screenshot (docs/web.md).  It is skipped, saying why, where Chromium or
Playwright is missing; ``.ci/run`` installs Chromium so CI always runs it.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import time
import tomllib
import urllib.request
from pathlib import Path

import pytest

from switchtwin.cli import build_parser
from switchtwin.design import load_design, parse_design
from switchtwin.errors import InputError
from switchtwin.web.app import read_design
from switchtwin.web.form import (
    design_fields,
    file_notes,
    parse_entry,
    resolve_path,
    to_toml,
    with_value,
)
from switchtwin.web.twin import Twin, bundled_scenario, with_fault

ROOT = Path(__file__).resolve().parents[1]


def bundled_text(name: str) -> str:
    return (ROOT / "switchtwin" / "scenarios_data" / f"{name}.toml").read_text()

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
B2_RADIUS = "bearers[1].cam_radius_mm"
#: Set to a path (e.g. docs/web_app.png) to write the page's screenshot there.
SCREENSHOT_VARIABLE = "SWITCHTWIN_WEB_SCREENSHOT"


@pytest.fixture(scope="module")
def design_file():
    return read_design("repoint")


@pytest.fixture(scope="module")
def fields(design_file):
    data, _, text = design_file
    return {field.name: field for field in design_fields(data, file_notes(text))}


# -- the form --------------------------------------------------------------------------

def test_every_value_of_the_file_is_a_field_in_file_order(design_file, fields):
    data, _, _ = design_file
    names = list(fields)
    assert names[0] == "name"
    assert "rail.damping.ratio_first_lateral" in names
    assert [n for n in names if n.endswith("cam_radius_mm")] == [
        "bearers[0].cam_radius_mm", "bearers[1].cam_radius_mm", "bearers[2].cam_radius_mm"]
    assert fields[B2_RADIUS].value == data["bearers"][1]["cam_radius_mm"]
    assert fields["contact.law"].kind == "choice"
    assert fields["drive.brake"].kind == "boolean"
    assert "paper" in fields["bearers[1].required_clearance_mm"].note


@pytest.mark.parametrize("name, bad", [(B2_RADIUS, -3.0), ("rail.elements", 0),
                                       ("rail.poisson_ratio", 0.7),
                                       ("model.low_modes", 1000),
                                       ("rail.damping.ratio_first_vertical", 1.5)])
def test_allowed_range_is_the_validators_own_words(design_file, fields, name, bad):
    """The form's range equals what parse_design says for another bad value."""
    data, _, _ = design_file
    with pytest.raises(InputError) as caught:
        parse_design(with_value(data, fields[name].path, bad))
    assert caught.value.field == name
    assert fields[name].allowed == caught.value.allowed


def test_choices_come_from_the_validator(fields):
    assert fields["contact.law"].options == ("hopper-walls", "pin-in-slot", "paper")
    assert fields["cam.fit"].options == ("lateral", "none")
    assert set(fields["control.use"].options) == {"final", "C1", "C2", "sampled"}


def test_list_items_by_index_or_by_name(design_file):
    data, _, _ = design_file
    assert resolve_path(data, "bearers[B2].cam_radius_mm") == ("bearers", 1, "cam_radius_mm")
    assert resolve_path(data, B2_RADIUS) == ("bearers", 1, "cam_radius_mm")
    with pytest.raises(InputError, match="one of"):
        resolve_path(data, "bearers[B7].cam_radius_mm")


def test_entries_are_read_as_toml_values():
    assert parse_entry("56.5", "number") == 56.5
    assert parse_entry("inf", "number") == float("inf")
    assert parse_entry("33", "integer") == 33
    assert parse_entry("abc", "number") == "abc"        # the validator words the error


def test_written_design_loads_with_load_design(design_file, tmp_path):
    data, source, _ = design_file
    edited = with_value(data, ("bearers", 1, "cam_radius_mm"), 57.25)
    path = tmp_path / "edited.toml"
    path.write_text(to_toml(edited, source))
    design = load_design(path)
    assert design.bearer("B2").cam_radius == pytest.approx(57.25e-3, rel=1e-12)
    assert tomllib.loads(path.read_text()) == edited


# -- the twin behind the page ------------------------------------------------------------

def test_twin_rejects_before_running_and_reports_failed_runs(design_file):
    data, _, _ = design_file
    twin = Twin()
    with pytest.raises(InputError) as caught:
        twin.evaluate(with_value(data, ("bearers", 1, "cam_radius_mm"), -1.0),
                      bundled_scenario("normal"))
    assert caught.value.field == B2_RADIUS
    with pytest.raises(InputError) as caught:
        twin.evaluate(data, with_fault(bundled_scenario("normal"),
                                       {"kind": "cam_jam", "drive": "B1M1", "time_s": 99.0}))
    assert caught.value.field == "scenario: faults[0].time_s"
    failed = twin.evaluate(data, with_fault(bundled_scenario("normal"), {
        "kind": "power_loss", "bearer": "B9", "time_s": 1.0}))
    assert failed.run is None and "B9" in failed.failure
    ran = twin.evaluate(data, bundled_scenario("normal"))
    assert ran.failure is None and ran.report.requirements
    assert twin.evaluate(data, bundled_scenario("normal")) is ran      # cached by content


def test_results_download_in_each_format(design_file, tmp_path):
    data, _, _ = design_file
    twin = Twin()
    ran = twin.evaluate(data, bundled_scenario("normal"))
    for suffix in ("csv", "nc", "mat"):
        name, content = twin.result_file(data, bundled_scenario("normal"), suffix)
        assert name == f"normal.{suffix}" and content
        (tmp_path / name).write_bytes(content)
    header = (tmp_path / "normal.csv").read_text().splitlines()[0]
    assert header.startswith("time") and "B2M1.current [A]" in header
    import xarray as xr

    with xr.open_dataset(tmp_path / "normal.nc") as dataset:
        assert dataset["current"].shape == ran.run.result["current"].shape
    with pytest.raises(InputError):
        twin.result_file(data, bundled_scenario("normal"), "xlsx")


def test_cli_has_serve_and_keeps_its_commands():
    parser = build_parser()
    arguments = parser.parse_args(["serve"])
    assert (arguments.design, arguments.host, arguments.port) == ("repoint", "127.0.0.1", 8050)
    arguments = parser.parse_args(["serve", "my.toml", "--port", "9000", "--host", "0.0.0.0"])
    assert (arguments.design, arguments.host, arguments.port) == ("my.toml", "0.0.0.0", 9000)
    for command in ("run", "margins", "campaign", "tune", "validate"):
        assert parser.parse_args([command]).command == command


def test_serve_refuses_a_bad_design_in_one_line(tmp_path, capsys):
    from switchtwin.cli import main

    assert main(["serve", str(tmp_path / "missing.toml")]) == 2
    assert "not found" in capsys.readouterr().err
    _, _, text = read_design("repoint")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("cam_radius_mm = 56.2", "cam_radius_mm = -56.2"))
    assert main(["serve", str(bad)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "bearers[1].cam_radius_mm" in error
    assert main(["serve", "--port", "70000"]) == 2
    assert "--port" in capsys.readouterr().err


# -- the page in a browser ------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp* write them) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            columns = line.split()
            address, state = columns[1], columns[3]
            if state == "0A" and int(address.rsplit(":", 1)[1], 16) == port:
                found.append(address)
    return found


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = _free_port()
    log = tmp_path_factory.mktemp("serve") / "serve.log"
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    with log.open("w") as output:
        process = subprocess.Popen([sys.executable, "-m", "switchtwin", "serve", "--port",
                                    str(port)], stdout=output, stderr=subprocess.STDOUT,
                                   env=environment, cwd=ROOT)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + 180.0      # a cold machine compiles the kernels
        while True:
            if process.poll() is not None:
                pytest.fail(f"switchtwin serve exited: {log.read_text()}")
            try:
                with urllib.request.urlopen(url, timeout=2.0) as response:
                    if response.status == 200:
                        break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.fail(f"switchtwin serve did not answer: {log.read_text()}")
                time.sleep(0.3)
        yield url, port
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()


def test_server_listens_on_loopback_only_by_default(server):
    _, port = server
    addresses = _listening(port)
    assert addresses, f"nothing listens on port {port}"
    # 0100007F:PORT is 127.0.0.1 (little-endian hex); 0.0.0.0 or :: would be all hosts
    assert all(a.split(":")[0] == "0100007F" for a in addresses), addresses


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium; .ci/run does)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="Playwright's Python package is not installed")
    with sync_api.sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


CURRENT_FINGERPRINT = """() => {
    const plot = document.querySelector('#current .js-plotly-plot');
    if (!plot || !plot.data) return '';
    return plot.data.map(t => t.name + ':' + t.y.reduce((a, b) => a + b, 0).toFixed(6)).join('|');
}"""


def _state(page) -> tuple[str, str]:
    return page.inner_text("#verdicts"), page.evaluate(CURRENT_FINGERPRINT)


def _edit_input(page, selector: str, value: str) -> None:
    field = page.locator(selector)
    field.fill(value)
    field.press("Enter")


def _edit(page, name: str, value: str) -> None:
    _edit_input(page, f'input[name="{name}"]', value)


def _choose(page, dropdown: str, option: str) -> None:
    page.click(dropdown)
    page.get_by_role("option", name=option, exact=True).click()


def _wait_for_change(page, before: tuple[str, str], timeout: float = 15.0) -> float:
    """Seconds until both the verdict table and the current plot differ from ``before``."""
    start = time.perf_counter()
    page.wait_for_function(
        f"""([table, plot]) => document.querySelector('#verdicts').innerText !== table
            && ({CURRENT_FINGERPRINT})() !== plot && ({CURRENT_FINGERPRINT})() !== ''""",
        arg=list(before), timeout=timeout * 1e3, polling="raf")
    return time.perf_counter() - start


def test_the_page_in_a_browser(browser, server, tmp_path, capsys):
    url, _ = server
    page = browser.new_page(viewport={"width": 1500, "height": 1280}, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(url)
    page.wait_for_function(f"({CURRENT_FINGERPRINT})() !== ''", timeout=60e3)
    page.wait_for_selector("#verdicts td.pass")
    first = _state(page)
    assert "lift at B2" in first[0]

    # an edit of B2's cam radius: the verdicts and the currents follow, each time
    timings, server = [], []
    for radius in ("57.0", "56.6", "57.4", "56.8", "57.2", "56.4", "57.1", "56.7", "57.3"):
        before = _state(page)
        start = time.perf_counter()
        _edit(page, B2_RADIUS, radius)
        _wait_for_change(page, before)
        timings.append(time.perf_counter() - start)
        status = page.inner_text("#status")
        server.append([float(v) for v in re.findall(r"(\d+) ms", status)])
    assert all(len(s) == 3 for s in server), server     # build+run, integration, page
    run, integration, made = (statistics.median(column) for column in zip(*server,
                                                                          strict=True))
    with capsys.disabled():     # a benchmark figure: printed in every run, -s or not
        print(f"\nweb app, {len(timings)} edits of B2's cam radius: edit to updated verdicts "
              f"and plots in the browser, median {1e3 * statistics.median(timings):.0f} ms "
              f"(min {1e3 * min(timings):.0f}, max {1e3 * max(timings):.0f}); on the server, "
              f"medians: build and run {run:.0f} ms, of which integration {integration:.0f} ms; "
              f"whole page update {made:.0f} ms")
    edited = _state(page)
    assert edited[0] != first[0] and edited[1] != first[1]

    # the play button animates the rails' shape in the page
    shape_y = "() => JSON.stringify(document.querySelector('#shape .js-plotly-plot').data[0].y)"
    still = page.evaluate(shape_y)
    page.locator("#shape .updatemenu-button").first.click()
    page.wait_for_function(f"(still) => ({shape_y})() !== still", arg=still, timeout=10e3)
    page.locator("#shape .updatemenu-button").nth(1).click()

    # pin, edit, and the pinned run is drawn beneath
    page.click("#pin-button")
    page.wait_for_function("document.querySelector('#status').innerText.includes('pinned')")
    before = _state(page)
    _edit(page, B2_RADIUS, "58.0")
    _wait_for_change(page, before)
    names = page.evaluate("""() => document.querySelector('#current .js-plotly-plot')
                             .data.map(t => t.name)""")
    assert "pinned run" in names and "B2M1" in names
    assert len(names) == 2 * len([n for n in names if n != "pinned run"])
    assert "pinned" in page.inner_text("#verdicts")
    # the web app page's picture: refreshed only when asked, so a test run leaves the tree clean
    shot = Path(os.environ.get(SCREENSHOT_VARIABLE) or tmp_path / "web_app.png")
    shot = shot if shot.is_absolute() else ROOT / shot
    page.screenshot(path=str(shot), full_page=False)
    assert shot.read_bytes()[:4] == b"\x89PNG"

    # a rejected value: its message at the field, and nothing runs
    settled = _state(page)
    _edit(page, B2_RADIUS, "-5")
    message = page.locator('[id*="field-error"][id*="bearers[1].cam_radius_mm"]')
    message.wait_for(state="visible")
    assert "bearers[1].cam_radius_mm" in message.inner_text()
    assert "> 0 mm" in message.inner_text()
    page.wait_for_function("document.querySelector('#status').innerText.startsWith('Not run')")
    time.sleep(0.5)
    assert _state(page) == settled

    # a cam radius below the cam clearance: the validator names cam.clearance_mm, in a
    # closed group, which opens to show it
    cam_group = page.locator('details[id*="\\"cam\\""]')
    assert cam_group.get_attribute("open") is None
    _edit(page, B2_RADIUS, "0.4")
    clearance = page.locator('[id*="field-error"][id*="cam.clearance_mm"]')
    clearance.wait_for(state="visible")
    assert "smaller than every cam radius" in clearance.inner_text()
    assert cam_group.get_attribute("open") is not None
    assert _state(page) == settled

    # the page keeps working: a valid value runs again and clears the message
    _edit(page, B2_RADIUS, "57.5")
    page.wait_for_function(
        "!document.querySelector('#status').innerText.startsWith('Not run')")
    message.wait_for(state="hidden")

    # a fault: a jammed cam at B1 stops the throw, and the outcome says so
    before = _state(page)
    _choose(page, "#fault-kind", "cam_jam")
    _wait_for_change(page, before)
    assert "cam_jam of B1M1" in page.inner_text("#status")
    assert "does not complete" in page.inner_text("#outcome")
    # a fault time after the run: the message at the fault, nothing runs
    settled = _state(page)
    _edit_input(page, "#fault-time", "99")
    page.wait_for_function("document.querySelector('#fault-error').innerText.includes("
                           "'faults[0].time_s')")
    assert "<= duration_s = 12 s" in page.inner_text("#fault-error")
    assert _state(page) == settled
    before = settled
    _choose(page, "#fault-kind", "none")
    _wait_for_change(page, before)
    assert page.inner_text("#fault-error") == ""

    # an uploaded scenario the validator rejects: its message at the upload, nothing runs
    settled = _state(page)
    rejected = tmp_path / "too-long.toml"
    rejected.write_text(bundled_text("normal").replace("duration_s = 12.0", "duration_s = 1e9"))
    page.set_input_files("#upload input[type=file]", str(rejected))
    page.wait_for_function("document.querySelector('#upload-message').innerText"
                           ".includes('duration_s')")
    assert "too-long.toml" in page.inner_text("#upload-message")
    assert _state(page) == settled

    # an uploaded scenario whose fault names a drive the design lacks: the run fails,
    # the page says why and keeps working
    scenario = tmp_path / "ghost-drive.toml"
    scenario.write_text('name = "ghost-drive"\ndescription = "A fault on a drive that is not '
                        'there."\nduration_s = 4.0\npowered_bearers = ["B1", "B2", "B3"]\n'
                        '[[commands]]\ntime_s = 0.5\nangle_deg = 180.0\n'
                        '[[faults]]\nkind = "cam_jam"\ndrive = "B9M1"\ntime_s = 1.0\n')
    settled = _state(page)
    page.set_input_files("#upload input[type=file]", str(scenario))
    page.wait_for_function("document.querySelector('#status').innerText.includes('failed')")
    assert "B9M1" in page.inner_text("#status")
    assert _state(page) == settled
    _choose(page, "#scenario", "single-bearer")
    page.wait_for_function("document.querySelector('#status').innerText"
                           ".startsWith('single-bearer: ')")
    assert _state(page) != settled

    # the downloaded design file loads with load_design
    with page.expect_download() as download:
        page.click("#download-design-button")
    path = tmp_path / download.value.suggested_filename
    download.value.save_as(path)
    assert load_design(path).bearer("B2").cam_radius == pytest.approx(57.5e-3, rel=1e-12)

    # results download (CSV): the run's columns
    with page.expect_download() as download:
        page.click("#download-csv-button")
    csv = tmp_path / download.value.suggested_filename
    download.value.save_as(csv)
    assert csv.read_text().splitlines()[0].startswith("time")

    # another tab has its own runs: it shows the design as loaded, and its edits do
    # not reach this tab
    mine = _state(page), page.inner_text("#status")
    other = browser.new_page(viewport={"width": 1500, "height": 1000})
    other.goto(url)
    other.wait_for_function(f"({CURRENT_FINGERPRINT})() !== ''", timeout=60e3)
    assert _state(other) == first
    _edit(other, "bearers[2].cam_radius_mm", "48.0")
    _wait_for_change(other, first)
    assert _state(other) != mine[0]
    assert (_state(page), page.inner_text("#status")) == mine
    other.close()
    assert not errors, errors
    page.close()
