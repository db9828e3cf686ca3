"""Force terms of the model (docs/model.md, "Force terms"), one small class
each.

A term contributes to F_tot = F − γ(1 − h(ρ)) u in one or both of two ways:

* ``stiffness(fields)`` — a field K_i(x) ≥ 0 with F_i = −K_i(x) u. Such
  terms are linear in u and are treated implicitly by the steppers.
* ``force(fields)`` — an explicit, u-independent force density, shape
  ``(2, ny, nx)`` (nN/µm² in plane stress, thickness-integrated; nN/µm³
  otherwise).

Either may return ``None``. ``fields`` is a :class:`spectralcell.model.Fields`
(phase fields, their interpolations and gradients at the current step, and
the model's geometry and grid). New terms need no change to the model.
"""

from __future__ import annotations

import numpy as np

from . import kernels, shapes
from .params import check_number


def _unit_field(name: str, field) -> np.ndarray:
    """``field`` as a float array; ValueError unless finite and in [0, 1]
    everywhere (to 10⁻¹² of round-off), ``name`` naming it."""
    field = np.asarray(field, dtype=float)
    if not np.all(np.isfinite(field)) or field.min() < -1e-12 or field.max() > 1 + 1e-12:
        raise ValueError(f"{name} field must be finite and in [0, 1] everywhere")
    return field


def interface_gradient(fields):
    """∇h(ρ) = h'(ρ)∇ρ = 6ρ(1 − ρ)∇ρ, 1/µm, shape ``(2, ny, nx)``."""
    return 6.0 * fields.rho * (1.0 - fields.rho) * fields.grad_rho


def interface_direction(fields, saturation: float):
    """∇h(ρ)/f(h(ρ)) with f(q) = sqrt(1 + ϵ|∇q|²) (docs/model.md, "Fields
    and helper functions"), 1/µm, shape ``(2, ny, nx)``: the inward normal
    of the cell weighted by its interface, bounded on steep fronts."""
    gradient = interface_gradient(fields)
    return gradient / np.sqrt(1.0 + saturation * (gradient[0] ** 2 + gradient[1] ** 2))


class ForceTerm:
    """Base class: no force."""

    name = "force"

    def stiffness(self, fields):
        return None

    def add_stiffness(self, fields, out) -> None:
        """Add this term's stiffness to the field ``out`` in place (the model
        sums the terms this way); terms may override it to avoid the
        temporary of :meth:`stiffness`."""
        k = self.stiffness(fields)
        if k is not None:
            out += k

    def force(self, fields):
        return None

    def increment_stiffness(self, fields):
        """A field K_c(x) ≥ 0 (nN/µm⁴; nN/µm³ in plane stress) that the
        implicit operator adds to act on each step's displacement increment
        only, −K_c δu, or None: the linearisation of an explicit force that
        depends on u through the phase fields (a contact read from ρ). The
        force residual, and so the equilibrium, does not contain it."""
        return None

    def step_limit(self, cell, grid) -> float:
        """Largest stable time step (s) of an explicitly treated term, or
        ∞ (most terms: they are implicit or harmless)."""
        return float("inf")

    #: the formula of :meth:`step_limit`, for the message that it limits the step
    step_limit_rule = ""
    #: BDF2 phase update stable at a finite limit (Model.phase_history_allowed)
    stable_with_phase_history = False

    #: BDF2 mechanics allowed (Model.mechanics_history_allowed): terms with
    #: an increment spring (:meth:`increment_stiffness`) say no
    stable_with_mechanics_history = True

    def at_time(self, time: float) -> None:
        """Called at the start of every step with the simulation time (s);
        terms that change with time (plates moving at a constant velocity)
        update themselves here. Must depend on ``time`` only, so that a
        resumed run sees the same forces."""

    def to_attrs(self) -> dict:
        return {}

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_attrs().items())
        return f"{type(self).__name__}({args})"


def _weight(fields, name):
    """The interface model's weight ``name`` of ``fields``
    (:class:`~spectralcell.model.Fields` give h(ρ) for the seed model; other
    field objects their ``h_rho``)."""
    return getattr(fields, name) if hasattr(fields, name) else fields.h_rho


