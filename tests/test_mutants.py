"""The mutation list of tools/mutants.py stays valid as the code changes: every snippet occurs
exactly once in its file, names are unique, and the list covers every module it is meant to."""

from __future__ import annotations

from collections import Counter

from conftest import load_tool


def _mutants():
    return load_tool("mutants")


def test_every_mutation_snippet_matches_exactly_once():
    mod = _mutants()
    assert mod.check() == []


def test_the_list_covers_the_physics_and_the_estimators():
    mod = _mutants()
    modules = {m.module for m in mod.MUTANTS}
    assert len(mod.MUTANTS) >= 40
    assert {"physics.descent", "physics.fatality", "risk.simulate", "physics.profile", "physics.rng", "planning.demand",
            "inputs.census", "inputs.wind", "risk.indicators", "risk.estimator", "risk.store"} <= modules


#: The newer model modules, each with at least eight mutations of its own.
NEWER_MODULES = ("inputs.shelter", "inputs.dasymetric", "inputs.census_raster", "planning.plan", "planning.volume_plan",
                 "studies.sora", "inputs.routes_in", "outputs.routes_io", "physics.descent_modes")
#: Name prefixes of the kernel's descent-mode draws and crash areas in simulate.py.
KERNEL_MODE_PREFIXES = ("modes-draw-", "modes-row-", "crash-area-")


def test_every_newer_model_module_has_eight_mutations():
    mod = _mutants()
    per_module = Counter(m.module for m in mod.MUTANTS)
    short = {m: per_module[m] for m in NEWER_MODULES if per_module[m] < 8}
    assert not short, f"modules with fewer than 8 mutations: {short}"
    assert per_module["risk.estimator"] >= 15
    kernel_modes = [m for m in mod.MUTANTS if m.module == "risk.simulate" and m.name.startswith(KERNEL_MODE_PREFIXES)]
    assert len(kernel_modes) >= 8, [m.name for m in kernel_modes]
    # and every mutation runs the fast tier of test files that exist
    assert all(m.tests and all(t.startswith("tests/test_") for t in m.tests) for m in mod.MUTANTS)
