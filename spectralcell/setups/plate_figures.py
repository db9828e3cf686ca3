"""The standard figure of set-up 4 (:mod:`spectralcell.setups.plate_compression`):
the force–compression curve with its contact-law fit and tr Σ at the end
with the plates' faces. Also used by set-up 6."""

from __future__ import annotations

import numpy as np


def _contact_fit_curve(dataset):
    """(compression, force) of the fitted contact law on a fine grid, or None."""
    from .. import fits, plot

    if "effective_modulus" not in dataset or dataset.sizes.get("compression", 0) < 2:
        return None
    p = plot.setup_parameters(dataset).get("setup", {})
    nu = p.get("poisson_ratio", 0.48)
    radius = p.get("cell_radius", 12.5)
    tension = p.get("surface_tension", 0.0) > 0
    diameter = float(dataset["initial_height"]) if tension and "initial_height" in dataset \
        else 2.0 * radius
    modulus = float(dataset["effective_modulus"])
    top = float(dataset["compression"].max())
    if dataset.attrs.get("geometry") == "axisymmetric":
        contact_radius = float(dataset["contact_radius"]) if "contact_radius" in dataset \
            else radius
        compression = np.linspace(0.0, top * 1.05, 200)
        force = fits.hertz_force(compression * diameter, contact_radius, modulus / (1 - nu ** 2))
        return compression, force
    if "contact_law_scale" not in dataset or "plate_force_per_length" not in dataset:
        return None
    prefactor = 4.0 * (1.0 - nu ** 2) / (np.pi * modulus)
    per_length = np.linspace(1e-6, 1.1 * float(dataset["plate_force_per_length"].max()), 400)
    delta = fits.cylinder_compression(per_length, prefactor, float(dataset["contact_law_scale"]))
    rising = np.concatenate([[True], np.diff(delta) > 0]) & np.isfinite(delta)
    length = float(dataset["cylinder_length"]) \
        if "cylinder_length" in dataset else 4.0 / 3.0 * radius
    keep = rising & (delta / diameter <= top * 1.05)
    return delta[keep] / diameter, per_length[keep] * length


def force_compression(dataset, ax=None):
    """The plate-compression curve ``plate_force(compression)`` (and the
    retraction, if any) with the fitted contact law: Hertz
    F = (sqrt(2R) E'/3) δ^{3/2} for the sphere (axial symmetry), the
    cylinder law δ = a (F/L) ln(B/sqrt(F/L)) in plane strain."""
    from .. import plot

    plt = plot.pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
    force = dataset["plate_force"]
    ax.plot(dataset["compression"].values, force.values, "o", color="tab:blue",
            label="simulation (equilibrium of each step)")
    if "retraction_plate_force" in dataset:
        ax.plot(dataset["retraction_compression"].values,
                dataset["retraction_plate_force"].values, "s", mfc="none",
                color="tab:orange", label="retraction")
    curve = _contact_fit_curve(dataset)
    if curve is not None:
        law = "Hertz" if dataset.attrs.get("geometry") == "axisymmetric" else "cylinder law"
        modulus = f"E_eff = {float(dataset['effective_modulus']):.3g}"
        if "effective_modulus_error" in dataset:
            modulus += f" ± {float(dataset['effective_modulus_error']):.2g}"
        ax.plot(*curve, "k--", lw=1, label=f"{law} fit: {modulus} kPa")
    fit_from = plot.setup_parameters(dataset).get("setup", {}).get("fit_from")
    if fit_from:
        ax.axvline(fit_from, color="0.6", lw=0.8, ls=":", label="fit from")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("compression δ/(2R_C), δ = H₀ − H")
    ax.set_ylabel(plot.label(force))
    ax.legend(fontsize=8, loc="upper left")
    return ax


def plates_map(dataset, ax, p):
    """tr Σ at the end of a plate run on ``ax``, with the plates' faces
    (``p``: the set-up's parameters)."""
    from .. import plot

    unit = dataset["stress_trace"].attrs.get("units", "")
    ax = plot.field_map(dataset, "stress_trace", ax=ax, scale_label=f"tr Σ [{unit}]")
    if "plate_position" in dataset and dataset.sizes.get("time", 0):
        face = float(dataset["plate_position"].values[-1])
        for sign in (-1, 1):
            ax.axhline(sign * face, color="tab:gray", lw=2.0)
    half = 1.4 * p.get("cell_radius", 12.5) * (2 ** (1 / 3) if p.get("shape") == "pancake"
                                                else 1.0)
    ax.set_xlim(-half, half)
    extent = min(half, float(dataset[dataset["stress_trace"].dims[0]].max()))
    ax.set_ylim(-extent, extent)
    if dataset.sizes.get("compression", 0):
        ax.set_title(f"end of the run (δ/(2R_C) = {float(dataset['compression'][-1]):.3g}, "
                     "the last step's); grey: plate faces", fontsize=9)
    elif "compression" in dataset.coords:
        ax.set_title(f"end of the run (δ/(2R_C) = {float(dataset['compression'][-1]):.3g}); "
                     "grey: plate faces", fontsize=9)


def figure(dataset):
    """The standard figure of a plate-compression result: the
    force–compression curve with its contact-law fit
    (:func:`force_compression`), and tr Σ at the end with the plates' faces
    (:func:`plates_map`).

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
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    if "plate_force" in dataset:
        force_compression(dataset, ax=axes[0])
    else:
        plot.time_series(dataset, "upper_plate_force", ax=axes[0])
    plates_map(dataset, axes[1], p)
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


def variable_axes(dataset, name, ax):
    """Draw the variable ``name`` of a result on ``ax`` the set-up's own way:
    ``plate_force`` on ``compression`` as the curve with its contact-law fit
    (:func:`force_compression`). None for the variables the set-up has no
    drawing of its own for (:func:`spectralcell.plot.variable_figure` then
    draws them generically)."""
    if name == "plate_force" and "compression" in dataset[name].dims:
        return force_compression(dataset, ax=ax)
    return None
