"""Set-up 6 of docs/model.md, compression mode: the sphere of set-up 4 between
plates that move together at a constant velocity.

The cell, the plates and the numerics are those of ``plate-compression``
(:mod:`spectralcell.setups.plate_compression`, built by it), except the
time-error tolerance: ``error_tolerance`` is 3·10⁻⁵ here (10⁻³ there), for
the relaxation's energy identity, and ``cg_tolerance`` 3·10⁻² (0.3 there:
moving plates are a dynamic run). With
``plate_velocity`` v > 0 each plate moves towards the centre at v (µm/s)
from the start (a :class:`~spectralcell.protocols.PlateVelocity` stage)
until the cell is compressed by ``max_compression`` of 2R_C; the cell
cannot relax while it is pressed, so the force at a given compression grows
with v (the friction ξ makes the solid a Kelvin–Voigt body). With v = 0 the
plates close quasi-statically, one grid spacing at a time to equilibrium,
and the run is the plate-compression run with the same parameters (the
same curve).

Outputs, besides those of every run: ``plate_force(time)`` with the
coordinate ``compression(time)`` = δ/(2R_C), δ = H₀ − H(t) (v > 0; for
v = 0, ``plate_force(compression)`` and the Hertz or cylinder fit of
plate-compression), the source's readings ``plate_force_seed`` F_seed =
∫|∇·Σ| ρ dV and ``plate_travel`` δ = H₀ − 2h (on ``time`` while the plates
move, on ``compression`` at v = 0; docs/model.md, "The source's readings"),
and ``force_at_compression_limit``: the plate force at
the last time (v = 0: the last equilibrium) with δ/(2R_C) ≤
``compression_limit`` (the model: 0.05), with that compression in
``compression_at_limit``.

With ``mode = "relaxation"`` the run is the relaxation experiment of set-up 6
instead: the plates close quasi-statically (one grid spacing at a time, to
equilibrium, as plate-compression) to δ = ``max_compression``·2R_C
(default 0.1), are removed at once (:class:`~spectralcell.protocols.RemovePlates`),
and the cell relaxes for ``release_duration`` s. Besides the quasi-static
curve and its contact-law fit (``effective_modulus`` E_eff), it records

* ``strain_energy(time)``: E_ε = ½∫σ:ε dV with the geometry's volume
  element (:meth:`spectralcell.model.Model.strain_energy`), every step;
* ``dissipated_energy(time)``: D(t) = ∫₀ᵗ∫ ξ|∂t u|² dV dt' since the
  removal (NaN before), summed step by step from the velocity of each step
  (ξ|Δu|²/Δt: second-order accurate for a smooth relaxation), independently
  of E_ε, so that the balance below checks the scheme and is no identity;
* ``suppression_energy(time)``: E_γ = ½∫γ(1 − h(ρ))|u|² dV, the energy of
  the springs that hold the outside (:func:`spectralcell.energetics.suppression_energy`),
  part of the elastic energy: E_0 = (E_ε + E_γ)(0) (``initial_elastic_energy``);
* ``interface_work(time)``: W(t) = ∫₀ᵗ P dt' since the removal, the work of
  the moving interfaces on the stored energy
  (:meth:`~spectralcell.model.Model.interface_power`: where h(ρ) and h(ψ)
  change under strain, the stored energy changes at fixed u);

the fits E_ε = E_0 exp(−2t/τ_R) and D = E_0 [1 − exp(−2t/τ_R)] (t since
the removal) with their R², ``relaxation_time`` τ_R the mean of the two,
``initial_strain_energy`` E_0 (measured at the removal),
``effective_viscosity`` η_eff = E_eff·τ_R, and two balances:

* ``energy_balance_error``, the model's energy identity: max over the
  relaxation of |E_ε + E_γ + D − W − (E_ε + E_γ)(0)|/(E_ε + E_γ)(0). It is
  zero for the exact dynamics; the run solves each step's force balance to
  ``RELAXATION_CG_TOLERANCE`` (10⁻³, or ``cg_tolerance`` if that is
  smaller; the default 3·10⁻² of the other runs leaves a drift of 1–2 %),
  and then it is about 4·10⁻⁴;
* ``elastic_energy_balance_error``: max |E_ε + E_γ + D − E_0|/E_0, the
  identity E_ε + E_γ + D = E_0 without W (within ``energy_balance_error``
  of max|W|/E_0; 1.1 % at the tests' 64² sphere);
* ``strain_dissipation_balance_error``, the model's E_ε + D = E_0 taken
  literally: max |E_ε + D − E_0|/E_0. It misses E_γ(0) and W, which are
  diffuse-interface effects: the compressed cell's displacement reaches
  beyond its ρ = ½ contour into the interface's tail, where the weak
  springs (the length sqrt(h(ρ)E/γ) over which they hold u is microns
  even where h(ρ) is 10⁻²) store 16–23 % of E_ε at the model's γ, and the
  interface moves while strained (W, 1–2 %). docs/validation.md has the
  numbers.

Dissipation and interface work are evaluated only after the removal.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import energetics
from ..fits import fit_exponential_decay, fit_kelvin_voigt
from ..forces import Plates
from ..protocols import PlateVelocity, RemovePlates, Stage
from ..runner import Run, add_scalars
from ..series import Diagnostics
from . import plate_compression as _plates
from .spec import Parameter, SetupSpec, numerics_from

NAME = "viscoelastic-compression"

#: plate-compression's parameters that do not apply here: the sphere only
#: (set-up 6 of docs/model.md), no retraction
_NOT_HERE = ("shape", "retract")

PARAMETERS = {
    "mode": Parameter("mode", "compression", choices=("compression", "relaxation"),
                      doc="compression: plates at plate_velocity; relaxation: compress "
                          "quasi-statically to max_compression, remove the plates, "
                          "follow the energies"),
    "release_duration": Parameter("release_duration", 1.0, "s", 0.0, None, low_open=True,
                                  doc="relaxation mode: time followed after the plates "
                                      "are removed"),
    "plate_velocity": Parameter("plate_velocity", 0.5, "µm/s", 0.0, None,
                                doc="speed of each plate towards the centre (0: "
                                    "quasi-static steps; the model: 0.5 to 2.5; not used "
                                    "in relaxation mode)"),
    "compression_limit": Parameter("compression_limit", 0.05, "1", 0.0, 0.5, low_open=True,
                                   doc="force_at_compression_limit is the force at the last "
                                       "time with δ/(2R_C) <= this"),
    **{name: parameter for name, parameter in _plates.PARAMETERS.items()
       if name not in _NOT_HERE},
    # the energy identity of the relaxation needs the time error resolved
    # further than the plate forces do: 3·10⁻⁵ closes it to 4·10⁻⁴, the
    # plate-compression default 10⁻³ only to 4·10⁻³
    "error_tolerance": dataclasses.replace(_plates.PARAMETERS["error_tolerance"], default=3e-5),
    # moving plates are a dynamic run: its inner solves stay at the usual 3·10⁻²
    # (the relaxation mode solves to RELAXATION_CG_TOLERANCE or below)
    "cg_tolerance": dataclasses.replace(_plates.PARAMETERS["cg_tolerance"], default=3e-2),
}

#: the stage in which the plates are taken away (relaxation mode)
RELEASE = "release"

#: inner-solve tolerance of the relaxation mode: the energy bookkeeping needs
#: the step's force balance to 10⁻³ (the default 3·10⁻² left a drift of 1–2 %
#: of E_0 in E_ε + E_γ + D − W; 10⁻³ and 10⁻⁶ both close it to 4·10⁻⁴)
RELAXATION_CG_TOLERANCE = 1e-3


def _relaxation(p) -> bool:
    return p["mode"] == "relaxation"


def _velocity(p) -> float:
    """The plates' speed, µm/s (0: quasi-static; always so in relaxation mode)."""
    return 0.0 if _relaxation(p) else p["plate_velocity"]


