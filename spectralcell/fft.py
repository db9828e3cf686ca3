"""FFT engine: planned real-to-complex transforms of periodic 2D fields.

Two back ends share one interface:

``"pyfftw"``
    Planned FFTW transforms (:mod:`pyfftw.builders`) on SIMD-aligned buffers.
    Plans are cached per (shape, threads, planner effort) for the
    lifetime of the process, and FFTW's own wisdom accumulates in the process
    too, so a second engine or a second run of the same size plans instantly.
    :func:`export_wisdom` / :func:`import_wisdom` carry wisdom across
    processes, and a wisdom file (:func:`wisdom_path`) does so by default:
    a process loads it before its first plan and adds its new plans to it.
    FFTW_MEASURE picks among algorithms by timing them, and different
    algorithms round differently; with the shared file every process on a
    machine uses the same plans, so a run repeated or resumed in another
    process gives the same numbers to the last bit.
``"scipy"``
    :mod:`scipy.fft` (pocketfft) with the same number of worker threads; the
    fallback when pyfftw cannot be imported.

``backend="auto"`` picks pyfftw when it imports and scipy otherwise.
Both compute the unnormalised forward transform and the normalised inverse
(numpy's ``rfft2``/``irfft2`` convention), so results agree to round-off.
"""

from __future__ import annotations

import logging
import base64
import json
import os
import tempfile
import threading
from pathlib import Path

import numpy as np
import scipy.fft

logger = logging.getLogger(__name__)

try:  # pragma: no cover - exercised where pyfftw is installed
    import pyfftw
    import pyfftw.builders

    HAVE_PYFFTW = True
except ImportError:  # pragma: no cover
    pyfftw = None
    HAVE_PYFFTW = False

BACKENDS = ("auto", "pyfftw", "scipy")
PLANNER_EFFORTS = ("FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE")

_plan_cache: dict[tuple, object] = {}
_plan_lock = threading.Lock()
# One lock per cached plan: engines of one shape share a plan and its buffers,
# so filling the input, executing and copying the output must not interleave.
_run_locks: dict[tuple, threading.Lock] = {}


_wisdom_loaded = False


def wisdom_path():
    """The FFTW wisdom file shared by the processes of this machine, or None.

    ``$SPECTRALCELL_FFTW_WISDOM`` names it; ``off`` (or an empty value)
    disables it. Default: ``$XDG_CACHE_HOME/spectralcell/fftw-wisdom``
    (``~/.cache/...``).
    """
    value = os.environ.get("SPECTRALCELL_FFTW_WISDOM")
    if value is not None:
        return None if value.strip().lower() in ("", "off", "none", "0") else Path(value)
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "spectralcell" / "fftw-wisdom"


def _load_wisdom_file():
    """Import the wisdom file once per process (before the first plan)."""
    global _wisdom_loaded
    if _wisdom_loaded:
        return
    _wisdom_loaded = True
    path = wisdom_path()
    if path is None or not path.exists():
        return
    try:
        stored = json.loads(path.read_text())
        import_wisdom(tuple(base64.b64decode(part) for part in stored["fftw_wisdom"]))
    except Exception as error:  # a damaged or foreign file only costs planning time
        logger.warning("ignoring FFTW wisdom file %s: %s", path, error)


def _save_wisdom_file():
    """Write this process's wisdom (which includes the file's) atomically."""
    path = wisdom_path()
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        with os.fdopen(handle, "w") as out:  # plain JSON: no pickle is ever read back
            json.dump({"fftw_wisdom": [base64.b64encode(part).decode("ascii")
                                       for part in export_wisdom()]}, out)
        os.replace(temporary, path)
    except OSError as error:
        logger.warning("could not save FFTW wisdom to %s: %s", path, error)


def available_backends() -> tuple[str, ...]:
    """Names of the FFT back ends that work in this Python environment."""
    return ("pyfftw", "scipy") if HAVE_PYFFTW else ("scipy",)


def export_wisdom():
    """Return FFTW's accumulated wisdom (bytes tuple), or ``None`` without pyfftw."""
    return pyfftw.export_wisdom() if HAVE_PYFFTW else None


def import_wisdom(wisdom) -> bool:
    """Load FFTW wisdom exported by :func:`export_wisdom` in another process."""
    if not HAVE_PYFFTW or wisdom is None:
        return False
    return all(pyfftw.import_wisdom(wisdom))


