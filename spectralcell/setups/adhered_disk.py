"""Set-up 1 of docs/model.md: an adhered, contracting disk with a concentric nucleus.

Plane stress, d = 1 µm, ν = 0.5, E_C = 1 kPa, σ0 = 1 kPa, Y0 = 0.8 nN/µm³,
R_C = 12.5 µm on a 50 µm periodic square. The cell contracts until
mechanical equilibrium; the result is compared with the analytic solution of
:mod:`spectralcell.analytic` evaluated on the equilibrium domain (radii of
the ρ = ½ and ψ = ½ contours), where the diffuse-interface model is linear
elasticity.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import diagnostics, io, shapes
from ..analytic import AdheredDisk
from ..forces import ElasticFoundation
from ..geometry import PlaneStress
from ..grid import Grid
from ..params import Cell
from ..runner import Run, complete_dataset, time_coordinate
from ..series import Diagnostics
from .spec import (Parameter, SetupSpec, add_cell_diagnostics, cell_from, check_interface_width,
                   field_parameter, material_parameters, numerics_parameters, table)

NAME = "adhered-disk"

PARAMETERS = table(
    Parameter("stiffness_ratio", 10.0, "1", 0.0, 1000.0, low_open=True, doc="E_N/E_C"),
    Parameter("nucleus_radius_ratio", 0.5, "1", 0.0, 1.0, low_open=True, high_open=True,
              doc="R_N/R_C"),
    Parameter("ring_radius_ratio", 0.0, "1", 0.0, 1.0, high_open=True,
              doc="R_Y/R_C: adhesion only for r >= R_Y (0: homogeneous adhesion)"),
    field_parameter(Cell, "nucleus_contraction", name="f", doc="nucleus contraction fraction"),
    field_parameter(Cell, "active_stress"),
    field_parameter(Cell, "interface_width", doc="w"),
    Parameter("grid", 256, "1", 16, 8192, integer=True, doc="grid points per side"),
    Parameter("cell_radius", 12.5, "µm", 0.0, None, low_open=True, doc="R_C"),
    Parameter("domain_size", 50.0, "µm", 0.0, None, low_open=True, doc="side of the domain"),
    Parameter("adhesion", 0.8, "nN/µm³", 0.0, None, doc="Y0"),
    Parameter("t_end", 20.0, "s", 0.0, None, low_open=True,
              doc="largest simulated time (the run stops at equilibrium)"),
    *material_parameters(),
    *numerics_parameters(2e-3, "relative force residual that ends the run", dt=0.01,
                         dt_doc="largest time step (adaptive steps are shorter in the "
                                "transient)"),
    Parameter("stop_at_equilibrium", 1, "1", 0, 1, integer=True,
              doc="1: end the run at mechanical equilibrium; 0: run to t_end"),
)


def _layout(parts):
    """The square domain; ValueError for a cell or nucleus that does not fit."""
    p = parts.parameters
    grid = Grid.square(p["grid"], p["domain_size"])
    width = p["interface_width"]
    check_interface_width(width, grid, p["grid"], p["domain_size"])
    radius = p["cell_radius"]
    margin = 4 * width + 2.0
    if radius + margin > p["domain_size"] / 2:
        raise ValueError(
            f"cell_radius = {radius} µm does not fit the domain_size = {p['domain_size']} µm "
            f"with a margin of {margin:g} µm (4 interface_width + 2 µm, interface_width = "
            f"{width} µm): need cell_radius <= {p['domain_size'] / 2 - margin:g} µm")
    nucleus_radius = p["nucleus_radius_ratio"] * radius
    if radius - nucleus_radius < 2 * width:
        raise ValueError(
            f"nucleus_radius_ratio = {p['nucleus_radius_ratio']} puts the nucleus edge "
            f"({nucleus_radius:g} µm) within 2 interface_width = {2 * width:g} µm of the "
            f"cell edge (cell_radius = {radius:g} µm): the nucleus must lie inside the cell, "
            f"nucleus_radius_ratio <= {1 - 2 * width / radius:.4g}")
    parts.facts["nucleus_radius"] = nucleus_radius
    return grid, PlaneStress()


def _cell(p):
    return cell_from(p, nucleus_contraction=p["f"])


def _forces(parts):
    """The elastic foundation: homogeneous, or a ring outside r = R_Y."""
    p, grid = parts.parameters, parts.grid
    ring_radius = p["ring_radius_ratio"] * p["cell_radius"]
    if ring_radius <= 0:
        return [ElasticFoundation(p["adhesion"])]
    adhesion_width = shapes.edge_width(p["interface_width"], 0.25, parts.cell.diffusion)
    field = p["adhesion"] * shapes.tanh_profile(shapes.radial_distance(grid) - ring_radius,
                                                adhesion_width)
    return [ElasticFoundation(field, {"ring_radius": ring_radius,
                                      "adhesion_edge_width": adhesion_width})]


def _initial_fields(parts):
    p, grid = parts.parameters, parts.grid
    width = p["interface_width"]
    return (shapes.disk(grid, p["cell_radius"], width),
            shapes.disk(grid, parts.facts["nucleus_radius"], width))


def _diagnostics(parts) -> Diagnostics:
    grid, geometry = parts.grid, parts.geometry
    table = Diagnostics()
    table.add("edge_radius", lambda s: diagnostics.edge_radius(s.rho, grid),
              "µm", "radius of the ρ = ½ contour along +x")
    table.add("edge_displacement",
              lambda s: diagnostics.edge_displacement(s.rho, s.displacement, grid),
              "µm", "u_r at the ρ = ½ contour along +x")
    table.add("nucleus_radius", lambda s: diagnostics.edge_radius(s.psi, grid),
              "µm", "radius of the ψ = ½ contour along +x")
    add_cell_diagnostics(table, parts)
    table.add("nucleus_volume", lambda s: diagnostics.cell_volume(s.psi, grid, geometry),
              "µm²", "nucleus area ∫ψ dΩ")
    return table


def _title(p) -> str:
    return (f"Adhered disk, E_N/E_C = {p['stiffness_ratio']:g}, R_N/R_C = "
            f"{p['nucleus_radius_ratio']:g}, R_Y/R_C = {p['ring_radius_ratio']:g}, "
            f"f = {p['f']:g}")


def adhered_disk(**parameters) -> Run:
    """Build the adhered-disk run (set-up 1a, b, c of docs/model.md).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list`` prints them with units
        and ranges): ``stiffness_ratio`` (E_N/E_C), ``nucleus_radius_ratio``
        (R_N/R_C), ``ring_radius_ratio`` (R_Y/R_C; 0 = homogeneous
        adhesion), ``f``, ``active_stress`` (σ0, kPa), ``interface_width``
        (w, µm), ``grid``, ``dt`` (s), ...

    Returns
    -------
    Run
        ``run.execute()`` integrates to equilibrium and returns the dataset.

    Raises
    ------
    ValueError
        For unknown names, out-of-range values, an interface width under two
        grid spacings, a cell that does not fit the domain, or a nucleus that
        is not inside the cell.
    """
    return SPEC(**parameters)


def analytic_solution(parameters: dict, cell_radius: float, nucleus_radius: float) -> AdheredDisk:
    """The analytic disk for a run's parameters on a domain of the given radii."""
    p = parameters
    return AdheredDisk(cell_radius=cell_radius, nucleus_radius=nucleus_radius,
                       cytoplasm_modulus=p["cytoplasm_modulus"],
                       nucleus_modulus=p["cytoplasm_modulus"] * p["stiffness_ratio"],
                       cytoplasm_poisson=p["poisson_ratio"], nucleus_poisson=p["poisson_ratio"],
                       adhesion=p["adhesion"], active_stress=p["active_stress"], f=p["f"],
                       ring_radius=p["ring_radius_ratio"] * p["cell_radius"])


