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
    """Width of a static field's edge: w·sqrt(D/D_ρ) (docs/model.md, "Fields
    and helper functions")."""
    return interface_width * np.sqrt(diffusion / cell_diffusion)


def ellipse(grid, semi_x, semi_y, width):
    """An ellipse with semi-axes ``semi_x``, ``semi_y`` (µm) centred on the
    origin, with a tanh edge. The signed distance is approximated to first
    order, s ≈ −F/|∇F| with F = sqrt((x/a)² + (y/b)²) − 1, exact on the axes
    and within a few % of the true distance near the edge for b/a ≥ ½."""
    xx, yy = grid.coordinates
    level = np.sqrt((xx / semi_x) ** 2 + (yy / semi_y) ** 2)
    # |∇F| = sqrt(x²/a⁴ + y²/b⁴)/level, so −F/|∇F| = (1 − level) level/sqrt(...)
    slope = np.sqrt((xx / semi_x ** 2) ** 2 + (yy / semi_y ** 2) ** 2)
    signed = np.where(slope > 0, (1.0 - level) * level / np.maximum(slope, 1e-300),
                      min(semi_x, semi_y))
    return tanh_profile(signed, width)


def polygon_signed_distance(grid, vertices):
    """Signed distance to a convex polygon (µm, positive inside).

    ``vertices``: (x, y) corners in counter-clockwise order. Exact: the
    distance to the nearest edge segment, signed by the half-plane test.
    """
    xx, yy = grid.coordinates
    corners = np.asarray(vertices, dtype=float)
    if corners.ndim != 2 or corners.shape[1] != 2 or len(corners) < 3:
        raise ValueError(f"vertices must be at least three (x, y) pairs, got shape "
                         f"{corners.shape}")
    distance = np.full(xx.shape, np.inf)
    inside = np.ones(xx.shape, dtype=bool)
    for (x0, y0), (x1, y1) in zip(corners, np.roll(corners, -1, axis=0)):
        ex, ey = x1 - x0, y1 - y0
        length_sq = ex * ex + ey * ey
        t = np.clip(((xx - x0) * ex + (yy - y0) * ey) / length_sq, 0.0, 1.0)
        distance = np.minimum(distance, np.hypot(xx - x0 - t * ex, yy - y0 - t * ey))
        inside &= (ex * (yy - y0) - ey * (xx - x0)) >= 0.0  # left of a CCW edge
    return np.where(inside, distance, -distance)


def polygon(grid, vertices, width):
    """A convex polygon (counter-clockwise ``vertices``, µm) with a tanh edge."""
    return tanh_profile(polygon_signed_distance(grid, vertices), width)


def regular_polygon_vertices(sides, circumradius, center=(0.0, 0.0), angle=0.0):
    """Corners of a regular polygon, counter-clockwise, the first at ``angle``
    (rad) from +x; for a hexagon the edge length equals the circumradius."""
    angles = angle + 2 * np.pi * np.arange(sides) / sides
    return np.column_stack([center[0] + circumradius * np.cos(angles),
                            center[1] + circumradius * np.sin(angles)])


def rectangle_vertices(width, height, center=(0.0, 0.0)):
    """Corners of an axis-aligned rectangle (µm), counter-clockwise."""
    x0, y0 = center
    hw, hh = width / 2, height / 2
    return np.array([(x0 - hw, y0 - hh), (x0 + hw, y0 - hh), (x0 + hw, y0 + hh),
                     (x0 - hw, y0 + hh)])


def box_signed_distance(coordinate_x, coordinate_y, x_range, y_range):
    """Signed distance to the axis-aligned rectangle ``x_range`` × ``y_range``
    (each ``(low, high)``, µm), positive inside; exact (rounded outside the
    corners, the distance to the nearest edge inside)."""
    (x0, x1), (y0, y1) = x_range, y_range
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    qx = np.abs(coordinate_x - cx) - 0.5 * (x1 - x0)
    qy = np.abs(coordinate_y - cy) - 0.5 * (y1 - y0)
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    inside = np.minimum(np.maximum(qx, qy), 0.0)
    return -(outside + inside)


def box_distance_and_normal(coordinate_x, coordinate_y, x_range, y_range):
    """:func:`box_signed_distance` and its gradient: ``(D, ∂D/∂x, ∂D/∂y)``.

    The gradient is a unit vector pointing into the rectangle: outside,
    from the nearest point of its boundary (a corner included) towards the
    point's opposite; inside, the inward normal of the nearest side.
    """
    (x0, x1), (y0, y1) = x_range, y_range
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    sx = np.where(coordinate_x >= cx, 1.0, -1.0)
    sy = np.where(coordinate_y >= cy, 1.0, -1.0)
    qx = np.abs(coordinate_x - cx) - 0.5 * (x1 - x0)
    qy = np.abs(coordinate_y - cy) - 0.5 * (y1 - y0)
    ox, oy = np.maximum(qx, 0.0), np.maximum(qy, 0.0)
    outside = np.hypot(ox, oy)
    inside = np.minimum(np.maximum(qx, qy), 0.0)
    safe = np.where(outside > 0.0, outside, 1.0)
    nearest_x = qx >= qy
    gx = np.where(outside > 0.0, -ox * sx / safe, np.where(nearest_x, -sx, 0.0))
    gy = np.where(outside > 0.0, -oy * sy / safe, np.where(nearest_x, 0.0, -sy))
    return -(outside + inside), gx, gy