class ElasticFoundation(ForceTerm):
    """Adhesion to the substrate, F_Y = −Y(x) h(ρ) u (the weight a(ρ) instead
    of h(ρ) with the ``"second-order"`` interface model,
    :func:`spectralcell.model.adhesion_interpolation`).

    Parameters
    ----------
    adhesion : float or ndarray
        Y(x), nN/µm³ in plane stress (≥ 0): a number for homogeneous adhesion
        or a static field on the grid (ring, spots, … from :mod:`spectralcell.shapes`).
    description : dict, optional
        How the field was made (saved with results).
    """

    name = "adhesion"

    def __init__(self, adhesion, description=None):
        if np.ndim(adhesion) == 0:
            adhesion = check_number("adhesion", adhesion, "nN/µm³", 0.0)
        else:
            adhesion = np.ascontiguousarray(adhesion, dtype=float)
            if not np.all(np.isfinite(adhesion)) or adhesion.min() < 0:
                raise ValueError("adhesion field must be finite and >= 0 nN/µm³ everywhere")
        self.adhesion = adhesion
        self.description = dict(description or {})

    def stiffness(self, fields):
        return self.adhesion * _weight(fields, "adhesion_weight")

    def add_stiffness(self, fields, out):
        weight = _weight(fields, "adhesion_weight")
        if np.ndim(self.adhesion) == 0:
            kernels.add_multiple(out, self.adhesion, weight)
        else:
            kernels.add_product(out, self.adhesion, weight)

    @property
    def maximum(self) -> float:
        return float(np.max(self.adhesion))

    def to_attrs(self):
        out = {"maximum_adhesion": self.maximum}
        out.update(self.description)
        return out


class Suppression(ForceTerm):
    """Suppression of spurious displacement outside the cell, −γ(1 − h(ρ)) u
    (−γ(1 − h(ρ̃)) u with the ``"second-order"`` interface model: the spring
    moved 4w outside the edge, :func:`spectralcell.model.shifted_outward`).

    Parameters
    ----------
    suppression : float
        γ, nN/µm³ in plane stress, nN/µm⁴ otherwise (≥ 0): it multiplies u
        directly, as a spring density (docs/model.md, "Geometries and Lamé
        coefficients").
    """

    name = "suppression"

    def __init__(self, suppression):
        self.suppression = check_number("suppression", suppression, "nN/µm³", 0.0)

    def stiffness(self, fields):
        out = np.subtract(1.0, _weight(fields, "suppression_h"))
        out *= self.suppression
        return out

    def add_stiffness(self, fields, out):
        kernels.add_complement(out, self.suppression, _weight(fields, "suppression_h"))

    @property
    def maximum(self) -> float:
        return self.suppression

    def to_attrs(self):
        return {"suppression": self.suppression}


class Obstacle(ForceTerm):
    """A rigid obstacle φ_o(x) (1 inside, tanh edges) and its excluded-volume
    force on the cell, F_excl = α ρ φ_o² ∇h(ρ)/f(h(ρ)) (docs/model.md,
    "Force terms").

    ∇h(ρ) points into the cell, so where the obstacle overlaps the cell's
    edge the force pushes the cell away from it. The obstacle feels the
    reaction, −∫F_excl dV (:meth:`reaction`).

    Parameters
    ----------
    field : ndarray
        φ_o on the grid, in [0, 1].
    strength : float
        α, kPa (> 0; the set-ups' default: 6 kPa).
    saturation : float
        ϵ of f(q), µm² (the cell's ``saturation``).
    description : dict, optional
        Saved with the results.
    """

    name = "obstacle"

    def __init__(self, field, strength, saturation=0.0025, description=None):
        self.field = _unit_field("obstacle", field)
        self.strength = check_number("strength", strength, "kPa", 0.0)
        self.saturation = check_number("saturation", saturation, "µm²", 0.0)
        self.description = dict(description or {})

    def force(self, fields):
        if self.strength == 0.0:
            return None
        weight = self.strength * fields.rho * self.field * self.field
        return weight * interface_direction(fields, self.saturation)

    def reaction(self, fields, volume_weight, region=None):
        """Force of the cell on the obstacle, −∫F_excl dV over ``region`` (a
        boolean mask; all the grid by default), components (x, y); nN/µm in
        plane strain (per unit length), nN in axial symmetry."""
        force = self.force(fields)
        if force is None:
            return np.zeros(2)
        weight = volume_weight if region is None else np.where(region, volume_weight, 0.0)
        return -np.array([np.sum(force[0] * weight), np.sum(force[1] * weight)])

    def check_clear(self, rho, what: str):
        """ValueError if the obstacle overlaps the cell (a point where both
        ρ and φ_o exceed ½); ``what`` names the parameters that place it."""
        overlap = float(np.max(np.minimum(rho, self.field)))
        if overlap > 0.5:
            raise ValueError(f"{what}: the obstacle overlaps the cell at the start "
                             f"(max min(ρ, φ_o) = {overlap:.3g} > 0.5); move it off the cell")

    def to_attrs(self):
        return {"strength": self.strength, **self.description}


