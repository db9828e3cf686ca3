"""Set-up 3 of docs/model.md: failure of a focal adhesion.

A regular hexagon (edge 17.5 µm) with a nucleus (R_N = 6.65 µm,
V_N/V_C ≈ 0.17) adheres only through six spots (radius 1.25 µm,
Y0 = 16 nN/µm³) centred on its corners. It contracts (σ0/E_C = 0.4) to
mechanical equilibrium; then the right-most spot is removed (a
:class:`~spectralcell.protocols.ReplaceAdhesion` at the start of the second
stage, t = 0 of the relaxation) and the cell relaxes to a new equilibrium.
The cell-averaged displacement ⟨|u|⟩ = ∫ρ|u| dΩ/∫ρ dΩ, relative to its
value at the removal, is fitted to the Kelvin–Voigt law
u_max[1 − exp(−t/τ_R)] (:func:`spectralcell.fits.fit_kelvin_voigt`), on a
uniform grid of 201 times from the removal until the change first reaches
99 % of its final value (linear interpolation of the records), so that the
fit depends neither on how the steps were spaced nor on when the
equilibrium test ended the run.

The nucleus' mean stress is recorded every step, of the full stress
(``nucleus_mean_stress``, ⟨½tr Σ⟩_ψ) and of its elastic part σ = Σ − Σ_act
(``nucleus_elastic_mean_stress``); the source's readings are their relative
drops from the contracted equilibrium before the removal to the end of the
relaxation, (before − after)/|before|: ``nucleus_stress_drop`` and
``nucleus_elastic_stress_drop`` (docs/model.md, "The source's readings").
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import energetics, io, shapes
from ..fits import fit_kelvin_voigt
from ..forces import ElasticFoundation
from ..geometry import PlaneStress
from ..grid import Grid
from ..params import Cell
from ..protocols import ReplaceAdhesion, Stage
from ..runner import Run, complete_dataset, time_coordinate
from ..series import Diagnostics
from .spec import (Parameter, SetupSpec, add_cell_diagnostics, check_interface_width,
                   field_parameter, material_parameters, numerics_parameters, table)

NAME = "adhesion-failure"

PARAMETERS = table(
    Parameter("stiffness_ratio", 10.0, "1", 0.0, 1000.0, low_open=True, doc="E_N/E_C"),
    Parameter("grid", 256, "1", 16, 8192, integer=True,
              doc="grid points per side (the model: 512)"),
    field_parameter(Cell, "active_stress", default=0.4, doc="σ0 (the model: σ0/E_C = 0.4)"),
    field_parameter(Cell, "interface_width", doc="w"),
    Parameter("hexagon_edge", 17.5, "µm", 0.0, None, low_open=True,
              doc="edge (= circumradius) of the hexagon"),
    Parameter("nucleus_radius", 6.65, "µm", 0.0, None, low_open=True, doc="R_N"),
    Parameter("spot_radius", 1.25, "µm", 0.0, None, low_open=True,
              doc="radius of the adhesion spots at the corners"),
    Parameter("spot_adhesion", 16.0, "nN/µm³", 0.0, None, low_open=True, doc="Y0 of the spots"),
    Parameter("domain_size", 50.0, "µm", 0.0, None, low_open=True, doc="side of the domain"),
    Parameter("contraction_duration", 20.0, "s", 0.0, None, low_open=True,
              doc="longest time of the contraction stage (it ends at equilibrium)"),
    Parameter("relaxation_duration", 20.0, "s", 0.0, None, low_open=True,
              doc="longest time of the relaxation after the removal (ends at equilibrium)"),
    *material_parameters(),
    *numerics_parameters(1e-3, "relative force residual that ends each stage", dt=0.01),
)


def spot_centers(edge):
    """The corners of the hexagon, the first (index 0) the right-most."""
    return [tuple(c) for c in shapes.regular_polygon_vertices(6, edge)]


def _layout(parts):
    """The square domain; ValueError for a hexagon or nucleus that does not fit."""
    p = parts.parameters
    grid = Grid.square(p["grid"], p["domain_size"])
    width = p["interface_width"]
    check_interface_width(width, grid, p["grid"], p["domain_size"])
    edge = p["hexagon_edge"]
    margin = 4 * width + p["spot_radius"]
    if edge + margin > p["domain_size"] / 2:
        raise ValueError(f"hexagon_edge = {edge} µm does not fit the domain_size = "
                         f"{p['domain_size']} µm with a margin of {margin:g} µm (4 "
                         f"interface_width + spot_radius = 4 × {width} + {p['spot_radius']} "
                         f"µm): need hexagon_edge <= {p['domain_size'] / 2 - margin:g} µm")
    inradius = edge * np.sqrt(3) / 2
    if p["nucleus_radius"] + 2 * width > inradius:
        raise ValueError(f"nucleus_radius = {p['nucleus_radius']} µm: the nucleus must lie "
                         f"inside the hexagon (hexagon_edge = {edge} µm, inradius "
                         f"{inradius:.4g} µm) by 2 interface_width = {2 * width:g} µm, "
                         f"nucleus_radius <= {inradius - 2 * width:.4g} µm")
    return grid, PlaneStress()


def _spot_adhesion(parts, centers):
    """Y(x) of spots at ``centers`` and its description."""
    p = parts.parameters
    adhesion_width = shapes.edge_width(p["interface_width"], 0.25, parts.cell.diffusion)
    field = p["spot_adhesion"] * shapes.spots(parts.grid, centers, p["spot_radius"],
                                              adhesion_width)
    return field, {"spots": len(centers), "spot_radius": p["spot_radius"],
                   "adhesion_edge_width": adhesion_width}


def _forces(parts):
    """The six spots on the corners."""
    return [ElasticFoundation(*_spot_adhesion(parts, spot_centers(parts.parameters[
        "hexagon_edge"])))]


def _initial_fields(parts):
    p, grid, width = parts.parameters, parts.grid, parts.parameters["interface_width"]
    vertices = shapes.regular_polygon_vertices(6, p["hexagon_edge"])
    return (shapes.polygon(grid, vertices, width),
            shapes.disk(grid, p["nucleus_radius"], width))


def _stages(parts):
    """Contraction, then the right-most spot fails and the cell relaxes."""
    p = parts.parameters
    centers = spot_centers(p["hexagon_edge"])
    field, description = _spot_adhesion(parts, centers[1:])
    description = {"spots": description["spots"], "removed_spot": list(centers[0]),
                   "spot_radius": description["spot_radius"],
                   "adhesion_edge_width": description["adhesion_edge_width"]}
    removal = ReplaceAdhesion(field, description)
    return (Stage("contraction", p["contraction_duration"]),
            Stage("relaxation", p["relaxation_duration"], changes=(removal,)))


def _diagnostics(parts) -> Diagnostics:
    """⟨|u|⟩, the area, and the nucleus-averaged mean stress of the full
    stress Σ and of its elastic part σ = Σ − Σ_act, every step."""
    model = parts.model
    last = {}

    def traces(s):
        """(tr Σ, tr σ) of the state, computed once for both series."""
        if last.get("state") is not s:
            last.update(state=s, traces=energetics.stress_traces(model, s.rho, s.psi,
                                                                 s.displacement))
        return last["traces"]

    def nucleus_mean_stress(s):
        return float(np.sum(s.psi * 0.5 * traces(s)[0]) / np.sum(s.psi))

    def nucleus_elastic_mean_stress(s):
        return float(np.sum(s.psi * 0.5 * traces(s)[1]) / np.sum(s.psi))

    table = add_cell_diagnostics(Diagnostics(), parts)
    table.add("nucleus_mean_stress", nucleus_mean_stress,
              "nN/µm", "nucleus-averaged mean stress ∫ψ ½tr Σ dΩ/∫ψ dΩ")
    table.add("nucleus_elastic_mean_stress", nucleus_elastic_mean_stress,
              "nN/µm", "nucleus-averaged mean stress of the elastic part σ = Σ − Σ_act, "
                       "∫ψ ½tr σ dΩ/∫ψ dΩ")
    return table


def _title(p) -> str:
    return (f"Failure of a focal adhesion, E_N/E_C = {p['stiffness_ratio']:g}, "
            f"ξ = {p['friction']:g} nN·s/µm³")


def adhesion_failure(**parameters) -> Run:
    """Build the adhesion-failure run (set-up 3 of docs/model.md).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list adhesion-failure``):
        ``friction`` (ξ), ``stiffness_ratio`` (E_N/E_C), ``grid``, ``dt``, ...

    Raises
    ------
    ValueError
        For unknown names or out-of-range values, an interface width under
        two grid spacings, a hexagon that does not fit the domain, or a
        nucleus that is not inside the hexagon.
    """
    return SPEC(**parameters)


def stress_drop(before: float, after: float) -> float:
    """The relative drop (before − after)/|before| of a mean stress:
    positive when it falls (less tension or more compression), dimensionless."""
    return (before - after) / abs(before) if before != 0 else np.nan


def _stress_drops(total_before, total_after, elastic_before, elastic_after) -> dict:
    """The source's readings of set-up 3 (docs/model.md, "The source's readings"):
    the relative drops of the nucleus' mean stress from the contracted
    equilibrium before the removal to the end of the relaxation, of the full
    stress Σ and of its elastic part σ = Σ − Σ_act."""
    when = ("from the contracted equilibrium before the removal of the spot to the end of "
            "the relaxation (its equilibrium), (before − after)/|before|, positive when it "
            "falls")
    return {
        "nucleus_stress_drop": (stress_drop(total_before, total_after), "1",
                                f"relative drop of the nucleus' mean stress ⟨½tr Σ⟩_ψ (full "
                                f"Σ, active part included) {when}"),
        "nucleus_elastic_stress_drop": (stress_drop(elastic_before, elastic_after), "1",
                                        f"relative drop of the nucleus' elastic mean stress "
                                        f"⟨½tr σ⟩_ψ, σ = Σ − Σ_act (without the active part) "
                                        f"{when}"),
    }


def _postprocess(run: Run, state, history, elapsed) -> xr.Dataset:
    model = run.model
    ds = io.field_dataset(state, model)
    time = np.asarray(history.time)
    ds = time_coordinate(ds, history)
    starts = list(getattr(run, "stage_starts", []))
    mean = np.asarray(history.diagnostics.get("mean_displacement", []), dtype=float)
    stress = np.asarray(history.diagnostics.get("nucleus_mean_stress", []), dtype=float)
    stage = np.asarray(history.diagnostics.get("stage", []), dtype=float)
    scalars = {}
    if len(starts) > 1 and np.any(stage == 0) and np.any(stage == 1):
        removal = starts[1]
        at_removal = mean[stage == 0][-1]          # the contracted equilibrium
        stress_at_removal = stress[stage == 0][-1]
        change = mean - at_removal
        ds["mean_displacement_change"] = ("time", change, {
            "units": "µm", "long_name": "⟨|u|⟩ minus its value at the removal of the spot"})
        after = stage == 1
        t_relax = np.concatenate([[0.0], time[after] - removal])
        u_relax = np.concatenate([[0.0], change[after]])
        scalars["removal_time"] = (removal, "s", "time at which the spot was removed")
        scalars["nucleus_mean_stress_change"] = (
            stress[-1] - stress_at_removal, "nN/µm",
            "change of the nucleus-averaged mean stress from the removal to the end")
        elastic = np.asarray(history.diagnostics.get("nucleus_elastic_mean_stress", []),
                             dtype=float)
        scalars.update(_stress_drops(stress_at_removal, stress[-1], elastic[stage == 0][-1],
                                     elastic[-1]))
        # fit on a uniform time grid up to 99 % of the final change: the
        # records are dense where the steps are short (a fit on them would
        # weight the early relaxation more the more adaptive the stepping),
        # and the run ends when the equilibrium test is met, which depends
        # on the step; the window is set by the curve instead
        reached = np.nonzero(np.abs(u_relax) >= 0.99 * abs(u_relax[-1]))[0]
        window = t_relax[reached[0]] if reached.size and reached[0] >= 3 else t_relax[-1]
        uniform = np.linspace(0.0, window, 201)
        try:
            fit = fit_kelvin_voigt(uniform, np.interp(uniform, t_relax, u_relax))
        except (ValueError, RuntimeError) as error:
            ds.attrs["kelvin_voigt_fit"] = f"failed: {error}"
        else:
            scalars["relaxation_time"] = (fit["relaxation_time"], "s",
                                          "τ_R of the Kelvin–Voigt fit u_max[1 − exp(−t/τ_R)]")
            scalars["relaxation_time_error"] = (fit["relaxation_time_error"], "s",
                                                "standard error of τ_R")
            scalars["plateau"] = (fit["plateau"], "µm", "u_max of the Kelvin–Voigt fit")
            scalars["plateau_error"] = (fit["plateau_error"], "µm", "standard error of u_max")
            scalars["fit_r_squared"] = (fit["r_squared"], "1",
                                        "coefficient of determination of the fit")
            scalars["fit_window"] = (window, "s", "the fit covers [0, fit_window] after the "
                                                  "removal (99 % of the final change)")
    return complete_dataset(ds, run, history, elapsed, scalars)


# -- the figure ----------------------------------------------------------------------


def relaxation_curve(dataset, ax=None):
    """The adhesion-failure relaxation: ⟨|u|⟩ − ⟨|u|⟩(removal) against the time
    since the removal of the spot, with its Kelvin–Voigt fit
    u_max[1 − exp(−t/τ_R)] (``plateau``, ``relaxation_time``) and the fit
    window."""
    from .. import plot
    from ..fits import kelvin_voigt

    plt = plot.pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    change = dataset["mean_displacement_change"]
    removal = float(dataset["removal_time"]) if "removal_time" in dataset else 0.0
    time = dataset["time"].values
    after = (dataset["stage"].values == 1) if "stage" in dataset else time > removal
    since = np.concatenate([[0.0], time[after] - removal])
    values = np.concatenate([[0.0], change.values[after]])
    ax.plot(since, values, "-", lw=1.8, label="simulation")
    if "relaxation_time" in dataset and "plateau" in dataset:
        tau, plateau = float(dataset["relaxation_time"]), float(dataset["plateau"])
        fine = np.linspace(0.0, since.max(), 200)
        fit_label = f"Kelvin–Voigt fit: τ_R = {tau:.3g} s, u_max = {plateau:.3g} µm"
        if "fit_r_squared" in dataset:
            fit_label += f", R² = {float(dataset['fit_r_squared']):.4f}"
        ax.plot(fine, kelvin_voigt(fine, plateau, tau), "k--", lw=1, label=fit_label)
        if "fit_window" in dataset:
            ax.axvline(float(dataset["fit_window"]), color="0.6", lw=0.8, ls=":",
                       label="end of the fit window")
    ax.set_xlabel(f"time since the removal (t = {removal:.3g} s) [s]")
    ax.set_ylabel(f"⟨|u|⟩ − ⟨|u|⟩ at the removal [{change.attrs.get('units', 'µm')}]")
    ax.legend(fontsize=8, loc="lower right")
    return ax


def figure(dataset):
    """The standard figure of an adhesion-failure result: the relaxed cell
    (tr Σ/(σ0 d), the spots, the removed one dotted, the ρ = ½ contour at the
    removal blue dotted) and the relaxation with its Kelvin–Voigt fit
    (:func:`relaxation_curve`).

    Parameters
    ----------
    dataset : xarray.Dataset
        The set-up's result (or its netCDF file read back).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: the relaxed cell and the relaxation curve.
    """
    from .. import plot

    plt = plot.pyplot()
    p = plot.setup_parameters(dataset)["setup"]
    scale = plot.stress_scale(dataset)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True,
                             width_ratios=(1, 1.1))
    ax = axes[0]
    limits = plot.clipped_limits(dataset["stress_trace"].values / (scale or 1.0))
    plot.field_map(dataset, "stress_trace", ax=ax, scale=scale, limits=limits,
                   scale_label="tr Σ / (σ0 d)" if scale else None)
    edge = p["hexagon_edge"]
    plot.draw_spots(ax, spot_centers(edge), p["spot_radius"], 
                    removed=(0,))   # the first is removed
    title = f"relaxed, t = {float(dataset['time'][-1]):.3g} s"
    if "removal_time" in dataset and dataset.sizes.get("snapshot", 0):
        removal = float(dataset["removal_time"])
        times = dataset["snapshot_time"].values
        index = int(np.argmin(np.abs(times - removal)))
        before = dataset["rho_snapshot"].isel(snapshot=index).values
        ax.contour(dataset["x"].values, dataset["y"].values, before, levels=[0.5],
               colors="tab:blue", linewidths=1.0, linestyles=":")
        title += f"; blue dotted: ρ = ½ at the removal (t = {times[index]:.3g} s)"
    plot.zoom(ax, edge + 3 * p["spot_radius"])
    ax.set_title(title, fontsize=9)
    if "mean_displacement_change" in dataset:
        relaxation_curve(dataset, ax=axes[1])
        axes[1].set_title("relaxation after the removal of the right-most spot (dotted)",
                          fontsize=9)
    else:
        plot.time_series(dataset, "mean_displacement", ax=axes[1])
        axes[1].set_title("no relaxation stage recorded", fontsize=9)
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


def variable_axes(dataset, name, ax):
    """Draw the variable ``name`` of a result on ``ax`` the set-up's own way:
    ``mean_displacement_change`` as the relaxation with its fit
    (:func:`relaxation_curve`). None for the variables the set-up has no
    drawing of its own for (:func:`spectralcell.plot.variable_figure` then
    draws them generically)."""
    if name == "mean_displacement_change" and "relaxation_time" in dataset:
        return relaxation_curve(dataset, ax=ax)
    return None


SPEC = SetupSpec(
    name=NAME,
    summary="set-up 3 of the model: hexagon on six adhesion spots; one spot fails, "
            "Kelvin–Voigt relaxation",
    parameters=PARAMETERS, layout=_layout, forces=_forces, initial_fields=_initial_fields,
    stages=_stages, diagnostics=_diagnostics, postprocess=_postprocess, title=_title,
    stage_long_name="protocol stage: 0 contraction, 1 relaxation after the removal",
    figure=figure)
