"""Pure functions of the state: volumes, means, profiles, contour positions.

All take plain arrays and a :class:`~spectralcell.grid.Grid` (and, where a
volume element enters, a :class:`~spectralcell.geometry.Geometry`).
"""

from __future__ import annotations

import numpy as np


def cell_volume(rho, grid, geometry):
    """∫ρ dΩ: area in µm² (plane), volume in µm³ (axial symmetry)."""
    return geometry.integrate(rho, grid)


def mean_displacement(rho, displacement, grid, geometry):
    """⟨|u|⟩ = ∫ρ|u| dΩ / ∫ρ dΩ, µm."""
    magnitude = np.sqrt(displacement[0] ** 2 + displacement[1] ** 2)
    return geometry.integrate(rho * magnitude, grid) / geometry.integrate(rho, grid)


def centerline(field, grid):
    """Values on the line y = 0 (mean of the two rows at y = ±Δy/2, which is
    second-order accurate there), shape ``(..., nx)``."""
    j = grid.shape[0] // 2
    return 0.5 * (field[..., j - 1, :] + field[..., j, :])


def level_crossing(coordinate, values, level=0.5):
    """Outermost position where ``values`` falls through ``level``, by linear
    interpolation; NaN if it never does. ``coordinate`` increasing."""
    values = np.asarray(values)
    above = values >= level
    falling = np.nonzero(above[:-1] & ~above[1:])[0]
    if falling.size == 0:
        return float("nan")
    i = falling[-1]
    t = (values[i] - level) / (values[i] - values[i + 1])
    return float(coordinate[i] + t * (coordinate[i + 1] - coordinate[i]))


def cell_height(rho, grid):
    """Extent of the cell along y through x = 0: the distance between the
    outermost ρ = ½ crossings above and below the centre, µm (on the
    column x = 0, the mean of the two columns at x = ±Δx/2)."""
    j = grid.shape[1] // 2
    profile = 0.5 * (rho[:, j - 1] + rho[:, j])
    upper = grid.y > 0
    top = level_crossing(grid.y[upper], profile[upper])
    bottom = level_crossing(-grid.y[~upper][::-1], profile[~upper][::-1])
    return top + bottom


def interpolate_at(coordinate, values, position):
    """Linear interpolation of a profile at ``position``."""
    return float(np.interp(position, coordinate, values))


def radial_profile(rho, psi, displacement, grid):
    """Profiles along the +x half-axis through the centre of the domain.

    Returns
    -------
    dict with ``radius`` (µm), ``rho``, ``psi``, ``u_r`` (µm; u_x on y = 0).
    """
    positive = grid.x > 0
    return {"radius": grid.x[positive],
            "rho": centerline(rho, grid)[positive],
            "psi": centerline(psi, grid)[positive],
            "u_r": centerline(displacement[0], grid)[positive]}


def edge_radius(rho, grid):
    """Radius of the ρ = ½ contour along +x, µm."""
    profile = centerline(rho, grid)
    positive = grid.x > 0
    return level_crossing(grid.x[positive], profile[positive])


def edge_displacement(rho, displacement, grid):
    """u_r at the ρ = ½ contour along +x, µm."""
    positive = grid.x > 0
    radius = level_crossing(grid.x[positive], centerline(rho, grid)[positive])
    return interpolate_at(grid.x[positive], centerline(displacement[0], grid)[positive], radius)


def invagination_depths(rho, grid, half_width, half_height, level=0.5):
    """How far each edge of a rectangular cell bends in between its corners.

    For the rectangle with corners (±``half_width``, ±``half_height``) (µm):
    along every grid line between the corners, the position of the
    ``level`` contour beyond the centre is found, and the depth is the
    largest distance by which it falls short of the straight edge. Returns
    ``{"top", "bottom", "left", "right"}`` in µm (positive: invaginated; NaN
    where the contour is not crossed).
    """
    def edge_depths(field, across, along, half_across, half_along):
        """Depths of the two edges normal to the first axis of ``field``
        (coordinate ``across``), between the corners at ±``half_along``."""
        lines = np.nonzero(np.abs(along) < half_along)[0]
        out = []
        for sign in (1.0, -1.0):
            outward = across * sign > 0
            order = np.argsort(across[outward] * sign)
            reach = [level_crossing((across[outward] * sign)[order],
                                    field[outward, i][order], level) for i in lines]
            out.append(float(np.nanmax(half_across - np.asarray(reach))) if len(reach)
                       else float("nan"))
        return out

    top, bottom = edge_depths(rho, grid.y, grid.x, half_height, half_width)
    right, left = edge_depths(rho.T, grid.x, grid.y, half_width, half_height)
    return {"top": top, "bottom": bottom, "left": left, "right": right}
