"""Initial and static fields: signed distances and areas against geometry."""

import numpy as np
import pytest

from spectralcell import shapes
from spectralcell.grid import Grid


def test_polygon_signed_distance_of_a_square():
    grid = Grid((80, 100), (20.0, 25.0))
    d = shapes.polygon_signed_distance(grid, shapes.rectangle_vertices(10.0, 6.0))
    xx, yy = grid.coordinates
    inside = (np.abs(xx) < 5) & (np.abs(yy) < 3)
    expected_inside = np.minimum(5 - np.abs(xx), 3 - np.abs(yy))
    np.testing.assert_allclose(d[inside], expected_inside[inside], atol=1e-12)
    # outside a corner: the distance to the corner point
    corner = (xx > 5) & (yy > 3)
    np.testing.assert_allclose(d[corner], -np.hypot(xx - 5, yy - 3)[corner], atol=1e-12)
    beside = (xx > 5) & (np.abs(yy) < 3)
    np.testing.assert_allclose(d[beside], -(xx - 5)[beside], atol=1e-12)


def test_hexagon_area_and_edges():
    grid = Grid((256, 256), (50.0, 50.0))
    corners = shapes.regular_polygon_vertices(6, 17.5)
    edges = np.hypot(*np.diff(np.vstack([corners, corners[:1]]), axis=0).T)
    np.testing.assert_allclose(edges, 17.5)  # edge = circumradius for a hexagon
    assert corners[0] == pytest.approx([17.5, 0.0])
    field = shapes.polygon(grid, corners, 0.5)
    area = field.sum() * grid.spacing ** 2
    assert area == pytest.approx(1.5 * np.sqrt(3) * 17.5 ** 2, rel=2e-3)


def test_polygon_rejects_bad_vertices():
    grid = Grid((16, 16), (4.0, 4.0))
    with pytest.raises(ValueError, match="three"):
        shapes.polygon(grid, [(0, 0), (1, 0)], 0.5)


def test_invagination_depths_of_a_bent_rectangle():
    """A rectangle whose top edge is pushed in by a parabola of depth 1.5 µm
    (and whose other edges are straight) has depths 1.5, 0, 0, 0."""
    from spectralcell import diagnostics

    grid = Grid((200, 400), (25.0, 50.0))
    xx, yy = grid.coordinates
    top = 7.5 - 1.5 * (1 - (xx / 15.0) ** 2)
    signed = np.minimum.reduce([top - yy, yy + 7.5, 15.0 - xx, xx + 15.0])
    rho = shapes.tanh_profile(signed, 0.5)
    depths = diagnostics.invagination_depths(rho, grid, 15.0, 7.5)
    assert depths["top"] == pytest.approx(1.5, abs=0.02)
    for name in ("bottom", "left", "right"):
        assert abs(depths[name]) < 0.05, name


def test_ellipse_has_its_axes_and_a_tanh_edge():
    from spectralcell.grid import Grid
    from spectralcell.shapes import ellipse, tanh_profile

    grid = Grid((128, 256), (25.0, 50.0))
    field = ellipse(grid, 15.0, 7.5, 0.5)
    y0 = grid.shape[0] // 2
    row = 0.5 * (field[y0 - 1] + field[y0])
    # on the x axis the profile is exactly the tanh of the distance to the edge
    np.testing.assert_allclose(row, tanh_profile(15.0 - np.abs(grid.x), 0.5), atol=2e-3)
    column = 0.5 * (field[:, 127] + field[:, 128])
    np.testing.assert_allclose(column, tanh_profile(7.5 - np.abs(grid.y), 0.5), atol=2e-3)
    # the area is π a b plus the tanh edge's π³w²/6 (as for any closed convex curve)
    expected = np.pi * 15.0 * 7.5 + np.pi ** 3 * 0.5 ** 2 / 6
    assert field.sum() * grid.cell_area == pytest.approx(expected, rel=2e-3)
