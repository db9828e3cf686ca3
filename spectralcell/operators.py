"""Pure pseudo-spectral operators on Fourier coefficients.

Every function takes ``rfft2`` coefficients (names ending in ``_hat``) and a
:class:`~spectralcell.grid.Grid`, and returns coefficients. Vectors are
stacked as ``(x, y)`` components along the first axis; symmetric tensors as
``(xx, yy, xy)``.
"""

from __future__ import annotations

import numpy as np


def gradient(field_hat, grid):
    """∇f: ``(∂x f, ∂y f)``."""
    return np.stack([1j * grid.kx_derivative * field_hat, 1j * grid.ky_derivative * field_hat])


def divergence(vector_hat, grid):
    """∇·v = ∂x v_x + ∂y v_y."""
    return 1j * (grid.kx_derivative * vector_hat[0] + grid.ky_derivative * vector_hat[1])


def laplacian(field_hat, grid):
    """Δf = ∂xx f + ∂yy f (full wavenumbers)."""
    return -grid.k_squared * field_hat


def hessian(field_hat, grid):
    """Second derivatives ``(∂xx f, ∂yy f, ∂xy f)``."""
    return np.stack([-grid.kx ** 2 * field_hat, -grid.ky ** 2 * field_hat,
                     -grid.kx_derivative * grid.ky_derivative * field_hat])


def symmetric_gradient(vector_hat, grid):
    """Strain ε = ½(∇u + ∇uᵀ): ``(ε_xx, ε_yy, ε_xy)``.

    The readable definition that the tests hold the kernels to; the package
    forms strains with :meth:`spectralcell.geometry.Geometry.strain` (the
    time step's kernels) only."""
    ikx, iky = 1j * grid.kx_derivative, 1j * grid.ky_derivative
    return np.stack([ikx * vector_hat[0], iky * vector_hat[1],
                     0.5 * (iky * vector_hat[0] + ikx * vector_hat[1])])


def tensor_divergence(tensor_hat, grid):
    """∇·σ for a symmetric tensor ``(σ_xx, σ_yy, σ_xy)``:
    ``(∂x σ_xx + ∂y σ_xy, ∂x σ_xy + ∂y σ_yy)`` (the tests' reference of
    :meth:`spectralcell.geometry.Geometry.stress_divergence`)."""
    ikx, iky = 1j * grid.kx_derivative, 1j * grid.ky_derivative
    return np.stack([ikx * tensor_hat[0] + iky * tensor_hat[2],
                     ikx * tensor_hat[2] + iky * tensor_hat[1]])
