"""The documentation: the generated FMU variable tables are current, the README is short, links resolve,
and the file paths that code comments and docstrings cite exist."""
import ast
import importlib.util
import io
import re
import tokenize
from pathlib import Path

import pytest

from support.paths import ROOT

DOCS = ROOT / "docs"
README_LIMIT = 15_000
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _load_generator():
    spec = importlib.util.spec_from_file_location("fmu_variables", DOCS / "fmu_variables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.integration
def test_fmu_variable_tables_are_current(fmu_dir, native3_fmu_dir):
    gen = _load_generator()
    expected = gen.render([fmu_dir / f"{name}.fmu" for name in gen.FMUS],
                          [native3_fmu_dir / f"{name}.fmu" for name in gen.FMUS])
    committed = (DOCS / "fmu-variables.md").read_text(encoding="utf-8")
    assert committed == expected, "docs/fmu-variables.md is stale: run python docs/fmu_variables.py"


def test_readme_is_short():
    size = len((ROOT / "README.md").read_text(encoding="utf-8"))
    assert size <= README_LIMIT, f"README.md has {size} characters, at most {README_LIMIT}"


def _markdown_files():
    return [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped (letters of any script,
    digits, `_` and `-` kept), each space a hyphen."""
    text = re.sub(r"[`*]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    """The anchors of a markdown file's headings; a repeated slug gets -1, -2, ... as on GitHub."""
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    seen: dict[str, int] = {}
    for heading in re.findall(r"^#{1,6} +(.+?) *#* *$", text, re.M):
        slug = _slug(heading)
        seen[slug] = seen.get(slug, -1) + 1
        yield slug if seen[slug] == 0 else f"{slug}-{seen[slug]}"


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(path):
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)  # code is not links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http(s), mailto: and anchors
        file = target.split("#", 1)[0]
        if not (path.parent / file).exists():
            broken.append(target)
    assert not broken, f"{path.name}: links to missing files: {broken}"


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_anchors_of_links_exist(path):
    """A link `page.md#anchor` (or `#anchor` on the same page) names a heading of that page."""
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or "#" not in target:
            continue
        file, anchor = target.split("#", 1)
        page = (path.parent / file) if file else path
        if page.suffix == ".md" and page.exists() and anchor not in set(_anchors(page)):
            broken.append(target)
    assert not broken, f"{path.name}: links to missing headings: {broken}"


# --- file paths cited in code comments and docstrings -----------------------------------------------------
# A cited path is a word with at least one folder and a file suffix, e.g. `config/checks.py`,
# `analysis/theory/deadtime.py`, `docs/theory.md`, `fmu_src/c/guard.c` (a bare file name is not checked: it
# is as often an output file, report.md, as a module). It resolves if it exists relative to the citing
# file's folder or any folder above it up to the repository root, or to src/, src/pneucosim/ or fmu_src/
# (how the code names its own files: by package path). A path whose first folder is no folder or file
# there names something outside this repository (inside an FMU archive, `resources/python.txt`; in a
# results folder, `out/metrics.json`; in another project, written with its name first as in
# `Reference-FMUs/src/cosimulation.c`) and is not checked.
CODE_FOLDERS = ("src", "fmu_src", "bench", "tests")
CITED = re.compile(r"(?<![\w./~<>{}*$@:-])((?:[\w.-]+/)+[\w.-]*\w\.(?:py|c|h|md|yaml|yml|json|toml|txt|png|xml|sh))"
                   r"(?![\w/<>{}*(])")
BASES = (ROOT / "src", ROOT / "src" / "pneucosim", ROOT / "fmu_src")


def _comments_and_docstrings(path: Path) -> str:
    source = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix != ".py":  # C: /* ... */ and // ..., string literals blanked first
        source = re.sub(r'"(?:\\.|[^"\\\n])*"', '""', source)
        return "\n".join(re.findall(r"/\*.*?\*/|//[^\n]*", source, re.S))
    parts = [t.string for t in tokenize.generate_tokens(io.StringIO(source).readline) if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            parts.append(ast.get_docstring(node, clean=False) or "")
    return "\n".join(parts)


def _code_files():
    return sorted(p for top in CODE_FOLDERS for p in (ROOT / top).rglob("*")
                  if p.suffix in (".py", ".c", ".h") and "__pycache__" not in p.parts)


def test_paths_cited_in_code_comments_exist():
    stale = []
    for path in _code_files():
        folders = [path.parent, *(a for a in path.parent.parents if a == ROOT or ROOT in a.parents), *BASES]
        for cited in CITED.findall(_comments_and_docstrings(path)):
            first = cited.split("/", 1)[0]
            if any((f / first).exists() for f in folders) and not any((f / cited).exists() for f in folders):
                stale.append(f"{path.relative_to(ROOT)}: {cited}")
    assert not stale, "comments or docstrings cite files that do not exist:\n" + "\n".join(stale)


@pytest.mark.parametrize("path", sorted(DOCS.glob("*.md")), ids=lambda p: p.name)
def test_each_page_says_first_who_it_is_for(path):
    """After its title (and a generated file's comment) a page's first line names its readers: "For ..."."""
    text = re.sub(r"<!--.*?-->", "", path.read_text(encoding="utf-8"), flags=re.S)
    first = next(line for line in text.splitlines()[1:] if line.strip())
    assert first.startswith("For "), f"{path.name} starts with {first[:60]!r}, not with the line saying who it is for"


def _variable_tables(path):
    """Header rows of markdown tables that list FMU variables (a causality and a variability column)."""
    return [line for line in path.read_text(encoding="utf-8").splitlines()
            if line.lstrip().startswith("|") and "causality" in line and "variability" in line]


def test_the_generated_file_holds_the_only_variable_tables():
    """docs/interop.md had a hand-written copy of the tables that went stale (no dead_time, the plant's
    y0 and v0 one value reference off); every other page links to fmu-variables.md instead."""
    holders = {p.name for p in _markdown_files() if _variable_tables(p)}
    assert holders == {"fmu-variables.md"}
    assert "[fmu-variables.md](fmu-variables.md)" in (DOCS / "interop.md").read_text(encoding="utf-8")


@pytest.mark.integration
def test_the_variable_tables_give_the_value_references_of_the_fmus(fmu_dir):
    """The vr column, read back from the generated file, against fmpy's reading of each built FMU."""
    from fmpy import read_model_description
    gen = _load_generator()
    text = (DOCS / "fmu-variables.md").read_text(encoding="utf-8")
    for name in gen.FMUS:
        section = text.split(f"## {name}\n", 1)[1].split("\n## ", 1)[0]
        rows = [line.strip().strip("|").split(" | ") for line in section.splitlines() if line.startswith("| `")]
        table = {cells[0].strip().strip("`"): int(cells[-1]) for cells in rows}
        md = read_model_description(str(fmu_dir / f"{name}.fmu"))
        assert table == {v.name: v.valueReference for v in md.modelVariables}
