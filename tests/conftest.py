"""Shared fixtures: the REPOINT rail section and a few other sections."""

from __future__ import annotations

import math
import os
import sys

import pytest

from switchtwin.rail import RailSection

#: The REPOINT (60E1-like) section in SI, as in the bundled design.
REPOINT = RailSection(area=7670e-6, inertia_lateral=512.3e-8, inertia_vertical=3038.3e-8,
                      torsion_constant=209.2e-8, polar_inertia=2032.0e-8, mass_per_length=60.0,
                      youngs_modulus=200e9, poisson_ratio=0.3)

#: A stubby, shear-dominated section: makes every shear term large and visible.
STUBBY = RailSection(area=0.02, inertia_lateral=4e-5, inertia_vertical=9e-5,
                     torsion_constant=5e-5, polar_inertia=1.3e-4, mass_per_length=150.0,
                     youngs_modulus=70e9, poisson_ratio=0.33, shear_coefficient_lateral=0.6,
                     shear_coefficient_vertical=0.3)


@pytest.fixture
def repoint_section() -> RailSection:
    return REPOINT


@pytest.fixture(params=["repoint", "stubby"])
def section(request: pytest.FixtureRequest) -> RailSection:
    return {"repoint": REPOINT, "stubby": STUBBY}[request.param]


def rel(value: float, truth: float) -> float:
    """Relative difference of ``value`` against ``truth``."""
    return abs(value - truth) / abs(truth) if truth != 0.0 else abs(value)


INF = math.inf


# -- ending the run -----------------------------------------------------------------------
# In clean-clone CI runs the test process crashed (SIGSEGV, exit 245) after pytest had
# printed its report, every test passed, in what runs after the report (plugins'
# unconfigure hooks, interpreter teardown); suspects are the FMU binary that fmpy loads into
# this interpreter (pythonfmu runs its slave in it), the browser driver's and Dask's threads.
# Until the cause is found, the run ends with pytest's own status as soon as its report is
# out (this wrapper is the outermost of the session's end), skipping only what follows it;
# SWITCHTWIN_TEST_TEARDOWN=1 runs the teardown, to look for the crash.
@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    yield
    if os.environ.get("SWITCHTWIN_TEST_TEARDOWN") != "1":
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(session.exitstatus))
