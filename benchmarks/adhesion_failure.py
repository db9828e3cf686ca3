"""Steps and time for the adhesion-failure relaxation: fixed dt against
error-controlled adaptive steps. One line of JSON.

    python benchmarks/adhesion_failure.py [--geometry small|reference] [--grid N]
        [--tolerance 3e-3] [--dt-max 0.05] [--max-phase-change 0.05]

Both runs contract to equilibrium, remove the right-most spot and relax to
the new equilibrium (set-up 3, ``spectralcell.setups.adhesion_failure``). ``reference``: fixed dt = 10⁻³ s
(``adaptive=0``). ``adaptive``: steps up to ``--dt-max`` controlled by the
phase-change bound (``--max-phase-change``) and the local time-error
estimate (``error_tolerance``).
Reported per run: steps and wall time of the relaxation stage, the whole
run, the fitted τ_R and plateau, and their ratios. ``small`` is the
geometry of the tests (edge 8 µm, 64², w = 1 µm); ``reference`` the set-up's
default (edge 17.5 µm, w = 0.5 µm).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import spectralcell as sc  # noqa: E402

SMALL = dict(grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0,
             interface_width=1.0)


def measure(settings):
    start = time.perf_counter()
    ds = sc.setups.adhesion_failure(**settings).execute(progress=False)
    wall = time.perf_counter() - start
    relaxing = ds.stage.values == 1
    return {"steps": int(ds.steps), "relaxation_steps": int(relaxing.sum()),
            "rejected_steps": int(ds.rejected_steps.values.sum()), "wall_s": wall,
            "relaxation_time": float(ds.relaxation_time), "plateau": float(ds.plateau),
            "fit_r_squared": float(ds.fit_r_squared),
            "relaxation_duration": float(ds.time[-1] - ds.removal_time)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--geometry", choices=("small", "reference"), default="small")
    parser.add_argument("--grid", type=int)
    parser.add_argument("--tolerance", type=float, default=3e-3)
    parser.add_argument("--dt-max", type=float, default=0.05)
    parser.add_argument("--max-phase-change", type=float, default=0.05)
    args = parser.parse_args(argv)
    base = dict(SMALL) if args.geometry == "small" else {"grid": 256}
    if args.grid:
        base["grid"] = args.grid
    reference = measure({**base, "dt": 1e-3, "adaptive": 0})
    adaptive = measure({**base, "dt": args.dt_max, "error_tolerance": args.tolerance,
                        "max_phase_change": args.max_phase_change})
    print(json.dumps({
        "benchmark": "adhesion_failure", "geometry": args.geometry, "grid": base["grid"],
        "error_tolerance": args.tolerance, "dt_max": args.dt_max,
        "max_phase_change": args.max_phase_change,
        "reference": reference, "adaptive": adaptive,
        "relaxation_step_ratio": reference["relaxation_steps"] / adaptive["relaxation_steps"],
        "total_step_ratio": reference["steps"] / adaptive["steps"],
        "relaxation_time_relative_difference":
            adaptive["relaxation_time"] / reference["relaxation_time"] - 1,
        "plateau_relative_difference": adaptive["plateau"] / reference["plateau"] - 1,
    }))


if __name__ == "__main__":
    main()
