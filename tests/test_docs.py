"""The documents stay true to the repository: the README is a user's guide whose first screen
gets a new user from nothing to the default run and the tests; every link and every file a
document names exists; a count a document states is the count the code has."""

from __future__ import annotations

import re
import subprocess
import unicodedata

import pytest

from conftest import REPO, load_tool

#: Lines of a terminal screen: the README's set-up commands must show within them.
FIRST_SCREEN_LINES = 40
#: The README is a guide, not a notebook ("at most about 300 lines").
README_MAX_LINES = 300

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
#: A repository path in backticks: starts at a top-level folder of the repository, no placeholder.
NAMED_PATH = re.compile(r"`((?:config|docs|src|tools|tests|scripts|workflow|resources|\.ci)/[^`\s]*)`")
PLACEHOLDER = re.compile(r"[<>*{}~\[\]]|\.\.\.|…|/X\.")  # scripts/X.py: a rule named X


def _documents() -> list[str]:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "*.md"],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    return sorted(f for f in files if (REPO / f).is_file() and not f.startswith("tests/data/"))


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading (lower case, punctuation dropped, spaces to '-')."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = "".join(c for c in text if c in " -" or unicodedata.category(c)[0] in "LN")
    return text.replace(" ", "-")


def _anchors(path) -> set[str]:
    return {github_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.*)$", path.read_text(), re.M)}


def test_the_slug_is_githubs():
    assert github_slug("Convergence: which digits the papers' tables can be stated to") == \
        "convergence-which-digits-the-papers-tables-can-be-stated-to"
    assert github_slug("Your own what-if: an experiment file") == "your-own-what-if-an-experiment-file"
    assert github_slug("SORA 2.5 beside the `TPR` indicators") == "sora-25-beside-the-tpr-indicators"


def test_the_readmes_first_screen_sets_up_runs_and_tests():
    lines = (REPO / "README.md").read_text().splitlines()
    screen = "\n".join(lines[:FIRST_SCREEN_LINES])
    assert re.search(r"^bash tools/run\.sh\b", screen, re.M), "the run command is not on the first screen"
    assert re.search(r"^bash tools/test\.sh\b", screen, re.M), "the test command is not on the first screen"
    # what the default run produces and how long it takes
    assert "results/" in screen and re.search(r"\d+ min", screen)
    # the two commands are the ones CI runs
    assert "bash tools/test.sh" in (REPO / ".ci" / "run").read_text()


def test_the_readme_is_a_guide_not_a_notebook():
    n = len((REPO / "README.md").read_text().splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines; move measured write-ups to docs/"


@pytest.mark.parametrize("doc", _documents())
def test_every_link_resolves(doc):
    path = REPO / doc
    broken = []
    for target in LINK.findall(path.read_text()):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading with that anchor")
    assert not broken, f"{doc}: {broken}"


@pytest.mark.parametrize("doc", _documents())
def test_every_named_file_exists(doc):
    missing = []
    for name in NAMED_PATH.findall((REPO / doc).read_text()):
        name = name.rstrip(".,:;)")
        if PLACEHOLDER.search(name):
            continue
        if not (REPO / name.split(":")[0]).exists():
            missing.append(name)
    assert not missing, f"{doc} names files that do not exist: {missing}"


def test_no_code_cites_a_missing_document():
    missing = []
    for py in sorted((REPO / "src").rglob("*.py")) + sorted((REPO / "tools").glob("*.py")):
        for name in re.findall(r"((?:docs|config)/[\w./-]+\.md)", py.read_text()):
            if not (REPO / name).exists():
                missing.append(f"{py.relative_to(REPO)}: {name}")
    assert not missing, missing


def test_the_mutation_count_the_documents_state_is_the_harness():
    mod = load_tool("mutants")
    stated = []
    for doc in _documents():
        stated += [(doc, int(n.replace(",", ""))) for n in
                   re.findall(r"([\d,]+) named one-line bugs", (REPO / doc).read_text())]
    assert stated, "no document states the harness's size"
    wrong = [(doc, n) for doc, n in stated if n != len(mod.MUTANTS)]
    assert not wrong, f"the harness has {len(mod.MUTANTS)} mutations; documents say {wrong}"


@pytest.mark.slow  # over 10 s (a Snakemake run, or every figure drawn): not the fast tier's
def test_the_architecture_tables_and_dag_are_generated_and_current():
    mod = load_tool("architecture_docs")
    text = (REPO / "docs" / "architecture.md").read_text()
    assert text == mod.render(text), "run: python tools/architecture_docs.py"
    # the generated graph is Snakemake's: it holds the default target's rules
    assert "sample_blom_demand" in mod.rule_graph() and "map_scenario" in mod.rule_graph()


def test_the_architecture_names_every_module_and_rule_file():
    text = (REPO / "docs" / "architecture.md").read_text()
    src = REPO / "src"
    modules = [".".join(p.relative_to(src).with_suffix("").parts) for p in (src / "uastpr").rglob("*.py")
               if p.name != "__init__.py" and "__pycache__" not in p.parts]
    modules += [p.parent.relative_to(src).as_posix().replace("/", ".") for p in (src / "uastpr").glob("*/__init__.py")]
    assert len(modules) > 60
    missing = [m for m in modules if f"`{m}`" not in text]
    missing += [p.name for p in (REPO / "workflow" / "rules").glob("*.smk") if p.name not in text]
    assert not missing, f"docs/architecture.md does not name {missing}"
