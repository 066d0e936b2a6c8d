"""The FMU tests (tests/test_fmu.py) in a pytest process of their own.

pythonfmu's FMU binary hosts its Python slave in the interpreter of the process that
loads it; loaded into this session's interpreter it corrupted the heap for later tests.
The child runs the same tests, and this test fails with its report if any of them fails.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def test_fmu_tests_pass_in_their_own_process() -> None:
    pytest.importorskip("fmpy")
    pytest.importorskip("pythonfmu")
    environment = dict(os.environ, SWITCHTWIN_FMU_CHILD="1")
    child = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
         str(HERE / "test_fmu.py")], cwd=HERE.parent, env=environment, capture_output=True,
        text=True, timeout=1800)
    report = child.stdout[-6000:] + child.stderr[-3000:]
    print(report)
    assert child.returncode == 0, report
    assert " passed" in child.stdout and " failed" not in child.stdout, report
