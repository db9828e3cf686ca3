"""The ``spectralcell`` command.

    spectralcell list [SETUP]
    spectralcell run SETUP [--grid N] [--set NAME=VALUE ...] [--out PATH]
                           [--png PATH | --no-png] [--overwrite] [--no-progress]
                           [--checkpoint-every SECONDS | --checkpoint-every-steps N]
                           [--snapshot-every-steps N | --snapshot-every-time SECONDS]
    spectralcell resume PATH [--t-end SECONDS] [--png PATH | --no-png] [--no-progress]
                             [the schedule options of run]
    spectralcell plot PATH [--var NAME] [--time SECONDS] [--out PNG] [--overwrite]
    spectralcell info PATH
    spectralcell sweep SETUP --param NAME=V1,V2,... [--param ...] [--set NAME=VALUE ...]
                             [--grid N] [--workers N | --scheduler ADDRESS] [--out DIR]

``run`` streams its time series and snapshots to PATH while it goes and
writes a checkpoint PATH.checkpoint on a schedule; ``resume`` continues a
run that was stopped or killed (or extends a finished one with --t-end).
``plot`` draws a result file's standard figure or one of its variables,
``info`` describes it; both read files that a run is still streaming to.

Errors in the input (unknown set-ups or parameters, bad values, output
paths that cannot be written) are printed without a traceback and exit
with status 2, before the first step (:mod:`spectralcell.paths`).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from . import __version__, setups
from .paths import OutputPathError, check_output_dir, check_output_file
from .results import ResultFileError, describe, open_result


class UsageError(Exception):
    """A user error: printed plainly, exit status 2."""


def _named_option(option: str, item: str, setup: str, declared: dict, form: str):
    """``(name, text)`` of ``--OPTION NAME=TEXT``; a name the set-up does not
    declare is refused with the valid ones."""
    if "=" not in item:
        raise UsageError(f"{option} {item!r}: expected {form}")
    name, text = (s.strip() for s in item.split("=", 1))
    if name not in declared:
        raise UsageError(f"unknown parameter {name!r} for set-up {setup!r}; valid: "
                         f"{', '.join(sorted(declared))}")
    return name, text


def _parse_value(parameter, text: str):
    """A command-line value; a bad one is refused with the allowed range."""
    try:
        return parameter.parse(text)
    except (ValueError, TypeError) as error:
        message = str(error)
        if "allowed" not in message and "one of" not in message:
            message += f" (allowed: {_allowed(parameter)})"
        raise UsageError(message) from None


def _parse_settings(setup: str, items: list[str]) -> dict:
    declared = setups.parameters(setup)
    values = {}
    for item in items:
        name, text = _named_option("--set", item, setup, declared, "NAME=VALUE")
        value = _parse_value(declared[name], text)
        if name in values and values[name] != value:
            raise UsageError(f"--set {name} given twice ({values[name]} and {value}); "
                             "give it once")
        values[name] = value
    return values


def _grid_option(args, values: dict):
    """``--grid N`` into the set-up's ``values``; refused when ``--set grid=``
    gives another grid (neither silently wins)."""
    if args.grid is None:
        return
    if "grid" in values and values["grid"] != args.grid:
        raise UsageError(f"--grid {args.grid} and --set grid={values['grid']} disagree; "
                         "give the grid once")
    try:
        values["grid"] = setups.parameters(args.setup)["grid"].validate(args.grid)
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None


def _allowed(parameter) -> str:
    """What a parameter accepts, in words: its choices, or its range and unit."""
    if parameter.choices is not None:
        return f"one of {', '.join(map(str, parameter.choices))}"
    name, low, high = parameter.name, parameter.low, parameter.high
    if low is not None and high is not None:
        text = (f"{low:g} {'<' if parameter.low_open else '<='} {name} "
                f"{'<' if parameter.high_open else '<='} {high:g}")
    elif low is not None:
        text = f"{name} {'>' if parameter.low_open else '>='} {low:g}"
    elif high is not None:
        text = f"{name} {'<' if parameter.high_open else '<='} {high:g}"
    else:
        text = "any number"
    unit = "" if parameter.unit in ("", "1") else f" {parameter.unit}"
    return text + unit + (", an integer" if parameter.integer else "")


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
    _grid_option(args, values)
    if args.quick:
        values = setups.SPECS[args.setup].quick_parameters(values)
    out = Path(args.out or f"{args.setup}.nc")
    png = None if args.no_png else Path(args.png or out.with_suffix(".png"))
    _check_outputs(out, png, args.overwrite)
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


def _check_outputs(out, png, overwrite, result_option="--out"):
    """Refuse, before anything runs, a result or figure path that cannot be
    written (:mod:`spectralcell.paths`), and a figure that would replace
    the result."""
    check_output_file(out, result_option, overwrite)
    if png is not None:
        if png.resolve() == out.resolve():
            raise UsageError(f"--png {png} is the result file itself")
        check_output_file(png, "--png", overwrite)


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
                 "effective_modulus", "fit_r_squared", "force_at_compression_limit",
                 "effective_viscosity", "energy_balance_error",
                 "aspiration_length_increase", "calibrated_wall_factor",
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
    if args.t_end is None:
        from .setups.base import finished_message

        finished = finished_message(out)
        if finished is not None:  # nothing written, the figure not redrawn
            print(f"spectralcell: {finished}", file=sys.stderr)
            return 0
    png = None if args.no_png else Path(args.png or out.with_suffix(".png"))
    if args.t_end is not None and not args.t_end > 0:
        raise UsageError(f"--t-end = {args.t_end} s must be > 0")
    _check_outputs(out, png, True, "resume")  # both are rewritten: they belong to the run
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


def _parse_sweep(setup: str, items: list[str]) -> dict:
    """``--param NAME=V1,V2,...`` options: {name: [values]}."""
    declared = setups.parameters(setup)
    swept = {}
    for item in items:
        name, text = _named_option("--param", item, setup, declared, "NAME=V1,V2,...")
        if name in swept:
            raise UsageError(f"--param {name} given twice; list all its values in one")
        texts = [t.strip() for t in text.split(",") if t.strip()]
        if not texts:
            raise UsageError(f"--param {name}: no values given (NAME=V1,V2,...)")
        swept[name] = [_parse_value(declared[name], t) for t in texts]
    return swept


def _command_sweep(args) -> int:
    from . import sweeps as sweeping

    if args.setup not in setups.REGISTRY:
        raise UsageError(f"unknown set-up {args.setup!r}; valid: {', '.join(setups.names())}")
    swept = _parse_sweep(args.setup, args.param)
    fixed = _parse_settings(args.setup, args.set or [])
    if args.grid is not None and "grid" in swept:
        raise UsageError("grid is swept (--param grid=...); do not also give --grid")
    _grid_option(args, fixed)
    client, workers = _sweep_client(args)
    out = check_output_dir(args.out or f"{args.setup}-sweep", "--out")
    if args.png and not args.no_png and (out.exists() or
                                         Path(args.png).parent.resolve() != out.resolve()):
        check_output_file(args.png, "--png", overwrite=True)  # a rerun redraws it
    try:
        sweeping.plan(args.setup, swept, fixed, out)
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None
    if client != "sequential":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError(sweeping.INSTALL_HINT) from None
    total = 1
    for values in swept.values():
        total *= len(values)
    where = {"sequential": "in this process"}.get(client, f"on {client}" if client else
                                                  f"on a local cluster of "
                                                  f"{workers or sweeping.default_workers(total)}"
                                                  " workers")
    print(f"sweeping {args.setup} over {', '.join(swept)}: {total} points {where}, "
          f"files in {out}/", file=sys.stderr)
    try:
        dataset = sweeping.sweep(args.setup, swept, fixed=fixed, out=out, client=client,
                                 workers=workers,
                                 progress=False if args.no_progress else None)
    except (ValueError, TypeError, FileExistsError) as error:
        raise UsageError(str(error)) from None
    except (OSError, RuntimeError) as error:  # no scheduler, a full disk, every point failed
        print(f"spectralcell: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("\nspectralcell: interrupted; the points done are kept, the same command "
              "continues the sweep", file=sys.stderr)
        return 130
    return _report_sweep(dataset, out, total, args)


def _sweep_client(args):
    """``(client, workers)`` of :func:`spectralcell.sweep` from ``--workers``
    and ``--scheduler``."""
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("give --workers (a local cluster) or --scheduler (an existing "
                         "one), not both")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers = {args.workers} must be >= 0 (0: in this process)")
    if args.scheduler is not None:
        return args.scheduler, None
    if args.workers == 0:
        return "sequential", None
    return None, args.workers


def _report_sweep(dataset, out, total, args) -> int:
    """Print what a sweep did, draw its figure; 1 if a point failed."""
    from . import sweeps as sweeping

    status = dataset["point_status"].values.ravel()
    print(f"wrote {out / sweeping.COMBINED_NAME}: {(status == 'done').sum()} of {total} "
          f"points done")
    if not args.no_png:
        from .plot import save_figure

        png = Path(args.png or out / "sweep.png")
        try:
            save_figure(dataset, png)
            print(f"wrote {png}")
        except (ValueError, KeyError) as error:  # nothing to draw for this set-up
            print(f"no figure: {error}", file=sys.stderr)
    failed = [(f, e) for f, e, s in zip(dataset["point_file"].values.ravel(),
                                        dataset["point_error"].values.ravel(), status)
              if s != "done"]
    for name, error in failed:
        print(f"  failed: {name}: {error}", file=sys.stderr)
    if failed:
        print(f"spectralcell: {len(failed)} point(s) failed; rerun the same command to "
              "try them again (the points done are skipped)", file=sys.stderr)
        return 1
    return 0


def _command_plot(args) -> int:
    from . import plot

    source = Path(args.path)
    if args.out:
        out = Path(args.out)
    elif args.var:
        when = "" if args.time is None else f"_t{args.time:g}"
        out = source.with_name(f"{source.stem}_{args.var}{when}.png")
    else:
        out = source.with_suffix(".png")
    if out.resolve() == source.resolve():
        raise UsageError(f"--out {out} is the result file itself")
    if args.time is not None and not args.var:
        raise UsageError("--time needs --var NAME: the field to show at that time (e.g. "
                         "--var rho)")
    if out.exists() and out.is_file() and not args.overwrite:
        raise UsageError(f"{out} exists; pass --overwrite to replace it (or --out PNG)")
    check_output_file(out, "--out", args.overwrite)
    with open_result(source) as ds:
        try:
            plot.save_figure(ds, out, var=args.var, time=args.time)
        except ValueError as error:   # a variable or time it cannot draw: names the valid
            raise UsageError(str(error)) from None
        except OSError as error:      # a folder that does not exist, a full disk
            print(f"spectralcell: error: cannot write {out}: {error}", file=sys.stderr)
            return 1
    print(f"wrote {out}")
    return 0


def _command_info(args) -> int:
    with open_result(args.path) as ds:
        text = describe(ds, args.path)
    print(text)
    return 0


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
    """The command line's parser: one sub-command per task, each with its
    handler (``args.handler``)."""
    parser = argparse.ArgumentParser(
        prog="spectralcell",
        description="Elastic two-phase-field mechanics of cells with a nucleus "
                    "(pseudo-spectral, semi-implicit).")
    parser.add_argument("--version", action="version", version=f"spectralcell {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run_commands(commands)
    _add_file_commands(commands)
    _add_sweep_command(commands)
    return parser


def _add_run_commands(commands):
    """The ``list``, ``run`` and ``resume`` commands."""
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
    run.add_argument("--quick", action="store_true",
                     help="a quick look: the smallest grid the set-up fits (unless --grid), "
                          "the interface widened for it, and the set-up's quick settings "
                          "(docs/quick-look.md)")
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


def _add_file_commands(commands):
    """The ``plot`` and ``info`` commands, which read a result file."""
    plot = commands.add_parser(
        "plot", help="draw a result file's figure, or one of its variables",
        description="Draw the standard figure of a result file (the one `run` draws; for a "
                    "sweep, the summary of its headline result), or with --var one "
                    "variable: a field as a map with the ρ = ½ and ψ = ½ contours (the "
                    "final state, or with --time the snapshot nearest that time), a time "
                    "series against time, a profile or curve against its coordinate, and "
                    "in a sweep a scalar result against the first swept parameter. Reads "
                    "files that a run is still streaming to.")
    plot.add_argument("path", help="a netCDF result file (of `run`, `resume` or a sweep)")
    plot.add_argument("--var", metavar="NAME",
                      help="the variable to draw (`spectralcell info PATH` lists them)")
    plot.add_argument("--time", type=float, metavar="SECONDS",
                      help="with a field --var: the snapshot nearest this time, s")
    plot.add_argument("--out", metavar="PNG",
                      help="figure path (default: PATH with .png; with --var "
                           "PATH_NAME.png, with --time PATH_NAME_tSECONDS.png)")
    plot.add_argument("--overwrite", action="store_true", help="replace an existing figure")
    plot.set_defaults(handler=_command_plot)
    info = commands.add_parser(
        "info", help="describe a result file",
        description="Describe a result file: set-up, title, status (running or "
                    "completed), geometry and grid, time range, snapshots, the set-up's "
                    "parameters with units, the scalar results and every variable with its "
                    "dims, units and long name. Reads files that a run is still streaming "
                    "to.")
    info.add_argument("path", help="a netCDF result file")
    info.set_defaults(handler=_command_info)


def _add_sweep_command(commands):
    """The ``sweep`` command."""
    sweep = commands.add_parser(
        "sweep", help="run a set-up over parameter values, one combined dataset",
        description="Run a set-up at every combination of the --param values, each point "
                    "streaming to its own file DIR/NAME=VALUE_....nc, on a dask.distributed "
                    "cluster (default: a local one, one process per core), and combine "
                    "them into DIR/sweep.nc with one dimension per swept parameter. "
                    "Running the same command again skips the points done and continues "
                    "the others. Needs pip install \"spectralcell[sweep]\" unless "
                    "--workers 0.")
    sweep.add_argument("setup", help=f"set-up name ({', '.join(setups.names())})")
    sweep.add_argument("--param", action="append", required=True, metavar="NAME=V1,V2,...",
                       help="a swept parameter and its values (repeatable: the sweep runs "
                            "the product)")
    sweep.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="fix a parameter at every point (repeatable)")
    sweep.add_argument("--grid", type=int, help="grid points per side at every point")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="worker processes of the local cluster (default: one per core, "
                            "at most one per point); 0: run the points one after another "
                            "in this process")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing dask cluster, e.g. tcp://HOST:8786 (its "
                            "workers must see DIR)")
    sweep.add_argument("--out", metavar="DIR", help="directory of the results "
                                                    "(default: SETUP-sweep)")
    sweep.add_argument("--png", help="figure path (default: DIR/sweep.png)")
    sweep.add_argument("--no-png", action="store_true", help="do not draw the figure")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_command_sweep)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.handler(args)
    except BrokenPipeError:  # `spectralcell list | head`: the reader has gone, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (UsageError, ResultFileError, FileExistsError, OutputPathError) as error:
        print(f"spectralcell: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
