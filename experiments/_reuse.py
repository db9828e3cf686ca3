"""What the experiment scripts share: running a case or reusing its stored
result (``--reuse``), the common arguments, and a sweep point's dataset."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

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


def add_common_arguments(parser, out: str):
    """``--out`` (default ``out``), ``--progress`` and ``--set NAME=VALUE ...``."""
    parser.add_argument("--out", type=Path, default=Path(out))
    parser.add_argument("--progress", action="store_true")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                        help="further set-up parameters (numbers or names), e.g. for a small smoke "
                             "run")


def _value(text: str):
    """A ``--set`` value: a number where it reads as one, else the text
    (``phase_advection=exact``)."""
    try:
        return float(text)
    except ValueError:
        return text


def finish_arguments(args):
    """Parse ``--set`` into numbers, start the log, make ``--out``."""
    args.set = {k: _value(v) for k, v in (item.split("=", 1) for item in args.set)}
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s",
                        datefmt="%H:%M:%S")
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def sweep_point(sweep_ds, **where):
    """The full dataset of one point of a combined sweep dataset (its point
    file, whose name in ``point_file`` is relative to the sweep's directory,
    kept by the scripts in the ``sweep_directory`` attribute)."""
    path = Path(sweep_ds.attrs["sweep_directory"]) / str(sweep_ds.point_file.sel(**where).values)
    with xr.open_dataset(path) as ds:
        return ds.load()
