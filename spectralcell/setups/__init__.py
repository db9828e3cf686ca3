"""Reference set-ups of docs/model.md: a registry of functions returning a ready Run.

Each set-up module declares a :class:`~spectralcell.setups.spec.SetupSpec`
(``SPEC``: its parameters, parts, stages, diagnostics, post-processing,
title and figure); ``spectralcell.setups.<name>(**parameters)`` calls it.

>>> import spectralcell as sc
>>> run = sc.setups.adhered_disk(stiffness_ratio=10, grid=256)   # doctest: +SKIP
>>> ds = run.execute()                                            # doctest: +SKIP
"""

from __future__ import annotations

from . import adhered_disk as _adhered_disk
from . import adhesion_failure as _adhesion_failure
from . import adhesion_pattern as _adhesion_pattern
from . import micropipette as _micropipette
from . import plate_compression as _plate_compression
from . import viscoelastic_compression as _viscoelastic_compression
from .base import Parameter, Run, RunFailed, resume
from .spec import SetupSpec

adhered_disk = _adhered_disk.adhered_disk
adhesion_failure = _adhesion_failure.adhesion_failure
adhesion_pattern = _adhesion_pattern.adhesion_pattern
micropipette = _micropipette.micropipette
plate_compression = _plate_compression.plate_compression
viscoelastic_compression = _viscoelastic_compression.viscoelastic_compression

#: name -> the set-up's spec
SPECS = {module.SPEC.name: module.SPEC for module in (
    _adhered_disk, _adhesion_pattern, _adhesion_failure, _plate_compression,
    _viscoelastic_compression, _micropipette)}

#: name -> (function, parameters, summary): what the command line and sweeps read
REGISTRY = {
    name: (function, SPECS[name].parameters, SPECS[name].summary)
    for name, function in ((_adhered_disk.NAME, adhered_disk),
                           (_adhesion_pattern.NAME, adhesion_pattern),
                           (_adhesion_failure.NAME, adhesion_failure),
                           (_plate_compression.NAME, plate_compression),
                           (_viscoelastic_compression.NAME, viscoelastic_compression),
                           (_micropipette.NAME, micropipette))}


def names() -> list[str]:
    """Registered set-up names."""
    return sorted(REGISTRY)


def get(name: str):
    """The set-up function registered under ``name``."""
    try:
        return REGISTRY[name][0]
    except KeyError:
        raise ValueError(f"unknown set-up {name!r}; valid: {names()}") from None


def parameters(name: str) -> dict[str, Parameter]:
    """Declared parameters of a set-up."""
    get(name)
    return REGISTRY[name][1]


def spec(name: str) -> SetupSpec:
    """The :class:`~spectralcell.setups.spec.SetupSpec` of a set-up of the package."""
    get(name)
    try:
        return SPECS[name]
    except KeyError:
        raise ValueError(f"set-up {name!r} was registered without a spec") from None


def from_dataset(dataset) -> Run:
    """Rebuild the Run that produced a result dataset (from its ``parameters``).
    ValueError if the dataset is not a spectralcell result (no ``setup`` or
    ``parameters`` attribute)."""
    from ..io import parameters_of

    missing = [name for name in ("setup", "parameters") if name not in dataset.attrs]
    if missing:
        raise ValueError(f"the dataset has no {' or '.join(repr(m) for m in missing)} "
                         "attribute: not a spectralcell result")
    recorded = parameters_of(dataset)
    if not isinstance(recorded, dict) or "setup" not in recorded:
        raise ValueError("the dataset's 'parameters' attribute has no set-up parameters: "
                         "not a spectralcell result")
    return get(dataset.attrs["setup"])(**recorded["setup"])


__all__ = ["Run", "RunFailed", "Parameter", "SetupSpec", "adhered_disk", "adhesion_failure",
           "adhesion_pattern", "plate_compression", "viscoelastic_compression", "micropipette",
           "names", "get", "parameters", "spec", "from_dataset", "resume", "REGISTRY", "SPECS"]
