"""The standard figure of set-up 7 (:mod:`spectralcell.setups.micropipette`):
ρ on the physical half-plane with the pipette's walls, the bead and the ρ = ½
contour at the end of each stage, and the aspiration length against time."""

from __future__ import annotations

import numpy as np


def _stage_end_snapshots(dataset):
    """``[(stage name, snapshot index)]`` of the snapshots at the end of each
    protocol stage (a snapshot whose time is the stage's last record)."""
    if "snapshot_time" not in dataset.variables or "stage" not in dataset \
            or not dataset.sizes.get("time", 0):
        return []
    names = [n.strip() for n in str(dataset["stage"].attrs.get("stage_names", "")).split(";")
             if n.strip()]
    times, stage = dataset["time"].values, dataset["stage"].values
    shots = np.asarray(dataset["snapshot_time"].values, dtype=float)
    out = []
    for index in range(int(np.nanmax(stage)) + 1):
        records = np.nonzero(stage == index)[0]
        if not records.size or not shots.size:
            continue
        end = times[records[-1]]
        nearest = int(np.argmin(np.abs(shots - end)))
        if abs(shots[nearest] - end) <= 1e-9 * max(1.0, abs(end)):
            out.append((names[index] if index < len(names) else f"stage {index}", nearest))
    return out


def pipette_map(dataset, ax=None, colorbar=True, legend=True):
    """ρ of a micropipette result on the physical half-plane r ≥ 0 at the
    end, the pipette's walls (grey), and the ρ = ½ contours at the end of
    each stage (before the suction, during it, at equilibrium); the ψ = ½
    contour at the end dashed."""
    from matplotlib.patches import Circle, Rectangle

    from .. import plot

    plt = plot.pyplot()

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5.2), constrained_layout=True)
    p = plot.setup_parameters(dataset)["setup"]
    r, z = dataset["r"].values, dataset["z"].values
    mesh = ax.pcolormesh(r, z, dataset["rho"].values, shading="auto", cmap="Greys",
                         vmin=0, vmax=1, alpha=0.35)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=plot.label(dataset["rho"]))
    radius, mouth = float(dataset["pipette_radius"]), float(dataset["mouth_height"])
    top = float(dataset["pipette_top_height"])
    ax.add_patch(Rectangle((radius, mouth), p.get("wall_thickness", 2.5), top - mouth,
                           color="0.45", zorder=3, label="pipette wall"))
    bead = plot.setup_parameters(dataset).get("forces", {}).get("bead_adhesion", {})
    if "bead_center" in bead and "bead_radius" in bead:
        ax.add_patch(Circle((0.0, bead["bead_center"]), bead["bead_radius"], color="0.7",
                            zorder=2, label="bead"))
    colours = iter(("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"))
    for name, index in _stage_end_snapshots(dataset):
        rho = dataset["rho_snapshot"].isel(snapshot=index).values
        colour = next(colours, "k")
        ax.contour(r, z, rho, levels=[0.5], colors=[colour], linewidths=1.3)
        ax.plot([], [], color=colour, label=f"ρ = ½, end of {name} (t = "
                                            f"{float(dataset['snapshot_time'][index]):.3g} s)")
    if "psi" in dataset and np.nanmax(dataset["psi"].values) > 0.5:
        ax.contour(r, z, dataset["psi"].values, levels=[0.5], colors="k", linewidths=0.8,
                   linestyles="--")
        ax.plot([], [], "k--", lw=0.8, label="ψ = ½ at the end")
    cell = p.get("cell_radius", 15.0)
    center = float(dataset["cell_center"]) if "cell_center" in dataset else 0.0
    ax.set_xlim(0, 1.3 * cell)
    bottom = center - 1.3 * cell
    if "bead_center" in bead and "bead_radius" in bead:
        bottom = min(bottom, bead["bead_center"] - bead["bead_radius"] - 0.5)
    ax.set_ylim(max(float(z.min()), bottom), top)
    ax.set_aspect("equal")
    ax.set_xlabel(plot.label(dataset["r"]))
    ax.set_ylabel(plot.label(dataset["z"]))
    if legend:
        ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"R_p = {radius:.3g} µm, mouth at z_m = {mouth:.3g} µm", fontsize=9)
    return ax


def figure(dataset):
    """The standard figure of a micropipette result: ρ (light grey) on the
    physical half-plane r ≥ 0 at the end, the pipette's walls (grey), the ρ = ½
    contours at the end of each stage (before the suction, during it, at
    equilibrium; :func:`pipette_map`), and the aspiration length L_p against
    time.

    Parameters
    ----------
    dataset : xarray.Dataset
        The set-up's result (or its netCDF file read back).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: the pipette map and L_p(t).
    """
    from .. import plot

    plt = plot.pyplot()
    p = plot.setup_parameters(dataset)["setup"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.0), constrained_layout=True,
                             width_ratios=(1, 1.6))
    pipette_map(dataset, ax=axes[0], colorbar=False, legend=False)
    # the map's legend beside it (inside, it would hide the cell), in the room
    # its equal aspect leaves
    axes[0].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
    plot.time_series(dataset, "aspiration_length", ax=axes[1])
    axes[1].set_ylabel("aspiration length L_p [µm]")
    stage = dataset["stage"].values
    for index in range(1, int(np.nanmax(stage)) + 1 if stage.size else 0):
        starts = np.nonzero(stage == index)[0]
        if starts.size:
            axes[1].axvline(float(dataset["time"][starts[0]]), color="0.6", lw=0.8, ls=":")
    increase = float(dataset["aspiration_length_increase"])
    modulus = float(dataset["effective_modulus"])
    axes[1].set_title(f"ΔL_p = {increase:.4g} µm, Theret E_eff = {modulus:.4g} kPa (ζ = "
                      f"{p.get('wall_factor', 2.1):g}), calibrated ζ = "
                      f"{float(dataset['calibrated_wall_factor']):.4g}\ndotted: the starts of "
                      "the stages", fontsize=9)
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig
