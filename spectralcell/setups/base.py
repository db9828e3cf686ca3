"""What set-up modules build on: the parameter machinery
(:mod:`spectralcell.setups.spec`), the run (:mod:`spectralcell.runner`) and
:func:`resume`, which rebuilds a streamed run from its checkpoint.

The names here are those set-up modules imported before the specs existed
(``Parameter``, ``Run``, ``cell_from``, ``numerics_from``,
``complete_dataset``, ...); they are the same objects as in
:mod:`~spectralcell.setups.spec` and :mod:`~spectralcell.runner`.
"""

from __future__ import annotations

from ..params import check_number
from ..runner import Run, RunFailed, complete_dataset, write_final
from .spec import (MAX_ACTIVE_STRESS_RATIO, Parameter, Parts, SetupSpec, check_active_stress,
                   check_interface_width, cell_from, field_parameter, material_parameters,
                   numerics_from, numerics_parameters, resolve_parameters)


def resume(out, *, t_end=None, progress=None, snapshots=None, checkpoints=None, flush=None):
    """Continue the run streamed to ``out`` from its checkpoint ``out.checkpoint``.

    The run is rebuilt from the parameters in the checkpoint. ``t_end``
    (s) extends (or shortens) the run; by default the original one.
    ``snapshots``, ``checkpoints``, ``flush`` (:class:`~spectralcell.streaming.Schedule`)
    replace the run's schedules from the checkpoint on. Returns the result
    dataset, which is also written to ``out``.
    """
    from . import get
    from ..streaming import checkpoint_path, read_checkpoint

    checkpoint = read_checkpoint(checkpoint_path(out))
    settings = checkpoint[2]
    run = get(settings["setup"])(**settings["parameters"])
    if t_end is not None:
        run.t_end = check_number("t_end", t_end, "s", 0.0, None, low_open=True)
    else:
        run.t_end = settings["t_end"]
    return run.resume(out, progress=progress, snapshots=snapshots, checkpoints=checkpoints,
                      flush=flush, checkpoint=checkpoint)


__all__ = ["Parameter", "Parts", "SetupSpec", "Run", "RunFailed", "resume", "cell_from",
           "numerics_from", "numerics_parameters", "material_parameters", "field_parameter",
           "resolve_parameters", "check_interface_width", "check_active_stress",
           "MAX_ACTIVE_STRESS_RATIO", "complete_dataset", "write_final"]
