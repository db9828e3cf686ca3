"""MODEL.md reference set-up 2: a cell on a rectangular adhesion pattern.

Runs E_N/E_C = 1, 2, 10 with the nucleus centred and shifted along x by
1.5 R_N, and draws

* ``adhesion-pattern_stress-maps.png``: tr Σ/(σ0 d) with the ρ = ½ (solid)
  and ψ = ½ (dashed) contours, one panel per case, on one colour scale;
* ``adhesion-pattern_centerline.png``: tr Σ/(σ0 d) along y = 0;
* ``adhesion_pattern_summary.json``: the invagination depth of each edge,
  steps, wall time and convergence of every run.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/adhesion_pattern.py [--grid 1024] [--out results]
        [--reuse]

``--grid`` is the number of points along x (y has half as many); MODEL.md
uses 1024, the default here is 512 (Δx = 0.098 µm, the resolution of the
512² disk), a quarter of the cost.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

import spectralcell as sc
from _reuse import run_or_reuse
from spectralcell.plot import _pyplot, field_map

logger = logging.getLogger("adhesion_pattern")

RATIOS = (1.0, 2.0, 10.0)
NUCLEUS_RADIUS = 5.0
SHIFTS = (0.0, 1.5 * NUCLEUS_RADIUS)
EDGES = ("top", "bottom", "left", "right")


def case_name(ratio, shift):
    return f"E{ratio:g}-shift{shift:g}"


def run_case(ratio, shift, args):
    path = args.out / f"adhesion-pattern_{case_name(ratio, shift)}.nc"
    parameters = {"stiffness_ratio": ratio, "nucleus_shift": shift, "grid": args.grid}
    ds, wall = run_or_reuse(path, sc.setups.adhesion_pattern, parameters, path.stem, args)
    if wall is not None:
        logger.info("%s: %d steps, %.0f s, depths %s", path.stem, int(ds.steps), wall,
                    {e: round(float(ds[f"invagination_depth_{e}"]), 3) for e in EDGES})
    return ds


def figures(results, out: Path):
    plt = _pyplot()
    sigma = results[(RATIOS[0], SHIFTS[0])].attrs
    scale = json.loads(sigma["parameters"])["setup"]["active_stress"]  # d = 1 µm
    fig, axes = plt.subplots(len(SHIFTS), len(RATIOS),
                             figsize=(5.2 * len(RATIOS), 3.4 * len(SHIFTS)),
                             constrained_layout=True, squeeze=False)
    values = np.concatenate([ds.stress_trace.values.ravel() / scale for ds in results.values()])
    limit = float(np.max(np.abs(np.percentile(values, [0.1, 99.9]))))
    for row, shift in enumerate(SHIFTS):
        for col, ratio in enumerate(RATIOS):
            ds = results[(ratio, shift)]
            ax = field_map(ds, ax=axes[row, col], scale=scale, scale_label="tr Σ/(σ0 d)",
                           limits=(-limit, limit))
            ax.set_title(f"$E_N/E_C$ = {ratio:g}, nucleus shift {shift:g} µm", fontsize=10)
    fig.suptitle("Set-up 2: tr Σ/(σ0 d) on the rectangular adhesion pattern (one colour "
                 "scale, clipped at the spots)")
    maps = out / "adhesion-pattern_stress-maps.png"
    fig.savefig(maps, dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(SHIFTS), figsize=(6 * len(SHIFTS), 3.8),
                             constrained_layout=True, squeeze=False)
    for col, shift in enumerate(SHIFTS):
        ax = axes[0, col]
        for ratio in RATIOS:
            ds = results[(ratio, shift)]
            ax.plot(ds.x, ds.stress_trace_centerline / scale, label=f"$E_N/E_C$ = {ratio:g}")
        ax.axvspan(shift - NUCLEUS_RADIUS, shift + NUCLEUS_RADIUS, color="0.9", zorder=0,
                   label="initial nucleus")
        ax.set_xlabel("x [µm]")
        ax.set_ylabel("tr Σ/(σ0 d) along y = 0")
        ax.set_title(f"nucleus shift {shift:g} µm")
        ax.legend(fontsize=8)
    line = out / "adhesion-pattern_centerline.png"
    fig.savefig(line, dpi=110)
    plt.close(fig)
    return maps, line


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=512)
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--reuse", action="store_true")
    parser.add_argument("--progress", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results = {(ratio, shift): run_case(ratio, shift, args)
               for shift in SHIFTS for ratio in RATIOS}
    summary = {"grid": args.grid, "runs": [
        {"case": case_name(ratio, shift), "stiffness_ratio": ratio, "nucleus_shift_um": shift,
         **{f"depth_{e}_um": float(ds[f"invagination_depth_{e}"]) for e in EDGES},
         "steps": int(ds.steps), "wall_time_s": float(ds.wall_time),
         "converged": int(ds.converged),
         "stress_trace_centre": float(ds.stress_trace_centerline.interp(x=0.0))}
        for (ratio, shift), ds in results.items()]}
    summary["total_wall_s"] = time.perf_counter() - start
    (args.out / "adhesion_pattern_summary.json").write_text(json.dumps(summary, indent=1))
    for path in figures(results, args.out):
        logger.info("figure %s", path)


if __name__ == "__main__":
    main()