def _postprocess(run: Run, state, history, elapsed) -> xr.Dataset:
    model, p = run.model, run.parameters
    grid = model.grid
    ds = io.field_dataset(state, model)
    profile = diagnostics.radial_profile(state.rho, state.psi, state.displacement, grid)
    r_c = diagnostics.edge_radius(state.rho, grid)
    r_n = diagnostics.edge_radius(state.psi, grid)
    exact = analytic_solution(p, r_c, r_n)
    radius = profile["radius"]
    u_sim = diagnostics.edge_displacement(state.rho, state.displacement, grid)
    u_exact = exact.edge_displacement
    length = {"units": "µm"}
    ds = ds.assign_coords(radius=("radius", radius, {"units": "µm",
                                                     "long_name": "distance from the centre along +x"}))
    ds = time_coordinate(ds, history)
    ds["u_r_profile"] = ("radius", profile["u_r"],
                         {**length, "long_name": "radial displacement along +x (simulation)"})
    ds["u_r_analytic"] = ("radius", exact.displacement(np.minimum(radius, np.inf)), {
        **length, "long_name": "radial displacement of the analytic disk on the equilibrium "
                               "domain (NaN outside r_C)"})
    ds["rho_profile"] = ("radius", profile["rho"], {"units": "1", "long_name": "ρ along +x"})
    ds["psi_profile"] = ("radius", profile["psi"], {"units": "1", "long_name": "ψ along +x"})
    ds["stress_trace_analytic"] = ("radius", exact.stress_trace(radius), {
        "units": "nN/µm", "long_name": "analytic tr Σ on the equilibrium domain"})
    scalars = {
        "equilibrium_cell_radius": (r_c, "µm", "r_C: radius of the ρ = ½ contour at equilibrium"),
        "equilibrium_nucleus_radius": (r_n, "µm", "r_N: radius of the ψ = ½ contour"),
        "edge_displacement_simulated": (u_sim, "µm", "u_r at r_C (simulation)"),
        "edge_displacement_analytic": (u_exact, "µm", "u_r(r_C) of the analytic disk of radius r_C"),
        "edge_displacement_error": ((u_sim - u_exact) / abs(u_exact) if u_exact else np.nan, "1",
                                    "relative error of the edge displacement"),
    }
    return complete_dataset(ds, run, history, elapsed, scalars)