class Plates(Obstacle):
    """Two rigid parallel plates normal to the grid's second axis (y, or z
    in axial symmetry), their inner faces at ±``half_gap`` about the
    centre. On the periodic grid the two plates are one slab through the
    boundary of the domain.

    The plates move: :meth:`move_to` places them (quasi-static protocols),
    :meth:`set_velocity` moves them together at a constant speed from a
    given time (negative: apart).

    Parameters
    ----------
    grid : Grid
    half_gap : float
        Distance of each plate's face from the centre, µm (> 0).
    edge_width : float
        Width of the tanh edge, µm (w·sqrt(D_o/D_ρ), docs/model.md, "Fields
        and helper functions").
    strength, saturation : float
        α (kPa) and ϵ (µm²) of the excluded-volume force.
    """

    name = "plates"

    def __init__(self, grid, half_gap, edge_width, strength, saturation=0.0025):
        self.grid = grid
        self.edge_width = check_number("edge_width", edge_width, "µm", 0.0, low_open=True)
        self._distance = np.abs(grid.coordinates[1])
        self.velocity, self._anchor = 0.0, None
        self.half_gap = None
        super().__init__(self._field(check_number("half_gap", half_gap, "µm", 0.0,
                                                  grid.lengths[0] / 2, low_open=True)),
                         strength, saturation)
        self.half_gap = float(half_gap)

    def _field(self, half_gap):
        return shapes.tanh_profile(self._distance - half_gap, self.edge_width)

    #: the constant C of :meth:`step_limit` (measured: see there)
    step_constant = 500.0
    # measured with the BDF2 phase update (the set-up's default coupling)
    stable_with_phase_history = True

    @property
    def step_limit_rule(self):
        return f"C ξE_C e²/α², C = {self.step_constant:g}"

    def step_limit(self, cell, grid):
        """The force acts through ρ, which a step moves only after the
        mechanics: the contact's stiffness per area, k_A ∼ α/e (the force
        rises across the plate's edge of width e), feeds back with one
        step's lag. An implicit step damps a surface mode of wavelength λ by
        ξλ/Δt + E_C/λ per area, at least 2 sqrt(ξE_C/Δt): stable while that
        exceeds k_A/2, Δt < C ξ E_C e²/α². C = 500 is measured (docs/model.md,
        "Stability limit of the plates"): 0.0069 s at w = 0.5 µm, 0.0017 s
        at w = 0.25 µm (ξ = 0.004 nN·s/µm⁴, E_C = 1 kPa, α = 6 kPa)."""
        if self.strength == 0.0:
            return float("inf")
        return (self.step_constant * cell.friction * cell.cytoplasm.youngs_modulus
                * self.edge_width ** 2 / self.strength ** 2)

    def move_to(self, half_gap):
        """Place the plates' faces at ±``half_gap`` (µm) and stop them."""
        half_gap = check_number("half_gap", half_gap, "µm", 0.0, self.grid.lengths[0] / 2,
                                low_open=True)
        self.velocity, self._anchor = 0.0, None
        if half_gap != self.half_gap:
            self.half_gap, self.field = half_gap, self._field(half_gap)

    def set_velocity(self, velocity, start_time, start_half_gap=None):
        """Move each plate towards the centre at ``velocity`` (µm/s; < 0:
        apart) from ``start_time`` (s), starting at ``start_half_gap``
        (default: where they are)."""
        velocity = check_number("plate_velocity", velocity, "µm/s")
        start = self.half_gap if start_half_gap is None else start_half_gap
        self.move_to(start)
        self.velocity, self._anchor = velocity, (float(start_time), float(start))

    def position_at(self, time):
        """Half gap at ``time`` (s), µm."""
        if self._anchor is None or self.velocity == 0.0:
            return self.half_gap
        start_time, start = self._anchor
        return start - self.velocity * (time - start_time)

    def at_time(self, time):
        if self._anchor is not None and self.velocity != 0.0:
            position = self.position_at(time)
            if not 0.0 < position < self.grid.lengths[0] / 2:
                raise ValueError(f"the plates reached half_gap = {position:g} µm at t = "
                                 f"{time:g} s: outside 0 < half_gap < "
                                 f"{self.grid.lengths[0] / 2:g} µm")
            if position != self.half_gap:
                self.half_gap, self.field = position, self._field(position)

    def plate_force(self, fields, volume_weight):
        """Force of the cell on the upper plate along +y (nN/µm in plane
        strain, nN in axial symmetry, as :meth:`Obstacle.reaction`): positive
        when the cell pushes it away."""
        return float(self.reaction(fields, volume_weight, self.grid.coordinates[1] > 0)[1])

    def to_attrs(self):
        return {"strength": self.strength, "half_gap": self.half_gap,
                "edge_width": self.edge_width, "velocity": self.velocity}


