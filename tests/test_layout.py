"""The package's shape: layers import one way, no cycles (also through function-level imports), small
modules, and the pure layers load neither fmpy nor scipy's integrators."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

import pneucosim
import pneucosim.fmu_src

SRC = Path(pneucosim.__file__).resolve().parent
FMU_SRC = Path(pneucosim.fmu_src.__file__).resolve().parent  # installed from the top-level fmu_src/
# config -> fmi | builtin -> cosim -> export -> sweeps -> analysis -> api -> cli (fmi hosts FMUs, builtin
# produces the built-in ones: neither imports the other); errors, files, figures and the toolchain are below
# every layer; the package's face (__init__, which loads api on first use) stands beside api
LAYERS = {"config": 1, "fmi": 2, "builtin": 2, "cosim": 3, "export": 3.5, "sweeps": 4, "analysis": 5, "api": 6,
          "cli": 7, "__main__": 8}
BASE, FACE = 0, 6


def modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the installed package (fmu_src is pneucosim.fmu_src)."""
    out = {}
    for path in sorted(SRC.rglob("*.py")) + sorted(FMU_SRC.glob("*.py")):
        parts = path.relative_to(SRC).with_suffix("").parts if path.is_relative_to(SRC) else \
            ("fmu_src", *path.relative_to(FMU_SRC).with_suffix("").parts)
        name = ".".join(("pneucosim", *parts))
        out[name.removesuffix(".__init__")] = path
    return out


def imports(name: str, path: Path) -> set[str]:
    """Every pneucosim module that `name` imports, at any depth of its code."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            if base.startswith("pneucosim"):  # `from pkg import module` imports the module
                subs = {f"{base}.{alias.name}" for alias in node.names} & set(modules())
                found.update(subs if len(subs) == len(node.names) else subs | {base})
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("pneucosim"))
    known = modules()
    return {m for m in found if m in known and m != name}


def rank(name: str) -> int:
    parts = name.split(".")
    return LAYERS.get(parts[1], BASE) if len(parts) > 1 else FACE


def test_imports_run_one_way_between_layers():
    wrong = [(m, dep) for m, path in modules().items() for dep in imports(m, path) if rank(dep) > rank(m)]
    assert not wrong, f"{wrong}: imports against the layer order config -> fmi | builtin -> cosim -> export -> sweeps -> analysis -> api -> cli"


def test_hosting_and_producing_fmus_stay_apart():
    """fmi/ hosts any FMU, builtin/ produces the built-in ones: neither imports the other."""
    def top(m):
        return m.split(".")[1] if m.count(".") else m
    crossing = [(m, dep) for m, path in modules().items() for dep in imports(m, path)
                if {top(m), top(dep)} == {"fmi", "builtin"}]
    assert not crossing, crossing


def test_every_package_is_in_the_wheel():
    """pyproject.toml lists every package of src/pneucosim (setuptools' explicit list: a package left out
    is missing from a wheel, while an editable install hides it)."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    listed = set(tomllib.loads((SRC.parent.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(("pneucosim", *p.parent.relative_to(SRC).parts)) for p in SRC.rglob("__init__.py")
             if "__pycache__" not in p.parts and p.parent != FMU_SRC and not p.is_relative_to(FMU_SRC)}
    assert found - {"pneucosim.fmu_src", "pneucosim.schemas"} <= listed, sorted(found - listed)


def test_no_import_cycle_also_through_function_level_imports():
    graph = {m: imports(m, path) for m, path in modules().items()}
    state = {}

    def visit(m, trail):
        state[m] = "open"
        for dep in graph[m]:
            if state.get(dep) == "open":
                pytest.fail(f"import cycle: {' -> '.join(trail[trail.index(dep):] + [dep])}")
            if dep not in state:
                visit(dep, trail + [dep])
        state[m] = "done"

    for m in graph:
        if m not in state:
            visit(m, [m])


FUNCTION_LINES = 80  # a function reads on one screen (cli._parser, the option table, is the longest)
MODULE_LINES = 400  # a guideline: a module past it must be listed here with the reason it stays whole
LONG_MODULES = {}  # module -> why it is one concept


def test_short_functions_modules_of_one_concept_and_a_short_top_level():
    """Sizes that serve the reader: every function under FUNCTION_LINES; a module past MODULE_LINES only
    when it is listed with its reason (code is never moved only to meet a number)."""
    long = {}
    for m, path in modules().items():
        tree = ast.parse(path.read_text())
        long.update({f"{m}.{f.name}": f.end_lineno - f.lineno + 1 for f in ast.walk(tree)
                     if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                     and f.end_lineno - f.lineno + 1 > FUNCTION_LINES})
    assert not long, long
    sizes = {m: len(p.read_text().splitlines()) for m, p in modules().items()}
    assert not {m: n for m, n in sizes.items() if n > MODULE_LINES and m not in LONG_MODULES}
    top = list(SRC.glob("*.py"))
    assert len(top) <= 8, sorted(p.name for p in top)


THEORY = sorted(m for m in modules() if m.startswith("pneucosim.analysis.theory"))


def test_the_theory_is_apart_from_the_studies():
    """analysis/theory/ derives what the sampled loop does without running it; analysis/studies/ runs
    co-simulations and the reference: the studies use the theory, never the other way round."""
    assert "pneucosim.analysis.theory.theory" in THEORY and len(THEORY) >= 8
    wrong = [(m, dep) for m in THEORY for dep in imports(m, modules()[m]) if dep.startswith("pneucosim.analysis.studies")]
    assert not wrong, wrong
    assert set(modules()) & {f"pneucosim.analysis.{n}" for n in ("theory", "studies")} == \
        {"pneucosim.analysis.theory", "pneucosim.analysis.studies"}
    loose = [m for m in modules() if m.count(".") == 2 and m.startswith("pneucosim.analysis.")
             and m.split(".")[2] not in ("theory", "studies")]
    assert not loose, f"{loose}: analysis/ holds its two folders only"


@pytest.mark.parametrize("module", sorted({"pneucosim.analysis.theory.theory", "pneucosim.cosim.metrics", *THEORY}))
def test_pure_layers_import_without_fmpy_or_scipy_integrators(module):
    code = (f"import sys, {module}, pneucosim; "
            "bad = [m for m in ('fmpy', 'scipy.integrate', 'matplotlib') if m in sys.modules]; "
            "assert not bad, bad")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


TESTS = Path(__file__).resolve().parent


def test_the_tests_keep_their_helpers_in_support_and_import_no_test_module():
    """tests/ holds the test modules and conftest.py (the shared fixtures); helpers, data and C sources
    are in tests/support/. No module imports a test module or conftest: what two tests share is a
    support module or a fixture."""
    top = sorted(p.name for p in TESTS.glob("*.py"))
    assert all(n.startswith("test_") or n == "conftest.py" for n in top), top
    folders = sorted(p.name for p in TESTS.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert folders == ["support"], folders
    wrong = []
    for path in sorted(TESTS.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            else:
                continue
            wrong += [(path.relative_to(TESTS).as_posix(), n) for n in names
                      if n.split(".")[0].startswith("test_") or n.split(".")[0] == "conftest"]
    assert not wrong, wrong
