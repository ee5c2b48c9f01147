"""Valgrind memcheck over instantiate/step/free cycles of every built-in FMU of each kind (marker
`valgrind`: pytest -m valgrind): the native FMUs, FMI 2.0 and 3.0 (and FMI 2.0 Model Exchange where they
have it), 10,000 cycles each, and the pythonfmu
FMUs through pneucosim's loader. The host (tests/support/c_host/cycles.c) holds nothing but the FMU's binary,
so every error and every definitely lost block is the FMU's: none of either is allowed. The pythonfmu
kind's known items of CPython and of pythonfmu's own binary are suppressed, each with its reason
(tests/support/c_host/pythonfmu.supp); in the `valgrind` lane it runs PYTHON_CYCLES cycles, since each
costs an embedded interpreter's work under valgrind (about 0.1 s a cycle here, after about 6 s of the
interpreter's start). The same check over the full CYCLES (10,000) cycles of each pythonfmu FMU is its own
marker, `valgrind_long` (pytest -m valgrind_long; 18-42 min per FMU on a shared machine here), so
that `-m valgrind` stays a lane of minutes: the same host, cycles, valgrind options, suppressions and
assertions, only the number of cycles differs.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from pneucosim.builtin import exchange, native, standalone
from support.paths import C_HOST

CYCLES = 10_000
PYTHON_CYCLES = 20
HOST = C_HOST / "cycles.c"
SUPPRESSIONS = C_HOST / "pythonfmu.supp"
VALGRIND = shutil.which("valgrind")
LONG_TIMEOUT = 3 * 3600  # s: 10,000 pythonfmu cycles under memcheck on a shared machine
pytestmark = pytest.mark.skipif(VALGRIND is None, reason="needs valgrind (apt-get install valgrind)")


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("cycles") / "cycles"
    subprocess.run(standalone.compiler() + ["-O1", "-g", "-Wall", f"-I{standalone.fmi_headers()}", "-o", str(exe),
                                            str(HOST), "-ldl"], check=True)
    return exe


def memcheck(host, binary: Path, fmi: int | str, token: str, resources: Path, cycles: int, *options: str, env=None,
             timeout: float = 1800):
    proc = subprocess.run([VALGRIND, "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
                           *options, str(host), str(binary), str(fmi), token, resources.as_uri(), str(cycles)],
                          capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = re.search(r"ERROR SUMMARY: (\d+) errors", proc.stderr)
    assert summary and summary.group(1) == "0", proc.stderr[-3000:]
    lost = re.search(r"definitely lost: ([\d,]+) bytes", proc.stderr)
    assert lost is None or lost.group(1) == "0", proc.stderr[-3000:]


@pytest.mark.valgrind
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(native.MODEL_FILES))
def test_native_fmus_have_no_error_and_no_definite_leak(host, native_fmu_dir, native3_fmu_dir, tmp_path, fmi, name):
    zipfile.ZipFile((native_fmu_dir if fmi == 2 else native3_fmu_dir) / f"{name}.fmu").extractall(tmp_path)
    root = ET.parse(tmp_path / "modelDescription.xml").getroot()
    token = root.get("guid") if fmi == 2 else root.get("instantiationToken")
    binary = tmp_path / "binaries" / native.PLATFORMS[fmi][0] / f"{name}.so"
    memcheck(host, binary, fmi, token, tmp_path / "resources", CYCLES)


@pytest.mark.valgrind
@pytest.mark.parametrize("name", sorted(exchange.MODELS))
def test_native_model_exchange_has_no_error_and_no_definite_leak(host, native_fmu_dir, tmp_path, name):
    """The same cycles through FMI 2.0 Model Exchange (an event iteration, continuous-time steps, an event)."""
    zipfile.ZipFile(native_fmu_dir / f"{name}.fmu").extractall(tmp_path)
    root = ET.parse(tmp_path / "modelDescription.xml").getroot()
    nx = len(root.findall("ModelStructure/Derivatives/Unknown"))
    binary = tmp_path / "binaries" / "linux64" / f"{name}.so"
    memcheck(host, binary, f"me:{nx}:{root.get('numberOfEventIndicators')}", root.get("guid"), tmp_path / "resources",
             CYCLES)


def pythonfmu_memcheck(host, fmu_dir, tmp_path, name, cycles, timeout=1800):
    zipfile.ZipFile(fmu_dir / f"{name}.fmu").extractall(tmp_path)
    token = ET.parse(tmp_path / "modelDescription.xml").getroot().get("guid")
    binary = tmp_path / "binaries" / "linux64" / f"{name}.so"
    memcheck(host, binary, 2, token, tmp_path / "resources", cycles, f"--suppressions={SUPPRESSIONS}",
             env={**os.environ, "PYTHONMALLOC": "malloc"}, timeout=timeout)


@pytest.mark.valgrind
@pytest.mark.parametrize("name", list(native.MODEL_FILES))
def test_pythonfmu_fmus_through_the_loader_have_no_error_and_no_definite_leak(host, fmu_dir, tmp_path, name):
    pythonfmu_memcheck(host, fmu_dir, tmp_path, name, PYTHON_CYCLES)


@pytest.mark.valgrind_long
@pytest.mark.parametrize("name", list(native.MODEL_FILES))
def test_pythonfmu_fmus_over_10000_cycles_have_no_error_and_no_definite_leak(host, fmu_dir, tmp_path, name):
    """The pythonfmu check of the `valgrind` lane over CYCLES (10,000) cycles, as the native FMUs get."""
    pythonfmu_memcheck(host, fmu_dir, tmp_path, name, CYCLES, timeout=LONG_TIMEOUT)
