"""Set-ups as declarative specs: parameters derived from the dataclass
metadata of :mod:`spectralcell.params`, and the parts a set-up builds.

A :class:`SetupSpec` states what a set-up is: its parameters (a table of
:class:`Parameter`, most of them derived from the fields of
:class:`~spectralcell.params.Numerics`, :class:`~spectralcell.params.Cell`
and :class:`~spectralcell.params.Material` with :func:`field_parameter`,
stating only the defaults and help texts the set-up changes), how it lays
out and builds its parts (``layout``, ``forces``, ``initial_fields``,
``stages``, ``diagnostics``: functions of the :class:`Parts` made so far),
its post-processing, its title and its figure. Calling the spec with
parameters returns a ready :class:`~spectralcell.runner.Run`; the one runner
(:mod:`spectralcell.runner`) does the stages, streaming, checkpoints,
restart and failures for every set-up. A set-up that reuses another's parts
calls the other's hook functions (composition): it never changes another
set-up's run.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..params import Cell, Material, Numerics, check_choice, check_number, field_unit
from ..runner import STAGE_LONG_NAME

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Parameter:
    """One set-up parameter: default, unit, allowed range or choices, help."""

    name: str
    default: Any
    unit: str = "1"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    integer: bool = False
    doc: str = ""

    def validate(self, value):
        if self.choices is not None:
            return check_choice(self.name, value, self.choices)
        return check_number(self.name, value, self.unit, self.low, self.high, self.low_open,
                            self.high_open, self.integer)

    def parse(self, text: str):
        """Parse a command-line string (never evaluated as code)."""
        if self.choices is not None:
            return self.validate(text)
        try:
            value = int(text) if self.integer else float(text)
        except ValueError:
            kind = "an integer" if self.integer else "a number"
            raise ValueError(f"{self.name} = {text!r} is not {kind}"
                             f"{'' if self.unit in ('', '1') else f' ({self.unit})'}") from None
        return self.validate(value)

    def describe(self) -> str:
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        if self.choices is not None:
            allowed = f"one of {', '.join(map(str, self.choices))}"
        else:
            lo = "" if self.low is None else f"{self.low} {'<' if self.low_open else '<='} "
            hi = "" if self.high is None else f" {'<' if self.high_open else '<='} {self.high}"
            allowed = f"{lo}{self.name}{hi}" if (lo or hi) else "any number"
        return f"{self.name} = {self.default}{unit}  ({allowed}) {self.doc}".rstrip()


def field_parameter(owner, field_name: str, *, name: str | None = None,
                    geometry: str | None = None, **overrides) -> Parameter:
    """The :class:`Parameter` of a field of a parameter dataclass.

    Parameters
    ----------
    owner : type
        :class:`~spectralcell.params.Numerics`, :class:`~spectralcell.params.Cell`
        or :class:`~spectralcell.params.Material`.
    field_name : str
    name : str, optional
        The set-up's name for it (default: the field's).
    geometry : str, optional
        The geometry whose unit applies (friction and suppression: per
        geometry); None: the plane-stress unit.
    **overrides
        Any :class:`Parameter` attribute the set-up changes (``default``,
        ``doc``, a range bound).
    """
    fields = {f.name: f for f in dataclasses.fields(owner)}
    try:
        declared = fields[field_name]
    except KeyError:
        raise ValueError(f"{owner.__name__} has no field {field_name!r}") from None
    meta = declared.metadata
    values = {"name": name or field_name, "default": declared.default, "doc": meta.get("doc", "")}
    if "choices" in meta:
        values["choices"] = tuple(meta["choices"])
    else:
        values.update(unit=field_unit(meta, geometry), low=meta["low"], high=meta["high"],
                      low_open=meta["low_open"], high_open=meta["high_open"],
                      integer=meta.get("integer", False))
    values.update(overrides)
    return Parameter(**values)


#: the fields of :class:`~spectralcell.params.Numerics` every set-up exposes
#: (``cg_max_iterations`` keeps its default)
NUMERICS_FIELDS = ("scheme", "discretisation", "equilibrium_method", "equilibrium_tolerance",
                   "equilibrium_speed_floor", "max_phase_change", "adaptive",
                   "error_tolerance", "time_order", "phase_advection", "cg_tolerance",
                   "fft_backend", "fft_threads")


def numerics_parameters(equilibrium_tolerance: float, tolerance_doc: str,
                        error_tolerance: float = 0.0, cg_tolerance: float = 3e-2, *,
                        dt: float | None = None,
                        dt_doc: str = "largest time step (adaptive steps are shorter in fast "
                                      "transients)",
                        discretisation: str | None = None,
                        discretisation_doc: str | None = None,
                        speed_floor: float = 0.0, speed_floor_doc: str | None = None) -> tuple:
    """The numerical parameters of a set-up (:data:`NUMERICS_FIELDS` of
    :class:`~spectralcell.params.Numerics`, and ``dt`` when its default
    ``dt`` (s) is given) with the set-up's defaults of the equilibrium,
    local time-error and inner-solve tolerances, of the equilibrium test's
    ``equilibrium_speed_floor`` (µm/s, ``speed_floor_doc`` says why), and of
    the mechanics' ``discretisation`` where the set-up chooses another than
    Numerics' (``discretisation_doc`` says why)."""
    defaults = {"equilibrium_tolerance": {"default": equilibrium_tolerance, "doc": tolerance_doc},
                "error_tolerance": {"default": error_tolerance},
                "cg_tolerance": {"default": cg_tolerance}}
    if speed_floor:
        defaults["equilibrium_speed_floor"] = {"default": speed_floor, "doc": speed_floor_doc}
    if discretisation is not None:
        defaults["discretisation"] = {"default": discretisation, "doc": discretisation_doc}
    names = NUMERICS_FIELDS if dt is None else ("dt",) + NUMERICS_FIELDS
    if dt is not None:
        defaults["dt"] = {"default": dt, "doc": dt_doc}
    return tuple(field_parameter(Numerics, name, **defaults.get(name, {})) for name in names)


