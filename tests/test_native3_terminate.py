"""terminateSimulation from fmi3DoStep ends a run cleanly, in both loops: the steps up to the one that
asked are recorded, every instance is terminated and freed, the run's status is stopped and the
manifest says who ended it and when (stopped_by, as for an FMI 2.0 FMU that asks to stop). The FMU that asks is a SignalSource built with tests/support/c_host/stopping_source.c."""
import copy
import subprocess
import zipfile

import pytest

import pneucosim
from pneucosim.fmi import native, standalone
from support.paths import C_HOST

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def stopping_source(native3_fmu_dir, tmp_path_factory):
    """SignalSource.fmu (FMI 3.0) whose binary asks to terminate once a step reaches t = 0.25."""
    folder = tmp_path_factory.mktemp("stopping")
    original = native3_fmu_dir / "SignalSource.fmu"
    zipfile.ZipFile(original).extractall(folder / "x")
    src = folder / "x" / "sources"
    files = [str(src / f) for f in native.c_files("SignalSource", 3) if f != "signal_source.c"]
    binary = folder / "SignalSource.so"
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", "-O2", "-ffp-contract=off", f"-I{src}",
                              "-DPC_STOP_AT=0.25", "-o", str(binary), *files, str(C_HOST / "stopping_source.c"),
                              "-lm"], check=True, capture_output=True)
    fmu = folder / "SignalSource.fmu"
    with zipfile.ZipFile(original) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.infolist():
            data = binary.read_bytes() if item.filename == "binaries/x86_64-linux/SignalSource.so" else zin.read(item)
            zout.writestr(item, data)
    return fmu


@pytest.mark.parametrize("loop", ["c", "python"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_terminate_simulation_ends_the_run_cleanly(stopping_source, native3_fmu_dir, paper_raw, monkeypatch,
                                                   loop, algorithm):
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    raw = paper_raw
    raw["master"].update(algorithm=algorithm, stop_time=1.0, fmi_version=3)
    raw["master"].pop("order")
    raw["signals"] = {}
    raw["metrics"] = None
    raw["fmus"]["source"] = {"fmu": str(stopping_source), "parameters": {"kind": 1, "amplitude": 1.0}}
    raw["connections"].append(["source.y", "controller.r"])
    result = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir)
    m = result.manifest
    assert m["status"] == "stopped" and m["loop"] == ("compiled" if loop == "c" else "python")
    assert m["stopped_by"] == {"instance": "source", "time": 0.25, "step": 250}
    assert m["steps_done"] == 250 and m["end_time"] == 0.25
    assert result.trace["time"][-1] == 0.25 and len(result.trace) == 251
    full = pneucosim.run(copy.deepcopy(raw) | {"fmus": {**raw["fmus"], "source": {
        "fmu": "SignalSource", "parameters": {"kind": 1, "amplitude": 1.0}}}}, plot=False, fmu_dir=native3_fmu_dir)
    assert full.trace[:251].tobytes() == result.trace.tobytes()  # the same steps up to the end
