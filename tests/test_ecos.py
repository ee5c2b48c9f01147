"""Ecos, a C++ FMI/SSP co-simulation host, runs the exported SSP of the paper loop in a clean environment.

Ecos is the `ecos` command of the PyPI package ecospy (0.7.2, in the `test` extra); its binary sits
in the package as `ecospy/binaries/ecos`, installed without the executable bit, so the test copies
it to a temporary folder and makes the copy executable. It needs Debian's libtbb12 (`libtbb.so.12`)
and nothing from the environment: it runs with only TMPDIR set, to a folder of the test, because
Ecos unpacks the archive to `$TMPDIR/ecos_ssp_<uuid>/` (default /tmp) and leaves it there.

Ecos is a Jacobi master that exchanges the outputs after initialisation before the first step, as
pneucosim's `jacobi` does, so its CSV row at t_k must equal pneucosim's Jacobi trace row at t_k.
Ecos writes the values with 6 fixed decimals, so a value differs from the double it stands
for by at most 5e-7: y and u must agree to 5e-7 plus 1e-9 for the simulations themselves (the
bound fmpy.ssp meets, tests/test_ssp.py). Three FMU kinds are exported: pythonfmu, native FMI 2.0 and
native FMI 3.0 (the scenario sets master.fmi_version: 3; the test checks the archive's FMUs say
fmiVersion="3.0" and Ecos says "Loading FMI version 3..." for each). Ecos names a Float64 column as
a Real one (`plant::y[REAL]`), so one column map serves both versions; for FMI 3.0 it also writes each
FMU's independent variable (`plant::time[REAL]`), which the test does not compare. Ecos prints
`Function "fmi3GetVersion" is not provided by this FMU.` once per FMU although the binaries export
it (nm -D): in the source of fmi4c, the FMI library linked into ecos, a function is a placeholder
printing that line until the binary's functions are loaded at instantiation; the run is unaffected. The test skips only when ecospy is not installed or its
binary cannot start because libtbb is missing; CI installs both (.ci/run).
"""
import importlib.util
import io
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.export import ssp
from support.ssp_hosts import CASES, STOP, H, case_scenario, case_trace

pytestmark = pytest.mark.integration

DECIMALS = 6                          # Ecos 0.7.2 writes Reals with 6 fixed decimals
TOL = 0.5 * 10 ** -DECIMALS + 1e-9    # rounding to the CSV's last digit + the simulations' own bound
COLUMNS = {"plant.y": "plant::y[REAL]", "controller.u": "controller::u[REAL]"}


def start_ecos(exe: Path) -> str:
    """`ecos --version` in an empty environment; skips if libtbb is missing, fails on anything else."""
    probe = subprocess.run([str(exe), "--version"], env={}, capture_output=True, text=True, timeout=60)
    if probe.returncode != 0 and "libtbb" in probe.stderr and "cannot open shared object" in probe.stderr:
        pytest.skip(f"the ecos binary of ecospy cannot start: {probe.stderr.strip()} "
                    f"(install Debian's libtbb12: apt-get install libtbb12)")
    assert probe.returncode == 0, f"ecos --version: exit {probe.returncode}: {probe.stderr.strip()}"
    return probe.stdout.strip()


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    """An executable copy of ecospy's ecos binary (found without importing ecospy, whose import loads
    its own libecosc.so, which needs libtbb too)."""
    spec = importlib.util.find_spec("ecospy")
    if spec is None:
        pytest.skip("ecospy is not installed (it is in the test extra: pip install -e '.[test]')")
    source = Path(list(spec.submodule_search_locations)[0]) / "binaries" / "ecos"
    assert source.is_file(), f"ecospy has no ecos binary at {source}"
    exe = tmp_path_factory.mktemp("ecos") / "ecos"
    shutil.copyfile(source, exe)
    exe.chmod(0o755)
    assert start_ecos(exe).startswith("v")
    return exe


def _fmi_versions(ssp_path):
    """The fmiVersion of every FMU the archive holds."""
    versions = set()
    with zipfile.ZipFile(ssp_path) as archive:
        for name in archive.namelist():
            if name.endswith(".fmu"):
                with zipfile.ZipFile(io.BytesIO(archive.read(name))) as fmu:
                    description = fmu.read("modelDescription.xml").decode()
                versions.add(re.search(r'fmiVersion="([^"]+)"', description).group(1))
    return versions


