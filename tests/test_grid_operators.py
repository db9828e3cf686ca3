"""Tests of spectralcell.grid.Grid, spectralcell.operators and the spectral
methods of the geometries (strain, stress divergence).

Reference values are written out here: coordinates and wavenumbers from their
definitions, derivatives from closed-form calculus of smooth periodic
functions, transforms from numpy.fft (independent of spectralcell.fft).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectralcell import operators as op
from spectralcell.fft import FFTEngine, available_backends
from spectralcell.geometry import Axisymmetric, PlaneStrain, PlaneStress
from spectralcell.grid import Grid

NY, NX = 64, 96
LY, LX = 30.0, 50.0  # µm, deliberately non-square in points and in length
SPECTRAL_TOL = 1e-10


@pytest.fixture(scope="module")
def grid():
    return Grid((NY, NX), (LY, LX))


def rfft(a):
    return np.fft.rfft2(a)


def irfft(a_hat, grid):
    return np.fft.irfft2(a_hat, s=grid.shape)


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


# =============================================================================
# Grid
# =============================================================================
@pytest.mark.parametrize("shape, lengths", [((NY, NX), (LY, LX)), ((8, 10), (1.0, 3.0)),
                                            ((16, 16), (25.0, 25.0))])
def test_coordinates_staggered_and_symmetric(shape, lengths):
    g = Grid(shape, lengths)
    (ny, nx), (ly, lx) = shape, lengths
    for c, n, length, d in [(g.x, nx, lx, g.dx), (g.y, ny, ly, g.dy)]:
        assert c.shape == (n,)
        assert d == pytest.approx(length / n, rel=1e-15)
        assert c[0] == pytest.approx(-length / 2 + d / 2, rel=1e-14)
        assert c[-1] == pytest.approx(length / 2 - d / 2, rel=1e-14)
        np.testing.assert_allclose(np.diff(c), d, rtol=1e-12)
        np.testing.assert_allclose(c, -c[::-1], rtol=0, atol=1e-14 * length)
        assert abs(c.sum()) < 1e-12 * length * n
        assert np.abs(c).min() == pytest.approx(d / 2, rel=1e-12)  # no point at 0
        # written out: x_i = (i - n/2 + 1/2) Δ
        np.testing.assert_allclose(c, [(i - n / 2 + 0.5) * d for i in range(n)],
                                   rtol=0, atol=1e-13 * length)
    X, Y = g.coordinates
    assert X.shape == Y.shape == shape
    np.testing.assert_array_equal(X[3], g.x)
    np.testing.assert_array_equal(Y[:, 2], g.y)


def test_spacing_and_area():
    g = Grid((NY, NX), (LY, LX))
    assert g.dx == pytest.approx(LX / NX)
    assert g.dy == pytest.approx(LY / NY)
    assert g.spacing == pytest.approx(max(LX / NX, LY / NY))
    assert g.cell_area == pytest.approx(LX * LY / (NX * NY))
    sq = Grid.square(32, 20.0)
    assert sq.shape == (32, 32) and sq.lengths == (20.0, 20.0)


def test_cos_of_nyquist_vanishes_on_staggered_grid(grid):
    # On x_i = (i + 1/2 - n/2) Δx the x Nyquist mode is sin(π x/Δx) = ±(-1)^i;
    # cos(π x/Δx) is identically zero there.
    X, Y = grid.coordinates
    assert np.abs(np.cos(np.pi * X / grid.dx)).max() < 1e-12
    s = np.sin(np.pi * grid.x / grid.dx)
    np.testing.assert_allclose(np.abs(s), 1.0, rtol=1e-12)
    np.testing.assert_allclose(s[1:], -s[:-1], rtol=1e-12)


def test_wavenumbers(grid):
    # kx: 0, 1, ..., nx/2 times 2π/Lx; ky: 0 .. ny/2-1, -ny/2 .. -1 times 2π/Ly
    kx = 2 * np.pi / LX * np.arange(NX // 2 + 1)
    ky = 2 * np.pi / LY * np.concatenate([np.arange(NY // 2), np.arange(-NY // 2, 0)])
    # access the derivative versions first: they must not modify the full ones
    kxd, kyd = grid.kx_derivative, grid.ky_derivative
    assert grid.kx.shape == (1, NX // 2 + 1) and grid.ky.shape == (NY, 1)
    np.testing.assert_allclose(grid.kx[0], kx, rtol=1e-14)
    np.testing.assert_allclose(grid.ky[:, 0], ky, rtol=1e-14)
    np.testing.assert_allclose(grid.kx[0], 2 * np.pi * np.fft.rfftfreq(NX, grid.dx), rtol=1e-14)
    np.testing.assert_allclose(grid.ky[:, 0], 2 * np.pi * np.fft.fftfreq(NY, grid.dy), rtol=1e-14)
    assert abs(grid.kx[0, -1]) == pytest.approx(np.pi / grid.dx)  # full Nyquist kept
    assert abs(grid.ky[NY // 2, 0]) == pytest.approx(np.pi / grid.dy)

    # derivative wavenumbers: identical except the Nyquist entry, which is 0
    assert kxd.shape == grid.kx.shape and kyd.shape == grid.ky.shape
    assert kxd[0, -1] == 0.0 and kyd[NY // 2, 0] == 0.0
    np.testing.assert_array_equal(kxd[0, :-1], grid.kx[0, :-1])
    np.testing.assert_array_equal(np.delete(kyd[:, 0], NY // 2), np.delete(grid.ky[:, 0], NY // 2))

    k2 = kx[None, :] ** 2 + ky[:, None] ** 2
    assert grid.k_squared.shape == (NY, NX // 2 + 1)
    np.testing.assert_allclose(grid.k_squared, k2, rtol=1e-14)
    assert grid.k_squared[NY // 2, -1] == pytest.approx((np.pi / grid.dx) ** 2 + (np.pi / grid.dy) ** 2)


@pytest.mark.parametrize("shape", [(8, 8), (8, 10), (10, 8), (12, 18), (48, 80), (NY, NX)])
def test_parseval(shape):
    g = Grid(shape, (7.0, 13.0))
    rng = np.random.default_rng(sum(shape))
    a, b = rng.standard_normal(shape), rng.standard_normal(shape)
    a_hat, b_hat = rfft(a), rfft(b)
    w = g.spectral_weights
    assert np.broadcast_shapes(w.shape, a_hat.shape) == a_hat.shape
    assert np.sum(w * np.conj(a_hat) * b_hat).real == pytest.approx(np.sum(a * b), rel=1e-12, abs=1e-12)
    assert np.sum(w * np.abs(a_hat) ** 2) == pytest.approx(np.sum(a * a), rel=1e-12)
    # written out for even nx: 1 for kx = 0 and Nyquist, 2 between, over N
    expected = np.full(shape[1] // 2 + 1, 2.0)
    expected[[0, -1]] = 1.0
    np.testing.assert_allclose(w.ravel(), expected / (shape[0] * shape[1]), rtol=1e-15)


@settings(max_examples=30, deadline=None, database=None)
@given(ny=st.integers(4, 24).map(lambda n: 2 * n), nx=st.integers(4, 24).map(lambda n: 2 * n),
       seed=st.integers(0, 2**32 - 1))
def test_parseval_property(ny, nx, seed):
    g = Grid((ny, nx), (3.0, 5.0))
    rng = np.random.default_rng(seed)
    a, b = rng.standard_normal((ny, nx)), rng.standard_normal((ny, nx))
    lhs = np.sum(g.spectral_weights * np.conj(rfft(a)) * rfft(b)).real
    assert lhs == pytest.approx(np.sum(a * b), rel=1e-10, abs=1e-10 * np.sqrt(ny * nx))


@pytest.mark.parametrize("shape, name", [((7, 8), "ny"), ((8, 9), "nx"), ((6, 8), "ny"),
                                         ((8, 4), "nx"), ((0, 8), "ny"), ((8, -8), "nx"),
                                         ((8, 2), "nx")])
def test_bad_sizes(shape, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        Grid(shape, (1.0, 1.0))


@pytest.mark.parametrize("shape, name", [((8.0, 8), "ny"), ((8, 8.0), "nx"), (("8", 8), "ny"),
                                         ((True, 8), "ny"), ((8, None), "nx")])
def test_size_types(shape, name):
    with pytest.raises(TypeError, match=rf"\b{name}\b"):
        Grid(shape, (1.0, 1.0))


@pytest.mark.parametrize("lengths, name", [((0.0, 1.0), "Ly"), ((1.0, -2.0), "Lx"),
                                           ((math.inf, 1.0), "Ly"), ((1.0, math.nan), "Lx"),
                                           ((1.0, -math.inf), "Lx"), ((0, 1), "Ly")])
def test_bad_lengths(lengths, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        Grid((8, 8), lengths)


@pytest.mark.parametrize("lengths, name", [(("30", 1.0), "Ly"), ((1.0, None), "Lx"),
                                           ((True, 1.0), "Ly"), ((1.0, 1j), "Lx")])
def test_length_types(lengths, name):
    with pytest.raises(TypeError, match=rf"\b{name}\b"):
        Grid((8, 8), lengths)


@pytest.mark.parametrize("shape, lengths", [((8, 8, 8), (1.0, 1.0)), ((8,), (1.0, 1.0)),
                                            ((8, 8), (1.0,)), ((8, 8), (1.0, 1.0, 1.0))])
def test_wrong_number_of_entries(shape, lengths):
    with pytest.raises(ValueError, match="shape"):
        Grid(shape, lengths)


def test_numpy_scalars_accepted_and_normalised():
    g = Grid((np.int64(8), np.int32(10)), (np.float32(2.5), 3))
    assert g.shape == (8, 10) and all(type(n) is int for n in g.shape)
    assert g.lengths == (2.5, 3.0) and all(type(v) is float for v in g.lengths)
    assert Grid([8, 10], [2.5, 3.0]) == g
    assert g.to_dict() == {"shape": [8, 10], "lengths": [2.5, 3.0]}


# =============================================================================
# Operators against closed-form derivatives
# =============================================================================
def _sin(m, c):
    return (lambda t: np.sin(m * c * t), lambda t: m * c * np.cos(m * c * t),
            lambda t: -(m * c) ** 2 * np.sin(m * c * t))


def _cos(m, c):
    return (lambda t: np.cos(m * c * t), lambda t: -m * c * np.sin(m * c * t),
            lambda t: -(m * c) ** 2 * np.cos(m * c * t))


def _exp_sin(c):
    e = lambda t: np.exp(np.sin(c * t))  # noqa: E731
    return (e, lambda t: c * np.cos(c * t) * e(t),
            lambda t: c**2 * (np.cos(c * t) ** 2 - np.sin(c * t)) * e(t))


def _exp_cos(c):
    e = lambda t: np.exp(np.cos(c * t))  # noqa: E731
    return (e, lambda t: -c * np.sin(c * t) * e(t),
            lambda t: c**2 * (np.sin(c * t) ** 2 - np.cos(c * t)) * e(t))


def separable(grid, terms):
    """Sum of coef·F(x)·G(y) with value and derivatives f, fx, fy, fxx, fyy, fxy."""
    X, Y = grid.coordinates
    out = {k: np.zeros(grid.shape) for k in ("f", "fx", "fy", "fxx", "fyy", "fxy")}
    for coef, (F, F1, F2), (G, G1, G2) in terms:
        out["f"] += coef * F(X) * G(Y)
        out["fx"] += coef * F1(X) * G(Y)
        out["fy"] += coef * F(X) * G1(Y)
        out["fxx"] += coef * F2(X) * G(Y)
        out["fyy"] += coef * F(X) * G2(Y)
        out["fxy"] += coef * F1(X) * G1(Y)
    return out


A, B = 2 * np.pi / LX, 2 * np.pi / LY
ONE = (np.ones_like, np.zeros_like, np.zeros_like)


@pytest.fixture(scope="module")
def f(grid):
    # sin(2πx/Lx) cos(4πy/Ly) + exp(sin(2πx/Lx)) + exp(sin(2πx/Lx) + cos(2πy/Ly))
    # + a y-only term, so that an x/y swap or a wrong length shows up
    return separable(grid, [(1.0, _sin(1, A), _cos(2, B)), (1.0, _exp_sin(A), ONE),
                            (0.7, _exp_sin(A), _exp_cos(B)), (0.3, ONE, _sin(3, B))])


@pytest.fixture(scope="module")
def g(grid):
    return separable(grid, [(1.0, _cos(3, A), _sin(1, B)), (0.5, _exp_cos(A), _sin(2, B)),
                            (0.4, _sin(2, A), _exp_sin(B))])


def test_gradient(grid, f):
    grad = irfft(op.gradient(rfft(f["f"]), grid), grid)
    assert grad.shape == (2,) + grid.shape
    assert rel_err(grad[0], f["fx"]) < SPECTRAL_TOL
    assert rel_err(grad[1], f["fy"]) < SPECTRAL_TOL


def test_divergence(grid, f, g):
    v_hat = np.stack([rfft(f["f"]), rfft(g["f"])])
    div = irfft(op.divergence(v_hat, grid), grid)
    assert div.shape == grid.shape
    assert rel_err(div, f["fx"] + g["fy"]) < SPECTRAL_TOL


def test_laplacian(grid, f):
    lap = irfft(op.laplacian(rfft(f["f"]), grid), grid)
    assert rel_err(lap, f["fxx"] + f["fyy"]) < SPECTRAL_TOL


def test_hessian(grid, f):
    h = irfft(op.hessian(rfft(f["f"]), grid), grid)
    assert h.shape == (3,) + grid.shape
    assert rel_err(h[0], f["fxx"]) < SPECTRAL_TOL
    assert rel_err(h[1], f["fyy"]) < SPECTRAL_TOL
    assert rel_err(h[2], f["fxy"]) < SPECTRAL_TOL


def test_symmetric_gradient(grid, f, g):
    u_hat = np.stack([rfft(f["f"]), rfft(g["f"])])  # u = (f, g)
    eps = irfft(op.symmetric_gradient(u_hat, grid), grid)
    assert eps.shape == (3,) + grid.shape
    assert rel_err(eps[0], f["fx"]) < SPECTRAL_TOL
    assert rel_err(eps[1], g["fy"]) < SPECTRAL_TOL
    assert rel_err(eps[2], 0.5 * (f["fy"] + g["fx"])) < SPECTRAL_TOL


def test_tensor_divergence(grid, f, g):
    h = separable(grid, [(1.0, _sin(2, A), _sin(1, B)), (0.8, _exp_cos(A), _exp_sin(B))])
    sigma_hat = np.stack([rfft(f["f"]), rfft(g["f"]), rfft(h["f"])])  # (σxx, σyy, σxy)
    div = irfft(op.tensor_divergence(sigma_hat, grid), grid)
    assert div.shape == (2,) + grid.shape
    assert rel_err(div[0], f["fx"] + h["fy"]) < SPECTRAL_TOL
    assert rel_err(div[1], h["fx"] + g["fy"]) < SPECTRAL_TOL


@pytest.mark.parametrize("backend", available_backends())
def test_operators_through_fft_engine(grid, f, backend):
    engine = FFTEngine(grid.shape, backend=backend)
    grad = engine.inverse(op.gradient(engine.forward(f["f"]), grid))
    assert rel_err(grad[0], f["fx"]) < SPECTRAL_TOL
    assert rel_err(grad[1], f["fy"]) < SPECTRAL_TOL
    h = engine.inverse(op.hessian(engine.forward(f["f"]), grid))
    assert rel_err(h[2], f["fxy"]) < SPECTRAL_TOL


# -- the grid's kernel wavenumbers and FFT engines -------------------------------
def test_wavenumber_lines_and_inverse_k_squared(grid):
    """The 1D contiguous wavenumbers the kernels take are the grid's 2D
    ones; 1/|k|² is of the first-derivative wavenumbers, 0 where they vanish."""
    for line, full in ((grid.kx_line, grid.kx[0]), (grid.ky_line, grid.ky[:, 0]),
                       (grid.kx_derivative_line, grid.kx_derivative[0]),
                       (grid.ky_derivative_line, grid.ky_derivative[:, 0])):
        assert line.ndim == 1 and line.flags.c_contiguous
        np.testing.assert_array_equal(line, full)
    assert grid.kx_line is grid.kx_line  # cached
    k2 = grid.kx_derivative ** 2 + grid.ky_derivative ** 2
    inverse = grid.inverse_k_squared
    assert inverse.shape == (NY, NX // 2 + 1)
    np.testing.assert_allclose(inverse[k2 > 0] * k2[k2 > 0], 1.0, rtol=1e-14)
    # zero exactly where both first-derivative wavenumbers vanish: k = 0 and
    # the Nyquist entries (zeroed), (0, 0), (0, nx/2), (ny/2, 0), (ny/2, nx/2)
    np.testing.assert_array_equal(np.argwhere(inverse == 0.0),
                                  [[0, 0], [0, NX // 2], [NY // 2, 0], [NY // 2, NX // 2]])
    np.testing.assert_allclose(grid.inverse_x * grid.x, 1.0, rtol=1e-15)


def test_fft_engine_is_made_once_per_grid_backend_and_threads(grid):
    engine = grid.fft_engine("scipy")
    assert engine is grid.fft_engine("scipy", 1)
    assert engine.shape == grid.shape and engine.backend == "scipy" and engine.threads == 1
    assert grid.fft_engine("scipy", 2) is not engine
    assert grid.fft_engine("scipy", 2).threads == 2
    # an equal grid is another object with engines of its own; equality and
    # hashing ignore the cache
    twin = Grid((NY, NX), (LY, LX))
    assert twin == grid and hash(twin) == hash(grid)
    assert twin.fft_engine("scipy") is not engine
    with pytest.raises(ValueError, match="backend"):
        grid.fft_engine("numpy")


# -- the geometries' strain and stress divergence --------------------------------
def _displacement(f, g):
    return np.stack([f["f"], g["f"]])


@pytest.mark.parametrize("geometry", [PlaneStress(), PlaneStrain(), Axisymmetric()])
def test_geometry_strain_against_closed_form(grid, f, g, geometry):
    """ε = ½(∇u + ∇uᵀ) of u = (f, g) on the non-square grid, in-plane
    components, the same in every geometry (the hoop strain is apart)."""
    engine = FFTEngine(grid.shape, "scipy")
    strain = geometry.strain(engine, grid, engine.forward(_displacement(f, g)))
    assert strain.shape == (3,) + grid.shape
    assert rel_err(strain[0], f["fx"]) < SPECTRAL_TOL
    assert rel_err(strain[1], g["fy"]) < SPECTRAL_TOL
    assert rel_err(strain[2], 0.5 * (f["fy"] + g["fx"])) < SPECTRAL_TOL


def _varying_moduli(h):
    """μ, λ, s and their derivatives: smooth, varying fields."""
    mu = 1.0 + 0.2 * h["f"]
    lam = 0.5 + 0.1 * h["f"]
    active = 0.3 * h["f"]
    return mu, lam, active, (0.2 * h["fx"], 0.2 * h["fy"]), (0.1 * h["fx"], 0.1 * h["fy"])


def test_plane_stress_divergence_against_closed_form(grid, f, g):
    """∇·(2μ ε + (λ tr ε + s) 1) with varying μ, λ, s, by the product rule."""
    h = separable(grid, [(0.5, _sin(2, A), _sin(1, B)), (0.4, _exp_cos(A), _exp_sin(B))])
    mu, lam, active, (mu_x, mu_y), (lam_x, lam_y) = _varying_moduli(h)
    engine = FFTEngine(grid.shape, "scipy")
    u_hat = engine.forward(_displacement(f, g))
    geometry = PlaneStrain()
    strain = geometry.strain(engine, grid, u_hat)
    divergence = geometry.stress_divergence(engine, grid, strain, mu, lam, active, u_hat)
    trace = f["fx"] + g["fy"]
    shear = f["fy"] + g["fx"]
    expected_x = (2 * mu_x * f["fx"] + 2 * mu * f["fxx"] + lam_x * trace
                  + lam * (f["fxx"] + g["fxy"]) + 0.3 * h["fx"]
                  + mu_y * shear + mu * (f["fyy"] + g["fxy"]))
    expected_y = (mu_x * shear + mu * (f["fxy"] + g["fxx"]) + 2 * mu_y * g["fy"]
                  + 2 * mu * g["fyy"] + lam_y * trace + lam * (f["fxy"] + g["fyy"])
                  + 0.3 * h["fy"])
    assert divergence.shape == (2,) + grid.shape
    assert rel_err(divergence[0], expected_x) < 1e-9
    assert rel_err(divergence[1], expected_y) < 1e-9
    # the plane geometries agree with each other (the moduli carry the thickness)
    np.testing.assert_array_equal(
        PlaneStress().stress_divergence(engine, grid, strain, mu, lam, active, u_hat),
        divergence)


def test_axisymmetric_stress_divergence_adds_the_hoop_terms(grid, f, g):
    """(r, z): the plane divergence of (σ_rr, σ_zz, σ_rz), with ε_θθ = u_r/r
    in tr ε, plus (σ_rr − σ_θθ)/r and σ_rz/r, against numpy's composition
    of the operators (the real u given or transformed back from û)."""
    h = separable(grid, [(0.5, _cos(2, A), _sin(1, B))])
    mu, lam, active, _, _ = _varying_moduli(h)
    engine = FFTEngine(grid.shape, "scipy")
    u = _displacement(f, g)
    u_hat = engine.forward(u)
    geometry = Axisymmetric()
    strain = geometry.strain(engine, grid, u_hat)
    hoop = u[0] / grid.x
    isotropic = lam * (strain[0] + strain[1] + hoop) + active
    stress = np.stack([2 * mu * strain[0] + isotropic, 2 * mu * strain[1] + isotropic,
                       2 * mu * strain[2]])
    expected = irfft(op.tensor_divergence(rfft(stress), grid), grid)
    expected[0] += (stress[0] - (2 * mu * hoop + isotropic)) / grid.x
    expected[1] += stress[2] / grid.x
    for given in (u, None):
        divergence = geometry.stress_divergence(engine, grid, strain, mu, lam, active, u_hat,
                                                given)
        np.testing.assert_allclose(divergence, expected, rtol=0,
                                   atol=1e-11 * np.abs(expected).max())
    np.testing.assert_array_equal(geometry.inverse_radius(grid), 1.0 / grid.x)
    assert PlaneStrain().inverse_radius(grid) is None


def test_strain_invariants_and_stress_trace_per_geometry(grid, f, g):
    """tr ε, ε:ε and tr Σ: in-plane in the plane, with ε_θθ = u_r/r (and
    σ_θθ in the trace) in axial symmetry."""
    rng = np.random.default_rng(7)
    strain = rng.standard_normal((3,) + grid.shape)
    u = _displacement(f, g)
    mu, lam, active = 1.0 + rng.random(grid.shape), rng.random(grid.shape), rng.random(grid.shape)
    divergence = strain[0] + strain[1]
    trace, squares = PlaneStrain().strain_invariants(strain, u, grid)
    np.testing.assert_allclose(trace, divergence)
    np.testing.assert_allclose(squares, strain[0] ** 2 + strain[1] ** 2 + 2 * strain[2] ** 2)
    np.testing.assert_allclose(PlaneStress().stress_trace(divergence, u, mu, lam, active, grid),
                               2 * (mu + lam) * divergence + 2 * active)
    hoop = u[0] / grid.x
    trace, squares = Axisymmetric().strain_invariants(strain, u, grid)
    np.testing.assert_allclose(trace, divergence + hoop)
    np.testing.assert_allclose(squares, strain[0] ** 2 + strain[1] ** 2 + 2 * strain[2] ** 2
                               + hoop ** 2)
    np.testing.assert_allclose(Axisymmetric().stress_trace(divergence, u, mu, lam, active, grid),
                               (2 * mu + 3 * lam) * (divergence + hoop) + 3 * active)
    assert PlaneStress().stress_thickness(2.5) == 2.5
    assert PlaneStrain().stress_thickness(2.5) == Axisymmetric().stress_thickness(2.5) == 1.0


# -- identities ----------------------------------------------------------------
def band_limited(grid, seed, components=()):
    """rfft2 coefficients of a random real field with no Nyquist content."""
    rng = np.random.default_rng(seed)
    a_hat = rfft(rng.standard_normal(components + grid.shape))
    a_hat[..., grid.shape[0] // 2, :] = 0.0
    a_hat[..., -1] = 0.0
    return a_hat


def test_div_grad_is_laplacian_below_nyquist(grid):
    f_hat = band_limited(grid, 1)
    lhs = op.divergence(op.gradient(f_hat, grid), grid)
    assert rel_err(lhs, op.laplacian(f_hat, grid)) < 1e-13


def test_hessian_trace_is_laplacian(grid):
    f_hat = rfft(np.random.default_rng(2).standard_normal(grid.shape))  # Nyquist included
    h = op.hessian(f_hat, grid)
    assert rel_err(h[0] + h[1], op.laplacian(f_hat, grid)) < 1e-13


def test_div_of_strain_below_nyquist(grid):
    # ∇·ε(u) = ½ Δu + ½ ∇(∇·u)
    u_hat = band_limited(grid, 3, (2,))
    lhs = op.tensor_divergence(op.symmetric_gradient(u_hat, grid), grid)
    rhs = 0.5 * op.laplacian(u_hat, grid) + 0.5 * op.gradient(op.divergence(u_hat, grid), grid)
    assert rel_err(lhs, rhs) < 1e-13


def test_nyquist_modes(grid):
    X, Y = grid.coordinates
    nyq_x = np.sin(np.pi * X / grid.dx) * np.cos(2 * np.pi * Y / LY)
    nyq_y = np.sin(np.pi * Y / grid.dy) * np.sin(2 * np.pi * X / LX)
    zero_tol = 1e-12 * np.abs(rfft(nyq_x)).max()
    # first derivatives across the Nyquist direction vanish ...
    assert np.abs(op.gradient(rfft(nyq_x), grid)[0]).max() < zero_tol
    assert np.abs(op.gradient(rfft(nyq_y), grid)[1]).max() < zero_tol
    assert np.abs(op.hessian(rfft(nyq_x), grid)[2]).max() < zero_tol
    assert np.abs(op.divergence(np.stack([rfft(nyq_x), rfft(nyq_y)]), grid)).max() < zero_tol
    # ... the other direction is differentiated exactly ...
    d = irfft(op.gradient(rfft(nyq_x), grid)[1], grid)
    expected = -2 * np.pi / LY * np.sin(np.pi * X / grid.dx) * np.sin(2 * np.pi * Y / LY)
    assert rel_err(d, expected) < 1e-12
    # ... and second derivatives use the full Nyquist wavenumber
    hxx = irfft(op.hessian(rfft(nyq_x), grid)[0], grid)
    assert rel_err(hxx, -(np.pi / grid.dx) ** 2 * nyq_x) < 1e-12
    lap = irfft(op.laplacian(rfft(nyq_y), grid), grid)
    assert rel_err(lap, -((np.pi / grid.dy) ** 2 + A**2) * nyq_y) < 1e-12


def test_highest_non_nyquist_mode_is_differentiated(grid):
    X, _ = grid.coordinates
    k = (NX // 2 - 1) * A
    d = irfft(op.gradient(rfft(np.sin(k * X)), grid)[0], grid)
    assert rel_err(d, k * np.cos(k * X)) < 1e-12


@pytest.mark.parametrize("name, apply", [
    ("gradient", lambda a, g: op.gradient(a, g)),
    ("divergence", lambda a, g: op.divergence(np.stack([a, 0.5 * a]), g)),
    ("hessian", lambda a, g: op.hessian(a, g)),
    ("symmetric_gradient", lambda a, g: op.symmetric_gradient(np.stack([a, 0.5 * a]), g)),
    ("tensor_divergence", lambda a, g: op.tensor_divergence(np.stack([a, 0.5 * a, -a]), g)),
])
def test_derivatives_of_real_fields_are_real_spectra(grid, name, apply):
    # The output must be the rfft2 of a real field: transforming back and forth
    # loses nothing. A non-zero Nyquist wavenumber in a first derivative makes
    # the Nyquist coefficients anti-Hermitian, which irfft2 silently drops.
    a_hat = rfft(np.random.default_rng(4).standard_normal(grid.shape))
    out = apply(a_hat, grid)
    np.testing.assert_allclose(rfft(irfft(out, grid)), out, rtol=0, atol=1e-12 * np.abs(out).max())


# -- an under-resolved-ish smooth profile ---------------------------------------
def gaussian_error(points, lengths, sigma, centre=(2.3, -1.7)):
    grid = Grid(points, lengths)
    X, Y = grid.coordinates
    xc, yc = X - centre[0], Y - centre[1]
    f = np.exp(-(xc**2 + yc**2) / (2 * sigma**2))
    fx, fy = -xc / sigma**2 * f, -yc / sigma**2 * f
    lap = ((xc**2 + yc**2) / sigma**4 - 2 / sigma**2) * f
    f_hat = rfft(f)
    grad = irfft(op.gradient(f_hat, grid), grid)
    err_grad = max(np.abs(grad[0] - fx).max(), np.abs(grad[1] - fy).max()) / np.abs(fx).max()
    err_lap = rel_err(irfft(op.laplacian(f_hat, grid), grid), lap)
    return err_grad, err_lap


def test_gaussian_profile_accuracy_and_convergence():
    # σ = 1.5 grid spacings on the coarse grid (e^{-1/2} full width 2σ = 3 Δ).
    coarse = Grid((48, 80), (LY, LX))
    assert coarse.dx == pytest.approx(coarse.dy)
    sigma = 1.5 * coarse.dx
    err_coarse = gaussian_error((48, 80), (LY, LX), sigma)
    err_fine = gaussian_error((96, 160), (LY, LX), sigma)
    for ec, ef in zip(err_coarse, err_fine):
        assert ec < 1e-3
        assert ef < ec / 10
    assert max(err_fine) < 1e-10  # spectral convergence, not algebraic
