#!/usr/bin/env python3
"""One-command set-up and tasks, needing only Python (>= 3.11) and pip.

    python3 tasks.py run     make .venv if needed, install, run the main job
    python3 tasks.py test    make .venv if needed, install, run the test suite
    python3 tasks.py bench   make .venv if needed, install, run the benchmarks
    python3 tasks.py docs    make .venv if needed, install, build the docs site strictly
                             into site/ (mkdocs build --strict; open site/index.html)

The virtual environment is rebuilt when pyproject.toml changes.  Extra
arguments after the task go to the command (e.g. ``tasks.py test -k rail``).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
STAMP = VENV / ".switchtwin-installed"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")


def _fingerprint() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_environment() -> Path:
    """Create .venv and install the package with its test extras (which include the
    docs' dependencies), once per pyproject."""
    python = BIN / "python"
    if STAMP.exists() and python.exists() and STAMP.read_text() == _fingerprint():
        return python
    if not python.exists():
        print("tasks: creating virtual environment .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    print("tasks: installing switchtwin and its dependencies into .venv", flush=True)
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    "-e", f"{ROOT}[test]"], check=True)
    STAMP.write_text(_fingerprint())
    return python


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"run", "test", "bench", "docs"}:
        print(__doc__)
        return 2
    task, extra = argv[0], argv[1:]
    python = ensure_environment()
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg",
                       NO_MKDOCS_2_WARNING="1")
    if task == "run":
        command = [str(python), "-m", "switchtwin", "run", *extra]
    elif task == "test":
        command = [str(python), "-m", "pytest", *extra]
    elif task == "docs":
        command = [str(python), "-m", "mkdocs", "build", "--strict", *extra]
    else:
        command = [str(python), str(ROOT / "benchmarks" / "run.py"), *extra]
    return subprocess.run(command, cwd=ROOT, env=environment).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
