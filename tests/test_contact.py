"""The plates' surface contact (contacts.SurfacePlates) of the "second-order"
interface model, against the seed's excluded-volume plates
(docs/model.md, "Obstacles, plates and cortical tension").

A flat-faced cell (a slab, periodic along x, ρ = ½[1 + tanh((H − |y|)/w)])
has known answers: the traction of a penalty k on the overlap d of its
surface with a plate face is k·d, acting at the surface ρ = ½; and pressed
quasi-statically, the slab is in uniaxial strain, its stress is −p h(ρ)
across the interface (the traction's weight is ∂h/∂y), so the strain is
−p/M everywhere and p = M (H − h − d)/H with d = p/k (M = λ + 2μ): the
rigid plate's M (H − h)/H as k → ∞, approached as 1/k.
"""

import math

import numpy as np
import pytest

from spectralcell import shapes
from spectralcell.contacts import SurfacePlates, surface_offset
from spectralcell.forces import Plates
from spectralcell.geometry import PlaneStrain
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material, Numerics
from spectralcell.stepping import Stepper, integrate

WIDTH = 0.5
HALF = 5.0  # the slab's half-thickness H (its ρ = ½ level), µm
#: a column through the slab: (ny, nx) points over (L_y, L_x) µm
GRID = Grid((128, 8), (20.0, 1.25))
EDGE = 0.35  # the plates' tanh edge (only the seed's force uses it), µm


def _slab():
    return shapes.tanh_profile(HALF - np.abs(GRID.coordinates[1]), WIDTH)


def _cell(suppression=0.1, model="second-order"):
    material = Material(1.0, 0.3)
    return Cell(cytoplasm=material, nucleus=material, active_stress=0.0,
                interface_width=WIDTH, suppression=suppression, interface_model=model)


def _upper_traction(term, fields):
    """(∫F_y dy per length along x over the upper half, the centroid
    ∫y F_y / ∫F_y) of ``term`` on ``fields``."""
    force = term.force(fields)[1]
    yy = GRID.coordinates[1]
    upper = yy > 0
    total = np.sum(force[upper]) * GRID.dx * GRID.dy / GRID.lengths[1]
    return total, np.sum(yy[upper] * force[upper]) / np.sum(force[upper])


def test_surface_offset_inverts_the_profile():
    s = np.linspace(-3 * WIDTH, 3 * WIDTH, 13)
    assert surface_offset(shapes.tanh_profile(s, WIDTH), WIDTH) == pytest.approx(s, abs=1e-9)


@pytest.mark.parametrize("overlap", [0.05, 0.1, 0.2])
def test_traction_is_k_times_the_overlap_and_acts_at_the_surface(overlap):
    """Faces 0.05–0.2 µm inside the slab's surface: the traction per area is
    −k·d on the upper plate's side (down), its centroid the ρ = ½ level to
    10⁻⁶ w; the plate takes +k·d (plate_force), and the two plates' forces
    cancel. The seed's excluded-volume force on the same slab acts on the
    tail, its centroid 0.09–0.21 w outside the surface."""
    stiffness = 12.0
    plates = SurfacePlates(GRID, HALF - overlap, EDGE, stiffness, WIDTH)
    model = Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())
    fields = model.interface_fields(_slab())
    traction, centroid = _upper_traction(plates, fields)
    assert traction == pytest.approx(-stiffness * overlap, rel=1e-8)
    assert abs(centroid - HALF) < 1e-6 * WIDTH
    weight = model.geometry.volume_weight(GRID)
    assert plates.plate_force(fields, weight) / GRID.lengths[1] == pytest.approx(
        stiffness * overlap, rel=1e-8)
    assert abs(plates.reaction(fields, weight)[1]) < 1e-9 * plates.plate_force(fields, weight)
    seed = Plates(GRID, HALF - overlap, EDGE, 6.0)
    _, seed_centroid = _upper_traction(seed, fields)
    assert 0.08 * WIDTH < seed_centroid - HALF < 0.25 * WIDTH