def _plate_parameters(p) -> dict:
    """The parameters the parts are built from: plate-compression's, of a
    sphere that is not retracted."""
    return {**p, "shape": "sphere", "retract": 0}


def _layout(parts):
    """Plate-compression's layout, after the checks of this set-up."""
    p = parts.parameters
    # the relaxation mode compresses quasi-statically and does not use
    # plate_velocity; a value set on purpose (not 0, not the default that a
    # sweep or a rebuilt run passes along) is refused rather than ignored
    default_velocity = PARAMETERS["plate_velocity"].default
    if _relaxation(p) and p["plate_velocity"] not in (0.0, default_velocity):
        raise ValueError(f"plate_velocity = {p['plate_velocity']} µm/s with mode = "
                         "'relaxation': the relaxation mode compresses quasi-statically "
                         "and does not use plate_velocity; leave it out or set it to 0")
    if p["compression_limit"] > p["max_compression"]:
        raise ValueError(f"compression_limit = {p['compression_limit']} is above "
                         f"max_compression = {p['max_compression']}: the plates stop "
                         "before it")
    return _plates.layout(parts)


def _numerics(p):
    if _relaxation(p):
        return numerics_from(p, cg_tolerance=min(p["cg_tolerance"], RELAXATION_CG_TOLERANCE))
    return numerics_from(p)


