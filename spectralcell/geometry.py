"""Geometries: how strain, stress, its divergence and volumes are formed.

The plane geometries share the Cartesian spectral operators; they differ in
the Lamé conversion (:func:`spectralcell.units.lame_coefficients`) and in the
meaning of the moduli (thickness-integrated in plane stress). Axial symmetry
(a mirrored (r, z) grid with 1/r terms, docs/model.md, "Axisymmetric
operators" and "Axial symmetry: the mirrored grid") plugs in behind the same interface: the model and the
diagnostics ask the geometry for the strain, the stress divergence, the
stress trace, the strain invariants and the volume element, and never test
which geometry they have.

The spectral work goes through the numba kernels of the time step
(:mod:`spectralcell.kernels`), so that the step and the diagnostics use one
implementation of the strain.
"""

from __future__ import annotations

import numpy as np

from . import kernels, units


def normal_curvature(grad, hessian, floor: float):
    """n·H·n − Δφ (1/µm²) with n = ∇φ/|∇φ|, |∇φ|² regularised by ``floor``
    (1/µm²): κ|∇φ| of the level sets of φ in the plane (docs/model.md,
    "Phase-field equation"). ``grad`` is ``(∂x φ, ∂y φ)``, ``hessian``
    ``(∂xx φ, ∂yy φ, ∂xy φ)``."""
    gx, gy = grad
    gx2, gy2 = gx * gx, gy * gy
    normal_second = (gx2 * hessian[0] + gy2 * hessian[1] + 2.0 * gx * gy * hessian[2]) / (
        gx2 + gy2 + floor)
    return normal_second - hessian[0] - hessian[1]


