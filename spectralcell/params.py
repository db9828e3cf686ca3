"""Frozen parameter dataclasses with units, validation and attribute round trips.

Every field carries its unit and allowed range in ``dataclasses.field``
metadata. Constructors validate (ValueError/TypeError naming the parameter,
the value, its unit and the allowed range); :meth:`to_attrs` returns a
JSON-ready dict and :meth:`from_attrs` rebuilds the same object.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from . import units


def _param(default, unit, low=None, high=None, low_open=False, high_open=False, doc="",
           integer=False, unit_of=None):
    """A dataclass field with its metadata: ``unit`` (the unit text; with
    ``unit_of`` the plane-stress one), the allowed range, ``integer``, ``doc``
    (the long name shown in help texts) and ``unit_of``, a function of the
    geometry's name giving the unit where it depends on the geometry."""
    metadata = {"unit": unit, "low": low, "high": high, "low_open": low_open,
                "high_open": high_open, "doc": doc, "integer": integer}
    if unit_of is not None:
        metadata["unit_of"] = unit_of
    return field(default=default, metadata=metadata)


def _choice(default, choices, doc=""):
    """A dataclass field that takes one of ``choices`` (strings)."""
    return field(default=default, metadata={"choices": tuple(choices), "doc": doc})


def field_unit(meta, geometry: str | None = None) -> str:
    """The unit of a field with metadata ``meta`` in ``geometry`` (a name of
    :data:`spectralcell.units.GEOMETRIES`; None: its plane-stress unit)."""
    unit_of = meta.get("unit_of")
    if unit_of is None or geometry is None:
        return meta.get("unit", "")
    return unit_of(geometry)


def _range_text(name, meta, unit_text=""):
    low, high = meta["low"], meta["high"]
    lop = "<" if meta["low_open"] else "<="
    hop = "<" if meta["high_open"] else "<="
    if low is not None and high is not None:
        return f"{low} {lop} {name} {hop} {high}{unit_text}"
    if low is not None:
        return f"{name} {'>' if meta['low_open'] else '>='} {low}{unit_text}"
    if high is not None:
        return f"{name} {hop} {high}{unit_text}"
    return "any finite value"


def check_number(name, value, unit="", low=None, high=None, low_open=False, high_open=False,
                 integer=False):
    """Validate one number; return it as float (or int).

    Raises TypeError for non-numbers and ValueError, naming the parameter, its
    value, unit and allowed range, for non-finite or out-of-range values.
    """
    meta = {"low": low, "high": high, "low_open": low_open, "high_open": high_open}
    unit_text = f" {unit}" if unit and unit != "1" else ""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} = {value!r} must be a number{f' ({unit})' if unit else ''}")
    if integer and not float(value).is_integer():
        raise TypeError(f"{name} = {value!r} must be an integer")
    value = int(value) if integer else float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value}{unit_text} must be finite "
                         f"(allowed range {_range_text(name, meta, unit_text)})")
    bad = ((low is not None and (value < low or (low_open and value == low))) or
           (high is not None and (value > high or (high_open and value == high))))
    if bad:
        raise ValueError(f"{name} = {value}{unit_text} is outside the allowed range "
                         f"{_range_text(name, meta, unit_text)}")
    return value


def check_choice(name, value, choices):
    """Validate a string choice."""
    if not isinstance(value, str):
        raise TypeError(f"{name} = {value!r} must be a string, one of {list(choices)}")
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not one of {list(choices)}")
    return value


class _Parameters:
    """Mixin: validation from field metadata and attribute round trips."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            meta = f.metadata
            value = getattr(self, f.name)
            if "choices" in meta:
                check_choice(f.name, value, meta["choices"])
            elif "unit" in meta:
                object.__setattr__(self, f.name, check_number(
                    f.name, value, meta["unit"], meta["low"], meta["high"],
                    meta["low_open"], meta["high_open"], meta.get("integer", False)))
        self._validate()

    def _validate(self):
        pass

    def to_attrs(self) -> dict:
        """JSON-ready dict of every parameter (nested dataclasses as dicts)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.to_attrs() if isinstance(value, _Parameters) else value
        return out

    @classmethod
    def from_attrs(cls, attrs: dict):
        """Rebuild from :meth:`to_attrs` output; unknown names raise ValueError."""
        if not isinstance(attrs, dict):
            raise TypeError(f"attrs = {attrs!r} must be a dict")
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(attrs) - set(names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} parameter(s) {sorted(unknown)}; "
                             f"valid: {sorted(names)}")
        kwargs = {}
        for name, value in attrs.items():
            sub = names[name].metadata.get("dataclass")
            kwargs[name] = sub.from_attrs(value) if sub is not None and isinstance(value, dict) else value
        return cls(**kwargs)

    @classmethod
    def describe(cls) -> dict:
        """``{name: (default, unit, doc)}`` for help texts."""
        return {f.name: (f.default, f.metadata.get("unit", ""), f.metadata.get("doc", ""))
                for f in dataclasses.fields(cls)}