class CorticalTension(ForceTerm):
    """Cortical (surface) tension, F_st = λ_S κ_ρ ∇h(ρ)/f(h(ρ)) (docs/model.md,
    "Force terms"), κ_ρ = −∇·(∇ρ/|∇ρ|) the curvature of the cell's edge.

    With κ|∇ρ| = n·H·n − Δρ (n = ∇ρ/|∇ρ|, H the Hessian), κ∇h(ρ) =
    h'(ρ) (n·H·n − Δρ) n: no division by a vanishing |∇ρ| away from the
    interface (|∇ρ|² is floored at ``gradient_floor``). On a disk of radius
    R, κ = 1/R and the force, along ∇h(ρ), points inwards: the Laplace
    pressure λ_S/R compresses the cell. The geometry forms κ|∇ρ|
    (:meth:`~spectralcell.geometry.Geometry.curvature`): in axial symmetry
    κ is the mean curvature of the surface of revolution (the Laplacian has
    the term (1/r)∂_r ρ), 2/R on a sphere.

    Parameters
    ----------
    tension : float
        λ_S, nN/µm (>= 0).
    saturation : float
        ϵ of f(q), µm².
    gradient_floor : float
        Regularisation of |∇ρ|², 1/µm².
    """

    name = "cortical_tension"

    def __init__(self, tension, saturation=0.0025, gradient_floor=1e-10):
        self.tension = check_number("surface_tension", tension, "nN/µm", 0.0)
        self.saturation = check_number("saturation", saturation, "µm²", 0.0)
        self.gradient_floor = check_number("gradient_floor", gradient_floor, "1/µm²", 0.0,
                                           low_open=True)

    def curvature(self, fields):
        """κ_ρ|∇ρ| (n·H·n − Δρ in the plane) and |∇ρ| (regularised), of
        the fields' geometry."""
        gx, gy = fields.grad_rho
        curvature_gradient = fields.geometry.curvature(fields.grad_rho, fields.hessian_rho,
                                                       self.gradient_floor, fields.grid)
        return curvature_gradient, np.sqrt(gx * gx + gy * gy + self.gradient_floor)

    def force(self, fields):
        if self.tension == 0.0:
            return None
        curvature_gradient, norm = self.curvature(fields)
        # λ_S κ ∇h(ρ)/f with κ = (κ|∇ρ|)/|∇ρ|
        return (self.tension * curvature_gradient / norm) * interface_direction(
            fields, self.saturation)

    step_limit_rule = "0.5 ξΔx²/λ_S"

    #: safety factor of :meth:`step_limit`
    step_safety = 0.5

    def step_limit(self, cell, grid):
        """The tension is explicit in time: a ripple of the edge at the grid
        scale is restored by it faster than the friction lets the material
        follow within one step. Measured on a free disk (λ_S = 1 nN/µm, ξ =
        0.004, E = 1 kPa, w = 1.2 µm) the largest stable fixed step is
        (1.1 to 1.3) ξ Δx²/λ_S at Δx = 0.53 and 0.27 µm; this returns half
        of ξ Δx²/λ_S."""
        if self.tension == 0.0:
            return float("inf")
        spacing = min(grid.dx, grid.dy)
        return self.step_safety * cell.friction * spacing * spacing / self.tension

    def to_attrs(self):
        return {"surface_tension": self.tension}


