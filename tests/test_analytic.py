"""Tests of spectralcell.analytic against theory, independent of its implementation.

The reference quantities (Lamé coefficients, closed forms, the ODE and the
multipoint boundary-value problem solved with scipy.integrate.solve_bvp) are
written out here from the physics, not taken from the module.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from spectralcell.analytic import AdheredDisk, adhered_disk_displacement

R_C = 12.5  # µm
E_C = 1.0  # kPa
NU = 0.5
D = 1.0  # µm
Y0 = 0.8  # nN/µm³
SIGMA0 = 1.0  # kPa


def lame(E, nu, d=1.0, geometry="plane-stress"):
    """(λ, μ) written out from the definitions."""
    if geometry == "plane-stress":
        return nu * E * d / (1 - nu**2), E * d / (2 * (1 + nu))
    return nu * E / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def make(**overrides):
    params = dict(
        cell_radius=R_C,
        nucleus_radius=0.5 * R_C,
        cytoplasm_modulus=E_C,
        nucleus_modulus=10 * E_C,
        adhesion=Y0,
        active_stress=SIGMA0,
        cytoplasm_poisson=NU,
        nucleus_poisson=NU,
        thickness=D,
    )
    params.update(overrides)
    return AdheredDisk(**params), params


# ----------------------------------------------------------------------
# independent reference: multipoint BVP with solve_bvp
# ----------------------------------------------------------------------
def region_table(p):
    """Regions (start, end, λ, μ, s, Y) built from the parameters alone."""
    geometry = p.get("geometry", "plane-stress")
    d = p.get("thickness", 1.0) if geometry == "plane-stress" else 1.0
    f = p.get("f", 0.0)
    R_N, R_Y, Rc = p["nucleus_radius"], p.get("ring_radius", 0.0), p["cell_radius"]
    cuts = sorted({x for x in (R_N, R_Y) if 0 < x < Rc})
    edges = [0.0] + cuts + [Rc]
    table = []
    for a, b in zip(edges[:-1], edges[1:]):
        nucleus = b <= R_N
        E = p["nucleus_modulus"] if nucleus else p["cytoplasm_modulus"]
        nu = p.get("nucleus_poisson", 0.5) if nucleus else p.get("cytoplasm_poisson", 0.5)
        lam, mu = lame(E, nu, p.get("thickness", 1.0), geometry)
        s = (1 - f) * p["active_stress"] * d if nucleus else p["active_stress"] * d
        Y = p["adhesion"] if (R_Y == 0 or a >= R_Y) else 0.0
        table.append((a, b, lam, mu, s, Y))
    return table


def bvp_reference(p, radii):
    """u(r) from solve_bvp on the stacked multi-region problem.

    Region k is mapped to t in [0, 1] (r = a_k + t (b_k - a_k)) and all
    regions are integrated simultaneously; the boundary conditions couple
    y_k(t=1) to y_{k+1}(t=0).  Region 0 (containing the axis) uses
    w = u/r, p = dw/dr, for which the equation is w'' + 3 w'/r = (Y/M) w,
    a regular-singular problem handled by solve_bvp's S/x term
    (condition p(0) = 0).  The other regions use (u, Σ_rr):
        u'  = (Σ - s - λ u/r) / M,   M = λ + 2μ
        Σ'  = 2μ (u/r - u') / r + Y u.
    """
    table = region_table(p)
    n = len(table)
    S = np.zeros((2 * n, 2 * n))
    S[1, 1] = -3.0

    def fun(t, y):
        dy = np.empty_like(y)
        a, b, lam, mu, s, Y = table[0]
        h = b - a
        M = lam + 2 * mu
        dy[0] = h * y[1]
        dy[1] = h * (Y / M) * y[0]  # + S term -3 p / t
        for k in range(1, n):
            a, b, lam, mu, s, Y = table[k]
            h = b - a
            M = lam + 2 * mu
            r = a + h * t
            u, sig = y[2 * k], y[2 * k + 1]
            du = (sig - s - lam * u / r) / M
            dy[2 * k] = h * du
            dy[2 * k + 1] = h * (2 * mu * (u / r - du) / r + Y * u)
        return dy

    def state(k, y, end):
        """(u, Σ_rr) of region k from its state vector at t=0 (end=False) or 1."""
        a, b, lam, mu, s, Y = table[k]
        if k == 0:
            r = b if end else a
            w, pw = y[0], y[1]
            M = lam + 2 * mu
            return r * w, M * (w + r * pw) + lam * w + s
        return y[2 * k], y[2 * k + 1]

    def bc(ya, yb):
        res = [ya[1]]  # regularity: w'(0) = 0  (S y(0) = 0)
        for k in range(n - 1):
            u1, s1 = state(k, yb, True)
            u2, s2 = state(k + 1, ya, False)
            res += [u1 - u2, s1 - s2]
        res.append(state(n - 1, yb, True)[1])  # free edge
        return np.array(res)

    t = np.linspace(0, 1, 401)
    sol = solve_bvp(fun, bc, t, np.zeros((2 * n, t.size)), S=S, tol=1e-9, max_nodes=200000)
    assert sol.status == 0, sol.message
    u = np.empty_like(radii)
    for k, (a, b, *_rest) in enumerate(table):
        last = k == n - 1
        mask = (radii >= a) & ((radii <= b) if last else (radii < b))
        tt = (radii[mask] - a) / (b - a)
        yy = sol.sol(tt)
        u[mask] = radii[mask] * yy[0] if k == 0 else yy[2 * k]
    return u


CASES = [(10, 0.5), (10, 0.75), (1, 0.5)]


@pytest.mark.parametrize("f", [0.0, 0.5])
@pytest.mark.parametrize("ring", [0.0, 0.7])
@pytest.mark.parametrize("stiffness_ratio, size_ratio", CASES)
def test_against_solve_bvp(stiffness_ratio, size_ratio, ring, f):
    disk, p = make(
        nucleus_radius=size_ratio * R_C,
        nucleus_modulus=stiffness_ratio * E_C,
        ring_radius=ring * R_C,
        f=f,
    )
    r = np.linspace(0, R_C, 1201)
    u_ref = bvp_reference(p, r)
    u = disk.displacement(r)
    scale = np.max(np.abs(u_ref))
    assert scale > 0
    assert np.max(np.abs(u - u_ref)) < 1e-4 * scale


def test_against_solve_bvp_plane_strain_unequal_poisson():
    disk, p = make(
        geometry="plane-strain",
        cytoplasm_poisson=0.3,
        nucleus_poisson=0.45,
        ring_radius=0.4 * R_C,
        f=0.3,
    )
    r = np.linspace(0, R_C, 801)
    u_ref = bvp_reference(p, r)
    assert np.max(np.abs(disk.displacement(r) - u_ref)) < 1e-4 * np.max(np.abs(u_ref))


# ----------------------------------------------------------------------
# ODE residual and interface conditions
# ----------------------------------------------------------------------
@pytest.mark.parametrize("ring", [0.0, 0.3, 0.7])
def test_ode_residual_in_each_region(ring):
    disk, p = make(ring_radius=ring * R_C, f=0.5)
    for a, b, lam, mu, s, Y in region_table(p):
        M = lam + 2 * mu
        width = b - a
        r = np.linspace(a + 0.05 * width, b - 0.05 * width, 25)
        r = r[r > 0.2]
        h = 1e-3
        u0 = disk.displacement(r)
        up = disk.displacement(r + h)
        um = disk.displacement(r - h)
        d1 = (up - um) / (2 * h)
        d2 = (up - 2 * u0 + um) / h**2
        terms = [M * d2, M * d1 / r, M * u0 / r**2, Y * u0]
        residual = M * (d2 + d1 / r - u0 / r**2) - Y * u0
        size = np.max(np.abs(terms), axis=0)
        assert np.all(np.abs(residual) <= 1e-5 * size + 1e-12)


@pytest.mark.parametrize("ring", [0.3, 0.5, 0.7])
@pytest.mark.parametrize("f", [0.0, 1.0])
def test_interface_conditions(ring, f):
    disk, p = make(ring_radius=ring * R_C, f=f)
    s = SIGMA0 * D
    u_scale = np.max(np.abs(disk.displacement(np.linspace(0, R_C, 501))))
    eps = 1e-9
    for x in {p["nucleus_radius"], p["ring_radius"]}:
        left, right = x * (1 - eps), x * (1 + eps)
        u_l, u_r = disk.displacement(left), disk.displacement(right)
        assert u_l == pytest.approx(u_r, abs=1e-6 * u_scale)
        assert disk.radial_stress(left) == pytest.approx(disk.radial_stress(right), abs=1e-5 * s)
    # hoop stress is discontinuous at the nucleus (different moduli): a real jump
    R_N = p["nucleus_radius"]
    jump = disk.hoop_stress(R_N * (1 + eps)) - disk.hoop_stress(R_N * (1 - eps))
    assert abs(jump) > 1e-3 * s
    # free edge
    assert disk.radial_stress(R_C) == pytest.approx(0.0, abs=1e-10 * s)


def test_axis_regular():
    disk, _ = make(ring_radius=0.3 * R_C)
    assert disk.displacement(0.0) == 0.0
    r = np.array([1e-6, 1e-4, 1e-2])
    u = disk.displacement(r)
    # u ∝ r near the axis: u/r tends to a finite constant
    ratio = u / r
    assert np.all(np.isfinite(ratio))
    assert ratio[0] == pytest.approx(ratio[1], rel=1e-6)
    # stress isotropic and finite at the axis
    assert disk.radial_stress(0.0) == pytest.approx(disk.hoop_stress(0.0), rel=1e-12)
    assert disk.radial_stress(0.0) == pytest.approx(disk.radial_stress(1e-6), rel=1e-6)


# ----------------------------------------------------------------------
# closed forms
# ----------------------------------------------------------------------
@pytest.mark.parametrize("geometry, nu", [("plane-stress", 0.5), ("plane-stress", 0.3), ("plane-strain", 0.3)])
def test_free_homogeneous_disk_uniform_contraction(geometry, nu):
    d = 0.7
    disk, _ = make(
        adhesion=0.0,
        nucleus_modulus=E_C,
        cytoplasm_poisson=nu,
        nucleus_poisson=nu,
        thickness=d,
        geometry=geometry,
    )
    lam, mu = lame(E_C, nu, d, geometry)
    s = SIGMA0 * d if geometry == "plane-stress" else SIGMA0
    r = np.linspace(0, R_C, 51)
    expected = -s * r / (2 * (lam + mu))
    np.testing.assert_allclose(disk.displacement(r), expected, rtol=1e-12, atol=1e-14)
    if geometry == "plane-stress":
        # u = -σ0 (1-ν) r / E, independent of d
        np.testing.assert_allclose(disk.displacement(r), -SIGMA0 * (1 - nu) * r / E_C, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(disk.radial_stress(r), 0.0, atol=1e-12)
    np.testing.assert_allclose(disk.hoop_stress(r), 0.0, atol=1e-12)


def lame_two_region(E_N, nu_N, E_C, nu_C, R_N, R_c, s_N, s_C, d=1.0):
    """Free disk with a nucleus (Timoshenko & Goodier's compound cylinder).

    u = a_N r (r < R_N), u = a_C r + b_C / r (R_N < r < R_c).  With
    K = 2(λ+μ) and G = 2μ_C, Σ_rr = K a + s for u = a r and -G b / r² for
    u = b/r.  Conditions: a_N R_N = a_C R_N + b_C / R_N,
    K_N a_N + s_N = K_C a_C - G b_C / R_N² + s_C, K_C a_C - G b_C / R_c² + s_C = 0.
    Eliminating b_C = (a_N - a_C) R_N² with φ = (R_N / R_c)²:
        a_N = -[s_N (K_C + G φ) + s_C G (1 - φ)] / [K_C (K_N + G) + G φ (K_N - K_C)]
        a_C = (G φ a_N - s_C) / (K_C + G φ)
    """
    lam_n, mu_n = lame(E_N, nu_N, d)
    lam_c, mu_c = lame(E_C, nu_C, d)
    K_N, K_C, G = 2 * (lam_n + mu_n), 2 * (lam_c + mu_c), 2 * mu_c
    phi = (R_N / R_c) ** 2
    a_N = -(s_N * (K_C + G * phi) + s_C * G * (1 - phi)) / (K_C * (K_N + G) + G * phi * (K_N - K_C))
    a_C = (G * phi * a_N - s_C) / (K_C + G * phi)
    b_C = (a_N - a_C) * R_N**2
    return a_N, a_C, b_C


@pytest.mark.parametrize("f", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("E_N, nu_N, R_N", [(10.0, 0.5, 6.25), (0.2, 0.3, 9.0), (3.0, 0.0, 2.0)])
def test_free_disk_with_nucleus_closed_form(E_N, nu_N, R_N, f):
    nu_C = 0.4
    disk, _ = make(
        adhesion=0.0,
        nucleus_radius=R_N,
        nucleus_modulus=E_N,
        nucleus_poisson=nu_N,
        cytoplasm_poisson=nu_C,
        f=f,
    )
    a_N, a_C, b_C = lame_two_region(E_N, nu_N, E_C, nu_C, R_N, R_C, (1 - f) * SIGMA0 * D, SIGMA0 * D, D)
    r_in = np.linspace(0, R_N, 20, endpoint=False)
    r_out = np.linspace(R_N, R_C, 20)
    np.testing.assert_allclose(disk.displacement(r_in), a_N * r_in, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(disk.displacement(r_out), a_C * r_out + b_C / r_out, rtol=1e-10)
    # and a_N reduces to the homogeneous value when nothing differs
    a_hom, _, b_hom = lame_two_region(E_C, nu_C, E_C, nu_C, R_N, R_C, 1.0, 1.0)
    lam, mu = lame(E_C, nu_C)
    assert a_hom == pytest.approx(-1.0 / (2 * (lam + mu)))
    assert b_hom == pytest.approx(0.0, abs=1e-14)


def test_strong_adhesion_edge_boundary_layer():
    """For R_C/l >> 1 the edge sees a 1D boundary layer: u(R_C) ≈ -s l / (λ+2μ)."""
    Rc = 50.0
    disk, _ = make(cell_radius=Rc, nucleus_radius=25.0, adhesion=16.0)
    lam, mu = lame(E_C, NU, D)
    M = lam + 2 * mu
    ell = math.sqrt(M / 16.0)
    assert Rc / ell > 150
    r = np.linspace(0, Rc, 5001)
    for field in (disk.displacement, disk.radial_stress, disk.hoop_stress, disk.stress_trace):
        assert np.all(np.isfinite(field(r)))
    assert disk.edge_displacement == pytest.approx(-SIGMA0 * D * ell / M, rel=3 * ell / Rc)
    # screened: the centre does not move
    assert abs(disk.displacement(Rc / 4)) < 1e-20


def test_extreme_ratio_no_overflow():
    disk, _ = make(cell_radius=50.0, nucleus_radius=10.0, adhesion=1000.0, ring_radius=30.0, f=1.0)
    r = np.linspace(0, 50.0, 2001)
    assert np.all(np.isfinite(disk.displacement(r)))
    assert np.all(np.isfinite(disk.stress_trace(r)))
    assert disk.edge_displacement < 0


# ----------------------------------------------------------------------
# signs
# ----------------------------------------------------------------------
@pytest.mark.parametrize("ring", [0.0, 0.7])
@pytest.mark.parametrize("stiffness_ratio, size_ratio", CASES)
def test_contractile_stress_pulls_edge_inwards(stiffness_ratio, size_ratio, ring):
    disk, _ = make(nucleus_radius=size_ratio * R_C, nucleus_modulus=stiffness_ratio * E_C, ring_radius=ring * R_C)
    assert disk.edge_displacement < 0
    flipped, _ = make(
        nucleus_radius=size_ratio * R_C,
        nucleus_modulus=stiffness_ratio * E_C,
        ring_radius=ring * R_C,
        active_stress=-SIGMA0,
    )
    # linear in the active stress
    assert flipped.edge_displacement == pytest.approx(-disk.edge_displacement, rel=1e-12)


def test_passive_nucleus_pulled_outwards_by_adhered_cytoplasm():
    """f = 1: only the cytoplasm contracts.  Its tension pulls on the nucleus
    (a line force s outwards at R_N) while the substrate holds the
    cytoplasm, so with strong adhesion (l << R_C - R_N) the nucleus is
    stretched: u > 0 at R_N and u/r > 0 near the centre."""
    disk, p = make(nucleus_modulus=E_C, f=1.0)
    R_N = p["nucleus_radius"]
    assert disk.displacement(R_N) > 0
    assert disk.displacement(0.1) > 0
    assert disk.edge_displacement < 0
    # strain is tensile at the nucleus boundary: elastic Σ_rr there equals
    # the cytoplasm's active tension minus what the substrate takes
    assert disk.radial_stress(R_N) > 0


def test_passive_nucleus_squeezed_without_adhesion():
    """Without adhesion the contracting cytoplasmic ring squeezes the
    passive nucleus (purse string): u < 0 at R_N, as in the closed form."""
    disk, p = make(nucleus_modulus=E_C, f=1.0, adhesion=0.0)
    assert disk.displacement(p["nucleus_radius"]) < 0


# ----------------------------------------------------------------------
# API behaviour and validation
# ----------------------------------------------------------------------
def test_vectorised_shapes_and_nan_outside():
    disk, _ = make()
    r = np.array([[0.0, 1.0], [R_C, R_C + 1.0]])
    u = disk.displacement(r)
    assert u.shape == (2, 2)
    assert np.isnan(u[1, 1]) and np.all(np.isfinite(u.ravel()[:3]))
    assert isinstance(disk.displacement(1.0), float)
    assert disk.edge_displacement == disk.displacement(R_C)
    np.testing.assert_allclose(disk.stress_trace(r[0]), disk.radial_stress(r[0]) + disk.hoop_stress(r[0]))
    assert adhered_disk_displacement(3.0, **make()[1]) == disk.displacement(3.0)
    with pytest.raises(ValueError, match="radius"):
        disk.displacement(-1.0)


def test_no_nucleus_equals_homogeneous():
    a, _ = make(nucleus_radius=0.0, nucleus_modulus=50.0, f=0.9)
    b, _ = make(nucleus_radius=5.0, nucleus_modulus=E_C, f=0.0)
    r = np.linspace(0, R_C, 40)
    np.testing.assert_allclose(a.displacement(r), b.displacement(r), rtol=1e-10, atol=1e-15)


def test_ring_at_nucleus_radius_and_repr():
    disk, p = make(ring_radius=0.5 * R_C)
    assert "ring_radius=6.25" in repr(disk) and "geometry='plane-stress'" in repr(disk)
    with pytest.raises(AttributeError):
        disk.cell_radius = 3.0
    # adhesion only outside R_N = R_Y: compare with the BVP
    r = np.linspace(0, R_C, 301)
    u_ref = bvp_reference(p, r)
    assert np.max(np.abs(disk.displacement(r) - u_ref)) < 1e-4 * np.max(np.abs(u_ref))


@pytest.mark.parametrize(
    "name, value",
    [
        ("cell_radius", 0.0),
        ("cell_radius", -1.0),
        ("cell_radius", math.inf),
        ("nucleus_radius", 15.0),
        ("nucleus_radius", 12.5),
        ("nucleus_radius", -1.0),
        ("ring_radius", 12.5),
        ("ring_radius", -0.1),
        ("cytoplasm_modulus", 0.0),
        ("nucleus_modulus", -2.0),
        ("adhesion", -0.1),
        ("adhesion", math.nan),
        ("active_stress", math.nan),
        ("f", 1.5),
        ("f", -0.1),
        ("cytoplasm_poisson", 0.51),
        ("nucleus_poisson", -1.0),
        ("thickness", 0.0),
    ],
)
def test_validation_errors(name, value):
    with pytest.raises(ValueError, match=name):
        make(**{name: value})


def test_validation_message_format():
    with pytest.raises(ValueError) as info:
        make(nucleus_radius=15)
    assert str(info.value) == (
        "nucleus_radius = 15 µm is outside the allowed range 0 <= nucleus_radius < cell_radius = 12.5 µm"
    )


def test_validation_plane_strain_incompressible_and_geometry():
    with pytest.raises(ValueError, match="cytoplasm_poisson"):
        make(geometry="plane-strain")  # ν = 0.5 not allowed in plane strain
    with pytest.raises(ValueError, match="geometry"):
        make(geometry="axisymmetric")
    with pytest.raises(TypeError, match="cell_radius"):
        make(cell_radius="12.5")
