"""The documentation: the generated FMU variable tables are current, the README is short, links resolve."""
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README_LIMIT = 15_000
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _load_generator():
    spec = importlib.util.spec_from_file_location("fmu_variables", DOCS / "fmu_variables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.integration
def test_fmu_variable_tables_are_current(fmu_dir):
    gen = _load_generator()
    expected = gen.render([fmu_dir / f"{name}.fmu" for name in gen.FMUS])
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
