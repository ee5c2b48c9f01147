"""The native FMUs in hosts that no Python is part of: the plain C host (tests/support/c_host/host.c) under an
empty environment on Linux, and the same host cross-compiled with mingw-w64 running the win64 DLLs
under wine. (Ecos runs them in tests/test_ecos.py, fmpy in tests/test_native_fmus.py.)"""
import os
import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest

from pneucosim.builtin import build as fmus, standalone
from support.paths import C_HOST
from support.host import CC, STEPS, coupled_args, pneucosim_trace, run_host, unzip_each

pytestmark = pytest.mark.integration
HEADERS = Path(fmpy.__file__).parent / "c-code"
WINE = next((w for w in (shutil.which("wine64"), "/usr/lib/wine/wine64", shutil.which("wine"))
            if w and os.access(w, os.X_OK)), None)


@pytest.fixture(scope="module")
def native_unzipped(native_fmu_dir, tmp_path_factory):
    """name -> (host arguments DIR ID GUID, {variable: value reference}) of each unzipped native FMU."""
    return unzip_each(native_fmu_dir, tmp_path_factory, "native_")


def rows(stdout):
    return [[float(x) for x in line.split()] for line in stdout.splitlines()]


@pytest.fixture(scope="module")
def linux_trace(host, native_unzipped):
    proc = run_host(host, "coupled", *coupled_args(native_unzipped))
    assert proc.returncode == 0, proc.stderr
    return rows(proc.stdout)


@pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
def test_the_coupled_loop_in_c_under_env_i_matches_pneucosim(linux_trace, native_fmu_dir, tmp_path):
    ours = pneucosim_trace(native_fmu_dir, tmp_path)
    assert len(linux_trace) == len(ours) == STEPS + 1
    for (t, y, u), (t_ref, y_ref, u_ref) in zip(linux_trace, ours):
        assert abs(t - t_ref) <= 1e-12 and abs(y - y_ref) <= 1e-12 and abs(u - u_ref) <= 1e-12
    assert max(abs(row[1]) for row in linux_trace) > 0.5


@pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
def test_instantiate_and_free_each_native_fmu_1000_times(host, native_unzipped):
    proc = run_host(host, "cycle", 1000, 10, *(arg for name in fmus.BUILTIN for arg in native_unzipped[name][0]))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "cycled 1000"


@pytest.mark.skipif(standalone.mingw() is None or WINE is None, reason="needs mingw-w64 and wine64")
def test_the_win64_binaries_under_wine_give_the_linux_trace(native_unzipped, linux_trace, wine_env, tmp_path):
    exe = tmp_path / "host.exe"
    built = subprocess.run([standalone.mingw(), "-O2", "-Wall", f"-I{HEADERS}", "-o", str(exe),
                            str(C_HOST / "host.c")], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    args = coupled_args({name: (["Z:" + spec[0].replace("/", "\\"), *spec[1:]], vrs)
                         for name, (spec, vrs) in native_unzipped.items()})
    proc = subprocess.run([WINE, str(exe), "coupled", *map(str, args)], env=wine_env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    windows = rows(proc.stdout)
    assert len(windows) == len(linux_trace) == STEPS + 1
    worst = max(abs(a - b) for row, ref in zip(windows, linux_trace) for a, b in zip(row, ref))
    assert worst <= 1e-9, f"max |win64 - linux64| = {worst:.3g}"
