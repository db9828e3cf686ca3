"""Wall time of a 4-point sweep: in sequence in this process against a
dask.distributed LocalCluster of 2 worker processes. One line of JSON.

    python benchmarks/sweep.py [--grid 256] [--workers 2] [--out DIR]

The points are the adhered disk (MODEL.md set-up 1) at E_N/E_C = 1, 10 and
R_N/R_C = 0.5, 0.7, each run to mechanical equilibrium. Both sweeps start
from an empty directory; the parallel time includes starting the cluster
(its worker processes import spectralcell and load the numba kernels) and
combining the datasets. Reported: each wall time, their ratio
(``parallel_over_sequential``; the issue's goal is at most 0.6 on 2 cores),
the slowest point, and whether the two combined datasets agree.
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

SWEPT = {"stiffness_ratio": [1.0, 10.0], "nucleus_radius_ratio": [0.5, 0.7]}


def timed(out, **kwargs):
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    ds = sc.sweep("adhered-disk", SWEPT, out=out, progress=False, **kwargs)
    return ds, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="scratch directory (default: a temporary one)")
    args = parser.parse_args(argv)
    scratch = Path(args.out or tempfile.mkdtemp(prefix="sweep-benchmark-"))
    fixed = {"grid": args.grid}
    # warm the numba cache once, so that neither timing pays for compiling
    sc.setups.adhered_disk(grid=256, t_end=0.05).execute(progress=False)
    sequential, sequential_wall = timed(scratch / "sequential", fixed=fixed,
                                        client="sequential")
    parallel, parallel_wall = timed(scratch / "parallel", fixed=fixed, workers=args.workers)
    same = all(np.array_equal(sequential[v].values, parallel[v].values, equal_nan=True)
               for v in sequential.data_vars
               if v not in ("wall_time", "point_file") and sequential[v].dtype.kind == "f")
    print(json.dumps({
        "benchmark": "sweep", "setup": "adhered-disk", "grid": args.grid,
        "points": int(np.prod([len(v) for v in SWEPT.values()])), "workers": args.workers,
        "cores": os.cpu_count(),
        "sequential_wall_s": round(sequential_wall, 2),
        "parallel_wall_s": round(parallel_wall, 2),
        "parallel_over_sequential": round(parallel_wall / sequential_wall, 3),
        "slowest_point_wall_s": round(float(sequential.wall_time.max()), 2),
        "point_wall_s": [round(float(w), 2) for w in sequential.wall_time.values.ravel()],
        "same_results": bool(same)}))
    if args.out is None:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