class Suction(ForceTerm):
    """The suction of a micropipette, F_p = ΔP p(x) ∇h(ρ)/f(h(ρ)) (docs/model.md,
    "Force terms"): the traction of the lumen's fluid on the cell's surface.

    ΔP = P1 − P0 is the pressure in the lumen relative to the medium outside
    (< 0 for suction). ∇h(ρ) points into the cell, so with ΔP < 0 the force
    points out of the cell wherever its surface lies in the lumen (p = 1):
    the fluid's traction −ΔP n on the surface (n the outward normal) that
    draws the cell into the pipette. Integrated over a cap that fills the
    mouth it is |ΔP| π R_p² along the pipette's axis. Explicit (u-independent).

    Parameters
    ----------
    lumen : ndarray
        p(x) on the grid, in [0, 1] (:func:`spectralcell.shapes.pipette_lumen`).
    pressure : float
        ΔP, kPa (= nN/µm²); 0 switches the force off. :class:`~spectralcell.
        protocols.SetPressure` sets it when a stage begins.
    saturation : float
        ϵ of f(q), µm².
    """

    name = "suction"

    def __init__(self, lumen, pressure=0.0, saturation=0.0025):
        self.lumen = _unit_field("lumen", lumen)
        self.pressure = check_number("pressure", pressure, "kPa")
        self.saturation = check_number("saturation", saturation, "µm²", 0.0)

    def set_pressure(self, pressure):
        """Set ΔP (kPa; < 0: suction)."""
        self.pressure = check_number("pressure", pressure, "kPa")

    def force(self, fields):
        if self.pressure == 0.0:
            return None
        return (self.pressure * self.lumen) * interface_direction(fields, self.saturation)

    def total(self, fields, volume_weight):
        """∫F_p dV, components (x, y) (nN in axial symmetry: (r, z), of which
        the r component vanishes by symmetry)."""
        force = self.force(fields)
        if force is None:
            return np.zeros(2)
        return np.array([np.sum(force[0] * volume_weight), np.sum(force[1] * volume_weight)])

    def to_attrs(self):
        return {"pressure": self.pressure}


class BeadAdhesion(ForceTerm):
    """Adhesion of the cell to a rigid bead φ_b(x): a restoring spring
    F_adh = −K(x) u localised where the two interfaces overlap (docs/model.md,
    "Force terms"),

        K(x) = Y_b · max(−∇φ_b · ∇h(ρ), 0) ≥ 0.

    Sign: ∇φ_b points into the bead and ∇h(ρ) into the cell, so where the
    cell rests on the bead the two are antiparallel and −∇φ_b·∇h(ρ) > 0;
    the clip at 0 drops the (non-contact) places where they would be
    parallel, so that K ≥ 0 everywhere: the force −K u opposes the
    displacement (it resists motion of the contact) and the implicit
    operator (mass + K − ∇·C:∇) stays symmetric positive definite.

    Units: Y_b in nN/µm² (an adhesion energy per area), each gradient in
    1/µm: K in nN/µm⁴, K u in nN/µm³. Across a flat contact of area A, ∫K dV
    ≈ Y_b A ∫(−φ_b'h') ds, the overlap of the two profiles (1/µm).

    Parameters
    ----------
    bead : ndarray
        φ_b on the grid, in [0, 1].
    adhesion : float
        Y_b, nN/µm² (≥ 0).
    description : dict, optional
        Saved with the results.
    """

    name = "bead_adhesion"

    def __init__(self, bead, adhesion, grid, description=None):
        self.bead = bead = _unit_field("bead", bead)
        self.adhesion = check_number("bead_adhesion", adhesion, "nN/µm²", 0.0)
        # numpy.fft, not the model's FFT engine: ∇φ_b is made once, and the
        # engine's inverse rounds differently (scipy normalises once by
        # 1/(ny nx), numpy by 1/ny and 1/nx in turn; pyfftw's plans differ
        # again): through the engine the golden micropipette run (80²,
        # tests/test_goldens.py) ends up to 4·10⁻⁵ away in ρ
        bead_hat = np.fft.rfft2(bead)
        self.grad_bead = np.stack([np.fft.irfft2(1j * grid.kx_derivative * bead_hat, bead.shape),
                                   np.fft.irfft2(1j * grid.ky_derivative * bead_hat, bead.shape)])
        self.description = dict(description or {})

    def stiffness(self, fields):
        if self.adhesion == 0.0:
            return None
        rho = fields.rho
        dh = 6.0 * rho * (1.0 - rho)
        overlap = -(self.grad_bead[0] * fields.grad_rho[0]
                    + self.grad_bead[1] * fields.grad_rho[1]) * dh
        return self.adhesion * np.maximum(overlap, 0.0)

    def to_attrs(self):
        return {"bead_adhesion": self.adhesion, **self.description}