@dataclass(frozen=True)
class Material(_Parameters):
    """An isotropic linear-elastic material.

    Parameters
    ----------
    youngs_modulus : float
        E, kPa (> 0).
    poisson_ratio : float
        ν, dimensionless, -1 < ν <= 0.5 (ν < 0.5 is enforced by the geometries
        that need it).
    """

    youngs_modulus: float = _param(1.0, units.MODULUS, 0.0, None, low_open=True,
                                   doc="Young's modulus E")
    poisson_ratio: float = _param(0.5, "1", -1.0, 0.5, low_open=True, doc="Poisson ratio ν")

    def _validate(self):
        if not all(math.isfinite(c) for c in self.lame("plane-stress")):
            raise ValueError(f"youngs_modulus = {self.youngs_modulus} kPa with poisson_ratio = "
                             f"{self.poisson_ratio}: the Lamé coefficients overflow")

    def lame(self, geometry: str, thickness: float = 1.0) -> tuple[float, float]:
        """(λ, μ) in the geometry (see :func:`spectralcell.units.lame_coefficients`)."""
        return units.lame_coefficients(self.youngs_modulus, self.poisson_ratio, geometry, thickness)


#: the interface models, name → what it is (``Cell.interface_model``; the
#: definitions: docs/model.md, "The interface model"). The model reads the
#: name (``cell.interface_model``) to choose its formulation; adding a model
#: is one entry here and its implementation where the model dispatches on it.
INTERFACE_MODELS = {
    "seed": "the diffuse-interface formulation of docs/model.md (moduli, active stress, "
            "springs and surface forces weighted by h(ρ) across the interface; first "
            "order in the interface width w)",
    "second-order": "the nucleus' moduli interpolated as compliances, the adhesion "
                    "weighted by a(ρ) (first moment of the sharp edge), the suppression "
                    "spring moved 4w outside the edge, and the plates' and the pipette's "
                    "contact and suction at the cell's surface: second order in w for the "
                    "adhered disk (docs/model.md, 'The second-order interface model'; the "
                    "adhered disk, the plates of set-up 4 and the pipette of set-up 7 so "
                    "far)",
}


@dataclass(frozen=True)
class Cell(_Parameters):
    """Mechanical and phase-field parameters of a cell with a nucleus.

    Parameters
    ----------
    cytoplasm, nucleus : Material
        Elastic moduli of the two compartments.
    active_stress : float
        σ0, kPa (>= 0; contractile when > 0).
    nucleus_contraction : float
        f in Σ_act = [h(ρ) − f h(ψ)] σ0 d 1, in [0, 1].
    thickness : float
        Cell height d, µm (plane stress).
    friction : float
        ξ, nN·s/µm³ in plane stress (nN·s/µm⁴ otherwise), > 0.
    suppression : float
        γ, a spring: nN/µm³ in plane stress (nN/µm⁴ otherwise), >= 0.
    diffusion : float
        D_ρ = D_ψ, µm²/s, > 0.
    interface_width : float
        w, µm, > 0: the flat profile is ½[1 + tanh(s/w)] and c = 2D/w².
    saturation : float
        ϵ in f(q) = sqrt(1 + ϵ|∇q|²), µm², >= 0.
    interface_model : str
        The formulation of the diffuse interface, one of
        :data:`INTERFACE_MODELS`: ``"seed"`` (the default), the formulation
        of docs/model.md ("The interface model"); ``"second-order"``, its
        second-order variant for the adhered disk, the plates of set-up 4 and
        the pipette of set-up 7 ("The second-order interface model", "The
        plates' surface contact", "The pipette's surface contact").
    """

    cytoplasm: Material = field(default_factory=Material, metadata={"dataclass": Material})
    nucleus: Material = field(default_factory=lambda: Material(10.0, 0.5),
                              metadata={"dataclass": Material})
    active_stress: float = _param(1.0, units.MODULUS, 0.0, None, doc="active stress σ0")
    nucleus_contraction: float = _param(0.0, "1", 0.0, 1.0, doc="nucleus contraction fraction f")
    thickness: float = _param(1.0, units.LENGTH, 0.0, None, low_open=True, doc="cell height d")
    friction: float = _param(0.004, units.friction_unit("plane-stress"), 0.0, None,
                             low_open=True, doc="friction ξ", unit_of=units.friction_unit)
    # γ is a spring (a force density per displacement, docs/model.md,
    # 'Conventions'): the unit of the adhesion Y, not of ξ
    suppression: float = _param(0.014, units.adhesion_unit("plane-stress"), 0.0, None,
                                doc="suppression γ", unit_of=units.adhesion_unit)
    diffusion: float = _param(1.25, "µm²/s", 0.0, None, low_open=True,
                              doc="phase-field diffusion D")
    interface_width: float = _param(0.5, units.LENGTH, 0.0, None, low_open=True,
                                    doc="interface width w")
    saturation: float = _param(0.0025, "µm²", 0.0, None, doc="saturation regulariser ϵ")
    interface_model: str = _choice("seed", INTERFACE_MODELS,
                                   doc="formulation of the diffuse interface (seed: the "
                                       "first-order formulation of docs/model.md)")

    def _validate(self):
        for name in ("cytoplasm", "nucleus"):
            if not isinstance(getattr(self, name), Material):
                raise TypeError(f"{name} = {getattr(self, name)!r} must be a Material")
        if not (math.isfinite(self.well_depth) and self.well_depth > 0):
            raise ValueError(f"diffusion = {self.diffusion} µm²/s with interface_width = "
                             f"{self.interface_width} µm: the well depth c = 2D/w² = "
                             f"{self.well_depth} 1/s must be finite and > 0")

    @property
    def well_depth(self) -> float:
        """c = 2 D / w², 1/s."""
        return 2.0 * self.diffusion / self.interface_width / self.interface_width


