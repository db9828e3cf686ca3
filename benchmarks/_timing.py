"""The unit of the benchmarks' costs: one real FFT of a run's grid.

A run transforms fields that are not in cache, so one FFT is timed the same
way: forward and inverse transforms cycling through a pool of distinct
fields larger than the caches. The machines are shared and their speed
drifts by tens of per cent within minutes: sample the unit before and after
a run (:func:`fft_samples`) and divide by the median of all samples.
"""

from __future__ import annotations

import time

import numpy as np


class FFTUnit:
    """Samples of one real FFT's wall time on ``model``'s grid and engine."""

    def __init__(self, model, pool_bytes: int = 64 << 20, seed: int = 0):
        shape = model.grid.shape
        count = max(4, pool_bytes // (8 * shape[0] * shape[1]))
        rng = np.random.default_rng(seed)
        self._fft = model.fft
        self._pool = [rng.standard_normal(shape) for _ in range(count)]
        self._spectra = [self._fft.forward(a) for a in self._pool]  # plans both ways
        self._fft.inverse(self._spectra[0])
        self._next = 0
        self.samples: list[float] = []

    def sample(self, count: int = 8, repeats: int = 5) -> None:
        """Time ``repeats`` batches of ``count`` forward and ``count``
        inverse transforms; each batch adds its mean time per transform."""
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(count):
                index = self._next % len(self._pool)
                self._next += 1
                self._fft.forward(self._pool[index])
                self._fft.inverse(self._spectra[index])
            self.samples.append((time.perf_counter() - start) / (2 * count))

    @property
    def seconds(self) -> float:
        """The median sample, s."""
        return float(np.median(self.samples))
