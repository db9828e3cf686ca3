"""Set-up 2 of docs/model.md: a cell on a rectangular adhesion pattern.

A 30 × 15 µm rectangle with a circular nucleus (R_N = 5 µm, centred or
shifted along x) adheres only through four spots (radius 1.15 µm,
Y0 = 16 nN/µm³) centred on its corners, on a 50 × 25 µm domain. It contracts
(σ0/E_C = 0.4) to mechanical equilibrium: the free edges between the spots
bend inwards into arcs. The dataset holds the final fields,
``stress_trace_centerline(x)`` along y = 0 and the invagination depth of
each edge (:func:`spectralcell.diagnostics.invagination_depths`).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import diagnostics, io, shapes
from ..forces import ElasticFoundation
from ..geometry import PlaneStress
from ..grid import Grid
from ..params import Cell
from ..runner import Run, complete_dataset, time_coordinate
from ..series import Diagnostics
from .spec import (Parameter, SetupSpec, add_cell_diagnostics, check_interface_width,
                   field_parameter, material_parameters, numerics_parameters, table)

NAME = "adhesion-pattern"

PARAMETERS = table(
    Parameter("stiffness_ratio", 1.0, "1", 0.0, 1000.0, low_open=True, doc="E_N/E_C"),
    Parameter("nucleus_shift", 0.0, "µm", None, None,
              doc="shift of the nucleus centre along x (the model: 0 or 1.5 R_N = 7.5 µm)"),
    field_parameter(Cell, "active_stress", default=0.4,
                    doc="σ0 (the model: σ0/E_C = 0.4)"),
    Parameter("grid", 512, "1", 16, 8192, integer=True,
              doc="grid points along x (y has half as many; the model: 1024)"),
    field_parameter(Cell, "interface_width", doc="w"),
    Parameter("cell_width", 30.0, "µm", 0.0, None, low_open=True, doc="initial cell length (x)"),
    Parameter("cell_height", 15.0, "µm", 0.0, None, low_open=True, doc="initial cell height (y)"),
    Parameter("nucleus_radius", 5.0, "µm", 0.0, None, low_open=True, doc="R_N"),
    Parameter("spot_radius", 1.15, "µm", 0.0, None, low_open=True, doc="radius of the spots"),
    Parameter("spot_adhesion", 16.0, "nN/µm³", 0.0, None, low_open=True, doc="Y0 of the spots"),
    Parameter("domain_width", 50.0, "µm", 0.0, None, low_open=True, doc="domain length (x)"),
    Parameter("t_end", 20.0, "s", 0.0, None, low_open=True,
              doc="largest simulated time (the run stops at equilibrium)"),
    *material_parameters(),
    # rotated differences by default: at 512 x 256 the spectral ones do not
    # meet the tolerance before the marched state's instability sets in
    # (docs/validation.md, set-up 2 "again, with today's numerics")
    *numerics_parameters(2e-3, "relative force residual that ends the run", dt=0.01,
                         discretisation="rotated",
                         discretisation_doc="mechanics derivatives: rotated (the set-up's "
                                            "default; it meets the tolerance at 512 x 256, the "
                                            "spectral one does not), fourier or auto"),
)


def _layout(parts):
    """The 2:1 domain; ValueError for a cell or nucleus that does not fit."""
    p = parts.parameters
    if p["grid"] % 2:
        raise ValueError(f"grid = {p['grid']} must be even (the domain has grid/2 points in y)")
    length = p["domain_width"]
    grid = Grid((p["grid"] // 2, p["grid"]), (length / 2, length))
    width = p["interface_width"]
    check_interface_width(width, grid, p["grid"], length, "domain_width")
    half_width, half_height = p["cell_width"] / 2, p["cell_height"] / 2
    margin = 4 * width + p["spot_radius"]
    if half_width + margin > length / 2 or half_height + margin > length / 4:
        raise ValueError(f"cell_width = {p['cell_width']} µm, cell_height = "
                         f"{p['cell_height']} µm do not fit the domain_width × domain_width/2 "
                         f"= {length} × {length / 2} µm domain with a margin of {margin:g} µm "
                         f"(4 interface_width + spot_radius = 4 × {width} + "
                         f"{p['spot_radius']} µm)")
    reach = abs(p["nucleus_shift"]) + p["nucleus_radius"] + 2 * width
    if reach > half_width or p["nucleus_radius"] + 2 * width > half_height:
        raise ValueError(f"nucleus_radius = {p['nucleus_radius']} µm with nucleus_shift = "
                         f"{p['nucleus_shift']} µm: the nucleus must lie inside the cell "
                         f"(cell_width = {p['cell_width']} µm, cell_height = "
                         f"{p['cell_height']} µm) by 2 interface_width = {2 * width:g} µm: "
                         f"|nucleus_shift| + nucleus_radius + 2 interface_width <= "
                         f"cell_width/2 = {half_width:g} µm and nucleus_radius + 2 "
                         f"interface_width <= cell_height/2 = {half_height:g} µm")
    parts.facts["corners"] = shapes.rectangle_vertices(p["cell_width"], p["cell_height"])
    return grid, PlaneStress()


def _forces(parts):
    """The four spots on the corners."""
    p = parts.parameters
    adhesion_width = shapes.edge_width(p["interface_width"], 0.25, parts.cell.diffusion)
    corners = [tuple(c) for c in parts.facts["corners"]]
    return [ElasticFoundation(
        p["spot_adhesion"] * shapes.spots(parts.grid, corners, p["spot_radius"], adhesion_width),
        {"spots": 4, "spot_radius": p["spot_radius"], "adhesion_edge_width": adhesion_width})]


def _initial_fields(parts):
    p, grid, width = parts.parameters, parts.grid, parts.parameters["interface_width"]
    return (shapes.polygon(grid, parts.facts["corners"], width),
            shapes.disk(grid, p["nucleus_radius"], width, center=(p["nucleus_shift"], 0.0)))


def _diagnostics(parts) -> Diagnostics:
    return add_cell_diagnostics(Diagnostics(), parts)


def _title(p) -> str:
    return (f"Cell on a rectangular adhesion pattern, E_N/E_C = {p['stiffness_ratio']:g}, "
            f"nucleus shift {p['nucleus_shift']:g} µm")


def adhesion_pattern(**parameters) -> Run:
    """Build the adhesion-pattern run (set-up 2 of docs/model.md).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list adhesion-pattern``):
        ``stiffness_ratio`` (E_N/E_C), ``nucleus_shift`` (µm along x),
        ``active_stress`` (σ0, kPa), ``grid`` (points along x), ...

    Raises
    ------
    ValueError
        For unknown names or out-of-range values, an interface width under
        two grid spacings, a cell that does not fit the domain, or a nucleus
        that is not inside the cell.
    """
    return SPEC(**parameters)


def _postprocess(run: Run, state, history, elapsed) -> xr.Dataset:
    model, p = run.model, run.parameters
    grid = model.grid
    trace = model.stress_trace(state.rho, state.psi, state.displacement)
    ds = io.field_dataset(state, model, stress_trace=trace)
    ds = time_coordinate(ds, history)
    ds["stress_trace_centerline"] = ("x", diagnostics.centerline(trace, grid), {
        "units": ds["stress_trace"].attrs["units"], "long_name": "tr Σ along y = 0"})
    depths = diagnostics.invagination_depths(state.rho, grid, p["cell_width"] / 2,
                                             p["cell_height"] / 2)
    scalars = {f"invagination_depth_{edge}": (value, "µm", f"largest inward bend of the "
                                              f"{edge} edge from the line between its spots")
               for edge, value in depths.items()}
    return complete_dataset(ds, run, history, elapsed, scalars)


# -- the figure ----------------------------------------------------------------------


def figure(dataset):
    """The standard figure of an adhesion-pattern result: tr Σ/(σ0 d) on the
    rectangular pattern with the spots, and tr Σ/(σ0 d) along y = 0 below it
    on the same x axis, with the invagination depths.

    Parameters
    ----------
    dataset : xarray.Dataset
        The set-up's result (or its netCDF file read back).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: the map above, the centre line below.
    """
    from .. import plot

    plt = plot.pyplot()
    p = plot.setup_parameters(dataset)["setup"]
    scale = plot.stress_scale(dataset)
    fig, axes = plt.subplots(2, 1, figsize=(8, 7.2), constrained_layout=True,
                             height_ratios=(1.25, 1))
    limits = plot.clipped_limits(dataset["stress_trace"].values / (scale or 1.0))
    plot.field_map(dataset, "stress_trace", ax=axes[0], scale=scale, limits=limits,
                   scale_label="tr Σ / (σ0 d)" if scale else None)
    plot.draw_spots(axes[0], shapes.rectangle_vertices(p["cell_width"], p["cell_height"]),
                    p["spot_radius"])   # on the corners, as the set-up puts them
    axes[0].axhline(0.0, color="0.3", lw=0.6, ls=":")
    axes[0].set_title("tr Σ with the ρ = ½ (solid) and ψ = ½ (dashed) contours; spots "
                      "green, colours clipped at the spots", fontsize=9)
    ax = axes[1]
    centerline = dataset["stress_trace_centerline"]
    ax.plot(dataset["x"].values, centerline.values / (scale or 1.0), color="tab:red")
    shift, radius = p.get("nucleus_shift", 0.0), p.get("nucleus_radius", 0.0)
    ax.axvspan(shift - radius, shift + radius, color="0.9", zorder=0, label="initial nucleus")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlim(axes[0].get_xlim())
    ax.set_xlabel(plot.label(dataset["x"]))
    ax.set_ylabel("tr Σ / (σ0 d) along y = 0" if scale else plot.label(centerline))
    depths = {edge: float(dataset[f"invagination_depth_{edge}"])
              for edge in ("top", "bottom", "left", "right")
              if f"invagination_depth_{edge}" in dataset}
    if depths:
        ax.set_title("invagination depths: " + ", ".join(f"{edge} {value:.3g} µm"
                                                         for edge, value in depths.items()),
                     fontsize=9)
    ax.legend(fontsize=8)
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


SPEC = SetupSpec(
    name=NAME,
    summary="set-up 2 of the model: rectangle on four corner spots; invaginated arcs, tr Σ "
            "along y = 0",
    parameters=PARAMETERS, layout=_layout, forces=_forces, initial_fields=_initial_fields,
    diagnostics=_diagnostics, postprocess=_postprocess, title=_title,
    figure=figure)
