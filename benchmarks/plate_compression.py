"""Time to solution of a quasi-static force–compression curve (set-up 4).

Runs the same plate compression twice: with the set-up's adaptive steps
(dt ≤ ``--dt``, local error control, its loose inner solve) and with the
fixed reference step of the model's confinement set-ups, dt = 10⁻⁴ s (inner
solve to the library's default 3·10⁻²). Prints JSON with the steps,
the wall time, the FFT count and the largest relative difference of the
plate forces at the end of the steps. The wall times are from one process,
one after the other: compare their ratio, not the seconds (shared machine).

    PYTHONPATH=. python benchmarks/plate_compression.py [--grid 64] [--small]
        [--geometry axisymmetric] [--stiffness-ratio 10]

``--small`` (the default) uses the 24 µm domain of the tests (R_C = 6 µm,
w = 0.8 µm); without it the set-up's default cell at the given grid.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import spectralcell as sc

SMALL = dict(domain_size=24.0, cell_radius=6.0, interface_width=0.8, plate_clearance=0.5)


def run(parameters):
    start = time.perf_counter()
    ds = sc.setups.plate_compression(**parameters).execute(progress=False)
    return ds, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=64)
    parser.add_argument("--geometry", default="axisymmetric")
    parser.add_argument("--stiffness-ratio", type=float, default=10.0)
    parser.add_argument("--dt", type=float, default=0.01, help="largest adaptive step, s")
    parser.add_argument("--reference-dt", type=float, default=1e-4)
    parser.add_argument("--full", action="store_true", help="the set-up's default cell, not the small one")
    args = parser.parse_args(argv)
    base = dict(grid=args.grid, geometry=args.geometry, stiffness_ratio=args.stiffness_ratio,
                **({} if args.full else SMALL))
    adaptive, adaptive_wall = run(dict(base, dt=args.dt))
    # the reference: fixed steps, no error control, and the library's default
    # inner-solve tolerance (3·10⁻²; the set-up's 0.3 is for long steps)
    reference, reference_wall = run(dict(base, dt=args.reference_dt, adaptive=0,
                                         error_tolerance=0.0, cg_tolerance=3e-2))
    difference = np.abs(adaptive.plate_force.values / reference.plate_force.values - 1)
    print(json.dumps({
        "benchmark": "plate_compression", "grid": args.grid, "geometry": args.geometry,
        "stiffness_ratio": args.stiffness_ratio, "small": not args.full,
        "compression": [round(float(c), 5) for c in reference.compression.values],
        "adaptive": {"dt_max": args.dt, "steps": int(adaptive.steps),
                     "wall_s": round(adaptive_wall, 2), "ffts": int(adaptive.fft_count),
                     "plate_force_nN": [round(float(f), 5) for f in adaptive.plate_force]},
        "reference": {"dt": args.reference_dt, "steps": int(reference.steps),
                      "wall_s": round(reference_wall, 2), "ffts": int(reference.fft_count),
                      "plate_force_nN": [round(float(f), 5) for f in reference.plate_force]},
        "step_ratio": round(int(reference.steps) / int(adaptive.steps), 2),
        "wall_ratio": round(reference_wall / adaptive_wall, 2),
        "max_force_difference": float(difference.max()),
    }, indent=2))


if __name__ == "__main__":
    main()
