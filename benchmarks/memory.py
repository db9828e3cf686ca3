"""Peak memory of a long streamed run: one line of JSON.

    python benchmarks/memory.py --grid 256 --steps 100000 [--out run.nc]

Runs the adhered disk (semi-implicit, fixed dt, no stop at equilibrium) for
``--steps`` steps with its results streamed to a netCDF file (records
appended every 10 s of wall time, a checkpoint every 60 s), and prints the
peak resident set size (``ru_maxrss``) of the process. The issue's check:
a 10⁵-step run stays within 20 % of a 10³-step run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import spectralcell as sc  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--out", help="result file (default: a temporary one)")
    args = parser.parse_args(argv)
    directory = tempfile.mkdtemp()
    out = args.out or os.path.join(directory, "memory.nc")
    run = sc.setups.adhered_disk(grid=args.grid, scheme="semi-implicit", dt=args.dt,
                                 adaptive=0, stop_at_equilibrium=0,
                                 t_end=args.steps * args.dt)
    start = time.perf_counter()
    ds = run.execute(progress=False, out=out, overwrite=True)
    wall = time.perf_counter() - start
    print(json.dumps({"benchmark": "memory", "grid": args.grid, "steps": int(ds.steps),
                      "records": ds.sizes["time"], "peak_rss_mib":
                          resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "wall_s": wall, "file_mib": os.path.getsize(out) / 2 ** 20}))


if __name__ == "__main__":
    main()
