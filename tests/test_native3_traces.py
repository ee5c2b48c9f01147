"""Whole co-simulations on the native FMI 3.0 FMUs equal those on the native FMI 2.0 FMUs bit for bit
(both couplings, dead time, events, both laws, every SignalSource kind, both loops, the rig's options),
FMI 3.0 and FMI 2.0 FMUs mixed in one system, `fmu:` naming an FMI 3.0 file, and failures at the same step."""
import copy

import pytest
from test_native_traces import RIG_CASES, SOURCES, bits, failure, rig_scenario, scenario  # failure(folder, other folder, raw)

import pneucosim
from pneucosim.errors import FMUDivergenceError

pytestmark = pytest.mark.integration


def both(native3_fmu_dir, native_fmu_dir, raw):
    """(FMI 3.0 result, FMI 2.0 result) of the same scenario."""
    return (pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir),
            pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native_fmu_dir))


def test_the_manifest_records_the_fmi_version(native3_fmu_dir, native_fmu_dir, paper_raw):
    three, two = both(native3_fmu_dir, native_fmu_dir, scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=0.6))
    assert {f["fmi_version"] for f in three.manifest["fmus"].values()} == {"3.0"}
    assert {f["fmi_version"] for f in two.manifest["fmus"].values()} == {"2.0"}
    assert {f["kind"] for f in three.manifest["fmus"].values()} == {"native"}
    assert three.manifest["loop"] == "compiled" and three.manifest["stopped_by"] is None


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("law", ["sat", "sign"])
@pytest.mark.parametrize("dead_time", [0.0, 0.37e-3, 2e-3])
def test_traces_equal_bit_for_bit(native3_fmu_dir, native_fmu_dir, paper_raw, algorithm, law, dead_time):
    three, two = both(native3_fmu_dir, native_fmu_dir, scenario(paper_raw, algorithm, law, dead_time))
    assert len(three.trace) > 1000
    assert bits(three.trace) == bits(two.trace)
    timeless = lambda metrics: {k: val for k, val in metrics.items() if k != "wall_time_s"}
    assert timeless(three.metrics) == timeless(two.metrics)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("case", RIG_CASES)
def test_rig_traces_equal_bit_for_bit(native3_fmu_dir, native_fmu_dir, paper_raw, algorithm, case):
    three, two = both(native3_fmu_dir, native_fmu_dir, rig_scenario(paper_raw, algorithm, case, stop=1.0))
    assert len(three.trace) == 1001 and three.trace["plant.y"].max() > 10.0
    assert {f["fmi_version"] for f in three.manifest["fmus"].values()} == {"3.0"}
    assert bits(three.trace) == bits(two.trace)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_python_loop_gives_the_same_bits(native3_fmu_dir, native_fmu_dir, paper_raw, monkeypatch, algorithm):
    raw = scenario(paper_raw, algorithm, "sat", 0.37e-3, stop=0.8)
    compiled = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir)
    monkeypatch.setenv("PNEUCOSIM_KERNEL", "python")
    three, two = both(native3_fmu_dir, native_fmu_dir, raw)
    assert three.manifest["loop"] == "python"
    assert bits(three.trace) == bits(two.trace) == bits(compiled.trace)


@pytest.mark.parametrize("source", ["sine", "pulse", "table linear"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_signal_source_fmu_traces_equal(native3_fmu_dir, native_fmu_dir, paper_raw, source, algorithm):
    raw = scenario(paper_raw, algorithm, "sat", 0.0, stop=1.0)
    raw["signals"] = {}
    raw["fmus"]["source"] = {"fmu": "SignalSource", "parameters": SOURCES[source]}
    raw["connections"].append(["source.y", "controller.r"])
    if algorithm == "gauss-seidel":
        raw["master"]["order"] = ["source", "controller", "plant"]
    raw["output"]["variables"].append("source.y")
    three, two = both(native3_fmu_dir, native_fmu_dir, raw)
    assert bits(three.trace) == bits(two.trace)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmi3_and_fmi2_fmus_mixed(native3_fmu_dir, native_fmu_dir, paper_raw, algorithm):
    """The plant as FMI 3.0 (by its file), the controller as FMI 2.0 (by fmi_version), one system."""
    raw = scenario(paper_raw, algorithm, "sat", 2e-3, stop=1.0)
    mixed = copy.deepcopy(raw)
    mixed["fmus"]["plant"]["fmu"] = str(native3_fmu_dir / "PneumaticCylinder.fmu")
    mixed["fmus"]["controller"]["fmi_version"] = 2
    result = pneucosim.run(mixed, plot=False, fmu_dir=native_fmu_dir)
    assert {n: f["fmi_version"] for n, f in result.manifest["fmus"].items()} == {"plant": "3.0", "controller": "2.0"}
    two = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native_fmu_dir)
    assert bits(result.trace) == bits(two.trace)


def test_fmi_version_3_from_the_scenario(native3_fmu_dir, tmp_path, paper_raw):
    """master.fmi_version: 3 takes an FMI 3.0 build: the folder's own, else one made in native-fmi3/."""
    raw = scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=0.6)
    raw["master"]["fmi_version"] = 3
    here = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir)
    assert all(f["path"].startswith(str(native3_fmu_dir)) for f in here.manifest["fmus"].values())
    pneucosim.build(tmp_path, native=True)  # an FMI 2.0 folder: FMI 3.0 goes beside it
    there = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=tmp_path)
    assert all(f["path"].startswith(str(tmp_path / "native-fmi3")) and f["fmi_version"] == "3.0"
               for f in there.manifest["fmus"].values())
    assert bits(here.trace) == bits(there.trace)
    raw["master"]["fmu_kind"] = "python"
    with pytest.raises(pneucosim.errors.ScenarioError, match="master: fmi_version 3 needs kind native or auto"):
        pneucosim.run(raw, plot=False, fmu_dir=tmp_path)


def test_a_diverging_plant_fails_alike(native3_fmu_dir, native_fmu_dir, paper_raw):
    raw = scenario(paper_raw, "gauss-seidel", "sign", 0.0)
    raw["fmus"]["plant"]["parameters"].update(gain=1e300)
    raw["metrics"] = None
    three, two = failure(native3_fmu_dir, native_fmu_dir, raw)
    assert type(three) is type(two) is FMUDivergenceError
    assert (three.function, three.time, three.status) == ("fmi3DoStep", two.time, two.status)
    assert two.function == "fmi2DoStep" and three.log[-1] == two.log[-1]


def test_a_bad_parameter_fails_alike(native3_fmu_dir, native_fmu_dir, paper_raw):
    raw = scenario(paper_raw, "jacobi", "sat", 0.0)
    raw["events"] = [{"time": 0.5, "set": {"controller.delta": -1.0}}]
    three, two = failure(native3_fmu_dir, native_fmu_dir, raw)
    assert (three.time, three.status) == (two.time, two.status)
    assert three.log[-1] == two.log[-1] == "ValueError: delta must be > 0, got -1.0"