class Geometry:
    """Interface of a geometry. Components of vectors are ``(x, y)`` on the grid.

    The spectral methods take the model's :class:`~spectralcell.fft.FFTEngine`
    and the :class:`~spectralcell.grid.Grid` (its wavenumbers); strains are
    the in-plane components ``(ε_xx, ε_yy, ε_xy)`` as real ``(3, ny, nx)``
    arrays, moduli μ(x), λ(x) and the active stress s(x) real fields.
    """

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

    def stress_thickness(self, thickness: float) -> float:
        """The factor that turns a stress (kPa) into the model's stress:
        1 here, the cell height d = ``thickness`` (µm) in plane stress, whose
        stresses are thickness-integrated (docs/model.md, "Geometries and
        Lamé coefficients")."""
        return 1.0

    def inverse_radius(self, grid):
        """1/r of the grid columns (signed, 1/µm) where the geometry has a
        radius (axial symmetry), else None."""
        return None

    def volume_weight(self, grid):
        """Measure of one grid cell at every point (µm² for the plane geometries)."""
        raise NotImplementedError

    def integrate(self, field, grid):
        """∫ field dΩ with the geometry's measure."""
        return float(np.sum(field * self.volume_weight(grid)))

    def corner_weight(self, grid):
        """Measure of the dual cell of each cell corner (the rotated
        discretisation's energy sums over the corners): the grid cell's
        area in the plane."""
        return grid.cell_area

    def for_discretisation(self, discretisation: str) -> "Geometry":
        """The geometry as the mechanics' ``discretisation`` needs it (this
        one; axial symmetry has a variant for the rotated stencil)."""
        return self

    # -- mechanics ---------------------------------------------------------
    @staticmethod
    def strain(fft, grid, displacement_hat):
        """In-plane strain ε = ½(∇u + ∇uᵀ) by spectral first derivatives.

        The one strain of the package: the time step and the diagnostics
        both use it (3 inverse FFTs).

        Parameters
        ----------
        fft : FFTEngine
            The engine of the grid's shape.
        grid : Grid
        displacement_hat : ndarray
            û, rfft2 coefficients of u (µm), ``(2, ny, nx//2+1)``.

        Returns
        -------
        ndarray
            ``(ε_xx, ε_yy, ε_xy)``, real, dimensionless, ``(3, ny, nx)``.
        """
        kxd, kyd, scale = grid.kx_derivative_line, grid.ky_derivative_line, fft.inverse_scale
        return fft.inverse_each(3, lambda component, out: kernels.strain_hat(
            displacement_hat, component, kxd, kyd, scale, out))

    @staticmethod
    def _divergence(fft, grid, stress_hat):
        """Real ∇·σ of the coefficients of ``(σ_xx, σ_yy, σ_xy)`` (2 inverse FFTs)."""
        kxd, kyd, scale = grid.kx_derivative_line, grid.ky_derivative_line, fft.inverse_scale
        return fft.inverse_each(2, lambda component, out: kernels.divergence_hat(
            stress_hat, component, kxd, kyd, scale, out))

    def stress_divergence(self, fft, grid, strain, shear_modulus, lame_lambda, active_stress,
                          displacement_hat, displacement=None):
        """∇·σ of σ = 2 μ ε + (λ tr ε + s) 1 (5 FFTs: 3 forward, 2 inverse).

        Parameters
        ----------
        fft : FFTEngine
        grid : Grid
        strain : ndarray
            :meth:`strain` of ``displacement_hat``, ``(3, ny, nx)``.
        shear_modulus, lame_lambda, active_stress : ndarray
            μ(x), λ(x) and s(x), ``(ny, nx)``: nN/µm in plane stress, kPa
            otherwise.
        displacement_hat : ndarray
            û (µm), ``(2, ny, nx//2+1)``.
        displacement : ndarray, optional
            The real u (µm); not needed in the plane.

        Returns
        -------
        ndarray
            ∇·σ, real ``(2, ny, nx)``: nN/µm² in plane stress, nN/µm³
            otherwise.
        """
        mu, lam = shear_modulus, lame_lambda
        stress_hat = fft.forward_each(3, lambda component, out: kernels.stress_component(
            strain, mu, lam, active_stress, component, out))
        return self._divergence(fft, grid, stress_hat)

    def strain_invariants(self, strain, displacement, grid):
        """tr ε and ε:ε = Σ ε_ij² of the full strain (dimensionless)."""
        return (strain[0] + strain[1],
                strain[0] ** 2 + strain[1] ** 2 + 2.0 * strain[2] ** 2)

    def stress_trace(self, divergence, displacement, shear_modulus, lame_lambda,
                     active_stress, grid):
        """tr Σ of σ = 2με + λ tr ε 1 + s 1 from ∇·u = ``divergence``
        (dimensionless) and the moduli (the stress unit): the in-plane trace
        σ_xx + σ_yy = 2(μ + λ) ∇·u + 2s. ``displacement`` (µm) enters in
        axial symmetry only."""
        return 2.0 * (shear_modulus + lame_lambda) * divergence + 2.0 * active_stress

    # -- phase fields ------------------------------------------------------
    def curvature(self, grad, hessian, floor, grid):
        """κ|∇φ| (1/µm²) of the level sets of φ, κ = −∇·(∇φ/|∇φ|) their
        curvature (mean curvature of the surface in 3D): n·H·n − Δφ in the
        plane (:func:`normal_curvature`; ``floor`` regularises |∇φ|², 1/µm²)."""
        return normal_curvature(grad, hessian, floor)

    def __repr__(self):
        return f"{type(self).__name__}()"


class _Plane(Geometry):
    def volume_weight(self, grid):
        return grid.cell_area


