"""The mutation list of tools/mutants.py stays valid as the code changes: every snippet occurs
exactly once in its file, names are unique, and the list covers every module it is meant to."""

from __future__ import annotations

import importlib.util
import sys

from conftest import REPO


def _mutants():
    spec = importlib.util.spec_from_file_location("mutants", REPO / "tools" / "mutants.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("mutants", mod)  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_every_mutation_snippet_matches_exactly_once():
    mod = _mutants()
    assert mod.check() == []


def test_the_list_covers_the_physics_and_the_estimators():
    mod = _mutants()
    modules = {m.module for m in mod.MUTANTS}
    assert len(mod.MUTANTS) >= 40
    assert {"descent", "fatality", "simulate", "profile", "rng", "demand", "census", "wind", "indicators", "estimator",
            "store", "stages.indicators"} <= modules
