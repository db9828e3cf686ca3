"""The ``spectralcell`` command.

    spectralcell list [SETUP]
    spectralcell run SETUP [--grid N] [--set NAME=VALUE ...] [--out PATH]
                           [--png PATH | --no-png] [--overwrite] [--no-progress]
                           [--checkpoint-every SECONDS | --checkpoint-every-steps N]
                           [--snapshot-every-steps N | --snapshot-every-time SECONDS]
    spectralcell resume PATH [--t-end SECONDS] [--png PATH | --no-png] [--no-progress]
                             [the schedule options of run]

``run`` streams its time series and snapshots to PATH while it goes and
writes a checkpoint PATH.checkpoint on a schedule; ``resume`` continues a
run that was stopped or killed (or extends a finished one with --t-end).

Errors in the input (unknown set-ups or parameters, bad values) are printed
without a traceback and exit with status 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from . import __version__, setups


class UsageError(Exception):
    """A user error: printed plainly, exit status 2."""


def _parse_settings(setup: str, items: list[str]) -> dict:
    declared = setups.parameters(setup)
    values = {}
    for item in items:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: expected NAME=VALUE")
        name, text = (s.strip() for s in item.split("=", 1))
        if name not in declared:
            raise UsageError(f"unknown parameter {name!r} for set-up {setup!r}; valid: "
                             f"{', '.join(sorted(declared))}")
        try:
            values[name] = declared[name].parse(text)
        except (ValueError, TypeError) as error:
            raise UsageError(str(error)) from None
    return values


def _command_list(args) -> int:
    names = [args.setup] if args.setup else setups.names()
    for name in names:
        if name not in setups.REGISTRY:
            raise UsageError(f"unknown set-up {name!r}; valid: {', '.join(setups.names())}")
        _, declared, summary = setups.REGISTRY[name]
        print(f"{name}: {summary}")
        if args.setup:
            for parameter in declared.values():
                print(f"    {parameter.describe()}")
    if not args.setup:
        print("\n`spectralcell list SETUP` shows a set-up's parameters.")
    return 0


def _command_run(args) -> int:
    if args.setup not in setups.REGISTRY:
        raise UsageError(f"unknown set-up {args.setup!r}; valid: {', '.join(setups.names())}")
    values = _parse_settings(args.setup, args.set or [])
    if args.grid is not None:
        try:
            values["grid"] = setups.parameters(args.setup)["grid"].validate(args.grid)
        except (ValueError, TypeError) as error:
            raise UsageError(str(error)) from None
    out = Path(args.out or f"{args.setup}.nc")
    png = None if args.no_png else Path(args.png or out.with_suffix(".png"))
    for path in (out, png):
        if path is not None and path.exists() and not args.overwrite:
            raise UsageError(f"{path} exists; pass --overwrite to replace it")
    try:
        run = setups.get(args.setup)(**values)
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None
    print(f"running {run!r}", file=sys.stderr)
    checkpoints, snapshots = _schedules(args)
    return _execute(lambda progress: run.execute(progress=progress, out=out,
                                                 overwrite=args.overwrite, snapshots=snapshots,
                                                 checkpoints=checkpoints),
                    out, png, args)


def _schedules(args):
    """(checkpoints, snapshots) schedules of the command line (None: not given)."""
    from .streaming import Schedule

    try:
        checkpoints = None
        if args.checkpoint_every_steps is not None:
            checkpoints = Schedule(steps=args.checkpoint_every_steps)
        elif args.checkpoint_every is not None:
            checkpoints = Schedule(wall=args.checkpoint_every)
        snapshots = None
        if args.snapshot_every_steps is not None or args.snapshot_every_time is not None:
            snapshots = Schedule(steps=args.snapshot_every_steps, time=args.snapshot_every_time)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return checkpoints, snapshots


def _execute(call, out, png, args) -> int:
    """Run ``call(progress)``, report, draw the figure."""
    from .setups.base import RunFailed
    from .streaming import OutputError

    progress = False if args.no_progress else None
    try:
        dataset = call(progress)
    except RunFailed as failure:
        print(f"spectralcell: error: {failure}\nthe last good state is saved in {out}",
              file=sys.stderr)
        return 1
    except OutputError as failure:
        print(f"spectralcell: error: {failure}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\nspectralcell: interrupted; continue with `spectralcell resume {out}`",
              file=sys.stderr)
        return 130
    print(f"wrote {out}")
    if png is not None:
        from .plot import save_figure

        save_figure(dataset, png)
        print(f"wrote {png}")
    for name in ("edge_displacement_error", "equilibrium_cell_radius",
                 "invagination_depth_top", "invagination_depth_left",
                 "invagination_depth_right", "relaxation_time", "plateau",
                 "effective_modulus", "fit_r_squared",
                 "steps", "wall_time"):
        if name in dataset:
            var = dataset[name]
            unit = var.attrs.get("units", "")
            print(f"  {name} = {float(var):.6g} {'' if unit == '1' else unit}".rstrip())
    return 0


def _command_resume(args) -> int:
    out = Path(args.path)
    from .streaming import checkpoint_path

    if not checkpoint_path(out).exists():
        raise UsageError(f"no checkpoint {checkpoint_path(out)}: nothing to resume")
    png = None if args.no_png else Path(args.png or out.with_suffix(".png"))
    if args.t_end is not None and not args.t_end > 0:
        raise UsageError(f"--t-end = {args.t_end} s must be > 0")
    print(f"resuming {out}", file=sys.stderr)
    checkpoints, snapshots = _schedules(args)

    from .streaming import OutputError

    def resume(progress):
        try:
            return setups.resume(out, t_end=args.t_end, progress=progress,
                                 snapshots=snapshots, checkpoints=checkpoints)
        except OutputError:  # a write failed during the run: reported by _execute
            raise
        except (ValueError, OSError) as error:  # a damaged, foreign or unreadable file
            raise UsageError(str(error)) from None

    return _execute(resume, out, png, args)


def _schedule_options(parser, default_note=""):
    parser.add_argument("--checkpoint-every", type=float, metavar="SECONDS",
                        help="write OUT.checkpoint every SECONDS of wall time"
                             + (default_note or " (default 60)"))
    parser.add_argument("--checkpoint-every-steps", type=int, metavar="N",
                        help="write OUT.checkpoint every N steps instead")
    parser.add_argument("--snapshot-every-steps", type=int, metavar="N",
                        help="save the fields every N steps (always: first and last state)"
                             + default_note)
    parser.add_argument("--snapshot-every-time", type=float, metavar="SECONDS",
                        help="save the fields every SECONDS of simulated time" + default_note)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spectralcell",
        description="Elastic two-phase-field mechanics of cells with a nucleus "
                    "(pseudo-spectral, semi-implicit).")
    parser.add_argument("--version", action="version", version=f"spectralcell {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    listing = commands.add_parser("list", help="list set-ups, or one set-up's parameters",
                                  description="List the reference set-ups, or the parameters "
                                              "(defaults, units, ranges) of one.")
    listing.add_argument("setup", nargs="?", help="a set-up name")
    listing.set_defaults(handler=_command_list)
    run = commands.add_parser("run", help="run a set-up, write netCDF and PNG",
                              description="Run a reference set-up and write its dataset "
                                          "(netCDF) and figure (PNG).")
    run.add_argument("setup", help=f"set-up name ({', '.join(setups.names())})")
    run.add_argument("--grid", type=int, help="grid points per side")
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="set a parameter (repeatable); see `spectralcell list SETUP`")
    run.add_argument("--out", help="netCDF path (default: SETUP.nc)")
    run.add_argument("--png", help="figure path (default: OUT with .png)")
    run.add_argument("--no-png", action="store_true", help="do not draw the figure")
    run.add_argument("--overwrite", action="store_true", help="replace existing files")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    _schedule_options(run)
    run.set_defaults(handler=_command_run)
    resume = commands.add_parser("resume", help="continue a stopped or killed run",
                                 description="Continue a run from PATH.checkpoint; the result "
                                             "file PATH is cut back to the checkpoint and "
                                             "completed, and its figure (PATH with .png) "
                                             "redrawn: both belong to the run being "
                                             "continued.")
    resume.add_argument("path", help="the run's netCDF result file")
    resume.add_argument("--t-end", type=float, help="new end time, s (extends the run)")
    resume.add_argument("--png", help="figure path (default: PATH with .png)")
    resume.add_argument("--no-png", action="store_true", help="do not draw the figure")
    resume.add_argument("--no-progress", action="store_true", help="no progress bar")
    _schedule_options(resume, " from now on (default: the run's)")
    resume.set_defaults(handler=_command_resume)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.handler(args)
    except BrokenPipeError:  # `spectralcell list | head`: the reader has gone, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except UsageError as error:
        print(f"spectralcell: error: {error}", file=sys.stderr)
        return 2
    except FileExistsError as error:
        print(f"spectralcell: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
