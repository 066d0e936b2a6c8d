"""Build the FMU: the slave, the design's TOML text and the input kind, with pythonfmu."""

from __future__ import annotations

import json
import shutil
import tempfile
import tomllib
from importlib import resources
from pathlib import Path

from switchtwin.design import BUNDLED, parse_design
from switchtwin.errors import InputError, MissingExtraError, UsageError
from switchtwin.stepper import INPUT_KINDS

#: The design values an FMU exposes as parameters, where the design has them: (variable,
#: TOML path, unit, description).  ``{bearer}`` stands for each bearer (its cam radius, or
#: its point machine's crank radius).
PARAMETERS = (
    ("supply_voltage", ("supply", "voltage_V"), "V", "supply voltage (the voltage limit)"),
    ("gear_ratio", ("drive", "gear_ratio"), "1", "gearhead ratio of every drive"),
    ("motor_resistance", ("drive", "resistance_ohm"), "Ohm", "motor armature resistance"),
    ("torque_constant", ("drive", "torque_constant_Nm_per_A"), "N.m/A",
     "motor torque constant"),
    ("{bearer}.cam_radius", ("bearers", "{index}", "cam_radius_mm"), "mm",
     "cam radius of bearer {bearer} (throw 2 r, lift r)"),
    ("{bearer}.crank_radius", ("bearers", "{index}", "crank_radius_mm"), "mm",
     "crank radius of the point machine at {bearer} (its drive rod's stroke 2 r)"),
    ("clutch_torque", ("drive", "clutch_torque_Nm"), "N.m",
     "set torque of the point machines' friction clutch"),
    ("contact_stiffness_lateral", ("contact", "stiffness_lateral_N_per_mm"), "N/mm",
     "lateral stiffness of the cam pin in the hopper slot"),
    ("contact_stiffness_vertical", ("contact", "stiffness_vertical_N_per_mm"), "N/mm",
     "vertical stiffness of the cam pin under the hopper"),
)

SLAVE_MODULE = "switchtwin_slave"
#: The FMU's default experiment [s]: start, stop (the bundled ``normal`` scenario: the
#: forward throw at 1 s, the return at 6 s, settled by 12 s) and communication step (the
#: step the FMU is tested at against ``run_scenario``).
DEFAULT_EXPERIMENT = {"start_s": 0.0, "stop_s": 12.0, "step_s": 1e-3}


def _design_text(name_or_path: str | Path) -> tuple[str, str]:
    key = str(name_or_path)
    if key in BUNDLED:
        return resources.files("switchtwin.designs").joinpath(BUNDLED[key]).read_text(), key
    path = Path(key)
    if not path.is_file():
        raise UsageError(f"design {key!r} not found: not a bundled design "
                              f"({', '.join(BUNDLED)}) nor a file")
    return path.read_text(encoding="utf-8"), path.stem


def _parameters(data: dict) -> list[dict]:
    """The parameter table for a design's data (only the values the file has)."""
    rows = []
    for name, path, unit, text in PARAMETERS:
        if path[0] == "bearers":
            for index, bearer in enumerate(data["bearers"]):
                if path[2] not in bearer:         # (a cam's radius, or a crank's)
                    continue
                rows.append({"name": name.format(bearer=bearer["name"]),
                             "path": ["bearers", index, path[2]], "unit": unit,
                             "description": text.format(bearer=bearer["name"]),
                             "value": float(bearer[path[2]])})
            continue
        table = data
        for part in path[:-1]:
            table = table.get(part, {})
        if path[-1] in table:
            rows.append({"name": name, "path": list(path), "unit": unit, "description": text,
                         "value": float(table[path[-1]])})
    return rows


def host_requirements() -> list[str]:
    """What a host needs to run an FMU built here, as lines for the user: which Python,
    switchtwin installed in it, and how a tool that is not Python reaches that Python.

    pythonfmu's FMU holds the slave's source and the design, not the package: its binary
    starts the slave in a Python interpreter of the process that loads it (on Linux it
    takes the Python C API from the process; on Windows it links python3.dll)."""
    import sys
    import sysconfig

    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (
        sysconfig.get_config_var("LDLIBRARY") or f"libpython{version}.so")
    return [
        f"a Python >= 3.11 (switchtwin's own need; this FMU was built with Python "
        f"{sys.version.split()[0]} at {sys.executable}) in which switchtwin and pythonfmu "
        f"are installed: pip install 'switchtwin[fmu]' in that Python (the FMU carries the "
        f"design and the slave's source, not the package)",
        "a Python tool (fmpy, PyFMI) runs the FMU in its own interpreter: start the tool "
        "from that Python",
        f"another tool (OpenModelica, Simulink's FMU block) must give the FMU that Python: "
        f"on Linux start the tool with its library preloaded (LD_PRELOAD={library}) and "
        f"PYTHONPATH={sysconfig.get_paths()['purelib']}; on Windows with that Python's "
        f"folder on PATH (not tried here: no such tool on this machine)",
    ]


def build_fmu(design: str | Path = "repoint", out: str | Path = "switch.fmu",
              inputs: str = "commands") -> Path:
    """Write an FMI 2.0 co-simulation FMU of ``design`` (bundled name or TOML path) to
    ``out``, its inputs the drives' ``commands`` (with power-enable flags) or
    ``voltages``.  Returns the FMU's path."""
    try:
        from pythonfmu import FmuBuilder  # optional: the [fmu] extra
    except ModuleNotFoundError:
        raise MissingExtraError("building an FMU", "pythonfmu", "fmu") from None

    if inputs not in INPUT_KINDS:
        raise InputError("inputs", inputs, f"one of {list(INPUT_KINDS)}")
    out = Path(out)
    if out.suffix != ".fmu":
        raise InputError("out", str(out), "a file name ending in .fmu")
    text, design_name = _design_text(design)
    data = tomllib.loads(text)
    parse_design(data, str(design))                       # a bad design fails here, clearly
    config = {"inputs": inputs, "design_name": design_name, "parameters": _parameters(data),
              "default_experiment": DEFAULT_EXPERIMENT}
    with tempfile.TemporaryDirectory(prefix="switchtwin_fmu_") as folder:
        folder = Path(folder)
        script = folder / f"{SLAVE_MODULE}.py"
        shutil.copyfile(Path(__file__).with_name("slave.py"), script)
        project = folder / "project"
        project.mkdir()
        (project / "design.toml").write_text(text, encoding="utf-8")
        (project / "switchtwin_fmu.json").write_text(json.dumps(config, indent=1),
                                                     encoding="utf-8")
        out.parent.mkdir(parents=True, exist_ok=True)
        built = FmuBuilder.build_FMU(
            script, dest=out, project_files=[project / "design.toml",
                                             project / "switchtwin_fmu.json"],
            canGetAndSetFMUstate=True, canSerializeFMUstate=False,
            canHandleVariableCommunicationStepSize=True, needsExecutionTool=True)
    return Path(built)