class PlaneStress(_Plane):
    """A thin spread cell of height d: moduli and stresses are thickness-integrated."""

    name = "plane-stress"

    def stress_thickness(self, thickness: float) -> float:
        return thickness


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
    See docs/model.md, "Axial symmetry: the mirrored grid".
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

    def inverse_radius(self, grid):
        """1/r of the grid columns: signed (odd in r), the grid mirroring r."""
        return grid.inverse_x

    def output_columns(self, grid) -> slice:
        return slice(grid.shape[1] // 2, None)

    def stress_divergence(self, fft, grid, strain, shear_modulus, lame_lambda, active_stress,
                          displacement_hat, displacement=None):
        """∇·σ of (σ_rr, σ_zz, σ_rz): the plane spectral divergence plus the
        terms (σ_rr − σ_θθ)/r and σ_rz/r, with the hoop strain ε_θθ = u_r/r
        in tr ε (the same 5 FFTs as in the plane, one more when the real u,
        ``displacement``, is not given)."""
        if displacement is None:
            displacement = fft.inverse(displacement_hat)
        stress, hoop = fft.empty_real((3,)), np.empty((2,) + grid.shape)
        kernels.axisymmetric_stress(strain, displacement[0], grid.inverse_x, shear_modulus,
                                    lame_lambda, active_stress, stress, hoop)
        divergence = self._divergence(fft, grid, fft.forward(stress))
        divergence += hoop
        return divergence

    def strain_invariants(self, strain, displacement, grid):
        """tr ε and ε:ε with the hoop strain ε_θθ = u_r/r in both."""
        trace, squares = super().strain_invariants(strain, displacement, grid)
        hoop = displacement[0] * grid.inverse_x
        return trace + hoop, squares + hoop ** 2

    def stress_trace(self, divergence, displacement, shear_modulus, lame_lambda,
                     active_stress, grid):
        """The full trace σ_rr + σ_zz + σ_θθ = (2μ + 3λ) tr ε + 3s, with
        tr ε = ∇·u + u_r/r."""
        trace = divergence + displacement[0] * grid.inverse_x
        return (2.0 * shear_modulus + 3.0 * lame_lambda) * trace + 3.0 * active_stress

    def curvature(self, grad, hessian, floor, grid):
        """κ|∇φ| with κ the mean curvature of the surface of revolution: the
        plane n·H·n − Δφ minus the azimuthal term (1/r)∂_r φ of the 3D
        Laplacian (2/R on a sphere)."""
        return normal_curvature(grad, hessian, floor) - grid.inverse_x * grad[0]

    def corner_weight(self, grid):
        """W_c = π|r_c| Δr Δz of the cell corners, ``(1, nx)``: the
        trapezoidal rule of 2πr dr dz at the corner radii r_c = x_i + Δr/2
        (0 on the axis; see :mod:`spectralcell.staggered_axi`)."""
        nx = grid.shape[1]
        radius = (np.arange(nx) - nx // 2 + 1) * grid.dx
        return (np.pi * np.abs(radius) * grid.dx * grid.dy)[np.newaxis, :]

    def for_discretisation(self, discretisation: str) -> "Geometry":
        """:class:`RotatedAxisymmetric` for ``"rotated"``, else this one."""
        return RotatedAxisymmetric() if discretisation == "rotated" else self


class RotatedAxisymmetric(Axisymmetric):
    """Axial symmetry with the rotated discretisation of the mechanics
    (:mod:`spectralcell.staggered_axi`): the corner energy Σ_c W_c ε:C:ε
    makes the weighted system symmetric positive definite in the plain
    inner product (conjugate gradients solve it), and its constant
    reference holds every 1/r term, so the constant-reference solve is
    stable here (``"semi-implicit"`` is allowed). Everything else is
    :class:`Axisymmetric`'s."""

    symmetric_operator = True
    explicit_mechanics = True

    def volume_weight(self, grid):
        """π|r| Δr Δz per point, the volume of its dual cell between its two
        corners, with no end correction at the axis: the measure of the
        stencil's force balance and of its dissipation, so that readings
        and energies are those of the discrete dynamics (the end
        correction would make the two columns next to the axis 9 % stiffer
        than their load)."""
        return np.pi * np.abs(grid.coordinates[0]) * grid.dx * grid.dy

    def for_discretisation(self, discretisation: str) -> "Geometry":
        return self if discretisation == "rotated" else Axisymmetric()


GEOMETRY_CLASSES = {cls.name: cls for cls in (PlaneStress, PlaneStrain, Axisymmetric)}


def make_geometry(name: str) -> Geometry:
    """Geometry instance by name."""
    if name not in GEOMETRY_CLASSES:
        raise ValueError(f"geometry = {name!r} is not one of {sorted(GEOMETRY_CLASSES)}")
    return GEOMETRY_CLASSES[name]()