def increment_spring(p) -> bool:
    """Whether the surface contact takes its increment spring: with the
    undamped transport (``phase_advection = "exact"``) only. The spring
    lifts the contact's step limit, and with the damped transport the
    longer steps move the equilibrium (the sphere's E_eff at 256², w = 0.5
    µm: 1.208 against 1.182 with the limited steps; docs/model.md, "The
    contact's increment spring")."""
    return p["phase_advection"] == "exact"


def material_parameters(geometry: str = "plane-stress", **overrides) -> tuple:
    """The material parameters of a set-up: E_C (``cytoplasm_modulus``,
    :class:`~spectralcell.params.Material`'s Young's modulus), ν of both
    compartments (``poisson_ratio``), the friction ξ and the suppression γ
    (:class:`~spectralcell.params.Cell`, in the units of ``geometry``).
    ``overrides``: ``{name: {attribute: value}}`` of what the set-up changes."""
    declared = (
        field_parameter(Material, "youngs_modulus", name="cytoplasm_modulus", doc="E_C"),
        field_parameter(Material, "poisson_ratio", doc="ν_C = ν_N"),
        field_parameter(Cell, "friction", geometry=geometry, doc="ξ"),
        field_parameter(Cell, "suppression", geometry=geometry, doc="γ"),
    )
    return tuple(dataclasses.replace(p, **overrides.get(p.name, {})) for p in declared)


def common_parameters() -> tuple:
    """The parameters every set-up accepts, whether its table declares them
    or not (:class:`SetupSpec` adds those it lacks): ``interface_model``, the
    formulation of the diffuse interface (:class:`~spectralcell.params.Cell`,
    :data:`~spectralcell.params.INTERFACE_MODELS`; docs/model.md, "The
    interface model"), which :func:`cell_from` passes to the Cell."""
    return (field_parameter(Cell, "interface_model"),)


def table(*parameters: Parameter) -> dict[str, Parameter]:
    """``{name: Parameter}`` of ``parameters`` (a set-up's ``PARAMETERS``)."""
    return {p.name: p for p in parameters}


def resolve_parameters(setup: str, declared: dict[str, Parameter], given: dict) -> dict:
    """Defaults updated by ``given``; unknown names and bad values raise ValueError."""
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for set-up {setup!r}; "
                         f"valid: {sorted(declared)}")
    values = {name: p.default for name, p in declared.items()}
    for name, value in given.items():
        values[name] = declared[name].validate(value)
    return values


#: largest σ0/E_C: the model is linear elasticity, whose strains are of order
#: σ0/E (the set-ups of docs/model.md use at most 1)
MAX_ACTIVE_STRESS_RATIO = 10.0


