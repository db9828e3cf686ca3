"""Time to equilibrium of the micropipette aspiration (set-up 7). One line
of JSON.

    python benchmarks/micropipette.py [--grid 256] [--interface-width 0.5]
        [--stiffness-ratio 1] [--pressure-ratio 0.5] [--discretisation D]
        [--tight]

Runs ``spectralcell.setups.micropipette`` (relax against the walls, then
aspirate to equilibrium) and reports its wall time, its cost in
FFT-equivalents (wall time ÷ one real FFT of the same grid, timed in the
same process before and after the run: ``_timing.FFTUnit``), the steps, CG
iterations per step, inner-solve stagnations, whether each stage ended at
equilibrium, and ΔL_p. ``--tight`` runs a second, tight reference after it
(equilibrium tolerance 10⁻⁵, inner solves to 10⁻⁶, local time error 3·10⁻⁶,
40 s per stage) and reports its ΔL_p and the relative difference: the
issue-18 check "L_p within 1 % of a tight reference run".
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import spectralcell as sc  # noqa: E402
from _timing import FFTUnit  # noqa: E402

TIGHT = dict(equilibrium_tolerance=1e-5, cg_tolerance=1e-6, error_tolerance=3e-6,
             relax_duration=40.0, aspirate_duration=40.0)


def measure(settings):
    """The run's costs and readings (a dict)."""
    run = sc.setups.micropipette(**settings)
    unit = FFTUnit(run.model)
    unit.sample()
    start = time.perf_counter()
    ds = run.execute(progress=False)
    wall = time.perf_counter() - start
    unit.sample()
    steps = int(ds.steps)
    return {
        "discretisation": ds.attrs["discretisation"],
        "wall_s": round(wall, 2), "fft_ms": round(1e3 * unit.seconds, 4),
        "fft_equivalents": round(wall / unit.seconds),
        "steps": steps, "rejected_steps": int(ds.rejected_steps.values.sum()),
        "cg_iterations_per_step": round(float(np.nanmean(ds.cg_iterations.values)), 2),
        "ffts_counted": int(ds.fft_count),
        "inner_solve_stagnations": int(ds.inner_solve_stagnations),
        "relax_converged": int(ds.relax_converged), "aspiration_converged":
            int(ds.aspiration_converged), "final_residual": float(ds.final_residual),
        "aspiration_length_increase_um": float(ds.aspiration_length_increase),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--interface-width", type=float, default=0.5)
    parser.add_argument("--stiffness-ratio", type=float, default=1.0)
    parser.add_argument("--pressure-ratio", type=float, default=0.5)
    parser.add_argument("--discretisation", default=None,
                        help="Numerics.discretisation (default: the set-up's)")
    parser.add_argument("--tight", action="store_true",
                        help="also run the tight reference and compare ΔL_p")
    args = parser.parse_args(argv)
    settings = dict(grid=args.grid, interface_width=args.interface_width,
                    stiffness_ratio=args.stiffness_ratio, pressure_ratio=args.pressure_ratio)
    if args.discretisation is not None:
        settings["discretisation"] = args.discretisation
    result = {"benchmark": "micropipette", **settings, "run": measure(settings)}
    if args.tight:
        result["tight"] = measure({**settings, **TIGHT})
        result["tight_settings"] = TIGHT
        result["aspiration_length_relative_difference"] = (
            result["run"]["aspiration_length_increase_um"]
            / result["tight"]["aspiration_length_increase_um"] - 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