class FFTEngine:
    """Real 2D FFTs over the last two axes of arrays of one grid shape.

    Parameters
    ----------
    shape : tuple of int
        Real-space shape ``(ny, nx)`` of the grid.
    backend : {"auto", "pyfftw", "scipy"}
        Transform library; "auto" prefers pyfftw.
    threads : int
        Threads per transform (>= 1).
    planner_effort : str
        FFTW planner flag (pyfftw only), one of ``PLANNER_EFFORTS``.

    Notes
    -----
    ``forward(a)`` returns ``rfft2(a)`` of shape ``(..., ny, nx//2 + 1)`` and
    ``inverse(a_hat)`` returns ``irfft2(a_hat, s=(ny, nx))``. Leading axes are
    a batch: a stack of ``m`` fields costs ``m`` FFTs, each run with the
    one-field plan. Returned arrays are fresh (never a view of an internal buffer).

    The engine counts its transforms of single 2D fields (a batch of ``m``
    counts ``m``) in :attr:`forward_count` and :attr:`inverse_count`;
    :meth:`counts` reads both, :meth:`reset_counts` sets them to zero.
    """

    def __init__(self, shape, backend: str = "auto", threads: int = 1,
                 planner_effort: str = "FFTW_MEASURE"):
        try:
            given = tuple(shape)
            shape = tuple(int(n) for n in given)
            integral = all(n == m for n, m in zip(given, shape))
        except (TypeError, ValueError):
            given, shape, integral = shape, (), False
        if len(shape) != 2 or not integral or min(shape) < 2:
            raise ValueError(f"shape = {given!r} must be two integer grid sizes >= 2")
        if backend not in BACKENDS:
            raise ValueError(f"backend = {backend!r} is not one of {BACKENDS}")
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads = {threads!r} must be an integer >= 1")
        if planner_effort not in PLANNER_EFFORTS:
            raise ValueError(f"planner_effort = {planner_effort!r} is not one of {PLANNER_EFFORTS}")
        if backend == "auto":
            backend = "pyfftw" if HAVE_PYFFTW else "scipy"
        elif backend == "pyfftw" and not HAVE_PYFFTW:
            raise ValueError("backend = 'pyfftw' requested but pyfftw cannot be imported; "
                             "install pyfftw or use backend='scipy'")
        self.shape = shape
        self.spectral_shape = (shape[0], shape[1] // 2 + 1)
        self.backend = backend
        self.threads = int(threads)
        self.planner_effort = planner_effort
        #: the normalisation 1/(ny nx) of the inverse transform
        self.inverse_scale = 1.0 / (shape[0] * shape[1])
        #: forward (real-to-complex) transforms of single fields so far
        self.forward_count = 0
        #: inverse (complex-to-real) transforms of single fields so far
        self.inverse_count = 0

    def __repr__(self):
        return (f"FFTEngine(shape={self.shape}, backend={self.backend!r}, "
                f"threads={self.threads})")

    # -- pyfftw plans -----------------------------------------------------
    def _plan(self, direction: str):
        """The cached plan of one field (batches loop over it: FFTW's own
        batched plans of these sizes measured 15 to 30 % slower per field)."""
        key = (direction, self.shape, self.threads, self.planner_effort)
        plan = _plan_cache.get(key)
        if plan is None:
            with _plan_lock:
                plan = _plan_cache.get(key)
                if plan is None:
                    _load_wisdom_file()
                    real = pyfftw.empty_aligned(self.shape, dtype="float64")
                    spectral = pyfftw.empty_aligned(self.spectral_shape, dtype="complex128")
                    if direction == "forward":
                        # r2c preserves its input by default: callers' arrays are safe
                        plan = pyfftw.FFTW(real, spectral, axes=(0, 1), direction="FFTW_FORWARD",
                                           flags=(self.planner_effort,), threads=self.threads)
                    else:
                        plan = pyfftw.FFTW(spectral, real, axes=(0, 1), direction="FFTW_BACKWARD",
                                           flags=(self.planner_effort, "FFTW_DESTROY_INPUT"),
                                           threads=self.threads)
                    _run_locks[key] = threading.Lock()
                    _plan_cache[key] = plan
                    _save_wisdom_file()
                    logger.debug("planned %s FFT %s", direction, self.shape)
        return plan, _run_locks[key]

    @staticmethod
    def _execute(plan, lock, source, out):
        """Run ``plan`` on each field of the stacks ``source`` → ``out``."""
        sources = source.reshape((-1,) + source.shape[-2:])
        outs = out.reshape((-1,) + out.shape[-2:])
        with lock:
            for a, b in zip(sources, outs):
                if not (pyfftw.is_n_byte_aligned(a, plan.input_alignment)
                        and pyfftw.is_n_byte_aligned(b, plan.output_alignment)):
                    a_copy = pyfftw.empty_aligned(a.shape, dtype=a.dtype)
                    a_copy[...] = a
                    b_copy = pyfftw.empty_aligned(b.shape, dtype=b.dtype)
                    plan.update_arrays(a_copy, b_copy)
                    plan.execute()
                    b[...] = b_copy
                    continue
                plan.update_arrays(a, b)
                plan.execute()

    @staticmethod
    def _aligned(array, copy: bool):
        """``array`` itself when it is C-contiguous and SIMD-aligned (and
        ``copy`` is False), else an aligned copy."""
        if (not copy and array.flags.c_contiguous
                and pyfftw.is_n_byte_aligned(array, pyfftw.simd_alignment)):
            return array
        out = pyfftw.empty_aligned(array.shape, dtype=array.dtype)
        out[...] = array
        return out

    # -- counters ---------------------------------------------------------
    def counts(self) -> tuple[int, int]:
        """``(forward, inverse)`` transforms of single fields since the
        engine was made or :meth:`reset_counts` was called."""
        return self.forward_count, self.inverse_count

    @property
    def transform_count(self) -> int:
        """Forward plus inverse transforms of single fields so far."""
        return self.forward_count + self.inverse_count

    def reset_counts(self) -> None:
        """Set both transform counters to zero."""
        self.forward_count = self.inverse_count = 0

    @staticmethod
    def _fields(batch) -> int:
        """Number of 2D fields in a batch of leading axes ``batch``."""
        count = 1
        for size in batch:
            count *= size
        return count

    # -- public -----------------------------------------------------------
    def empty_real(self, batch=()) -> np.ndarray:
        """Uninitialised real array ``batch + shape``, aligned for the engine."""
        shape = tuple(batch) + self.shape
        if self.backend == "pyfftw":
            return pyfftw.empty_aligned(shape, dtype="float64")
        return np.empty(shape)

    def empty_spectral(self, batch=()) -> np.ndarray:
        """Uninitialised complex array ``batch + spectral_shape``, aligned."""
        shape = tuple(batch) + self.spectral_shape
        if self.backend == "pyfftw":
            return pyfftw.empty_aligned(shape, dtype="complex128")
        return np.empty(shape, dtype=np.complex128)

    def forward(self, field: np.ndarray) -> np.ndarray:
        """Unnormalised real-to-complex transform over the last two axes.

        The input is never modified; the result is a new array.
        """
        field = np.asarray(field, dtype=np.float64)
        if field.shape[-2:] != self.shape:
            raise ValueError(f"field shape {field.shape} does not end in grid shape {self.shape}")
        self.forward_count += self._fields(field.shape[:-2])
        if self.backend == "scipy":
            return scipy.fft.rfft2(field, workers=self.threads)
        batch = field.shape[:-2]
        plan, lock = self._plan("forward")
        source = self._aligned(field, copy=False)
        out = pyfftw.empty_aligned(batch + self.spectral_shape, dtype="complex128")
        self._execute(plan, lock, source, out)
        return out

    def inverse_each(self, count: int, fill) -> np.ndarray:
        """Unnormalised inverse transforms of ``count`` fields made one at a time.

        ``fill(i, buffer)`` writes the coefficients of field ``i`` into one
        scratch spectral array, which the transform then consumes. Making
        each field just before its transform keeps the scratch array in
        cache; a step's derivative, strain and divergence fields cost about
        half as much this way as computed all at once and transformed as a
        batch. ``fill`` folds in :attr:`inverse_scale`. Returns
        ``(count, ny, nx)``.
        """
        out = self.empty_real((count,))
        buffer = self.empty_spectral()
        self.inverse_count += count
        if self.backend == "scipy":
            for i in range(count):
                fill(i, buffer)
                out[i] = scipy.fft.irfft2(buffer, s=self.shape, workers=self.threads,
                                          overwrite_x=True, norm="forward")
            return out
        plan, lock = self._plan("inverse")
        for i in range(count):
            fill(i, buffer)
            self._execute(plan, lock, buffer, out[i])
        return out

    def forward_each(self, count: int, fill) -> np.ndarray:
        """Forward transforms of ``count`` real fields that ``fill(i, buffer)``
        writes one at a time into one scratch array (see :meth:`inverse_each`).
        Returns ``(count, ny, nx//2+1)``."""
        out = self.empty_spectral((count,))
        buffer = self.empty_real()
        self.forward_count += count
        if self.backend == "scipy":
            for i in range(count):
                fill(i, buffer)
                out[i] = scipy.fft.rfft2(buffer, workers=self.threads)
            return out
        plan, lock = self._plan("forward")
        for i in range(count):
            fill(i, buffer)
            self._execute(plan, lock, buffer, out[i])
        return out

    def inverse(self, field_hat: np.ndarray, overwrite_input: bool = False,
                normalise: bool = True) -> np.ndarray:
        """Normalised complex-to-real transform over the last two axes.

        Complex-to-real transforms destroy their input: the input is copied
        first unless ``overwrite_input`` is True (then its contents are
        undefined afterwards; use it for temporaries). ``normalise=False``
        skips the factor :attr:`inverse_scale` = 1/(ny nx), for callers that
        folded it into the coefficients they computed (one pass less).
        """
        field_hat = np.asarray(field_hat, dtype=np.complex128)
        if field_hat.shape[-2:] != self.spectral_shape:
            raise ValueError(f"spectral shape {field_hat.shape} does not end in "
                             f"{self.spectral_shape}")
        self.inverse_count += self._fields(field_hat.shape[:-2])
        if self.backend == "scipy":
            return scipy.fft.irfft2(field_hat, s=self.shape, workers=self.threads,
                                    overwrite_x=overwrite_input,
                                    norm="backward" if normalise else "forward")
        batch = field_hat.shape[:-2]
        plan, lock = self._plan("inverse")
        source = self._aligned(field_hat, copy=not overwrite_input)
        out = pyfftw.empty_aligned(batch + self.shape, dtype="float64")
        self._execute(plan, lock, source, out)
        if normalise:
            out *= self.inverse_scale
        return out


class ColumnTransforms:
    """Real transforms along axis 1 (the grid's columns) of a ``(count, ny,
    nx)`` stack: the transforms along z of the axisymmetric preconditioner
    (``spectralcell.staggered_axi``).

    Parameters
    ----------
    engine : FFTEngine
        Its shape ``(ny, nx)``, back end, threads and planner effort.
    count : int
        Fields in a stack.

    Notes
    -----
    With pyfftw the stack is copied into a buffer whose rows are ``pad``
    values longer than ``nx``: with a power-of-two row length the strided
    column transforms hit the same cache sets (at 512², FFTW's planned
    transforms of two fields took 4.8 ms forward and 6.6 ms back on such a
    stack, 1.0 and 1.5 ms on the padded one; scipy's strided ones 3 and 4 ms).
    :meth:`forward` returns a view of the spectral buffer, valid until the
    next call; :meth:`inverse` transforms that buffer back into a new array.
    The engine's counters are the caller's to advance (a column transform
    of two fields does about the work of one 2D transform of one).
    """

    #: extra values per row of the padded buffers
    pad = 8

    def __init__(self, engine: FFTEngine, count: int):
        self.engine, self.count = engine, int(count)
        ny, nx = engine.shape
        self.shape = (self.count, ny, nx)
        self._spectral = None
        if engine.backend != "pyfftw":
            return
        width = nx + self.pad
        with _plan_lock:
            _load_wisdom_file()
            self._real = pyfftw.empty_aligned((self.count, ny, width), dtype="float64")[..., :nx]
            self._spectral = pyfftw.empty_aligned((self.count, ny // 2 + 1, width),
                                                  dtype="complex128")[..., :nx]
            self._forward = pyfftw.FFTW(self._real, self._spectral, axes=(1,),
                                        direction="FFTW_FORWARD", flags=(engine.planner_effort,),
                                        threads=engine.threads)
            self._inverse = pyfftw.FFTW(self._spectral, self._real, axes=(1,),
                                        direction="FFTW_BACKWARD",
                                        flags=(engine.planner_effort, "FFTW_DESTROY_INPUT"),
                                        threads=engine.threads)
            _save_wisdom_file()

    def forward(self, stack: np.ndarray) -> np.ndarray:
        """The unnormalised rfft of ``stack`` along axis 1, shape ``(count,
        ny//2+1, nx)``: a view of the internal buffer."""
        if stack.shape != self.shape:
            raise ValueError(f"stack shape {stack.shape} is not {self.shape}")
        if self.engine.backend != "pyfftw":
            self._spectral = scipy.fft.rfft(stack, axis=1, workers=self.engine.threads)
            return self._spectral
        np.copyto(self._real, stack)
        self._forward.execute()
        return self._spectral

    def inverse(self) -> np.ndarray:
        """The normalised irfft along axis 1 of the spectral buffer (its
        contents are then undefined): a new ``(count, ny, nx)`` array."""
        ny = self.shape[1]
        if self.engine.backend != "pyfftw":
            return scipy.fft.irfft(self._spectral, ny, axis=1, workers=self.engine.threads,
                                   overwrite_x=True)
        self._inverse.execute()
        out = np.empty(self.shape)
        np.multiply(self._real, 1.0 / ny, out=out)
        return out

