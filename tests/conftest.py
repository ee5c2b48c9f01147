"""Shared fixtures: the built-in FMUs are built once per test session into a temporary folder; the C
host is compiled once. Constants and helpers are in support/ (support.paths: ROOT, SCENARIOS, PAPER_RAW)."""
import copy
import sys

import pytest

from pneucosim.builtin import build as fmus, kinds
from support.paths import PAPER_RAW

@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder holding freshly built PneumaticCylinder.fmu and SlidingModeController.fmu."""
    out = tmp_path_factory.mktemp("fmus")
    kinds.build_all(out, kind="python", force=True)
    return out


@pytest.fixture(scope="session")
def native_fmu_dir(tmp_path_factory):
    """A folder holding freshly built native (C) FMUs of the three built-in models."""
    out = tmp_path_factory.mktemp("native_fmus")
    kinds.build_all(out, kind="native", force=True)
    return out


@pytest.fixture(scope="session")
def native3_fmu_dir(tmp_path_factory):
    """A folder holding freshly built native FMI 3.0 FMUs of the three built-in models."""
    out = tmp_path_factory.mktemp("native3_fmus")
    kinds.build_all(out, kind="native", force=True, fmi=3)
    return out


@pytest.fixture(autouse=True)
def _fmu_dir_env(request, monkeypatch):
    """Point on-demand builds at the session folder, so no test builds into the work tree."""
    if "fmu_dir" in request.fixturenames or request.node.get_closest_marker("integration"):
        monkeypatch.setenv("PNEUCOSIM_FMU_DIR", str(request.getfixturevalue("fmu_dir")))


@pytest.fixture(scope="session")
def wine_env(tmp_path_factory):
    """The environment of the wine runs: one WINEPREFIX for the session (a fresh one takes 7-10 s)."""
    folder = tmp_path_factory.mktemp("wine")
    return {"WINEPREFIX": str(folder / "prefix"), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml=",
            "HOME": str(folder), "PATH": "/usr/bin:/bin"}


@pytest.fixture
def paper_raw():
    """A fresh copy of a small paper scenario as plain data."""
    return copy.deepcopy(PAPER_RAW)


@pytest.fixture(scope="session")
def slave_classes():
    """The FMU classes imported straight from fmu_src (no build), as PythonFMU's own tests do."""
    sys.path.insert(0, str(fmus.FMU_SRC))
    try:
        from pneumatic_cylinder import PneumaticCylinder
        from sliding_mode_controller import SlidingModeController
    finally:
        sys.path.remove(str(fmus.FMU_SRC))
    return PneumaticCylinder, SlidingModeController


@pytest.fixture(scope="session")
def host(tmp_path_factory):
    """The plain C FMI host (support/c_host/host.c), compiled into a temporary folder."""
    from support.host import compile_host
    return compile_host(tmp_path_factory.mktemp("c_host"))


@pytest.fixture(scope="session")
def unzipped(fmu_dir, tmp_path_factory):
    """name -> (host arguments DIR ID GUID, {variable: value reference}) of each unzipped pythonfmu FMU
    (the C host's arguments; a test that writes into an FMU's folder copies it first)."""
    from support.host import unzip_each
    return unzip_each(fmu_dir, tmp_path_factory)


@pytest.fixture(scope="session")
def stopper(tmp_path_factory):
    """support/py_fmu/stopper.py built by pythonfmu alone (its binary is pythonfmu's, with no loader): a
    slave whose do_step returns False at stop_at."""
    from pythonfmu.builder import FmuBuilder

    from support.paths import PY_FMU
    return FmuBuilder.build_FMU(PY_FMU / "stopper.py", dest=tmp_path_factory.mktemp("stopper"))