def check_active_stress(active_stress: float, cytoplasm_modulus: float):
    """ValueError unless σ0 <= 10 E_C (strains of order one at most)."""
    if active_stress > MAX_ACTIVE_STRESS_RATIO * cytoplasm_modulus:
        raise ValueError(
            f"active_stress = {active_stress} kPa with cytoplasm_modulus = "
            f"{cytoplasm_modulus} kPa: σ0/E_C = {active_stress / cytoplasm_modulus:.3g} is "
            f"outside the range 0 <= σ0/E_C <= {MAX_ACTIVE_STRESS_RATIO:g} of linear "
            "elasticity (strains of order σ0/E_C)")


def _scalar_fields(owner) -> list[str]:
    return [f.name for f in dataclasses.fields(owner) if "dataclass" not in f.metadata]


def cell_from(p: dict, **fixed) -> Cell:
    """The :class:`~spectralcell.params.Cell` of resolved set-up parameters:
    the cytoplasm's E_C (``cytoplasm_modulus``) and ν (``poisson_ratio``),
    the nucleus' E_N = E_C · ``stiffness_ratio`` and ν, and every scalar
    field of Cell found by name in ``p`` or ``fixed`` (what the set-up sets
    itself, e.g. ``active_stress=0.0`` or ``nucleus_contraction=p["f"]``)."""
    values = {**p, **fixed}
    check_active_stress(values.get("active_stress", Cell.active_stress),
                        values["cytoplasm_modulus"])
    modulus, poisson = values["cytoplasm_modulus"], values["poisson_ratio"]
    return Cell(cytoplasm=Material(modulus, poisson),
                nucleus=Material(modulus * values["stiffness_ratio"], poisson),
                **{name: values[name] for name in _scalar_fields(Cell) if name in values})


def numerics_from(p: dict, **fixed) -> Numerics:
    """The :class:`~spectralcell.params.Numerics` of resolved set-up
    parameters: every field found by name in ``p`` or ``fixed``."""
    values = {**p, **fixed}
    return Numerics(**{name: values[name] for name in _scalar_fields(Numerics)
                       if name in values})


def check_interface_width(width: float, grid, points: int, length: float,
                          length_name: str = "domain_size"):
    """ValueError unless w ≥ 2Δx, naming the width and grid that would do."""
    if width < 2 * grid.spacing:
        raise ValueError(
            f"interface_width = {width} µm is below two grid spacings (2Δx = "
            f"{2 * grid.spacing:.4g} µm at grid = {points} over {length_name} = {length} µm): "
            f"use interface_width >= {2 * grid.spacing:.4g} µm or grid >= "
            f"{int(np.ceil(2 * length / width / 2) * 2)}")


#: the interface width, in grid spacings, that a grid too coarse for the
#: set-up's width gets when the width is not given (a quick look)
QUICK_WIDTH_SPACINGS = 2.5

#: the grids :meth:`SetupSpec.quick_grid` tries, smallest first
QUICK_GRIDS = (64, 80, 96, 128, 160, 192, 256)


def grid_spacing(p: dict) -> float:
    """The grid spacing of resolved parameters, µm: the domain's length
    (``domain_size``, or ``domain_width`` of a 2:1 domain with grid/2 points
    over half of it) over ``grid`` points."""
    length = p["domain_size"] if "domain_size" in p else p["domain_width"]
    return length / p["grid"]


def width_for_grid(width: float, spacing: float) -> float:
    """The interface width a run without a given width uses: ``width`` (the
    set-up's) where the grid resolves it (w ≥ 2Δx), else
    :data:`QUICK_WIDTH_SPACINGS` Δx."""
    return width if width >= 2 * spacing else QUICK_WIDTH_SPACINGS * spacing


def width_note(setup: str, width: float, widened: float, p: dict) -> str:
    """The note of a run whose width was widened for its grid: the width
    used, and the grid the set-up's width needs."""
    points = int(np.ceil(2 * grid_spacing(p) * p["grid"] / width / 2) * 2)
    return (f"{setup}: interface_width widened from the set-up's {width:g} µm to "
            f"{widened:.4g} µm ({QUICK_WIDTH_SPACINGS:g} grid spacings at grid = {p['grid']}) "
            f"for a quick look; the reference width {width:g} µm needs grid >= {points} "
            f"(or give interface_width)")


