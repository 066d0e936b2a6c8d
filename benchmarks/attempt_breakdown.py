"""Where a step attempt of the fast path goes (not a test).

    .venv/bin/python benchmarks/attempt_breakdown.py [SCENARIO] [--design NAME] [--repeats 15]

Builds an instrumented copy of :func:`switchtwin.fast.wmethod.integrate_segment`: the
same source, compiled with a read of the CPU's cycle counter (``llvm.readcyclecounter``)
before each marked line, so that each section's cycles add up (the counter reads cost
~16 ns each, a few per stage).  Runs the scenario's fast path with it ``--repeats``
times after a warm-up and prints microseconds per step attempt of each section (the
minimum over the runs: the machine is shared), beside the uninstrumented integration's
thread CPU time.  The cycle counter is calibrated against ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import inspect
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from switchtwin.design import load_design
from switchtwin.fast import wmethod
from switchtwin.scenarios import load_scenario, run_scenario, scenario_system
from switchtwin.simulate import SolverSettings


@intrinsic
def cycles(typingctx):
    """The CPU's cycle counter."""
    def codegen(context, builder, signature, arguments):
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter")
        return builder.call(function, [])

    return types.int64(), codegen


#: (start of a line of integrate_segment, its occurrence (-1: every one, the read going
#: after the line), section that the time up to the read belongs to, indentation).  The counter's variables (``tick``,
#: ``tock``) must not be names the integrator uses.
MARKS = (
    ("    while t1 - t > 1e-12", 1, "set-up", 4),
    ("        if mu != factored_mu:", 1, "step control", 8),
    ("        # The stages, in transformed", 1, "factorisation", 8),
    ("                eq.rhs(t + tableau[i, T_ALPHA] * h", 1, "stage vectors", 16),
    ("            if forced:", 1, "stage right-hand sides", 12),
    ("            solve(mu, stage, ks[i]", 1, "stage vectors", 12),
    ("            solve(mu, stage, ks[i]", -1, "solves", 12),       # -1: after the line
    ("        error = 0.0", 1, "solution and estimate", 8),
    ("        if not error <= 1.0:", 1, "error norm", 8),
    ("            continue", 1, "rejection", 12),
    ("        span = t_new - t", 1, "step end: rates and local Jacobians", 8),
    ("        fraction, drive, guard = eq.first_event", 1, "guards", 8),
    ("        reach = t_new if drive", 1, "first event", 8),
    ("        if drive >= 0:", 1, "samples (Hermite)", 8),
    ("        if refresh:", 2, "copies", 8),
    ("        growth = min(4.0", 1, "df/dt", 8),
    ("    return index, h", 1, "step control", 4),
)
SECTIONS = list(dict.fromkeys(section for _, _, section, _ in MARKS))


def instrumented(kernel):
    """``kernel`` (integrate_segment) compiled with the counter reads (an extra last
    argument)."""
    source = inspect.getsource(kernel.py_func)
    lines = source.splitlines()
    out, seen = [], {}
    for line in lines:
        after = []
        for start, occurrence, section, indent in MARKS:
            statement = line.split("#")[0].rstrip()
            if line.startswith(start) and (statement == start or not start.endswith(":")):
                if occurrence > 0:
                    seen[start] = seen.get(start, 0) + 1
                read = (" " * indent + f"tock = cycles(); tm[{SECTIONS.index(section)}] += "
                        "tock - tick; tick = tock")
                if occurrence < 0:
                    after.append(read)
                elif seen[start] == occurrence:
                    out.append(read)
        out.append(line)
        out.extend(after)
    text = "\n".join(out)
    text = text.replace("@njit(cache=True, error_model=\"numpy\")\n", "")
    text = text.replace("guard_after, guard_scratch, event, transition_step):",
                        "guard_after, guard_scratch, event, transition_step, tm):\n    tick = cycles()", 1)
    missing = [start for start, occurrence, _, _ in MARKS
               if seen.get(start, 0) < max(occurrence, 1)]
    if missing:
        raise SystemExit(f"integrate_segment changed: no line starts with {missing}")
    # As a module of its own (the integrator's names, and the counter), compiled by Numba
    # like the original.
    folder = Path(tempfile.mkdtemp())
    (folder / "instrumented_kernel.py").write_text(
        "from numba import njit\n"
        "from switchtwin.fast.wmethod import *\n"
        "from switchtwin.fast.wmethod import _borrow_factors, _fresh_w, _store_knot, eq, factor, solve\n"
        f"from {__name__} import cycles\n\n"
        "@njit(error_model=\"numpy\")\n" + text + "\n")
    sys.path.insert(0, str(folder))
    import instrumented_kernel

    return instrumented_kernel.integrate_segment


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="normal")
    parser.add_argument("--design", default="repoint")
    parser.add_argument("--repeats", type=int, default=15)
    arguments = parser.parse_args(argv)
    design, scenario = load_design(arguments.design), load_scenario(arguments.scenario)
    system = scenario_system(design, scenario)
    settings = SolverSettings(path="fast")
    original = wmethod.integrate_segment
    cpu = [0.0]

    def timed(*args):
        start = time.thread_time()
        result = original(*args)
        cpu[0] += time.thread_time() - start
        return result

    wmethod.integrate_segment = timed
    run_scenario(design, scenario, settings, system=system, profiles=False)
    cpus, walls = [], []
    for _ in range(arguments.repeats):
        cpu[0] = 0.0
        run = run_scenario(design, scenario, settings, system=system, profiles=False)
        cpus.append(cpu[0])
        walls.append(run.result.attrs["solver_wall_s"])
    attrs = run.result.attrs
    attempts = attrs["solver_steps"] + attrs["solver_rejected"]
    counter = instrumented(original)
    tm = np.zeros(len(SECTIONS), dtype=np.int64)
    wmethod.integrate_segment = lambda *args: counter(*args, tm)

    @njit
    def read():
        return cycles()

    read()
    start, clock = read(), time.perf_counter()
    time.sleep(0.2)
    hz = (read() - start) / (time.perf_counter() - clock)
    run_scenario(design, scenario, settings, system=system, profiles=False)
    rows = []
    for _ in range(arguments.repeats):
        tm[:] = 0
        run_scenario(design, scenario, settings, system=system, profiles=False)
        rows.append(tm.copy())
    wmethod.integrate_segment = original
    least = np.array(rows).min(axis=0)
    print(f"{arguments.scenario}: {attrs['solver_steps']:.0f} steps + "
          f"{attrs['solver_rejected']:.0f} rejected; integration {1e3 * statistics.median(walls):.2f} "
          f"ms (median wall), {1e3 * min(cpus):.2f} ms thread CPU (min), "
          f"{1e6 * min(cpus) / attempts:.2f} us per attempt")
    print(f"instrumented: {1e6 * least.sum() / hz / attempts:.2f} us per attempt, by section "
          f"(minimum over {arguments.repeats} runs):")
    for k, section in enumerate(SECTIONS):
        print(f"  {section:38s} {1e6 * least[k] / hz / attempts:6.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
