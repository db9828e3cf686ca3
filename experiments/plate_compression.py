"""MODEL.md reference set-up 4: compression between two parallel plates.

Runs the sphere (axial symmetry) and the cylinder (plane strain) for several
nucleus stiffnesses E_N/E_C and nucleus sizes V_N/V_C, each streamed to a
netCDF file, and draws

* ``plate-compression_curves.png``: plate force against δ/(2R_C) for every
  run, with the contact-law fits (Hertz for the sphere, the plane-strain
  cylinder law for the cylinder);
* ``plate-compression_modulus.png``: E_eff/E_C against E_N/E_C for both
  geometries and nucleus sizes;
* ``plate-compression_stress-maps.png``: tr Σ at the last step (δ/(2R_C) =
  0.1, 90 % of the initial diameter), plane strain against axial symmetry,
  for the E_N/E_C of ``--map-ratios``;
* ``plate_compression_summary.json``: E_eff with its error, R², the log-log
  slope (sphere), steps and wall time of every run.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/plate_compression.py [--grid 512] [--out results/plates]
        [--ratios 1 2 10] [--fractions 0.125 0.3] [--geometries axisymmetric plane-strain]
        [--reuse] [--progress] [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

import spectralcell as sc
from _reuse import add_common_arguments, finish_arguments, run_or_reuse
from spectralcell import fits
from spectralcell.plot import _pyplot, field_map

logger = logging.getLogger("plate_compression")


def case_name(geometry, ratio, fraction):
    return f"{geometry}-E{ratio:g}-V{fraction:g}"


def run_case(geometry, ratio, fraction, args):
    name = case_name(geometry, ratio, fraction)
    path = args.out / f"plate-compression_{name}.nc"
    parameters = {"geometry": geometry, "stiffness_ratio": ratio,
                  "nucleus_volume_fraction": fraction, "grid": args.grid, **args.set}
    ds, wall = run_or_reuse(path, sc.setups.plate_compression, parameters, name, args)
    if wall is not None:
        logger.info("%s: %d steps, %.0f s, E_eff = %.4g ± %.2g kPa", name, int(ds.steps),
                    wall, float(ds.get("effective_modulus", np.nan)),
                    float(ds.get("effective_modulus_error", np.nan)))
    return ds


def _fit_curve(ds, geometry, radius, nu):
    """The fitted law on a fine δ grid (None if the fit failed)."""
    if "effective_modulus" not in ds:
        return None
    compression = np.linspace(max(float(ds.compression.min()), 1e-3),
                              float(ds.compression.max()), 100)
    delta = 2 * radius * compression
    if geometry == "axisymmetric":
        reduced = float(ds.effective_modulus) / (1 - nu ** 2)
        return compression, fits.hertz_force(delta, radius, reduced)
    # invert δ(F/L) of the cylinder law on a fine F/L grid
    prefactor = 4 * (1 - nu ** 2) / (np.pi * float(ds.effective_modulus))
    per_length = np.linspace(1e-4, float(ds.plate_force_per_length.max()) * 1.05, 400)
    law = fits.cylinder_compression(per_length, prefactor, float(ds.contact_law_scale))
    keep = np.concatenate([[True], np.diff(law) > 0])
    return law[keep] / (2 * radius), per_length[keep] * float(ds.cylinder_length)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--ratios", type=float, nargs="+", default=[1.0, 2.0, 10.0])
    parser.add_argument("--fractions", type=float, nargs="+", default=[0.125])
    parser.add_argument("--geometries", nargs="+", default=["axisymmetric", "plane-strain"])
    parser.add_argument("--map-ratios", type=float, nargs="+", default=[2.0, 10.0])
    parser.add_argument("--reuse", action="store_true", help="reuse results of equal parameters")
    add_common_arguments(parser, "results/plates")
    args = finish_arguments(parser.parse_args(argv))
    results = {}
    for geometry in args.geometries:
        for fraction in args.fractions:
            for ratio in args.ratios:
                results[(geometry, ratio, fraction)] = run_case(geometry, ratio, fraction, args)
    plt = _pyplot()
    radius = args.set.get("cell_radius", 12.5)
    nu = args.set.get("poisson_ratio", 0.48)

    fig, axes = plt.subplots(1, len(args.geometries), figsize=(6 * len(args.geometries), 4.5),
                             squeeze=False)
    for ax, geometry in zip(axes[0], args.geometries):
        for (g, ratio, fraction), ds in results.items():
            if g != geometry:
                continue
            line, = ax.plot(ds.compression, ds.plate_force, "o",
                            label=f"$E_N/E_C$ = {ratio:g}, $V_N/V_C$ = {fraction:g}")
            curve = _fit_curve(ds, geometry, radius, nu)
            if curve is not None:
                ax.plot(*curve, "-", color=line.get_color(), lw=1)
        ax.set_xlabel("compression δ/(2$R_C$)")
        ax.set_ylabel("plate force [nN]" + ("" if geometry == "axisymmetric"
                                            else " ((F/L)·L, L = 4/3 $R_C$)"))
        ax.set_title({"axisymmetric": "sphere (axial symmetry), Hertz fits",
                      "plane-strain": "cylinder (plane strain), cylinder-law fits"}[geometry])
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "plate-compression_curves.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for geometry, marker in zip(args.geometries, ("o", "s")):
        for fraction in args.fractions:
            ratios = [r for r in args.ratios if "effective_modulus" in
                      results[(geometry, r, fraction)]]
            values = [float(results[(geometry, r, fraction)].effective_modulus) for r in ratios]
            errors = [float(results[(geometry, r, fraction)].effective_modulus_error)
                      for r in ratios]
            ax.errorbar(ratios, values, yerr=errors, marker=marker, capsize=3,
                        label=f"{geometry}, $V_N/V_C$ = {fraction:g}")
    ax.set_xscale("log")
    ax.set_xlabel("$E_N/E_C$")
    ax.set_ylabel("$E_{eff}/E_C$")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "plate-compression_modulus.png", dpi=130)
    plt.close(fig)

    maps = [(g, r) for g in args.geometries for r in args.map_ratios
            if (g, r, args.fractions[0]) in results]
    if maps:
        fig, axes = plt.subplots(len(args.map_ratios), len(args.geometries),
                                 figsize=(5.5 * len(args.geometries), 4.5 * len(args.map_ratios)),
                                 squeeze=False)
        for (geometry, ratio) in maps:
            ax = axes[args.map_ratios.index(ratio)][args.geometries.index(geometry)]
            ds = results[(geometry, ratio, args.fractions[0])]
            field_map(ds, ax=ax, scale_label="tr Σ [kPa]")
            ax.set_title(f"{geometry}, $E_N/E_C$ = {ratio:g}, δ/(2$R_C$) = "
                         f"{float(ds.compression[-1]):.3f}")
        fig.tight_layout()
        fig.savefig(args.out / "plate-compression_stress-maps.png", dpi=130)
        plt.close(fig)

    summary = {"grid": args.grid, "runs": []}
    for (geometry, ratio, fraction), ds in results.items():
        entry = {"case": case_name(geometry, ratio, fraction), "geometry": geometry,
                 "stiffness_ratio": ratio, "nucleus_volume_fraction": fraction,
                 "steps": int(ds.steps), "wall_time_s": float(ds.wall_time),
                 "compression": [float(c) for c in ds.compression.values],
                 "plate_force_nN": [float(f) for f in ds.plate_force.values]}
        for name in ("effective_modulus", "effective_modulus_error", "fit_r_squared",
                     "log_slope", "log_slope_error"):
            if name in ds:
                entry[name] = float(ds[name])
        summary["runs"].append(entry)
    (args.out / "plate_compression_summary.json").write_text(json.dumps(summary, indent=2))
    logger.info("wrote %s", args.out)


if __name__ == "__main__":
    main()
