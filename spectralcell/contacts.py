"""The contacts that act at the cell's surface ρ = ½ (the ``"second-order"``
interface model; docs/model.md, "The plates' surface contact", "The
contact's increment spring", "The pipette's surface contact"): a penalty
on the overlap of the surface point nearest to each grid point with a
rigid obstacle (:class:`SurfacePlates`, :class:`SurfaceObstacle`), and the
suction on the part of the surface inside a pipette's lumen
(:class:`SurfaceSuction`). They are force terms as those of
:mod:`spectralcell.forces`, of which they extend the plates, the obstacle
and the suction.
"""

from __future__ import annotations

import numpy as np

from . import shapes
from .forces import Obstacle, Plates, Suction, interface_gradient
from .params import check_number


def surface_offset(rho, interface_width, clip=1e-9):
    """s(ρ) = w artanh(2ρ − 1), µm: the signed distance (positive inside)
    from the ρ = ½ level of a point on the tanh profile ½[1 + tanh(s/w)]
    (docs/model.md, "Fields and helper functions"); ρ is clipped to
    [clip, 1 − clip]."""
    rho = np.clip(rho, clip, 1.0 - clip)
    return interface_width * np.arctanh(2.0 * rho - 1.0)


def surface_points(fields, interface_width, gradient_floor=1e-12):
    """x_s = x − s(ρ) n (µm, two arrays): the point of the cell's surface
    ρ = ½ nearest to each grid point along the cell's inward normal n =
    ∇ρ/|∇ρ| (|∇ρ|² floored at ``gradient_floor``), s(ρ) the profile's
    offset (:func:`surface_offset`); exact for a tanh profile across a
    flat interface."""
    gx, gy = fields.grad_rho
    norm = np.sqrt(gx * gx + gy * gy + gradient_floor)
    offset = surface_offset(fields.rho, interface_width) / norm
    x, y = fields.grid.coordinates
    return x - offset * gx, y - offset * gy


def _surface_contact(term, stiffness, interface_width, implicit, gradient_floor):
    """The checked settings of a surface contact: k (``strength``), w, the
    increment spring's switch and the regularisation of |∇ρ|²."""
    term.implicit = bool(implicit)
    term.strength = check_number("contact_stiffness", stiffness, "kPa/µm", 0.0, low_open=True)
    term.interface_width = check_number("interface_width", interface_width, "µm", 0.0,
                                        low_open=True)
    term.gradient_floor = gradient_floor


def _contact_spring(overlap, fields, stiffness):
    """k|∇h(ρ)| where ``overlap`` > 0, else 0: the surface contact's
    stiffness per volume against the normal motion of the surface."""
    gx, gy = interface_gradient(fields)
    return np.where(overlap > 0.0, stiffness * np.sqrt(gx * gx + gy * gy), 0.0)


def _surface_step_limit(cell, interface_width, stiffness, safety):
    """safety · ξw/(0.75k): the explicit surface contact's step limit
    (:meth:`SurfacePlates.step_limit`)."""
    return safety * cell.friction * interface_width / (0.75 * stiffness)


