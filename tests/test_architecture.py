"""The code layout is the documented one: a rule, its script and its library function share a name.

A rule ``X`` in ``workflow/rules/<stage>.smk`` runs ``scripts/X.py``, which only calls
``uastpr.stages.run`` with ``uastpr.stages.<stage>.X``; every script belongs to one rule, and
nothing in the repository cites a file outside it.
"""

from __future__ import annotations

import ast
import importlib
import re
import subprocess

import pytest

from conftest import REPO

RULE_RE = re.compile(r"^\s*(?:rule|checkpoint)\s+(\w+)\s*:", re.M)
SCRIPT_RE = re.compile(r'script:\s*\n\s*"\.\./\.\./scripts/(\w+)\.py"')


def _rules():
    out = []
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        text = smk.read_text()
        names = RULE_RE.findall(text)
        scripts = SCRIPT_RE.findall(text)
        assert len(names) == len(scripts), f"{smk.name}: every rule runs one script"
        out += [(smk.stem, name, script) for name, script in zip(names, scripts)]
    return out


RULES = _rules()


def test_rules_are_found():
    assert len(RULES) >= 26
    assert {"simulate_blom_chunk", "reduce_blom", "reuse_experiment_runs", "plot_he_paths"} <= {r for _, r, _ in RULES}


@pytest.mark.parametrize(("stage", "rule", "script"), RULES, ids=[r for _, r, _ in RULES])
def test_rule_script_and_function_share_a_name(stage, rule, script):
    assert script == rule, f"rule {rule} runs scripts/{script}.py"
    tree = ast.parse((REPO / "scripts" / f"{rule}.py").read_text())
    imports = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
    assert {(n.module, tuple(a.name for a in n.names)) for n in imports} == {
        ("uastpr.stages", ("run",)), (f"uastpr.stages.{stage}", (rule,))}
    calls = [n.value for n in tree.body if isinstance(n, ast.Expr) and isinstance(n.value, ast.Call)]
    assert len(calls) == 1 and ast.unparse(calls[0]) == f"run({rule}, snakemake)"
    fn = getattr(importlib.import_module(f"uastpr.stages.{stage}"), rule)
    assert callable(fn) and fn.__doc__, f"uastpr.stages.{stage}.{rule} has a docstring"


def test_every_script_belongs_to_a_rule():
    scripts = {p.stem for p in (REPO / "scripts").glob("*.py")}
    assert scripts == {r for _, r, _ in RULES}


def test_nothing_cites_files_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    pattern = re.compile(r"DESIGN\.md|STYLE\.md|\.\./shared")
    hits = []
    for f in files:
        if f == "tests/test_architecture.py" or not (REPO / f).is_file():
            continue
        try:
            text = (REPO / f).read_text()
        except UnicodeDecodeError:
            continue
        hits += [f"{f}:{i + 1}" for i, line in enumerate(text.splitlines()) if pattern.search(line)]
    assert not hits, hits


def test_every_rule_has_a_log_and_a_benchmark_of_its_own():
    """Every rule, derived ones (``use rule``) included, logs to ``logs/<rule>/`` and records its
    time and memory in ``benchmarks/<rule>/`` (tools/bench_dag.py sums them)."""
    bad = []
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for block in re.split(r"^(?=(?:rule|checkpoint|use rule) )", smk.read_text(), flags=re.M)[1:]:
            m = re.match(r"(?:rule|checkpoint)\s+(\w+)|use rule \w+ as (\w+)", block)
            name = m.group(1) or m.group(2)
            for kind, folder in (("log", "logs"), ("benchmark", "benchmarks")):
                if not re.search(rf'^    {kind}:\n        "{folder}/{name}/', block, re.M):
                    bad.append(f"{smk.name}: {name} has no {kind} under {folder}/{name}/")
    assert not bad, bad


def test_the_shared_files_are_named_once():
    """The files many rules read (population, wind, Blom's flights, He's OD pairs and paths) are
    spelled once, as constants of common.smk, not as a literal in each rule."""
    common = (REPO / "workflow" / "rules" / "common.smk").read_text()
    shared = dict(re.findall(r'^([A-Z_]+) = result\("([^"]+)"\)', common, re.M))
    assert {"POPULATION", "WIND", "BLOM_FLIGHTS", "HE_OD", "HE_PATHS"} <= set(shared)
    spelled = [f"{smk.name}: {path}" for smk in sorted((REPO / "workflow" / "rules").rglob("*.smk"))
               for path in shared.values() if smk.read_text().count(f'"{path}"') > (smk.name == "common.smk")]
    assert not spelled, spelled


def test_rules_name_their_outputs_by_the_scenario_helper():
    """No rule file spells the results folder: every path under it comes from common.smk's
    ``result()`` (the one line that joins ``results/<scenario>/`` and the path)."""
    spelled = [f"{smk.relative_to(REPO)}:{k}: {line.strip()}"
               for smk in sorted((REPO / "workflow" / "rules").rglob("*.smk"))
               for k, line in enumerate(smk.read_text().splitlines(), start=1)
               if re.search(r'f?"results/', line) and 'return f"results/{scenario}/{path}"' not in line]
    assert not spelled, spelled
