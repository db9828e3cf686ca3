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


GEOMETRY_CLASSES = {cls.name: cls for cls in (PlaneStress, PlaneStrain)}


def make_geometry(name: str) -> Geometry:
    """Geometry instance by name."""
    if name not in GEOMETRY_CLASSES:
        raise ValueError(f"geometry = {name!r} is not one of {sorted(GEOMETRY_CLASSES)} "
                         "(axisymmetric is not implemented yet)")
    return GEOMETRY_CLASSES[name]()
