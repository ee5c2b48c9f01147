"""The package as a wheel: it carries everything a build on the user's machine needs (fmu_src/ with
the native FMUs' C sources, the loaders' and the helpers' C sources, the schemas), and, installed
into a fresh virtual environment outside the checkout, runs the quickstart (marked slow)."""
import json
import subprocess
import sys
import venv
import zipfile

import pytest

from support.paths import ROOT


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return next(out.glob("pneucosim-*.whl"))


def test_the_wheel_carries_the_sources_a_build_needs(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    wanted = {f"pneucosim/fmu_src/{p.relative_to(ROOT / 'fmu_src')}" for p in (ROOT / "fmu_src").rglob("*")
              if p.is_file() and p.suffix in (".py", ".c", ".h")}
    wanted |= {f"pneucosim/builtin/loader/{p.name}" for p in (ROOT / "src/pneucosim/builtin/loader").iterdir()}
    wanted |= {"pneucosim/cosim/kernel.c", "pneucosim/analysis/theory/recursion.c"}
    wanted |= {f"pneucosim/schemas/{p.name}" for p in (ROOT / "schemas").glob("*.json")}
    assert len(wanted) >= 30 and wanted <= names, sorted(wanted - names)


@pytest.mark.slow
def test_the_installed_wheel_runs_the_quickstart_outside_the_checkout(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    proc = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True,
                          timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    work = tmp_path / "work"
    work.mkdir()
    env = {"PATH": f"{env_dir / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path), "PNEUCOSIM_CACHE": str(tmp_path / "cache")}
    proc = subprocess.run([str(env_dir / "bin" / "pneucosim"), "run", str(ROOT / "scenarios" / "quickstart.yaml")],
                          cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    manifest = json.loads((work / "results" / "quickstart" / "manifest.json").read_text())
    assert manifest["status"] == "ok" and {f["kind"] for f in manifest["fmus"].values()} == {"native"}
    assert str(ROOT) not in json.dumps(manifest["fmus"])  # built from the installed package, not the checkout
    assert sorted(p.name for p in work.iterdir()) == ["results"]
