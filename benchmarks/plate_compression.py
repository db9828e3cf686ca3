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
        [--discretisation fourier|rotated|auto] [--interface-width W]
        [--max-compression C] [--curve-only]

``--small`` (the default) uses the 24 µm domain of the tests (R_C = 6 µm,
w = 0.8 µm); without it (``--full``) the set-up's default cell at the given
grid. ``--curve-only`` runs the adaptive curve alone (no fixed-step
reference) and reports its wall time, steps, FFTs, inner-solve
stagnations, compressions and forces: the measurement of the rotated
discretisation against the spectral one (run it once with each
``--discretisation``).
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
    parser.add_argument("--discretisation", default=None,
                        help="Numerics.discretisation (the set-up's default if not given)")
    parser.add_argument("--interface-width", type=float, default=None, help="w, µm")
    parser.add_argument("--max-compression", type=float, default=None)
    parser.add_argument("--curve-only", action="store_true",
                        help="the adaptive curve alone, no fixed-step reference")
    args = parser.parse_args(argv)
    base = dict(grid=args.grid, geometry=args.geometry, stiffness_ratio=args.stiffness_ratio,
                **({} if args.full else SMALL))
    for name in ("discretisation", "interface_width", "max_compression"):
        if getattr(args, name) is not None:
            base[name] = getattr(args, name)
    adaptive, adaptive_wall = run(dict(base, dt=args.dt))
    if args.curve_only:
        print(json.dumps(_curve_summary(args, base, adaptive, adaptive_wall), indent=2))
        return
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


def _curve_summary(args, base, ds, wall):
    """The JSON of ``--curve-only``."""
    return {
        "benchmark": "plate_compression_curve", "grid": args.grid,
        "geometry": args.geometry, "small": not args.full,
        "parameters": {key: value for key, value in base.items() if key != "grid"},
        "discretisation": str(ds.attrs.get("discretisation", args.discretisation)),
        "wall_s": round(wall, 1), "steps": int(ds.steps), "ffts": int(ds.fft_count),
        "inner_solve_stagnations": int(ds.inner_solve_stagnations),
        "step_converged": [int(c) for c in ds.step_converged.values],
        "compression": [round(float(c), 5) for c in ds.compression.values],
        "plate_force_nN": [round(float(f), 5) for f in ds.plate_force.values],
    }


if __name__ == "__main__":
    main()
