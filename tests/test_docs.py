"""The documentation: the generated FMU variable tables are current, the README is short, links resolve."""
import importlib.util
import re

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
