"""Geometries: how strain, stress divergence and volumes are formed.

The plane geometries share the Cartesian spectral operators; they differ in
the Lamé conversion (:func:`spectralcell.units.lame_coefficients`) and in the
meaning of the moduli (thickness-integrated in plane stress). Axial symmetry
(a mirrored (r, z) grid with 1/r terms) plugs in behind the same interface.
"""

from __future__ import annotations

import numpy as np

from . import operators, units


class Geometry:
    """Interface of a geometry. Components of vectors are ``(x, y)`` on the grid."""

    name = ""
    #: names of the two displacement components in outputs
    displacement_names = ("u_x", "u_y")
    #: dims of a field in outputs
    dims = ("y", "x")
    #: True for the mirrored (r, z) grid of axial symmetry
    axisymmetric = False
    #: the implicit mechanics operator is symmetric in the plain inner
    #: product of the grid (conjugate gradients apply); False: a
    #: non-symmetric Krylov method (BiCGSTAB) solves it
    symmetric_operator = True
    #: the constant-reference Fourier solve alone ("semi-implicit") is
    #: stable here (not in axial symmetry: its 1/r terms would be explicit)
    explicit_mechanics = True

    def output_columns(self, grid) -> slice:
        """The grid columns that outputs hold (all of them; axial symmetry:
        the physical half-plane r > 0)."""
        return slice(None)

    def lame(self, material, thickness=1.0):
        """(λ, μ) of a :class:`~spectralcell.params.Material` in this geometry."""
        return units.lame_coefficients(material.youngs_modulus, material.poisson_ratio,
                                       self.name, thickness)

    def volume_weight(self, grid):
        """Measure of one grid cell at every point (µm² for the plane geometries)."""
        raise NotImplementedError

    def integrate(self, field, grid):
        """∫ field dΩ with the geometry's measure."""
        return float(np.sum(field * self.volume_weight(grid)))

    def __repr__(self):
        return f"{type(self).__name__}()"


class _Plane(Geometry):
    def volume_weight(self, grid):
        return grid.cell_area

    def strain(self, displacement_hat, grid):
        """Strain coefficients ``(ε_xx, ε_yy, ε_xy)``."""
        return operators.symmetric_gradient(displacement_hat, grid)

    def stress_divergence(self, stress_hat, grid):
        """∇·σ coefficients from ``(σ_xx, σ_yy, σ_xy)`` coefficients."""
        return operators.tensor_divergence(stress_hat, grid)


class PlaneStress(_Plane):
    """A thin spread cell of height d: moduli and stresses are thickness-integrated."""

    name = "plane-stress"


class PlaneStrain(_Plane):
    """The cross-section of a long cylinder (ε_zz = 0); requires ν < 0.5."""

    name = "plane-strain"


class Axisymmetric(Geometry):
    """A body of revolution about the z axis, on the (r, z) half-plane.

    The grid's first axis (x) is r, mirrored: the periodic grid holds
    r ∈ (−L/2, L/2) with scalars and u_z even in r and u_r odd, and, being
    staggered, no point on r = 0, so 1/r stays finite. The second axis (y)
    is z. Displacement components are ``(u_r, u_z)``; strain has the hoop
    component ε_θθ = u_r/r, the divergence of the stress the terms
    (σ_rr − σ_θθ)/r and σ_rz/r, volumes 2πr dr dz (on the mirrored grid each
    point carries π|r| Δr Δz, so that a sum over the whole grid is the
    physical integral). Requires ν < 0.5. Outputs hold the half-plane r > 0.
    """

    name = "axisymmetric"
    displacement_names = ("u_r", "u_z")
    dims = ("z", "r")
    axisymmetric = True
    symmetric_operator = False
    explicit_mechanics = False

    def volume_weight(self, grid):
        """π|r| Δr Δz per point (the two mirrored halves together give
        2πr dr dz), with an end correction on the two columns next to the
        axis: the midpoint rule for ∫₀ r g(r) dr (g even in r) errs by
        +Δr² g(0)/24 because of the kink of |r| at the axis
        (Euler–Maclaurin), so those columns carry π Δr²Δz (1/2 − 1/24)
        instead of π Δr²Δz/2. Integrals of smooth fields are then
        fourth-order accurate in Δr."""
        weight = np.pi * np.abs(grid.coordinates[0]) * grid.dx * grid.dy
        centre = grid.shape[1] // 2
        weight[:, centre - 1:centre + 1] -= np.pi * grid.dx ** 2 * grid.dy / 24.0
        return weight

    @staticmethod
    def radius(grid) -> np.ndarray:
        """Signed r of the grid columns (1D, length nx): odd in r."""
        return grid.x

    def output_columns(self, grid) -> slice:
        return slice(grid.shape[1] // 2, None)


GEOMETRY_CLASSES = {cls.name: cls for cls in (PlaneStress, PlaneStrain, Axisymmetric)}


def make_geometry(name: str) -> Geometry:
    """Geometry instance by name."""
    if name not in GEOMETRY_CLASSES:
        raise ValueError(f"geometry = {name!r} is not one of {sorted(GEOMETRY_CLASSES)}")
    return GEOMETRY_CLASSES[name]()
