"""Cost of the adhered-disk set-up (``spectralcell.setups.adhered_disk``): one line of JSON.

    python benchmarks/adhered_disk.py --grid 512 [--scheme semi-implicit] [--dt 0.01]
        [--cg-tolerance 0.03] [--discretisation rotated] [--equilibrium-method static]

Fields:

``fft_ms``
    one real 2D FFT (rfft2) of the grid with the run's engine, timed in this
    process on fields taken in turn from a pool larger than the CPU caches, as
    in a step: the median of samples of 8 transforms taken before, every 5
    steps during and after the run (``fft_ms_spread``: their 10th and 90th
    percentiles, a measure of the machine's drift); ``fft_ms_in_cache`` times one
    field transformed again and again (faster: it stays in cache);
    ``inverse_fft_ms`` one inverse (irfft2, normalised, input copied) sampled
    like ``fft_ms``. Most of a step's transforms are inverses
    (``ffts_per_step_counted_forward_inverse``: the FFT engine's count of
    forward and inverse transforms of one more step from the final state,
    which carries its spectra).
``ms_per_step``, ``fft_equivalents_per_step``
    mean wall time of a step (and ÷ fft_ms) over the run.
``steps_to_equilibrium``, ``seconds_to_equilibrium``, ``fft_equivalents_to_equilibrium``
    from rest until the edge displacement u_r(r_C) stays within 0.1 % of
    its final value (the final value is that of the converged run).
``seconds_in_all``, ``fft_equivalents_in_all``
    the whole run, from rest until the residual is below the tolerance.
``iterations_per_step``, ``fft_equivalents_per_iteration``
    for schemes with an inner solve (``implicit-pcg``).

Ratios to one FFT are the numbers to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import spectralcell as sc  # noqa: E402
from spectralcell import diagnostics  # noqa: E402
from spectralcell.runner import static_steps  # noqa: E402
from spectralcell.stepping import integrate  # noqa: E402
from _timing import FFTUnit  # noqa: E402


def time_call(function, repeats=7, number=None):
    """Best mean time (s) of ``function()`` over ``repeats`` batches."""
    if number is None:
        start = time.perf_counter()
        function()
        once = time.perf_counter() - start
        number = max(1, int(0.2 / max(once, 1e-6)))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            function()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def _step_transforms(stepper, state):
    """[forward, inverse] transforms (the FFT engine's count) of one step
    from ``state``."""
    fft = stepper.model.fft
    forward, inverse = fft.counts()
    stepper.step(state)
    after = fft.counts()
    return [after[0] - forward, after[1] - inverse]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=512)
    parser.add_argument("--scheme", default="implicit-pcg")
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--tolerance", type=float, default=None,
                        help="equilibrium tolerance of the run (default: the set-up's)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--discretisation", default=None,
                        help="mechanics discretisation (default: the set-up's)")
    parser.add_argument("--equilibrium-method", default=None,
                        help="march or static (default: the set-up's)")
    parser.add_argument("--cg-tolerance", type=float, default=None,
                        help="implicit-pcg inner-solve tolerance (default: the set-up's)")
    args = parser.parse_args(argv)

    settings = dict(grid=args.grid, scheme=args.scheme, dt=args.dt, t_end=args.t_end,
                    fft_threads=args.threads)
    if args.tolerance is not None:
        settings["equilibrium_tolerance"] = args.tolerance
    if args.cg_tolerance is not None:
        settings["cg_tolerance"] = args.cg_tolerance
    if args.discretisation is not None:
        settings["discretisation"] = args.discretisation
    if args.equilibrium_method is not None:
        settings["equilibrium_method"] = args.equilibrium_method
    run = sc.setups.adhered_disk(**settings)
    model, stepper = run.model, run.stepper
    grid = model.grid
    # A step transforms fields that are not in cache: time one FFT the same
    # way (_timing.FFTUnit); the in-cache time of one repeated field is
    # reported too. The machines are shared and their speed drifts by tens
    # of per cent within minutes: FFTs are timed again every few steps during
    # the run and the median is the unit, so that step and FFT see the same
    # machine.
    unit = FFTUnit(model)
    unit.sample(repeats=5)
    fft_in_cache = time_call(lambda: model.fft.forward(unit.pool[0]))

    walls, edges = [], []
    last = [time.perf_counter()]

    def callback(state, info):
        now = time.perf_counter()
        walls.append(now - last[0])
        edges.append(diagnostics.edge_displacement(state.rho, state.displacement, grid))
        if len(walls) % 5 == 0:
            unit.sample()
        last[0] = time.perf_counter()

    last[0] = time.perf_counter()
    state, history = integrate(stepper, run.state, run.t_end, until_equilibrium=True,
                               progress=False, callback=callback,
                               static=static_steps(run.stage_list()[0], stepper))
    unit.sample(repeats=5)
    fft_seconds, inverse_seconds = unit.seconds, unit.inverse_seconds
    edges = np.asarray(edges)
    final = edges[-1]
    inside = np.abs(edges / final - 1.0) <= 1e-3
    outside = np.nonzero(~inside)[0]
    steps_to_equilibrium = int(outside[-1] + 2) if outside.size else 1
    steps_to_equilibrium = min(steps_to_equilibrium, len(edges))
    seconds = float(np.sum(walls[:steps_to_equilibrium]))
    ms_per_step = 1e3 * float(np.mean(walls))

    result = {
        "benchmark": "adhered_disk", "grid": args.grid, "scheme": args.scheme,
        "discretisation": stepper.numerics.discretisation,
        "equilibrium_method": stepper.numerics.equilibrium_method,
        "dt_max": args.dt, "fft_backend": model.fft.backend, "threads": args.threads,
        "fft_ms": 1e3 * fft_seconds,
        "fft_ms_spread": [1e3 * float(np.percentile(unit.forward_samples, q)) for q in (10, 90)],
        "fft_ms_in_cache": 1e3 * fft_in_cache,
        "inverse_fft_ms": 1e3 * inverse_seconds,
        "ms_per_step": ms_per_step,
        "fft_equivalents_per_step": ms_per_step / (1e3 * fft_seconds),
        "fft_equivalents_per_step_in_cache": ms_per_step / (1e3 * fft_in_cache),
        "ffts_per_step_counted": history.ffts / max(history.steps, 1),
        "ffts_per_step_counted_forward_inverse": _step_transforms(stepper, state),
        "steps_to_equilibrium": steps_to_equilibrium,
        "simulated_time_to_equilibrium": float(history.time[steps_to_equilibrium - 1]),
        "seconds_to_equilibrium": seconds,
        "fft_equivalents_to_equilibrium": seconds / fft_seconds,
        "fft_equivalents_to_equilibrium_in_cache": seconds / fft_in_cache,
        "steps_run": history.steps, "converged": history.converged,
        "seconds_in_all": float(np.sum(walls)),
        "fft_equivalents_in_all": float(np.sum(walls)) / fft_seconds,
        "final_residual": float(history.final_residual),  # of the final state
        "final_edge_displacement": float(final),
        "rejected_steps": int(np.sum(history.rejected)),
    }
    if stepper.solver.iterative:
        # one inner iteration: the difference of solves capped at 15 and 5
        # iterations (same state, a tolerance that is never met), over 10
        import dataclasses

        fields = model.fields(state.rho, state.psi)
        mechanics = model.mechanics(fields)
        mass = model.cell.friction / args.dt
        r0, _, _ = model.force_residual(state.displacement, model.fft.forward(state.displacement),
                                        fields, mechanics)
        rng = np.random.default_rng(0)
        r0 = r0 + 1e-3 * np.abs(r0).max() * rng.standard_normal(r0.shape)

        def capped(n):
            numerics = dataclasses.replace(stepper.numerics, cg_tolerance=1e-300,
                                           cg_max_iterations=n)
            return lambda: stepper.solver.solve(model, mechanics, r0, mass, numerics)

        # the capped solves stop at their limit by design: not worth a warning
        solver_log = logging.getLogger("spectralcell.solvers")
        level = solver_log.level
        solver_log.setLevel(logging.ERROR)
        try:
            per_iteration = (time_call(capped(15), repeats=3, number=1)
                             - time_call(capped(5), repeats=3, number=1)) / 10
            ffts_per_iteration = (capped(15)().ffts - capped(5)().ffts) / 10
        finally:
            solver_log.setLevel(level)
        result["iterations_per_step"] = float(np.mean(history.iterations))
        result["fft_equivalents_per_iteration"] = per_iteration / fft_seconds
        result["ffts_per_iteration_counted"] = ffts_per_iteration
    print(json.dumps(result))


if __name__ == "__main__":
    main()
