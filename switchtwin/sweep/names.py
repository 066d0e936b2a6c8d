"""Dotted names: any value of a design or scenario file, addressed as in the file.

A design value is its path of keys in the design file, in the file's own user units:
``drive.gear_ratio``, ``supply.voltage_V``, ``contact.stiffness_lateral_N_per_mm``,
``control.final.position_kp_per_s``.  A list of tables is addressed by an entry's
``name`` (``bearers.B2.cam_radius_mm``) or by its index (``bearers[1].cam_radius_mm``,
as the design's own errors name it).  A scenario value is ``scenario.`` and its path in
the scenario file (``scenario.duration_s``, ``scenario.faults[0].time_s``,
``scenario.commands[0].angle_deg``); it is set in every scenario of the sweep.

Names are resolved against the parsed TOML document (a dict), and a point is applied to
a deep copy of it, so the design's own validator checks every value.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from switchtwin.errors import InputError

#: Prefix of scenario values.
SCENARIO_PREFIX = "scenario."

_TOKEN = re.compile(r"^([A-Za-z0-9_\-]+)((?:\[\d+\])*)$")


def is_scenario_value(name: str) -> bool:
    """True if ``name`` addresses a scenario value (``scenario.KEY...``)."""
    return name.startswith(SCENARIO_PREFIX)


def _steps(name: str, field: str) -> list[str | int]:
    """``bearers.B2.cam_radius_mm`` -> ["bearers", "B2", "cam_radius_mm"];
    ``faults[0].time_s`` -> ["faults", 0, "time_s"]."""
    if not isinstance(name, str) or not name or name.startswith(".") or name.endswith("."):
        raise InputError(field, name, "a dotted name such as drive.gear_ratio")
    steps: list[str | int] = []
    for token in name.split("."):
        match = _TOKEN.match(token)
        if match is None:
            raise InputError(field, name, "a dotted name of keys (letters, digits, _ and -) "
                             "and list indices [i], such as bearers[1].cam_radius_mm")
        steps.append(match.group(1))
        steps += [int(index) for index in re.findall(r"\[(\d+)\]", match.group(2))]
    return steps


def _describe(node: Any) -> str:
    if isinstance(node, dict):
        return f"one of {sorted(node)}"
    if isinstance(node, list):
        names = [entry.get("name") for entry in node if isinstance(entry, dict)]
        if names and all(isinstance(n, str) for n in names):
            return f"an entry name ({', '.join(names)}) or an index [0] to [{len(node) - 1}]"
        return f"an index [0] to [{len(node) - 1}]"
    return "nothing below a value"


def _child(node: Any, step: str | int, name: str, field: str, done: str) -> tuple[Any, Any]:
    """The key (dict key or list index) of ``step`` in ``node`` and the child there."""
    where = done or "the file's top level"
    if isinstance(step, int):
        if isinstance(node, list) and 0 <= step < len(node):
            return step, node[step]
        raise InputError(field, name, f"a known value: [{step}] under {where} should be "
                         f"{_describe(node)}")
    if isinstance(node, dict) and step in node:
        return step, node[step]
    if isinstance(node, list):
        for index, entry in enumerate(node):
            if isinstance(entry, dict) and entry.get("name") == step:
                return index, entry
    raise InputError(field, name, f"a known value: '{step}' under {where} should be "
                     f"{_describe(node)}")


def resolve(data: dict[str, Any], name: str, field: str = "name") -> list[str | int]:
    """The concrete path of keys and indices of ``name`` in ``data`` (a parsed TOML
    file); an unknown name raises :class:`InputError` on ``field``, naming what is known.
    The name must end on a value, not on a table or a list of tables."""
    node: Any = data
    path: list[str | int] = []
    done = ""
    for step in _steps(name, field):
        key, node = _child(node, step, name, field, done)
        path.append(key)
        done = f"{done}[{step}]" if isinstance(step, int) else (f"{done}.{step}" if done
                                                                 else str(step))
    if isinstance(node, dict) or (isinstance(node, list) and node
                                  and all(isinstance(e, dict) for e in node)):
        raise InputError(field, name, f"a value, not a table: below it is {_describe(node)}")
    return path


def file_field(path: list[str | int]) -> str:
    """The path as the design's own errors write it: ``bearers[1].cam_radius_mm``."""
    text = ""
    for key in path:
        text += f"[{key}]" if isinstance(key, int) else (f".{key}" if text else key)
    return text


def get_value(data: dict[str, Any], path: list[str | int]) -> Any:
    """The value at ``path`` in ``data``."""
    node: Any = data
    for key in path:
        node = node[key]
    return node


def document_copy(node: Any) -> Any:
    """A deep copy of a parsed TOML document: its tables and arrays copied, its values
    (strings, numbers, booleans, dates: immutable) shared; anything else through
    :func:`copy.deepcopy`.  (A sweep copies its design document once a point: 36 us
    against ``deepcopy``'s 95 on the bundled design, measured.)"""
    kind = type(node)
    if kind is dict:
        return {key: document_copy(value) for key, value in node.items()}
    if kind is list:
        return [document_copy(value) for value in node]
    if kind in (str, int, float, bool) or node is None:
        return node
    return copy.deepcopy(node)


def with_values(data: dict[str, Any], values: list[tuple[list[str | int], Any]]
                ) -> dict[str, Any]:
    """A deep copy of ``data`` with each (path, value) set."""
    edited = document_copy(data)
    for path, value in values:
        node: Any = edited
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edited
