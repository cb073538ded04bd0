"""The package's imports go one way: no module of ``uastpr`` imports itself back through others
(no cycle); the physics layer (descent, descent modes, fatality, random numbers, profiles,
the grid) and the estimator core import neither the configuration, the stages, the studies'
machinery nor Snakemake, directly or through another module; and every import goes down the
layers the subpackages show (:data:`LAYERS`), or stays within one; and below the configuration
layer no function takes the config dict (the typed objects of :mod:`uastpr.settings` carry the
values down) or reads the schema.

The import graph is read from the source (``ast``), imports inside functions included: a lazy
import is still a dependency, and a cycle through one is still a cycle.
"""

from __future__ import annotations

import ast

import pytest

from conftest import REPO

PACKAGE = REPO / "src" / "uastpr"
#: The physics layer and the estimator core: plain arrays in, plain arrays out.
PHYSICS = ("physics.descent", "physics.descent_modes", "physics.fatality", "physics.rng", "physics.profile",
           "physics.grid", "physics.ua", "risk.estimator", "_numba")
#: What the physics layer must not reach.
UPPER = ("uastpr.config", "uastpr.config_files", "uastpr.settings", "uastpr.stages", "uastpr.studies", "uastpr.workdir",
         "uastpr.planning", "uastpr.outputs")
#: The layers, bottom up: a module may import its own layer's modules and those of the layers
#: below it, never one above (the top-level plumbing modules not named here are layer 0; the
#: typed configuration and the jobs' memory model, which read the config, are the config layer's).
LAYERS = {"physics": 1, "io": 2, "inputs": 3, "risk": 4, "planning": 5, "studies": 6, "outputs": 7,
          "config_files": 8, "config": 8, "settings": 8, "resources": 8, "stages": 9}


def _modules() -> dict[str, object]:
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = path
    return mods


MODULES = _modules()