SCHEMES = ("semi-implicit", "implicit-pcg")
#: the mechanics discretisations (Numerics.discretisation)
DISCRETISATIONS = ("auto", "fourier", "rotated")
#: how quasi-static stages reach equilibrium (Numerics.equilibrium_method)
EQUILIBRIUM_METHODS = ("auto", "march", "static")


@dataclass(frozen=True)
class Numerics(_Parameters):
    """Numerical parameters of the time stepping.

    Parameters
    ----------
    dt : float
        Time step, s (> 0). With ``adaptive`` it is the largest step taken.
    scheme : str
        ``"semi-implicit"``: constant-reference implicit mechanics, no inner
        solve; ``"implicit-pcg"``: variable-coefficient implicit mechanics
        solved by preconditioned conjugate gradients. See :mod:`spectralcell.stepping`.
    adaptive : bool-like int
        1: shorten steps so that advection changes a phase field by at most
        ``max_phase_change`` per step (accuracy of the interface path);
        0: fixed steps.
    max_phase_change : float
        Largest allowed max|Δt v·∇φ| per step, in (0, 0.5].
    error_tolerance : float
        With ``adaptive``: the largest relative local time error of the
        displacement per step, estimated as ½ max|δ − (Δt/Δt_prev) δ_prev| /
        max|u| (the difference of the step from the previous one, which is
        the local error of backward Euler); 0 switches the control off. The
        step is retried shorter above it and grows while below.
    time_order : int
        1: backward Euler for the mechanics; 2: variable-step BDF2
        (second order; ``implicit-pcg`` only, the semi-implicit scheme is
        first order).
    phase_advection : {"damped", "exact"}
        How the phase update transports the phase fields with the material:
        ``"damped"`` (the default, the seed scheme), the advection inside
        the stabilised phase solve, which damps the transport's departure
        from the fields it is centred on: backward Euler (the static steps'
        transport, the semi-implicit scheme, ``time_order = 1``) carries
        the interface only c/(c + S + D k²) of the way (c = 1/Δt, S = 2 ×
        the well depth: 19 % of each step's transport lost at Δt = 0.01 s
        and w = 0.5 µm, 52 % at 0.25 µm), BDF2 loses what its extrapolation
        misses; so the equilibrium a run reaches moves with Δt (0.4–1 % in
        the plates' forces). ``"exact"``: the stabilisation centred on the
        fields the advection alone gives, so that the interface moves with
        the material and the equilibrium no longer depends on Δt (to
        0.03 %); it also takes away the damping of the interface's
        feedback on the mechanics, which then wants shorter steps
        (docs/model.md, "The phase fields' transport").
    equilibrium_tolerance : float
        Relative force-balance residual at which a quasi-static run stops.
    equilibrium_speed_floor : float
        µm/s (≥ 0). The equilibrium residual is the force imbalance ‖ρ r‖
        relative to the drive ‖ρ b‖ (the cell's speed against the speed the
        drive alone would give it); the drive is taken at least ξ × this
        speed (ρ-weighted RMS), as scipy's solvers take max(rtol‖b‖, atol).
        0 (the default): the drive alone. Where a stage's drive all but
        vanishes (plates off the cell, touching it only with the tails of
        both edges) the relative test asks for a stillness the diffuse
        contact's creep never reaches; with the floor such a stage ends
        once the cell moves slower than ``equilibrium_tolerance`` × this
        (docs/model.md, "Equilibrium test").
    cg_tolerance : float
        Relative residual of the inner CG solve (``implicit-pcg``).
    cg_max_iterations : int
        Iteration cap of the inner solve.
    discretisation : {"auto", "fourier", "rotated"}
        The mechanics' derivatives: ``"fourier"``, spectral (the seed
        formulation); ``"rotated"``, rotated staggered differences (Willot
        2015), strain and moduli at the cell corners, well conditioned in
        soft and empty regions, with Green–Jacobi preconditioned CG
        (docs/model.md, "The rotated discretisation"; in axial symmetry a
        weighted corner stencil solved by plain CG, "In axial symmetry");
        ``"auto"`` (the default): rotated in axial symmetry, where the
        spectral inner solve stagnates at w/Δx ≈ 2–2.6 and the rotated one
        reaches the same plate forces (within 0.11 %) and aspiration length
        many times faster; fourier in the plane, where the rotated
        differences, being second order, move some readings at the
        reference grids by more than the spectral grid error
        (docs/model.md, "Choosing it"). The resolved choice is the
        dataset's ``discretisation`` attribute.
    equilibrium_method : {"auto", "march", "static"}
        How a quasi-static stage (one that asks only for its equilibrium)
        reaches it: ``"march"``, time steps until the residual is below
        ``equilibrium_tolerance``; ``"static"``, static solves of the
        mechanics for the frozen phase fields, each followed by the phase
        fields' transport with the displacement increment
        (:mod:`spectralcell.statics`; an inner-solve scheme only, and only
        where static steps reach the marched equilibrium: stages marked
        ``Stage.quasi_static``, the adhered disk); ``"auto"``: static where
        allowed (with an inner-solve scheme), time steps elsewhere. The
        default is ``"march"``: the equilibrium of the phase fields depends
        on the path to it (docs/model.md, "Quasi-static stages as
        statics").
    fft_backend : {"auto", "pyfftw", "scipy"}
    fft_threads : int
    """

    dt: float = _param(1e-3, units.TIME, 0.0, 10.0, low_open=True, doc="time step")
    scheme: str = _choice("implicit-pcg", SCHEMES,
                          doc="mechanics scheme (semi-implicit: cheaper steps, slower "
                              "equilibrium)")
    adaptive: int = _param(1, "1", 0, 1, integer=True,
                           doc="1: shorten steps in fast transients (accuracy); 0: fixed dt")
    max_phase_change: float = _param(0.02, "1", 0.0, 0.5, low_open=True,
                                     doc="adaptive-step bound on the advective phase-field "
                                         "change")
    error_tolerance: float = _param(0.0, "1", 0.0, 1.0,
                                    doc="with adaptive: relative local time error per step "
                                        "(0: no error control)")
    time_order: int = _param(2, "1", 1, 2, integer=True,
                             doc="mechanics time stepping: 1 backward Euler, 2 BDF2 "
                                 "(implicit-pcg)")
    phase_advection: str = _choice("damped", ("damped", "exact"),
                                   doc="phase-field transport: damped (inside the stabilised "
                                       "solve, the seed scheme) or exact (undamped)")
    equilibrium_tolerance: float = _param(1e-3, "1", 0.0, 1.0, low_open=True,
                                          doc="relative force residual that ends a run")
    equilibrium_speed_floor: float = _param(0.0, units.VELOCITY, 0.0, None,
                                            doc="the drive of the equilibrium residual is "
                                                "taken at least ξ × this (0: the drive alone)")
    cg_tolerance: float = _param(3e-2, "1", 0.0, 1.0, low_open=True,
                                 doc="implicit-pcg: each step's inner solve stops at this "
                                     "fraction of its initial residual")
    cg_max_iterations: int = _param(1000, "1", 1, None, integer=True,
                                    doc="iteration cap of the inner solve")
    discretisation: str = _choice("auto", DISCRETISATIONS,
                                  doc="mechanics derivatives: fourier (spectral), rotated "
                                      "(staggered differences, robust in soft regions) or "
                                      "auto (rotated in axial symmetry, fourier in the plane)")
    equilibrium_method: str = _choice("march", EQUILIBRIUM_METHODS,
                                      doc="quasi-static stages: march (time steps), static "
                                          "(static solves and transport) or auto (static "
                                          "where it reaches the marched equilibrium)")
    fft_backend: str = _choice("auto", ("auto", "pyfftw", "scipy"), doc="FFT library")
    fft_threads: int = _param(1, "1", 1, 256, integer=True, doc="threads per FFT")

    def _validate(self):
        object.__setattr__(self, "adaptive", int(self.adaptive))
        if self.adaptive not in (0, 1):
            raise ValueError(f"adaptive = {self.adaptive} must be 0 or 1")
