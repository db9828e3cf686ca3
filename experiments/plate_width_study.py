"""Set-up 4's interface-width study (issue 19): the homogeneous cylinder
(plane strain) and sphere (axial symmetry) between the plates at three
interface widths, for both interface models, against the sharp
finite-element reference (docs/sharp-reference.md).

The seed model pushes with the excluded-volume plates on the cell's tail;
the second-order model with the surface contact (``contacts.SurfacePlates``,
k = α/w) and its own suppression and moduli (docs/model.md, "The
second-order interface model", "Obstacles, plates and cortical tension").
Each width runs on its own grid (by default w/Δx = 2.56 throughout:
w = 1, 0.5, 0.25 µm at 128², 256², 512² over 50 µm). For each geometry and
model the script fits the order p of the error e(w) = E_eff(w)/E_C − sharp
by least squares in log |e| against log w (and the slope's error for the
sphere), and writes

* ``plate-width_<geometry>_<model>_w<w>.nc``: each run's dataset;
* ``plate_width_study.json``: E_eff/E_C, the slope, the errors, steps and
  wall time of every run, and the fitted orders;
* ``plate_width_study.png``: |e| against w, log-log, per geometry.

With ``--eulerian`` it also solves the sharp problem the way the diffuse
model poses it (:func:`eulerian_sharp`: the linear problem on the deformed
body; the cylinder reads 0.922 E_C there instead of 1.031, the sphere 1.170
and slope 1.574 instead of 1.123 and 1.543, sampled every 0.01), the limit
the diffuse runs approach as w → 0.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/plate_width_study.py [--geometries plane-strain
        axisymmetric] [--models seed second-order] [--widths 1 0.5 0.25]
        [--grids 128 256 512] [--plate-step 0.1953125] [--eulerian]
        [--out results/plate-width] [--reuse] [--progress] [--set NAME=VALUE ...]

The plane uses the rotated discretisation (``discretisation=rotated``, fast
there), axial symmetry the spectral one. The surface contact is explicit in
ρ: its steps are at most 1.5 ξw/(0.75k) ∝ w², so its runs take
more steps than the seed's (about 2·10⁴ at 256², w = 0.5 µm).
"""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

import spectralcell as sc
from _reuse import add_common_arguments, finish_arguments, run_or_reuse

logger = logging.getLogger("plate_width_study")

#: the sharp reference's readings with the set-up's own fits
#: (docs/sharp-reference.md, "The values": E_eff/E_C, and the sphere's slope)
SHARP = {"plane-strain": {"modulus": 1.031, "slope": None},
         "axisymmetric": {"modulus": 1.1215, "slope": 1.544}}
DISCRETISATION = {"plane-strain": "rotated", "axisymmetric": "fourier"}


def eulerian_sharp(geometry, compressions=tuple(np.round(np.arange(0.02, 0.1001, 0.01), 6)),
                   radius=12.5, modulus=1.0, poisson_ratio=0.48):
    """The sharp problem as the diffuse model poses it: linear elasticity
    and the small-displacement gap, but the stiffness assembled on the
    deformed body (the diffuse model's stress is the small strain of u on
    the grid, where the cell has moved), solved by fixed point (mesh nodes
    at X + u, 3–6 iterations to 10⁻⁷ µm). Returns (E_eff/E_C, slope or None)
    read with the set-up's fits, and F/F_linear at each compression."""
    from dataclasses import replace

    from spectralcell.fits import fit_cylinder, fit_hertz
    from spectralcell.sharp.fem import (ContactSolver, _component_dofs, assemble,
                                        boundary_nodes, region_moduli)
    from spectralcell.sharp.plates import PlateMesh, plate_body
    from spectralcell.sharp.problems import _outer_facets, _polar, _side_dofs

    sector, body = plate_body(geometry, radius, modulus, poisson_ratio, PlateMesh())
    mesh0 = sector.mesh
    nodes = boundary_nodes(mesh0, _outer_facets(mesh0, radius)[0])
    nodes = nodes[_polar(mesh0.doflocs[:, nodes])[1] < 0.6]
    fixed = np.concatenate([_side_dofs(body, mesh0, 0.0, 0),
                            _side_dofs(body, mesh0, 0.5 * np.pi, 1)])
    candidates = _component_dofs(body.basis, nodes, 1)
    moduli, vertices = region_moduli(modulus, poisson_ratio), body.basis.nodal_dofs.shape[1]
    linear, eulerian = [], []
    for c in compressions:
        gap = radius * (1.0 - c) - mesh0.doflocs[1, nodes]
        moved = np.zeros_like(mesh0.doflocs)
        for iteration in range(12):
            body = assemble(replace(mesh0, doflocs=mesh0.doflocs + moved), geometry, moduli)
            solution = ContactSolver(body, fixed, candidates).solve(np.zeros(body.basis.N), gap)
            u = solution.displacement
            new = np.concatenate([u[body.basis.nodal_dofs], u[body.basis.facet_dofs]], axis=1)
            change, moved = np.abs(new - moved).max(), new
            if iteration == 0:
                linear.append(solution.reaction.sum())
            if change < 1e-7:
                break
        eulerian.append(solution.reaction.sum())
    delta, eulerian = 2 * radius * np.asarray(compressions), np.asarray(eulerian)
    ratio = eulerian / np.asarray(linear)
    if geometry == "plane-strain":
        fit = fit_cylinder(delta, 2.0 * eulerian, poisson_ratio)
        return fit["effective_modulus"] / modulus, None, ratio
    fit = fit_hertz(delta, eulerian, radius, poisson_ratio)
    return fit["effective_modulus"] / modulus, fit["log_slope"], ratio