def imports(name: str) -> tuple[set[str], set[str]]:
    """(modules of the package, top-level third-party packages) that module ``name`` imports."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    inside, outside = set(), set()

    def add(target: str) -> None:
        if target == "uastpr" or target.startswith("uastpr."):
            while target not in MODULES:  # `from .x import f`: the module x, not its function f
                target = target.rpartition(".")[0]
            if target != name:
                inside.add(target)
        else:
            outside.add(target.partition(".")[0])

    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:
                full = f"{module}.{alias.name}"
                add(full if full in MODULES else module)
    return inside, outside


GRAPH = {name: imports(name)[0] for name in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _reach(name: str) -> set[str]:
    seen, todo = set(), [name]
    while todo:
        for w in GRAPH[todo.pop()]:
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_the_graph_is_read():
    # a known edge each way, so that a broken reader cannot pass the tests below by finding nothing
    assert "uastpr.physics.rng" in GRAPH["uastpr.risk.estimator"]
    assert "uastpr.schema" in GRAPH["uastpr.config"]
    assert "uastpr.studies.experiment" in GRAPH["uastpr.config"]  # a lazy import, inside a function
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    assert _cycles(GRAPH) == [], "import cycles in uastpr"


@pytest.mark.parametrize("module", PHYSICS)
def test_the_physics_layer_imports_nothing_above_it(module):
    name = f"uastpr.{module}"
    reached = _reach(name) | {name}
    up = sorted(m for m in reached for u in UPPER if m == u or m.startswith(u + "."))
    assert not up, f"{name} reaches {up}"
    third_party = set().union(*(imports(m)[1] for m in reached))
    assert "snakemake" not in third_party, f"{name} reaches Snakemake"


def layer(name: str) -> int:
    """The layer of module ``name`` (:data:`LAYERS`; 0 for the plumbing: names, schema, _numba …)."""
    return LAYERS.get(name.split(".")[1], 0) if "." in name else 0


def test_every_module_of_a_subpackage_is_in_a_layer():
    subpackages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert subpackages == {k for k in LAYERS if (PACKAGE / k).is_dir()}
    for sub in subpackages:  # each says what it owns
        assert len(ast.get_docstring(ast.parse((PACKAGE / sub / "__init__.py").read_text())) or "") > 200, sub


def _upward(graph: dict[str, set[str]]) -> list[str]:
    return sorted(f"{a} (layer {layer(a)}) imports {b} (layer {layer(b)})"
                  for a, targets in graph.items() for b in targets if layer(b) > layer(a))


def test_imports_go_down_the_layers():
    assert _upward(GRAPH) == []


def test_the_layer_check_finds_an_upward_import():
    assert layer("uastpr.physics.grid") == 1 and layer("uastpr.names") == 0 and layer("uastpr.stages.map") == 9
    graph = {"uastpr.inputs.routes_in": {"uastpr.outputs.routes_io", "uastpr.physics.grid"},
             "uastpr.outputs.routes_io": {"uastpr.inputs.qgc_plan"}}
    assert _upward(graph) == ["uastpr.inputs.routes_in (layer 3) imports uastpr.outputs.routes_io (layer 7)"]


#: A module longer than this says at its top why it is one module.
LONG_MODULE_LINES = 600


def test_a_long_module_says_why_it_is_one():
    unexplained = []
    for name, path in sorted(MODULES.items()):
        text = path.read_text()
        doc = ast.get_docstring(ast.parse(text)) or ""
        if len(text.splitlines()) > LONG_MODULE_LINES and "over 600 lines, on purpose:" not in doc:
            unexplained.append(f"{name} ({len(text.splitlines())} lines)")
    assert not unexplained, f"modules over {LONG_MODULE_LINES} lines without a reason at their top: {unexplained}"


#: Libraries a stage module must not import when it is loaded (each costs 0.5–1 s of every job,
#: issue 26): the functions that draw or fit import them themselves.
HEAVY = ("matplotlib", "scipy.stats", "scipy.signal", "bokeh")


def test_no_stage_module_loads_a_plotting_or_statistics_library_at_import():
    import subprocess
    import sys

    stages = sorted(name.rpartition(".")[2] for name in MODULES if name.startswith("uastpr.stages."))
    assert len(stages) >= 10
    code = ("import sys, importlib\n"
            f"for s in {stages!r}:\n"
            "    importlib.import_module('uastpr.stages.' + s)\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert out.stdout.strip() == "[]", out.stdout


#: Below the stages nothing reads the config dict: the stages build the typed objects of
#: :mod:`uastpr.settings` and hand those down.  The exceptions, each for its reason: the study
#: overlays derive whole configurations (a run count, a variant, a sweep point) before any typed
#: object is built; the chunk store records the rule's config as its provenance, without reading
#: a value from it.
RAW_CONFIG_ALLOWED = {"studies.convergence": "derives the configuration of a run count",
                      "studies.experiment": "derives the configuration of a sweep point",
                      "studies.mitigations": "derives the configuration of a variant",
                      "risk.store": "records the rule's config as the store's provenance"}
#: The parameter names a config dict, or a section of one, travels under.
CONFIG_PARAMS = ("cfg", "config", "scenario_cfg", "profile_cfg", "wind_cfg", "model_cfg")
#: The config's sections that no table column shares a name with: a subscript by one of them
#: below the configuration layer reads the config dict.
CONFIG_SECTIONS = ("ua_types", "profile", "model", "operation", "intents", "sora", "demand", "simulation", "census",
                   "time_of_day", "volume_aware", "mitigations", "convergence", "experiment")


def _below_the_stages(name: str) -> bool:
    top = name.split(".")[1] if "." in name else name
    return LAYERS.get(top, 0) < LAYERS["config"] and top != "schema" and name.startswith("uastpr.")


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _below_the_stages(n)))
def test_nothing_below_the_stages_takes_the_config_dict(name):
    """No function of a module below the configuration layer takes a config (or a section of
    one) as a parameter, and none reads the schema's defaults (imports ``uastpr.schema``'s
    loader): the typed objects of :mod:`uastpr.settings` carry every value down."""
    short = name.removeprefix("uastpr.")
    if short in RAW_CONFIG_ALLOWED:
        pytest.skip(RAW_CONFIG_ALLOWED[short])
    tree = ast.parse(MODULES[name].read_text())
    params = [f"{node.name}({a.arg})" for node in ast.walk(tree)
              if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
              for a in node.args.args + node.args.kwonlyargs + node.args.posonlyargs if a.arg in CONFIG_PARAMS]
    assert params == [], f"{name} takes a config dict: {params}"
    sections = [f"line {node.lineno}: [{node.slice.value!r}]" for node in ast.walk(tree)
                if isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Load)
                and isinstance(node.slice, ast.Constant) and node.slice.value in CONFIG_SECTIONS]
    assert sections == [], f"{name} reads a config section: {sections}"
    loaders = [alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
               and node.module.endswith("schema") for alias in node.names if alias.name in ("load_schema",)]
    assert loaders == [], f"{name} reads the schema: {loaders}"
