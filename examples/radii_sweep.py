"""Which cam radii at B2 and B3 minimise the peak motor current, every requirement holding?

Sweeps B2's and B3's cam radii on a 9 x 11 grid (``radii_sweep.toml``) over the forward
throw (``forward-throw.toml``), finds the passing point with the lowest peak current,
runs that design again through the public API to confirm it, and compares it with the
paper's cams (repoint-paper-cams: 56.2 and 47.2 mm on both axes).  Those radii are the
paper's lifts; the rail's lateral bending shape (a cantilever's, x^2 (3L - x)) asks for
about 57.6 and 48.6 mm, so cams nearer those fight the rail less and the motors draw
less current (the bundled repoint design fits its cams' lateral semi-axes to that shape:
[cam] fit = "lateral").

    python examples/radii_sweep.py [OUT]     (default OUT: out/radii_sweep; writes the
                                              map to docs/radii_map.png as well)
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(out: str | Path = "out/radii_sweep", plot: bool = True, workers: int | None = 0,
         figure_path: str | Path | None = None) -> tuple[float, float]:
    """Run the sweep (``workers=0``: here; None: a local Dask cluster); return the
    lowest passing peak current [A] and the bundled design's [A]."""
    from switchtwin.casestudy import report_scenario
    from switchtwin.design import load_design, parse_design
    from switchtwin.scenarios import load_scenario, run_scenario
    from switchtwin.sweep import load_sweep, run_sweep, sweep_table
    from switchtwin.sweep.figures import best_passing, requirement_map

    spec = load_sweep(HERE / "radii_sweep.toml")
    outcome = run_sweep(spec, out, workers=workers, progress=False)
    table = sweep_table(outcome)
    best = best_passing(table, "peak_current_A")
    x, y = (v.name for v in spec.values)
    radii = (float(best[x]), float(best[y]))

    scenario = load_scenario(HERE / "forward-throw.toml")
    point = spec.point(0, {x: radii[0], y: radii[1]})
    confirmed = report_scenario(run_scenario(parse_design(point.design, "best"), scenario,
                                             profiles=False))
    assert confirmed.passed
    best_peak = max(confirmed.metrics.peak_current.values())
    bundled = report_scenario(run_scenario(load_design("repoint-paper-cams"), scenario,
                                           profiles=False))
    bundled_peak = max(bundled.metrics.peak_current.values())
    print(f"{len(table)} designs, {int(table['passed'].sum())} pass every requirement")
    print(f"lowest peak current passing: {best_peak:.2f} A at B2 {radii[0]:.1f} mm, "
          f"B3 {radii[1]:.1f} mm (bundled 56.2 / 47.2 mm: {bundled_peak:.2f} A, "
          f"{'passes' if bundled.passed else 'fails'})")
    if plot:
        import matplotlib.pyplot as plt

        figure = requirement_map(table, x, y, "peak_current_A", best=radii,
                                 reference=(56.2, 47.2))
        for path in filter(None, (Path(out) / "radii_map.png", figure_path)):
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            figure.savefig(path, dpi=110)
            print(f"map written: {path}")
        plt.close(figure)
    return best_peak, bundled_peak


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/radii_sweep", workers=None,
         figure_path=HERE.parent / "docs" / "radii_map.png")
