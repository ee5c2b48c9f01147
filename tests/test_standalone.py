"""The standalone FMUs in a plain C FMI host (tests/support/c_host/host.c) under a clean environment.

The host is compiled here with the system C compiler against fmpy's bundled FMI 2.0 headers and
run with env={} (no PATH, no PYTHONHOME): the FMUs' loaders must find a Python by themselves (here
the build interpreter, recorded in the FMU; tests/test_portable.py hides it and chooses others).
"""
import ctypes
import json
import shutil
import warnings
import zipfile
from pathlib import Path

import pytest

from pneucosim.errors import BuildError
from pneucosim.builtin import build as fmus
from pneucosim.builtin import standalone
from support.host import STEPS, H, DELTA, coupled_args, logged_python, needs_cc, pneucosim_trace, run_host

pytestmark = pytest.mark.integration


@needs_cc
def test_coupled_loop_in_c_under_env_i_matches_pneucosim(host, unzipped, fmu_dir, tmp_path):
    proc = run_host(host, "coupled", *coupled_args(unzipped))
    assert proc.returncode == 0, proc.stderr
    c_trace = [[float(x) for x in line.split()] for line in proc.stdout.splitlines()]
    ours = pneucosim_trace(fmu_dir, tmp_path)
    assert len(c_trace) == len(ours) == STEPS + 1
    for (t, y, u), (t_ref, y_ref, u_ref) in zip(c_trace, ours):
        assert abs(t - t_ref) <= 1e-12 and abs(y - y_ref) <= 1e-12 and abs(u - u_ref) <= 1e-12
    assert max(abs(row[1]) for row in c_trace) > 0.5  # the loop really tracked r = sin(0.5*pi*t)


@needs_cc
def test_second_fmu_in_a_c_process_reuses_the_interpreter(host, unzipped):
    proc = run_host(host, "coupled", 2, H, DELTA, *coupled_args(unzipped)[3:])
    assert proc.returncode == 0, proc.stderr
    python = {tuple(line.split()[1:3]): line.split()[3:] for line in proc.stderr.splitlines()
              if line.startswith("python ")}
    assert python[("SlidingModeController", "before:")] == ["absent"]  # no libpython before the first FMU
    after = python[("SlidingModeController", "after:")]
    assert after[-1] == "initialized=1"
    assert python[("PneumaticCylinder", "before:")] == after  # the same Py_IsInitialized in the same libpython
    assert python[("PneumaticCylinder", "after:")] == after
    build = standalone.build_python()
    logged = logged_python(proc.stderr)
    assert logged["SlidingModeController"] == (f"pneucosim: Python {build.version} from the build interpreter "
                                               f"{build.executable}: {build.libpython}, PYTHONHOME={build.home}")
    assert logged["PneumaticCylinder"] == (f"pneucosim: Python: the Python already running in this process "
                                           f"({build.libpython})")
    # PYTHONHOME was set for the interpreter's start only: the host's environment is as it was
    assert "pythonhome SlidingModeController after: (unset)" in proc.stderr


@needs_cc
def test_instantiate_and_free_each_fmu_100_times_in_one_process(host, unzipped):
    specs = [arg for name in fmus.BUILTIN for arg in unzipped[name][0]]
    proc = run_host(host, "cycle", 100, 5, *specs)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "cycled 100"


def test_build_ships_the_loader_beside_pythonfmus_binary_and_is_not_tied_to_this_python(fmu_dir):
    import pythonfmu

    real = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
            / "libpythonfmu-export.so").read_bytes()
    for name in fmus.BUILTIN:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            assert z.read(f"binaries/linux64/{name}.pythonfmu.so") == real  # unchanged
            loader = z.read(f"binaries/linux64/{name}.so")
            assert loader[:4] == b"\x7fELF" and loader != real  # the loader (tests/test_portable.py)
            assert b"# Which Python runs this FMU" in z.read("resources/python.txt")
            assert f"libpython={standalone.build_python().libpython}" in \
                z.read("resources/pneucosim_build_python.txt").decode()
        stamp = json.loads((fmu_dir / f"{name}.fmu.json").read_text())
        assert stamp["standalone"] and stamp["build_python"]["home"] == standalone.build_python().home
        # the build interpreter is information, not a dependency: another Python reuses the build
        other = dict(stamp, build_python={"home": "/elsewhere", "libpython": "/elsewhere/lib/libpython3.99.so"})
        assert fmus.is_current(other, fmus.BUILTIN[name], True)
        assert not fmus.is_current(dict(stamp, loader_hash="old"), fmus.BUILTIN[name], True)


def test_loader_changes_nothing_in_a_python_host(fmu_dir, tmp_path):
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


def test_build_python_without_shared_libpython_still_builds_standalone_without_a_record(monkeypatch, tmp_path):
    real = standalone.sysconfig.get_config_var
    monkeypatch.setattr(standalone.sysconfig, "get_config_var",
                        lambda key: "libpython3.11.a" if key in ("INSTSONAME", "LDLIBRARY") else real(key))
    assert standalone.build_python() is None  # the FMU then finds an interpreter on the target
    path = fmus.build("SignalSource", tmp_path, standalone=True)
    with zipfile.ZipFile(path) as z:
        assert "binaries/linux64/SignalSource.pythonfmu.so" in z.namelist()
        assert "resources/pneucosim_build_python.txt" not in z.namelist()
    assert json.loads((tmp_path / "SignalSource.fmu.json").read_text())["build_python"] is None


def test_on_demand_build_falls_back_to_python_only_with_a_warning(tmp_path, monkeypatch):
    def missing():
        raise BuildError("standalone FMU needs a C compiler (cc/gcc not found)")
    monkeypatch.setattr(standalone, "check", missing)
    with pytest.warns(UserWarning, match="Python hosts only: .*C compiler"):
        path = fmus.ensure_built("PneumaticCylinder", tmp_path)
    with zipfile.ZipFile(path) as z:
        assert "binaries/linux64/PneumaticCylinder.pythonfmu.so" not in z.namelist()  # pythonfmu's own binary
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert fmus.ensure_built("PneumaticCylinder", tmp_path) == path  # reused, no new warning
    with pytest.raises(BuildError, match="C compiler"):
        fmus.build("PneumaticCylinder", tmp_path, standalone=True)  # explicit: no fallback