class SurfacePlates(Plates):
    """Plates whose contact acts at the cell's surface ρ = ½: a penalty on
    the overlap of that surface with each plate's face (docs/model.md,
    "Obstacles, plates and cortical tension"),

        F_c = −k max(d, 0) |∇h(ρ)| e,     d = ±y_s − h,   y_s = y − s(ρ) n_y,

    e = ±ŷ on the upper (lower) side (from the centre towards the plate, so
    the force pushes the cell away from it), n = ∇ρ/|∇ρ| the cell's
    inward normal and s(ρ) (:func:`surface_offset`) the distance of the
    point from the ρ = ½ level along it: y_s is the height of the surface
    point nearest to x, d how far it has passed the face. Across the
    interface d is the same at every point of a normal, so the traction
    k max(d, 0) acts with the weight |∇h(ρ)| that integrates to one across
    the interface, centred on ρ = ½, the weight of the active stress's
    surface force ∇·(h(ρ)σ0 1). As k grows the overlap d = p/k of a contact
    pressure p vanishes: the rigid frictionless contact (the force is along
    the plates' normal).

    Parameters
    ----------
    grid, half_gap, edge_width
        As :class:`Plates` (φ_o only for the start's test and drawings).
    stiffness : float
        k, the penalty per overlap, kPa/µm (= nN/µm³; > 0).
    interface_width : float
        w of the cell's profile, µm.
    gradient_floor : float
        Regularisation of |∇ρ|² in n, 1/µm².
    implicit : bool
        Add the increment spring k|∇h(ρ)| at the contact to the implicit
        operator (:meth:`increment_stiffness`): the force is read from ρ,
        which a step moves after the mechanics, and without the spring that
        lag limits the step to :meth:`step_limit` (docs/model.md, "The
        contact's increment spring").
    """

    name = "surface_plates"

    def __init__(self, grid, half_gap, edge_width, stiffness, interface_width,
                 gradient_floor=1e-12, implicit=False):
        super().__init__(grid, half_gap, edge_width, 1.0)
        _surface_contact(self, stiffness, interface_width, implicit, gradient_floor)
        self._side = np.where(grid.coordinates[1] >= 0.0, 1.0, -1.0)

    def overlap(self, fields):
        """d, µm: how far the cell's surface point nearest to each grid
        point has passed the face of the plate on its side (≤ 0: clear)."""
        gx, gy = fields.grad_rho
        norm = np.sqrt(gx * gx + gy * gy + self.gradient_floor)
        surface_height = (self.grid.coordinates[1]
                          - surface_offset(fields.rho, self.interface_width) * gy / norm)
        return self._side * surface_height - self.half_gap

    def force(self, fields):
        gx, gy = interface_gradient(fields)
        weight = np.sqrt(gx * gx + gy * gy)
        pressure = self.strength * np.maximum(self.overlap(fields), 0.0)
        out = np.zeros((2,) + weight.shape)
        out[1] = -self._side * pressure * weight
        return out

    def increment_stiffness(self, fields):
        """With ``implicit``: the increment spring of
        :meth:`SurfaceObstacle.increment_stiffness`, k|∇h(ρ)| where the
        surface has passed a face."""
        if not self.implicit:
            return None
        return _contact_spring(self.overlap(fields), fields, self.strength)

    @property
    def stable_with_mechanics_history(self):
        return not self.implicit

    #: safety factor of :meth:`step_limit`
    step_safety = 1.5

    # measured with the first-order phase update
    stable_with_phase_history = False
    step_limit_rule = "1.5 ξw/(0.75k)"

    def step_limit(self, cell, grid):
        """Explicit, as :meth:`Plates.step_limit`: the stiffness per volume
        peaks at 0.75 k/w, relaxed by the friction in τ = ξw/(0.75k); lagged
        by one step the feedback is stable for Δt < 2τ (measured on the
        cylinder); the step is limited to 1.5 τ. None with ``implicit``."""
        if self.implicit:
            return float("inf")
        return _surface_step_limit(cell, self.interface_width, self.strength, self.step_safety)

    def to_attrs(self):
        attrs = {"contact": "surface", "contact_stiffness": self.strength,
                 "half_gap": self.half_gap, "edge_width": self.edge_width,
                 "velocity": self.velocity}
        if self.implicit:
            attrs["implicit"] = 1
        return attrs


