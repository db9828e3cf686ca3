"""Set-up 7's interface-width study (issue 19): the homogeneous cell (E_N =
E_C) aspirated at |ΔP|/E_C = 0.5 at three interface widths, for both
interface models, against the sharp finite-element reference
(docs/sharp-reference.md).

The seed model holds the cell with the excluded-volume walls on its tail
and sucks with the grid lumen (its diffuse seal); the second-order model
with the contact and the suction at the cell's surface
(``contacts.SurfaceObstacle``, k = 8α/w, and ``contacts.SurfaceSuction``;
docs/model.md, "The pipette's surface contact"). Each width runs on its
own grid (w/Δx = 2 throughout: w = 1, 0.5, 0.25 µm at 128², 256², 512² over
64 µm), with fixed steps (``error_tolerance = 0``: the equilibrium, not
the transient, is compared). The bead overlaps the cell by one width, so
its bonded patch shrinks with w: the sharp reference of each width bonds
the lens of that overlap (``spectralcell.sharp.pipette.bead_patch_radius``)
and its ΔL_p is the mean of the rim's two corner choices at R_C/400.

Besides ΔL_p (read at the ρ = ½ contour, as the set-up reads it) each row
records the set-up's ``aspiration_material_increase``, how far the
material at the relaxed tip has moved, and how far the contour has run
ahead of it: the small-strain transport carries ρ with ∂t u, not with the
material's velocity, and in the strained tongue the two part
(docs/validation.md, set-up 7, "The width study").

Writes ``pipette-width_<model>_w<w>.nc`` (each run), ``pipette_width_study.json``
(the readings, the sharp values, the fitted orders) into ``--out``.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/pipette_width_study.py [--models seed second-order]
        [--widths 1 0.5 0.25] [--grids 128 256 512] [--no-sharp]
        [--out results/pipette-width] [--reuse] [--progress] [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

import spectralcell as sc
from _reuse import add_common_arguments, finish_arguments, run_or_reuse
from plate_width_study import fitted_order

logger = logging.getLogger("pipette_width_study")

PRESSURE = 0.5


def sharp_increase(width, radius=15.0, bead_radius=4.0):
    """The sharp ΔL_p (µm) at |ΔP|/E_C = 0.5 with the bead's lens of an
    overlap ``width``: the mean of the rim node on the inner wall and on
    the face at the rim's element size R_C/400, and half their gap."""
    from spectralcell.sharp.pipette import PipetteMesh, aspiration, bead_patch_radius

    patch = bead_patch_radius(radius, bead_radius, overlap=width)
    values = [float(aspiration([PRESSURE], patch_radius=patch, mesh=PipetteMesh(fine=1 / 400),
                               corner=corner)["aspiration_length_increase"][0])
              for corner in ("cap", "face")]
    return {"patch_radius": patch, "increase": float(np.mean(values)),
            "uncertainty": 0.5 * abs(values[0] - values[1])}


def run_case(model, width, grid, args):
    name = f"{model}_w{width:g}"
    parameters = {"interface_model": model, "interface_width": width, "grid": grid,
                  "stiffness_ratio": 1.0, "pressure_ratio": PRESSURE, "error_tolerance": 0.0,
                  **args.set}
    ds, wall = run_or_reuse(args.out / f"pipette-width_{name}.nc", sc.setups.micropipette,
                            parameters, name, args)
    material = float(ds["aspiration_material_increase"])
    lead = float(ds["aspiration_length_increase"]) - material
    row = {"model": model, "width": width, "grid": grid,
           "increase": float(ds["aspiration_length_increase"]),
           "relaxed_length": float(ds["aspiration_length_initial"]),
           "calibrated_wall_factor": float(ds["calibrated_wall_factor"]),
           "material_increase": material, "contour_lead": lead,
           "suction_force": float(ds["suction_force"][-1]),
           "wall_force": float(ds["wall_force"][-1]),
           "converged": bool(int(ds["aspiration_converged"])),
           "steps": int(ds["steps"]), "wall_s": wall}
    logger.info("%s: ΔL_p = %.4f µm (material %.4f, lead %.4f), %d steps", name,
                row["increase"], material, lead, row["steps"])
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=["seed", "second-order"])
    parser.add_argument("--widths", nargs="+", type=float, default=[1.0, 0.5, 0.25])
    parser.add_argument("--grids", nargs="+", type=int, default=[128, 256, 512])
    parser.add_argument("--no-sharp", action="store_true",
                        help="skip the sharp references (they need scikit-fem)")
    parser.add_argument("--reuse", action="store_true")
    add_common_arguments(parser, "results/pipette-width")
    args = finish_arguments(parser.parse_args())
    if len(args.grids) != len(args.widths):
        parser.error("--grids needs one grid per width")
    sharp = {} if args.no_sharp else {w: sharp_increase(w) for w in args.widths}
    rows = [run_case(model, width, grid, args)
            for model in args.models for width, grid in zip(args.widths, args.grids)]
    orders = {}
    for row in rows:
        if row["width"] in sharp:
            row["error"] = row["increase"] / sharp[row["width"]]["increase"] - 1.0
            row["material_error"] = (row["material_increase"]
                                     / sharp[row["width"]]["increase"] - 1.0)
    for model in args.models:
        case = [r for r in rows if r["model"] == model and "error" in r]
        if len(case) >= 2:
            orders[model] = fitted_order([r["width"] for r in case],
                                         [r["error"] for r in case])[0]
    summary = {"sharp": {str(k): v for k, v in sharp.items()}, "runs": rows, "orders": orders}
    (args.out / "pipette_width_study.json").write_text(json.dumps(summary, indent=2))
    logger.info("orders: %s", orders)


if __name__ == "__main__":
    main()
