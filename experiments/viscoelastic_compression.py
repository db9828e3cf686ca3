"""MODEL.md reference set-up 6: viscoelastic compression and relaxation.

Two sweeps (``spectralcell.sweep``, on a local dask cluster of ``--workers``
processes; a rerun skips the points already finished):

* ``--only compression``: the sphere of set-up 4 (V_N/V_C = 0.125) between
  plates closing at v = 0.5, 1.25, 1.875, 2.5 µm/s for E_N/E_C = 1, 2, 10,
  with v = 0 taken from the quasi-static part of the relaxation runs. Draws
  ``viscoelastic-compression_curves.png`` (force against δ/(2R_C) for the
  five velocities, one panel per E_N/E_C of ``--curve-ratios``, default 2
  and 10) and ``viscoelastic-compression_force-velocity.png`` (the force
  at the last time with δ/(2R_C) <= 0.05 against v, for every E_N/E_C).
* ``--only relaxation``: for each E_N/E_C, compress quasi-statically to
  δ = 0.1·2R_C, remove the plates and follow the energies. Draws
  ``viscoelastic-relaxation_energies.png`` (E_ε, E_γ, D, W and the fits
  E_0 exp(−2t/τ_R), E_0[1 − exp(−2t/τ_R)]) and writes the table of E_eff,
  τ_R and η_eff = E_eff·τ_R (``viscoelastic_relaxation_table.md`` and
  ``.json``).

The compression figures need the relaxation runs (their v = 0 curves);
``--only compression`` runs them too if they are missing.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/viscoelastic_compression.py [--only {compression,relaxation}]
        [--grid 128] [--workers 2] [--out results/viscoelastic] [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import logging
import time

import numpy as np
import spectralcell as sc
from _reuse import add_common_arguments, finish_arguments, sweep_point
from spectralcell.plot import _pyplot
from spectralcell.setups.viscoelastic_compression import energy_relaxation

logger = logging.getLogger("viscoelastic_compression")

VELOCITIES = [0.5, 1.25, 1.875, 2.5]


def _fixed(args):
    return {"grid": args.grid, "interface_width": args.width, **args.set}


def relaxation_sweep(args):
    start = time.perf_counter()
    ds = sc.sweep("viscoelastic-compression", {"stiffness_ratio": args.ratios},
                  fixed={**_fixed(args), "mode": "relaxation",
                         "release_duration": args.release_duration},
                  out=args.out / "relaxation", workers=args.workers, progress=args.progress)
    ds.attrs["sweep_directory"] = str(args.out / "relaxation")
    return ds, time.perf_counter() - start


def compression_sweep(args):
    start = time.perf_counter()
    ds = sc.sweep("viscoelastic-compression",
                  {"stiffness_ratio": args.ratios, "plate_velocity": VELOCITIES},
                  fixed=_fixed(args), out=args.out / "compression", workers=args.workers,
                  progress=args.progress)
    ds.attrs["sweep_directory"] = str(args.out / "compression")
    return ds, time.perf_counter() - start


def compression_figures(args, relaxation, compression):
    plt = _pyplot()
    colours = plt.get_cmap("viridis")(np.linspace(0, 0.9, len(VELOCITIES) + 1))
    ratios = [r for r in args.curve_ratios if r in args.ratios]
    fig, axes = plt.subplots(1, len(ratios), figsize=(6 * len(ratios), 4.5), squeeze=False)
    for ax, ratio in zip(axes[0], ratios):
        static = sweep_point(relaxation, stiffness_ratio=ratio)
        ax.plot(static.compression, static.plate_force, "o-", ms=3, color=colours[0],
                label="v = 0 (quasi-static)")
        for colour, velocity in zip(colours[1:], VELOCITIES):
            moving = sweep_point(compression, stiffness_ratio=ratio, plate_velocity=velocity)
            ax.plot(moving.compression, moving.plate_force, color=colour,
                    label=f"v = {velocity:g} µm/s")
        ax.axvline(0.05, color="0.6", lw=0.8)
        ax.set_xlabel("compression δ/(2$R_C$)")
        ax.set_ylabel("plate force [nN]")
        ax.set_title(f"$E_N/E_C$ = {ratio:g}, $V_N/V_C$ = 0.125, grid {args.grid}²")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "viscoelastic-compression_curves.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    table = {}
    for ratio in args.ratios:
        moving = [float(compression.force_at_compression_limit.sel(
            stiffness_ratio=ratio, plate_velocity=v)) for v in VELOCITIES]
        reached = float(compression.compression_at_limit.sel(stiffness_ratio=ratio).mean())
        # v = 0: MODEL.md's "last time with δ/(2R_C) <= 0.05" is the last quasi-static
        # step, one grid spacing of plate travel (Δδ/(2R_C) ≈ 0.02 at 128²) short of
        # 0.05; the curve interpolated at the compression the moving plates reached
        # compares like with like
        static = sweep_point(relaxation, stiffness_ratio=ratio)
        literal = float(relaxation.force_at_compression_limit.sel(stiffness_ratio=ratio))
        interpolated = float(np.interp(reached, static.compression.values,
                                       static.plate_force.values))
        line, = ax.plot([0.0] + VELOCITIES, [interpolated] + moving, "o-",
                        label=f"$E_N/E_C$ = {ratio:g}")
        ax.plot([0.0], [literal], "o", mfc="none", color=line.get_color())
        table[f"{ratio:g}"] = {
            "0 (last quasi-static step)": literal,
            "0 (curve at the moving runs' compression)": interpolated,
            "compression_at_limit (v > 0, mean)": reached,
            **{f"{v:g}": f for v, f in zip(VELOCITIES, moving)}}
    ax.set_xlabel("plate velocity v [µm/s]")
    ax.set_ylabel("force at the last δ/(2$R_C$) ≤ 0.05 [nN]")
    ax.set_title("v = 0: open, the last quasi-static step; filled, the curve at "
                 "the moving runs' δ", fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "viscoelastic-compression_force-velocity.png", dpi=130)
    plt.close(fig)
    return table


def relaxation_outputs(args, relaxation):
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(args.ratios), figsize=(5.5 * len(args.ratios), 4.3),
                             squeeze=False)
    rows = []
    for ax, ratio in zip(axes[0], args.ratios):
        ds = sweep_point(relaxation, stiffness_ratio=ratio)
        energy_relaxation(ds, ax=ax)
        ax.set_title(f"$E_N/E_C$ = {ratio:g}: " + ax.get_title(), fontsize=8)
        row = {"stiffness_ratio": ratio, "wall_time_s": float(ds.wall_time),
               "steps": int(ds.steps)}
        for name in ("effective_modulus", "effective_modulus_error", "relaxation_time",
                     "relaxation_time_strain", "relaxation_time_dissipated",
                     "effective_viscosity", "strain_energy_fit_r_squared",
                     "dissipated_energy_fit_r_squared", "energy_balance_error",
                     "strain_dissipation_balance_error", "initial_strain_energy",
                     "initial_suppression_energy"):
            row[name] = float(ds[name]) if name in ds else None
        rows.append(row)
    fig.tight_layout()
    fig.savefig(args.out / "viscoelastic-relaxation_energies.png", dpi=130)
    plt.close(fig)
    lines = ["| E_N/E_C | E_eff [kPa] | τ_R [s] (E_ε fit, D fit) | η_eff [kPa·s] | R² E_ε, D | "
             "identity error | E_ε + D = E_0 error |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['stiffness_ratio']:g} | {r['effective_modulus']:.3f} ± "
            f"{r['effective_modulus_error']:.3f} | {r['relaxation_time']:.4f} "
            f"({r['relaxation_time_strain']:.4f}, {r['relaxation_time_dissipated']:.4f}) | "
            f"{r['effective_viscosity']:.4f} | {r['strain_energy_fit_r_squared']:.4f}, "
            f"{r['dissipated_energy_fit_r_squared']:.4f} | {r['energy_balance_error']:.2%} | "
            f"{r['strain_dissipation_balance_error']:.1%} |")
    (args.out / "viscoelastic_relaxation_table.md").write_text("\n".join(lines) + "\n")
    (args.out / "viscoelastic_relaxation_table.json").write_text(json.dumps(
        {"grid": args.grid, "interface_width": args.width, "rows": rows}, indent=2))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=("compression", "relaxation"))
    parser.add_argument("--grid", type=int, default=128)
    parser.add_argument("--width", type=float, default=0.8,
                        help="interface width w, µm (>= 2Δx: 0.8 at 128² on 50 µm)")
    parser.add_argument("--ratios", type=float, nargs="+", default=[1.0, 2.0, 10.0])
    parser.add_argument("--curve-ratios", type=float, nargs="+", default=[2.0, 10.0])
    parser.add_argument("--release-duration", type=float, default=1.0)
    parser.add_argument("--workers", type=int, default=2)
    add_common_arguments(parser, "results/viscoelastic")
    args = finish_arguments(parser.parse_args(argv))
    timing = {}
    relaxation, timing["relaxation_sweep_s"] = relaxation_sweep(args)
    summary = {"grid": args.grid, "interface_width": args.width}
    if args.only != "compression":
        summary["relaxation"] = relaxation_outputs(args, relaxation)
    if args.only != "relaxation":
        compression, timing["compression_sweep_s"] = compression_sweep(args)
        summary["force_at_compression_limit_nN"] = compression_figures(args, relaxation,
                                                                       compression)
    summary["timing"] = timing
    name = f"viscoelastic_summary{'_' + args.only if args.only else ''}.json"
    (args.out / name).write_text(json.dumps(summary, indent=2))
    logger.info("wrote %s (%s)", args.out, ", ".join(f"{k} {v:.0f}" for k, v in timing.items()))


if __name__ == "__main__":
    main()