def _read_csv(path):
    lines = path.read_text().splitlines()
    header = [name.strip() for name in lines[0].split(",")]
    return header, [[cell.strip() for cell in line.split(",")] for line in lines[1:]]


KINDS = {  # the FMU folder's fixture, the scenario's master.fmi_version
    "pythonfmu": ("fmu_dir", None),
    "native": ("native_fmu_dir", None),
    "native-fmi3": ("native3_fmu_dir", 3),
}


@pytest.fixture(params=list(KINDS))
def kind_dir(request):
    """The folder of the pythonfmu FMUs, of the native FMUs or of the native FMI 3.0 FMUs, and the
    master.fmi_version a scenario needs to pick that folder's FMUs: Ecos runs each kind's SSP."""
    fixture, fmi_version = KINDS[request.param]
    return request.getfixturevalue(fixture), fmi_version


@pytest.mark.parametrize("case", list(CASES))
def test_ecos_runs_the_ssp_like_the_pneucosim_jacobi_run(case, ecos, paper_raw, kind_dir, tmp_path):
    fmu_dir, fmi_version = kind_dir
    raw = case_scenario(paper_raw, *CASES[case], fmi_version=fmi_version)
    path = ssp.export(scenario.parse(raw), tmp_path / "loop.ssp", fmu_dir)
    versions = _fmi_versions(path)
    assert versions == {"3.0" if fmi_version == 3 else "2.0"}, versions
    work = tmp_path / "ecos"
    (work / "tmp").mkdir(parents=True)
    command = [str(ecos), "simulate", "--path", str(path), "--stepSize", repr(H), "--stopTime", repr(STOP),
               "--noParallel", "--parameterSet", raw["name"]]  # without it Ecos applies no parameter set
    done = subprocess.run(command, cwd=work, env={"TMPDIR": str(work / "tmp")}, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, f"ecos exit {done.returncode}:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    if fmi_version == 3:  # Ecos says so once per FMU; it prints nothing of the kind for FMI 2.0
        assert done.stdout.count("Loading FMI version 3...") == 3, done.stdout[-2000:]
    header, cells = _read_csv(work / "loop.csv")  # written to the working folder, named after the archive

    n = round((STOP - 0.0) / H)
    assert len(cells) == n  # rows at t_0 .. t_(n-1): Ecos does not write the row at the stop time
    assert [int(row[header.index("iterations")]) for row in cells] == list(range(n))
    times = np.array([float(row[header.index("time")]) for row in cells])
    assert np.max(np.abs(times - np.arange(n) * H)) < 1e-9

    names, ours = case_trace(raw, tmp_path / "jacobi", fmu_dir)
    _, gauss_seidel = case_trace(case_scenario(paper_raw, *CASES[case], algorithm="gauss-seidel", fmi_version=fmi_version), tmp_path / "gs", fmu_dir)
    assert len(ours) == n + 1 and np.max(np.abs(ours[:n, 0] - times)) < 1e-9
    digits = re.compile(rf"-?\d+\.\d{{{DECIMALS}}}")
    for column, ecos_column in COLUMNS.items():
        text = [row[header.index(ecos_column)] for row in cells]
        assert all(digits.fullmatch(cell) for cell in text), f"{ecos_column} is not written with {DECIMALS} decimals"
        theirs, want = np.array([float(cell) for cell in text]), ours[:n, names.index(column)]
        diff = float(np.max(np.abs(theirs - want)))
        assert diff <= TOL, f"{column}: max |Ecos - pneucosim jacobi| = {diff:.3g} > {TOL:.3g}"
        assert np.max(np.abs(want)) > 0.1  # the loop moved
        # Ecos is Jacobi: one step of computation delay, unlike pneucosim's controller-first Gauss-Seidel
        other = float(np.max(np.abs(theirs - gauss_seidel[:n, names.index(column)])))
        assert other > 10 * TOL, f"{column}: max |Ecos - pneucosim gauss-seidel| = {other:.3g}"
    if case == "initial":  # the first sample saw y0 and r(t0): without the initial exchange u(t_1) = 0
        assert abs(float(cells[1][header.index(COLUMNS["controller.u"])])) > 1.0