class SurfaceObstacle(Obstacle):
    """A rigid obstacle of any shape whose contact acts at the cell's
    surface ρ = ½ (docs/model.md, "The pipette's surface contact"): the
    penalty of :class:`SurfacePlates` on the overlap of the surface point
    x_s nearest to x with the obstacle,

        F_c = −k max(D(x_s), 0) |∇h(ρ)| ∇D(x_s),     x_s = x − s(ρ) n,

    D the obstacle's signed distance (positive inside it), ∇D its unit
    gradient (into the obstacle), so that the force pushes the cell's
    surface out along the obstacle's normal (frictionless). For a flat
    face D = ±y − h it is the force of :class:`SurfacePlates`. Outside a
    convex corner ∇D points from the corner, the contact of a rounded
    edge.

    Parameters
    ----------
    field : ndarray
        φ_o on the grid, in [0, 1] (only for the start's test and the
        drawings).
    distance : callable
        ``(x, y) → (D, ∂D/∂x, ∂D/∂y)`` on arrays of points, µm
        (:func:`spectralcell.shapes.pipette_wall_distance`).
    stiffness : float
        k, the penalty per overlap, kPa/µm (> 0).
    interface_width : float
        w of the cell's profile, µm.
    description : dict, optional
        Saved with the results.
    implicit : bool
        The increment spring, as :class:`SurfacePlates`.
    gradient_floor : float
        Regularisation of |∇ρ|² in n, 1/µm².
    """

    name = "surface_obstacle"

    def __init__(self, field, distance, stiffness, interface_width, description=None,
                 implicit=False, gradient_floor=1e-12):
        super().__init__(field, 1.0, description=description)
        _surface_contact(self, stiffness, interface_width, implicit, gradient_floor)
        self.distance = distance
        self._overlap = None

    def overlap(self, fields):
        """D(x_s), µm: how far the cell's surface point nearest to each grid
        point lies inside the obstacle (≤ 0: clear), and the unit normal
        ∇D there (two arrays). Kept for the last ``fields``: the force and
        the increment spring of a step read the same."""
        if self._overlap is not None and self._overlap[0] is fields:
            return self._overlap[1]
        signed, gx, gy = self.distance(*surface_points(fields, self.interface_width,
                                                       self.gradient_floor))
        self._overlap = (fields, (signed, (gx, gy)))
        return signed, (gx, gy)

    def force(self, fields):
        signed, (nx, ny) = self.overlap(fields)
        gx, gy = interface_gradient(fields)
        traction = -self.strength * np.maximum(signed, 0.0) * np.sqrt(gx * gx + gy * gy)
        return np.stack([traction * nx, traction * ny])

    def increment_stiffness(self, fields):
        """With ``implicit``: k|∇h(ρ)| where the surface is inside the
        obstacle, the contact's stiffness per volume against the normal
        motion of its surface, taken isotropic (it damps the increment's
        tangential part too, which the equilibrium does not feel)."""
        if not self.implicit:
            return None
        return _contact_spring(self.overlap(fields)[0], fields, self.strength)

    stable_with_mechanics_history = SurfacePlates.stable_with_mechanics_history
    step_safety = SurfacePlates.step_safety
    stable_with_phase_history = False
    step_limit_rule = SurfacePlates.step_limit_rule

    def step_limit(self, cell, grid):
        """As :meth:`SurfacePlates.step_limit`, 1.5 ξw/(0.75k); none with
        ``implicit`` (the increment's spring damps the lagged feedback)."""
        if self.implicit:
            return float("inf")
        return _surface_step_limit(cell, self.interface_width, self.strength, self.step_safety)

    def to_attrs(self):
        return {"contact": "surface", "contact_stiffness": self.strength,
                "implicit": int(self.implicit), **self.description}


class SurfaceSuction(Suction):
    """The suction as a traction on the part of the cell's surface that
    lies in the lumen (docs/model.md, "The pipette's surface contact"),

        F_p = ΔP p(x_s) ∇h(ρ),     p = ½[1 + tanh(L(x_s)/e)],

    L the lumen's signed distance (positive inside), x_s the surface point
    nearest to x (:func:`surface_points`): across a normal of the interface
    p is constant and ∇h(ρ) integrates to the inward unit normal, so a cap
    in the lumen carries the traction −ΔP n of the fluid, its resultant
    |ΔP| π R_p² along the axis for a cap that fills the mouth, whatever w
    (the seed's p(x) on the grid cuts through the interface at the mouth:
    the diffuse seal of set-up 7). No saturation f: the weight's integral
    across the interface is exactly one.

    Parameters
    ----------
    lumen : ndarray
        The seed's p(x) on the grid (for the drawings).
    distance : callable
        ``(x, y) → L`` on arrays of points, µm
        (:func:`spectralcell.shapes.pipette_lumen_distance`).
    interface_width : float
        w of the cell's profile, µm.
    edge : float
        e of p's edge, µm (> 0).
    pressure : float
        ΔP, kPa.
    gradient_floor : float
        Regularisation of |∇ρ|² in n, 1/µm².
    """

    name = "surface_suction"

    def __init__(self, lumen, distance, interface_width, edge, pressure=0.0,
                 gradient_floor=1e-12):
        super().__init__(lumen, pressure)
        self.distance = distance
        self.interface_width = check_number("interface_width", interface_width, "µm", 0.0,
                                            low_open=True)
        self.edge = check_number("edge", edge, "µm", 0.0, low_open=True)
        self.gradient_floor = gradient_floor

    def surface_lumen(self, fields):
        """p(x_s): 1 where the surface point nearest to x is in the lumen."""
        inside = self.distance(*surface_points(fields, self.interface_width,
                                               self.gradient_floor))
        return shapes.tanh_profile(inside, self.edge)

    def force(self, fields):
        if self.pressure == 0.0:
            return None
        return (self.pressure * self.surface_lumen(fields)) * interface_gradient(fields)

    def to_attrs(self):
        return {"pressure": self.pressure, "contact": "surface", "edge": self.edge}
