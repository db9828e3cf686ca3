"""What the experiment scripts share: running a case, or reusing its stored
result (``--reuse``)."""

from __future__ import annotations

import json
import logging
import time

import xarray as xr

logger = logging.getLogger("experiments")


def stored_result(path, setup, parameters: dict, name: str):
    """The dataset stored at ``path`` if it is a finished run of ``setup``
    (a set-up function) with ``parameters`` (defaults resolved by building
    the run), else None. A run killed while streaming to ``path`` has
    ``status = "running"`` and is not reused."""
    if not path.exists():
        return None
    with xr.open_dataset(path) as stored:
        finished = str(stored.attrs.get("status", "")).startswith(("completed", "stopped"))
        same = json.loads(stored.attrs["parameters"])["setup"] == setup(**parameters).parameters
        if finished and same:
            logger.info("%s: reusing %s", name, path)
            return stored.load()
    logger.info("%s: %s is unfinished or has other parameters, running again", name, path)
    return None


def run_or_reuse(path, setup, parameters: dict, name: str, args):
    """``(dataset, wall seconds)`` of the case: with ``args.reuse`` the
    finished result stored at ``path`` (wall None), else a new run of
    ``setup(**parameters)`` streamed to ``path`` (replacing it)."""
    if args.reuse:
        stored = stored_result(path, setup, parameters, name)
        if stored is not None:
            return stored, None
    start = time.perf_counter()
    ds = setup(**parameters).execute(progress=args.progress, out=path, overwrite=True)
    return ds, time.perf_counter() - start