def _stages(parts) -> tuple:
    """Plates at a constant velocity, or plate-compression's quasi-static
    steps (then, in relaxation mode, the release)."""
    p = parts.parameters
    velocity = _velocity(p)
    if velocity > 0:
        lowest = p["cell_radius"] * (1.0 - p["max_compression"])
        duration = (parts.force(Plates).half_gap - lowest) / velocity
        return _plates.tension_stages(parts) + (
            Stage("compress", duration, False, (PlateVelocity(velocity),)),)
    stages = _plates.stages(parts)
    if _relaxation(p):
        stages += (Stage(RELEASE, p["release_duration"], False, (RemovePlates(),)),)
    return stages


def _t_end(parts) -> float:
    p = parts.parameters
    if _velocity(p) > 0:
        return sum(stage.duration for stage in parts.stages)
    if _relaxation(p):
        return p["step_duration"] * (len(parts.stages) - 1) + p["release_duration"]
    return p["step_duration"] * len(parts.stages)


def _diagnostics(parts) -> Diagnostics:
    table = _plates.diagnostics_of(parts)
    return table.extended(_energy_diagnostics(parts)) if _relaxation(parts.parameters) \
        else table


def _energy_diagnostics(parts) -> Diagnostics:
    """Strain energy, the step's dissipation and interface work (after the
    removal), and the outside springs' energy, every step."""
    model, geometry = parts.model, parts.geometry
    weight = geometry.volume_weight(parts.grid)
    friction = parts.cell.friction
    plates = parts.force(Plates)
    last = {}

    def densities(s):
        """W_C, W_N of the state, computed once for both diagnostics that need them."""
        if last.get("state") is not s:
            last.update(state=s, densities=model.strain_energy_densities(s.displacement))
        return last["densities"]

    def released(s):
        """True for a state made by a step taken after the plates were removed."""
        return plates.strength == 0 and s.velocity is not None and s.previous_dt > 0

    def dissipation(s):
        """ξ∫|Δu/Δt|² dV Δt of the step that made ``s`` (after the removal; else 0)."""
        if not released(s):
            return 0.0
        speed2 = s.velocity[0] ** 2 + s.velocity[1] ** 2
        return float(friction * np.sum(speed2 * weight) * s.previous_dt)

    def interface_work(s):
        """P Δt of the step that made ``s`` (after the removal; else 0)."""
        if not released(s):
            return 0.0
        return model.interface_power(s.rho, s.psi, s.displacement, s.velocity, s.phase_hats,
                                     densities(s)) * s.previous_dt

    def suppression_energy(s):
        return energetics.suppression_energy(model, s.rho, s.displacement, weight)

    energy = "nN·µm" if geometry.axisymmetric else "nN·µm/µm"
    table = Diagnostics()
    table.add("strain_energy",
              lambda s: model.strain_energy(s.rho, s.psi, s.displacement, densities(s)),
              energy, "strain energy E_ε = ½∫σ:ε dV, every step")
    table.add("step_dissipation", dissipation, energy,
              "energy dissipated by the friction in the step that ends here, ξ∫|Δu/Δt|² dV "
              "Δt (after the removal)")
    table.add("step_interface_work", interface_work, energy,
              "work of the moving interfaces on the stored energy in the step that ends "
              "here, P Δt (after the removal)")
    table.add("suppression_energy", suppression_energy, energy,
              "energy of the outside suppression springs ½∫γ(1 − h(ρ))|u|² dV")
    return table


