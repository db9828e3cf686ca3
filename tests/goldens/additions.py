"""What a run writes that the goldens (recorded before) do not hold.

A golden is the record of what a set-up computed; a later issue may add an
output variable or a parameter without changing any number recorded. Each
addition is declared here with the issue that made it, so that
``tests/test_goldens.py`` still fails on any change not declared:

- a variable of a run that its golden lacks must be in :data:`VARIABLES`;
- a parameter the golden's ``parameters`` attribute lacks must be in
  :data:`PARAMETERS` with its default, and the run must hold that default
  (the golden's parameters equal the run's once the additions are removed).
"""

#: variable name → the issue that added it
VARIABLES: dict[str, str] = {
    # the count of stagnated inner solves, in every dataset
    "inner_solve_stagnations": "issue 18",
    # the source's readings (docs/model.md, "The source's readings"): set-ups 4, 6
    **{name: "issue 19" for name in (
        "seed_force", "seed_force_per_length", "plate_force_seed",
        "plate_force_seed_per_length", "plate_travel", "retraction_plate_force_seed",
        "retraction_plate_force_seed_per_length", "retraction_plate_travel")},
    # set-up 3: the nucleus' mean stress with and without the active part
    "nucleus_elastic_mean_stress": "issue 19",
    "nucleus_stress_drop": "issue 19",
    "nucleus_elastic_stress_drop": "issue 19",
    # set-up 6's relaxation: the energy identity E_ε + E_γ + D = E_0
    "initial_elastic_energy": "issue 19",
    "elastic_energy_balance_error": "issue 19",
    # set-up 7: ΔL_p read from the material (docs/validation.md, set-up 7)
    "tip_reference_height": "issue 19",
    "aspiration_material_increase": "issue 19",
}

#: parameter path in the ``parameters`` attribute (``"numerics.discretisation"``)
#: → (its default value, the issue that added it)
PARAMETERS: dict[str, tuple] = {
    # the mechanics' discretisation and the way to a quasi-static equilibrium
    "numerics.discretisation": ("fourier", "issue 18"),
    "setup.discretisation": ("fourier", "issue 18"),
    "numerics.equilibrium_method": ("march", "issue 18"),
    "setup.equilibrium_method": ("march", "issue 18"),
    # the phase fields' transport (docs/model.md, "The phase fields' transport")
    "numerics.phase_advection": ("damped", "issue 18"),
    "setup.phase_advection": ("damped", "issue 18"),
    # the equilibrium test's floor of the drive (docs/model.md, "Equilibrium test")
    "numerics.equilibrium_speed_floor": (0.0, "issue 18"),
    "setup.equilibrium_speed_floor": (0.0, "issue 18"),
    # the interface model of every set-up and of its Cell (the seed formulation)
    "setup.interface_model": ("seed", "issue 19"),
    "cell.interface_model": ("seed", "issue 19"),
}


def without_added_parameters(golden: dict, now: dict) -> dict:
    """``now`` (a parsed ``parameters`` attribute) without the declared
    additions the golden lacks; raises AssertionError where an added
    parameter does not hold its declared default."""
    import copy

    now = copy.deepcopy(now)
    for path, (default, _issue) in PARAMETERS.items():
        *parents, leaf = path.split(".")
        old, new = golden, now
        for key in parents:
            old, new = old.get(key, {}), new.get(key, {})
        if leaf in old or leaf not in new:
            continue
        assert new[leaf] == default, f"added parameter {path} = {new[leaf]!r}, not {default!r}"
        del new[leaf]
    return now
