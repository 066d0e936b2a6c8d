"""The design file as a form: one field per value, grouped as the file groups them.

A field is named as in the file (``rail.length_mm``, ``bearers[1].cam_radius_mm``,
``control.final.current_kp_V_per_A``), holds its value in the file's user units,
and carries the allowed range that the design validator itself states: the form
asks :func:`switchtwin.design.parse_design` with a probe value in that one field
and reads :attr:`switchtwin.errors.InputError.allowed` (no hand-written copy of the
ranges, so it follows the validator when the validator changes).

Nothing here knows the physics; it uses the public API only.
"""

from __future__ import annotations

import ast
import copy
import math
import re
from dataclasses import dataclass
from typing import Any

from switchtwin.design import parse_design
from switchtwin.errors import InputError, SwitchtwinError

#: Probes tried in turn on a field of each kind; the first the validator rejects
#: *at that field* gives the field's allowed range.
PROBES: dict[str, tuple[Any, ...]] = {
    "number": (-1.0, 1e12),
    "integer": (-1, 10**9),
    "text": ("", "\u2400not-an-option"),
    "boolean": ("not a boolean",),
    "list": ([], "not a list"),
}
#: The allowed range of a number field the validator accepts any finite value for.
ANY_NUMBER = "a finite real number"

Path = tuple[str | int, ...]


@dataclass(frozen=True)
class Field:
    """One value of the design file.

    name: dotted name as in the file and in the validator's errors; path: the keys
    and list indices that reach it in the parsed TOML; group: the table it sits in
    ("" for the top level); kind: "number", "integer", "text", "choice", "boolean" or
    "list" (an array of numbers or names, typed as a TOML array); value: as in the file (user units); allowed: the validator's range;
    options: the choices of a "choice" field; note: the file's comment on the line.
    """

    name: str
    path: Path
    group: str
    kind: str
    value: Any
    allowed: str
    options: tuple[str, ...] = ()
    note: str = ""


def field_name(path: Path) -> str:
    """``("bearers", 1, "cam_radius_mm")`` -> ``"bearers[1].cam_radius_mm"``."""
    text = ""
    for key in path:
        text += f"[{key}]" if isinstance(key, int) else (f".{key}" if text else key)
    return text


def value_kind(value: Any) -> str:
    """The form field kind of a design file's value (:class:`Field`)."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "number"
    if isinstance(value, str):
        return "text"
    if isinstance(value, list):
        return "list"
    raise TypeError(f"no form field for a {type(value).__name__}")


def _leaves(data: Any, path: Path = ()) -> list[tuple[Path, Any]]:
    if isinstance(data, dict):
        return [leaf for key, value in data.items() for leaf in _leaves(value, (*path, key))]
    if isinstance(data, list) and data and all(isinstance(item, dict) for item in data):
        return [leaf for index, item in enumerate(data)
                for leaf in _leaves(item, (*path, index))]
    return [(path, data)]


def resolve_path(data: dict[str, Any], name: str) -> Path:
    """The path of a dotted field name; a list item by index or by its ``name``:
    ``bearers[1].cam_radius_mm`` and ``bearers[B2].cam_radius_mm`` are the same field."""
    path: list[str | int] = []
    node: Any = data
    for part in re.findall(r"[^.\[\]]+|\[[^\]]*\]", name):
        if part.startswith("["):
            label = part[1:-1]
            if not isinstance(node, list):
                raise InputError(name, label, f"an index into a list ({field_name(tuple(path))}"
                                 " is not one)")
            names = [item.get("name") for item in node if isinstance(item, dict)]
            if label.isdigit() and int(label) < len(node):
                index = int(label)
            elif label in names:
                index = names.index(label)
            else:
                raise InputError(name, label, f"an index below {len(node)} or one of {names}")
            path.append(index)
            node = node[index]
        else:
            if not isinstance(node, dict) or part not in node:
                known = sorted(node) if isinstance(node, dict) else []
                raise InputError(name, part, f"a key of {field_name(tuple(path)) or 'the file'}"
                                 f" (known: {known})")
            path.append(part)
            node = node[part]
    return tuple(path)


def get_value(data: dict[str, Any], path: Path) -> Any:
    node: Any = data
    for key in path:
        node = node[key]
    return node


def with_value(data: dict[str, Any], path: Path, value: Any) -> dict[str, Any]:
    """A deep copy of ``data`` with the value at ``path`` replaced."""
    edited = copy.deepcopy(data)
    node: Any = edited
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return edited


def rejection(data: dict[str, Any], source: str = "<form>") -> InputError | None:
    """The validator's verdict on a whole design: None if valid, else its error."""
    try:
        parse_design(copy.deepcopy(data), source)
    except InputError as error:
        return error
    return None


