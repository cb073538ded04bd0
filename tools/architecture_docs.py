#!/usr/bin/env python
"""Write the generated parts of docs/architecture.md from the workflow itself:
`python tools/architecture_docs.py` (tests check they are current).

Four blocks, each between its marker comments: the config key lists of the jobs
(`uastpr.stages.keys`, with the rules whose params name each), the table of rules per rule file
(read from `workflow/rules/*.smk`, `use rule` derivations included), the package's modules by
layer (each subpackage's and module's own docstring, first sentence) and the default target's
rule graph as Mermaid (Snakemake's own `--rulegraph mermaid-js`, its nodes named by rule and
sorted).
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "architecture.md"

ANY_RULE = re.compile(r"^(?:(?:rule|checkpoint)\s+(\w+)\s*:|use rule (\w+) as (\w+))", re.M)


def rules_table() -> str:
    lines = ["| rule file | rules (script `scripts/<rule>.py`, function `uastpr.stages.<stage>.<rule>`; "
             "a derived rule names the rule it reuses) |", "|---|---|"]
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        names = []
        for m in ANY_RULE.finditer(smk.read_text()):
            if m.group(1):
                names.append(f"`{m.group(1)}`")
            else:
                names.append(f"`{m.group(3)}` (= `{m.group(2)}`)")
        if names:
            lines.append(f"| `workflow/rules/{smk.name}` | {', '.join(names)} |")
    return "\n".join(lines) + "\n"


PACKAGE = REPO / "src" / "uastpr"
#: The subpackages bottom up, as ``tests/test_layers.py`` orders them (the plumbing first).
LAYER_ORDER = ("physics", "inputs", "risk", "planning", "studies", "outputs", "stages")


def _summary(path: Path) -> str:
    """The first sentence of a module's docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    # a sentence ends at a full stop before a capital, not at "et al." or "e.g."
    first = re.split(r"(?<!\bal)(?<!\be\.g)(?<!\bi\.e)\.\s+(?=[A-Z])", first)[0].rstrip(".") + "."
    first = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", first).replace("``", "`")
    return first.replace("|", "\\|")


def modules_table() -> str:
    lines = ["| layer | module | what it holds |", "|---|---|---|"]
    top = sorted(p for p in PACKAGE.glob("*.py") if p.name != "__init__.py")
    for p in top:
        lines.append(f"| plumbing and configuration | `uastpr.{p.stem}` | {_summary(p)} |")
    for sub in LAYER_ORDER:
        init = PACKAGE / sub / "__init__.py"
        lines.append(f"| **{sub}** | `uastpr.{sub}` | {_summary(init)} |")
        for p in sorted((PACKAGE / sub).glob("*.py")):
            if p.name != "__init__.py":
                lines.append(f"| {sub} | `uastpr.{sub}.{p.stem}` | {_summary(p)} |")
    return "\n".join(lines) + "\n"


def rule_graph() -> str:
    """The default target's rule graph, as Snakemake draws it in an empty directory."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    snakemake = Path(sys.executable).with_name("snakemake")
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([str(snakemake), "--rulegraph", "mermaid-js", "-d", tmp, "--quiet", "all"],
                             cwd=REPO, env=env, capture_output=True, text=True, check=True).stdout
    # Snakemake numbers the nodes in an order that varies from run to run: name them by their rule
    # and sort, so that the block is the same on every run.
    names = dict(re.findall(r"^\s*(id\d+)\[(\w+)\]", out, re.M))
    edges = sorted({(names[a], names[b]) for a, b in re.findall(r"^\s*(id\d+) --> (id\d+)", out, re.M)})
    lines = ["flowchart TB"] + [f"    {n}" for n in sorted(names.values())] + [f"    {a} --> {b}" for a, b in edges]
    return "```mermaid\n" + "\n".join(lines) + "\n```\n"


KEYS = REPO / "src" / "uastpr" / "stages" / "keys.py"


def keys_table() -> str:
    """Each key list of ``uastpr.stages.keys``: what it is for, the rules whose params name it and
    its config keys."""
    tree = ast.parse(KEYS.read_text())
    comments = {}
    for k, line in enumerate(KEYS.read_text().splitlines(), start=1):
        if line.startswith("#:"):
            comments[k + 1] = line[2:].strip().replace("``", "`")
    segments, alias = [], {}  # (rule name, text of its block) over every rule file; imported as
    for smk in sorted((REPO / "workflow" / "rules").rglob("*.smk")):
        text = smk.read_text()
        alias.update(re.findall(r"import (\w+) as (\w+)", text))
        heads = list(ANY_RULE.finditer(text))
        for i, m in enumerate(heads):
            end = heads[i + 1].start() if i + 1 < len(heads) else len(text)
            segments.append((m.group(1) or m.group(3), text[m.start():end]))
    lines = ["| key list | for | rules whose params name it | config keys |", "|---|---|---|---|"]
    for node in tree.body:
        if not isinstance(node, ast.Assign):
            continue
        name = node.targets[0].id
        keys = ast.literal_eval(node.value)
        names = {name, alias.get(name, name)}
        rules = sorted({r for r, body in segments if any(re.search(rf"\b{n}\b", body) for n in names)})
        lines.append(f"| `{name}` | {comments.get(node.lineno, '')} | {', '.join(f'`{r}`' for r in rules) or '—'} | "
                     f"{', '.join(f'`{k}`' for k in keys)} |")
    return "\n".join(lines) + "\n"


BLOCKS = {"keys table": keys_table, "rules table": rules_table, "modules table": modules_table,
          "rule graph": rule_graph}


def _markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}: generated by tools/architecture_docs.py, do not edit -->\n",
            f"<!-- end of {name} -->\n")


def render(text: str | None = None) -> str:
    text = DOC.read_text() if text is None else text
    for name, make in BLOCKS.items():
        start, end = _markers(name)
        head, sep, rest = text.partition(start)
        if not sep:
            raise SystemExit(f"{DOC}: marker {start.strip()!r} not found")
        _, sep2, tail = rest.partition(end)
        if not sep2:
            raise SystemExit(f"{DOC}: marker {end.strip()!r} not found")
        text = head + start + make() + end + tail
    return text


if __name__ == "__main__":
    DOC.write_text(render())