def fitted_order(widths, errors):
    """(p, C) of |e| = C w^p by least squares in log-log; (nan, nan) with
    fewer than two non-zero errors."""
    widths, errors = np.asarray(widths, float), np.abs(np.asarray(errors, float))
    keep = errors > 0
    if keep.sum() < 2:
        return float("nan"), float("nan")
    slope, intercept = np.polyfit(np.log(widths[keep]), np.log(errors[keep]), 1)
    return float(slope), float(np.exp(intercept))


def run_case(geometry, model, width, grid, args):
    name = f"{geometry}_{model}_w{width:g}"
    parameters = {"geometry": geometry, "interface_model": model, "interface_width": width,
                  "grid": grid, "stiffness_ratio": 1.0, "plate_step": args.plate_step,
                  "discretisation": DISCRETISATION[geometry], **args.set}
    ds, wall = run_or_reuse(args.out / f"plate-width_{name}.nc",
                            sc.setups.plate_compression, parameters, name, args)
    setup = json.loads(ds.attrs["parameters"])["setup"]
    modulus = float(ds.get("effective_modulus", np.nan)) / setup["cytoplasm_modulus"]
    row = {"geometry": geometry, "model": model, "width": width, "grid": grid,
           "modulus_ratio": modulus,
           "modulus_error": modulus - SHARP[geometry]["modulus"],
           "slope": float(ds["log_slope"]) if "log_slope" in ds else None,
           "steps": int(ds["steps"]) if "steps" in ds else None,
           "all_steps_converged": bool(np.all(ds["step_converged"].values == 1))
           if "step_converged" in ds else False,
           "wall_s": wall}
    if row["slope"] is not None and SHARP[geometry]["slope"] is not None:
        row["slope_error"] = row["slope"] - SHARP[geometry]["slope"]
    logger.info("%s: E_eff/E_C = %.4f (sharp %.4f), slope %s, %s steps", name, modulus,
                SHARP[geometry]["modulus"], row["slope"], row["steps"])
    return row


def orders(rows):
    """The fitted order of every (geometry, model) with its three widths."""
    out = {}
    for geometry in {r["geometry"] for r in rows}:
        for model in {r["model"] for r in rows}:
            case = sorted((r for r in rows if r["geometry"] == geometry and r["model"] == model),
                          key=lambda r: -r["width"])
            if len(case) < 2:
                continue
            widths = [r["width"] for r in case]
            entry = {"widths": widths,
                     "modulus_errors": [r["modulus_error"] for r in case],
                     "modulus_order": fitted_order(widths, [r["modulus_error"] for r in case])[0]}
            if all("slope_error" in r for r in case):
                entry["slope_errors"] = [r["slope_error"] for r in case]
                entry["slope_order"] = fitted_order(widths, entry["slope_errors"])[0]
            out[f"{geometry}/{model}"] = entry
    return out


def figure(rows, path):
    from spectralcell.plot import _pyplot

    plt = _pyplot()
    geometries = sorted({r["geometry"] for r in rows})
    fig, axes = plt.subplots(1, len(geometries), figsize=(5.5 * len(geometries), 4.2),
                             constrained_layout=True, squeeze=False)
    for ax, geometry in zip(axes[0], geometries):
        for model, marker in (("seed", "o"), ("second-order", "s")):
            case = sorted((r for r in rows if r["geometry"] == geometry and r["model"] == model),
                          key=lambda r: r["width"])
            if case:
                ax.loglog([r["width"] for r in case],
                          [abs(r["modulus_error"]) for r in case], marker + "-", label=model)
        ax.set_xlabel("interface width w [µm]")
        ax.set_ylabel(f"|E_eff/E_C − {SHARP[geometry]['modulus']}| (sharp)")
        ax.set_title(geometry)
        ax.legend()
    fig.savefig(path, dpi=130)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--geometries", nargs="+", default=["plane-strain", "axisymmetric"])
    parser.add_argument("--models", nargs="+", default=["seed", "second-order"])
    parser.add_argument("--widths", nargs="+", type=float, default=[1.0, 0.5, 0.25])
    parser.add_argument("--grids", nargs="+", type=int, default=[128, 256, 512])
    parser.add_argument("--plate-step", type=float, default=50.0 / 256,
                        help="plates' travel per step (µm), the same at every width")
    parser.add_argument("--eulerian", action="store_true",
                        help="also solve the sharp problem on the deformed body "
                             "(eulerian_sharp; needs scikit-fem)")
    parser.add_argument("--reuse", action="store_true")
    add_common_arguments(parser, "results/plate-width")
    args = finish_arguments(parser.parse_args())
    if len(args.grids) != len(args.widths):
        parser.error("--grids needs one grid per width")
    rows = [run_case(geometry, model, width, grid, args)
            for geometry in args.geometries for model in args.models
            for width, grid in zip(args.widths, args.grids)]
    summary = {"sharp": SHARP, "runs": rows, "orders": orders(rows)}
    if args.eulerian:
        summary["eulerian_sharp"] = {}
        for geometry in args.geometries:
            modulus, slope, ratio = eulerian_sharp(geometry)
            summary["eulerian_sharp"][geometry] = {"modulus": modulus, "slope": slope,
                                                   "force_ratio": list(ratio)}
    (args.out / "plate_width_study.json").write_text(json.dumps(summary, indent=2))
    figure(rows, args.out / "plate_width_study.png")
    logger.info("orders: %s", json.dumps(summary["orders"], indent=1))


if __name__ == "__main__":
    main()
