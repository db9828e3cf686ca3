"""Sharp-interface reference values for set-ups 4 and 7 (issue 19, item 4).

Solves the sharp small-strain problems of :mod:`spectralcell.sharp` (P2
triangles on curved meshes, frictionless unilateral contact; scikit-fem,
Gustafsson & McBain 2020) and reads them as the set-ups read theirs:

* the homogeneous sphere (axial symmetry) between two rigid plates, R_C =
  12.5 µm, ν = 0.48, δ/(2R_C) = 0.02, 0.025, …, 0.1: Hertz's E_eff/E_C and
  the log-log slope (:func:`spectralcell.fits.fit_hertz`);
* the homogeneous cylinder (plane strain): the contact law's E_eff/E_C
  (:func:`spectralcell.fits.fit_cylinder`);
* the homogeneous sphere in the micropipette (R_C = 15 µm, R_p = 5 µm, the
  geometry of set-up 7), |ΔP|/E_C = 0.25, 0.5, 0.75, 1: ΔL_p and the wall
  factor ζ = 2π E_C ΔL_p/(3|ΔP| R_p) for which Theret's law returns E_C;
* each at three meshes (the element size at the contact, or at the
  pipette's rim, halved twice) for the convergence table; the pipette
  with the rim's node bounded by the inner wall and by the face, two
  choices that converge to one limit from either side: the value is their
  mean at the finest mesh, half their difference its bracket;
* with ``--nucleus``: the same readings with a concentric nucleus, E_N/E_C =
  1, 2, 5, 10 (V_N/V_C = 0.125 and 0.3 between the plates; R_N = 7.5 µm in
  the pipette).

Usage (from the repository root, with ``pip install '.[validation]'``)::

    PYTHONPATH=. python experiments/sharp_reference.py [--out results] [--nucleus]

prints the values as JSON and writes ``sharp-reference.json`` and
``sharp-reference.nc`` to ``--out``. docs/sharp-reference.md has the tables.
Runtime: about 15 s on one core (25 s with ``--nucleus``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np
import xarray as xr

from spectralcell.sharp import (FIT_COMPRESSIONS, PipetteMesh, PlateMesh, aspiration,
                                plate_compression, plate_moduli, theret_modulus)

E_C, NU = 1.0, 0.48
PLATE_RADIUS, PIPETTE_CELL_RADIUS, PIPETTE_RADIUS = 12.5, 15.0, 5.0
PRESSURES = (0.25, 0.5, 0.75, 1.0)
#: element sizes at the contact arc (plates) and at the rim (pipette), in R_C
PLATE_SIZES = (1 / 50, 1 / 100, 1 / 200)
RIM_SIZES = (1 / 200, 1 / 400, 1 / 800)
STIFFNESS_RATIOS = (1.0, 2.0, 5.0, 10.0)


def plates(geometry, fine, inclusion=None):
    result = plate_compression(geometry, FIT_COMPRESSIONS, radius=PLATE_RADIUS, modulus=E_C,
                               poisson_ratio=NU, inclusion=inclusion,
                               mesh=PlateMesh(fine=fine))
    return result, plate_moduli(result, PLATE_RADIUS, E_C, NU)


def pipette(fine, inclusion=None, pressures=PRESSURES, corner="cap"):
    return aspiration(np.asarray(pressures) * E_C, radius=PIPETTE_CELL_RADIUS,
                      pipette_radius=PIPETTE_RADIUS, modulus=E_C, poisson_ratio=NU,
                      inclusion=inclusion, mesh=PipetteMesh(fine=fine), corner=corner)


def _linearity(pressure, increase):
    """Largest relative departure of ΔL_p from the line through the origin
    fitted by least squares, and the ratio ΔL_p/|ΔP| at the ends."""
    slope = float(np.sum(pressure * increase) / np.sum(pressure ** 2))
    return (float(np.max(np.abs(increase / (slope * pressure) - 1))),
            float(increase[-1] / pressure[-1] / (increase[0] / pressure[0])))


def homogeneous():
    """The three readings at the three meshes; the finest is the value."""
    table = {"sphere": [], "cylinder": [], "pipette": []}
    curves = {}
    for fine in PLATE_SIZES:
        for name, geometry in (("sphere", "axisymmetric"), ("cylinder", "plane-strain")):
            result, reading = plates(geometry, fine)
            table[name].append({"fine_element_size": fine * PLATE_RADIUS, "dofs": result["dofs"],
                                **reading})
            curves[name] = result
    for fine in RIM_SIZES:
        for corner in ("cap", "face"):
            result = pipette(fine, corner=corner)
            table["pipette"].append({"fine_element_size": fine * PIPETTE_CELL_RADIUS,
                                     "corner": corner, "dofs": result["dofs"],
                                     "aspiration_length_increase":
                                         result["aspiration_length_increase"].tolist(),
                                     "wall_factor": result["wall_factor"].tolist()})
            curves[f"pipette_{corner}"] = result
    # the two corner choices converge from either side: their mean is the value
    curves["pipette"] = dict(curves["pipette_cap"])
    for key in ("aspiration_length_increase", "wall_factor", "face_force", "bead_force"):
        curves["pipette"][key] = 0.5 * (curves["pipette_cap"][key] + curves["pipette_face"][key])
    return table, curves


def nucleated():
    """E_eff/E_C (plates) and ΔL_p, ζ at |ΔP|/E_C = 0.5 (pipette) against E_N/E_C."""
    rows = []
    for fraction in (0.125, 0.3):
        nucleus_radius = PLATE_RADIUS * fraction ** (1 / 3)
        for ratio in STIFFNESS_RATIOS:
            inclusion = (nucleus_radius, ratio * E_C, NU)
            sphere = plates("axisymmetric", PLATE_SIZES[1], inclusion)[1]
            cylinder = plates("plane-strain", PLATE_SIZES[1], inclusion)[1]
            rows.append({"problem": "plates", "nucleus_volume_fraction": fraction,
                         "stiffness_ratio": ratio,
                         "sphere_effective_modulus_ratio": sphere["effective_modulus_ratio"],
                         "sphere_log_slope": sphere["log_slope"],
                         "cylinder_effective_modulus_ratio":
                             cylinder["effective_modulus_ratio"]})
    for ratio in STIFFNESS_RATIOS:
        result = pipette(RIM_SIZES[1], (7.5, ratio * E_C, NU), pressures=(0.5,))
        rows.append({"problem": "pipette", "nucleus_radius": 7.5, "stiffness_ratio": ratio,
                     "pressure_ratio": 0.5,
                     "aspiration_length_increase": float(result["aspiration_length_increase"][0]),
                     "wall_factor": float(result["wall_factor"][0])})
    return rows


def dataset(curves, summary) -> xr.Dataset:
    """The finest curves with units; the summary as attributes."""
    sphere, cylinder, pip = curves["sphere"], curves["cylinder"], curves["pipette"]
    ds = xr.Dataset(coords={
        "compression": ("compression", sphere["compression"],
                        {"units": "1", "long_name": "δ/(2R_C), δ the total compression"}),
        "pressure_ratio": ("pressure_ratio", pip["pressure"] / E_C,
                           {"units": "1", "long_name": "|ΔP|/E_C of the suction"})})
    ds["sphere_force"] = ("compression", sphere["force"],
                          {"units": "nN", "long_name": "plate force on the sphere"})
    ds["sphere_contact_radius"] = ("compression", sphere["contact_radius"],
                                   {"units": "µm", "long_name": "radius of the contact"})
    ds["cylinder_force_per_length"] = ("compression", cylinder["force_per_length"],
                                       {"units": "nN/µm",
                                        "long_name": "plate force per length on the cylinder"})
    ds["cylinder_force"] = ("compression", cylinder["force"],
                            {"units": "nN", "long_name": "(F/L)·L, L = 4/3 R_C"})
    ds["aspiration_length_increase"] = ("pressure_ratio", pip["aspiration_length_increase"],
                                        {"units": "µm", "long_name": "ΔL_p, axial displacement "
                                                                     "of the pole in the pipette "
                                                                     "(mean of the two corner "
                                                                     "treatments)"})
    ds["aspiration_length_bracket"] = (
        "pressure_ratio", 0.5 * np.abs(curves["pipette_cap"]["aspiration_length_increase"]
                                       - curves["pipette_face"]["aspiration_length_increase"]),
        {"units": "µm", "long_name": "half the difference of ΔL_p between the two "
                                     "treatments of the rim's node (the discretisation "
                                     "bracket)"})
    ds["wall_factor"] = ("pressure_ratio", pip["wall_factor"],
                         {"units": "1", "long_name": "ζ = 2π E_C ΔL_p/(3|ΔP| R_p)"})
    ds["face_force"] = ("pressure_ratio", pip["face_force"],
                        {"units": "nN", "long_name": "push of the pipette's mouth face (−z)"})
    ds["bead_force"] = ("pressure_ratio", pip["bead_force"],
                        {"units": "nN", "long_name": "axial force held by the bead (−z)"})
    ds.attrs.update({"title": "sharp-interface reference (spectralcell.sharp), set-ups 4 and 7",
                     "poisson_ratio": NU, "cytoplasm_modulus_kPa": E_C,
                     "plate_cell_radius_um": PLATE_RADIUS,
                     "pipette_cell_radius_um": PIPETTE_CELL_RADIUS,
                     "pipette_radius_um": PIPETTE_RADIUS,
                     "summary": json.dumps(summary)})
    return ds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results", help="output folder")
    parser.add_argument("--nucleus", action="store_true",
                        help="also E_N/E_C = 1, 2, 5, 10 with a concentric nucleus")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    table, curves = homogeneous()
    pip = curves["pipette"]
    departure, end_ratio = _linearity(pip["pressure"], pip["aspiration_length_increase"])
    half = int(np.argmin(np.abs(pip["pressure"] - 0.5)))
    summary = {
        "sphere_effective_modulus_ratio": table["sphere"][-1]["effective_modulus_ratio"],
        "sphere_log_slope": table["sphere"][-1]["log_slope"],
        "cylinder_effective_modulus_ratio": table["cylinder"][-1]["effective_modulus_ratio"],
        "cylinder_closed_form_modulus_ratio":
            table["cylinder"][-1]["closed_form_modulus_ratio"],
        "pipette_pressure_ratio": pip["pressure"].tolist(),
        "pipette_aspiration_length_increase": pip["aspiration_length_increase"].tolist(),
        "pipette_aspiration_length_half_bracket": (0.5 * np.abs(
            curves["pipette_cap"]["aspiration_length_increase"]
            - curves["pipette_face"]["aspiration_length_increase"])).tolist(),
        "pipette_wall_factor": pip["wall_factor"].tolist(),
        "pipette_theret_modulus_zeta_2.1_at_0.5": theret_modulus(
            0.5, PIPETTE_RADIUS, float(pip["aspiration_length_increase"][half])),
        "pipette_linearity_departure": departure,
        "pipette_slope_ratio_end_to_start": end_ratio,
        "convergence": table,
    }
    if args.nucleus:
        summary["nucleated"] = nucleated()
    summary["wall_time_s"] = time.perf_counter() - start
    out = pathlib.Path(args.out)
    out.mkdir(exist_ok=True)
    (out / "sharp-reference.json").write_text(json.dumps(summary, indent=1))
    dataset(curves, summary).to_netcdf(out / "sharp-reference.nc")
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