def pipette_wall_distance(inner_radius, wall_thickness, mouth_height, top_height):
    """The signed distance (positive inside) to the wall of
    :func:`pipette_walls` and its gradient, as a function ``(x, y) →
    (D, ∂D/∂x, ∂D/∂y)`` of points of the mirrored (r, z) plane (x = r of
    either sign): the rectangle of the wall's cross-section in the
    (|r|, z) half-plane, so D is even in x and ∂D/∂x odd."""
    _check_positive_pipette(inner_radius, mouth_height, top_height, wall_thickness)
    r_range = (inner_radius, inner_radius + wall_thickness)
    z_range = (mouth_height, top_height)

    def distance(x, y):
        signed, gr, gz = box_distance_and_normal(np.abs(x), y, r_range, z_range)
        return signed, np.where(x >= 0.0, gr, -gr), gz

    return distance


def pipette_lumen_distance(inner_radius, bottom_height, top_height):
    """The signed distance (positive inside) to the lumen |r| <
    ``inner_radius``, ``bottom_height`` < z < ``top_height`` of
    :func:`pipette_lumen`, as a function ``(x, y) → D`` of points of the
    mirrored (r, z) plane."""
    _check_positive_pipette(inner_radius, bottom_height, top_height)

    def distance(x, y):
        return box_signed_distance(np.abs(x), y, (-inner_radius, inner_radius),
                                   (bottom_height, top_height))

    return distance


def _check_positive_pipette(inner_radius, mouth_height, top_height, wall_thickness=None):
    if not inner_radius > 0:
        raise ValueError(f"inner_radius = {inner_radius} µm must be > 0")
    if wall_thickness is not None and not wall_thickness > 0:
        raise ValueError(f"wall_thickness = {wall_thickness} µm must be > 0")
    if not mouth_height < top_height:
        raise ValueError(f"the pipette's mouth_height = {mouth_height} µm must lie below its "
                         f"top_height = {top_height} µm")


def _check_pipette(grid, inner_radius, mouth_height, top_height, wall_thickness=None):
    _check_positive_pipette(inner_radius, mouth_height, top_height, wall_thickness)
    outer = inner_radius + (wall_thickness or 0.0)
    if outer >= grid.lengths[1] / 2 or top_height >= grid.lengths[0] / 2 \
            or mouth_height <= -grid.lengths[0] / 2:
        raise ValueError(f"the pipette (radius {outer:g} µm, z from {mouth_height:g} to "
                         f"{top_height:g} µm) does not fit the domain "
                         f"{grid.lengths[1]:g} × {grid.lengths[0]:g} µm (|r| < "
                         f"{grid.lengths[1] / 2:g}, |z| < {grid.lengths[0] / 2:g} µm)")


def pipette_walls(grid, inner_radius, wall_thickness, mouth_height, top_height, width):
    """The wall of a micropipette along the z axis of the mirrored (r, z)
    grid of axial symmetry (first axis r, second z): 1 in the tube
    ``inner_radius`` ≤ |r| ≤ ``inner_radius + wall_thickness``,
    ``mouth_height`` ≤ z ≤ ``top_height`` (µm), with tanh edges of width
    ``width`` (µm), 0 elsewhere (the lumen and the open end included).

    Notes
    -----
    ½[1 + tanh(s/w)] with s the exact signed distance to the wall's
    rectangular cross-section in the (|r|, z) half-plane (so the field is
    even in r, as scalars on the mirrored grid must be).
    """
    _check_pipette(grid, inner_radius, mouth_height, top_height, wall_thickness)
    rr, zz = grid.coordinates
    signed = box_signed_distance(np.abs(rr), zz, (inner_radius, inner_radius + wall_thickness),
                                 (mouth_height, top_height))
    return tanh_profile(signed, width)


def pipette_lumen(grid, inner_radius, mouth_height, top_height, width):
    """The lumen of the micropipette of :func:`pipette_walls`, the p(x) of
    the suction force (:class:`~spectralcell.forces.Suction`): 1 for
    |r| < ``inner_radius`` and ``mouth_height`` < z < ``top_height`` (µm),
    tanh edges of width ``width`` (µm): ½ on the
    mouth's plane and on the walls' inner face."""
    _check_pipette(grid, inner_radius, mouth_height, top_height)
    rr, zz = grid.coordinates
    signed = box_signed_distance(np.abs(rr), zz, (-inner_radius, inner_radius),
                                 (mouth_height, top_height))
    return tanh_profile(signed, width)
