"""A stage of the main job that fails is reported with its scenario, stage and hint, and
every other result and figure is still written (switchtwin run, run_case_study).

The failures are made by patching one stage (the margins of ``single-bearer`` raise the
message a five-bearer design gave there; a figure's drawing; a file's writing; a
simulation); the outputs that remain are checked against the public API's own run of the
same scenario.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import switchtwin.casestudy as casestudy
import switchtwin.plots as plots
from switchtwin.cli import main
from switchtwin.design import load_design
from switchtwin.errors import SwitchtwinError
from switchtwin.results import Result
from switchtwin.scenarios import load_scenario, run_scenario
from switchtwin.simulate import SolverSettings

EQUILIBRIUM = ("no static equilibrium found with the cams at [28. 0.53 -0.87 -0.31 -0.19] "
               "deg (residual 3.10e-02 mm)")


@pytest.fixture
def broken_stages(monkeypatch):
    """single-bearer's margins, normal's figure and single-bearer's MAT file fail."""
    loops = casestudy.scenario_loops

    def scenario_loops(run, angle_deg=90.0):
        if run.scenario.name == "single-bearer":
            raise SwitchtwinError(EQUILIBRIUM)
        return loops(run, angle_deg)

    figure = plots.run_figure

    def run_figure(result, title="", marks=None):
        if title.startswith("normal:"):
            raise RuntimeError("the figure's renderer failed")
        return figure(result, title, marks)

    to_mat = Result.to_mat

    def mat(self, path):
        if "single-bearer" in str(path):
            raise OSError(28, "No space left on device")
        return to_mat(self, path)

    monkeypatch.setattr(casestudy, "scenario_loops", scenario_loops)
    monkeypatch.setattr(plots, "run_figure", run_figure)
    monkeypatch.setattr(Result, "to_mat", mat)


def test_failed_stages_are_named_and_every_other_output_is_written(broken_stages, tmp_path,
                                                                    capsys, monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)        # the printed width: a pipe's
    out = tmp_path / "out"
    status = main(["run", "--scenario", "normal", "--scenario", "single-bearer", "--no-sweep",
                   "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 1                                  # a stage failed: not bad input
    errors = [line for line in captured.err.splitlines() if line.startswith("switchtwin:")]
    assert len(errors) == 3, captured.err
    margins, export, figure = errors                   # in the order the stages ran
    assert margins.startswith("switchtwin: error: scenario single-bearer, stage margins "
                              f"failed: {EQUILIBRIUM} (hint: the live loops are linearised")
    assert figure.startswith("switchtwin: error: scenario normal, stage figure "
                             "fig10_normal.png failed: RuntimeError: the figure's renderer")
    assert export.startswith("switchtwin: error: scenario single-bearer, stage export "
                             "single-bearer.mat failed: OSError")
    assert "(hint: the folder given with --out must be writable" in export

    for name in ("results/normal.csv", "results/normal.nc", "results/normal.mat",
                 "results/single-bearer.csv", "results/single-bearer.nc",
                 "fig11_single_bearer.png", "fig09_margins.png", "report.txt", "report.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert not (out / "fig10_normal.png").exists()
    assert not (out / "results" / "single-bearer.mat").exists()

    text = (out / "report.txt").read_text()
    assert "Stages that failed (3; every other result is written):" in text
    assert text.rstrip().endswith("SOME STAGES FAILED in: normal, single-bearer")
    summary = text[:text.index("\nDetail (")]             # the report's answer, first
    assert "Stages that failed (3; every other result is written):" in summary
    assert captured.out.startswith(summary)                 # printed as report.txt has it
    data = json.loads((out / "report.json").read_text())
    assert data["passed"] is False
    assert [(f["scenario"], f["stage"]) for f in data["failures"]] == [
        ("single-bearer", "margins"), ("single-bearer", "export single-bearer.mat"),
        ("normal", "figure fig10_normal.png")]
    scenarios = {s["name"]: s for s in data["scenarios"]}
    assert scenarios["normal"]["loops"] is not None
    assert scenarios["single-bearer"]["loops"] is None

    # What was written for single-bearer is its run: the API's own, requirement by
    # requirement (no margin requirement: those were not judged), and its currents.
    design = load_design("repoint")
    direct = run_scenario(design, load_scenario("single-bearer"),
                          SolverSettings(rtol=1e-5, output_step=2e-3))   # the CLI's defaults
    expected = {r.name: r.passed for r in casestudy.report_scenario(direct).requirements}
    written = {r["name"]: r["passed"] for r in scenarios["single-bearer"]["requirements"]}
    assert written == expected
    assert not any("margin" in name for name in written)
    path = out / "results" / "single-bearer.csv"
    header = path.read_text().split("\n", 1)[0].split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, header.index("B1M1.current [A]")],
                               direct.result.signal("current", drive="B1M1"),
                               rtol=1e-8, atol=1e-9)     # the CSV's 9 significant digits


def test_a_failed_simulation_leaves_the_other_scenarios(monkeypatch):
    real = casestudy.run_scenario

    def run(design, scenario, settings=None, **keywords):
        if scenario.name == "normal":
            raise SwitchtwinError("the fast path failed in [2.5, 2.6] s: step size 1e-14 s")
        return real(design, scenario, settings, **keywords)

    monkeypatch.setattr(casestudy, "run_scenario", run)
    study = casestudy.run_case_study(
        load_design("repoint"), [load_scenario("normal"), load_scenario("single-bearer")],
        SolverSettings(), sweep=False, controllers=False, brake_variant=False)
    assert [r.run.scenario.name for r in study.scenarios] == ["single-bearer"]
    (failure,) = study.failures
    assert (failure.scenario, failure.stage, failure.bad_input) == ("normal", "simulation",
                                                                     False)
    assert failure.message == "the fast path failed in [2.5, 2.6] s: step size 1e-14 s"
    assert "--path reference" in failure.hint
    assert study.margins is not None and not study.passed
    assert study.scenarios[0].loops is not None


def test_a_scenario_that_does_not_fit_the_design_is_bad_input(tmp_path, capsys):
    scenario = tmp_path / "b9.toml"
    scenario.write_text(
        (load_scenario_text("normal")).replace('powered_bearers = "all"',
                                               'powered_bearers = ["B1", "B9"]')
        .replace('name = "normal"', 'name = "b9"'))
    out = tmp_path / "out"
    status = main(["run", "--scenario", "normal", "--scenario", str(scenario), "--no-sweep",
                   "--no-plot", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert "scenario b9, stage simulation failed: scenario.powered_bearers = 'B9'" in err
    assert "the scenario or option given does not fit this design" in err
    assert (out / "results" / "normal.csv").is_file() and (out / "report.json").is_file()


def load_scenario_text(name: str) -> str:
    from importlib import resources

    text = resources.files("switchtwin.scenarios_data").joinpath(f"{name}.toml").read_text()
    assert 'powered_bearers = "all"' in text and f'name = "{name}"' in text
    return text
