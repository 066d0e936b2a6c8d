"""A griffe extension: the package's docstrings as mkdocstrings renders them well.

The package writes its docstrings for Sphinx-like readers: ``:class:`Name``` roles, and
in NumPy style, a closing paragraph after the Parameters section.  Here, when the API
pages are built (the package's files are not touched):

- a role ``:class:`switchtwin.x.Y``` (any role) becomes code, ```switchtwin.x.Y```;
- ``[a] [b]`` (an interval, then its unit) is not taken for a reference link ``[b]``;
- a paragraph after a section's items that is not an item (``name: text`` or ``name``)
  is moved above the first section, where NumPy style keeps prose.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:py:)?[a-z]+:`~?([^`]+)`")
ITEM = re.compile(r"^[\w*][\w, *\[\]]*(\s*:.*)?$")


def _rewrite(text: str) -> str:
    text = ROLE.sub(r"`\1`", text)
    text = re.sub(r"\] \[(?=[^\]`]*\])", r"] \\[", text)
    lines = text.splitlines()
    headers = [i for i in range(len(lines) - 1)
               if lines[i].strip() and re.fullmatch(r"-{3,}", lines[i + 1].strip())]
    if not headers:
        return text
    moved: list[str] = []
    keep: list[str] = []
    index = 0
    in_section = False
    while index < len(lines):
        line = lines[index]
        if index in headers:
            in_section = True
            keep += [line, lines[index + 1]]
            index += 2
            continue
        after_blank = index > 0 and not lines[index - 1].strip()
        if (in_section and after_blank and line.strip() and not line.startswith(" ")
                and not ITEM.match(line.strip())):
            paragraph = []
            while index < len(lines) and lines[index].strip() and index not in headers:
                paragraph.append(lines[index])
                index += 1
            moved += ["", *paragraph]
            continue
        keep.append(line)
        index += 1
    if not moved:
        return text
    first = keep.index(lines[headers[0]])
    return "\n".join([*keep[:first], *moved[1:], "", *keep[first:]]).rstrip()


class PackageDocstrings(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _rewrite(obj.docstring.value)