def _title(p) -> str:
    if _relaxation(p):
        return (f"Viscoelastic relaxation ({p['geometry']}) after compression to "
                f"δ/(2R_C) = {p['max_compression']:g}, E_N/E_C = "
                f"{p['stiffness_ratio']:g}, V_N/V_C = {p['nucleus_volume_fraction']:g}")
    return (f"Viscoelastic compression ({p['geometry']}), v = {_velocity(p):g} µm/s, "
            f"E_N/E_C = {p['stiffness_ratio']:g}, "
            f"V_N/V_C = {p['nucleus_volume_fraction']:g}")


def viscoelastic_compression(**parameters) -> Run:
    """Build the viscoelastic plate-compression run (set-up 6 of docs/model.md).

    Parameters
    ----------
    **parameters
        ``plate_velocity`` (v, µm/s; 0: quasi-static), ``compression_limit``,
        and those of plate-compression except ``shape`` and ``retract``
        (``spectralcell list viscoelastic-compression``).

    Raises
    ------
    ValueError
        As plate-compression, and for a ``compression_limit`` above
        ``max_compression``.
    """
    return SPEC(**parameters)


# -- the post-processing ----------------------------------------------------------


def _postprocess(run: Run, state, history, elapsed):
    p = run.parameters
    if _relaxation(p):
        return _relaxation_postprocess(run, state, history, elapsed)
    limit = p["compression_limit"]
    if p["plate_velocity"] == 0:
        ds = _plates.postprocess(run, state, history, elapsed)
        compression, force = ds.compression.values, ds.plate_force.values
        time_of = "the last quasi-static step"
    else:
        ds = _plates.postprocess(run, state, history, elapsed, curve=False)
        height = ds.cell_height.values
        start = float(ds.initial_height)
        diameter = start if p["surface_tension"] > 0 else 2.0 * p["cell_radius"]
        compression = (start - height) / diameter
        force = ds.upper_plate_force.values
        ds = ds.assign_coords(compression=("time", compression, {
            "units": "1", "long_name": "compression δ/(2R_C), δ = H₀ − H, every step"}))
        ds["plate_force"] = ("time", force, {
            "units": "nN", "long_name": "plate force while the plates move"
                                        + ("" if run.model.geometry.axisymmetric
                                           else ", (F/L)·L")})
        _moving_readings(ds, run, start)
        time_of = "the last time"
    return _force_at_limit(ds, compression, force, limit, time_of)


def _moving_readings(ds, run, start_height):
    """The source's readings while the plates move (v > 0), every step:
    ``plate_force_seed`` F_seed = ∫|∇·Σ| ρ dV ((F/L)·L in plane strain) and
    ``plate_travel`` δ = H₀ − 2h, on the time axis beside ``compression``."""
    axisymmetric = run.model.geometry.axisymmetric
    ds["plate_force_seed"] = ("time", ds.seed_force.values, {
        "units": "nN", "long_name": f"{_plates.SEED_FORCE} while the plates move (no "
                                    "equilibrium)" + ("" if axisymmetric else ", (F/L)·L")})
    ds["plate_travel"] = ("time", _plates.plate_travel(start_height, ds.plate_position.values),
                          {"units": "µm", "long_name": _plates.TRAVEL})


