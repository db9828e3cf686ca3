"""Set-up 6 of MODEL.md, compression mode: the sphere of set-up 4 between
plates that move together at a constant velocity.

The cell, the plates and the numerics are those of ``plate-compression``
(:mod:`spectralcell.setups.plate_compression`, built by it). With
``plate_velocity`` v > 0 each plate moves towards the centre at v (µm/s)
from the start (a :class:`~spectralcell.protocols.PlateVelocity` stage)
until the cell is compressed by ``max_compression`` of 2R_C; the cell
cannot relax while it is pressed, so the force at a given compression grows
with v (the friction ξ makes the solid a Kelvin–Voigt body). With v = 0 the
plates close quasi-statically, one grid spacing at a time to equilibrium,
and the run is the plate-compression run (the same curve).

Outputs, besides those of every run: ``plate_force(time)`` with the
coordinate ``compression(time)`` = δ/(2R_C), δ = H₀ − H(t) (v > 0; for
v = 0, ``plate_force(compression)`` and the Hertz or cylinder fit of
plate-compression), and ``force_at_compression_limit``: the plate force at
the last time (v = 0: the last equilibrium) with δ/(2R_C) ≤
``compression_limit`` (MODEL.md: 0.05), with that compression in
``compression_at_limit``.

The relaxation mode of set-up 6 (compress quasi-statically, remove the
plates, strain and dissipated energy) is not part of this set-up yet.
"""

from __future__ import annotations

import numpy as np

from ..protocols import PlateVelocity, Stage, plates_of
from . import plate_compression as _plates
from .base import Parameter, Run, resolve_parameters

NAME = "viscoelastic-compression"

#: plate-compression's parameters that do not apply here: the sphere only
#: (MODEL.md set-up 6), no retraction
_NOT_HERE = ("shape", "retract")

PARAMETERS = {
    "plate_velocity": Parameter("plate_velocity", 0.5, "µm/s", 0.0, None,
                                doc="speed of each plate towards the centre (0: "
                                    "quasi-static steps; MODEL.md: 0.5 to 2.5)"),
    "compression_limit": Parameter("compression_limit", 0.05, "1", 0.0, 0.5, low_open=True,
                                   doc="force_at_compression_limit is the force at the last "
                                       "time with δ/(2R_C) <= this"),
    **{name: parameter for name, parameter in _plates.PARAMETERS.items()
       if name not in _NOT_HERE},
}


def viscoelastic_compression(**parameters) -> Run:
    """Build the viscoelastic plate-compression run (MODEL.md set-up 6).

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
    p = resolve_parameters(NAME, PARAMETERS, parameters)
    if p["compression_limit"] > p["max_compression"]:
        raise ValueError(f"compression_limit = {p['compression_limit']} is above "
                         f"max_compression = {p['max_compression']}: the plates stop "
                         "before it")
    run = _plates.plate_compression(**{k: v for k, v in p.items()
                                       if k in _plates.PARAMETERS})
    run.setup, run.parameters = NAME, p
    velocity = p["plate_velocity"]
    plates = plates_of(run.model)
    if velocity > 0:
        lowest = p["cell_radius"] * (1.0 - p["max_compression"])
        duration = (plates.half_gap - lowest) / velocity
        stages = (Stage("compress", duration, False, (PlateVelocity(velocity),)),)
        if p["surface_tension"] > 0:  # relax under the tension first, as plate-compression
            stages = (run.stages[0],) + stages
        run.stages = stages
        run.t_end = sum(stage.duration for stage in stages)
        run.until_equilibrium = False
    run.postprocess = _postprocess
    run.title = (f"Viscoelastic compression ({p['geometry']}), v = {velocity:g} µm/s, "
                 f"E_N/E_C = {p['stiffness_ratio']:g}, "
                 f"V_N/V_C = {p['nucleus_volume_fraction']:g}")
    return run


def _postprocess(run: Run, state, history, elapsed):
    p = run.parameters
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
        time_of = "the last time"
    below = np.nonzero(compression <= limit)[0]
    at = below[-1] if below.size else None
    scalars = {
        "force_at_compression_limit": (float(force[at]) if at is not None else np.nan, "nN",
                                       f"plate force at {time_of} with δ/(2R_C) <= "
                                       f"{limit:g}"),
        "compression_at_limit": (float(compression[at]) if at is not None else np.nan, "1",
                                 "δ/(2R_C) there"),
    }
    for name, (value, unit, long_name) in scalars.items():
        ds[name] = ((), value, {"units": unit, "long_name": long_name})
    return ds


__all__ = ["NAME", "PARAMETERS", "viscoelastic_compression"]
