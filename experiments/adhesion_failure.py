"""MODEL.md reference set-up 3: failure of a focal adhesion.

Runs the hexagon on six spots for several frictions ξ (E_N/E_C = 10) and
several nucleus stiffnesses (ξ = 0.004), each streamed to a netCDF file (so
the contracted state at the removal is kept as a snapshot), and draws

* ``adhesion-failure_states.png``: tr Σ/(σ0 d) of the contracted cell at the
  removal and of the relaxed cell, with the ρ = ½ and ψ = ½ contours and
  the spots;
* ``adhesion-failure_relaxation.png``: ⟨|u|⟩ − ⟨|u|⟩(removal) against the
  time since the removal for every ξ, with the Kelvin–Voigt fits, and the
  same against t/ξ;
* ``adhesion-failure_tau.png``: τ_R against ξ and against E_N/E_C;
* ``adhesion_failure_summary.json``: τ_R, plateau, R², the change of the
  nucleus mean stress, steps and wall time of every run.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/adhesion_failure.py [--grid 512] [--out results]
        [--reuse]
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np
import xarray as xr

import spectralcell as sc
from _reuse import run_or_reuse
from spectralcell import fits
from spectralcell.plot import _pyplot, field_map
from spectralcell.setups.adhesion_failure import spot_centers

logger = logging.getLogger("adhesion_failure")

FRICTIONS = (0.002, 0.004, 0.008)
RATIOS = (1.0, 2.0, 10.0)


def run_case(friction, ratio, args):
    name = f"xi{friction:g}-E{ratio:g}"
    path = args.out / f"adhesion-failure_{name}.nc"
    parameters = {"friction": friction, "stiffness_ratio": ratio, "grid": args.grid}
    ds, wall = run_or_reuse(path, sc.setups.adhesion_failure, parameters, name, args)
    if wall is not None:
        logger.info("%s: %d steps, %.0f s, τ_R = %.4g s, plateau %.4g µm, R² %.4f", name,
                    int(ds.steps), wall, float(ds.relaxation_time), float(ds.plateau),
                    float(ds.fit_r_squared))
    return ds


def _state_at(ds, when):
    """The snapshot fields closest to ``when`` as a (y, x) dataset for field_map."""
    index = int(np.argmin(np.abs(ds.snapshot_time.values - when)))
    out = xr.Dataset({name: ds[f"{name}_snapshot"].isel(snapshot=index)
                      for name in ("rho", "psi", "u_x", "u_y")})
    return out, float(ds.snapshot_time.values[index])


def figures(runs, args):
    plt = _pyplot()
    reference = runs[(0.004, 10.0)]
    setup = json.loads(reference.attrs["parameters"])["setup"]
    scale = setup["active_stress"]
    grid = sc.Grid.square(args.grid, 50.0)
    run = sc.setups.adhesion_failure(grid=args.grid)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    removal = float(reference.removal_time)
    contracted, t_contracted = _state_at(reference, removal)
    contracted["stress_trace"] = (("y", "x"), run.model.stress_trace(
        contracted.rho.values, contracted.psi.values,
        np.stack([contracted.u_x.values, contracted.u_y.values])))
    contracted = contracted.assign_coords(x=grid.x, y=grid.y)
    for ax, ds, title in ((axes[0], contracted, f"contracted, at the removal (t = {t_contracted:.3g} s)"),
                          (axes[1], reference, f"relaxed (t = {float(reference.time[-1]):.3g} s)")):
        field_map(ds, ax=ax, scale=scale, scale_label="tr Σ/(σ0 d)")
        for k, (x, y) in enumerate(spot_centers(setup["hexagon_edge"])):
            ax.add_patch(plt.Circle((x, y), setup["spot_radius"], fill=False,
                                    ls=":" if k == 0 else "-", color="tab:green", lw=1.2))
        ax.set_title(title, fontsize=10)
    fig.suptitle("Set-up 3: the right-most spot (dotted) is removed; E_N/E_C = 10, ξ = 0.004")
    states = args.out / "adhesion-failure_states.png"
    fig.savefig(states, dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for friction in FRICTIONS:
        ds = runs[(friction, 10.0)]
        after = ds.stage.values == 1
        t = ds.time.values[after] - float(ds.removal_time)
        change = ds.mean_displacement_change.values[after]
        fit_curve = fits.kelvin_voigt(t, float(ds.plateau), float(ds.relaxation_time))
        for ax, abscissa in ((axes[0], t), (axes[1], t / friction)):
            line, = ax.plot(abscissa, change, label=f"ξ = {friction:g}: τ_R = "
                                                    f"{float(ds.relaxation_time):.3g} s")
            ax.plot(abscissa, fit_curve, "--", color=line.get_color(), lw=1)
    axes[0].set_xlabel("time since the removal [s]")
    axes[1].set_xlabel("time since the removal / ξ [µm³/nN]")
    for ax in axes:
        ax.set_ylabel("⟨|u|⟩ − ⟨|u|⟩(removal) [µm]")
        ax.legend(fontsize=8, title="solid: simulation, dashed: Kelvin–Voigt fit",
                  title_fontsize=8)
    relaxation = args.out / "adhesion-failure_relaxation.png"
    fig.savefig(relaxation, dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    xi = np.array(FRICTIONS)
    tau = np.array([float(runs[(f, 10.0)].relaxation_time) for f in FRICTIONS])
    axes[0].plot(xi, tau, "o-")
    axes[0].plot(xi, tau[1] * xi / xi[1], ":", color="0.5", label="∝ ξ")
    axes[0].set_xlabel("ξ [nN·s/µm³]")
    axes[0].set_ylabel("τ_R [s]")
    axes[0].legend()
    ratios = np.array(RATIOS)
    axes[1].plot(ratios, [float(runs[(0.004, r)].relaxation_time) for r in RATIOS], "o-")
    axes[1].set_xscale("log")
    axes[1].set_xlabel("E_N/E_C")
    axes[1].set_ylabel("τ_R [s] (ξ = 0.004)")
    tau_figure = args.out / "adhesion-failure_tau.png"
    fig.savefig(tau_figure, dpi=110)
    plt.close(fig)
    return states, relaxation, tau_figure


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
    cases = sorted({(f, 10.0) for f in FRICTIONS} | {(0.004, r) for r in RATIOS})
    runs = {case: run_case(*case, args) for case in cases}
    summary = {"grid": args.grid, "runs": [
        {"friction": f, "stiffness_ratio": r,
         **{name: float(ds[name]) for name in (
             "removal_time", "relaxation_time", "relaxation_time_error", "plateau",
             "fit_r_squared", "fit_window", "nucleus_mean_stress_change", "steps",
             "wall_time", "converged") if name in ds}}
        for (f, r), ds in runs.items()]}
    summary["total_wall_s"] = time.perf_counter() - start
    (args.out / "adhesion_failure_summary.json").write_text(json.dumps(summary, indent=1))
    for path in figures(runs, args):
        logger.info("figure %s", path)


if __name__ == "__main__":
    main()