@dataclass
class Parts:
    """What a spec builds for one set of parameters, filled in this order by
    :meth:`SetupSpec.build`: ``grid``, ``geometry`` (``layout``), ``cell``,
    ``numerics``, ``forces``, ``model``, ``stepper``, ``state``
    (``initial_fields``), ``stages``, ``diagnostics``. ``facts`` holds the
    set-up's derived numbers (lengths, heights), written by its hooks and
    read by its post-processing (``run.facts``)."""

    parameters: dict
    grid: Any = None
    geometry: Any = None
    cell: Any = None
    numerics: Any = None
    forces: list = field(default_factory=list)
    model: Any = None
    stepper: Any = None
    state: Any = None
    stages: tuple = ()
    diagnostics: Any = None
    facts: dict = field(default_factory=dict)

    def force(self, kind):
        """The one force term of type ``kind``."""
        found = [f for f in self.forces if isinstance(f, kind)]
        if len(found) != 1:
            raise ValueError(f"expected one {kind.__name__} term, found {len(found)}")
        return found[0]


def add_cell_diagnostics(table, parts):
    """Add the series every set-up records to the registry ``table``: the
    cell-averaged displacement ⟨|u|⟩ and the cell's volume (its area in the
    plane geometries), with the geometry's volume element."""
    from .. import diagnostics

    grid, geometry = parts.grid, parts.geometry
    table.add("mean_displacement",
              lambda s: diagnostics.mean_displacement(s.rho, s.displacement, grid, geometry),
              "µm", "cell-averaged displacement ⟨|u|⟩ = ∫ρ|u| dV/∫ρ dV")
    volume = (("µm³", "cell volume ∫ρ dV") if geometry.axisymmetric else
              ("µm²", "cell area ∫ρ dΩ (per length in plane strain)"))
    table.add("cell_volume", lambda s: diagnostics.cell_volume(s.rho, grid, geometry), *volume)
    return table


def _no_stages(_parts) -> tuple:
    return ()


