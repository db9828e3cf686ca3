"""Set-up 4 of MODEL.md: a cell compressed between two parallel plates.

A round cell (R_C = 12.5 µm) with a concentric nucleus lies between two
rigid plates normal to y, which start just off it and move together one
grid spacing at a time, each time waiting for mechanical equilibrium
(quasi-static), optionally retracting the same way afterwards. No active
stress; ν_C = ν_N = 0.48; the plates push through the excluded-volume force
with α = 6 kPa.

Geometry: ``plane-strain`` (the cross-section of a long cylinder; the force
per length F/L is kept and F = (F/L)·L with L = 4/3 R_C, the length of the
cylinder with the sphere's volume). Axial symmetry (the sphere) comes with
the axisymmetric geometry.

Outputs: ``plate_force(compression)`` with compression = δ/(2R_C), at the
equilibrium that ends each step; δ = 2R_C − H, H the height of the cell
(its ρ = ½ extent along y through the centre). The plates act through a
diffuse excluded-volume force, so the cell's surface is not exactly at the
plates' faces h: it is touched before the faces reach it and sinks a
little into them; the cell's own height is what a rigid plate would set.
``plate_position(compression)`` keeps h. Also ``plate_force_per_length``;
the fit of the
plane-strain cylinder law δ = a (F/L) ln(B/sqrt(F/L)) over δ/(2R_C) ≥
``fit_from`` with ``effective_modulus`` = 4(1 − ν²)/(πa), its error and R²;
snapshots of the fields at the end of every step.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import diagnostics, io, shapes
from ..fits import fit_cylinder
from ..forces import CorticalTension, Plates
from ..geometry import make_geometry
from ..grid import Grid
from ..model import Model
from ..protocols import quasi_static_stages
from ..stepping import Stepper
from .base import (Parameter, Run, cell_from, check_interface_width, complete_dataset,
                   numerics_from, numerics_parameters, resolve_parameters)

NAME = "plate-compression"

#: MODEL.md's diffusion of the obstacle field (sets the width of its edge)
OBSTACLE_DIFFUSION = 0.625

PARAMETERS = {p.name: p for p in (
    Parameter("geometry", "plane-strain", choices=("plane-strain",),
              doc="plane-strain: cross-section of a cylinder (axisymmetric: not yet)"),
    Parameter("stiffness_ratio", 1.0, "1", 0.0, None, low_open=True, doc="E_N/E_C"),
    Parameter("nucleus_volume_fraction", 0.125, "1", 0.0, 1.0, low_open=True,
              high_open=True,
              doc="V_N/V_C of the sphere: R_N = R_C (V_N/V_C)^(1/3) in both geometries"),
    Parameter("shape", "sphere", choices=("sphere",),
              doc="round cell (the pancake comes with the axisymmetric geometry)"),
    Parameter("max_compression", 0.1, "1", 0.0, 0.5, low_open=True,
              doc="largest δ/(2R_C)"),
    Parameter("surface_tension", 0.0, "nN/µm", 0.0, None, doc="cortical tension λ_S"),
    Parameter("cytoplasm_modulus", 1.0, "kPa", 0.0, None, low_open=True, doc="E_C"),
    Parameter("friction", 0.004, "nN·s/µm⁴", 0.0, None, low_open=True, doc="ξ"),
    Parameter("grid", 256, "1", 16, 8192, integer=True,
              doc="grid points per side (MODEL.md: 512)"),
    Parameter("dt", 0.01, "s", 0.0, 10.0, low_open=True,
              doc="largest time step (adaptive steps are shorter in fast transients)"),
    Parameter("poisson_ratio", 0.48, "1", -1.0, 0.5, low_open=True, high_open=True,
              doc="ν_C = ν_N"),
    Parameter("excluded_volume", 6.0, "kPa", 0.0, None, low_open=True,
              doc="α of the plates' excluded-volume force"),
    Parameter("cell_radius", 12.5, "µm", 0.0, None, low_open=True, doc="R_C"),
    Parameter("domain_size", 50.0, "µm", 0.0, None, low_open=True, doc="side of the domain"),
    Parameter("interface_width", 0.5, "µm", 0.0, None, low_open=True, doc="w"),
    Parameter("suppression", 0.014, "nN·s/µm⁴", 0.0, None, doc="γ"),
    Parameter("plate_clearance", 1.0, "µm", 0.0, None,
              doc="gap between each plate and the cell at the start"),
    Parameter("plate_step", 0.0, "µm", 0.0, None,
              doc="plate travel per quasi-static step (0: one grid spacing)"),
    Parameter("retract", 0, "1", 0, 1, integer=True,
              doc="1: move the plates back to the start the same way afterwards"),
    Parameter("step_duration", 10.0, "s", 0.0, None, low_open=True,
              doc="longest time of one quasi-static step (each ends at equilibrium)"),
    Parameter("fit_from", 0.02, "1", 0.0, 0.5,
              doc="the law is fitted for δ/(2R_C) >= fit_from"),
    # the equilibrium after each plate step depends on the path of the
    # interface through the transient; resolving it to 3·10⁻⁵ (local error of
    # u per step) keeps the forces within 0.3 % of the dt → 0 limit
    *numerics_parameters(1e-3, "relative force residual that ends each step",
                         error_tolerance=3e-5),
)}

DIAGNOSTIC_UNITS = {
    "plate_position": ("µm", "distance h of each plate's face (φ_o = ½) from the centre"),
    "cell_height": ("µm", "height H of the cell: its ρ = ½ extent along y through x = 0"),
    "upper_plate_force_per_length": ("nN/µm", "force of the cell on the upper plate per "
                                              "length, every step"),
    "mean_displacement": ("µm", "cell-averaged displacement ⟨|u|⟩"),
    "cell_volume": ("µm²", "cell area ∫ρ dΩ (per length)"),
    "stage": ("1", "protocol stage: the quasi-static step (compress 0, 1, …, then retract)"),
}


def plate_compression(**parameters) -> Run:
    """Build the plate-compression run (MODEL.md set-up 4).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list plate-compression``):
        ``geometry``, ``stiffness_ratio`` (E_N/E_C), ``nucleus_volume_fraction``,
        ``shape``, ``max_compression`` (of 2R_C), ``surface_tension`` (λ_S),
        ``cytoplasm_modulus`` (E_C), ``friction`` (ξ), ``grid``, ``dt``, ...

    Raises
    ------
    ValueError
        For unknown names or out-of-range values, an interface width under
        two grid spacings, a cell (with the plates' travel) that does not fit
        the domain, or plates that overlap the cell at the start.
    """
    p = resolve_parameters(NAME, PARAMETERS, parameters)
    grid = Grid.square(p["grid"], p["domain_size"])
    width = p["interface_width"]
    check_interface_width(width, grid, p["grid"], p["domain_size"])
    radius = p["cell_radius"]
    start = radius + p["plate_clearance"]
    margin = 4 * width + 2.0
    if start + margin > p["domain_size"] / 2:
        raise ValueError(
            f"cell_radius = {radius} µm with plate_clearance = {p['plate_clearance']} µm does "
            f"not fit the domain_size = {p['domain_size']} µm with a margin of {margin:g} µm "
            f"for the plates (4 interface_width + 2 µm): need cell_radius + plate_clearance "
            f"<= {p['domain_size'] / 2 - margin:g} µm")
    nucleus_radius = radius * p["nucleus_volume_fraction"] ** (1.0 / 3.0)
    if radius - nucleus_radius < 2 * width:
        raise ValueError(
            f"nucleus_volume_fraction = {p['nucleus_volume_fraction']}: the nucleus "
            f"(R_N = {nucleus_radius:.4g} µm) must lie inside the cell (cell_radius = "
            f"{radius} µm) by 2 interface_width = {2 * width:g} µm")
    step = p["plate_step"] or grid.spacing
    lowest = radius * (1.0 - p["max_compression"])
    count = max(1, math.ceil((start - lowest) / step - 1e-9))
    gaps = [start - step * (i + 1) for i in range(count)]
    gaps[-1] = max(gaps[-1], lowest)
    stages = quasi_static_stages(gaps, p["step_duration"], "compress")
    if p["retract"]:
        stages += quasi_static_stages(gaps[-2::-1] + [start], p["step_duration"], "retract")

    cell = cell_from({**p, "active_stress": 0.0}, thickness=1.0)
    numerics = numerics_from(p)
    geometry = make_geometry(p["geometry"])
    edge = shapes.edge_width(width, OBSTACLE_DIFFUSION, cell.diffusion)
    plates = Plates(grid, start, edge, p["excluded_volume"], cell.saturation)
    forces = [plates]
    if p["surface_tension"] > 0:
        forces.append(CorticalTension(p["surface_tension"], cell.saturation))
    model = Model(grid, cell, geometry, forces, numerics)
    stepper = Stepper(model, numerics)
    rho = shapes.disk(grid, radius, width)
    plates.check_clear(rho, f"plate_clearance = {p['plate_clearance']} µm")
    state = stepper.initial_state(rho, shapes.disk(grid, nucleus_radius, width))
    weight = geometry.volume_weight(grid)

    def plate_force_per_length(s):
        return plates.plate_force(_interface_fields(model, s.rho), weight)

    series = {
        "plate_position": lambda s: plates.half_gap,
        "upper_plate_force_per_length": plate_force_per_length,
        "cell_height": lambda s: diagnostics.cell_height(s.rho, grid),
        "mean_displacement": lambda s: diagnostics.mean_displacement(s.rho, s.displacement,
                                                                     grid, geometry),
        "cell_volume": lambda s: diagnostics.cell_volume(s.rho, grid, geometry),
    }
    t_end = p["step_duration"] * len(stages)
    return Run(NAME, p, model, stepper, state, t_end, True, _postprocess,
               title=f"Plate compression ({p['geometry']}), E_N/E_C = "
                     f"{p['stiffness_ratio']:g}, V_N/V_C = {p['nucleus_volume_fraction']:g}",
               diagnostics=series, diagnostic_units=DIAGNOSTIC_UNITS, stages=stages)


class _RhoFields:
    """What the plates' force needs of the phase fields: ρ and ∇ρ."""

    def __init__(self, rho, grad_rho):
        self.rho, self.grad_rho = rho, grad_rho


def _interface_fields(model, rho):
    """ρ and its spectral gradient (3 FFTs: cheaper than Model.fields)."""
    grid = model.grid
    rho_hat = model.fft.forward(np.ascontiguousarray(rho))
    gradient = np.stack([model.fft.inverse(1j * grid.kx_derivative * rho_hat),
                         model.fft.inverse(1j * grid.ky_derivative * rho_hat)])
    return _RhoFields(rho, gradient)


def _postprocess(run: Run, state, history, elapsed) -> xr.Dataset:
    p = run.parameters
    radius = p["cell_radius"]
    length = 4.0 / 3.0 * radius
    ds = io.field_dataset(state, run.model)
    time = np.asarray(history.time, dtype=float)
    ds = ds.assign_coords(time=("time", time, {"units": "s", "long_name": "time"}))
    stage = np.asarray(history.diagnostics.get("stage", []), dtype=float)
    position = np.asarray(history.diagnostics.get("plate_position", []), dtype=float)
    height = np.asarray(history.diagnostics.get("cell_height", []), dtype=float)
    force = np.asarray(history.diagnostics.get("upper_plate_force_per_length", []),
                       dtype=float)
    ds["upper_plate_force"] = ("time", force * length, {
        "units": "nN", "long_name": "force of the cell on the upper plate, (F/L)·L with "
                                    "L = 4/3 R_C, every step"})
    stages = run.stage_list()
    converged = list(getattr(run, "stage_converged", []))
    ends, names = [], []
    for index, current in enumerate(stages):
        records = np.nonzero(stage == index)[0]
        if records.size:
            ends.append(records[-1])
            names.append(current.name)
    ends = np.asarray(ends, dtype=int)
    loading = np.array([name.startswith("compress") for name in names], dtype=bool)
    scalars = {"cylinder_length": (length, "µm", "L = 4/3 R_C, the length of the cylinder "
                                                 "with the volume of the sphere")}
    if ends.size:
        compression = 1.0 - height[ends] / (2.0 * radius)   # δ/(2R_C), δ = 2R_C − H
        ok = np.array([converged[i] if i < len(converged) else False
                       for i in range(ends.size)], dtype=int)
        for label, mask in (("", loading), ("retraction_", ~loading)):
            if not mask.any():
                continue
            dim = f"{label}compression"
            ds = ds.assign_coords({dim: (dim, compression[mask], {
                "units": "1", "long_name": "compression δ/(2R_C) = 1 − H/(2R_C) at the end of "
                                           f"each {'retraction ' if label else ''}step"})})
            ds = ds.assign_coords({f"{label}plate_face": (dim, position[ends][mask], {
                "units": "µm", "long_name": "distance h of each plate's face from the "
                                            "centre"})})
            ds[f"{label}plate_force"] = (dim, force[ends][mask] * length, {
                "units": "nN", "long_name": "plate force at equilibrium, (F/L)·L"})
            ds[f"{label}plate_force_per_length"] = (dim, force[ends][mask], {
                "units": "nN/µm", "long_name": "plate force per length at equilibrium"})
            ds[f"{label}step_converged"] = (dim, ok[mask], {
                "units": "1", "long_name": "1 if the step ended at equilibrium"})
        delta = 2.0 * radius * compression[loading]
        keep = compression[loading] >= p["fit_from"]
        try:
            fit = fit_cylinder(delta[keep], force[ends][loading][keep], p["poisson_ratio"])
        except (ValueError, RuntimeError) as error:
            ds.attrs["contact_fit"] = f"failed: {error}"
        else:
            ds.attrs["contact_fit"] = ("plane-strain cylinder: δ = a (F/L) ln(B/sqrt(F/L)), "
                                       "E_eff = 4(1 − ν²)/(π a)")
            scalars.update({
                "effective_modulus": (fit["effective_modulus"], "kPa",
                                      "E_eff of the cylinder law fit"),
                "effective_modulus_error": (fit["effective_modulus_error"], "kPa",
                                            "standard error of E_eff"),
                "contact_law_scale": (fit["scale"], "(nN/µm)^½", "B of the cylinder law"),
                "fit_r_squared": (fit["r_squared"], "1", "R² of the fit of δ"),
                "fit_points": (int(keep.sum()), "1", "compression steps in the fit"),
            })
    return complete_dataset(ds, run, history, elapsed, scalars, DIAGNOSTIC_UNITS)