def test_no_force_before_contact_and_along_the_plate_normal_only():
    """Faces clear of the surface: no force (to the ρ clip's 10⁻¹¹ of k·w);
    on a disk pressed by the plates the force has no x component (the
    frictionless plates push along their normal) and points away from each
    plate."""
    stiffness = 12.0
    plates = SurfacePlates(GRID, HALF + 0.3, EDGE, stiffness, WIDTH)
    model = Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())
    assert np.abs(plates.force(model.interface_fields(_slab()))).max() < 1e-9 * stiffness
    grid = Grid.square(64, 34.0)
    disk = SurfacePlates(grid, 7.5, EDGE, stiffness, WIDTH * 2)
    model = Model(grid, _cell(), PlaneStrain(), [disk], Numerics())
    force = disk.force(model.interface_fields(shapes.disk(grid, 8.0, WIDTH * 2)))
    yy = grid.coordinates[1]
    assert np.all(force[0] == 0.0)
    assert force[1][yy > 0].max() <= 0.0 and force[1][yy > 0].min() < 0.0
    assert force[1][yy < 0].min() >= 0.0 and force[1][yy < 0].max() > 0.0


def _pressed_slab(stiffness, overlap=0.05, dt=0.01, implicit=False, steps=False,
                  advection="damped"):
    """Plate pressure p (kPa) of the slab at equilibrium between plates
    ``overlap`` inside its surface, and M (kPa) (and the number of steps
    with ``steps``); steps of at most ``dt``, the increment spring with
    ``implicit``, the phase transport ``advection``."""
    plates = SurfacePlates(GRID, HALF - overlap, EDGE, stiffness, WIDTH, implicit=implicit)
    numerics = Numerics(dt=dt, equilibrium_tolerance=1e-5, discretisation="rotated",
                        phase_advection=advection)
    model = Model(GRID, _cell(), PlaneStrain(), [plates], numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(_slab(), np.zeros(GRID.shape))
    state, history = integrate(stepper, state, 10.0, until_equilibrium=True, progress=False)
    assert history.converged
    assert max(history.dt) <= model.step_limit() * (1 + 1e-12)
    pressure = plates.plate_force(model.interface_fields(state.rho),
                                  model.geometry.volume_weight(GRID)) / GRID.lengths[1]
    lam, mu = model.lame_cytoplasm
    return (pressure, lam + 2 * mu) + ((len(history.dt),) if steps else ())


def test_increment_spring_lifts_the_step_limit_and_keeps_the_equilibrium():
    """The slab pressed by k = 8 kPa/µm, the undamped transport: with the
    increment spring k|∇h(ρ)| in the operator, steps 30 times the explicit
    limit reach the explicit contact's pressure within 0.2 % (0.02 %
    measured) in a tenth of the steps (204 against 3 719): the force
    residual does not contain the spring, so the equilibrium is the same,
    and with backward Euler (the stepper takes it with the spring) the
    lagged contact contracts at any step. The spring sits where the surface
    has passed the face, and the mechanics takes no BDF2 history with it."""
    stiffness = 8.0
    limit = SurfacePlates.step_safety * _cell().friction * WIDTH / (0.75 * stiffness)
    explicit, _, explicit_steps = _pressed_slab(stiffness, dt=limit, steps=True,
                                                advection="exact")
    implicit, _, implicit_steps = _pressed_slab(stiffness, dt=30 * limit, implicit=True,
                                                steps=True, advection="exact")
    assert implicit == pytest.approx(explicit, rel=0.002)
    assert implicit_steps < 0.1 * explicit_steps
    plates = SurfacePlates(GRID, HALF - 0.05, EDGE, stiffness, WIDTH, implicit=True)
    assert math.isinf(plates.step_limit(_cell(), GRID))
    model = Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())
    fields = model.interface_fields(_slab())
    spring = plates.increment_stiffness(fields)
    inside = plates.overlap(fields) > 0
    gx, gy = fields.grad_rho
    slope = 6.0 * fields.rho * (1.0 - fields.rho) * np.hypot(gx, gy)
    np.testing.assert_allclose(spring[inside], stiffness * slope[inside], rtol=1e-12)
    assert np.all(spring[~inside] == 0.0) and spring.max() > 0
    assert not model.mechanics_history_allowed()
    explicit_plates = SurfacePlates(GRID, HALF - 0.05, EDGE, stiffness, WIDTH)
    assert explicit_plates.increment_stiffness(fields) is None
    assert Model(GRID, _cell(), PlaneStrain(), [explicit_plates],
                 Numerics()).mechanics_history_allowed()