@dataclass(frozen=True)
class SetupSpec:
    """A set-up, declared.

    Parameters
    ----------
    name : str
        Registry name (``spectralcell run NAME``).
    summary : str
        One line for ``spectralcell list``.
    parameters : dict of str to Parameter
    layout : callable(parts) -> (Grid, Geometry)
        Validates the parameters that fix the layout and makes the grid and
        the geometry (may write ``parts.facts``).
    forces : callable(parts) -> list
        The force terms (``parts.cell`` is made).
    initial_fields : callable(parts) -> (rho, psi)
        The initial phase fields (``parts.model`` is made).
    diagnostics : callable(parts) -> spectralcell.series.Diagnostics
        The time series of the set-up (``parts.state`` and stages are made).
    postprocess : callable(run, state, history, elapsed) -> xarray.Dataset
    title : callable(parameters) -> str
    stages : callable(parts) -> tuple of Stage
        The loading programme; empty: one stage to ``t_end`` (or equilibrium).
    t_end : callable(parts) -> float, optional
        Default: the sum of the stages' durations, or ``parameters["t_end"]``.
    until_equilibrium : callable(parameters) -> bool
        Without stages: end the run at mechanical equilibrium.
    cell, numerics : callable(parameters)
        Default :func:`cell_from`, :func:`numerics_from`.
    stage_long_name : str
        Long name of the ``stage`` series of a staged run.
    part_parameters : callable(parameters) -> dict
        The parameters the parts are built from (default: the set-up's own;
        a set-up that reuses another's hooks adds the values it fixes).
    figure : callable(dataset) -> matplotlib Figure, optional
    quick_settings : dict
        Parameters of a quick look besides its grid (``--quick``), e.g.
        looser tolerances where the reference ones cost most of the time.
    static_equilibrium : bool
        Without stages: static steps reach about the equilibrium of time
        steps (``equilibrium_method = "static"`` is available; checked in
        tests/test_rotated.py; where they part: docs/model.md, "Quasi-static
        stages as statics").
    interface_models : tuple of str
        The interface models the set-up's terms implement (``"seed"``
        always; ``"second-order"`` where its force terms and outputs are
        those of docs/model.md, "The second-order interface model").

    Notes
    -----
    The :func:`common_parameters` that ``parameters`` lacks are added to it
    (the same dict: the set-up module's table then lists them too), so that
    every set-up accepts them.
    """

    name: str
    summary: str
    parameters: dict
    layout: Callable
    forces: Callable
    initial_fields: Callable
    diagnostics: Callable
    postprocess: Callable
    title: Callable
    stages: Callable = _no_stages
    t_end: Callable | None = None
    until_equilibrium: Callable = lambda _p: True
    cell: Callable = cell_from
    numerics: Callable = numerics_from
    stage_long_name: str = STAGE_LONG_NAME
    part_parameters: Callable = dict
    figure: Callable | None = None
    quick_settings: dict = field(default_factory=dict)
    static_equilibrium: bool = False
    interface_models: tuple = ("seed",)

    def __post_init__(self):
        for parameter in common_parameters():
            self.parameters.setdefault(parameter.name, parameter)

    def quick_parameters(self, given: dict | None = None) -> dict:
        """The parameters of a quick look (``spectralcell run SETUP
        --quick``): ``given`` kept, :attr:`quick_settings` for what it does
        not set, and :meth:`quick_grid` unless it sets the grid."""
        given = dict(given or {})
        quick = {**self.quick_settings, **given}
        if "grid" not in given:
            quick["grid"] = self.quick_grid(quick)
        return quick

    def resolve(self, given: dict) -> dict:
        """Validated parameters: the defaults updated by ``given``. Without a
        given ``interface_width``, a grid too coarse for the set-up's width
        (w < 2Δx) gets :func:`width_for_grid` (2.5 Δx); a given width too
        small for the grid is refused when the layout is made."""
        p = resolve_parameters(self.name, self.parameters, given)
        if "interface_width" in self.parameters and "interface_width" not in given:
            spacing = grid_spacing(self.part_parameters(p))
            p["interface_width"] = width_for_grid(p["interface_width"], spacing)
        return p

    def quick_width_note(self, p: dict) -> str | None:
        """The note of resolved parameters whose width was widened for the
        grid (:meth:`resolve`); None where it is the set-up's."""
        declared = self.parameters.get("interface_width")
        if declared is None or p["interface_width"] == declared.default:
            return None
        spacing = grid_spacing(self.part_parameters(p))
        if p["interface_width"] != width_for_grid(declared.default, spacing):
            return None
        return width_note(self.name, declared.default, p["interface_width"],
                          self.part_parameters(p))

    def quick_grid(self, given: dict | None = None) -> int:
        """The smallest grid of a quick look: the first of :data:`QUICK_GRIDS`
        below the set-up's default grid at which its layout fits (the
        parameters ``given`` kept, the width widened for the grid unless
        given), else the default grid."""
        given = {name: value for name, value in (given or {}).items() if name != "grid"}
        default = self.parameters["grid"].default
        for points in (g for g in QUICK_GRIDS if g < default):
            try:
                p = self.resolve({**given, "grid": points})
                self.layout(Parts(self.part_parameters(p)))
            except ValueError:
                continue
            return points
        return default

    def build(self, p: dict) -> Parts:
        """The :class:`Parts` of resolved parameters ``p``."""
        from ..model import Model
        from ..stepping import Stepper

        parts = Parts(self.part_parameters(p))
        parts.grid, parts.geometry = self.layout(parts)
        parts.cell = self.cell(parts.parameters)
        parts.numerics = self.numerics(parts.parameters)
        parts.forces = list(self.forces(parts))
        parts.model = Model(parts.grid, parts.cell, parts.geometry, parts.forces, parts.numerics)
        # the geometry the mechanics' discretisation uses (axial symmetry with
        # the rotated stencil: its dual-cell volume element), so that the
        # readings and energies integrate with the discrete dynamics' weights
        parts.geometry = parts.model.geometry
        parts.stepper = Stepper(parts.model, parts.numerics)
        parts.state = parts.stepper.initial_state(*self.initial_fields(parts))
        parts.stages = tuple(self.stages(parts))
        parts.diagnostics = self.diagnostics(parts)
        return parts

    def end_time(self, parts: Parts) -> float:
        """The run's largest simulated time, s."""
        if self.t_end is not None:
            return self.t_end(parts)
        if parts.stages:
            return sum(stage.duration for stage in parts.stages)
        return parts.parameters["t_end"]

    def __call__(self, **parameters):
        """A ready :class:`~spectralcell.runner.Run` of the set-up."""
        from ..runner import Run

        p = self.resolve(parameters)
        note = self.quick_width_note(p)
        try:
            run = Run.from_spec(self, p)
        except ValueError as error:
            if note is None:
                raise
            raise ValueError(f"{error}; {note}; the set-up's defaults fit from grid = "
                             f"{self.quick_grid(parameters)}") from None
        if note is not None:
            logger.warning("%s", note)
            run.postprocess = _noted(run.postprocess, note)
        return run


def _noted(postprocess, note):
    """``postprocess`` whose dataset carries ``note`` (``interface_width_note``)."""
    def noted(run, state, history, elapsed):
        dataset = postprocess(run, state, history, elapsed)
        dataset.attrs["interface_width_note"] = note
        return dataset
    return noted
