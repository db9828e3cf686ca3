"""Matplotlib figures drawn from result datasets (never from a model)."""

from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps") and \
            not matplotlib.is_interactive():
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - backend already fixed by the user
            pass
    import matplotlib.pyplot as plt

    return plt


def field_map(ds, var="stress_trace", ax=None, scale=None, scale_label=None, cmap="RdBu_r",
              limits=None):
    """A field map with the ρ = ½ and ψ = ½ contours and a colour bar.

    Parameters
    ----------
    ds : xarray.Dataset
        A result with ``rho``, ``psi`` and ``var`` on ``(y, x)``, or on
        ``(z, r)`` (axial symmetry: drawn mirrored about the axis, the whole
        cross-section of the body).
    var : str
        Variable to show.
    scale : float, optional
        Divide the field by this (e.g. σ0 d to show tr Σ/σ0).
    scale_label : str, optional
        Colour-bar label when ``scale`` is given.
    limits : (float, float), optional
        Colour range (after ``scale``), to put several maps on one scale;
        default: symmetric about 0 when the field changes sign, else its range.
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4.2))
    field = ds[var]
    y_name, x_name = field.dims
    values = field.values / (scale or 1.0)
    x, y = ds[x_name].values, ds[y_name].values
    rho, psi = ds["rho"].values, ds["psi"].values
    if x_name == "r":  # the half-plane r > 0, mirrored for the picture
        x = np.concatenate([-x[::-1], x])
        values, rho, psi = (np.concatenate([a[:, ::-1], a], axis=1)
                            for a in (values, rho, psi))
    limit = np.nanmax(np.abs(values)) or 1.0
    if limits is not None:
        vmin, vmax = limits
    else:
        vmin, vmax = (-limit, limit) if np.nanmin(values) < 0 < np.nanmax(values) else (None, None)
    mesh = ax.pcolormesh(x, y, values, shading="auto", cmap=cmap, vmin=vmin, vmax=vmax)
    label = scale_label or f"{field.attrs.get('long_name', var)} [{field.attrs.get('units', '')}]"
    ax.figure.colorbar(mesh, ax=ax, label=label)
    ax.contour(x, y, rho, levels=[0.5], colors="k", linewidths=1.2)
    ax.contour(x, y, psi, levels=[0.5], colors="k", linewidths=1.0, linestyles="--")
    ax.set_aspect("equal")
    ax.set_xlabel(f"{x_name} [µm]")
    ax.set_ylabel(f"{y_name} [µm]")
    return ax


def adhered_disk_figure(ds):
    """Three panels: u_r/r_C against r/R_C (simulation and analytic), the
    phase-field profiles, and the tr Σ/σ0 map with the ρ = ½ and ψ = ½ contours."""
    import json

    plt = _pyplot()
    p = json.loads(ds.attrs["parameters"])["setup"]
    r_c = float(ds["equilibrium_cell_radius"])
    radius_ratio = ds["radius"].values / p["cell_radius"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3), constrained_layout=True)
    ax = axes[0]
    ax.plot(radius_ratio, ds["u_r_profile"].values / r_c, label="simulation")
    ax.plot(radius_ratio, ds["u_r_analytic"].values / r_c, "k--", label="analytic (on r_C)")
    ax.axvline(r_c / p["cell_radius"], color="0.6", lw=0.8)
    ax.set_xlim(0, 1.2)
    ax.set_xlabel("r / R_C")
    ax.set_ylabel("u_r / r_C")
    error = float(ds["edge_displacement_error"])
    ax.set_title(f"edge error {100 * error:+.2f} %")
    ax.legend()
    ax = axes[1]
    ax.plot(radius_ratio, ds["rho_profile"].values, label="ρ")
    ax.plot(radius_ratio, ds["psi_profile"].values, label="ψ")
    ax.set_xlim(0, 1.2)
    ax.set_xlabel("r / R_C")
    ax.set_ylabel("phase field")
    ax.legend()
    sigma_d = p["active_stress"] * json.loads(ds.attrs["parameters"])["cell"]["thickness"]
    field_map(ds, "stress_trace", ax=axes[2], scale=sigma_d or None,
              scale_label="tr Σ / (σ0 d)")
    half = 1.3 * p["cell_radius"]
    axes[2].set_xlim(-half, half)
    axes[2].set_ylim(-half, half)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


FIGURES = {"adhered-disk": adhered_disk_figure}


def figure(ds):
    """The standard figure of a result (by its ``setup``), or a field map."""
    maker = FIGURES.get(ds.attrs.get("setup"))
    if maker is not None:
        return maker(ds)
    return field_map(ds).figure


def save_figure(ds, path, dpi=120):
    """Draw :func:`figure` and save it as PNG; returns the path."""
    plt = _pyplot()
    fig = figure(ds)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