def test_pressed_slab_converges_to_the_rigid_plates_as_the_penalty_grows():
    """Plates 0.05 µm into the slab (1 % strain), k = 2, 4, 8 kPa/µm, all at
    the steps of the stiffest: the pressure is the penalty's M (H − h − d)/H,
    d = p/k, within 2 %, its shortfall from the rigid limit falls as 1/k
    (ratio 2 ± 0.2), and the Richardson extrapolation 2p(2k) − p(k) is the
    rigid M (H − h)/H within 2 %. What is left, about +1.5 %: the Eulerian
    small-strain reading (the stress of the gradient of u on the compressed
    slab, H/h ≈ 1 + 1 %) and the stabilised phase-field step, which moves
    the interface by (1 + ΔtS)⁻¹ of the material's travel (S = 4D/w²,
    ΔtS = 0.01 here; docs/model.md, "The semi-implicit split")."""
    overlap, stiffnesses = 0.05, (2.0, 4.0, 8.0)
    dt = SurfacePlates.step_safety * _cell().friction * WIDTH / (0.75 * stiffnesses[-1])
    pressures = []
    for stiffness in stiffnesses:
        pressure, modulus = _pressed_slab(stiffness, overlap, dt)
        penalty = modulus * overlap / HALF / (1.0 + modulus / (stiffness * HALF))
        assert pressure == pytest.approx(penalty, rel=0.02)
        pressures.append(pressure)
    rigid = modulus * overlap / HALF
    extrapolated = 2 * pressures[2] - pressures[1]
    assert extrapolated == pytest.approx(rigid, rel=0.02)
    shortfalls = [extrapolated - p for p in pressures[:2]]
    assert shortfalls[0] / shortfalls[1] == pytest.approx(2.0, abs=0.2)


def _mid_plane_force(run, ds):
    """−∫σ_yy dx along the grid row nearest the mid-plane y = 0 (nN/µm): the
    force the cell's body carries from one plate to the other (spectral
    strain of the final displacement, the model's moduli)."""
    model, grid = run.model, run.model.grid
    _, _, mu, lam, _, _ = model.coefficients(ds.rho.values, ds.psi.values)

    def derivative(field, k):
        return np.fft.irfft2(1j * k * np.fft.rfft2(field), field.shape)

    stress = ((lam + 2 * mu) * derivative(ds.u_y.values, grid.ky_derivative)
              + lam * derivative(ds.u_x.values, grid.kx_derivative))
    row = np.argmin(np.abs(grid.coordinates[1][:, 0]))
    return -np.sum(stress[row]) * grid.dx


def test_plate_force_is_what_the_cell_carries_across_its_mid_plane():
    """The small cylinder of set-up 4 one plate step into the second-order
    surface contact: the upper plate's reaction equals the force the body
    carries through its mid-plane within 1 % (0.35 % measured); the seed's
    excluded volume acts on the tail, where part of it goes into the
    suppression springs instead: 8 % short."""
    import importlib

    setup = importlib.import_module("spectralcell.setups.plate_compression")
    small = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
                 plate_clearance=0.5, geometry="plane-strain", max_compression=0.05)
    ratios = {}
    for name in ("second-order", "seed"):
        run = setup.plate_compression(**small, interface_model=name)
        ds = run.execute(progress=False)
        ratios[name] = _mid_plane_force(run, ds) / float(ds.plate_force_per_length[-1])
    assert ratios["second-order"] == pytest.approx(1.0, abs=0.01)
    assert ratios["seed"] < 0.95


def test_seed_plates_keep_their_force():
    """The seed's Plates are the excluded-volume force α ρ φ_o² ∇h(ρ)/f,
    recomputed here by numpy; the set-up builds them for the seed model and
    the surface contact (k = α/w) for the second-order model."""
    import importlib

    setup = importlib.import_module("spectralcell.setups.plate_compression")
    plates = Plates(GRID, HALF - 0.2, EDGE, 6.0)
    model = Model(GRID, _cell(model="seed"), PlaneStrain(), [plates], Numerics())
    fields = model.interface_fields(_slab())
    rho, (gx, gy) = fields.rho, fields.grad_rho
    slope = 6.0 * rho * (1.0 - rho)
    saturation = np.sqrt(1.0 + 0.0025 * slope ** 2 * (gx ** 2 + gy ** 2))
    expected = 6.0 * rho * plates.field ** 2 * slope * np.stack([gx, gy]) / saturation
    np.testing.assert_allclose(plates.force(fields), expected, rtol=1e-12, atol=1e-15)
    for name, kind in (("seed", Plates), ("second-order", SurfacePlates)):
        run = setup.plate_compression(grid=64, geometry="plane-strain", interface_model=name)
        term = [f for f in run.model.forces if isinstance(f, Plates)]
        assert len(term) == 1 and type(term[0]) is kind
        width = run.parameters["interface_width"]
        strength = 6.0 if kind is Plates else setup.CONTACT_SCALE * 6.0 / width
        assert term[0].strength == pytest.approx(strength)