def _force_at_limit(ds, compression, force, limit, time_of):
    """Add ``force_at_compression_limit`` and ``compression_at_limit``: the
    last point of the curve with δ/(2R_C) <= ``limit``."""
    below = np.nonzero(compression <= limit)[0]
    at = below[-1] if below.size else None
    scalars = {
        "force_at_compression_limit": (float(force[at]) if at is not None else np.nan, "nN",
                                       f"plate force at {time_of} with δ/(2R_C) <= "
                                       f"{limit:g}"),
        "compression_at_limit": (float(compression[at]) if at is not None else np.nan, "1",
                                 "δ/(2R_C) there"),
    }
    return add_scalars(ds, scalars)


def _energy_balances(ds, released, start, after):
    """The energies since the removal: (dissipated D, work W, scalars)."""
    energy_unit = ds.strain_energy.attrs["units"]
    time = ds.time.values
    dissipated = np.full(time.shape, np.nan)
    work = np.full(time.shape, np.nan)
    strain = ds.strain_energy.values[released]
    dissipated[released] = np.r_[0.0, np.cumsum(ds.step_dissipation.values[after])]
    work[released] = np.r_[0.0, np.cumsum(ds.step_interface_work.values[after])]
    springs = ds.suppression_energy.values[released]
    stored = strain + springs
    identity = (stored + dissipated[released] - work[released]) / stored[0] - 1.0
    elastic = (stored + dissipated[released]) / stored[0] - 1.0
    literal = (strain + dissipated[released]) / strain[0] - 1.0
    scalars = {
        "release_start": (float(time[start]), "s", "time at which the plates were removed"),
        "initial_strain_energy": (float(strain[0]), energy_unit,
                                  "E_0: strain energy at the removal"),
        "initial_suppression_energy": (float(springs[0]), energy_unit,
                                       "energy of the outside springs at the removal"),
        "energy_balance_error": (float(np.max(np.abs(identity))), "1",
                                 "max over the relaxation of |E_ε + E_γ + D − W − (E_ε + "
                                 "E_γ)(0)|/(E_ε + E_γ)(0): E_γ the outside springs' energy, "
                                 "W the interfaces' work"),
        "strain_dissipation_balance_error": (float(np.max(np.abs(literal))), "1",
                                             "max over the relaxation of |E_ε + D − "
                                             "E_0|/E_0 (without E_γ and W)"),
        "initial_elastic_energy": (float(stored[0]), energy_unit,
                                   "E_0 of the energy identity: the elastic energy E_ε + "
                                   "E_γ at the removal (the outside springs' included)"),
        "elastic_energy_balance_error": (float(np.max(np.abs(elastic))), "1",
                                         "max over the relaxation of |E_ε + E_γ + D − "
                                         "E_0|/E_0, E_0 = (E_ε + E_γ)(0): the identity "
                                         "without the interfaces' work W"),
    }
    return dissipated, work, scalars


def _relaxation_fits(ds, since, strain, dissipated) -> dict:
    """E_ε = E_0 exp(−2t/τ_R) and D = E_0 [1 − exp(−2t/τ_R)]: their scalars."""
    energy_unit = ds.strain_energy.attrs["units"]
    try:
        decay = fit_exponential_decay(since, strain, rate_factor=2.0)
        # D = E_0 [1 − exp(−2t/τ_R)] is a Kelvin–Voigt law with time constant τ_R/2
        growth = fit_kelvin_voigt(since, dissipated)
    except (ValueError, RuntimeError) as error:
        ds.attrs["relaxation_fit"] = f"failed: {error}"
        return {}
    tau_strain = decay["relaxation_time"]
    tau_dissipated = 2.0 * growth["relaxation_time"]
    tau = 0.5 * (tau_strain + tau_dissipated)
    ds.attrs["relaxation_fit"] = ("E_ε = E_0 exp(−2t/τ_R) and D = E_0 [1 − exp(−2t/τ_R)], "
                                  "t since the removal")
    scalars = {
        "relaxation_time": (tau, "s", "τ_R: mean of the strain-energy and dissipated-energy "
                                      "fits"),
        "relaxation_time_strain": (tau_strain, "s", "τ_R of the fit to E_ε"),
        "relaxation_time_dissipated": (tau_dissipated, "s", "τ_R of the fit to D"),
        "fitted_initial_energy": (decay["amplitude"], energy_unit, "E_0 of the fit to E_ε"),
        "fitted_dissipated_plateau": (growth["plateau"], energy_unit,
                                      "plateau of the fit to D (the energy stored at the "
                                      "removal, E_ε + E_γ)"),
        "strain_energy_fit_r_squared": (decay["r_squared"], "1", "R² of the fit to E_ε"),
        "dissipated_energy_fit_r_squared": (growth["r_squared"], "1", "R² of the fit to D"),
    }
    if "effective_modulus" in ds:
        modulus = float(ds.effective_modulus)
        scalars["effective_viscosity"] = (modulus * tau, "kPa·s", "η_eff = E_eff·τ_R")
    return scalars


