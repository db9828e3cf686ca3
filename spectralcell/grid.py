"""Periodic rectangular grids, their Fourier wavenumbers and FFT engines."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .fft import FFTEngine


def _check_size(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} = {value!r} must be an integer number of grid points")
    if value < 8 or value % 2:
        raise ValueError(f"{name} = {value} grid points is outside the allowed range: "
                         "an even integer >= 8")


def _check_length(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} = {value!r} must be a number (µm)")
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} = {value} µm is outside the allowed range: finite and > 0")


@dataclass(frozen=True, eq=True)
class Grid:
    """A doubly periodic, cell-centred rectangular grid.

    Parameters
    ----------
    shape : tuple of int
        Number of points ``(ny, nx)``; each even and >= 8 (non-square allowed).
    lengths : tuple of float
        Domain size ``(Ly, Lx)`` in µm.

    Notes
    -----
    Coordinates are staggered and centred on the origin,
    ``x_i = (i - nx/2 + 1/2) Δx`` for ``i = 0 … nx-1``, so that no point lies on
    ``x = 0`` (the mirrored axial grid relies on this: no point sits on
    ``r = 0``). Fields are stored as arrays of shape ``(ny, nx)``, Fourier
    coefficients as ``rfft2`` output of shape ``(ny, nx//2 + 1)``. First
    derivatives use wavenumbers whose Nyquist entry is zero (so that the
    derivative of a real field is real); second derivatives use the full
    wavenumbers.
    """

    shape: tuple
    lengths: tuple
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        shape, lengths = tuple(self.shape), tuple(self.lengths)
        if len(shape) != 2 or len(lengths) != 2:
            raise ValueError(f"shape = {shape} and lengths = {lengths} must each have two entries (y, x)")
        for name, value in zip(("ny", "nx"), shape):
            _check_size(name, value)
        for name, value in zip(("Ly", "Lx"), lengths):
            _check_length(name, value)
        object.__setattr__(self, "shape", tuple(int(n) for n in shape))
        object.__setattr__(self, "lengths", tuple(float(v) for v in lengths))

    @classmethod
    def square(cls, points: int, length: float) -> "Grid":
        """A square grid, ``points`` × ``points`` points over ``length`` × ``length`` µm²."""
        return cls((points, points), (length, length))

    def __repr__(self):
        (ny, nx), (ly, lx) = self.shape, self.lengths
        return f"Grid({ny}×{nx} points, {ly:g}×{lx:g} µm, Δ = {self.dy:.4g}×{self.dx:.4g} µm)"

    # -- real space ---------------------------------------------------------
    @property
    def dx(self) -> float:
        """Spacing along x, µm."""
        return self.lengths[1] / self.shape[1]

    @property
    def dy(self) -> float:
        """Spacing along y, µm."""
        return self.lengths[0] / self.shape[0]

    @property
    def spacing(self) -> float:
        """The larger of the two spacings, µm."""
        return max(self.dx, self.dy)

    @property
    def cell_area(self) -> float:
        """Area of one grid cell, µm²."""
        return self.dx * self.dy

    @cached_property
    def x(self) -> np.ndarray:
        """1D x coordinates, µm."""
        nx = self.shape[1]
        return (np.arange(nx) - nx / 2 + 0.5) * self.dx

    @cached_property
    def y(self) -> np.ndarray:
        """1D y coordinates, µm."""
        ny = self.shape[0]
        return (np.arange(ny) - ny / 2 + 0.5) * self.dy

    @cached_property
    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """2D arrays ``(X, Y)`` of shape ``(ny, nx)``, µm."""
        xx, yy = np.meshgrid(self.x, self.y, indexing="xy")
        return xx, yy

    @cached_property
    def inverse_x(self) -> np.ndarray:
        """1/x of the columns (1D, length nx), 1/µm: finite, the grid being
        staggered (no point on x = 0); the 1/r of the mirrored axial grid."""
        return 1.0 / np.ascontiguousarray(self.x, dtype=float)

    # -- Fourier space ------------------------------------------------------
    @cached_property
    def kx(self) -> np.ndarray:
        """Full wavenumbers along x, shape ``(1, nx//2+1)``, rad/µm."""
        return (2 * np.pi * np.fft.rfftfreq(self.shape[1], self.dx))[None, :]

    @cached_property
    def ky(self) -> np.ndarray:
        """Full wavenumbers along y, shape ``(ny, 1)``, rad/µm."""
        return (2 * np.pi * np.fft.fftfreq(self.shape[0], self.dy))[:, None]

    @cached_property
    def kx_derivative(self) -> np.ndarray:
        """x wavenumbers for first derivatives (Nyquist entry zero)."""
        k = self.kx.copy()
        k[0, -1] = 0.0
        return k

    @cached_property
    def ky_derivative(self) -> np.ndarray:
        """y wavenumbers for first derivatives (Nyquist entry zero)."""
        k = self.ky.copy()
        k[self.shape[0] // 2, 0] = 0.0
        return k

    @cached_property
    def kx_line(self) -> np.ndarray:
        """:attr:`kx` as a contiguous 1D array (length nx//2+1), rad/µm: the
        form the numba kernels take."""
        return np.ascontiguousarray(self.kx[0])

    @cached_property
    def ky_line(self) -> np.ndarray:
        """:attr:`ky` as a contiguous 1D array (length ny), rad/µm."""
        return np.ascontiguousarray(self.ky[:, 0])

    @cached_property
    def kx_derivative_line(self) -> np.ndarray:
        """:attr:`kx_derivative` as a contiguous 1D array, rad/µm."""
        return np.ascontiguousarray(self.kx_derivative[0])

    @cached_property
    def ky_derivative_line(self) -> np.ndarray:
        """:attr:`ky_derivative` as a contiguous 1D array, rad/µm."""
        return np.ascontiguousarray(self.ky_derivative[:, 0])

    @cached_property
    def inverse_k_squared(self) -> np.ndarray:
        """1/|k|² of the first-derivative wavenumbers, 0 where |k| = 0 (so
        that the Fourier-space inverse of an elliptic operator needs no
        branch), shape ``(ny, nx//2+1)``, µm²."""
        k2 = self.ky_derivative_line[:, None] ** 2 + self.kx_derivative_line[None, :] ** 2
        return np.divide(1.0, k2, out=np.zeros_like(k2), where=k2 > 0)

    @cached_property
    def k_squared(self) -> np.ndarray:
        """|k|² with full wavenumbers, shape ``(ny, nx//2+1)``, rad²/µm²."""
        return self.kx ** 2 + self.ky ** 2

    @cached_property
    def spectral_weights(self) -> np.ndarray:
        """Weights that make ``sum(w * conj(a_hat) * b_hat).real`` equal
        ``sum(a * b)`` for real fields a, b (Parseval for ``rfft2``)."""
        nx = self.shape[1]
        w = np.full((1, nx // 2 + 1), 2.0)
        w[0, 0] = 1.0
        if nx % 2 == 0:
            w[0, -1] = 1.0
        return w / (self.shape[0] * self.shape[1])

    # -- transforms ---------------------------------------------------------
    def fft_engine(self, backend: str = "auto", threads: int = 1) -> FFTEngine:
        """The :class:`~spectralcell.fft.FFTEngine` of this grid's shape for
        ``backend`` and ``threads``, made once per grid and reused (models
        on one grid share it, and with it its transform counters).

        Parameters
        ----------
        backend : {"auto", "pyfftw", "scipy"}
            Transform library (see :mod:`spectralcell.fft`).
        threads : int
            Threads per transform (>= 1).
        """
        key = ("fft_engine", backend, threads)
        engine = self._cache.get(key)
        if engine is None:
            engine = self._cache[key] = FFTEngine(self.shape, backend, threads)
        return engine

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {"shape": list(self.shape), "lengths": list(self.lengths)}
