"""The elastic sphere of set-up 4 under a prescribed Hertz pressure, no plates.

Set-up 4's Hertz check mixes two things: the diffuse elastic body and the
diffuse contact (the plates' excluded-volume force with its tanh edge and
the suppression γ in the cell's outer tail). This experiment takes the
contact out. It loads the homogeneous sphere (E_N = E_C, axial symmetry) at
both poles with the pressure Hertz's theory puts under a rigid plate,

    p(r) = p0 sqrt(1 − r²/a²),  p0 = 3F/(2πa²),  F = 4E* a³/(3R),
    E* = E/(1 − ν²),  a² = R d,  d = δ/2

(Johnson, *Contact Mechanics*, 1985, §4.2), applied as a surface traction on
the diffuse interface, F_p = p(x) ∇h(ρ)/f(h(ρ)) (the suction term of MODEL.md
with a positive pressure and p(x) in place of the lumen). It relaxes to
equilibrium and reports the cell's total compression δ = H₀ − H (the ρ = ½
height on the axis, as set-up 4 measures it), its ratio to Hertz's
δ_H = 2a²/R, and the modulus E = 3F(1 − ν²)/(sqrt(2R) δ^{3/2}) that set-up
4's Hertz fit would read from this force and compression. A sharp linear-
elastic sphere would give a ratio close to 1: Hertz's half-space theory
neglects terms of relative order a/R (a/R = 0.22 at δ/(2R) = 0.05).

Usage (from the repository root)::

    PYTHONPATH=. python experiments/hertz_pressure.py [--grid 256] [--width 0.5]
        [--suppression 0.014] [--compression 0.05] [--domain 50] [--out results]

prints one line of JSON and writes ``hertz-pressure_<tag>.json`` to
``--out``. docs/validation.md (set-up 4) has the measured table.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import numpy as np

import spectralcell as sc
from spectralcell import diagnostics
from spectralcell.forces import Plates, Suction
from spectralcell.stepping import integrate


def hertz_pressure_run(grid=256, width=0.5, suppression=0.014, compression=0.05,
                       domain=50.0, radius=12.5, t_end=60.0):
    """Relax the homogeneous sphere under Hertz's pressure for the
    compression δ/(2R) = ``compression``; returns a dict of the results."""
    run = sc.setups.plate_compression(grid=grid, stiffness_ratio=1.0, interface_width=width,
                                      suppression=suppression, domain_size=domain,
                                      cell_radius=radius)
    model, stepper, state = run.model, run.stepper, run.state
    model.forces[:] = [term for term in model.forces if not isinstance(term, Plates)]
    cell = model.cell
    youngs, nu = cell.cytoplasm.youngs_modulus, cell.cytoplasm.poisson_ratio
    approach = compression * radius  # d, per contact
    contact_radius = math.sqrt(radius * approach)
    force = 4 * youngs / (1 - nu * nu) * contact_radius ** 3 / (3 * radius)
    peak = 3 * force / (2 * math.pi * contact_radius ** 2)
    r, z = model.grid.coordinates
    # the same p(r) at both poles: the traction is along ∇h(ρ), inwards
    profile = np.sqrt(np.clip(1.0 - (r / contact_radius) ** 2, 0.0, None))
    pressure = Suction(profile, pressure=peak, saturation=cell.saturation)
    model.forces.insert(0, pressure)
    weight = model.geometry.volume_weight(model.grid)
    initial_height = diagnostics.cell_height(state.rho, model.grid)
    start = time.perf_counter()
    state, history = integrate(stepper, state, t_end, until_equilibrium=True, progress=False)
    wall = time.perf_counter() - start
    height = diagnostics.cell_height(state.rho, model.grid)
    # the load actually applied on the upper half (the diffuse ∇h(ρ) and the
    # saturation f make it differ slightly from Hertz's F)
    applied = -float(np.sum(np.where(z > 0, pressure.force(model.interface_fields(
        state.rho))[1], 0.0) * weight))
    delta = initial_height - height
    hertz_delta = 2 * contact_radius ** 2 / radius
    return {
        "grid": grid, "interface_width": width, "suppression": suppression,
        "domain_size": domain, "cell_radius": radius, "compression_target": compression,
        "contact_radius": contact_radius, "hertz_force": force, "applied_force": applied,
        "initial_height": initial_height, "height": height, "delta": delta,
        "hertz_delta": hertz_delta, "delta_ratio": delta / hertz_delta,
        "modulus_read": 3 * applied * (1 - nu * nu) / (math.sqrt(2 * radius) * delta ** 1.5),
        "steps": int(history.steps), "converged": bool(history.converged),
        "final_residual": float(history.residual[-1]), "wall_s": wall,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--width", type=float, default=0.5, help="interface width w, µm")
    parser.add_argument("--suppression", type=float, default=0.014, help="γ, nN·s/µm⁴")
    parser.add_argument("--compression", type=float, default=0.05, help="Hertz δ/(2R_C)")
    parser.add_argument("--domain", type=float, default=50.0, help="domain side, µm")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"))
    args = parser.parse_args(argv)
    result = hertz_pressure_run(args.grid, args.width, args.suppression, args.compression,
                                args.domain)
    args.out.mkdir(parents=True, exist_ok=True)
    tag = (f"N{args.grid}-w{args.width:g}-gamma{args.suppression:g}-c{args.compression:g}"
           f"-L{args.domain:g}")
    (args.out / f"hertz-pressure_{tag}.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
