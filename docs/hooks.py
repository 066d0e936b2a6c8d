"""MkDocs hooks: add the reference pages that docs/gen_reference.py makes from the code,
and the figures the pages show that live outside docs/."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from mkdocs.structure.files import File

HERE = Path(__file__).resolve().parent
#: Files outside docs/ that pages show, by their path in the site (kept where they are
#: made: a benchmark writes its own figure).
OUTSIDE = {"speed_at_accuracy.png": HERE.parent / "benchmarks" / "speed_at_accuracy.png"}


def _generator():
    spec = importlib.util.spec_from_file_location("switchtwin_docs_gen_reference",
                                                  HERE / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def on_files(files, config):
    """Each generated page joins the site's files (not written into docs/)."""
    for path, text in _generator().pages().items():
        files.append(File.generated(config, path, content=text))
    for path, source in OUTSIDE.items():
        files.append(File.generated(config, path, abs_src_path=str(source)))
    return files
