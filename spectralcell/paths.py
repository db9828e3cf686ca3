"""Output paths, checked before a run takes its first step.

A result file, a figure or a sweep directory that cannot be written is
refused at once with one line naming the option and the path, instead of
after the run (when the result would be lost):

>>> check_output_file("/no/such/dir/x.png", "--png")   # doctest: +SKIP
OutputPathError: --png /no/such/dir/x.png: the directory /no/such/dir does not exist

Nothing is created here except a temporary file in the directory that will
hold the output (to test that it is writable), removed at once; a missing
directory is never made. The one exception is the sweep directory itself:
:func:`check_output_dir` accepts a directory that does not exist yet when
its parent does, and the sweep then creates that one directory, never its
parents (docs/howto-sweep.md, "What lands on disk").
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class OutputPathError(ValueError):
    """An output path that cannot be written (a missing directory, a
    directory where a file is wanted, a read-only location). Its message is
    one line: the option, the path and the reason."""


def _writable(option: str, path: Path, directory: Path):
    """Refuse ``path`` unless a file can be created (and removed) in ``directory``."""
    try:
        handle, probe = tempfile.mkstemp(prefix=".spectralcell-", suffix=".probe",
                                         dir=directory)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise OutputPathError(f"{option} {path}: cannot create a file in {directory} "
                              f"({reason})") from None
    os.close(handle)
    os.remove(probe)


def _parent_directory(option: str, path: Path) -> Path:
    """The directory that holds ``path``, refused unless it exists."""
    parent = path.parent
    if not parent.exists():
        raise OutputPathError(f"{option} {path}: the directory {parent} does not exist "
                              "(spectralcell does not create it)")
    if not parent.is_dir():
        raise OutputPathError(f"{option} {path}: {parent} is not a directory")
    return parent


def check_output_file(path, option: str = "--out", overwrite: bool = False) -> Path:
    """Check that the file ``path`` can be written, before anything runs.

    Raises :class:`OutputPathError` when its directory does not exist or is
    not a directory, when ``path`` is a directory or another non-regular
    file (a device, a pipe), or when no file can be created in its
    directory (read-only, ``/proc``); FileExistsError, as the writers do,
    when ``path`` exists and not ``overwrite``. ``option`` names the path
    in the message (``--out``, ``--png``, ``out =``). Returns ``Path(path)``.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{option} {path}: is a directory; give a file path")
    if path.exists() and not path.is_file():
        raise OutputPathError(f"{option} {path}: is not a regular file; give a file path")
    parent = _parent_directory(option, path)
    if path.exists() and not overwrite:
        how = "--overwrite" if option.startswith("--") else "overwrite=True"
        raise FileExistsError(f"{path} exists; pass {how} to replace it")
    _writable(option, path, parent)
    return path


def check_output_dir(path, option: str = "--out") -> Path:
    """Check that the directory ``path`` can hold a sweep's files.

    An existing ``path`` must be a writable directory; a missing one needs
    an existing, writable parent (the sweep creates ``path`` itself, not
    its parents). Raises :class:`OutputPathError` otherwise; returns
    ``Path(path)``.
    """
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputPathError(f"{option} {path}: is not a directory")
        _writable(option, path, path)
    else:
        _writable(option, path, _parent_directory(option, path))
    return path
