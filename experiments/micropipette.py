"""MODEL.md reference set-up 7: micropipette aspiration.

Five cases, each a sweep over E_N/E_C (``spectralcell.sweep`` on a local
dask cluster of ``--workers`` processes; a rerun skips finished points):

=========  ==============  =========  ========
case       ΔP/E_C          V_N/V_C    R_p/R_N
=========  ==============  =========  ========
``base``   0.5             0.125      2/3
``dP0.75`` 0.75            0.125      2/3
``dP1``    1               0.125      2/3
``V0.3``   0.5             0.3        2/3
``Rp1``    0.5             0.125      1
=========  ==============  =========  ========

Outputs in ``--out``:

* ``micropipette_snapshots.png``: the cell against the pipette for
  E_N/E_C = 1, 2, 10 (case ``base``), with the ρ = ½ contours before the
  suction, during it and at equilibrium;
* ``micropipette_modulus.png``: E_eff/E_C against E_N/E_C for the five
  cases, with Theret's ζ = 2.1 (open) and with the wall factor calibrated
  on each case's homogeneous cell (filled; E_eff(1) = E_C by construction);
* ``micropipette_summary.json``: ΔL_p, E_eff (ζ = 2.1 and calibrated), the
  calibrated ζ of each case, steps and wall times.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/micropipette.py [--grid 128] [--ratios 1 2 5 10]
        [--cases base dP0.75 dP1 V0.3 Rp1] [--workers 2] [--out results/micropipette]
        [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import logging
import time

import spectralcell as sc
from _reuse import add_common_arguments, finish_arguments, sweep_point
from spectralcell.plot import _pyplot
from spectralcell.setups.pipette_figures import pipette_map

logger = logging.getLogger("micropipette")

CASES = {
    "base": {},
    "dP0.75": {"pressure_ratio": 0.75},
    "dP1": {"pressure_ratio": 1.0},
    "V0.3": {"nucleus_volume_fraction": 0.3},
    "Rp1": {"pipette_radius_ratio": 1.0},
}


def run_case(case, args):
    directory = args.out / case
    start = time.perf_counter()
    ds = sc.sweep("micropipette", {"stiffness_ratio": args.ratios},
                  fixed={"grid": args.grid, **CASES[case], **args.set}, out=directory,
                  workers=args.workers, progress=args.progress)
    wall = time.perf_counter() - start
    ds.attrs["sweep_directory"] = str(directory)
    logger.info("%s: %.0f s, ΔL_p = %s µm", case, wall,
                ", ".join(f"{v:.4g}" for v in ds.aspiration_length_increase.values))
    return ds, wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=128)
    parser.add_argument("--ratios", type=float, nargs="+", default=[1.0, 2.0, 5.0, 10.0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--snapshot-ratios", type=float, nargs="+", default=[1.0, 2.0, 10.0])
    parser.add_argument("--workers", type=int, default=2)
    add_common_arguments(parser, "results/micropipette")
    args = finish_arguments(parser.parse_args(argv))
    if 1.0 not in args.ratios:
        parser.error("--ratios must include 1: the homogeneous cell calibrates ζ")
    results, timing = {}, {}
    for case in args.cases:
        results[case], timing[case] = run_case(case, args)
    plt = _pyplot()

    if "base" in results:
        ratios = [r for r in args.snapshot_ratios if r in args.ratios]
        fig, axes = plt.subplots(1, len(ratios), figsize=(4.4 * len(ratios), 6.2),
                                 squeeze=False, constrained_layout=True)
        for ax, ratio in zip(axes[0], ratios):
            ds = sweep_point(results["base"], stiffness_ratio=ratio)
            pipette_map(ds, ax=ax, colorbar=False)
            ax.set_title(f"$E_N/E_C$ = {ratio:g}: ΔL_p = "
                         f"{float(ds.aspiration_length_increase):.3g} µm", fontsize=9)
        fig.savefig(args.out / "micropipette_snapshots.png", dpi=130)
        plt.close(fig)

    summary = {"grid": args.grid, "set": args.set, "timing_s": timing, "cases": {}}
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    for case, ds in results.items():
        e_c = args.set.get("cytoplasm_modulus", 1.0)
        increase = ds.aspiration_length_increase
        zeta = float(ds.calibrated_wall_factor.sel(stiffness_ratio=1.0))
        # Theret with the calibrated ζ: E_eff ∝ ζ/ΔL_p, = E_C at E_N = E_C
        calibrated = e_c * float(increase.sel(stiffness_ratio=1.0)) / increase
        theret = ds.effective_modulus
        line, = ax.plot(ds.stiffness_ratio, calibrated / e_c, "o-", label=f"{case} (ζ_cal = "
                                                                            f"{zeta:.3g})")
        ax.plot(ds.stiffness_ratio, theret / e_c, "o--", mfc="none", color=line.get_color())
        summary["cases"][case] = {
            "parameters": CASES[case], "calibrated_wall_factor": zeta,
            "stiffness_ratio": [float(r) for r in ds.stiffness_ratio.values],
            "aspiration_length_increase_um": [float(v) for v in increase.values],
            "effective_modulus_zeta_2.1_kPa": [float(v) for v in theret.values],
            "effective_modulus_calibrated_kPa": [float(v) for v in calibrated.values],
            "steps": [int(v) for v in ds.steps.values],
            "wall_time_s": [float(v) for v in ds.wall_time.values],
        }
    ax.set_xscale("log")
    ax.set_xlabel("$E_N/E_C$")
    ax.set_ylabel("$E_{eff}/E_C$ (Theret)")
    ax.set_title("filled: ζ calibrated on E_N = E_C; open: ζ = 2.1", fontsize=9)
    ax.legend(fontsize=8)
    fig.savefig(args.out / "micropipette_modulus.png", dpi=130)
    plt.close(fig)
    (args.out / "micropipette_summary.json").write_text(json.dumps(summary, indent=2))
    logger.info("wrote %s", args.out)


if __name__ == "__main__":
    main()