def allowed_range(data: dict[str, Any], path: Path, kind: str) -> str:
    """The allowed range of one field, as the validator words it (see the module doc)."""
    name = field_name(path)
    for probe in PROBES["text" if kind == "choice" else kind]:
        try:
            error = rejection(with_value(data, path, probe))
        except SwitchtwinError:
            continue
        if error is not None and error.field == name:
            # a node position's error names the node nearest the probe: not a range
            return re.sub(r"\s*\(nearest node [^)]*\)", "", error.allowed)
    return ANY_NUMBER if kind in ("number", "integer") else "any value"


def _options(allowed: str) -> tuple[str, ...]:
    """The choices in an allowed range of the form ``one of ['a', 'b']``."""
    if allowed.startswith("one of ["):
        try:
            options = ast.literal_eval(allowed.removeprefix("one of "))
        except (ValueError, SyntaxError):
            return ()
        if isinstance(options, list) and all(isinstance(o, str) for o in options):
            return tuple(options)
    return ()


def file_notes(text: str) -> dict[str, str]:
    """Comments of a TOML text by field name: ``key = value  # note`` and the comment
    lines that continue it (the same column, no key), as the bundled file writes them."""
    notes: dict[str, str] = {}
    table: Path = ()
    counts: dict[str, int] = {}
    last = None
    for line in text.splitlines():
        stripped = line.strip()
        header = re.fullmatch(r"\[\[\s*([\w.-]+)\s*\]\]|\[\s*([\w.-]+)\s*\]", stripped.split("#")[0]
                              .strip())
        if header:
            if header.group(1):
                key = header.group(1)
                counts[key] = counts.get(key, -1) + 1
                table = (*key.split("."), counts[key])
            else:
                table = tuple(header.group(2).split("."))
            last = None
            continue
        match = re.match(r"\s*([\w-]+)\s*=\s*(?:\"[^\"]*\"|[^#])*#\s?(.*)$", line)
        if match:
            last = field_name((*table, match.group(1)))
            notes[last] = match.group(2).strip()
        elif stripped.startswith("#") and last is not None and line.index("#") > 20:
            notes[last] += " " + stripped.lstrip("#").strip()
        elif re.match(r"\s*[\w-]+\s*=", line) or not stripped:
            last = None
    return notes


def design_fields(data: dict[str, Any], notes: dict[str, str] | None = None) -> list[Field]:
    """Every value of a (valid) design as a :class:`Field`, in file order."""
    notes = notes or {}
    fields = []
    for path, value in _leaves(data):
        kind = value_kind(value)
        allowed = allowed_range(data, path, kind)
        options = _options(allowed) if kind == "text" else ()
        if options:
            kind = "choice"
        group = field_name(path[:-1])
        fields.append(Field(field_name(path), path, group, kind, value, allowed, options,
                            notes.get(field_name(path), "")))
    return fields


def group_title(data: dict[str, Any], group: str) -> str:
    """A group's heading: its table name, and a list item's own ``name``."""
    if not group:
        return "design"
    try:
        item = get_value(data, resolve_path(data, group))
    except InputError:
        return group
    if isinstance(item, dict) and isinstance(item.get("name"), str) and group.endswith("]"):
        return f"{group}  {item['name']}"
    return group


def parse_entry(text: Any, kind: str) -> Any:
    """A value typed into a field, as the TOML value it stands for.

    Numbers are read as TOML would (``inf`` too); text that is not a number is passed
    on as it is, so the validator names the field and says what it must be."""
    if kind == "list" and isinstance(text, str):
        import tomllib

        try:                       # a TOML array; anything else goes to the validator
            return tomllib.loads(f"value = {text.strip()}")["value"]
        except tomllib.TOMLDecodeError:
            return text
    if kind in ("boolean", "text", "choice") or not isinstance(text, str):
        return text
    entry = text.strip().replace("_", "")
    if kind == "integer" and re.fullmatch(r"[+-]?\d+", entry):
        return int(entry)
    try:
        number = float(entry)
    except ValueError:
        return text
    if kind == "integer" and number.is_integer() and math.isfinite(number):
        return number        # the validator says it must be an integer
    return number


def format_entry(value: Any) -> str:
    """A value as the field shows it (numbers as TOML writes them; a list as a TOML
    array)."""
    if isinstance(value, list):
        import tomli_w

        return tomli_w.dumps({"value": value}).split("=", 1)[1].strip()
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return str(value)


def to_toml(data: dict[str, Any], source: str) -> str:
    """A design as a TOML file that ``load_design`` and ``switchtwin run`` read."""
    import tomli_w

    header = (f"# Design edited in the switchtwin web app (from {source}).\n"
              "# User units as in switchtwin/designs/repoint.toml (mm, cm^4, GPa, mH, "
              "kg cm^2, N/mm).\n\n")
    return header + tomli_w.dumps(data)
