"""Initial and static fields with tanh edges.

All profiles use the convention of the phase fields: a field is
``½[1 + tanh(s/w)]`` with ``s`` the signed distance to the edge, positive
inside, and ``w`` the edge width in µm (so the field is 0.5 on the edge and
0.88 one width inside).
"""

from __future__ import annotations

import numpy as np


def tanh_profile(signed_distance, width):
    """½[1 + tanh(s/w)]: 1 inside (s > 0), 0 outside."""
    return 0.5 * (1.0 + np.tanh(np.asarray(signed_distance) / width))


def radial_distance(grid, center=(0.0, 0.0)):
    """Distance of every grid point from ``center = (x0, y0)``, µm."""
    xx, yy = grid.coordinates
    return np.hypot(xx - center[0], yy - center[1])


def disk(grid, radius, width, center=(0.0, 0.0)):
    """A disk of ``radius`` µm with a tanh edge of width ``width`` µm."""
    return tanh_profile(radius - radial_distance(grid, center), width)


def annulus(grid, inner_radius, outer_radius, width, center=(0.0, 0.0)):
    """1 for inner_radius ≤ r ≤ outer_radius with tanh edges, else 0."""
    r = radial_distance(grid, center)
    signed = np.minimum(r - inner_radius, outer_radius - r)
    return tanh_profile(signed, width)


def spots(grid, centers, radius, width):
    """Union of disks of equal radius at ``centers`` (list of (x, y)), µm."""
    r = np.min([radial_distance(grid, c) for c in centers], axis=0)
    return tanh_profile(radius - r, width)


def edge_width(interface_width, diffusion, cell_diffusion):
    """Width of a static field's edge: w·sqrt(D/D_ρ) (MODEL.md)."""
    return interface_width * np.sqrt(diffusion / cell_diffusion)