def _relaxation_postprocess(run: Run, state, history, elapsed):
    """The plate-compression dataset with the energies after the removal and
    their fits (see the module docstring)."""
    p = run.parameters
    ds = _plates.postprocess(run, state, history, elapsed)
    energy_unit = ds.strain_energy.attrs["units"]
    release = [s.name for s in run.stage_list()].index(RELEASE)
    after = np.nonzero(ds.stage.values == release)[0]
    time = ds.time.values
    dissipated = np.full(time.shape, np.nan)
    work = np.full(time.shape, np.nan)
    scalars = {}
    if after.size:
        start = after[0] - 1   # the last compressed equilibrium: the removal
        released = np.r_[start, after]
        dissipated, work, scalars = _energy_balances(ds, released, start, after)
        scalars.update(_relaxation_fits(ds, time[released] - time[start],
                                        ds.strain_energy.values[released],
                                        dissipated[released]))
    ds["dissipated_energy"] = ("time", dissipated, {
        "units": energy_unit, "long_name": "energy dissipated since the removal of the "
                                           "plates, ∫∫ξ|∂t u|² dV dt (NaN before)"})
    if "plate_force" in ds:   # the quasi-static curve: its force at the limit (v = 0)
        ds = _force_at_limit(ds, ds.compression.values, ds.plate_force.values,
                             p["compression_limit"], "the last quasi-static step")
    ds["interface_work"] = ("time", work, {
        "units": energy_unit, "long_name": "work of the moving interfaces on the stored "
                                           "energy since the removal, ∫P dt (NaN before)"})
    return add_scalars(ds, scalars)


# -- the figure ----------------------------------------------------------------------


def energy_relaxation(dataset, ax=None):
    """The strain energy E_ε, the outside springs' energy E_γ, the
    dissipated energy D and the interfaces' work W after the removal of the
    plates, normalised by the energy stored at the removal, with the fits
    E_0 exp(−2t/τ_R) and E_0 [1 − exp(−2t/τ_R)] (relaxation mode)."""
    from .. import plot
    from ..fits import exponential_decay, kelvin_voigt

    plt = plot.pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    released = np.isfinite(dataset["dissipated_energy"].values)
    since = dataset["time"].values[released] - float(dataset["release_start"])
    strain = dataset["strain_energy"].values[released]
    springs = dataset["suppression_energy"].values[released]
    dissipated = dataset["dissipated_energy"].values[released]
    stored = strain[0] + springs[0]
    ax.plot(since, strain / stored, label="strain energy E_ε")
    ax.plot(since, springs / stored, label="outside springs E_γ")
    work = dataset["interface_work"].values[released]
    ax.plot(since, dissipated / stored, label="dissipated D")
    ax.plot(since, work / stored, label="interfaces' work W")
    ax.plot(since, (strain + springs + dissipated - work) / stored, color="k", lw=0.8,
            label="E_ε + E_γ + D − W")
    if "relaxation_time_strain" in dataset:
        tau_e = float(dataset["relaxation_time_strain"])
        tau_d = float(dataset["relaxation_time_dissipated"])
        initial = float(dataset["fitted_initial_energy"])
        ax.plot(since, exponential_decay(since, initial, tau_e, 2.0) / stored, "--",
                color="tab:blue",
                label=f"E_0 exp(−2t/τ_R), τ_R = {tau_e:.3g} s")
        ax.plot(since, kelvin_voigt(since, float(dataset["fitted_dissipated_plateau"]), tau_d / 2)
                / stored, "--", color="tab:green",
                label=f"E_0 [1 − exp(−2t/τ_R)], τ_R = {tau_d:.3g} s")
    ax.set_xlabel("time since the removal of the plates [s]")
    ax.set_ylabel("energy / (E_ε + E_γ) at the removal")
    title = f"energy balance error {float(dataset['energy_balance_error']):.2%}"
    if "effective_viscosity" in dataset:
        title += (f"; E_eff = {float(dataset['effective_modulus']):.3g} kPa, η_eff = "
                  f"{float(dataset['effective_viscosity']):.3g} kPa·s")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return ax


