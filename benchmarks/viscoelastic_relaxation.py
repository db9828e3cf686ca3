"""Cost of set-up 6's relaxation experiment: compress quasi-statically,
remove the plates, follow the energies. One line of JSON.

    python benchmarks/viscoelastic_relaxation.py [--grid 256]
        [--interface-width 0.5] [--stiffness-ratio 1] [--discretisation D]
        [--interface-model seed|second-order]

Runs ``spectralcell.setups.viscoelastic_compression(mode="relaxation")``
and reports its wall time and cost in FFT-equivalents (wall time ÷ one
real FFT of the same grid, timed in the same process before and after the
run: ``_timing.FFTUnit``), the steps and CG iterations per step of the
quasi-static compression and of the relaxation after the removal, the
inner-solve stagnations, and
the readings: E_eff, τ_R, the R² of the single-exponential fit to E_ε and
the energy balances (``energy_balance_error``,
``elastic_energy_balance_error``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import spectralcell as sc  # noqa: E402
from _timing import FFTUnit  # noqa: E402
from spectralcell.setups.viscoelastic_compression import RELEASE  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=256)
    parser.add_argument("--interface-width", type=float, default=0.5)
    parser.add_argument("--stiffness-ratio", type=float, default=1.0)
    parser.add_argument("--discretisation", default=None,
                        help="Numerics.discretisation (default: the set-up's)")
    parser.add_argument("--interface-model", default=None,
                        help="Cell.interface_model (default: the set-up's)")
    args = parser.parse_args(argv)
    settings = dict(mode="relaxation", grid=args.grid, interface_width=args.interface_width,
                    stiffness_ratio=args.stiffness_ratio)
    for name in ("discretisation", "interface_model"):
        if getattr(args, name) is not None:
            settings[name] = getattr(args, name)
    run = sc.setups.viscoelastic_compression(**settings)
    unit = FFTUnit(run.model)
    unit.sample()
    release = [stage.name for stage in run.stage_list()].index(RELEASE)
    start = time.perf_counter()
    ds = run.execute(progress=False)
    wall = time.perf_counter() - start
    unit.sample()
    stage = ds.stage.values
    iterations = ds.cg_iterations.values

    def part(mask):
        return {"steps": int(mask.sum()),
                "cg_iterations_per_step": round(float(np.nanmean(iterations[mask])), 2)}

    print(json.dumps({
        "benchmark": "viscoelastic_relaxation", **settings,
        "discretisation_used": ds.attrs["discretisation"],
        "wall_s": round(wall, 2), "fft_ms": round(1e3 * unit.seconds, 4),
        "fft_equivalents": round(wall / unit.seconds),
        "steps": int(ds.steps), "rejected_steps": int(ds.rejected_steps.values.sum()),
        "compression": part(stage < release), "relaxation": part(stage >= release),
        "inner_solve_stagnations": int(ds.inner_solve_stagnations),
        "effective_modulus_kPa": float(ds.effective_modulus),
        "relaxation_time_s": float(ds.relaxation_time),
        "strain_energy_fit_r_squared": float(ds.strain_energy_fit_r_squared),
        "energy_balance_error": float(ds.energy_balance_error),
        "elastic_energy_balance_error": float(ds.elastic_energy_balance_error),
    }))


if __name__ == "__main__":
    main()