# -- the figure ----------------------------------------------------------------------


def figure(dataset):
    """The standard figure of an adhered-disk result, three panels: u_r/r_C
    against r/r_C inside the cell (r <= r_C, simulation and analytic; r_C the
    equilibrium radius, R_C the initial one), the phase-field profiles, and
    the tr Σ/(σ0 d) map (sequential: tr Σ is one-signed) with the ρ = ½ and
    ψ = ½ contours.

    Parameters
    ----------
    dataset : xarray.Dataset
        The set-up's result (or its netCDF file read back).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .. import plot

    plt = plot.pyplot()
    p = plot.setup_parameters(dataset)["setup"]
    r_c = float(dataset["equilibrium_cell_radius"])
    radius = dataset["radius"].values
    inside = np.where(radius <= r_c, 1.0, np.nan)   # u_r is the cell's: drawn for r <= r_C
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.9), constrained_layout=True)
    ax = axes[0]
    ax.plot(radius / r_c, inside * dataset["u_r_profile"].values / r_c, label="simulation")
    ax.plot(radius / r_c, inside * dataset["u_r_analytic"].values / r_c, "k--",
            label="analytic disk of radius r_C")
    ax.set_xlim(0, 1.0)
    ax.set_xlabel("r / r_C")
    ax.set_ylabel("u_r / r_C")
    error = float(dataset["edge_displacement_error"])
    ax.set_title(f"u_r(r_C): error {100 * error:+.2f} % (r_C = {r_c:.3g} µm, "
                 f"R_C = {p['cell_radius']:.3g} µm)", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(radius / r_c, dataset["rho_profile"].values, label="ρ")
    ax.plot(radius / r_c, dataset["psi_profile"].values, label="ψ")
    ax.axvline(1.0, color="0.6", lw=0.8)
    ax.set_xlim(0, 1.5)
    ax.set_xlabel("r / r_C")
    ax.set_ylabel("phase field")
    ax.legend(fontsize=8)
    sigma_d = plot.stress_scale(dataset)
    plot.field_map(dataset, "stress_trace", ax=axes[2], scale=sigma_d,
                   scale_label="tr Σ / (σ0 d)" if sigma_d else "tr Σ [nN/µm]")
    plot.zoom(axes[2], 1.3 * p["cell_radius"])
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


SPEC = SetupSpec(
    name=NAME,
    # the displacement grows about in proportion: static steps reach the
    # marched edge displacement (0.03 % at 256², tests/test_rotated.py) with
    # the half-radius nucleus, 1.75 % apart with R_N/R_C = 0.75, and another
    # rho = 1/2 contour (docs/validation.md, "Set-up 1 with rotated
    # differences and static steps")
    static_equilibrium=True,
    interface_models=("seed", "second-order"),
    summary="set-up 1 of the model: adhered contracting disk with a nucleus vs the analytic "
            "Bessel solution",
    parameters=PARAMETERS, layout=_layout, cell=_cell, forces=_forces,
    initial_fields=_initial_fields, diagnostics=_diagnostics, postprocess=_postprocess,
    title=_title, until_equilibrium=lambda p: bool(p["stop_at_equilibrium"]),
    figure=figure)
