"""The native FMI 3.0 FMUs as files: valid FMI 3.0, the same variables as the FMI 2.0 FMUs (read
separately from each description), a ModelStructure that lists every output, sources/ with a
buildDescription.xml that rebuilds the shipped binary, binaries that need only the C library and
export every FMI 3.0 function, and the build's command line."""
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import pneucosim
from pneucosim.cli import main
from pneucosim.fmi import build as fmus, standalone

pytestmark = pytest.mark.integration
NAMES = list(fmus.BUILTIN)
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
FUNCTIONS = [  # every function of fmi3Functions.h (FMI 3.0)
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution", "fmi3FreeInstance", "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode", "fmi3EnterEventMode", "fmi3Terminate", "fmi3Reset",
    *[f"fmi3{op}{t}" for op in ("Get", "Set") for t in ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16",
                                                         "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String",
                                                         "Binary", "Clock")],
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies", "fmi3GetFMUState", "fmi3SetFMUState",
    "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep", "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition"]


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validates_the_fmi3_fmu(native3_fmu_dir, name):
    path = str(native3_fmu_dir / f"{name}.fmu")
    assert validate_fmu(path) == []
    md = read_model_description(path)
    assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is None


def start_value(text):
    """A start attribute as a number: a Boolean's is written true or false (the rig's v_from_y)."""
    return {"true": 1.0, "false": 0.0}[text] if text in ("true", "false") else float(text)


@pytest.mark.parametrize("name", NAMES)
def test_the_same_variables_as_the_fmi2_fmu(native3_fmu_dir, native_fmu_dir, name):
    """Every FMI 2.0 variable, read by fmpy from the FMI 2.0 FMU, is in the FMI 3.0 FMU with the same
    value reference, causality, variability, unit, start, minimum and description; FMI 3.0 adds only
    the independent variable time."""
    two = read_model_description(str(native_fmu_dir / f"{name}.fmu"))
    three = read_model_description(str(native3_fmu_dir / f"{name}.fmu"))
    by_name = {v.name: v for v in three.modelVariables}
    assert set(by_name) == {v.name for v in two.modelVariables} | {"time"}
    for a in two.modelVariables:
        b = by_name[a.name]
        assert (b.valueReference, b.type, b.causality, b.variability, b.description, b.unit, b.min) == \
               (a.valueReference, FMI3_TYPE[a.type], a.causality, a.variability, a.description, a.unit, a.min)
        assert (a.start is None) == (b.start is None)
        if a.start is not None:
            assert start_value(a.start) == start_value(b.start)
    time = by_name["time"]
    assert (time.causality, time.variability, time.start) == ("independent", "continuous", None)
    assert time.valueReference == len(two.modelVariables)
    assert two.modelName == three.modelName and two.description == three.description
    assert {u.name for u in two.unitDefinitions} <= {u.name for u in three.unitDefinitions}


@pytest.mark.parametrize("name", NAMES)
def test_model_structure_lists_every_output_without_feedthrough(native3_fmu_dir, name):
    md = read_model_description(str(native3_fmu_dir / f"{name}.fmu"))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs and [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)  # outputs change only in fmi3DoStep
    assert [u.variable for u in md.initialUnknowns] == outputs


@pytest.mark.parametrize("name", NAMES)
def test_capabilities_say_what_the_wrapper_does(native3_fmu_dir, name):
    cosim = ET.fromstring(zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").read("modelDescription.xml"))[0]
    assert cosim.tag == "CoSimulation" and cosim.get("modelIdentifier") == name
    assert {k: cosim.get(k) for k in ("needsExecutionTool", "hasEventMode", "providesIntermediateUpdate")} == \
        dict.fromkeys(("needsExecutionTool", "hasEventMode", "providesIntermediateUpdate"), "false")
    assert cosim.get("canGetAndSetFMUState") == cosim.get("canSerializeFMUState") == "true"  # fmu_state.c


@pytest.mark.parametrize("name", NAMES)
def test_the_linux_binary_needs_only_libc_and_libm_and_exports_fmi3(native3_fmu_dir, tmp_path, name):
    zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").extractall(tmp_path)
    binary = str(tmp_path / "binaries" / "x86_64-linux" / f"{name}.so")
    out = subprocess.run(["readelf", "-d", binary], capture_output=True, text=True, check=True).stdout
    needed = sorted(line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line)
    assert needed == ["libc.so.6", "libm.so.6"]
    symbols = subprocess.run(["nm", "-D", "--defined-only", binary], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in symbols.splitlines()}
    assert exported >= set(FUNCTIONS)
    assert not any(s.startswith("fmi2") for s in exported)  # one FMI version per binary


@pytest.mark.skipif(standalone.mingw() is None, reason="mingw-w64 is not installed")
@pytest.mark.parametrize("name", NAMES)
def test_the_windows_binary_imports_only_system_dlls(native3_fmu_dir, tmp_path, name):
    zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").extractall(tmp_path)
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    out = subprocess.run([objdump, "-p", str(tmp_path / "binaries" / "x86_64-windows" / f"{name}.dll")],
                         capture_output=True, text=True, check=True).stdout
    dlls = {line.split(":")[1].strip().lower() for line in out.splitlines() if "DLL Name" in line}
    assert dlls and dlls <= {"kernel32.dll", "msvcrt.dll"}
    exports = out[out.index("[Ordinal/Name Pointer] Table"):]
    assert all(f in exports for f in FUNCTIONS)


@pytest.mark.parametrize("name", NAMES)
def test_build_description_lists_the_sources_that_rebuild_the_binary(native3_fmu_dir, tmp_path, name):
    """A tool compiles the SourceFileSet of sources/buildDescription.xml with its compilerOptions:
    the result exports the same FMI 3.0 functions as the shipped binary."""
    zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").extractall(tmp_path)
    build = ET.parse(tmp_path / "sources" / "buildDescription.xml").getroot()
    config = build.find("BuildConfiguration")
    assert build.get("fmiVersion") == "3.0" and config.get("modelIdentifier") == name
    files = config.find("SourceFileSet")
    listed = [f.get("name") for f in files.findall("SourceFile")]
    assert listed[0] == "fmi3_wrapper.c" and all((tmp_path / "sources" / f).is_file() for f in listed)
    rebuilt = tmp_path / f"{name}.so"
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", "-O1", *files.get("compilerOptions").split(),
                                            f"-I{tmp_path / 'sources'}", "-o", str(rebuilt),
                                            *(str(tmp_path / "sources" / f) for f in listed), "-lm"],
                   check=True, capture_output=True)
    shipped = tmp_path / "binaries" / "x86_64-linux" / f"{name}.so"
    names = [subprocess.run(["nm", "-D", "--defined-only", str(b)], capture_output=True, text=True,
                            check=True).stdout.split()[2::3] for b in (shipped, rebuilt)]
    assert sorted(n for n in names[0] if n.startswith("fmi3")) == sorted(n for n in names[1] if n.startswith("fmi3"))


def test_build_fmi3_from_the_cli_and_the_api(tmp_path, capsys):
    assert main(["build", "--native", "--fmi", "3", "--out", str(tmp_path), "--quiet"]) == 0
    assert all(read_model_description(str(tmp_path / f"{n}.fmu")).fmiVersion == "3.0" for n in NAMES)
    assert pneucosim.build(tmp_path, native=True, fmi=3) == [tmp_path / f"{n}.fmu" for n in NAMES]
    assert main(["build", "--pythonfmu", "--fmi", "3", "--out", str(tmp_path / "py")]) == 1
    assert "only the native FMUs are built as FMI 3.0" in capsys.readouterr().err
