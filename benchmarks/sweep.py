"""Wall time of a 4-point sweep: in sequence in this process against a
dask.distributed LocalCluster of 2 worker processes. One line of JSON.

    python benchmarks/sweep.py [--points relaxation|disk-similar|disk-mixed]
                               [--grid N] [--workers 2] [--out DIR]

``relaxation`` (default): set-up 3, the adhesion-failure
relaxation at its default grid (256²) for ξ = 0.002, 0.004, 0.008, 0.016
nN·s/µm³ — the sweep of the reference set-up, whose points cost about the
same (the friction only rescales time). ``disk-similar``: the adhered disk
(set-up 1) at R_N/R_C = 0.5, 0.7 and E_N/E_C = 1, 2, to equilibrium (``--grid``,
default 512). ``disk-mixed``: the same with E_N/E_C = 1, 10, where the stiff
nucleus takes twice as long, so that four points on two workers cannot be
balanced. Both sweeps start
from an empty directory; the parallel time includes starting the cluster
(its worker processes import spectralcell and load the numba kernels) and
combining the datasets. Reported: each wall time, their ratio
(``parallel_over_sequential``; the issue's goal is at most 0.6 on 2 cores),
each point's wall time in sequence and in the workers (from the sweep's
manifest), the bound no schedule can beat (the longer of the longest point
and the points' total over the workers, over the sequential time), and
whether the two combined datasets agree.

Two processes at once are slower than one on this machine even without
dask: two plain processes running the disk at 512² take 35.2 s each
against 29.6 s alone (memory bandwidth); at 256² the difference is 4 %.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

import spectralcell as sc  # noqa: E402

POINTS = {
    "relaxation": ("adhesion-failure", {"friction": [0.002, 0.004, 0.008, 0.016]}),
    "disk-similar": ("adhered-disk", {"stiffness_ratio": [1.0, 2.0],
                                      "nucleus_radius_ratio": [0.5, 0.7]}),
    "disk-mixed": ("adhered-disk", {"stiffness_ratio": [1.0, 10.0],
                                    "nucleus_radius_ratio": [0.5, 0.7]}),
}


def timed(setup, swept, out, **kwargs):
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    ds = sc.sweep(setup, swept, out=out, progress=False, **kwargs)
    return ds, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", choices=sorted(POINTS), default="relaxation")
    parser.add_argument("--grid", type=int, help="default: 256 (relaxation), 512 (disk)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="scratch directory (default: a temporary one)")
    args = parser.parse_args(argv)
    scratch = Path(args.out or tempfile.mkdtemp(prefix="sweep-benchmark-"))
    setup, swept = POINTS[args.points]
    fixed = {"grid": args.grid or (256 if setup == "adhesion-failure" else 512)}
    # warm the numba cache once, so that neither timing pays for compiling
    short = ({"contraction_duration": 0.02, "relaxation_duration": 0.02}
             if setup == "adhesion-failure" else {"t_end": 0.02})
    sc.setups.get(setup)(grid=fixed["grid"], **short).execute(progress=False)
    sequential, sequential_wall = timed(setup, swept, scratch / "sequential", fixed=fixed,
                                        client="sequential")
    parallel, parallel_wall = timed(setup, swept, scratch / "parallel", fixed=fixed,
                                    workers=args.workers)
    in_workers = [entry["wall"] for entry in sc.sweeps.read_manifest(scratch / "parallel")
                  ["points"]]
    in_sequence = [float(w) for w in sequential.wall_time.values.ravel()]
    # no schedule of these points on the workers can beat the longer of the
    # longest point and half of them all
    bound = max(max(in_sequence), sum(in_sequence) / args.workers)
    same = all(np.array_equal(sequential[v].values, parallel[v].values, equal_nan=True)
               for v in sequential.data_vars
               if v not in ("wall_time", "point_file") and sequential[v].dtype.kind == "f")
    print(json.dumps({
        "benchmark": "sweep", "setup": setup, "grid": fixed["grid"],
        "points": args.points, "swept": swept, "workers": args.workers,
        "cores": os.cpu_count(),
        "sequential_wall_s": round(sequential_wall, 2),
        "parallel_wall_s": round(parallel_wall, 2),
        "parallel_over_sequential": round(parallel_wall / sequential_wall, 3),
        "point_wall_s_in_sequence": [round(w, 2) for w in in_sequence],
        "point_wall_s_in_workers": [round(w, 2) for w in in_workers],
        "best_possible_over_sequential": round(bound / sequential_wall, 3),
        "same_results": bool(same)}))
    if args.out is None:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
