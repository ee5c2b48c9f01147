"""The standalone FMUs in a plain C FMI host (tests/c_host/host.c) under a clean environment.

The host is compiled here with the system C compiler against fmpy's bundled FMI 2.0 headers and
run with env={} (no PATH, no PYTHONHOME): the FMUs must find their Python by themselves.
"""
import ctypes
import json
import shutil
import subprocess
import warnings
import zipfile
from pathlib import Path

import fmpy
import pytest
import yaml
from fmpy import read_model_description

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.errors import BuildError
from pneucosim.fmi import build as fmus
from pneucosim.fmi import standalone

pytestmark = pytest.mark.integration
CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
HOST_SRC = Path(__file__).parent / "c_host" / "host.c"
QUICKSTART = Path(__file__).resolve().parent.parent / "scenarios" / "quickstart.yaml"
H, STEPS, DELTA = 1e-3, 1000, 25.0


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """The C host, compiled into a temporary folder."""
    exe = tmp_path_factory.mktemp("c_host") / "host"
    headers = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run([CC, "-std=c99", "-O2", "-Wall", f"-I{headers}", "-o", str(exe),
                           str(HOST_SRC), "-ldl", "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.fixture(scope="module")
def unzipped(fmu_dir, tmp_path_factory):
    """name -> (host arguments DIR ID GUID, {variable: value reference}) of each unzipped FMU."""
    out = {}
    for name in fmus.BUILTIN:
        folder = tmp_path_factory.mktemp(name)
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            z.extractall(folder)
        md = read_model_description(str(folder))
        out[name] = ([str(folder), md.coSimulation.modelIdentifier, md.guid],
                     {v.name: str(v.valueReference) for v in md.modelVariables})
    return out


def run_host(host, *args):
    """Run the host with an empty environment; returns the completed process."""
    return subprocess.run([str(host), *map(str, args)], env={}, capture_output=True, text=True, timeout=300)


def coupled_args(unzipped):
    ctrl, cv = unzipped["SlidingModeController"]
    plant, pv = unzipped["PneumaticCylinder"]
    return [STEPS, H, DELTA, *ctrl, *(cv[n] for n in ("y", "v", "r", "u", "delta")),
            *plant, *(pv[n] for n in ("u", "y", "v"))]


def pneucosim_trace(fmu_dir, out_dir):
    """(time, y, u) columns of pneucosim's own Gauss-Seidel run of the same case."""
    raw = yaml.safe_load(QUICKSTART.read_text())
    raw["master"].update(stop_time=STEPS * H, step=H)
    raw["fmus"]["controller"]["parameters"] = {"delta": DELTA, "law": "sat"}
    raw["fmus"]["plant"]["parameters"] = {}  # the C host sets no plant parameter either
    raw["output"] = {"interval": H, "variables": ["plant.y", "controller.u"]}
    raw["metrics"] = None
    runner.run(scenario.parse(raw), out_dir, plot=False, fmu_dir=fmu_dir)
    names, data = read_trace(out_dir / "trace.csv")
    assert names == ["time", "plant.y", "controller.u"]
    return data


@needs_cc
def test_coupled_loop_in_c_under_env_i_matches_pneucosim(host, unzipped, fmu_dir, tmp_path):
    proc = run_host(host, "coupled", *coupled_args(unzipped))
    assert proc.returncode == 0, proc.stderr
    c_trace = [[float(x) for x in line.split()] for line in proc.stdout.splitlines()]
    ours = pneucosim_trace(fmu_dir, tmp_path)
    assert len(c_trace) == len(ours) == STEPS + 1
    for (t, y, u), (t_ref, y_ref, u_ref) in zip(c_trace, ours):
        assert abs(t - t_ref) <= 1e-12 and abs(y - y_ref) <= 1e-9 and abs(u - u_ref) <= 1e-9
    assert max(abs(row[1]) for row in c_trace) > 0.5  # the loop really tracked r = sin(0.5*pi*t)


@needs_cc
def test_second_fmu_in_a_c_process_reuses_the_interpreter(host, unzipped):
    proc = run_host(host, "coupled", 2, H, DELTA, *coupled_args(unzipped)[3:])
    assert proc.returncode == 0, proc.stderr
    python = [line.split() for line in proc.stderr.splitlines() if line.startswith("python ")]
    assert [p[1] for p in python] == ["SlidingModeController:", "PneumaticCylinder:"]
    assert python[0][2:6] == python[1][2:6]  # the same Py_IsInitialized in the same libpython
    assert python[0][-1] == "initialized=0" and python[1][-1] == "initialized=1"
    home = standalone.build_python().home
    assert f"pythonhome SlidingModeController: {home}" in proc.stderr


@needs_cc
def test_instantiate_and_free_each_fmu_100_times_in_one_process(host, unzipped):
    specs = [arg for name in fmus.BUILTIN for arg in unzipped[name][0]]
    proc = run_host(host, "cycle", 100, 5, *specs)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "cycled 100"


def test_build_adds_the_shim_and_is_tied_to_this_python(fmu_dir):
    for name in fmus.BUILTIN:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            assert f"binaries/linux64/{standalone.SHIM_NAME}" in z.namelist()
        stamp = json.loads((fmu_dir / f"{name}.fmu.json").read_text())
        assert stamp["standalone"] and stamp["python"]["home"] == standalone.build_python().home


def test_shim_is_a_no_op_in_a_python_host(fmu_dir, tmp_path):
    libc = ctypes.CDLL(None)
    libc.getenv.restype = ctypes.c_char_p
    before = libc.getenv(b"PYTHONHOME")
    pneucosim_trace(fmu_dir, tmp_path)  # loads both standalone FMUs through fmpy
    assert libc.getenv(b"PYTHONHOME") == before


def test_missing_compiler_is_one_clear_line(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(BuildError, match="C compiler") as info:
        standalone.compiler()
    assert "\n" not in str(info.value) and "standalone=False" in str(info.value)


def test_python_without_shared_libpython_is_one_clear_line(monkeypatch):
    real = standalone.sysconfig.get_config_var
    monkeypatch.setattr(standalone.sysconfig, "get_config_var",
                        lambda key: 0 if key == "Py_ENABLE_SHARED" else real(key))
    with pytest.raises(BuildError, match="shared libpython.*--enable-shared") as info:
        standalone.build_python()
    assert "\n" not in str(info.value)


def test_on_demand_build_falls_back_to_python_only_with_a_warning(tmp_path, monkeypatch):
    def missing():
        raise BuildError("standalone FMU needs a C compiler (cc/gcc not found)")
    monkeypatch.setattr(standalone, "check", missing)
    with pytest.warns(UserWarning, match="Python hosts only: .*C compiler"):
        path = fmus.ensure_built("PneumaticCylinder", tmp_path)
    with zipfile.ZipFile(path) as z:
        assert f"binaries/linux64/{standalone.SHIM_NAME}" not in z.namelist()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert fmus.ensure_built("PneumaticCylinder", tmp_path) == path  # reused, no new warning
    with pytest.raises(BuildError, match="C compiler"):
        fmus.build("PneumaticCylinder", tmp_path, standalone=True)  # explicit: no fallback
