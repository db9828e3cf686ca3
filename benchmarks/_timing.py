"""The unit of the benchmarks' costs: one real 2D FFT (rfft2) of a run's grid.

A run transforms fields that are not in cache, so one FFT is timed the same
way: transforms cycling through a pool of distinct fields larger than the
caches. The machines are shared and their speed drifts by tens of per cent
within minutes: sample the unit before, during and after a run
(:meth:`FFTUnit.sample`) and divide by the median of all samples.
"""

from __future__ import annotations

import time

import numpy as np


class FFTUnit:
    """Samples of one forward (rfft2) and one inverse real FFT's wall time
    on ``model``'s grid and engine."""

    def __init__(self, model, pool_bytes: int = 64 << 20, seed: int = 0):
        shape = model.grid.shape
        count = max(4, pool_bytes // (8 * shape[0] * shape[1]))
        rng = np.random.default_rng(seed)
        self._fft = model.fft
        self.pool = [rng.standard_normal(shape) for _ in range(count)]
        self._spectra = [self._fft.forward(a) for a in self.pool]  # plans both ways
        self._fft.inverse(self._spectra[0])
        self._next = 0
        self.forward_samples: list[float] = []
        self.inverse_samples: list[float] = []

    def sample(self, count: int = 8, repeats: int = 1) -> None:
        """``repeats`` times: the mean time of ``count`` forward transforms,
        then of ``count`` inverse ones, each added to its samples."""
        for _ in range(repeats):
            for samples, call, source in ((self.forward_samples, self._fft.forward, self.pool),
                                          (self.inverse_samples, self._fft.inverse,
                                           self._spectra)):
                start = time.perf_counter()
                for _ in range(count):
                    call(source[self._next % len(source)])
                    self._next += 1
                samples.append((time.perf_counter() - start) / count)

    @property
    def seconds(self) -> float:
        """The unit: the median forward sample, s."""
        return float(np.median(self.forward_samples))

    @property
    def inverse_seconds(self) -> float:
        """The median inverse sample, s."""
        return float(np.median(self.inverse_samples))
