"""The elastic body of set-up 4 under a prescribed Hertz pressure, no plates.

Set-up 4's contact laws mix two things: the diffuse elastic body and the
diffuse contact (the plates' excluded-volume force with its tanh edge and
the suppression γ in the cell's outer tail). This experiment takes the
contact out. It loads the homogeneous cell (E_N = E_C) at both poles with
the pressure Hertz's theory puts under a rigid plate (K. L. Johnson,
*Contact Mechanics*, 1985, ch. 4), applied as a surface traction on the
diffuse interface, F_p = p(x) ∇h(ρ)/f(h(ρ)) (the suction term of MODEL.md
with a positive pressure and p(x) in place of the lumen):

* sphere (``--geometry axisymmetric``): p(r) = p0 sqrt(1 − r²/a²),
  p0 = 3F/(2πa²), F = 4E* a³/(3R), a² = R δ/2, E* = E/(1 − ν²); Hertz's
  compression δ_H = 2a²/R;
* cylinder (``--geometry plane-strain``): p(x) = (2P/(πb)) sqrt(1 − x²/b²)
  with P the force per length and b² = 4PR/(πE*); the compression between
  two plates δ_H = (2P/(πE*))(2 ln(4R/b) − 1), with P chosen so that
  δ_H/(2R) is the requested compression.

It relaxes to equilibrium and reports the cell's total compression
δ = H₀ − H (the ρ = ½ height through the centre, as set-up 4 measures it),
its ratio to δ_H, and the modulus the contact law would read from this
load and compression: E = 3F(1 − ν²)/(sqrt(2R) δ^{3/2}) for the sphere (set-up
4's Hertz formula), and for the cylinder the E for which the closed form
gives δ. A sharp linear-elastic body would give a ratio close to 1: the
half-space theory neglects terms that grow with a/R.

Usage (from the repository root)::

    PYTHONPATH=. python experiments/hertz_pressure.py [--geometry axisymmetric]
        [--grid 256] [--width 0.5] [--suppression 0.014] [--compression 0.05]
        [--domain 50] [--radius 12.5] [--out results]

prints one line of JSON and writes ``hertz-pressure_<tag>.json`` to
``--out``. docs/validation.md (set-up 4) has the measured tables.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import numpy as np
from scipy.optimize import brentq

import spectralcell as sc
from spectralcell import diagnostics, fits
from spectralcell.forces import Plates, Suction
from spectralcell.stepping import integrate


def cylinder_compression(per_length, radius, reduced_modulus):
    """Compression of a cylinder between two rigid plates under the force
    per length P: (2P/(πE*))(2 ln(4R/b) − 1) with b² = 4PR/(πE*), µm. It is
    :func:`spectralcell.fits.cylinder_compression` with its constants in
    closed form, a = 4/(πE*) and B = sqrt(4πE*R/e)."""
    return float(fits.cylinder_compression(
        per_length, 4 / (math.pi * reduced_modulus),
        math.sqrt(4 * math.pi * reduced_modulus * radius / math.e)))


def hertz_pressure_run(grid=256, width=0.5, suppression=0.014, compression=0.05,
                       domain=50.0, radius=12.5, t_end=60.0, geometry="axisymmetric"):
    """Relax the homogeneous cell under Hertz's pressure for the compression
    δ_H/(2R) = ``compression``; returns a dict of the results (with the
    set-up's parameters, from which the plates are then removed)."""
    if not 0.0 < compression <= 0.3:
        raise ValueError(f"compression = {compression!r} (δ/(2R_C), dimensionless) is "
                         "outside the allowed range 0 < compression <= 0.3")
    run = sc.setups.plate_compression(grid=grid, stiffness_ratio=1.0, interface_width=width,
                                      suppression=suppression, domain_size=domain,
                                      cell_radius=radius, geometry=geometry)
    model, stepper, state = run.model, run.stepper, run.state
    model.forces[:] = [term for term in model.forces if not isinstance(term, Plates)]
    cell = model.cell
    youngs, nu = cell.cytoplasm.youngs_modulus, cell.cytoplasm.poisson_ratio
    reduced = youngs / (1 - nu * nu)
    hertz_delta = 2 * radius * compression
    if geometry == "axisymmetric":
        contact_radius = math.sqrt(radius * hertz_delta / 2)
        force = float(fits.hertz_force(hertz_delta, radius, reduced))  # 4E*a³/(3R)
        peak = 3 * force / (2 * math.pi * contact_radius ** 2)
    else:
        force = brentq(lambda p: cylinder_compression(p, radius, reduced) - hertz_delta,
                       1e-9 * reduced * radius, reduced * radius)
        contact_radius = math.sqrt(4 * force * radius / (math.pi * reduced))
        peak = 2 * force / (math.pi * contact_radius)
    x, y = model.grid.coordinates
    # the same p at both poles: the traction is along ∇h(ρ), inwards
    profile = np.sqrt(np.clip(1.0 - (x / contact_radius) ** 2, 0.0, None))
    pressure = Suction(profile, pressure=peak, saturation=cell.saturation)
    model.forces.insert(0, pressure)
    weight = model.geometry.volume_weight(model.grid)
    initial_height = diagnostics.cell_height(state.rho, model.grid)
    start = time.perf_counter()
    state, history = integrate(stepper, state, t_end, until_equilibrium=True, progress=False)
    wall = time.perf_counter() - start
    height = diagnostics.cell_height(state.rho, model.grid)
    # the load actually applied on the upper half (nN, or nN/µm in plane
    # strain; the diffuse ∇h(ρ) and the saturation f make it differ
    # slightly from Hertz's)
    applied = -float(np.sum(np.where(y > 0, pressure.force(model.interface_fields(
        state.rho))[1], 0.0) * weight))
    delta = initial_height - height
    if geometry == "axisymmetric":
        read = (1 - nu * nu) * applied / float(fits.hertz_force(delta, radius, 1.0))
    else:
        # from b = 2R (where the closed form has long lost its meaning) up
        read = (1 - nu * nu) * brentq(
            lambda e: cylinder_compression(applied, radius, e) - delta,
            applied / (math.pi * radius), 1e3 * reduced)
    return {
        "geometry": geometry, "grid": grid, "interface_width": width,
        "suppression": suppression, "domain_size": domain, "cell_radius": radius,
        "compression_target": compression, "contact_radius": contact_radius,
        "hertz_force": force, "applied_force": applied,
        "initial_height": initial_height, "height": height, "delta": delta,
        "hertz_delta": hertz_delta, "delta_ratio": delta / hertz_delta,
        "modulus_read": read,
        "steps": int(history.steps), "converged": bool(history.converged),
        "final_residual": float(history.residual[-1]), "wall_s": wall,
        "setup_parameters": run.parameters,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--geometry", default="axisymmetric",
                        choices=("axisymmetric", "plane-strain"))
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--width", type=float, default=0.5, help="interface width w, µm")
    parser.add_argument("--suppression", type=float, default=0.014, help="γ, nN·s/µm⁴")
    parser.add_argument("--compression", type=float, default=0.05, help="Hertz δ/(2R_C)")
    parser.add_argument("--domain", type=float, default=50.0, help="domain side, µm")
    parser.add_argument("--radius", type=float, default=12.5, help="cell radius R_C, µm")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"))
    args = parser.parse_args(argv)
    result = hertz_pressure_run(args.grid, args.width, args.suppression, args.compression,
                                args.domain, args.radius, geometry=args.geometry)
    args.out.mkdir(parents=True, exist_ok=True)
    tag = (f"{args.geometry}-N{args.grid}-w{args.width:g}-gamma{args.suppression:g}"
           f"-c{args.compression:g}-L{args.domain:g}-R{args.radius:g}")
    (args.out / f"hertz-pressure_{tag}.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