def _relaxation_figure(dataset):
    """The quasi-static curve before the removal and the energies after it."""
    from .. import plot

    plt = plot.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    _plates.force_compression(dataset, ax=axes[0])
    energy_relaxation(dataset, ax=axes[1])
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


def figure(dataset):
    """The standard figure of a viscoelastic-compression result. Plates at a
    velocity: the plate force against the compression while they move, with
    the force at the compression limit marked, and tr Σ at the end with the
    plates' faces (at v = 0: the plate-compression figure); relaxation mode:
    the quasi-static curve and the energies after the removal
    (:func:`energy_relaxation`).

    The force curve at a plate velocity is drawn at every step, and its small
    steps are the time stepping's: each comes at a step that the error
    control rejected several times (dt cut ~10-fold), at no particular place
    of the plates between grid lines (at grid = 64, the golden case, they
    come every ~0.013 s, while a plate crosses a grid spacing every Δx/v =
    0.15 s).

    Parameters
    ----------
    dataset : xarray.Dataset
        The set-up's result (or its netCDF file read back).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .. import plot

    p = plot.setup_parameters(dataset)["setup"]
    if p.get("mode") == "relaxation":
        return _relaxation_figure(dataset)
    if not p.get("plate_velocity") or dataset["compression"].dims != ("time",):
        return _plates.figure(dataset)
    plt = plot.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    ax = axes[0]
    ax.plot(dataset["compression"].values, dataset["plate_force"].values,
            label=f"v = {p['plate_velocity']:g} µm/s")
    limit = p.get("compression_limit", 0.05)
    ax.axvline(limit, color="0.6", lw=0.8)
    ax.plot([float(dataset["compression_at_limit"])],
            [float(dataset["force_at_compression_limit"])], "o", color="k",
            label=f"last δ/(2R_C) ≤ {limit:g}")
    ax.set_xlabel("compression δ/(2R_C), δ = H₀ − H")
    ax.set_ylabel(f"plate force [{dataset['plate_force'].attrs.get('units', 'nN')}]")
    ax.legend()
    _plates.plates_map(dataset, axes[1], p)
    fig.suptitle(dataset.attrs.get("title", ""))
    return fig


def variable_axes(dataset, name, ax):
    """Draw the variable ``name`` of a result on ``ax`` the set-up's own way:
    as the plate-compression set-up draws it
    (:func:`spectralcell.setups.plate_compression.variable_axes`)."""
    return _plates.variable_axes(dataset, name, ax)


SPEC = SetupSpec(
    name=NAME,
    summary="set-up 6 of the model: the sphere of 4 between plates at a constant velocity, "
            "force against compression in time; mode=relaxation: remove the plates, "
            "energies, τ_R, η_eff",
    parameters=PARAMETERS, part_parameters=_plate_parameters, layout=_layout,
    cell=_plates.cell, numerics=_numerics, forces=_plates.forces,
    initial_fields=_plates.initial_fields, stages=_stages, t_end=_t_end,
    until_equilibrium=lambda p: _velocity(p) == 0, diagnostics=_diagnostics,
    postprocess=_postprocess, title=_title, stage_long_name=_plates.STAGE_LONG_NAME,
    figure=figure)


__all__ = ["NAME", "PARAMETERS", "RELEASE", "SPEC", "viscoelastic_compression", "figure",
           "energy_relaxation", "variable_axes"]
