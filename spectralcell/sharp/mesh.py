"""Curved triangle meshes of disk sectors for the sharp-interface reference.

A sector of a disk (or of an annulus), polar angle θ from the second axis
(z in axial symmetry, y in plane strain), is meshed by concentric rings
joined by a zipper triangulation, so that every ring — the outer surface,
the inner surface of an annulus, a nucleus — is a chain of mesh edges.
The coarse mesh is refined (uniformly or where a size function asks for
it) by the red–green–blue refinement of scikit-fem (Gustafsson & McBain,
J. Open Source Softw. 5, 2369, 2020); each vertex created on a ring chord
is moved onto the ring. The last step turns the affine mesh into an
isoparametric quadratic mesh (``MeshTri2``) whose edge nodes on the rings
lie on the circles, so that the P2 displacement lives on curved triangles
and the boundary of the discrete body is the circle to O(h³).

Coordinates: a point at radius s and polar angle θ is (s sin θ, s cos θ);
θ = 0 is the positive second axis (the axis of symmetry in axial
symmetry), θ = π/2 the first axis.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree
from skfem import MeshTri, MeshTri2


@dataclass
class SectorMesh:
    """A quadratic sector mesh and its rings.

    Attributes
    ----------
    mesh : skfem.MeshTri2
        The isoparametric quadratic mesh (µm).
    rings : tuple of float
        Radii (µm) of the circles that are chains of mesh edges.
    angles : tuple of float
        (θ₀, θ₁), the polar angles of the sector's straight sides (rad).
    """

    mesh: MeshTri2
    rings: tuple
    angles: tuple


def _ring_angles(radius, angles, size, breaks=()):
    """Polar angles of the points of one ring: uniform pieces between the
    sector's sides and the given ``breaks`` (rad), spacing at most ``size``
    (µm) along the arc."""
    knots = np.unique(np.concatenate([[angles[0], angles[1]],
                                      [b for b in breaks if angles[0] < b < angles[1]]]))
    pieces = []
    for lo, hi in zip(knots[:-1], knots[1:]):
        count = max(1, int(np.ceil(radius * (hi - lo) / size)))
        pieces.append(np.linspace(lo, hi, count + 1)[:-1])
    return np.concatenate(pieces + [[knots[-1]]])


def _zipper(first, second, offset_first, offset_second):
    """Triangles joining two rings given by sorted angle lists (vertex
    numbers start at the offsets); a one-point ring gives a fan."""
    triangles = []
    if first.size == 1:
        for j in range(second.size - 1):
            triangles.append((offset_first, offset_second + j, offset_second + j + 1))
        return triangles
    i = j = 0
    while i < first.size - 1 or j < second.size - 1:
        advance_first = (j == second.size - 1 or
                         (i < first.size - 1 and first[i + 1] <= second[j + 1]))
        if advance_first:
            triangles.append((offset_first + i, offset_first + i + 1, offset_second + j))
            i += 1
        else:
            triangles.append((offset_first + i, offset_second + j + 1, offset_second + j))
            j += 1
    return triangles


def coarse_sector(radius, size, inner=0.0, angles=(0.0, 0.5 * np.pi), rings=(),
                  breaks=()):
    """The affine coarse mesh of a disk (or annulus) sector.

    Parameters
    ----------
    radius : float
        Outer radius R (µm).
    size : float
        Target edge length (µm).
    inner : float
        Inner radius (µm); 0 for a full sector.
    angles : (float, float)
        Polar angles of the straight sides (rad).
    rings : sequence of float
        Radii (µm) of inner circles that must be chains of edges (a nucleus).
    breaks : sequence of float
        Polar angles (rad) that must be vertices of the outer circle (the
        rim of a pipette, the edge of a bonded patch).

    Returns
    -------
    skfem.MeshTri, tuple of float
        The mesh and the radii of every ring that is a chain of edges.
    """
    levels = [inner] if inner > 0 else [0.0]
    fixed = sorted(set([inner] + [s for s in rings if inner < s < radius] + [radius]))
    for lo, hi in zip(fixed[:-1], fixed[1:]):
        count = max(1, int(np.ceil((hi - lo) / size)))
        levels.extend(np.linspace(lo, hi, count + 1)[1:])
    points, triangles, previous, offset = [], [], None, 0
    for level in levels:
        if level == 0.0:
            theta = np.array([0.0])
        else:
            theta = _ring_angles(level, angles, size, breaks if level == radius else ())
        points.append(np.vstack([level * np.sin(theta), level * np.cos(theta)]))
        if previous is not None:
            triangles += _zipper(previous[0], theta, previous[1], offset)
        previous = (theta, offset)
        offset += theta.size
    p = np.hstack(points)
    t = np.array(triangles, dtype=np.int64).T
    mesh = MeshTri(p, t).oriented()
    return mesh, tuple(fixed if inner > 0 else fixed[1:])


def _ring_chords(mesh, rings, tolerance):
    """{radius: array of edges (2, n)} of the mesh edges on each ring."""
    radii = np.linalg.norm(mesh.p, axis=0)
    chords = {}
    for ring in rings:
        on = np.abs(radii - ring) < tolerance
        edges = mesh.facets[:, on[mesh.facets[0]] & on[mesh.facets[1]]]
        chords[ring] = edges
    return chords


def refine(mesh, rings, marked=None):
    """Refine an affine mesh (all elements, or the ``marked`` ones with
    their conforming closure) and move each vertex created on a ring chord
    onto its ring. Returns the new affine mesh."""
    scale = float(np.max(np.abs(mesh.p)))
    chords = _ring_chords(mesh, rings, 1e-9 * scale)
    new = mesh.refined() if marked is None else mesh.refined(marked)
    p = new.p.copy()
    tree = cKDTree(p.T)
    for ring, edges in chords.items():
        if edges.size == 0:
            continue
        middles = 0.5 * (mesh.p[:, edges[0]] + mesh.p[:, edges[1]])
        distance, index = tree.query(middles.T)
        hit = index[distance < 1e-9 * scale]
        p[:, hit] *= ring / np.linalg.norm(p[:, hit], axis=0)
    return replace(new, doflocs=p)


def element_size(mesh):
    """Longest edge of each element (µm)."""
    corners = mesh.p[:, mesh.t]
    return np.max([np.linalg.norm(corners[:, i] - corners[:, (i + 1) % 3], axis=0)
                   for i in range(3)], axis=0)


def graded(mesh, rings, target, max_rounds=30):
    """Refine until every element's longest edge is below ``target`` of its
    centroid (a callable of the (2, n) centroids returning sizes in µm)."""
    for _ in range(max_rounds):
        centroids = mesh.p[:, mesh.t].mean(axis=1)
        marked = np.nonzero(element_size(mesh) > target(centroids))[0]
        if marked.size == 0:
            return mesh
        mesh = refine(mesh, rings, marked)
    raise RuntimeError("graded: the size function was not reached in "
                       f"{max_rounds} rounds of refinement")


def quadratic(mesh, rings):
    """The isoparametric ``MeshTri2`` of an affine mesh, the middle node of
    every ring chord moved onto its ring."""
    curved = MeshTri2.from_mesh(mesh)
    scale = float(np.max(np.abs(mesh.p)))
    doflocs = curved.doflocs.copy()
    nvert = mesh.p.shape[1]
    radii = np.linalg.norm(mesh.p, axis=0)
    for ring in rings:
        on = np.abs(radii - ring) < 1e-9 * scale
        edges = np.nonzero(on[mesh.facets[0]] & on[mesh.facets[1]])[0]
        nodes = nvert + edges
        doflocs[:, nodes] *= ring / np.linalg.norm(doflocs[:, nodes], axis=0)
    return replace(curved, doflocs=doflocs)


def sector_mesh(radius, size, target=None, refinements=0, inner=0.0,
                angles=(0.0, 0.5 * np.pi), rings=(), breaks=()):
    """A curved quadratic mesh of a disk (or annulus) sector.

    Parameters
    ----------
    radius, size, inner, angles, rings, breaks
        As :func:`coarse_sector` (µm, rad).
    target : callable, optional
        Size function of the (2, n) points (µm); the mesh is refined until
        every element is below it (:func:`graded`).
    refinements : int
        Uniform refinements after the grading (each halves every edge).

    Returns
    -------
    SectorMesh
    """
    mesh, all_rings = coarse_sector(radius, size, inner, angles, rings, breaks)
    if target is not None:
        mesh = graded(mesh, all_rings, target)
    for _ in range(refinements):
        mesh = refine(mesh, all_rings)
    return SectorMesh(quadratic(mesh, all_rings), all_rings, tuple(angles))
